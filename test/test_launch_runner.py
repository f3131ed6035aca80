"""motion-graph launch: parsing, substitutions, commands; running nodes and stopping them."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import time
from pathlib import Path

import pytest

from motion_graph.errors import ConfigError, MotionGraphError
from motion_graph.resources import share_dir
from motion_graph.ros.launch.commands import executable_command, node_command
from motion_graph.ros.launch.parser import load_plan
from motion_graph.ros.launch.plan import LaunchPlan, NodeSpec
from motion_graph.ros.launch.runner import format_args
from motion_graph.ros.launch.substitutions import Scope, infer_value, substitute


def _write(tmp_path: Path, name: str, text: str) -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def _scope(tmp_path: Path, **variables: str) -> Scope:
    return Scope(dict(variables), tmp_path / "x.launch.yaml")


# ---------------------------------------------------------------------------- substitutions
def test_substitutions(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    s = _scope(tmp_path, behavior="wave", record="")
    monkeypatch.setenv("MG_TEST_VAR", "from-env")
    monkeypatch.delenv("MG_TEST_UNSET", raising=False)
    assert substitute("b=$(var behavior)!", s) == "b=wave!"
    assert substitute("$(env MG_TEST_VAR)", s) == "from-env"
    assert substitute("$(env MG_TEST_UNSET fallback)", s) == "fallback"
    assert substitute("$(find-pkg-share motion_graph)/urdf", s) == f"{share_dir()}/urdf"
    assert substitute("$(dirname)", s) == str(tmp_path)
    assert substitute("$(eval \"'$(var record)' != ''\")", s) == "False"
    assert substitute("$(eval \"'$(var behavior)' == 'wave' and 2 * 3 > 5\")", s) == "True"
    assert substitute("no subs", s) == "no subs"


def test_substitution_errors(tmp_path: Path) -> None:
    s = _scope(tmp_path, a="1", b="2")
    with pytest.raises(MotionGraphError, match=r"\$\(var nope\): no such argument; known: a, b"):
        substitute("$(var nope)", s)
    with pytest.raises(MotionGraphError, match="unsupported substitution"):
        substitute("$(command ls)", s)
    with pytest.raises(MotionGraphError, match="only literals"):
        substitute("$(eval \"__import__('os').system('true')\")", s)
    with pytest.raises(MotionGraphError, match="not found"):
        substitute("$(find-pkg-share no_such_package_xyz)", s)
    with pytest.raises(MotionGraphError, match="unbalanced"):
        substitute("$(var a", s)


def test_infer_value_types_like_launch_ros() -> None:
    assert infer_value("50") == 50
    assert infer_value("50.0") == 50.0 and isinstance(infer_value("50.0"), float)
    assert infer_value("true") is True
    assert infer_value("wave") == "wave"
    assert infer_value("") == ""
    assert infer_value("[1, 2]") == [1, 2]
    assert infer_value(["1", "x"]) == [1, "x"]


# ---------------------------------------------------------------------------- parsing
MAIN = """\
launch:
- arg: {name: rate, default: "50.0", description: control rate}
- arg: {name: who, default: demo}
- arg: {name: record, default: ""}
- let: {name: ns2, value: robot2}
- node:
    pkg: motion_graph
    exec: person_sim
    name: person
    namespace: people
    args: "--foo 'a b'"
    param:
    - {name: script, value: $(var who)}
    - {name: rate, value: $(var rate)}
    - {name: person_id, value: "7"}
    - {name: loop, value: false}
    - {name: frames, value: [a, b]}
    - name: params
      param:
      - {name: mood, value: "0.25"}
    remap:
    - {from: /tf, to: /tf_people}
    - {from: "~/r_wrist", to: /hand}
- node:
    if: "$(eval \\"'$(var record)' != ''\\")"
    pkg: motion_graph
    exec: recorder
    name: rec
    param:
    - {name: path, value: $(var record)}
- node:
    unless: "true"
    pkg: motion_graph
    exec: person_sim
- include:
    file: $(dirname)/inner.launch.yaml
    arg:
    - {name: inner_name, value: $(var ns2)}
- group:
    children:
    - push_ros_namespace: {namespace: grouped}
    - let: {name: who, value: changed_in_group}
    - node: {pkg: motion_graph, exec: sim_node, name: sim, param: [{name: autostart, value: true}]}
- node:
    {pkg: motion_graph, exec: person_sim, name: after, param: [{name: script, value: $(var who)}]}
"""
INNER = """\
launch:
- arg: {name: inner_name, default: unset}
- arg: {name: who, default: inner_default}
- node:
    pkg: motion_graph
    exec: person_sim
    name: $(var inner_name)
    param: [{name: script, value: $(var who)}]
"""


def _plan(tmp_path: Path, **args: str) -> LaunchPlan:
    _write(tmp_path, "inner.launch.yaml", INNER)
    main = _write(tmp_path, "main.launch.yaml", MAIN)
    return load_plan(main, args)


def test_parse_nodes_params_remaps_conditions_includes(tmp_path: Path) -> None:
    plan = _plan(tmp_path)
    names = [n.name for n in plan.nodes]
    assert names == ["person", "robot2", "sim", "after"]  # recorder and `unless` skipped
    person = plan.nodes[0]
    assert person.namespace == "/people"
    assert person.fqn == "/people/person"
    assert person.args == ["--foo", "a b"]
    assert person.params == {"script": "demo", "rate": 50.0, "person_id": 7, "loop": False,
                             "frames": ["a", "b"], "params.mood": 0.25}
    assert person.remaps == [("/tf", "/tf_people"), ("~/r_wrist", "/hand")]
    inner = plan.nodes[1]
    assert inner.params["script"] == "demo"  # the including file's variable wins over default
    sim = plan.nodes[2]
    assert sim.namespace == "/grouped" and sim.autostart
    assert plan.nodes[3].params["script"] == "demo"  # the group's `let` did not leak out
    assert plan.nodes[3].namespace == ""
    assert [a.name for a in plan.args] == ["rate", "who", "record", "inner_name", "who"]


def test_command_line_arguments_override_defaults(tmp_path: Path) -> None:
    plan = _plan(tmp_path, rate="20", who="sweep", record=str(tmp_path / "r.mcap"))
    assert [n.name for n in plan.nodes] == ["person", "rec", "robot2", "sim", "after"]
    assert plan.nodes[0].params["rate"] == 20
    assert plan.nodes[0].params["script"] == "sweep"
    assert plan.nodes[1].params["path"] == str(tmp_path / "r.mcap")


def test_node_command(tmp_path: Path) -> None:
    plan = _plan(tmp_path)
    cmd = node_command(plan.nodes[0], tmp_path)
    assert cmd[1:3] == ["-m", "motion_graph.ros.person_sim"]
    assert cmd[3:5] == ["--foo", "a b"]
    text = " ".join(cmd)
    assert "--ros-args -r __node:=person -r __ns:=/people" in text
    assert "-p script:=demo" in text and "-p rate:=50.0" in text and "-p loop:=false" in text
    assert "-p params.mood:=0.25" in text
    assert "-r /tf:=/tf_people" in text and "-r ~/r_wrist:=/hand" in text
    # person_id "7" became the integer 7 (as launch_ros types it): a plain -p value.
    assert "-p person_id:=7" in text
    # The list goes into a params file keyed by the node's full name.
    pf = Path(cmd[cmd.index("--params-file") + 1])
    import yaml

    assert yaml.safe_load(pf.read_text()) == {
        "/people/person": {"ros__parameters": {"frames": ["a", "b"]}}
    }
    sim_cmd = " ".join(node_command(plan.nodes[2], tmp_path))
    assert "-p autostart:=false" in sim_cmd  # the runner drives its lifecycle


def test_strings_that_yaml_would_retype_go_to_a_file(tmp_path: Path) -> None:
    spec = NodeSpec("motion_graph", "recorder", name="rec", params={"path": "", "s": "a b"})
    cmd = node_command(spec, tmp_path)
    assert not any(a.startswith("path:=") for a in cmd)
    import yaml

    pf = Path(cmd[cmd.index("--params-file") + 1])
    assert yaml.safe_load(pf.read_text())["/rec"]["ros__parameters"] == {"path": "", "s": "a b"}


@pytest.mark.parametrize(
    ("text", "line", "message"),
    [
        ("launch:\n- arg: {name: a}\n", 2, "argument 'a' is required"),
        ("launch:\n- arg: {name: a, default: c, choice: [{value: a}, {value: b}]}\n", 2,
         "is not one of ['a', 'b']"),
        ("launch:\n- arg: {name: a, default: x}\n- nodes: {}\n", 3, "unsupported entity 'nodes'"),
        ("launch:\n- node:\n    pkg: motion_graph\n    exe: x\n", 4, "unknown attribute"),
        ("launch:\n- node: {pkg: motion_graph, exec: x, name: $(var y)}\n", 2, "no such argument"),
        ("launch:\n- node: {pkg: motion_graph, exec: x, param: [{name: autostart, value: true}]}\n",
         2, "needs a 'name'"),
        ("launch:\n- node: {if: maybe, pkg: motion_graph, exec: x}\n", 2, "true/false/1/0"),
        ("launch:\n- include: {file: nope.yaml}\n", 2, "not found"),
        ("nodes: []\n", 1, "single key 'launch'"),
        ("launch:\n- arg: {name: a\n", 3, "YAML syntax error"),
    ],
)
def test_errors_name_file_and_line(tmp_path: Path, text: str, line: int, message: str) -> None:
    f = _write(tmp_path, "bad.launch.yaml", text)
    with pytest.raises(ConfigError) as ei:
        load_plan(f)
    assert ei.value.line == line, str(ei.value)
    assert message in str(ei.value)
    assert str(ei.value).startswith(f"{f}:{line}:")


def test_unknown_executable_lists_the_packages() -> None:
    with pytest.raises(MotionGraphError, match=r"has no executable 'nope'.*person_sim"):
        executable_command("motion_graph", "nope")
    with pytest.raises(MotionGraphError, match="cannot run other_pkg/x"):
        executable_command("other_pkg", "x")


def test_shipped_launch_files() -> None:
    sim = load_plan("sim.launch.yaml")
    assert [(n.executable, n.name, n.autostart) for n in sim.nodes] == [
        ("sim_node", "sim_node", True),
        ("person_sim", "person_sim", False),
        ("motion_node", "motion_graph", True),
    ]
    motion = sim.nodes[2]
    assert motion.params["behavior"] == "wave"
    assert motion.params["control_rate"] == 100.0
    assert Path(motion.params["urdf"]).is_file()
    assert Path(motion.params["part_map"]).is_file()
    rec = load_plan("sim.launch.yaml", {"record": "/tmp/x.mcap", "behavior": "hand_match"})
    assert [n.executable for n in rec.nodes][-1] == "recorder"
    assert rec.nodes[2].params["behavior"] == "hand_match"
    assert len(load_plan("motion.launch.yaml").nodes) == 1
    text = format_args(load_plan("sim.launch.yaml", show_only=True))
    for name in ("behavior", "rate", "record", "editor", "urdf", "part_map", "world_frame"):
        assert f"'{name}':" in text


def test_sim_launch_without_a_scripted_person() -> None:
    """person:=none: no person_sim (a real tracker's people, or another launch's)."""
    plan = load_plan("sim.launch.yaml", {"person": "none"})
    assert [n.executable for n in plan.nodes] == ["sim_node", "motion_node"]


def test_sim_launch_in_a_namespace() -> None:
    """namespace:=c2: the character's two nodes in /c2 (their topics and services there)."""
    plan = load_plan("sim.launch.yaml", {"namespace": "c2", "person": "none"})
    assert [(n.executable, n.fqn) for n in plan.nodes] == [
        ("sim_node", "/c2/sim_node"), ("motion_node", "/c2/motion_graph")]
    assert [n.fqn for n in load_plan("sim.launch.yaml").nodes] == [
        "/sim_node", "/person_sim", "/motion_graph"]


# ---------------------------------------------------------------------------- running
RUN = """\
launch:
- node:
    pkg: motion_graph
    exec: sim_node
    name: sim_node
    param:
    - {name: body, value: kinematic}
    - {name: autostart, value: true}
- node:
    pkg: motion_graph
    exec: sim_node
    name: second_sim
    namespace: two
    param:
    - {name: body, value: kinematic}
    - {name: publish_tf, value: false}
    - {name: autostart, value: true}
- node:
    pkg: motion_graph
    exec: person_sim
    name: person
    param:
    - {name: rate, value: 20.0}
"""


def _start_runner(tmp_path: Path, launch_file: Path, *args: str):
    pytest.importorskip("rclpy")
    from _ros_helpers import spawn

    log = tmp_path / "launch.log"
    return spawn(["-m", "motion_graph.cli", "launch", str(launch_file), *args,
                  "--sigint-timeout", "5"], log), log


def _wait_for(log: Path, pattern: str, timeout_s: float, proc=None) -> bool:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if re.search(pattern, log.read_text(errors="replace")):
            return True
        if proc is not None and proc.poll() is not None:
            return bool(re.search(pattern, log.read_text(errors="replace")))
        time.sleep(0.1)
    return False


@pytest.mark.ros
def test_run_autostart_then_sigint_stops_everything(tmp_path: Path) -> None:
    from _ros_helpers import pid_gone, stop

    f = _write(tmp_path, "run.launch.yaml", RUN)
    proc, log = _start_runner(tmp_path, f)
    try:
        assert _wait_for(log, r"\[launch\] sim_node: active \(autostart\)", 30.0, proc), (
            log.read_text()
        )
        # A second lifecycle node, in a namespace, is brought up after the first.
        assert _wait_for(log, r"\[launch\] second_sim: active \(autostart\)", 30.0, proc), (
            log.read_text()
        )
        assert _wait_for(log, r"\[person\] .*playing script", 10.0, proc), log.read_text()
        text = log.read_text()
        pids = [int(p) for p in re.findall(r"\[launch\] started \S+ \(pid (\d+)\)", text)]
        assert len(pids) == 3
        assert "[sim_node] [INFO]" in text  # child output, prefixed with the node name
        os.kill(proc.pid, signal.SIGINT)
        code = proc.wait(20.0)
    finally:
        stop(proc)
    text = log.read_text()
    assert code == 0, text
    assert "exited cleanly" in text
    deadline = time.monotonic() + 5.0
    while time.monotonic() < deadline and not all(pid_gone(p) for p in pids):
        time.sleep(0.1)
    assert all(pid_gone(p) for p in pids), f"left behind: {pids}\n{text}"


@pytest.mark.ros
def test_launch_arguments_are_not_read_as_ros_remap_rules(tmp_path: Path) -> None:
    """The lifecycle helper's rclpy.init must not parse the launcher's own name:=value."""
    from _ros_helpers import stop

    f = _write(tmp_path, "one.launch.yaml", """\
launch:
- arg: {name: body, default: mujoco}
- node:
    pkg: motion_graph
    exec: sim_node
    name: sim_node
    param:
    - {name: body, value: $(var body)}
    - {name: autostart, value: true}
""")
    proc, log = _start_runner(tmp_path, f, "body:=kinematic")
    try:
        assert _wait_for(log, r"\[launch\] sim_node: active \(autostart\)", 30.0, proc), (
            log.read_text())
    finally:
        stop(proc)
    text = log.read_text()
    assert "remap rule" not in text and "deprecated" not in text, text


@pytest.mark.ros
def test_failing_node_is_reported_with_exit_code(tmp_path: Path) -> None:
    from _ros_helpers import stop

    existing = _write(tmp_path, "exists.mcap", "not an mcap")
    f = _write(tmp_path, "fail.launch.yaml", f"""\
launch:
- node:
    pkg: motion_graph
    exec: recorder
    name: rec
    param:
    - {{name: path, value: {existing}}}
""")
    proc, log = _start_runner(tmp_path, f)
    try:
        code = proc.wait(30.0)
    except subprocess.TimeoutExpired:
        code = None
    finally:
        stop(proc)
    text = log.read_text()
    assert code == 1, text
    assert re.search(r"ERROR: rec \(pid \d+\) exited with code 1 \[.*fail\.launch\.yaml:2\]",
                     text), text
    assert "exists; not overwriting" in text
    assert "all nodes have exited" in text


def test_cli_reports_invalid_files_with_exit_2(tmp_path: Path) -> None:
    from motion_graph.cli import main

    f = _write(tmp_path, "bad.launch.yaml", "launch:\n- node: {pkg: motion_graph}\n")
    assert main(["launch", str(f)]) == 2
    assert main(["launch", str(tmp_path / "none.launch.yaml")]) == 2

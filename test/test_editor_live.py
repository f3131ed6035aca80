"""The editor's live socket against a real uvicorn, and (``ros``) the ``editor`` executable next
to a real motion node: a save changes what the running node does."""
from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import yaml

pytest.importorskip("starlette")
pytest.importorskip("uvicorn")
pytest.importorskip("websockets")

from _editor_server import (
    REPO,
    SHIPPED,
    FakeLink,
    Served,
    doc_of,
    make_folder,
    serve,
    wait_for_port,
)

from motion_graph.editor.live import LiveHub
from motion_graph.yaml_lines import parse_yaml


@pytest.fixture
def folder(tmp_path: Path) -> Path:
    return make_folder(tmp_path)


@pytest.fixture
def served(folder: Path) -> Iterator[Served]:
    with serve(folder) as s:
        yield s


# --------------------------------------------------------------------------------- live
def _recv(ws: Any, kind: str, timeout_s: float = 5.0) -> dict[str, Any]:
    deadline = time.monotonic() + timeout_s
    while True:
        left = deadline - time.monotonic()
        assert left > 0, f"no {kind!r} message"
        msg = json.loads(ws.recv(timeout=left))
        if msg["type"] == kind:
            return msg


def test_live_messages_and_commands(served: Served) -> None:
    hub = served.hub
    hub.set_robot_description("<robot name='r'/>")
    hub.set_state("idle")
    hub.set_params({"mood": 0.5}, {"mood": (0.0, 1.0)})
    hub.set_frames({"head_1": [1, 0, 1.6, 0, 0, 0, 1]})
    with served.ws() as ws:
        first = [json.loads(ws.recv(timeout=5)) for _ in range(4)]
        assert first == [
            {"type": "robot_description", "urdf": "<robot name='r'/>"},
            {"type": "state", "state": "idle"},
            {"type": "params", "params": {"mood": 0.5}, "ranges": {"mood": [0.0, 1.0]}},
            {"type": "frames", "frames": {"head_1": [1.0, 0.0, 1.6, 0.0, 0.0, 0.0, 1.0]}},
        ]
        hub.set_state("greet")
        assert _recv(ws, "state") == {"type": "state", "state": "greet"}

        ws.send(json.dumps({"type": "set_param", "name": "mood", "value": 0.8}))
        assert _recv(ws, "param_result") == {"type": "param_result", "name": "mood",
                                             "ok": True, "reason": ""}
        ws.send(json.dumps({"type": "set_param", "name": "mood", "value": 1.5}))
        res = _recv(ws, "param_result")
        assert res["ok"] is False and "1.5" in res["reason"]
        ws.send(json.dumps({"type": "set_param", "name": "mood", "value": "high"}))
        assert _recv(ws, "param_result")["ok"] is False
        ws.send(json.dumps({"type": "move_person", "part": "r_wrist",
                            "position": [0.4, -0.2, 1.2]}))
        ws.send(json.dumps({"type": "move_person", "part": "l_knee", "position": [0, 0, 0]}))
        assert "part" in _recv(ws, "error")["message"]
        ws.send(json.dumps({"type": "move_person", "part": "head", "position": [0, 0]}))
        assert "position" in _recv(ws, "error")["message"]
        ws.send(json.dumps({"type": "event", "name": "wave"}))
        ws.send(json.dumps({"type": "dance"}))
        assert "unknown" in _recv(ws, "error")["message"]
        ws.send("not json")
        assert "JSON" in _recv(ws, "error")["message"]
        ws.send(b"\x00binary")
        assert "text" in _recv(ws, "error")["message"]
        ws.send(json.dumps({"type": "event", "name": "x" * 70_000}))
        assert "too large" in _recv(ws, "error")["message"]
        deadline = time.monotonic() + 5
        while ("event", "wave") not in served.link.calls and time.monotonic() < deadline:
            time.sleep(0.01)
    assert ("set_param", "mood", 0.8) in served.link.calls
    assert ("set_param", "mood", 1.5) in served.link.calls
    assert ("move_person", "r_wrist", (0.4, -0.2, 1.2)) in served.link.calls
    assert ("event", "wave") in served.link.calls
    assert not any(c[0] == "move_person" and c[1] != "r_wrist" for c in served.link.calls)


def test_live_rate_is_limited(served: Served) -> None:
    hub = served.hub
    stop = threading.Event()

    def flood() -> None:
        i = 0
        while not stop.is_set():
            hub.set_joint_states(["a", "b"], [i * 1e-3, 0.0])
            hub.set_frames({"target/x": [i * 1e-3, 0, 0, 0, 0, 0, 1]})
            i += 1
            time.sleep(0.001)

    t = threading.Thread(target=flood, daemon=True)
    t.start()
    counts = {"joint_states": 0, "frames": 0}
    try:
        with served.ws() as ws:
            _recv(ws, "joint_states")
            end = time.monotonic() + 2.0
            while (left := end - time.monotonic()) > 0:
                with contextlib.suppress(TimeoutError):
                    msg = json.loads(ws.recv(timeout=left))
                    counts[msg["type"]] += 1
    finally:
        stop.set()
        t.join(2)
    # Updates arrive about 1000 times a second; at most 30 a second reach the client.
    for kind, n in counts.items():
        assert 20 <= n <= 2 * 31, (kind, n)



# --------------------------------------------------------------------------------- ROS
def _editable(folder: Path) -> dict[str, Any]:
    """wave.yaml with an extra output fed by a constant and an event transition."""
    doc = doc_of(folder)
    doc["graph"]["nodes"].append({"name": "probe_point", "type": "constant",
                                  "position": [1.0, 2.0, 3.0], "ui": {"x": 10, "y": 20}})
    doc["graph"]["nodes"].append({"name": "probe_target", "type": "output",
                                  "inputs": {"target": "probe_point"}})
    idle = doc["machine"]["states"][0]
    assert idle["name"] == "idle"
    idle["transitions"].append({"to": "lower", "event": "editor_test"})
    return doc


@pytest.mark.ros
def test_save_changes_the_running_motion_node(folder: Path, tmp_path: Path) -> None:
    pytest.importorskip("rclpy")
    pytest.importorskip("tf2_msgs.msg")
    from _ros_helpers import Probe, child_env, log_text, spawn_node, stop
    from geometry_msgs.msg import PointStamped
    from sensor_msgs.msg import JointState
    from std_srvs.srv import Trigger

    from motion_graph.ros import qos

    motion_log = tmp_path / "motion.log"
    motion = spawn_node("motion_node", motion_log, "-p", f"behavior:={folder / 'wave.yaml'}",
                        "-p", "control_rate:=50.0", "-p", "autostart:=true",
                        "-p", "require_measured_posture:=false",  # no body here
                        "-p", "publish_robot_description:=true")  # nor a URDF publisher
    editor = subprocess.Popen(
        [sys.executable, "-m", "motion_graph.ros.editor_main", "--port", "0",
         "--behaviors-dir", str(folder), "--log-level", "warning"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=child_env(),
        cwd=REPO, start_new_session=True)
    editor_out: list[str] = []
    probe = Probe("editor_probe")
    overrides: list[PointStamped] = []
    probe.node.create_subscription(PointStamped, "/person_sim/r_wrist", overrides.append,
                                   qos.COMMANDS)
    js_pub = probe.node.create_publisher(JointState, "/joint_states", qos.JOINT_STATES)
    try:
        port = wait_for_port(editor, lines=editor_out)
        s = Served(port, LiveHub(), FakeLink(), folder)
        with s.ws() as ws:
            live: dict[str, dict[str, Any]] = {}
            counts: dict[str, int] = {}

            def pump(cond: Any, timeout_s: float, spin: bool = True) -> bool:
                end = time.monotonic() + timeout_s
                while time.monotonic() < end:
                    if cond():
                        return True
                    if spin:
                        probe.spin_for(0.01)
                    with contextlib.suppress(TimeoutError):
                        msg = json.loads(ws.recv(timeout=0.02))
                        live[msg["type"]] = msg
                        counts[msg["type"]] = counts.get(msg["type"], 0) + 1
                return bool(cond())

            # The running system, live: description, state, parameters, targets on TF.
            assert pump(lambda: "<robot" in live.get("robot_description", {}).get("urdf", "")
                        and live.get("state", {}).get("state") == "idle"
                        and live.get("params", {}).get("params") == {"mood": 0.5}
                        and "target/hand_rest" in live.get("frames", {}).get("frames", {}),
                        30.0), (live.keys(), log_text(motion_log))
            assert live["params"]["ranges"] == {"mood": [0.0, 1.0]}
            assert "target/probe_target" not in live["frames"]["frames"]

            # Parameters through the motion node, with its reasons.
            ws.send(json.dumps({"type": "set_param", "name": "mood", "value": 1.5}))
            assert pump(lambda: "param_result" in live, 10.0)
            assert live.pop("param_result")["ok"] is False
            ws.send(json.dumps({"type": "set_param", "name": "mood", "value": 0.8}))
            assert pump(lambda: "param_result" in live, 10.0)
            assert live.pop("param_result")["ok"] is True
            assert pump(lambda: live["params"]["params"] == {"mood": 0.8}, 10.0)

            # Joint states are passed on at most 30 times a second. Count only once the
            # editor's subscription has matched (discovery takes a while; the motion node's
            # own /joint_states subscription may match first): publish until one comes through.
            warm = JointState(name=["a", "b"], position=[0.0, 0.0])

            def forwarded() -> bool:
                js_pub.publish(warm)
                return counts.get("joint_states", 0) > 0

            assert pump(forwarded, 10.0)
            counts.clear()
            js = JointState(name=["a", "b"], position=[0.1, 0.2])
            end = time.monotonic() + 2.0
            while time.monotonic() < end:
                for _ in range(5):  # faster than the live rate
                    js_pub.publish(js)
                pump(lambda: False, 0.005)
            # Read what the editor sent in that window (it sends joint states only when new
            # ones arrived, so nothing more comes once publishing stops).
            pump(lambda: False, 1.0, spin=False)
            assert 10 <= counts.get("joint_states", 0) <= 62, counts
            assert live["joint_states"]["names"] == ["a", "b"]

            # move_person reaches person_sim's override topic, in the world frame.
            ws.send(json.dumps({"type": "move_person", "part": "r_wrist",
                                "position": [0.4, -0.2, 1.2]}))
            assert pump(lambda: bool(overrides), 10.0)
            assert overrides[-1].header.frame_id == "world"
            assert (overrides[-1].point.x, overrides[-1].point.y, overrides[-1].point.z) == \
                (0.4, -0.2, 1.2)

            # An event the running behaviour does not take changes nothing.
            ws.send(json.dumps({"type": "event", "name": "editor_test"}))
            pump(lambda: False, 1.0)
            assert live["state"]["state"] == "idle"

            # An invalid save: 422, file untouched, the node runs on.
            before = (folder / "wave.yaml").read_bytes()
            bad = _editable(folder)
            bad["graph"]["nodes"][-1]["inputs"]["target"] = "no_such_node"
            status, body, _ = s.request("PUT", "/api/behaviors/wave.yaml", {"document": bad})
            assert status == 422 and any(p["node"] == "probe_target" for p in body["problems"])
            assert (folder / "wave.yaml").read_bytes() == before

            # A valid save: written, hot-reloaded, the new output and transition are live.
            edited = _editable(folder)
            status, body, _ = s.request("PUT", "/api/behaviors/wave.yaml", {"document": edited})
            assert status == 200 and body["reloaded"] is True, body
            assert parse_yaml((folder / "wave.yaml").read_text(), "w").data == edited
            assert pump(lambda: "target/probe_target" in live["frames"]["frames"], 10.0)
            assert live["frames"]["frames"]["target/probe_target"][:3] == \
                pytest.approx([1.0, 2.0, 3.0])
            assert live["params"]["params"] == {"mood": 0.8}  # same default: live value kept
            ws.send(json.dumps({"type": "event", "name": "editor_test"}))
            assert pump(lambda: live["state"]["state"] == "lower", 10.0), live["state"]

            # The motion node checks files itself: a broken file on disk is refused by
            # ~/reload and the running behaviour goes on.
            (folder / "wave.yaml").write_text(yaml.safe_dump({"version": 1, "name": "x"}))
            client = probe.node.create_client(Trigger, "/motion_graph/reload")
            assert client.wait_for_service(timeout_sec=5.0)
            future = client.call_async(Trigger.Request())
            probe.executor.spin_until_future_complete(future, timeout_sec=10.0)
            assert future.done() and future.result().success is False
            assert "graph" in future.result().message
            assert pump(lambda: "target/probe_target" in live["frames"]["frames"], 3.0)
            # ... and so is setting `behavior` to it.
            from rcl_interfaces.srv import SetParameters
            from rclpy.parameter import Parameter

            setter = probe.node.create_client(SetParameters, "/motion_graph/set_parameters")
            assert setter.wait_for_service(timeout_sec=5.0)
            req = SetParameters.Request(parameters=[
                Parameter("behavior", value=str(folder / "wave.yaml")).to_parameter_msg()])
            future = setter.call_async(req)
            probe.executor.spin_until_future_complete(future, timeout_sec=10.0)
            assert future.done()
            result = future.result().results[0]
            assert result.successful is False and "wave.yaml:1:" in result.reason, result
            assert pump(lambda: "target/probe_target" in live["frames"]["frames"], 3.0)

            # Saving another file switches the motion node to it.
            status, body, _ = s.request("PUT", "/api/behaviors/hand_match.yaml",
                                        {"text": (SHIPPED / "hand_match.yaml").read_text()})
            assert status == 200 and body["reloaded"] is True, body
            assert pump(lambda: live["params"]["params"] == {"update_interval": 0.3}
                        and "target/probe_target" not in live["frames"]["frames"], 10.0), live
        assert editor.poll() is None
        assert motion.poll() is None, log_text(motion_log)
    finally:
        probe.close()
        if editor.poll() is None:
            os.killpg(editor.pid, signal.SIGINT)
            try:
                editor.wait(10)
            except subprocess.TimeoutExpired:
                os.killpg(editor.pid, signal.SIGKILL)
                editor.wait(5)
        code = stop(motion)
    assert editor.returncode == 0, "".join(editor_out)
    assert "Traceback" not in "".join(editor_out), "".join(editor_out)
    assert code in (0, -2), log_text(motion_log)
    assert "Traceback" not in log_text(motion_log), log_text(motion_log)


def test_sim_launch_gives_the_editor_its_behaviours_folder(tmp_path: Path) -> None:
    from motion_graph.ros.launch.commands import executable_command
    from motion_graph.ros.launch.parser import load_plan, resolve_launch_file

    file = resolve_launch_file("sim.launch.yaml")
    plan = load_plan(file, {"editor": "true", "behaviors_dir": str(tmp_path)})
    (ed,) = [n for n in plan.nodes if n.executable == "editor"]
    assert ed.args == ["--behaviors-dir", str(tmp_path)]
    assert executable_command(ed.pkg, ed.executable)[1:] == ["-m", "motion_graph.ros.editor_main"]
    (default,) = [n for n in load_plan(file, {"editor": "true"}).nodes if n.executable == "editor"]
    assert default.args == ["--behaviors-dir", ""]  # empty: the package's config/behaviors
    assert not [n for n in load_plan(file, {}).nodes if n.executable == "editor"]

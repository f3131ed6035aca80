"""dynamixel_node over real DDS, through the real dynamixel_sdk, against the bus emulator.

The node runs in its own process; the emulator answers from a thread of the test process,
so every check reads the emulated servos themselves (torque, goal positions, errors).
Covered: torque on activate and off on deactivate, cleanup, SIGTERM, SIGINT and a crash;
SIGHUP and SIGTERM turning torque off within 20 ms; the bus loop's real-time scheduling, or
the warning when it is refused; a stall of the node past the servos' Bus Watchdog shown at
WARN on /diagnostics; commands reaching the servos in ticks; the stale-command hold; an
injected overload on /diagnostics and ~/reboot clearing it; configure failures with
FILE:LINE; and launch/servo.launch.yaml waving the emulated humanoid, then stopping
cleanly. The servo config and the wave are the shipped ones with longer timeouts (see the
fixtures), so a loaded test machine does not turn late replies into failures.
"""

from __future__ import annotations

import math
import os
import re
import shutil
import signal
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

pytest.importorskip("rclpy")
pytest.importorskip("dynamixel_sdk")

from _ros_helpers import PY, REPO, Probe, child_env, log_text, pid_gone, spawn, spawn_node, stop

from motion_graph.bodies.dynamixel import ServoConfig, load_servo_config
from motion_graph.bodies.dynamixel import protocol as p
from motion_graph.ros.entry import STOP_PRIORITY
from motion_graph.testing.dxl_emulator import DxlEmulator

pytestmark = pytest.mark.ros

CONFIG = REPO / "config" / "servos" / "servo_humanoid.yaml"
TPR = 4096 / (2 * math.pi)  # ticks per radian


@pytest.fixture(scope="module")
def probe() -> Iterator[Probe]:
    p = Probe("dynamixel_node_probe")
    yield p
    p.close()


@pytest.fixture(scope="module")
def config_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The shipped servo config, more patient: for a loaded test machine, not a servo bus.

    The SDK's latency timer is 50 ms instead of 1 ms: only the reply timeouts grow (1 ms: a
    reply later than ~4 ms is a timeout), so the emulator's thread answering late does not
    fail the bus. The Bus Watchdog is 500 ms instead of 100 ms, so a node process starved of
    CPU for a moment does not have its servos stop.
    """
    text = CONFIG.read_text(encoding="utf-8")
    slow, n = re.subn(r"latency_timer_ms: 1\b", "latency_timer_ms: 50", text)
    assert n == 1
    slow, n = re.subn(r"watchdog_ms: 100\b", "watchdog_ms: 500", slow)
    assert n == 1
    path = tmp_path_factory.mktemp("servos") / "servo_humanoid.yaml"
    path.write_text(slow, encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def patient_wave(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The shipped wave behaviour, losing the person after 2 s without TF instead of 0.5 s.

    On a loaded test machine the person's TF can lag half a second; the wave must still run.
    """
    text = (REPO / "config" / "behaviors" / "wave.yaml").read_text(encoding="utf-8")
    patient, n = re.subn(r"(part: head, person: nearest, timeout_s: )0\.5", r"\g<1>2.0", text)
    assert n == 1
    path = tmp_path_factory.mktemp("behaviors") / "wave.yaml"
    path.write_text(patient, encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def config(config_file: Path) -> ServoConfig:
    return load_servo_config(config_file)


@pytest.fixture
def emu(config: ServoConfig) -> Iterator[DxlEmulator]:
    with DxlEmulator.from_config(config) as e:
        yield e


def _lifecycle(probe: Probe, command: str) -> str:
    from motion_graph.ros.lifecycle_client import run_command

    return run_command("dynamixel", command, timeout_s=10.0, node=probe.node).label


def _torque(emu: DxlEmulator) -> list[bool]:
    with emu.lock:
        return [s.torque_enabled for s in emu.servos.values()]


def _goals(emu: DxlEmulator) -> dict[int, int]:
    emu.settle()
    with emu.lock:
        return {sid: s.goal_position for sid, s in emu.servos.items()}


def _wait(cond, timeout_s: float) -> bool:  # type: ignore[no-untyped-def]
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(0.02)
    return bool(cond())


def _level(status) -> int:  # type: ignore[no-untyped-def]
    lv = status.level
    return lv[0] if isinstance(lv, bytes) else int(lv)


class _Topics:
    """The newest /joint_states and /diagnostics statuses (by name)."""

    def __init__(self, probe: Probe) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from sensor_msgs.msg import JointState

        from motion_graph.ros import qos

        self.joint_count = 0
        self.q: dict[str, float] = {}
        self.diag_count = 0
        self.status: dict[str, object] = {}
        probe.node.create_subscription(JointState, "/joint_states", self._on_js, qos.JOINT_STATES)
        probe.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag,
                                       qos.EVENTS)

    def _on_js(self, msg) -> None:  # type: ignore[no-untyped-def]
        self.joint_count += 1
        self.q = dict(zip(msg.name, msg.position, strict=True))

    def _on_diag(self, msg) -> None:  # type: ignore[no-untyped-def]
        mine = [s for s in msg.status if s.name.startswith("dynamixel: ")]
        if mine:
            self.diag_count += 1
            self.status = {s.name: s for s in mine}

    def values(self, name: str) -> dict[str, str]:
        st = self.status[name]
        return {kv.key: kv.value for kv in st.values}  # type: ignore[attr-defined]


def _publisher(probe: Probe):  # type: ignore[no-untyped-def]
    from sensor_msgs.msg import JointState

    from motion_graph.ros import qos

    pub = probe.node.create_publisher(JointState, "/joint_commands", qos.COMMANDS)

    def send(names: list[str], q: list[float], seconds: float) -> None:
        msg = JointState(name=names, position=q)
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            pub.publish(msg)
            probe.spin_for(0.02)

    return send


def test_lifecycle_turns_torque_on_and_off_commands_reach_the_servos(
    probe: Probe, emu: DxlEmulator, config_file: Path, tmp_path: Path
) -> None:
    topics = _Topics(probe)
    send = _publisher(probe)
    log = tmp_path / "dynamixel.log"
    proc = spawn_node("dynamixel_node", log, "-p", f"config:={config_file}",
                      "-p", f"port:={emu.port}")
    try:
        assert _lifecycle(probe, "configure") == "inactive", log_text(log)
        assert _torque(emu) == [False] * 8
        # Inactive: measured and published, torque off; commands do not move anything.
        assert probe.spin_until(lambda: topics.joint_count > 5, 5.0), log_text(log)
        assert set(topics.q) == {"r_sho_pitch", "l_sho_pitch", "r_sho_roll", "l_sho_roll",
                                 "r_el", "l_el", "head_pan", "head_tilt"}
        send(["r_sho_pitch"], [0.5], 0.3)
        assert _goals(emu)[1] == 2048 and _torque(emu) == [False] * 8

        emu.move(1, 2100)  # moved by hand while limp: activation must start from here
        probe.spin_for(0.1)
        assert _lifecycle(probe, "activate") == "active"
        assert _torque(emu) == [True] * 8
        assert _goals(emu)[1] == 2100  # goal := measured position; no jump

        # Commands by name; the config maps them to ticks (offset 2048, direction +-1).
        send(["r_sho_pitch", "l_sho_pitch", "head_tilt", "not_a_joint"],
             [0.5, 0.5, -0.3, 1.0], 1.0)
        expected = {1: round(2048 + 0.5 * TPR), 2: round(2048 - 0.5 * TPR),
                    8: round(2048 - 0.3 * TPR)}
        assert _wait(lambda: all(_goals(emu)[i] == t for i, t in expected.items()), 3.0), (
            f"{_goals(emu)} != {expected}\n{log_text(log)}"
        )
        assert {i: _goals(emu)[i] for i in (3, 4, 5, 6, 7)} == dict.fromkeys((3, 4, 5, 6, 7),
                                                                             2048)
        assert probe.spin_until(lambda: abs(topics.q["r_sho_pitch"] - 0.5) < 0.01, 3.0)
        assert abs(topics.q["l_sho_pitch"] - 0.5) < 0.01

        # Commands stop: after the config's command timeout (0.5 s) the driver holds.
        stale = "dynamixel: bus"
        assert probe.spin_until(
            lambda: stale in topics.status
            and topics.values(stale)["commands stale"] == "True", 4.0), log_text(log)
        assert _goals(emu)[1] == expected[1]

        assert _lifecycle(probe, "deactivate") == "inactive"
        assert _torque(emu) == [False] * 8
        assert _lifecycle(probe, "activate") == "active"
        assert _torque(emu) == [True] * 8
        assert _lifecycle(probe, "deactivate") == "inactive"
        assert _lifecycle(probe, "cleanup") == "unconfigured"
        assert _torque(emu) == [False] * 8
        assert _lifecycle(probe, "configure") == "inactive"  # the port opens again
        assert _lifecycle(probe, "activate") == "active"
        assert _torque(emu) == [True] * 8

        os.kill(proc.pid, signal.SIGTERM)
        code = proc.wait(10.0)
    finally:
        stop(proc)
    assert code == 0, log_text(log)
    assert _torque(emu) == [False] * 8
    text = log_text(log)
    assert "holding the measured posture" in text
    assert "shut down: torque off, port closed" in text


def test_overload_is_reported_and_cleared_by_reboot(
    probe: Probe, emu: DxlEmulator, config_file: Path, tmp_path: Path
) -> None:
    from std_srvs.srv import Trigger

    topics = _Topics(probe)
    log = tmp_path / "dynamixel.log"
    proc = spawn_node("dynamixel_node", log, "-p", f"config:={config_file}",
                      "-p", f"port:={emu.port}", "-p", "autostart:=true",
                      "-p", "diagnostics_period_s:=0.2")
    name = "dynamixel: r_el (id 5)"
    try:
        assert probe.spin_until(lambda: name in topics.status
                                and _level(topics.status[name]) == 0, 15.0), log_text(log)
        assert _torque(emu) == [True] * 8
        v = topics.values(name)
        assert v["temperature"].endswith("degC") and v["input voltage"] == "12.0 V"
        assert v["timeouts"] == "0" and v["error overload"] == "False"

        emu.inject_hardware_error(5, "overload")
        assert probe.spin_until(lambda: _level(topics.status[name]) == 2, 5.0), log_text(log)
        st = topics.status[name]
        assert "overload" in st.message  # type: ignore[attr-defined]
        v = topics.values(name)
        assert v["error overload"] == "True" and v["error overheating"] == "False"
        assert v["hardware errors"] == "overload"
        assert _level(topics.status["dynamixel: bus"]) == 2  # the body holds
        assert not emu.servo(5).torque_enabled  # the servo's own Shutdown
        assert emu.servo(5).reboots == 0  # never rebooted unasked

        client = probe.node.create_client(Trigger, "/dynamixel/reboot")
        assert client.wait_for_service(timeout_sec=5.0)
        future = client.call_async(Trigger.Request())
        assert probe.spin_until(future.done, 10.0)
        result = future.result()
        assert result.success, result.message
        assert "r_el (id 5)" in result.message
        assert emu.servo(5).reboots == 1
        assert probe.spin_until(lambda: _level(topics.status[name]) == 0, 5.0), log_text(log)
        assert _torque(emu) == [True] * 8  # re-enabled at its measured position
        assert _level(topics.status["dynamixel: bus"]) == 0

        # A servo the driver gave up on (silent twice) that hears again before its next
        # ping still gets torque off at shutdown.
        silent = "dynamixel: r_sho_roll (id 3)"
        emu.disconnect(3)
        assert probe.spin_until(lambda: topics.values(silent)["online"] == "False", 5.0)
        assert _level(topics.status[silent]) == 2
        emu.reconnect(3)
    finally:
        code = stop(proc)  # SIGINT
    assert code == 0, log_text(log)
    assert _torque(emu) == [False] * 8
    assert "hardware error overload" in log_text(log)


CRASHING_NODE = """\
import sys
import motion_graph.ros.dynamixel_node as m

cycle = m.DynamixelNode._cycle
def crash_when_commanded(self):
    cycle(self)
    if self.commands_received:
        raise RuntimeError("injected failure")
m.DynamixelNode._cycle = crash_when_commanded
sys.exit(m.main(sys.argv))
"""


def test_a_fatal_error_turns_torque_off(
    probe: Probe, emu: DxlEmulator, config_file: Path, tmp_path: Path
) -> None:
    send = _publisher(probe)
    log = tmp_path / "dynamixel.log"
    proc = spawn(["-c", CRASHING_NODE, "--ros-args", "-p", f"config:={config_file}",
                  "-p", f"port:={emu.port}", "-p", "autostart:=true"], log)
    try:
        assert _wait(lambda: _torque(emu) == [True] * 8, 15.0), log_text(log)
        end = time.monotonic() + 15.0  # the cycle after the first command raises
        while proc.poll() is None and time.monotonic() < end:
            send(["r_el"], [0.3], 0.1)
        code = proc.wait(5.0)
    finally:
        stop(proc)
    text = log_text(log)
    assert code == 1 and "RuntimeError: injected failure" in text, text
    assert _torque(emu) == [False] * 8
    assert "shut down: torque off, port closed" in text


def test_configure_failures_name_the_file_line_and_port(
    probe: Probe, emu: DxlEmulator, config_file: Path, tmp_path: Path
) -> None:
    from motion_graph.ros.lifecycle_client import LifecycleError

    good = config_file.read_text(encoding="utf-8")
    lines = good.splitlines()
    bad_line = next(i for i, t in enumerate(lines) if "model: XL430-W250" in t) + 1
    cfg = tmp_path / "servos.yaml"
    cfg.write_text(good.replace("model: XL430-W250", "model: XL999", 1), encoding="utf-8")
    log = tmp_path / "dynamixel.log"
    proc = spawn_node("dynamixel_node", log, "-p", f"config:={cfg}")
    try:
        with pytest.raises(LifecycleError, match="configure failed; it is unconfigured"):
            _lifecycle(probe, "configure")
        assert re.search(rf"configure failed: {re.escape(str(cfg))}:{bad_line}: .*XL999",
                         log_text(log)), log_text(log)
        cfg.write_text(good.replace("/dev/ttyUSB0", str(tmp_path / "no_such_port"), 1),
                       encoding="utf-8")
        with pytest.raises(LifecycleError, match="configure failed"):
            _lifecycle(probe, "configure")
        assert "no_such_port" in log_text(log)
        cfg.write_text(good.replace("/dev/ttyUSB0", emu.port, 1), encoding="utf-8")
        assert _lifecycle(probe, "configure") == "inactive", log_text(log)
        assert _torque(emu) == [False] * 8
    finally:
        code = stop(proc)
    assert code == 0, log_text(log)


def test_servo_launch_plan() -> None:
    from motion_graph.ros.launch.parser import load_plan

    plan = load_plan(REPO / "launch" / "servo.launch.yaml", {"port": "/dev/ttyDXL"})
    nodes = {n.name: n for n in plan.nodes}
    assert [n.name for n in plan.nodes] == ["dynamixel", "person_sim", "motion_graph"]
    dxl, motion = nodes["dynamixel"], nodes["motion_graph"]
    assert dxl.executable == "dynamixel_node" and dxl.autostart and motion.autostart
    assert dxl.params["port"] == "/dev/ttyDXL" and dxl.params["rate"] == 100.0
    assert Path(dxl.params["config"]) == CONFIG
    assert Path(motion.params["urdf"]).name == "servo_humanoid.urdf"
    assert Path(motion.params["part_map"]).name == "servo_humanoid.yaml"
    assert motion.params["behavior"] == "wave"
    # launch_ros reads each substituted value as YAML and refuses what is not a scalar or a
    # list (an empty string reads as null): every default must survive a real ros2 launch.
    for node in load_plan(REPO / "launch" / "servo.launch.yaml").nodes:
        for name, value in node.params.items():
            assert value not in ("", None), f"{node.name}.{name} is empty"


def test_servo_launch_waves_the_emulated_humanoid_and_stops_cleanly(
    probe: Probe, emu: DxlEmulator, config_file: Path, patient_wave: Path, tmp_path: Path
) -> None:
    from std_msgs.msg import String

    from motion_graph.ros import qos

    states: list[str] = []
    probe.node.create_subscription(String, "/motion_graph/state",
                                   lambda m: states.append(m.data), qos.LATCHED)
    log = tmp_path / "launch.log"
    proc = spawn(["-m", "motion_graph.cli", "launch", "launch/servo.launch.yaml",
                  f"port:={emu.port}", f"servo_config:={config_file}",
                  f"behavior:={patient_wave}", "person:=sweep",
                  "--sigint-timeout", "5"], log)
    try:
        # The latched state topic gives a late subscriber the newest state; the log has all.
        assert probe.spin_until(lambda: {"wave_out", "wave_in"} & set(states), 40.0), (
            f"{states}\n{log_text(log)}"
        )
        assert _wait(lambda: "state greet -> wave_out" in log_text(log), 5.0), log_text(log)
        text = log_text(log)
        assert "[launch] dynamixel: active (autostart)" in text, text
        assert "state idle -> greet" in text, text
        assert _torque(emu) == [True] * 8
        # The right arm (servos 1, 3, 5) is raised to wave: its goals move a long way.
        def goal_ticks() -> dict[int, list[int]]:
            with emu.lock:
                return {sid: [g.tick for g in emu.servo(sid).goal_writes] for sid in (1, 3, 5)}

        def raised() -> bool:
            t = goal_ticks()
            return all(len(v) > 20 for v in t.values()) and max(t[1]) - min(t[1]) > 300

        assert _wait(raised, 15.0), (  # > 0.46 rad of shoulder pitch
            f"{goal_ticks()}\nwatchdog trips {emu.servo(1).watchdog_trips}\n{log_text(log)}"
        )
        text = log_text(log)
        pids = [int(p) for p in re.findall(r"\[launch\] started \S+ \(pid (\d+)\)", text)]
        assert len(pids) == 3, text
        os.kill(proc.pid, signal.SIGINT)
        code = proc.wait(20.0)
    finally:
        stop(proc)
    text = log_text(log)
    assert _torque(emu) == [False] * 8
    assert "[dynamixel] " in text and "torque off, port closed" in text
    assert re.search(r"\[launch\] dynamixel \(pid \d+\) exited cleanly", text), text
    assert re.search(r"\[launch\] motion_graph \(pid \d+\) exited cleanly", text), text
    # person_sim, rarely, ignores SIGINT/SIGTERM on a loaded machine (not this node's doing):
    # the runner then kills it and exits 1; that is the only failure accepted here.
    failures = re.findall(r"\[launch\] failed: (.*)", text)
    assert code == 0 or failures == ["person_sim had to be killed (SIGKILL)"], text
    assert _wait(lambda: all(pid_gone(p) for p in pids), 5.0), f"left behind: {pids}\n{text}"


# ------------------------------------------------------------------ signals, scheduling, stalls


def _node_args(config_file: Path, emu: DxlEmulator, *more: str) -> list[str]:
    return ["-m", "motion_graph.ros.dynamixel_node", "--ros-args", "-p", f"config:={config_file}",
            "-p", f"port:={emu.port}", "-p", "autostart:=true", *more]


def _spawn_with(prefix: list[str], args: list[str], log: Path) -> subprocess.Popen[bytes]:
    """As ``spawn``, with a command in front of python (e.g. setpriv)."""
    with log.open("wb") as fh:
        return subprocess.Popen([*prefix, PY, *args], stdout=fh, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, env=child_env(), cwd=REPO,
                                start_new_session=True)


def _torque_off_times(emu: DxlEmulator, since: float) -> list[float]:
    return [r.t_s for r in emu.instructions()
            if r.instruction == p.INST_SYNC_WRITE and r.params[:2] == bytes((64, 0))
            and r.t_s >= since]


@pytest.mark.parametrize("sig", [signal.SIGHUP, signal.SIGTERM], ids=["SIGHUP", "SIGTERM"])
def test_hangup_and_terminate_turn_torque_off_within_20_ms(
    emu: DxlEmulator, config_file: Path, tmp_path: Path, sig: signal.Signals
) -> None:
    log = tmp_path / "dynamixel.log"
    proc = spawn(_node_args(config_file, emu), log)
    try:
        assert _wait(lambda: _torque(emu) == [True] * 8, 15.0), log_text(log)
        time.sleep(0.5)
        t0 = time.monotonic()  # the same clock as the emulator's records, across processes
        os.kill(proc.pid, sig)
        code = proc.wait(10.0)
    finally:
        stop(proc)
    offs = _torque_off_times(emu, t0)
    assert offs, log_text(log)
    assert (offs[0] - t0) * 1000.0 <= 20.0, f"torque off after {(offs[0] - t0) * 1000:.1f} ms"
    assert _torque(emu) == [False] * 8 and code == 0, log_text(log)
    assert "shut down: torque off, port closed" in log_text(log)


@pytest.mark.parametrize("capable", [True, False], ids=["as-started", "without-CAP_SYS_NICE"])
def test_the_bus_loop_runs_real_time_or_says_why_not(
    probe: Probe, emu: DxlEmulator, config_file: Path, tmp_path: Path, capable: bool
) -> None:
    prefix: list[str] = []
    if not capable:
        if shutil.which("setpriv") is None:
            pytest.skip("setpriv (util-linux) is not installed")
        prefix = ["setpriv", "--inh-caps", "-sys_nice", "--bounding-set", "-sys_nice"]
    topics = _Topics(probe)
    log = tmp_path / "dynamixel.log"
    proc = _spawn_with(prefix, _node_args(config_file, emu, "-p", "diagnostics_period_s:=0.2"),
                       log)
    bus = "dynamixel: bus"
    try:
        assert probe.spin_until(lambda: bus in topics.status, 15.0), log_text(log)
        fifo = []
        for tid in os.listdir(f"/proc/{proc.pid}/task"):
            stat = Path(f"/proc/{proc.pid}/task/{tid}/stat").read_text()
            fields = stat.rsplit(")", 1)[1].split()
            if int(fields[38]) == os.SCHED_FIFO:  # field 41: policy; 40: rt_priority
                fifo.append(int(fields[37]))
        text = log_text(log)
        if "bus loop at SCHED_FIFO 50" in text:
            # the bus thread, and the thread that turns torque off on a signal
            # (entry.STOP_PRIORITY); nothing else
            assert capable and sorted(fifo) == [50, STOP_PRIORITY], (fifo, text)
        else:
            assert not fifo and "SCHED_FIFO 50 was refused" in text, text
            assert "bus loop runs at normal scheduling" in topics.values(bus)["warnings"]
        assert _torque(emu) == [True] * 8  # it drives either way
    finally:
        code = stop(proc)
    assert code == 0, log_text(log)


def test_a_stalled_driver_shows_the_watchdog_firing_on_diagnostics(
    probe: Probe, emu: DxlEmulator, config_file: Path, tmp_path: Path
) -> None:
    topics = _Topics(probe)
    send = _publisher(probe)
    log = tmp_path / "dynamixel.log"
    proc = spawn(_node_args(config_file, emu, "-p", "diagnostics_period_s:=0.2"), log)
    servo, bus = "dynamixel: r_el (id 5)", "dynamixel: bus"
    try:
        assert probe.spin_until(lambda: servo in topics.status
                                and _level(topics.status[servo]) == 0, 15.0), log_text(log)
        send(["r_el"], [0.2], 0.5)  # driving
        os.kill(proc.pid, signal.SIGSTOP)  # the whole driver stalls ...
        time.sleep(1.0)  # ... for twice the fixture's 500 ms watchdog
        with emu.lock:
            fired = [s.watchdog_error for s in emu.servos.values()]
        os.kill(proc.pid, signal.SIGCONT)
        assert fired == [True] * 8  # every servo stopped
        end = time.monotonic() + 5.0
        while time.monotonic() < end and not (
            _level(topics.status[servo]) == 1 and _level(topics.status[bus]) == 1
        ):
            send(["r_el"], [0.2], 0.1)  # still driving: the bus is not idle
        st = topics.status[servo]
        assert _level(st) == 1 and _level(topics.status[bus]) == 1, log_text(log)
        assert re.search(r"watchdog \(500 ms\) fired after a \d+ ms stall", st.message), (
            st.message  # type: ignore[attr-defined]
        )
        assert topics.values(servo)["bus watchdog fired"] == "True"
        message = topics.status[bus].message  # type: ignore[attr-defined]
        assert "bus watchdog (500 ms) fired on r_sho_pitch (id 1)" in message, message
        stall = re.search(r"after a (\d+) ms stall of this driver", message)
        assert stall is not None and int(stall[1]) >= 900, message
        with emu.lock:
            assert not any(s.watchdog_error for s in emu.servos.values())
            assert all(s.torque_enabled for s in emu.servos.values())
    finally:
        code = stop(proc)
    assert code == 0, log_text(log)
    assert "bus watchdog (500 ms) fired" in log_text(log)


def _servo_names(config: ServoConfig) -> dict[int, str]:
    """Servo ID -> its status name on /diagnostics."""
    return {j.id: f"dynamixel: {j.name} (id {j.id})" for j in config.joints}


def test_every_fault_counter_of_the_driver_is_a_key_on_diagnostics(
    probe: Probe, emu: DxlEmulator, config: ServoConfig, config_file: Path, tmp_path: Path
) -> None:
    topics = _Topics(probe)
    log = tmp_path / "dynamixel.log"
    proc = spawn(_node_args(config_file, emu, "-p", "diagnostics_period_s:=0.2"), log)
    bus, servos = "dynamixel: bus", _servo_names(config)
    counters = ("bad blocks", "suspect reads", "watchdog firings")
    try:
        assert probe.spin_until(lambda: set(servos.values()) <= set(topics.status)
                                and _torque(emu) == [True] * 8, 15.0), log_text(log)
        v = topics.values(bus)
        assert v["read"] == "fast sync read", v  # so that a block can be garbled
        assert {k: v[k] for k in counters} == dict.fromkeys(counters, "0"), v
        assert float(v["longest stall [ms]"]) >= 0.0, v
        for name in servos.values():
            assert {k: topics.values(name)[k] for k in counters} == dict.fromkeys(counters, "0")

        # A middle block of a Fast Sync Read garbled (the packet's own CRC still valid) ...
        emu.garble_fast_block(4)
        assert probe.spin_until(lambda: topics.values(servos[4])["bad blocks"] == "1"
                                and topics.values(bus)["bad blocks"] == "1", 5.0), (
            topics.values(servos[4]), log_text(log))
        # ... and a reading implying an impossible speed (1500 ticks, 2.3 rad, in a cycle).
        emu.glitch_reading(6, 1500)
        assert probe.spin_until(lambda: topics.values(servos[6])["suspect reads"] != "0"
                                and topics.values(bus)["suspect reads"] != "0", 5.0), (
            topics.values(servos[6]), log_text(log))
        assert int(topics.values(bus)["suspect reads"]) == sum(
            int(topics.values(n)["suspect reads"]) for n in servos.values())
        assert all(topics.values(servos[i])["bad blocks"] == "0" for i in servos if i != 4)
        assert topics.values(bus)["watchdog firings"] == "0"
    finally:
        code = stop(proc)
    assert code == 0, log_text(log)


def test_a_watchdog_firing_on_an_idle_bus_shows_at_warn_with_the_servos_and_the_stall(
    probe: Probe, emu: DxlEmulator, config: ServoConfig, config_file: Path, tmp_path: Path
) -> None:
    topics = _Topics(probe)
    log = tmp_path / "dynamixel.log"
    proc = spawn(_node_args(config_file, emu, "-p", "diagnostics_period_s:=0.2"), log)
    bus, servos = "dynamixel: bus", _servo_names(config)
    try:
        # Active and idle: no command ever came, so the driver holds the measured posture.
        assert probe.spin_until(lambda: bus in topics.status
                                and topics.values(bus)["commands stale"] == "True"
                                and _torque(emu) == [True] * 8, 15.0), log_text(log)
        assert _level(topics.status[bus]) == 0, topics.values(bus)
        os.kill(proc.pid, signal.SIGSTOP)  # the driver stalls ...
        time.sleep(1.0)  # ... for twice the fixture's 500 ms watchdog
        with emu.lock:
            fired = [s.watchdog_error for s in emu.servos.values()]
        os.kill(proc.pid, signal.SIGCONT)
        assert fired == [True] * 8  # every servo stopped

        assert probe.spin_until(lambda: _level(topics.status[bus]) == 1, 5.0), (
            topics.values(bus), log_text(log))
        message = topics.status[bus].message  # type: ignore[attr-defined]
        v = topics.values(bus)
        assert v["commands stale"] == "True", v  # still idle: nothing was sent
        stall = re.search(r"^bus watchdog \(500 ms\) fired on .* after a (\d+) ms stall of "
                          r"this driver", message)
        assert stall is not None and int(stall[1]) >= 900, message
        for j in config.joints:  # every servo affected is named
            assert f"{j.name} (id {j.id})" in v["warnings"], v["warnings"]
        assert v["watchdog firings"] == "8" and float(v["longest stall [ms]"]) >= 900.0, v
        for name in servos.values():  # the same array: each servo at WARN, with the stall
            assert _level(topics.status[name]) == 1, name
            assert topics.values(name)["watchdog firings"] == "1"
            assert re.search(r"fired after a \d+ ms stall",
                             topics.status[name].message)  # type: ignore[attr-defined]
        with emu.lock:  # recovered: cleared, torque on, holding
            assert not any(s.watchdog_error for s in emu.servos.values())
            assert all(s.torque_enabled for s in emu.servos.values())
        # The fault is reported for faults.EVENT_REPORT_S (5 s), then the idle bus is OK again.
        assert probe.spin_until(lambda: _level(topics.status[bus]) == 0, 10.0), (
            topics.values(bus))
        assert topics.values(bus)["watchdog firings"] == "8"
    finally:
        code = stop(proc)
    assert code == 0, log_text(log)
    assert "bus watchdog (500 ms) fired" in log_text(log)

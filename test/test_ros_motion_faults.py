"""motion_node under load and faults, over real DDS, each node in its own process.

* TF read late under load: a person flooded on /tf at 2 kHz while the node runs at 200 Hz;
  the ``target/look_at_hand`` frame it publishes (a copy of the person's wrist) must come
  from a wrist transform at most 0.1 s older than the target's stamp, and the control loop
  must keep its deadlines (``/diagnostics``).
* No jump on activate: with ``require_measured_posture`` (the default) activate fails with a
  logged reason while no ``/joint_states`` came, and starts from the measured posture once
  one did.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rclpy")
pytest.importorskip("tf2_msgs.msg")

from _deadlines import allowed_missed, read_reference, reference_script
from _ros_helpers import REPO, Probe, assert_clean_exit, log_text, spawn, spawn_node, stop
from _tf_flood import sent_time

pytestmark = pytest.mark.ros

NODE = "motion_graph"
FLOOD_HZ = 2000.0
RATE_HZ = 200.0
PRIORITY = 60
WINDOW_S = 8.0
MAX_MISSED = 0.01
AGE_MAX = "person input age max [ms]"


class _Diagnostics:
    """The motion node's /diagnostics values, one dict per message."""

    def __init__(self, probe: Probe) -> None:
        from diagnostic_msgs.msg import DiagnosticArray

        from motion_graph.ros import qos

        self.windows: list[dict[str, str]] = []
        self.arrivals: list[float] = []  # time.monotonic() of each window
        probe.node.create_subscription(DiagnosticArray, "/diagnostics", self._on, qos.EVENTS)

    def _on(self, msg) -> None:
        for s in msg.status:
            if "motion engine" in s.name:
                self.windows.append({kv.key: kv.value for kv in s.values})
                self.arrivals.append(time.monotonic())

    def active(self) -> list[dict[str, str]]:
        return [w for w in self.windows if w.get("lifecycle") == "active"]


def test_person_tf_is_fresh_under_a_2khz_flood(tmp_path: Path) -> None:
    from visualization_msgs.msg import MarkerArray

    from motion_graph.ros import qos

    log = tmp_path / "motion_node.log"
    flood_log = tmp_path / "flood.log"
    # realtime_priority 60: the node under test is the machine's top control loop (other
    # motion nodes started here by other test runs use the default 50; an equal SCHED_FIFO
    # priority does not preempt).
    proc = spawn_node("motion_node", log, "-p", "behavior:=hand_match",
                      "-p", f"control_rate:={RATE_HZ}", "-p", "autostart:=true",
                      "-p", "require_measured_posture:=false",
                      "-p", f"realtime_priority:={PRIORITY}")
    probe = Probe("tf_load_probe")
    flood = reference = None
    reference_log = tmp_path / "reference.log"
    # (stamp, x) of the wrist target in the node's markers (10 Hz): the probe stays off /tf,
    # so the flood loads only the node.
    targets: list[tuple[float, float]] = []

    def on_markers(msg) -> None:
        for m in msg.markers:
            # a valid target is drawn opaque; an invalid one (the wrist lost) grey, translucent
            if m.ns == "targets" and m.text == "look_at_hand" and m.color.a > 0.9:
                stamp = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
                targets.append((stamp, m.pose.position.x))

    try:
        diags = _Diagnostics(probe)
        probe.node.create_subscription(MarkerArray, "/motion_graph/markers", on_markers,
                                       qos.EVENTS)
        assert probe.spin_until(lambda: bool(diags.active()), 30.0), log_text(log)
        t0 = time.time()
        flood = spawn([str(REPO / "test" / "_tf_flood.py"), str(FLOOD_HZ), repr(t0), "14"],
                      flood_log)
        assert probe.spin_until(lambda: len(targets) > 0, 15.0), (
            "no look_at_hand target", log_text(log), log_text(flood_log))
        probe.spin_for(2.0)  # warm-up
        first_window = len(diags.windows)
        targets.clear()
        # The host's own share of late wake-ups over the same seconds (see _deadlines).
        reference = spawn([str(reference_script()), repr(1.0 / RATE_HZ), str(PRIORITY),
                           repr(WINDOW_S)], reference_log)
        probe.spin_for(WINDOW_S)
        samples = list(targets)
        timed = [(t, w) for t, w in zip(diags.arrivals[first_window:],
                                        diags.windows[first_window:], strict=True)
                 if w.get("lifecycle") == "active"]
        windows = [w for _, w in timed]
        assert flood.poll() is None, log_text(flood_log)
        reference.wait(10.0)
    finally:
        if flood is not None:
            stop(flood)
        if reference is not None:
            stop(reference)
        probe.close()
        code = stop(proc)
    sent = log_text(flood_log)
    host = read_reference(log_text(reference_log))
    assert len(samples) >= 50, (len(samples), sent)  # 10 Hz markers for 8 s
    lags = np.array([stamp - sent_time(x, stamp, t0) for stamp, x in samples])
    assert len(timed) >= 6, timed
    span_s = sum(float(w["window [s]"]) for w in windows[1:])  # the node's own clock
    ticks = sum(int(w["ticks in window"]) for w in windows[1:])
    missed = sum(int(w["missed deadlines in window"]) for w in windows[1:])
    summary = (f"lag median {np.median(lags) * 1e3:.1f} ms, p99 {np.percentile(lags, 99) * 1e3:.1f}"
               f" ms, max {lags.max() * 1e3:.1f} ms over {len(lags)} targets; {missed}/{ticks}"
               f" missed deadlines (a bare loop beside it: {host.late}/{host.ticks});"
               f" flood: {sent.strip()}; per window (person age max [ms],"
               f" tick mean [us], tick max [us]): "
               f"{[(w[AGE_MAX], w['tick mean [us]'], w['tick max [us]']) for w in windows]}")
    print(summary)
    assert lags.min() > -0.005, summary  # a target cannot precede the wrist it copies
    assert lags.max() < 0.1, summary
    assert np.median(lags) < 0.025, summary
    # The control loop kept its rate: at most 1 % of the ticks late (started more than 1.5
    # periods after the previous one) on top of what the host did to a bare loop beside it
    # (0 on a quiet host), whatever else the machine runs.
    allowed = allowed_missed(ticks, MAX_MISSED, host)
    assert ticks >= RATE_HZ * span_s - allowed, summary
    assert missed <= allowed, summary
    assert_clean_exit(code, log)


def test_activate_needs_a_measured_posture(tmp_path: Path) -> None:
    from sensor_msgs.msg import JointState

    from motion_graph.resources import character_part_map, character_urdf
    from motion_graph.robot import load_robot
    from motion_graph.ros import qos
    from motion_graph.ros.lifecycle_client import LifecycleError, run_command

    robot, part_map = load_robot(character_urdf(), character_part_map())
    names = tuple(robot.joint_names)
    rest = np.asarray(part_map.rest_q)
    # Every joint 0.25 rad from rest (inside the limits): a start from rest would be a jump.
    q_meas = np.clip(rest + 0.25, robot.lower, robot.upper)
    q_meas = np.where(np.abs(q_meas - rest) < 0.2, np.clip(rest - 0.25, robot.lower,
                                                           robot.upper), q_meas)
    moved = np.abs(q_meas - rest) >= 0.2
    assert moved.sum() >= len(names) // 2
    log = tmp_path / "motion_node.log"
    proc = spawn_node("motion_node", log, "-p", "behavior:=wave", "-p", "control_rate:=100.0",
                      "-p", "measured_posture_timeout_s:=1.0")
    probe = Probe("posture_probe")
    first: list[dict[str, float]] = []
    try:
        probe.node.create_subscription(
            JointState, "/joint_commands",
            lambda m: first.append(dict(zip(m.name, m.position, strict=True))), qos.COMMANDS)
        js_pub = probe.node.create_publisher(JointState, "/joint_states", qos.JOINT_STATES)

        def lifecycle(command: str) -> str:
            return run_command(NODE, command, timeout_s=15.0, node=probe.node).label

        assert lifecycle("configure") == "inactive"
        # Nothing measured yet: activate fails, says why, commands nothing.
        t0 = time.monotonic()
        with pytest.raises(LifecycleError):
            lifecycle("activate")
        assert time.monotonic() - t0 >= 0.9  # it waited measured_posture_timeout_s
        assert probe.spin_until(lambda: "activate failed: no /joint_states" in log_text(log),
                                5.0), log_text(log)
        assert lifecycle("get") == "inactive"
        probe.spin_for(0.3)
        assert not first, "commands while not active"
        # Joint states of other joints only do not count either.
        js_pub.publish(JointState(name=["not_a_joint"], position=[0.0]))
        with pytest.raises(LifecycleError):
            lifecycle("activate")
        # Measured: activate starts there, the first command is the measured posture.
        assert probe.spin_until(lambda: js_pub.get_subscription_count() > 0, 5.0)
        js = JointState(name=list(names), position=[float(v) for v in q_meas])
        for _ in range(5):
            js_pub.publish(js)
            probe.spin_for(0.02)
        assert lifecycle("activate") == "active"
        assert probe.spin_until(lambda: len(first) >= 3, 5.0), log_text(log)
        q_first = np.array([first[0][n] for n in names])
        assert np.abs(q_first - q_meas).max() < 0.02, (q_first - q_meas)
        assert "starting from the measured /joint_states" in log_text(log)
        assert proc.poll() is None, log_text(log)
    finally:
        probe.close()
        code = stop(proc)
    assert_clean_exit(code, log)


def test_body_and_motion_node_restarts(tmp_path: Path) -> None:
    """sim_node killed mid-wave and restarted; then motion_node killed and restarted."""
    import signal

    from sensor_msgs.msg import JointState
    from std_msgs.msg import String
    from tf2_msgs.msg import TFMessage

    from motion_graph.geometry import Pose
    from motion_graph.resources import character_part_map, character_urdf
    from motion_graph.robot import load_robot
    from motion_graph.ros import qos
    from motion_graph.ros.conversions import pose_to_transform_msg

    robot, part_map = load_robot(character_urdf(), character_part_map())
    names = tuple(robot.joint_names)
    rest = np.asarray(part_map.rest_q)
    logs = {k: tmp_path / f"{k}_{{}}.log" for k in ("sim", "motion")}
    starts = {"sim": 0, "motion": 0}

    def start(kind: str):
        starts[kind] += 1
        log = Path(str(logs[kind]).format(starts[kind]))
        if kind == "sim":
            return log, spawn_node("sim_node", log, "-p", "body:=kinematic",
                                   "-p", "publish_tf:=false", "-p", "autostart:=true")
        return log, spawn_node("motion_node", log, "-p", "behavior:=wave",
                               "-p", "control_rate:=100.0", "-p", "autostart:=true")

    js: list[tuple[float, np.ndarray]] = []
    cmds: list[tuple[float, np.ndarray]] = []
    states: list[str] = []
    probe = Probe("faults_probe")
    probe.node.create_subscription(
        JointState, "/joint_states",
        lambda m: js.append((_stamp(m), _by_name(m, names))), qos.JOINT_STATES)
    probe.node.create_subscription(
        JointState, "/joint_commands",
        lambda m: cmds.append((_stamp(m), _by_name(m, names))), qos.COMMANDS)
    probe.node.create_subscription(String, "/motion_graph/state",
                                   lambda m: states.append(m.data), qos.LATCHED)
    tf_pub = probe.node.create_publisher(TFMessage, "/tf", qos.TF)

    def spin(seconds: float, cond=lambda: False) -> bool:
        """Spin, publishing a person's head in front of the robot at 20 Hz."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            stamp = probe.node.get_clock().now().to_msg()
            tf_pub.publish(TFMessage(transforms=[pose_to_transform_msg(
                Pose(np.array([0.9, 0.0, 1.6]), np.eye(3)), "world", "head_1", stamp)]))
            probe.spin_for(0.05)
            if cond():
                return True
        return cond()

    def waving() -> bool:
        return bool(states) and states[-1] in ("wave_out", "wave_in")

    def first_command_after(t: float) -> np.ndarray:
        return next(q for tc, q in cmds if tc > t)

    sim_log, sim = start("sim")
    motion_log, motion = start("motion")
    procs = [sim, motion]
    try:
        assert spin(40.0, waving), (states, log_text(motion_log), log_text(sim_log))
        assert spin(5.0, lambda: len(js) > 5), f"no /joint_states: {len(js)}, {len(cmds)} commands"

        # (a) The body dies mid-wave: the motion node stays up and holds (no commands).
        os.killpg(sim.pid, signal.SIGKILL)
        sim.wait(5.0)
        t_kill = time.time()
        assert spin(10.0, lambda: "holding" in log_text(motion_log)), log_text(motion_log)
        spin(0.3)
        n = len(cmds)
        spin(1.0)
        assert len(cmds) == n, "commands while /joint_states are gone"
        assert motion.poll() is None, log_text(motion_log)
        # ... and when a new body comes up (at its rest posture), it resumes from there.
        sim_log, sim = start("sim")
        procs.append(sim)
        t_back = time.time()
        assert spin(30.0, lambda: any(tc > t_back for tc, _ in cmds)), log_text(motion_log)
        q_cmd = first_command_after(t_back)
        # the new body starts at the part map's rest posture (and the probe may hear its first
        # /joint_states later than the motion node does, so compare with that)
        assert np.abs(q_cmd - rest).max() < 0.05, np.abs(q_cmd - rest).max()
        q_old = [q for tj, q in js if tj < t_kill][-1]
        assert np.abs(q_old - rest).max() > 0.2, "the old body was at rest: nothing shown"
        assert "are back" in log_text(motion_log), log_text(motion_log)
        assert t_back - t_kill > 1.0
        assert spin(30.0, waving), (states, log_text(motion_log))

        # (b) The motion node dies mid-wave; a new one starts where the body is (no jump).
        os.killpg(motion.pid, signal.SIGKILL)
        motion.wait(5.0)
        spin(1.0)
        motion_log, motion = start("motion")
        procs.append(motion)
        t_new = time.time()
        assert spin(30.0, lambda: any(tc > t_new for tc, _ in cmds)), log_text(motion_log)
        tc, q_cmd = next((tc, q) for tc, q in cmds if tc > t_new)
        # the posture measured when it started: one the probe heard in the second before (it
        # may hear /joint_states later or earlier than the node did, and the body still moves)
        off = min(np.abs(q_cmd - q).max() for tj, q in js if tc - 1.0 < tj < tc)
        assert off < 0.05, off
        assert "starting from the measured /joint_states" in log_text(motion_log)
        assert motion.poll() is None and sim.poll() is None
    finally:
        probe.close()
        for p in procs:
            stop(p)
    for k in ("sim", "motion"):
        for i in range(1, starts[k] + 1):
            text = log_text(Path(str(logs[k]).format(i)))
            assert "Traceback" not in text, text


def _stamp(msg) -> float:
    """A message's header stamp [s]: when its node made it (a late delivery to the probe
    does not move it past a later event; the nodes use the system clock here)."""
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def _by_name(msg, names: tuple[str, ...]) -> np.ndarray:
    pos = dict(zip(msg.name, msg.position, strict=True))
    return np.array([pos.get(n, np.nan) for n in names])

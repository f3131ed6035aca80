"""Input faults in the running system: a real motion node process over real DDS.

One motion node (``hand_match``, 200 Hz, ``person_timeout_s`` 0.5 s like the behaviour's
``timeout_s``) serves the first four tests (one class); the clock test starts its own with
``use_sim_time`` after that one has stopped. The probe reads ``/motion_graph/state``,
``/diagnostics``, the markers (``look_at_hand`` is a copy of the person's wrist) and every
``/joint_commands`` message: its reader is reliable and keeps 5000, so no command is lost and
consecutive messages are consecutive ticks. A command's stamp is the engine time of its tick.

The joint-step bound: the IK scales each step to ``|dq_i| <= v_i`` (URDF velocity limit
times ``velocity_scale``) and ``|Δq_i| <= max_joint_step_rad``, and the node passes
``dt = min(t - t_last, 10 periods)`` (one period after a restart), so two consecutive
commands differ by at most ``min(v_i * dt, max_joint_step_rad)`` per joint, ``dt`` known to
the rounding of epoch seconds as floats (2 ulp, ~0.5 µs: 1e-4 of a period).
"""

from __future__ import annotations

import itertools
import random
import re
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rclpy")
pytest.importorskip("tf2_msgs.msg")

from _deadlines import allowed_missed, read_reference, reference_script
from _ros_helpers import REPO, Probe, assert_clean_exit, log_text, spawn, spawn_node, stop
from _tf_flood import sent_time

pytestmark = pytest.mark.ros

RATE_HZ = 200.0
PERIOD_S = 1.0 / RATE_HZ
TIMEOUT_S = 0.5
"""The node's ``person_timeout_s`` here, equal to ``hand_match``'s ``person_wrist`` timeout."""
BODY, HEAD, WRIST = (0.8, 0.0, 0.95), (0.8, 0.0, 1.6), (0.35, -0.25, 1.28)
"""A person in front of the character, the right wrist offered within reach."""
FOLLOWING = ("match",)
FALLBACK = ("release", "idle")
"""``hand_match``: ``match`` follows the wrist; ``lost: person_wrist`` -> ``release`` ->
``idle``."""
MAX_MISSED = 0.01
FIFO_PRIORITY = 60
PRIORITY = f"realtime_priority:={FIFO_PRIORITY}"
"""The node under test is the machine's top control loop, as on a robot: other motion nodes
that other test runs start here use the default 50, and a SCHED_FIFO thread of equal priority
is not preempted, so theirs would delay ours by a tick."""


def _limits() -> tuple[np.ndarray, float, tuple[str, ...]]:
    """Per-joint speed limit [rad/s], the IK's largest step [rad], the joint names."""
    from motion_graph.ik import IkSettings
    from motion_graph.resources import character_part_map, character_urdf
    from motion_graph.robot import load_robot

    robot, _ = load_robot(character_urdf(), character_part_map())
    s = IkSettings()
    return (np.asarray(robot.velocity_limit) * s.velocity_scale, s.max_joint_step_rad,
            tuple(robot.joint_names))


class Watch:
    """The probe's view of the motion node: states, diagnostics, markers, commands."""

    def __init__(self, probe: Probe) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState
        from std_msgs.msg import String
        from tf2_msgs.msg import TFMessage
        from visualization_msgs.msg import MarkerArray

        from motion_graph.ros import qos

        self.probe = probe
        self.states: list[tuple[float, str]] = []
        self.diags: list[tuple[float, dict[str, str]]] = []
        self.wrist: list[tuple[float, float, float]] = []  # (arrival, stamp, x)
        self.commands: list[tuple[float, np.ndarray]] = []  # (stamp, q)
        self._names = _limits()[2]
        n = probe.node
        n.create_subscription(String, "/motion_graph/state",
                              lambda m: self.states.append((time.monotonic(), m.data)),
                              qos.LATCHED)
        n.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, qos.EVENTS)
        n.create_subscription(MarkerArray, "/motion_graph/markers", self._on_markers,
                              qos.EVENTS)
        n.create_subscription(JointState, "/joint_commands", self._on_command,
                              QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE))
        self.tf_pub = n.create_publisher(TFMessage, "/tf", qos.TF)
        self.tf_pub_2 = n.create_publisher(TFMessage, "/tf", qos.TF)  # a second sender

    def _on_diag(self, msg) -> None:
        for s in msg.status:
            if "motion engine" in s.name:
                self.diags.append((time.monotonic(), {kv.key: kv.value for kv in s.values}))

    def _on_markers(self, msg) -> None:
        for m in msg.markers:
            if m.ns == "targets" and m.text == "look_at_hand" and m.color.a > 0.9:
                self.wrist.append((time.monotonic(), m.header.stamp.sec
                                   + m.header.stamp.nanosec * 1e-9, m.pose.position.x))

    def _on_command(self, msg) -> None:
        pos = dict(zip(msg.name, msg.position, strict=True))
        self.commands.append((msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9,
                              np.array([pos[n] for n in self._names])))

    # ------------------------------------------------------------------ reading
    @property
    def state(self) -> str:
        return self.states[-1][1] if self.states else ""

    def states_between(self, t0: float, t1: float) -> list[str]:
        return [s for t, s in self.states if t0 <= t < t1]

    def diag_after(self, t: float, send: Callable[[], None] | None = None) -> dict[str, str]:
        """The first active diagnostics sent after monotonic time ``t`` (spins for it,
        calling ``send`` every 20 ms)."""
        def found() -> dict[str, str] | None:
            return next((d for td, d in self.diags if td > t and d["lifecycle"] == "active"),
                        None)
        assert self.run(5.0, send, lambda: found() is not None), "no diagnostics"
        d = found()
        assert d is not None
        return d

    # ------------------------------------------------------------------ the world
    def send(self, stamp_s: float | None = None, *, wrist: tuple[float, ...] = WRIST,
             wrist_parent: str = "world", extra: tuple = (), pub=None, person=True) -> None:
        """Publish the person (and ``extra`` (parent, child, xyz) transforms) on /tf."""
        from tf2_msgs.msg import TFMessage

        stamp = self.probe.node.get_clock().now().nanoseconds * 1e-9 if stamp_s is None \
            else stamp_s
        frames = [*extra]
        if person:
            frames += [("world", "body_1", BODY), ("world", "head_1", HEAD),
                       (wrist_parent, "r_wrist_1", wrist)]
        (pub or self.tf_pub).publish(TFMessage(transforms=[
            _transform(parent, child, xyz, stamp) for parent, child, xyz in frames]))

    def run(self, seconds: float, send: Callable[[], None] | None = None,
            until: Callable[[], bool] | None = None, every_s: float = 0.02) -> bool:
        """Spin for ``seconds`` (or until ``until()``), calling ``send`` every ``every_s``."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            if send is not None:
                send()
            self.probe.spin_for(every_s)
            if until is not None and until():
                return True
        return until() if until is not None else True


def _transform(parent: str, child: str, xyz: tuple[float, ...], stamp_s: float):
    from geometry_msgs.msg import TransformStamped

    t = TransformStamped()
    t.header.frame_id, t.child_frame_id = parent, child
    sec = int(np.floor(stamp_s))
    t.header.stamp.sec, t.header.stamp.nanosec = sec, min(int((stamp_s - sec) * 1e9), 999999999)
    tr = t.transform.translation
    tr.x, tr.y, tr.z = (float(v) for v in xyz)
    t.transform.rotation.w = 1.0
    return t


def assert_no_joint_jumps(commands: list[tuple[float, np.ndarray]]) -> None:
    """Consecutive commands differ by at most the IK's step bound (module docstring)."""
    vmax, max_step, names = _limits()
    assert len(commands) > 10
    worst, where = 0.0, ""
    for (t0, q0), (t1, q1) in itertools.pairwise(commands):
        dt = t1 - t0
        dt_used = PERIOD_S if dt <= 0.0 else min(dt, 10.0 * PERIOD_S)  # <= 0: a restart
        # The engine's dt and these stamps' differ by the rounding of epoch seconds to a
        # float (one ulp each way: 238 ns at 1.8e9 s) and the stamp's 1 ns truncation.
        tol_s = 2.0 * float(np.spacing(max(abs(t0), abs(t1)))) + 2e-9
        bound = np.minimum(vmax * (dt_used + tol_s), max_step)
        ratio = np.abs(q1 - q0) / bound
        i = int(np.argmax(ratio))
        if ratio[i] > worst:
            worst, where = float(ratio[i]), f"{names[i]} at t={t1:.3f} (dt {dt:.4f} s)"
    assert worst <= 1.0, f"joint step {worst:.3f} x the bound: {where}"


def _alive(proc, log: Path) -> None:
    assert proc.poll() is None, log_text(log)
    assert "Traceback" not in log_text(log), log_text(log)


@pytest.fixture(scope="class")
def node(tmp_path_factory) -> Iterator[tuple[object, Path, Watch]]:
    log = tmp_path_factory.mktemp("input_faults") / "motion_node.log"
    proc = spawn_node("motion_node", log, "-p", "behavior:=hand_match",
                      "-p", f"control_rate:={RATE_HZ}", "-p", "autostart:=true",
                      "-p", "require_measured_posture:=false",
                      "-p", "measured_posture_timeout_s:=0.0",
                      "-p", f"person_timeout_s:={TIMEOUT_S}", "-p", PRIORITY)
    probe = Probe("input_faults_probe")
    try:
        watch = Watch(probe)
        assert probe.spin_until(lambda: watch.state != "", 30.0), log_text(log)
        yield proc, log, watch
    finally:
        probe.close()
        code = stop(proc)
    assert_clean_exit(code, log)


def _follow(watch: Watch, timeout_s: float = 10.0) -> None:
    """Offer the wrist until the node follows it."""
    assert watch.run(timeout_s, watch.send, lambda: watch.state in FOLLOWING), watch.states


class TestOneMotionNode:
    """The first four faults, on the ``node`` fixture (stopped before the clock test starts,
    so the two nodes never share the topics)."""

    def test_tf_loops_and_two_parents_are_lost_reported_and_the_node_ticks_on(self, node) -> None:
        proc, log, watch = node
        _follow(watch)
        ticks_before = int(watch.diag_after(time.monotonic(), watch.send)["ticks total"])

        # (1) A loop a -> b -> a, the wrist hung under it: no lookup hangs, the wrist is lost.
        loop = (("a", "b", (0.0, 0.0, 0.1)), ("b", "a", (0.0, 0.0, 0.1)))
        t_loop = time.monotonic()
        assert watch.run(5.0, lambda: watch.send(wrist_parent="a", extra=loop),
                         lambda: watch.state in FALLBACK), watch.states
        watch.run(1.2, lambda: watch.send(wrist_parent="a", extra=loop))
        d = watch.diag_after(time.monotonic(), lambda: watch.send(wrist_parent="a", extra=loop))
        assert {"a", "b"} <= set(d["tf frames in loops"].split(", ")), d
        assert int(d["tf loops formed"]) >= 1 and int(d["person frames dropped: loop"]) > 0, d
        assert watch.states_between(t_loop, time.monotonic())[0] == "release"  # as written
        # ... and it comes back when the wrist is under world again.
        _follow(watch)

        # (2) Two senders give the wrist different parents, alternately: it is ambiguous, lost.
        cam = (("world", "camera", (0.1, 0.0, 0.5)),)
        turn = [0]

        def two_parents() -> None:
            turn[0] += 1
            if turn[0] % 2:
                watch.send()
            else:
                watch.send(wrist=(0.35, -0.25, 0.78), wrist_parent="camera", extra=cam,
                           pub=watch.tf_pub_2)

        t_two = time.monotonic()
        assert watch.run(5.0, two_parents, lambda: watch.state in FALLBACK), watch.states
        watch.run(1.2, two_parents)
        d = watch.diag_after(time.monotonic(), two_parents)
        assert re.search(r"r_wrist_1 \((world \| camera|camera \| world)\)",
                         d["tf frames with two parents"]), d
        assert int(d["person frames dropped: two parents"]) > 0, d
        assert watch.states_between(t_two, time.monotonic())[0] == "release"
        # One sender again: after the conflict window (1 s) the wrist is followed again.
        t_one = time.monotonic()
        _follow(watch)
        assert time.monotonic() - t_one > 0.9  # not before the window passed
        # No conflict is reported once the window has passed since the last camera stamp
        # (before t_one). The two senders' messages are not ordered: one of the camera's that
        # DDS delivers after the world's again is one more switch, reported until its stamp
        # is 1 s old. So the diagnostics looked at are sent 1.5 s after t_one.
        d = watch.diag_after(max(time.monotonic(), t_one + 1.5), watch.send)
        assert d["tf frames with two parents"] == "", d
        # It never stopped ticking: 200 Hz over the whole test, give or take the 1 % allowed.
        ticks = int(d["ticks total"]) - ticks_before
        assert int(d["tick errors total"]) == 0, d
        assert ticks >= (1.0 - MAX_MISSED) * RATE_HZ * (time.monotonic() - t_loop - 1.5), ticks
        _alive(proc, log)


    def test_stamps_going_back_are_ignored_or_reset_the_frame(self, node) -> None:
        proc, log, watch = node
        _follow(watch)
        d0 = watch.diag_after(time.monotonic(), watch.send)
        # Rule (a): a transform older than the newest of its frame pair (here by 0.5 s, within
        # the buffer's 10 s cache) is inserted in stamp order (tf2) and counted; the node's
        # latest lookups keep using the newest. Every good sample is followed by an old one
        # with the wrist elsewhere.
        x_old = WRIST[0] + 0.15
        n_old = [0]

        def good_then_old() -> None:
            now = watch.probe.node.get_clock().now().nanoseconds * 1e-9
            watch.send(now)
            watch.send(now - 0.5, wrist=(x_old, WRIST[1], WRIST[2]))
            n_old[0] += 1

        watch.wrist.clear()
        watch.run(3.0, good_then_old)
        n_sent = n_old[0]
        t_end = time.monotonic()
        watch.run(1.1, watch.send)
        d1 = watch.diag_after(t_end, watch.send)
        xs = [x for _, _, x in watch.wrist]
        assert len(xs) >= 20, xs  # 10 Hz markers
        assert max(abs(x - WRIST[0]) for x in xs) < 1e-6, xs  # never the old sample
        assert watch.state in FOLLOWING, watch.states  # the newest stayed fresh
        # 3 frames per old message, each counted once (in a drain or by the buffer)
        ignored = int(d1["tf older stamps"]) - int(d0["tf older stamps"])
        assert ignored == 3 * n_sent, (ignored, n_sent)
        # Rule (b): the whole /tf jumps back 12 s, beyond the buffer's 10 s cache (a bag
        # looped, a tracker restarted): each frame's history restarts at the new stamps
        # (counted); those are 12 s old, beyond person_timeout_s, so the person is stale:
        # the fallback runs, nothing crashes.
        resets_before = int(d1["tf history resets (jump back)"])
        t_back = time.monotonic()
        assert watch.run(5.0, lambda: watch.send(
            watch.probe.node.get_clock().now().nanoseconds * 1e-9 - 12.0),
            lambda: watch.state in FALLBACK), watch.states
        d2 = watch.diag_after(time.monotonic())
        assert int(d2["tf history resets (jump back)"]) - resets_before == 3, d2
        assert watch.states_between(t_back, time.monotonic())[0] == "release"
        # Stamps back to now: newer than the reset histories, stored, followed again.
        _follow(watch)
        _alive(proc, log)


    def test_person_tf_flood_at_10khz(self, node) -> None:
        """The flood of ``test/_tf_flood.py`` at 10 kHz: deadlines kept, the person fresh."""
        proc, log, watch = node
        flood_log = log.parent / "flood_10k.log"
        t0 = time.time()
        flood = spawn([str(REPO / "test" / "_tf_flood.py"), "10000", repr(t0), "12"], flood_log)
        reference_log = log.parent / "reference_10k.log"
        reference = None
        try:
            assert watch.run(8.0, until=lambda: bool(watch.wrist) and watch.wrist[-1][1] > t0
                             ), log_text(flood_log)
            watch.run(1.5)  # warm-up
            first = len(watch.diags)
            watch.wrist.clear()
            # The host's own share of late wake-ups over the same seconds (see _deadlines).
            reference = spawn([str(reference_script()), repr(PERIOD_S), str(FIFO_PRIORITY),
                               "8.0"], reference_log)
            watch.run(8.0)
            samples = [(stamp, x) for _, stamp, x in watch.wrist]
            windows = [(t, d) for t, d in watch.diags[first:] if d["lifecycle"] == "active"]
            assert flood.poll() is None, log_text(flood_log)
            reference.wait(10.0)
        finally:
            stop(flood)
            if reference is not None:
                stop(reference)
        sent = log_text(flood_log)
        host = read_reference(log_text(reference_log))
        m = re.search(r"sent (\d+) in ([\d.]+) s", sent)
        assert m, sent
        rate_sent = int(m.group(1)) / float(m.group(2))
        assert len(windows) >= 6, windows
        (_, da), (_, db) = windows[0], windows[-1]
        span_s = sum(float(d["window [s]"]) for _, d in windows[1:])  # the node's own clock
        rate_received = (int(db["tf messages"]) - int(da["tf messages"])) / span_s
        ticks = sum(int(d["ticks in window"]) for _, d in windows[1:])
        missed = sum(int(d["missed deadlines in window"]) for _, d in windows[1:])
        lags = np.array([stamp - sent_time(x, stamp, t0) for stamp, x in samples])
        per_window = [(d["tick mean [us]"], d["tick max [us]"], d["person input age p50 [ms]"],
                       d["person input age max [ms]"]) for _, d in windows]
        summary = (f"flood sent {rate_sent:.0f}/s, node took {rate_received:.0f}/s; "
                   f"{missed}/{ticks} missed deadlines (a bare loop beside it: {host.late}/"
                   f"{host.ticks}); lag median {np.median(lags) * 1e3:.1f} ms, "
                   f"max {lags.max() * 1e3:.1f} ms; scheduling {db['scheduling']}; per window "
                   f"(tick mean, max [us], person age p50, max [ms]): {per_window}")
        print(summary)
        # The fault really happened: >= 8 kHz sent, and most of it parsed by the node. Not all:
        # the sender writes in bursts and the keep-last-100 /tf queue drops the oldest
        # transforms of a burst before a tick takes them, which is the intended way stale
        # transforms go (only the newest per frame pair is used).
        assert rate_sent >= 8000.0, summary
        assert rate_received >= 0.5 * rate_sent, summary
        # The loop kept its rate: at most 1 % late on top of the host's share ...
        allowed = allowed_missed(ticks, MAX_MISSED, host)
        assert ticks >= RATE_HZ * span_s - allowed, summary
        assert missed <= allowed, summary
        # ... and the person it used stayed fresh (a target cannot precede the wrist it copies).
        assert len(samples) >= 50, summary
        assert lags.min() > -0.005, summary
        assert lags.max() < 0.1 and np.median(lags) < 0.025, summary
        _alive(proc, log)


    def test_a_person_flickering_around_the_timeout(self, node) -> None:
        proc, log, watch = node
        _follow(watch)
        rng = random.Random(3)
        first_command = len(watch.commands)
        sent: list[float] = []  # stamps of every person message [s]

        def send() -> None:
            sent.append(watch.probe.node.get_clock().now().nanoseconds * 1e-9)
            watch.send(sent[-1])

        # (gap between the last stamp before and the first after [s], from, to [monotonic])
        gaps: list[tuple[float, float, float]] = []
        for k in range(12):
            planned = rng.uniform(0.7, 0.9) if k % 2 else rng.uniform(0.15, 0.3)
            t_gap, before = time.monotonic(), sent[-1] if sent else np.nan
            watch.run(planned)  # nothing sent: the person is gone
            n = len(sent)
            watch.run(rng.uniform(0.45, 0.6), send)  # a burst
            gaps.append((sent[n] - before, t_gap, time.monotonic()))
        watch.run(0.3, send)
        checked = {True: 0, False: 0}
        for gap, t0, t1 in gaps:
            seen = watch.states_between(t0, t1)
            # Lost when a tick finds the newest stamp older than the timeout; that tick is at
            # most a period after the next sample's arrival, so a gap longer than the timeout
            # by two periods is a loss; one shorter by more than the 0.1 s the flood test allows
            # for delivery is not.
            if gap > TIMEOUT_S + 2 * PERIOD_S:  # lost: fall back, then follow again
                checked[True] += 1
                assert seen and seen[0] == "release" and seen[-1] == "match", (seen, gap, gaps)
            elif gap < TIMEOUT_S - 0.1:  # back before the timeout: nothing changes
                checked[False] += 1
                assert seen == [], (seen, gap, gaps)
        assert checked[True] >= 4 and checked[False] >= 4, (checked, gaps)
        assert_no_joint_jumps(watch.commands[first_command:])
        _alive(proc, log)


def test_sim_clock_jumps(tmp_path: Path) -> None:
    """``use_sim_time``: /clock jumps 10 s forward, then 10 s back."""
    from rosgraph_msgs.msg import Clock
    from tf2_msgs.msg import TFMessage

    from motion_graph.ros import qos
    from motion_graph.ros.conversions import clock_msg

    log = tmp_path / "motion_node.log"
    proc = spawn_node("motion_node", log, "-p", "behavior:=wave", "-p", "use_sim_time:=true",
                      "-p", f"control_rate:={RATE_HZ}", "-p", "autostart:=true",
                      "-p", "require_measured_posture:=false",
                      "-p", "measured_posture_timeout_s:=0.0")
    probe = Probe("clock_probe")
    offset = [1000.0]  # sim time = wall-clock seconds since start + offset
    m0 = time.monotonic()

    def sim_now() -> float:
        return time.monotonic() - m0 + offset[0]

    try:
        watch = Watch(probe)
        clock_pub = probe.node.create_publisher(Clock, "/clock", qos.CLOCK_PUB)
        next_person = [0.0]

        def world() -> None:  # /clock at ~200 Hz, the person's head at 20 Hz in sim time
            t = sim_now()
            clock_pub.publish(clock_msg(t))
            if time.monotonic() >= next_person[0]:
                next_person[0] = time.monotonic() + 0.05
                watch.tf_pub.publish(TFMessage(transforms=[
                    _transform("world", "head_1", HEAD, t)]))

        def waving() -> bool:
            return watch.state in ("wave_out", "wave_in")

        assert watch.run(30.0, world, waving, every_s=0.005), (watch.states, log_text(log))
        watch.run(0.5, world, every_s=0.005)
        # from the last command before the jumps on (the node runs on the sim clock by now)
        first = len(watch.commands) - 1
        assert first >= 0
        log_before = len(log_text(log))
        offset[0] += 10.0  # forward
        watch.run(1.5, world, every_s=0.005)
        _alive(proc, log)
        n_before_back = len(watch.commands)
        offset[0] -= 10.0  # back
        t_back = time.monotonic()
        def swung_again() -> bool:  # a whole swing out and in after the restart
            after = watch.states_between(t_back, time.monotonic())
            return "wave_out" in after and "wave_in" in after[after.index("wave_out"):]

        assert watch.run(15.0, world, swung_again, every_s=0.005), (watch.states,
                                                                     log_text(log))
        watch.run(0.2, world, every_s=0.005)
        cmds = list(watch.commands[first:])
        n_before_back -= first
        states = watch.states_between(t_back, time.monotonic())
    finally:
        probe.close()
        code = stop(proc)
    assert_clean_exit(code, log)
    text = log_text(log)
    stamps = np.array([t for t, _ in cmds])
    steps = np.diff(stamps)
    # The engine's time only goes back once, at the backward jump, where it restarts.
    back = np.flatnonzero(steps <= 0.0)
    assert len(back) == 1, [(stamps[i], stamps[i + 1]) for i in back]
    k = int(np.flatnonzero(steps <= 0.0)[0]) + 1
    assert k >= n_before_back - 1
    assert -10.0 - 0.2 < steps[k - 1] < -10.0 + 0.2, steps[k - 1]  # the jump seen: -10 s
    assert text[log_before:].count("clock jumped back") == 1, text
    # The forward jump: commands went on, time kept moving forward.
    big = [(round(float(stamps[i]), 3), round(float(s), 3))
           for i, s in enumerate(steps) if abs(s) > 0.5]
    assert any(10.0 - 0.2 < s < 10.0 + 0.2 for s in steps[:k]), ("no forward jump seen", big)
    # Posture held across both jumps (the step bound), and after the back jump the
    # behaviour restarted from its initial state and waves again.
    assert_no_joint_jumps(cmds)
    # (The node sees the jump at the next /clock it takes: a swing's own change of state
    # just before that can arrive after t_back, before the restart's "idle".)
    assert "idle" in states and states[-1] in ("wave_out", "wave_in"), states
    assert len(states[:states.index("idle")]) <= 1, states
    # motion resumed: the swing moves the hand 0.18 m sideways (wave.yaml), far more than
    # 0.05 rad of some joint
    moved = max(np.abs(q - cmds[k][1]).max() for _, q in cmds[k:])
    assert moved > 0.05, moved

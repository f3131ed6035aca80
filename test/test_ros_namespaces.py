"""Characters side by side on one DDS domain, and one publisher of each robot description.

Real processes over DDS, through ``motion-graph launch`` as a user runs them:

* ``sim.launch.yaml namespace:=c1`` and ``namespace:=c2 person:=none``: two characters, each
  a sim_node and a motion node in its namespace, sharing the first launch's person. Each
  motion node commands its own sim_node (``/c1/joint_commands``, ``/c2/joint_commands``),
  reports on ``/diagnostics`` under its own name, and each character's links are on TF
  under its prefix (``c1/base_link``); nothing is left in the root namespace.
* The motion node publishes no ``/robot_description`` unless asked (the robot's driver,
  here sim_node, is its one publisher).
"""

from __future__ import annotations

from pathlib import Path

import pytest

pytest.importorskip("rclpy")
pytest.importorskip("tf2_msgs.msg")

from _ros_helpers import Probe, assert_clean_exit, log_text, spawn, spawn_node, stop

pytestmark = pytest.mark.ros


def _launch(tmp_path: Path, name: str, *args: str):  # type: ignore[no-untyped-def]
    log = tmp_path / f"{name}.log"
    return spawn(["-m", "motion_graph.cli", "launch", "sim.launch.yaml", "body:=kinematic",
                  *args], log), log


def test_two_namespaced_characters_share_one_world(tmp_path: Path) -> None:
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.qos import QoSProfile
    from sensor_msgs.msg import JointState
    from tf2_msgs.msg import TFMessage

    from motion_graph.ros import qos

    first, log1 = _launch(tmp_path, "c1", "namespace:=c1")
    second, log2 = _launch(tmp_path, "c2", "namespace:=c2", "person:=none")
    probe = Probe("namespaces_probe")
    commands = {"/c1": 0, "/c2": 0}
    active: set[str] = set()
    frames: set[str] = set()

    def on_commands(ns: str):  # type: ignore[no-untyped-def]
        def count(msg) -> None:  # type: ignore[no-untyped-def]
            commands[ns] += 1
        return count

    def on_diag(msg) -> None:  # type: ignore[no-untyped-def]
        for s in msg.status:
            values = {kv.key: kv.value for kv in s.values}
            if s.name.endswith(": motion engine") and values.get("lifecycle") == "active":
                active.add(s.name.split(":")[0])

    def on_tf(msg) -> None:  # type: ignore[no-untyped-def]
        frames.update(t.child_frame_id for t in msg.transforms)

    try:
        n = probe.node
        # The probe counts every command: a queue of 2 s of them, not the keep-last-1 a
        # body uses (a probe spun late on a loaded machine would see one of many).
        counting = QoSProfile(depth=200)
        for ns in commands:
            n.create_subscription(JointState, f"{ns}/joint_commands", on_commands(ns),
                                  counting)
        n.create_subscription(DiagnosticArray, "/diagnostics", on_diag, qos.EVENTS)
        n.create_subscription(TFMessage, "/tf_static", on_tf, qos.TF_STATIC_LISTENER)
        n.create_subscription(TFMessage, "/tf", on_tf, qos.TF)
        assert probe.spin_until(lambda: active == {"c1/motion_graph", "c2/motion_graph"},
                                90.0), (active, log_text(log1), log_text(log2))
        start = dict(commands)
        probe.spin_for(2.0)
        for ns in commands:  # 100 Hz each, give or take a loaded machine
            assert commands[ns] - start[ns] > 100, (commands, start)
        assert {"c1/base_link", "c2/base_link"} <= frames, sorted(frames)
        assert "base_link" not in frames
        for topic in ("/joint_commands", "/joint_states", "/robot_description"):
            assert n.count_publishers(topic) == 0, topic
        for ns in commands:
            assert n.count_publishers(f"{ns}/robot_description") == 1  # sim_node only
            assert n.count_publishers(f"{ns}/joint_states") == 1
        assert first.poll() is None and second.poll() is None
    finally:
        probe.close()
        codes = [stop(second, 20.0), stop(first, 20.0)]
    assert codes == [0, 0], (codes, log_text(log1), log_text(log2))


def test_motion_node_publishes_no_robot_description_unless_asked(tmp_path: Path) -> None:
    log = tmp_path / "motion_node.log"
    proc = spawn_node("motion_node", log, "-p", "autostart:=true",
                      "-p", "require_measured_posture:=false",
                      "-p", "measured_posture_timeout_s:=0.0")
    probe = Probe("description_probe")
    try:
        assert probe.spin_until(lambda: "active:" in log_text(log), 60.0), log_text(log)
        n = probe.node  # discovery: its publishers are known once its commands' one is
        assert probe.spin_until(lambda: n.count_publishers("/joint_commands") == 1, 20.0)
        assert probe.spin_until(lambda: n.count_publishers("/motion_graph/state") == 1, 20.0)
        assert n.count_publishers("/robot_description") == 0
    finally:
        probe.close()
        code = stop(proc)
    assert_clean_exit(code, log)

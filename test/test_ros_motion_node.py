"""motion_node over real DDS, in its own process, driven through its lifecycle services.

One node process runs the whole story (starting it costs seconds): a broken behaviour fails
to configure with a logged ``file:line`` reason and configures once fixed; behaviour
parameters are range-checked; a person's offered wrist on /tf draws the right hand of the
commanded posture to it; targets appear on /tf; the wrist going away sends the behaviour to
``release``.
"""

from __future__ import annotations

import re
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rclpy")
pytest.importorskip("tf2_msgs.msg")

from _ros_helpers import REPO, Probe, assert_clean_exit, log_text, spawn_node, stop

pytestmark = pytest.mark.ros

NODE = "motion_graph"
WRIST = np.array([0.35, -0.25, 1.28])
"""In front of the character's right shoulder, within reach (world frame) [m]."""
BODY = np.array([0.8, 0.0, 0.95])
HEAD = np.array([0.8, 0.0, 1.6])


def _behaviour_files(tmp_path: Path) -> tuple[Path, str, str]:
    """hand_match with an extra ``mood`` parameter; and a broken copy (unknown node type)."""
    text = (REPO / "config" / "behaviors" / "hand_match.yaml").read_text()
    good = text.replace(
        "parameters:\n",
        "parameters:\n  mood: {default: 0.5, min: 0.0, max: 1.0, description: \"test only\"}\n",
        1,
    )
    broken = good.replace("type: sample_hold", "type: sample_hodl")
    assert broken != good
    path = tmp_path / "hand_match_test.yaml"
    path.write_text(broken)
    return path, good, broken


class _Watch:
    """What the probe hears from the node."""

    def __init__(self, probe: Probe) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from sensor_msgs.msg import JointState
        from std_msgs.msg import String
        from tf2_msgs.msg import TFMessage
        from visualization_msgs.msg import MarkerArray

        from motion_graph.ros import qos

        self.states: list[str] = []
        self.commands = 0
        self.first: dict[str, float] | None = None
        self.q: dict[str, float] = {}
        self.target_frames: dict[str, np.ndarray] = {}
        self.target_parents: set[str] = set()
        self.description = ""
        self.markers = 0
        self.diagnostics: list[str] = []
        n = probe.node
        n.create_subscription(String, "/motion_graph/state",
                              lambda m: self.states.append(m.data), qos.LATCHED)
        n.create_subscription(JointState, "/joint_commands", self._on_cmd, qos.COMMANDS)
        n.create_subscription(TFMessage, "/tf", self._on_tf, qos.TF)
        n.create_subscription(String, "/robot_description",
                              lambda m: setattr(self, "description", m.data), qos.LATCHED)
        n.create_subscription(MarkerArray, "/motion_graph/markers", self._on_markers, qos.EVENTS)
        n.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, qos.EVENTS)

    def _on_cmd(self, msg) -> None:
        self.commands += 1
        if self.first is None:
            self.first = dict(zip(msg.name, msg.position, strict=True))
        self.q = dict(zip(msg.name, msg.position, strict=True))

    def _on_tf(self, msg) -> None:
        for t in msg.transforms:
            if t.child_frame_id.startswith("target/"):
                v = t.transform.translation
                self.target_frames[t.child_frame_id] = np.array([v.x, v.y, v.z])
                self.target_parents.add(t.header.frame_id)

    def _on_markers(self, msg) -> None:
        self.markers += 1

    def _on_diag(self, msg) -> None:
        self.diagnostics.extend(s.message for s in msg.status if "motion" in s.name)


def _person_tf(probe: Probe, parts: dict[str, np.ndarray]):
    from tf2_msgs.msg import TFMessage

    from motion_graph.geometry import Pose
    from motion_graph.ros.conversions import pose_to_transform_msg

    stamp = probe.node.get_clock().now().to_msg()
    return TFMessage(transforms=[
        pose_to_transform_msg(Pose(p, np.eye(3)), "world", f"{part}_1", stamp)
        for part, p in parts.items()
    ])


def _set_param(probe: Probe, name: str, value: float) -> tuple[bool, str]:
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter

    client = probe.node.create_client(SetParameters, f"/{NODE}/set_parameters")
    try:
        assert client.wait_for_service(timeout_sec=5.0), "no set_parameters service"
        req = SetParameters.Request()
        req.parameters = [Parameter(name, value=value).to_parameter_msg()]
        future = client.call_async(req)
        probe.executor.spin_until_future_complete(future, timeout_sec=5.0)
        assert future.done(), "set_parameters did not answer"
        res = future.result().results[0]
        return bool(res.successful), str(res.reason)
    finally:
        probe.node.destroy_client(client)


def _hand(robot, names: tuple[str, ...], q: dict[str, float]) -> np.ndarray:
    p, _ = robot.frame_pose(np.array([q[n] for n in names]), "r_hand")
    return np.asarray(p)


def test_motion_node_story(tmp_path: Path) -> None:
    from motion_graph.resources import character_part_map, character_urdf
    from motion_graph.robot import load_robot
    from motion_graph.ros.lifecycle_client import LifecycleError, run_command
    from motion_graph.ros.qos import TF

    robot, part_map = load_robot(character_urdf(), character_part_map())
    rest = np.asarray(part_map.rest_q)
    names = tuple(robot.joint_names)
    behaviour, good, _ = _behaviour_files(tmp_path)
    log = tmp_path / "motion_node.log"
    proc = spawn_node("motion_node", log, "-p", f"behavior:={behaviour}",
                      "-p", "control_rate:=100.0", "-p", "person_timeout_s:=1.0",
                      # the probe plays a body that sends /joint_states once, before activate
                      "-p", "joint_states_timeout_s:=0.0",
                      # alone here: it publishes the URDF (sim_node does when it runs)
                      "-p", "publish_robot_description:=true")
    probe = Probe("motion_node_probe")
    try:
        from tf2_msgs.msg import TFMessage

        watch = _Watch(probe)
        tf_pub = probe.node.create_publisher(TFMessage, "/tf", TF)

        def lifecycle(command: str) -> str:
            return run_command(NODE, command, timeout_s=15.0, node=probe.node).label

        # (a) broken file: configure fails and says where; fixed file: configure succeeds.
        with pytest.raises(LifecycleError, match="configure failed"):
            lifecycle("configure")
        assert probe.spin_until(lambda: "sample_hodl" in log_text(log), 5.0), log_text(log)
        text = log_text(log)
        assert re.search(rf"configure failed: {re.escape(str(behaviour))}:\d+:", text), text
        assert lifecycle("get") == "unconfigured"
        behaviour.write_text(good)
        assert lifecycle("configure") == "inactive"
        assert probe.spin_until(lambda: watch.description.startswith("<"), 5.0)
        assert "<robot" in watch.description

        # (d) behaviour parameters: out of range rejected with a reason, in range accepted.
        ok, reason = _set_param(probe, "params.mood", 1.5)
        assert not ok
        assert "1.5" in reason and "1" in reason, reason
        ok, reason = _set_param(probe, "params.mood", 0.9)
        assert ok, reason
        ok, reason = _set_param(probe, "params.no_such", 0.1)  # undeclared: refused
        assert not ok

        # The engine starts from the measured posture when there is one.
        from sensor_msgs.msg import JointState

        from motion_graph.ros.qos import JOINT_STATES

        i = int(np.argmax(robot.upper - robot.lower))
        q_meas = np.clip(rest + 0.3 * (np.arange(len(names)) == i), robot.lower, robot.upper)
        js_pub = probe.node.create_publisher(JointState, "/joint_states", JOINT_STATES)
        js = JointState(name=list(names), position=[float(v) for v in q_meas])
        for _ in range(10):
            js_pub.publish(js)
            probe.spin_for(0.03)
        probe.node.destroy_publisher(js_pub)

        assert lifecycle("activate") == "active"
        assert probe.spin_until(lambda: watch.commands > 10, 5.0), "no /joint_commands"
        assert probe.spin_until(lambda: bool(watch.states) and watch.states[-1] == "idle", 5.0)
        assert set(watch.q) == set(names)
        assert watch.first is not None
        assert abs(watch.first[names[i]] - q_meas[i]) < 0.05, (watch.first[names[i]], q_meas[i])

        # (b) the offered wrist draws the right hand to it.
        person = {"body": BODY, "head": HEAD, "r_wrist": WRIST}
        best = [np.inf]

        def close_enough() -> bool:
            tf_pub.publish(_person_tf(probe, person))
            if watch.q:
                best[0] = min(best[0], float(np.linalg.norm(_hand(robot, names, watch.q)
                                                            - WRIST)))
            return best[0] < 0.03

        deadline = time.monotonic() + 10.0
        reached = False
        while time.monotonic() < deadline and not reached:
            reached = close_enough()
            probe.spin_for(0.02)
        assert reached, f"hand stayed {best[0]:.3f} m from the wrist; states {watch.states}"
        assert "match" in watch.states

        # (c) targets on /tf, in the world frame, at the graph's values.
        assert probe.spin_until(lambda: "target/hand_goal" in watch.target_frames, 3.0), (
            sorted(watch.target_frames))
        assert watch.target_parents == {"world"}
        assert np.linalg.norm(watch.target_frames["target/look_at_hand"] - WRIST) < 1e-6
        assert watch.markers > 0

        # (e) the wrist stops being published: fall back to release.
        person.pop("r_wrist")
        deadline = time.monotonic() + 5.0
        while time.monotonic() < deadline and watch.states[-1] not in ("release", "idle"):
            tf_pub.publish(_person_tf(probe, person))
            probe.spin_for(0.05)
        assert watch.states[-1] in ("release", "idle"), watch.states
        assert "release" in watch.states[watch.states.index("match"):], watch.states

        assert probe.spin_until(lambda: any("active" in m for m in watch.diagnostics), 3.0)
        assert lifecycle("deactivate") == "inactive"
        n = watch.commands
        probe.spin_for(0.3)
        assert watch.commands - n <= 1, "commands continue while inactive"
        assert lifecycle("cleanup") == "unconfigured"
        assert proc.poll() is None, log_text(log)
    finally:
        probe.close()
        code = stop(proc)
    assert_clean_exit(code, log)

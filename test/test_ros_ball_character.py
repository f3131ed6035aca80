"""The ball-jointed character over real DDS: the scalar convention on /joint_states and
/joint_commands, TF for every link, and the main demo on it.

A ball joint crosses the ROS boundary as the three hinges of its URDF twin (Tait-Bryan
angles, docs/design.md): the TF that sim_node publishes must then put every link where the
ball model (Pinocchio, spherical joints) puts it, and a command in that convention must
drive the MuJoCo ball joints there.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rclpy")
pytest.importorskip("tf2_msgs.msg")

from _ros_helpers import Probe, log_text, spawn_node, stop

from motion_graph.robot import PartMap, RobotModel

pytestmark = pytest.mark.ros
ROOT = Path(__file__).resolve().parents[1]
URDF = ROOT / "urdf" / "ball_character.urdf"
BASE = (0.0, 0.0, 0.95)


@pytest.fixture(scope="module")
def probe():
    p = Probe("ball_probe")
    yield p
    p.close()


def _transform(t) -> np.ndarray:
    """A TransformStamped as a 4x4 matrix."""
    from motion_graph.geometry import quat_xyzw_to_matrix

    r = t.transform.rotation
    h = np.eye(4)
    h[:3, :3] = quat_xyzw_to_matrix([r.x, r.y, r.z, r.w])
    h[:3, 3] = [t.transform.translation.x, t.transform.translation.y, t.transform.translation.z]
    return h


def test_sim_node_joint_states_commands_and_tf(probe: Probe, tmp_path: Path) -> None:
    from sensor_msgs.msg import JointState
    from tf2_msgs.msg import TFMessage

    from motion_graph.ros import qos
    from motion_graph.ros.lifecycle_client import run_command

    robot = RobotModel.from_urdf(URDF, base_position=BASE)
    rest = PartMap.load(ROOT / "config" / "part_maps" / "ball_character.yaml", robot).rest_q
    states: list[JointState] = []
    edges: dict[str, tuple[str, np.ndarray]] = {}
    probe.node.create_subscription(JointState, "/joint_states", states.append, qos.JOINT_STATES)

    def on_tf(msg) -> None:
        for t in msg.transforms:
            edges[t.child_frame_id] = (t.header.frame_id, _transform(t))

    probe.node.create_subscription(TFMessage, "/tf", on_tf, qos.TF)
    probe.node.create_subscription(TFMessage, "/tf_static", on_tf, qos.TF_STATIC_LISTENER)
    log = tmp_path / "sim_node.log"
    proc = spawn_node("sim_node", log, "-p", "character:=ball", "-p", "body:=mujoco",
                      "-p", "publish_rate:=50.0")
    try:
        for cmd, label in (("configure", "inactive"), ("activate", "active")):
            assert run_command("sim_node", cmd, timeout_s=30.0, node=probe.node).label == label
        assert probe.spin_until(lambda: len(states) > 3, 15.0), log_text(log)
        msg = states[-1]
        assert tuple(msg.name) == robot.layout.scalar_names  # 20 scalar joints
        pos = np.array(msg.position)
        # Before any command: the rest posture, as its twin's angles.
        np.testing.assert_allclose(pos, robot.layout.to_scalar(np.array(rest))[0], atol=1e-6)

        # A command in the scalar convention: shoulder pitch, roll, yaw, elbow, wrist.
        target = pos.copy()
        for name, value in (("r_shoulder_pitch", -1.0), ("r_shoulder_roll", -0.35),
                            ("r_shoulder_yaw", 0.4), ("r_elbow", 1.2), ("r_wrist_pitch", 0.3),
                            ("neck_yaw", 0.5), ("waist_roll", 0.1)):  # fmt: skip
            target[robot.layout.scalar_names.index(name)] = value
        pub = probe.node.create_publisher(JointState, "/joint_commands", qos.COMMANDS)
        cmd = JointState(name=list(robot.layout.scalar_names), position=target.tolist())
        for _ in range(60):
            pub.publish(cmd)
            probe.spin_for(0.05)
        q_target = robot.layout.from_scalar(target)[0]
        q_meas = robot.layout.from_scalar(np.array(states[-1].position))[0]
        # PD with gravity compensation settles on the target (3 s >> the slowest 1/30 s)
        assert np.abs(robot.difference(q_meas, q_target)).max() < 1e-3, log_text(log)

        # TF: every link where the ball model puts it, at the published posture.
        states.clear()  # /tf and /joint_states from now on (the static frames stay)
        assert probe.spin_until(lambda: len(states) > 2, 5.0)
        q = robot.layout.from_scalar(np.array(states[-1].position))[0]

        def world(frame: str) -> np.ndarray:
            parent, h = edges[frame]
            return h if parent == "world" else world(parent) @ h

        links = [f for f in robot.frame_names if robot.has_frame(f) and f in edges]
        assert {"torso", "head", "gaze", "r_upper_arm", "r_forearm", "r_hand", "l_hand"} <= set(
            links
        )
        assert "r_shoulder_pitch_link" in edges  # the twin's links too (robot_state_publisher)
        for f in links:
            p, rot = robot.frame_pose(q, f)
            h = world(f)
            # the last /tf and /joint_states share the stamp; 1e-6 m is float32-free here
            assert np.abs(h[:3, 3] - p).max() < 1e-6, f
            assert np.abs(h[:3, :3] - rot).max() < 1e-6, f
    finally:
        stop(proc)


def test_main_demo_runs_on_the_ball_character(tmp_path: Path) -> None:
    pytest.importorskip("mcap_ros2")
    from motion_graph.demo.ros_demo import run_ros_demo

    out = io.StringIO()
    summary = run_ros_demo(tmp_path, duration_s=14.0, body="mujoco", character="ball", out=out)
    text = out.getvalue()
    states = summary["states"]
    for name in ("greet", "wave_out", "wave_in", "match"):
        assert name in states, text
    assert summary["wave_swings"] >= 2, text
    # the hand stays near the sampled wrist while matching, as on the hinge character
    assert summary["match_target_distance_m_median"] < 0.05, text
    assert summary["plot"].is_file()

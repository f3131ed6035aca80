"""Ball joints: the URDF convention, the spherical Pinocchio model, the scalar convention.

urdf/ball_character.urdf declares six ball joints as twins (three hinges through one point);
the loader turns each into one Pinocchio spherical joint. Checked here against the twin
itself (the same file loaded as plain hinges, as any URDF tool reads it), the rotation maths
against its definitions (Tait-Bryan angles, swing-twist split), and the rules with a message
that names the joint.
"""

from __future__ import annotations

import itertools
import math
import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from motion_graph.errors import ConfigError, RobotModelError
from motion_graph.geometry import exp3, log3, matrix_to_quat_xyzw, quat_xyzw_to_matrix
from motion_graph.geometry.euler import (
    matrix_to_tait_bryan,
    tait_bryan_rate_matrix,
    tait_bryan_rates,
    tait_bryan_to_matrix,
)
from motion_graph.geometry.swing_twist import (
    quat_exp,
    quat_log,
    quat_swing_twist,
    swing_ratio,
    swing_twist_quat,
)
from motion_graph.robot import PartMap, RobotModel

ROOT = Path(__file__).resolve().parents[1]
URDF = ROOT / "urdf" / "ball_character.urdf"
BASE = (0.0, 0.0, 0.95)
BALLS = ("waist", "neck", "r_shoulder", "l_shoulder", "r_wrist", "l_wrist")


@pytest.fixture(scope="module")
def ball() -> RobotModel:
    return RobotModel.from_urdf(URDF, base_position=BASE)


@pytest.fixture(scope="module")
def twin() -> RobotModel:
    return RobotModel.from_urdf(URDF, base_position=BASE, ball_joints=False)


# ---------------------------------------------------------------------------- rotation maths
@pytest.mark.parametrize("axes", list(itertools.permutations((0, 1, 2))))
def test_tait_bryan_angles_round_trip_and_rates(axes: tuple[int, int, int]) -> None:
    rng = np.random.default_rng(sum(a * 3**i for i, a in enumerate(axes)))
    rot = {0: lambda t: exp3([t, 0, 0]), 1: lambda t: exp3([0, t, 0]), 2: lambda t: exp3([0, 0, t])}
    for trial in range(100):
        ang = rng.uniform(-3.0, 3.0, 3)
        ang[1] = rng.uniform(-1.5, 1.5) if trial >= 4 else (-1) ** trial * math.pi / 2
        r = tait_bryan_to_matrix(ang, axes)
        # the definition: R = R_i(a) R_j(b) R_k(c)
        np.testing.assert_allclose(r, rot[axes[0]](ang[0]) @ rot[axes[1]](ang[1])
                                   @ rot[axes[2]](ang[2]), atol=1e-14)  # fmt: skip
        back = matrix_to_tait_bryan(r, axes)
        assert -math.pi / 2 <= back[1] <= math.pi / 2
        np.testing.assert_allclose(tait_bryan_to_matrix(back, axes), r, atol=1e-9)
        if trial < 4:
            continue  # rates are singular at the gimbal lock
        rates = rng.normal(size=3)
        h = 1e-6
        omega = (log3(r.T @ tait_bryan_to_matrix(ang + h * rates, axes))
                 - log3(r.T @ tait_bryan_to_matrix(ang - h * rates, axes))) / (2 * h)  # fmt: skip
        np.testing.assert_allclose(tait_bryan_rate_matrix(ang, axes) @ rates, omega, atol=1e-8)
        np.testing.assert_allclose(tait_bryan_rates(ang, axes, omega), rates, atol=1e-6)


@pytest.mark.parametrize("k", [0, 1, 2])
def test_swing_twist_split(k: int) -> None:
    """q = S T: T a rotation about e_k, S about an axis orthogonal to it carrying e_k to q e_k."""
    rng = np.random.default_rng(k)
    ek = np.eye(3)[k]
    for _ in range(300):
        v = rng.normal(size=3)
        v *= rng.uniform(0.0, 3.1) / np.linalg.norm(v)
        q = matrix_to_quat_xyzw(exp3(v))
        sx, sy, sz, tau = quat_swing_twist(*q, k)
        s = np.array([sx, sy, sz])
        assert s[k] == 0.0 and -math.pi <= tau <= math.pi
        np.testing.assert_allclose(exp3(s) @ ek, exp3(v) @ ek, atol=1e-9)
        np.testing.assert_allclose(exp3(s) @ exp3(tau * ek), exp3(v), atol=1e-9)
        np.testing.assert_allclose(quat_xyzw_to_matrix(swing_twist_quat(sx, sy, sz, tau, k)),
                                   exp3(v), atol=1e-9)  # fmt: skip
        np.testing.assert_allclose(quat_xyzw_to_matrix(quat_exp(*v)), exp3(v), atol=1e-12)
        np.testing.assert_allclose(quat_log(*q), log3(exp3(v)), atol=1e-9)


def test_swing_ratio_is_one_on_the_quadrant_ellipses() -> None:
    lo_a, hi_a, lo_b, hi_b = -2.8, 0.8, -2.9, 0.8
    for t in np.linspace(0.0, 2 * math.pi, 37):
        c, s = math.cos(t), math.sin(t)
        sa = c * (hi_a if c >= 0 else -lo_a)
        sb = s * (hi_b if s >= 0 else -lo_b)
        assert swing_ratio(sa, sb, lo_a, hi_a, lo_b, hi_b) == pytest.approx(1.0, abs=1e-12)
        assert swing_ratio(0.5 * sa, 0.5 * sb, lo_a, hi_a, lo_b, hi_b) == pytest.approx(0.5)


# ---------------------------------------------------------------------------- the model
def test_ball_joints_are_spherical_and_the_rest_is_the_twin(
    ball: RobotModel, twin: RobotModel
) -> None:
    kinds = {n: ball.model.joints[i + 1].shortname() for i, n in enumerate(ball.joint_names)}
    assert {n for n, k in kinds.items() if k == "JointModelSpherical"} == set(BALLS)
    assert ball.nq == 26 and ball.nv == twin.nq == twin.nv == 20
    assert ball.layout.scalar_names == twin.joint_names
    assert "r_shoulder_pitch_link" in twin.frame_names
    assert "r_shoulder_pitch_link" not in ball.frame_names  # the twin's links only


def test_every_frame_agrees_with_the_twin(ball: RobotModel, twin: RobotModel) -> None:
    """FK of the ball model at q equals the twin's at the scalar angles, for every frame."""
    rng = np.random.default_rng(3)
    frames = [f for f in ball.frame_names if f != "universe" and twin.has_frame(f)]
    assert set(ball.frame_names) - set(frames) == {"universe", *BALLS}  # their joint frames
    worst = 0.0
    for _ in range(100):
        q = ball.random_q(rng)
        pos, _ = ball.layout.to_scalar(q)
        for f in frames:
            p1, r1 = ball.frame_pose(q, f)
            p2, r2 = twin.frame_pose(pos, f)
            worst = max(worst, float(np.abs(p1 - p2).max()), float(np.abs(r1 - r2).max()))
    assert worst < 1e-12


def test_masses_and_sizes_are_the_hinge_characters(ball: RobotModel) -> None:
    hinge = RobotModel.from_urdf(ROOT / "urdf" / "character.urdf", base_position=BASE)
    total = sum(i.mass for i in ball.model.inertias)
    assert total == pytest.approx(sum(i.mass for i in hinge.model.inertias), abs=1e-9)
    for frame in ("r_hand", "l_hand", "gaze", "head", "torso"):
        p_ball = ball.frame_pose(ball.neutral, frame)[0]
        np.testing.assert_allclose(p_ball, hinge.frame_pose(hinge.neutral, frame)[0], atol=1e-12)


def test_limits_velocities_and_efforts_per_axis(ball: RobotModel, twin: RobotModel) -> None:
    for i, b in ball.layout.balls:
        j = ball.layout.joints[i]
        for hinge, axis in zip(b.hinges, b.axes, strict=True):
            t = twin.joint_index(hinge)
            assert ball.velocity_limit[j.idx_v + axis] == twin.velocity_limit[t]
            assert ball.effort_limit[j.idx_v + axis] == twin.effort_limit[t]
        assert (b.swing_lower[0], b.swing_upper[0]) == (
            twin.lower[twin.joint_index(b.hinges[0])], twin.upper[twin.joint_index(b.hinges[0])])
        assert b.twist_upper == twin.upper[twin.joint_index(b.hinges[2])]


def test_scalar_convention_round_trips(ball: RobotModel) -> None:
    rng = np.random.default_rng(9)
    for _ in range(100):
        q = ball.random_q(rng)
        dq = rng.normal(size=ball.nv)
        pos, vel = ball.layout.to_scalar(q, dq)
        assert pos.shape == vel.shape == (ball.nv,)
        q2, dq2 = ball.layout.from_scalar(pos, vel)
        assert np.abs(pin.difference(ball.model, q, q2)).max() < 1e-12
        np.testing.assert_allclose(dq2, dq, atol=1e-6)
        # the velocities are the rates of the positions
        h = 1e-7
        plus, _ = ball.layout.to_scalar(ball.integrate(q, h * dq))
        np.testing.assert_allclose((plus - pos) / h, vel, atol=1e-4)


def test_random_postures_clip_and_limits(ball: RobotModel) -> None:
    rng = np.random.default_rng(1)
    for _ in range(200):
        q = ball.random_q(rng)
        assert ball.within_limits(q)
        v = rng.normal(size=ball.nv) * 3.0
        far = ball.integrate(q, v)
        clipped = ball.clip(far)
        assert ball.within_limits(clipped, 1e-12)
        if ball.within_limits(far):
            assert np.abs(pin.difference(ball.model, far, clipped)).max() < 1e-12
    with pytest.raises(RobotModelError, match="unit quaternion"):
        ball.check_q(np.full(ball.nq, 0.4))


# ---------------------------------------------------------------------------- the rules
def edit(pattern: str, replacement: str) -> str:
    text = URDF.read_text()
    out, n = re.subn(pattern, replacement, text, count=1, flags=re.S)
    assert n == 1, pattern
    return out


@pytest.mark.parametrize(
    ("pattern", "replacement", "message"),
    [
        (r'hinges="r_shoulder_pitch r_shoulder_roll r_shoulder_yaw"',
         'hinges="r_shoulder_pitch r_shoulder_roll"', "three revolute joints"),
        (r'hinges="r_shoulder_pitch r_shoulder_roll r_shoulder_yaw"',
         'hinges="r_shoulder_pitch r_shoulder_roll r_elbow"', "must hang from"),
        (r'hinges="r_shoulder_pitch r_shoulder_roll r_shoulder_yaw"',
         'hinges="r_shoulder_pitch r_shoulder_roll nope"', "not a joint of the URDF"),
        (r'(<joint name="r_shoulder_roll".*?<axis xyz=")1 0 0', r"\g<1>1 1 0", "turn about"),
        (r'(<joint name="r_shoulder_roll".*?<axis xyz=")1 0 0', r"\g<1>0 1 0", "x, y and z"),
        (r'(<joint name="r_shoulder_roll".*?<child link="r_shoulder_roll_link"/>)',
         r'\g<1><origin xyz="0 0 0.01"/>', "no <origin> offset"),
        (r'<link name="r_shoulder_pitch_link"/>',
         '<link name="r_shoulder_pitch_link"><inertial><mass value="1"/><inertia ixx="1" '
         'ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>', "carry no inertial"),
        (r'(<joint name="r_shoulder_pitch".*?<limit lower=")-2.9', r"\g<1>0.1", "swing limits"),
        (r'(<joint name="r_shoulder_yaw".*?<limit lower=")-1.6', r"\g<1>-3.5", "twist limits"),
        (r'<ball_joint name="waist"', '<ball_joint name="torso"', "already a joint, link"),
        (r'<ball_joint name="neck" hinges="neck_roll', '<ball_joint name="neck" hinges="waist_roll',
         "belongs to another ball joint"),
    ],
)
def test_convention_errors_name_the_ball_joint(
    pattern: str, replacement: str, message: str
) -> None:
    with pytest.raises(RobotModelError, match=message) as err:
        RobotModel.from_urdf_string(edit(pattern, replacement), source="x.urdf")
    assert str(err.value).startswith("x.urdf")


def test_part_map_ball_rest_posture_and_weights(ball: RobotModel) -> None:
    head = (
        "version: 1\nrobot: ball_character\nparts:\n  right_hand: {frame: r_hand, task: position}\n"
    )
    pm = PartMap.from_string(head + "rest_posture:\n  r_shoulder: [-0.3, -0.2, 0.1]\n", ball)
    pos, _ = ball.layout.to_scalar(np.array(pm.rest_q))
    sh = ball.layout.scalar_names.index("r_shoulder_pitch")
    np.testing.assert_allclose(pos[sh : sh + 3], [-0.3, -0.2, 0.1], atol=1e-12)
    with pytest.raises(ConfigError, match="outside the swing-twist limits"):
        PartMap.from_string(head + "rest_posture:\n  r_shoulder: [0.0, 0.0, 2.0]\n", ball)
    with pytest.raises(ConfigError, match="names the ball joint: 'r_shoulder'"):
        PartMap.from_string(head + "joint_weights:\n  r_shoulder_roll: 2.0\n", ball)
    with pytest.raises(ConfigError, match="list of 3 numbers"):
        PartMap.from_string(head + "rest_posture:\n  neck: 0.2\n", ball)

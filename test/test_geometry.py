"""Tests of motion_graph.geometry against hand-computed matrices and round trips.

Tolerances: every expected value below is exact or a handful of float operations away from
exact, so 1e-12 is far above the rounding error (~1e-15) and far below any real mistake.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from motion_graph.errors import MotionGraphError
from motion_graph.geometry import (
    IDENTITY9,
    GeometryError,
    Pose,
    compose,
    exp3,
    inverse,
    log3,
    look_at_flat,
    look_at_matrix,
    matrix_to_quat_xyzw,
    matrix_to_rpy,
    quat_xyzw_to_matrix,
    rpy_to_matrix,
    slerp_flat,
    slerp_matrix,
    transform_point,
    yaw_matrix,
)

ATOL = 1e-12
H = math.sqrt(0.5)  # cos(45 deg) = sin(45 deg)

RZ90 = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
RX90 = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
RY90 = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])


def close(a: object, b: object, atol: float = ATOL) -> None:
    np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=0.0, atol=atol)


def random_rotations(n: int, seed: int = 1) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [exp3(w) for w in rng.uniform(-3.0, 3.0, size=(n, 3))]


def assert_rotation(rot: np.ndarray) -> None:
    close(rot.T @ rot, np.eye(3))
    assert np.linalg.det(rot) == pytest.approx(1.0, abs=ATOL)


# ---- Pose


def test_pose_identity_and_transform_point() -> None:
    T = Pose.identity()
    close(T.p, [0, 0, 0])
    close(T.R, np.eye(3))
    # yaw 90 deg maps x to y: (1, 0, 0) -> (0, 1, 0), then + (1, 2, 3).
    T_world_from_cup = Pose(np.array([1.0, 2.0, 3.0]), RZ90)
    close(transform_point(T_world_from_cup, [1.0, 0.0, 0.0]), [1.0, 3.0, 3.0])


def test_compose_and_inverse() -> None:
    T_ab = Pose(np.array([1.0, 2.0, 3.0]), RZ90)
    T_bc = Pose(np.array([1.0, 0.0, 0.0]), RX90)
    T_ac = compose(T_ab, T_bc)
    # p = Rz90 (1, 0, 0) + (1, 2, 3) = (1, 3, 3); R = Rz90 Rx90 (hand-multiplied).
    close(T_ac.p, [1.0, 3.0, 3.0])
    close(T_ac.R, [[0, 0, 1], [1, 0, 0], [0, 1, 0]])
    # inverse: R^T = yaw -90, p' = -R^T p = -(2, -1, 3).
    T_ba = inverse(T_ab)
    close(T_ba.R, RZ90.T)
    close(T_ba.p, [-2.0, 1.0, -3.0])
    ident = compose(T_ab, T_ba)
    close(ident.p, [0, 0, 0])
    close(ident.R, np.eye(3))


def test_pose_is_mutable_copy_is_independent() -> None:
    T = Pose.from_xyz_rpy([1.0, 2.0, 3.0], [0.0, 0.0, math.pi / 2])
    close(T.R, RZ90)
    C = T.copy()
    T.p[0] = 5.0
    assert C.p[0] == 1.0


def test_pose_shape_errors() -> None:
    with pytest.raises(GeometryError):
        Pose(np.zeros(2), np.eye(3))
    with pytest.raises(GeometryError, match=r"\(3, 3\)"):
        Pose(np.zeros(3), np.eye(4))
    assert issubclass(GeometryError, MotionGraphError)


# ---- rpy


def test_rpy_single_axes() -> None:
    close(rpy_to_matrix((0.0, 0.0, math.pi / 2)), RZ90)
    close(rpy_to_matrix((math.pi / 2, 0.0, 0.0)), RX90)
    close(rpy_to_matrix((0.0, math.pi / 2, 0.0)), RY90)


def test_rpy_fixed_axis_order() -> None:
    # R = Rz(90) Rx(90): roll first (about fixed x), then yaw. Hand-multiplied above.
    close(rpy_to_matrix((math.pi / 2, 0.0, math.pi / 2)), [[0, 0, 1], [1, 0, 0], [0, 1, 0]])


def test_rpy_out_argument() -> None:
    out = np.zeros((3, 3))
    r = rpy_to_matrix((0.0, 0.0, math.pi / 2), out=out)
    assert r is out
    close(out, RZ90)


def test_matrix_to_rpy_round_trip() -> None:
    rng = np.random.default_rng(3)
    for _ in range(50):
        rpy = rng.uniform([-3.1, -1.5, -3.1], [3.1, 1.5, 3.1])
        close(matrix_to_rpy(rpy_to_matrix(rpy)), rpy, atol=1e-9)


def test_matrix_to_rpy_gimbal_lock() -> None:
    # At pitch +90 deg only yaw - roll is defined: reported as roll 0, yaw = 0.5 - 0.3.
    R = rpy_to_matrix((0.3, math.pi / 2, 0.5))
    close(matrix_to_rpy(R), [0.0, math.pi / 2, 0.2], atol=1e-9)
    close(rpy_to_matrix(matrix_to_rpy(R)), R)
    # At pitch -90 deg only yaw + roll is defined.
    R = rpy_to_matrix((0.3, -math.pi / 2, 0.5))
    close(matrix_to_rpy(R), [0.0, -math.pi / 2, 0.8], atol=1e-9)
    close(rpy_to_matrix(matrix_to_rpy(R)), R)


def test_yaw_matrix() -> None:
    close(yaw_matrix(math.pi / 2), RZ90)
    close(yaw_matrix(0.3), rpy_to_matrix((0.0, 0.0, 0.3)))


# ---- quaternions


def test_quat_to_matrix_hand_values() -> None:
    close(quat_xyzw_to_matrix((0.0, 0.0, H, H)), RZ90)
    close(quat_xyzw_to_matrix((1.0, 0.0, 0.0, 0.0)), np.diag([1.0, -1.0, -1.0]))
    close(quat_xyzw_to_matrix((0.0, 0.0, 0.0, 1.0)), np.eye(3))
    # Scaling does not matter: normalised first.
    close(quat_xyzw_to_matrix(np.array([0.0, 0.0, 2.0, 2.0])), RZ90)


def test_quat_errors() -> None:
    with pytest.raises(GeometryError, match="zero quaternion"):
        quat_xyzw_to_matrix((0.0, 0.0, 0.0, 0.0))
    with pytest.raises(GeometryError, match="4 components"):
        quat_xyzw_to_matrix((0.0, 0.0, 1.0))


def test_matrix_to_quat_hand_values() -> None:
    close(matrix_to_quat_xyzw(RZ90), [0.0, 0.0, H, H])
    close(matrix_to_quat_xyzw(np.diag([1.0, -1.0, -1.0])), [1.0, 0.0, 0.0, 0.0])
    close(matrix_to_quat_xyzw(np.diag([-1.0, 1.0, -1.0])), [0.0, 1.0, 0.0, 0.0])
    close(matrix_to_quat_xyzw(np.diag([-1.0, -1.0, 1.0])), [0.0, 0.0, 1.0, 0.0])
    # Yaw -90 deg: q = (0, 0, -sin 45, cos 45), already w >= 0.
    close(matrix_to_quat_xyzw(RZ90.T), [0.0, 0.0, -H, H])


def test_quat_round_trip_and_sign() -> None:
    for R in random_rotations(50):
        q = matrix_to_quat_xyzw(R)
        assert q[3] >= 0.0
        assert np.linalg.norm(q) == pytest.approx(1.0, abs=ATOL)
        close(quat_xyzw_to_matrix(q), R)


# ---- log / exp


def test_exp3_hand_values() -> None:
    close(exp3((0.0, 0.0, math.pi / 2)), RZ90)
    close(exp3((math.pi / 2, 0.0, 0.0)), RX90)
    close(exp3(np.zeros(3)), np.eye(3))


def test_log3_hand_values() -> None:
    close(log3(RZ90), [0.0, 0.0, math.pi / 2])
    close(log3(np.eye(3)), [0.0, 0.0, 0.0])
    # Half turn about x: either sign of the axis is right.
    w = log3(np.diag([1.0, -1.0, -1.0]))
    close(np.abs(w), [math.pi, 0.0, 0.0])


def test_log_exp_round_trips() -> None:
    for R in random_rotations(50):
        assert_rotation(R)
        w = log3(R)
        assert np.linalg.norm(w) <= math.pi + ATOL
        close(exp3(w), R)


def test_log3_small_and_near_pi() -> None:
    # Small angle: the series branch keeps full relative accuracy.
    close(log3(exp3((0.0, 0.0, 1e-8))), [0.0, 0.0, 1e-8], atol=1e-20)
    # Just short of a half turn about (1, 2, -2) / 3: the symmetric-part branch.
    axis = np.array([1.0, 2.0, -2.0]) / 3.0
    angle = math.pi - 1e-7
    close(log3(exp3(axis * angle)), axis * angle, atol=1e-8)
    # Either side of the branch switch (cos = -0.9) agrees with the direct formula.
    for angle in (math.acos(-0.9) - 1e-6, math.acos(-0.9) + 1e-6):
        close(log3(exp3(axis * angle)), axis * angle, atol=1e-12)


# ---- slerp


def test_slerp_end_points_and_halfway() -> None:
    Ra, Rb = np.eye(3), RZ90
    close(slerp_matrix(Ra, Rb, 0.0), Ra)
    close(slerp_matrix(Ra, Rb, 1.0), Rb)
    close(slerp_matrix(Ra, Rb, 0.5), yaw_matrix(math.pi / 4))
    close(slerp_matrix(Ra, Rb, 0.25), yaw_matrix(math.pi / 8))


def test_slerp_takes_the_short_way() -> None:
    # From yaw +170 deg to yaw -170 deg the short way passes 180 deg, not 0.
    a, b = math.radians(170.0), math.radians(-170.0)
    close(slerp_matrix(yaw_matrix(a), yaw_matrix(b), 0.5), yaw_matrix(math.pi))


def test_slerp_matches_log_exp_definition() -> None:
    Rs = random_rotations(20, seed=7)
    for Ra, Rb in itertools.pairwise(Rs):
        w = log3(Ra.T @ Rb)
        for t in (0.0, 0.3, 0.5, 1.0, 1.4, -0.2):
            close(slerp_matrix(Ra, Rb, t), Ra @ exp3(t * w), atol=1e-10)


def test_slerp_of_equal_rotations() -> None:
    R = yaw_matrix(0.7)
    close(slerp_matrix(R, R.copy(), 0.3), R)
    out = np.zeros((3, 3))
    assert slerp_matrix(R, R.copy(), 0.3, out=out) is out
    close(out, R)


def test_slerp_out_may_alias_input() -> None:
    Ra = np.eye(3)
    out = Ra.copy()
    slerp_matrix(out, RZ90, 0.5, out=out)
    close(out, yaw_matrix(math.pi / 4))


# ---- look_at


def test_look_at_yaw() -> None:
    close(look_at_matrix((1.0, 1.0, 0.0)), [[H, -H, 0], [H, H, 0], [0, 0, 1]])
    close(look_at_matrix((0.0, 3.0, 0.0), horizontal=True), RZ90)


def test_look_at_pitch_and_horizontal() -> None:
    # Up and forward at 45 deg: x = (1, 0, 1)/sqrt2, z = (-1, 0, 1)/sqrt2, y = z x x = +y.
    close(look_at_matrix((1.0, 0.0, 1.0)), [[H, 0, -H], [0, 1, 0], [H, 0, H]])
    # Horizontal keeps only the heading.
    close(look_at_matrix((1.0, 0.0, 1.0), horizontal=True), np.eye(3))


def test_look_at_fallbacks() -> None:
    fb = yaw_matrix(0.5)
    # Zero direction: the fallback (identity by default).
    close(look_at_matrix((0.0, 0.0, 0.0)), np.eye(3))
    close(look_at_matrix((0.0, 0.0, 0.0), fallback=fb), fb)
    # Horizontal and straight up: the fallback.
    close(look_at_matrix((0.0, 0.0, 2.0), horizontal=True), np.eye(3))
    close(look_at_matrix((0.0, 0.0, 2.0), horizontal=True, fallback=fb), fb)
    # Not horizontal, straight up: pitched up from the fallback heading, z = -x_fallback.
    close(look_at_matrix((0.0, 0.0, 2.0)), [[0, 0, -1], [0, 1, 0], [1, 0, 0]])
    # Straight down: z = +x_fallback.
    close(look_at_matrix((0.0, 0.0, -2.0)), [[0, 0, 1], [0, 1, 0], [-1, 0, 0]])
    # Fallback already looking up: its z axis is kept.
    up = look_at_matrix((0.0, 0.0, 1.0))
    close(look_at_matrix((0.0, 0.0, 1.0), fallback=up), up)


def test_look_at_out_and_fallback_alias() -> None:
    R = yaw_matrix(0.5)
    r = look_at_matrix((0.0, 0.0, 0.0), fallback=R, out=R)
    assert r is R
    close(R, yaw_matrix(0.5))
    look_at_matrix((0.0, 1.0, 0.0), fallback=R, out=R)
    close(R, RZ90)


def test_look_at_always_a_rotation() -> None:
    rng = np.random.default_rng(5)
    for d in rng.normal(size=(50, 3)):
        for horizontal in (False, True):
            R = look_at_matrix(d, horizontal=horizontal)
            assert_rotation(R)
            x = d.copy()
            if horizontal:
                x[2] = 0.0
            close(R[:, 0], x / np.linalg.norm(x))
            assert R[2, 2] >= -ATOL  # z never points down


def test_look_at_errors() -> None:
    with pytest.raises(GeometryError, match="up vector is zero"):
        look_at_matrix((1.0, 0.0, 0.0), up=(0.0, 0.0, 0.0))
    with pytest.raises(GeometryError, match="3-vector"):
        look_at_matrix((1.0, 0.0))


# ---- the float (nine row-major floats) variants used per tick by the target graph


def _flat(R: np.ndarray) -> tuple[float, ...]:
    return tuple(R.ravel().tolist())


def test_slerp_flat_is_slerp_matrix_on_floats() -> None:
    # Same arithmetic on the same numbers, so equal exactly (not just to round-off).
    rng = np.random.default_rng(3)
    for _ in range(200):
        Ra, Rb = exp3(rng.normal(size=3)), exp3(rng.normal(size=3))
        t = float(rng.uniform(-0.5, 1.5))
        assert slerp_flat(_flat(Ra), _flat(Rb), t) == _flat(slerp_matrix(Ra, Rb, t))
    a = _flat(RZ90)
    assert slerp_flat(a, a, 0.3) is a  # equal rotations: the input itself, no arithmetic


def test_look_at_flat_is_look_at_matrix_on_floats() -> None:
    rng = np.random.default_rng(4)
    directions = [rng.normal(size=3) for _ in range(100)]
    directions += [np.array([0.0, 0.0, 2.0]), np.array([0.0, 0.0, -1.0]), np.zeros(3)]
    for d in directions:
        fallback = exp3(rng.normal(size=3))
        for horizontal in (False, True):
            for fb in (None, fallback):
                expected = _flat(look_at_matrix(d, horizontal=horizontal, fallback=fb))
                got = look_at_flat(
                    tuple(d.tolist()), horizontal=horizontal,
                    fallback=None if fb is None else _flat(fb),
                )
                assert got == expected, (d, horizontal, fb)
    # No x axis: the fallback object itself comes back (callers keep their value).
    fb9 = _flat(RZ90)
    assert look_at_flat((0.0, 0.0, 0.0), fallback=fb9) is fb9
    assert look_at_flat((0.0, 0.0, 1.0), horizontal=True, fallback=fb9) is fb9
    assert look_at_flat((0.0, 0.0, 0.0)) == IDENTITY9
    with pytest.raises(GeometryError):
        look_at_flat((1.0, 0.0, 0.0), up=(0.0, 0.0, 0.0))


def test_flat_pq_maths_matches_the_matrix_maths() -> None:
    """compose/relative/invert on (p, q) floats (TF lookups) agree with 4x4 matrix products."""
    from motion_graph.geometry.flat import compose_pq, invert_pq, relative_pq

    rng = np.random.default_rng(7)

    def pq(R: np.ndarray, p: np.ndarray) -> tuple[tuple[float, ...], tuple[float, ...]]:
        return tuple(float(v) for v in p), tuple(float(v) for v in matrix_to_quat_xyzw(R))

    def T(p: tuple[float, ...], q: tuple[float, ...]) -> np.ndarray:
        out = np.eye(4)
        out[:3, :3] = quat_xyzw_to_matrix(np.array(q))
        out[:3, 3] = p
        return out

    for R_ab, R_bc in zip(random_rotations(20, seed=3), random_rotations(20, seed=4),
                          strict=True):
        p_ab, q_ab = pq(R_ab, rng.uniform(-2, 2, 3))
        p_bc, q_bc = pq(R_bc, rng.uniform(-2, 2, 3))
        T_ac = T(p_ab, q_ab) @ T(p_bc, q_bc)
        np.testing.assert_allclose(T(*compose_pq(p_ab, q_ab, p_bc, q_bc)), T_ac, atol=1e-12)
        np.testing.assert_allclose(T(*invert_pq(p_ab, q_ab)), np.linalg.inv(T(p_ab, q_ab)),
                                   atol=1e-12)
        p_ac, q_ac = pq(T_ac[:3, :3], T_ac[:3, 3])
        np.testing.assert_allclose(T(*relative_pq(p_ab, q_ab, p_ac, q_ac)), T(p_bc, q_bc),
                                   atol=1e-12)

"""Jacobian IK on the ball-jointed character: the step on SO(3) (real Pinocchio, fixed seeds).

The character (urdf/ball_character.urdf) has six ball joints (Pinocchio spherical joints,
nq 4, nv 3) and two hinges. The step's velocity columns are the joints' velocities (a ball
joint's angular velocity in its own frame), it integrates on the configuration manifold
(``q ⊕ dq dt``, pinocchio.integrate), pulls toward the rest posture by ``q_rest ⊖ q``
(pinocchio.difference) and keeps the ball joints inside their swing-twist limits.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from motion_graph import jit
from motion_graph.ik import IkSettings, IkSolver
from motion_graph.robot import PartMap, RobotModel
from motion_graph.robot.joints import BallJoint, JointInfo, ball_swing_twist

ROOT = Path(__file__).resolve().parents[1]
TOL_M = 1e-3  # the IK accuracy spec [m]
# Central differences with h = 1e-6 rad, as test_ik.py: rounding ~1e-10, truncation ~1e-13.
FD_TOL = 1e-7
EPS = float(np.finfo(float).eps)


@pytest.fixture(scope="module")
def robot() -> RobotModel:
    return RobotModel.from_urdf(ROOT / "urdf" / "ball_character.urdf", base_position=(0, 0, 0.95))


@pytest.fixture(scope="module")
def part_map(robot: RobotModel) -> PartMap:
    return PartMap.load(ROOT / "config" / "part_maps" / "ball_character.yaml", robot)


@pytest.fixture()
def ik(robot: RobotModel, part_map: PartMap) -> IkSolver:
    return IkSolver(robot, part_map)


def joint(robot: RobotModel, name: str) -> JointInfo:
    return next(j for j in robot.layout.joints if j.name == name)


def ball(robot: RobotModel, name: str) -> tuple[BallJoint, int]:
    j = joint(robot, name)
    assert j.ball is not None
    return j.ball, j.idx_q


def set_targets(ik: IkSolver, robot: RobotModel, goal: np.ndarray) -> None:
    ik.targets.clear()
    ik.set_target("right_hand", robot.frame_pose(goal, "r_hand")[0])
    ik.set_target("left_hand", robot.frame_pose(goal, "l_hand")[0])
    p, rot = robot.frame_pose(goal, "gaze")
    ik.set_target("gaze", p + rot[:, 0])


def test_the_model_has_spherical_joints(robot: RobotModel) -> None:
    model = robot.model
    kinds = {j.name: model.joints[i + 1].shortname() for i, j in enumerate(robot.layout.joints)}
    balls = ("waist", "neck", "r_shoulder", "l_shoulder", "r_wrist", "l_wrist")
    assert {n: kinds[n] for n in balls} == dict.fromkeys(balls, "JointModelSpherical")
    assert kinds["r_elbow"] == kinds["l_elbow"] == "JointModelRevoluteUnaligned"  # axis -y
    assert (robot.nq, robot.nv) == (6 * 4 + 2, 6 * 3 + 2)


def test_task_jacobian_is_the_derivative_on_the_manifold(ik: IkSolver, robot: RobotModel) -> None:
    """Column j of J is d res / d eps_j at q ⊕ eps (a ball joint's: its own-frame rotation)."""
    rng = np.random.default_rng(11)
    ik.set_target("right_hand", [0.4, -0.3, 1.2])
    ik.set_target("left_hand", [0.3, 0.3, 1.0])
    ik.set_target("head", [0.05, 0.0, 1.5])
    ik.set_target("gaze", [1.0, 0.4, 1.3], v=[0.1, 0.0, 0.0])
    h = 1e-6
    for _ in range(10):
        q = robot.random_q(rng)
        _, jac = ik.task_jacobian(q)
        assert jac.shape == (3 + 3 + 3 + 2, robot.nv)
        fd = np.empty_like(jac)
        for j in range(robot.nv):
            e = np.zeros(robot.nv)
            e[j] = h
            plus = ik.task_jacobian(robot.integrate(q, e))[0]
            minus = ik.task_jacobian(robot.integrate(q, -e))[0]
            fd[:, j] = (plus - minus) / (2 * h)
        np.testing.assert_allclose(jac, fd, atol=FD_TOL, rtol=0)


def test_step_integrates_on_the_manifold(ik: IkSolver, robot: RobotModel) -> None:
    """q_next = pinocchio.integrate(q, dq dt), unit quaternions, always inside the limits."""
    rng = np.random.default_rng(5)
    for trial in range(12):
        set_targets(ik, robot, robot.random_q(rng))
        if trial % 3 == 0:  # out of reach: limits and error damping
            ik.set_target("right_hand", [0.2, -1.5, 2.2])
        q = robot.random_q(rng)
        for _ in range(40):
            q_next, dq = ik.step(q, dt_s=0.01)
            assert q_next.shape == (robot.nq,) and dq.shape == (robot.nv,)
            np.testing.assert_allclose(pin.integrate(robot.model, q, dq * 0.01), q_next,
                                       atol=1e-12, rtol=0)  # fmt: skip
            assert robot.within_limits(q_next, 1e-9)
            for _, b in robot.layout.balls:
                iq = joint(robot, b.name).idx_q
                assert abs(np.linalg.norm(q_next[iq : iq + 4]) - 1.0) < 1e-12
            q = q_next


def test_reaches_fk_targets_within_1mm(robot: RobotModel, part_map: PartMap) -> None:
    """(Self-collision avoidance off: a random posture may put a forearm inside the torso,
    and a body-aware IK rightly stops 2 cm short of such a target.)"""
    ik = IkSolver(robot, part_map, IkSettings(collision=False))
    rng = np.random.default_rng(2)
    for _ in range(20):
        set_targets(ik, robot, robot.random_q(rng))
        res = ik.solve(part_map.rest_q, tol_m=TOL_M)
        assert res.success, (res.error_m, res.error_rad)
        assert robot.within_limits(res.q, 1e-9)


def test_rest_pull_is_the_geodesic_to_the_rest_posture(
    robot: RobotModel, part_map: PartMap
) -> None:
    """Without tasks, dq = k_ns (q_rest ⊖ q) (pinocchio.difference), within the speed limits:
    a hinge's velocity clipped to its limit, a ball joint's angular velocity scaled until
    every axis is within its limit. (No acceleration limits, as a first step starts from
    rest, and no collision pairs, which random postures bring within their margin.)"""
    ik = IkSolver(robot, part_map, IkSettings(effort_fraction=0.0, collision=False))
    rng = np.random.default_rng(8)
    k_ns = ik.settings.nullspace_gain
    vlim = robot.velocity_limit
    for _ in range(10):
        q = robot.random_q(rng)
        _, dq = ik.step(q, dt_s=0.001)
        pull = k_ns * pin.difference(robot.model, q, part_map.rest_q)
        want = np.clip(pull, -vlim, vlim)
        for j in robot.layout.joints:
            if j.ball is not None:
                s = slice(j.idx_v, j.idx_v + 3)
                want[s] = pull[s] / max(1.0, float(np.max(np.abs(pull[s]) / vlim[s])))
        np.testing.assert_allclose(dq, want, atol=1e-12, rtol=0)
    # ... and it gets there along SO(3): a shoulder turned by 2.5 rad comes back to rest.
    q = np.array(part_map.rest_q)
    _, iq = ball(robot, "r_shoulder")
    q[iq : iq + 4] = pin.Quaternion(pin.exp3(np.array([-0.9, -2.0, 1.2]))).coeffs()
    q = robot.clip(q)
    for _ in range(600):
        q, _ = ik.step(q, dt_s=0.01)
    assert np.linalg.norm(pin.difference(robot.model, q, part_map.rest_q)) < 1e-4


def test_weights_and_rest_posture_are_per_ball_joint(robot: RobotModel, part_map: PartMap) -> None:
    waist = joint(robot, "waist")
    assert part_map.weights.shape == (robot.nv,)
    np.testing.assert_array_equal(part_map.weights[waist.idx_v : waist.idx_v + 3], 10.0)
    sh = joint(robot, "r_shoulder")
    pos, _ = robot.layout.to_scalar(np.array(part_map.rest_q))
    np.testing.assert_allclose(pos[sh.idx_v : sh.idx_v + 3], [-0.2, -0.15, 0.0], atol=1e-12)


def test_heavier_ball_joint_moves_less(robot: RobotModel) -> None:
    """A ball joint's weight scales its whole angular velocity (isotropic per joint). (No
    acceleration limits: from rest they would cap the light waist's first step.)"""
    text = (ROOT / "config" / "part_maps" / "ball_character.yaml").read_text()
    light = PartMap.from_string(text.replace("waist: 10.0", "waist: 0.2"), robot)
    heavy = PartMap.from_string(text.replace("waist: 10.0", "waist: 50.0"), robot)
    moved = []
    for pm in (light, heavy):
        ik = IkSolver(robot, pm, IkSettings(effort_fraction=0.0))
        ik.set_target("right_hand", robot.frame_pose(pm.rest_q, "r_hand")[0] + [0.01, 0.005, 0.01])
        _, dq = ik.step(np.array(pm.rest_q), dt_s=0.01)
        w = joint(robot, "waist")
        moved.append(float(np.linalg.norm(dq[w.idx_v : w.idx_v + 3])))
    assert moved[1] < 0.3 * moved[0]  # measured: 0.60 vs 0.14 rad/s


def test_ball_joint_at_its_swing_limit_slides_along_it(
    robot: RobotModel, part_map: PartMap
) -> None:
    """A target behind and out to the right: reached only with the shoulder on the edge of
    its swing cone. The swing is frozen outward and slides along the limit, held on it (a
    clamped-only shoulder chattered on and off the limit and settled 11 mm short).
    (Without the effort-based acceleration limits: with them the waist, limited to about
    6 rad/s², takes longer than this run to get there.)"""
    ik = IkSolver(robot, part_map, IkSettings(effort_fraction=0.0))
    b, iq = ball(robot, "r_shoulder")
    target = np.array([-0.6, -0.5, 1.2])
    ik.set_target("right_hand", target)
    q = np.array(part_map.rest_q)
    frozen: set[str] = set()
    for _ in range(600):
        q, _ = ik.step(q, dt_s=0.01)
        frozen |= set(ik.last_frozen)
        assert ball_swing_twist(q, b, iq)[0] <= 1.0 + 1e-12
    assert "r_shoulder.swing" in frozen
    assert ball_swing_twist(q, b, iq)[0] == pytest.approx(1.0, abs=1e-9)
    assert np.linalg.norm(robot.frame_pose(q, "r_hand")[0] - target) < 1e-5
    _, dq = ik.step(q, dt_s=0.01)
    assert np.abs(dq).max() < 1e-3  # settled, no chatter


def test_twist_limit_freezes_the_twist(robot: RobotModel, part_map: PartMap) -> None:
    """The neck turned to its twist limit, the gaze 0.3 rad further: the neck's twist is
    frozen and the waist turns instead (a clipped neck would leave the gaze short).
    (Without acceleration limits: from rest the waist may gain only 0.06 rad/s a step.)"""
    ik = IkSolver(robot, part_map, IkSettings(effort_fraction=0.0))
    nb, iq = ball(robot, "neck")
    q = np.array(part_map.rest_q)
    q[iq : iq + 4] = [0.0, 0.0, np.sin(nb.twist_upper / 2), np.cos(nb.twist_upper / 2)]
    p, _ = robot.frame_pose(q, "gaze")
    yaw = nb.twist_upper + 0.3
    target = p + 2.0 * np.array([np.cos(yaw), np.sin(yaw), 0.0])
    ik.set_target("gaze", target)
    waist = joint(robot, "waist")
    q1, dq = ik.step(q, dt_s=0.01)
    assert "neck.twist" in ik.last_frozen
    assert dq[waist.idx_v + 2] > 0.5  # the waist twists left [rad/s]
    for _ in range(300):
        q1, _ = ik.step(q1, dt_s=0.01)
        assert robot.within_limits(q1, 1e-9)
    assert ik.errors(q1)[1] < 1e-3
    assert ball_swing_twist(q1, ball(robot, "waist")[0], waist.idx_q)[1] > 0.2


def test_speed_limits_apply_per_axis(robot: RobotModel, part_map: PartMap) -> None:
    ik = IkSolver(robot, part_map, IkSettings(max_joint_step_rad=0.01, velocity_scale=0.5))
    ik.set_target("right_hand", [0.6, -0.2, 1.5])
    q = np.array(part_map.rest_q)
    for dt in (0.001, 0.01, 0.1):
        q_next, dq = ik.step(q, None, dt)
        assert np.all(np.abs(dq) * dt <= 0.01 + 1e-12)
        assert np.all(np.abs(dq) <= 0.5 * robot.velocity_limit * (1 + 1e-9))
        assert np.abs(pin.difference(robot.model, q, q_next)).max() > 0.0


def test_non_unit_quaternions_are_normalised(
    ik: IkSolver, robot: RobotModel, part_map: PartMap
) -> None:
    ik.set_target("right_hand", [0.35, -0.25, 1.2])
    q = np.array(part_map.rest_q)
    scaled = q.copy()
    for _, b in robot.layout.balls:
        iq = joint(robot, b.name).idx_q
        scaled[iq : iq + 4] *= 1.5
    a = ik.step(q, dt_s=0.01)
    other = IkSolver(robot, part_map)
    other.set_target("right_hand", [0.35, -0.25, 1.2])
    c = other.step(scaled, dt_s=0.01)
    np.testing.assert_allclose(a[0], c[0], atol=1e-14)
    np.testing.assert_allclose(a[1], c[1], atol=1e-12)


@pytest.mark.skipif(not jit.ENABLED, reason="numba is not installed or MOTION_GRAPH_JIT=0")
def test_compiled_step_agrees_with_python(robot: RobotModel, part_map: PartMap) -> None:
    """As test_ik_kernel.py: same discrete choices, round-off-sized differences (bounded by
    κ(J W⁻¹ Jᵀ + λ0² I) n ε, with 16 for the rounding stages)."""
    fast = IkSolver(robot, part_map, IkSettings(compiled=True))
    ref = IkSolver(robot, part_map, IkSettings(compiled=False))
    rng = np.random.default_rng(20191)
    frozen = 0
    for trial in range(10):
        goal = robot.random_q(rng)
        for s in (fast, ref):
            set_targets(s, robot, goal)
            if trial % 3 == 0:
                s.set_target("right_hand", [-0.6, -0.5, 1.0])
        q = robot.random_q(rng)
        for _ in range(20):
            qf, dqf = fast.step(q.copy(), dt_s=0.01)
            qr, dqr = ref.step(q.copy(), dt_s=0.01)
            assert fast.last_frozen == ref.last_frozen
            frozen += bool(ref.last_frozen)
            _, jac = ref.task_jacobian(q)
            a0 = (jac / part_map.weights) @ jac.T + ref.settings.damping**2 * np.eye(jac.shape[0])
            tol = 16 * robot.nv * EPS * float(np.linalg.cond(a0)) * max(1.0, np.abs(dqr).max())
            np.testing.assert_allclose(dqf, dqr, atol=tol, rtol=0)
            np.testing.assert_allclose(qf, qr, atol=tol * 0.01 + 1e-15, rtol=0)
            q = qr
    assert frozen > 0


def test_joint_distances_measure_a_ball_joint_by_its_rotation_angle(
    robot: RobotModel, part_map: PartMap
) -> None:
    """The controller's tracking error: a ball joint turned by 0.3 rad is 0.3 rad off (its
    quaternion's coordinates differ by less), a hinge by its angle, the rest by nothing."""
    q0 = np.array(part_map.rest_q)
    v = np.zeros(robot.nv)
    sh, el = joint(robot, "r_shoulder"), joint(robot, "r_elbow")
    v[sh.idx_v : sh.idx_v + 3] = 0.3 * np.array([0.6, 0.0, 0.8])
    v[el.idx_v] = 0.1
    d = robot.joint_distances(q0, robot.integrate(q0, v))
    names = [j.name for j in robot.layout.joints]
    assert d.shape == (len(names),)
    assert d[names.index("r_shoulder")] == pytest.approx(0.3, abs=1e-9)
    assert d[names.index("r_elbow")] == pytest.approx(0.1, abs=1e-9)
    others = [x for n, x in zip(names, d, strict=True) if n not in ("r_shoulder", "r_elbow")]
    assert max(others) < 1e-9

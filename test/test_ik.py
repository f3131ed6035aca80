"""Jacobian IK on the demo character (real Pinocchio, real URDF, fixed seeds)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from motion_graph.errors import ConfigError
from motion_graph.ik import IkSettings, IkSolver, IkTargetError, IkTargets
from motion_graph.robot import PartMap, RobotModel

ROOT = Path(__file__).resolve().parents[1]
URDF = ROOT / "urdf" / "character.urdf"
FRAMES = {"right_hand": "r_hand", "left_hand": "l_hand", "head": "head"}
TOL_M = 1e-3  # the IK accuracy spec [m]


@pytest.fixture()
def ik(robot: RobotModel, part_map: PartMap) -> IkSolver:
    return IkSolver(robot, part_map)


def aim_point(robot: RobotModel, q: np.ndarray, distance_m: float) -> np.ndarray:
    p, rot = robot.frame_pose(q, "gaze")
    return p + distance_m * rot[:, 0]


def fd_jacobian(ik: IkSolver, q: np.ndarray, h: float = 1e-6) -> np.ndarray:
    cols = []
    for j in range(q.size):
        e = np.zeros(q.size)
        e[j] = h
        cols.append((ik.task_jacobian(q + e)[0] - ik.task_jacobian(q - e)[0]) / (2 * h))
    return np.stack(cols, axis=1)


# Central differences with h = 1e-6 rad: rounding ~ 1e-16 * |r| / h ~ 1e-10 and truncation
# ~ h² |r'''| / 6 ~ 1e-13 (lever arms ~ 1 m); 1e-7 leaves three orders of margin.
FD_TOL = 1e-7


def test_position_and_aim_jacobians_match_finite_differences(
    ik: IkSolver, robot: RobotModel
) -> None:
    rng = np.random.default_rng(11)
    ik.set_target("right_hand", [0.4, -0.3, 1.2])
    ik.set_target("left_hand", [0.3, 0.3, 1.0])
    ik.set_target("head", [0.05, 0.0, 1.5])
    ik.set_target("gaze", [1.0, 0.4, 1.3], v=[0.1, 0.0, 0.0])
    layout = {part: (r0, n) for part, r0, n in ik.task_layout()}
    assert layout["gaze"][1] == 2 and layout["right_hand"][1] == 3
    for _ in range(12):
        q = robot.random_q(rng)
        residual, jac = ik.task_jacobian(q)
        np.testing.assert_allclose(jac, fd_jacobian(ik, q), atol=FD_TOL, rtol=0)
        # Position residual is p - p_des.
        r0, _ = layout["right_hand"]
        p, _ = robot.frame_pose(q, "r_hand")
        np.testing.assert_allclose(residual[r0 : r0 + 3], p - [0.4, -0.3, 1.2], atol=1e-12)


def test_aim_residual_vanishes_when_pointing_at_target(ik: IkSolver, robot: RobotModel) -> None:
    rng = np.random.default_rng(12)
    q = robot.random_q(rng)
    ik.set_target("gaze", aim_point(robot, q, 1.3))
    residual, _ = ik.task_jacobian(q)
    np.testing.assert_allclose(residual, 0.0, atol=1e-12)
    ik.set_target("gaze", aim_point(robot, q, -1.3))  # behind: residual 0 but the angle is π
    assert ik.errors(q)[1] == pytest.approx(np.pi)


def test_pose_orientation_rows_at_zero_error(robot: RobotModel) -> None:
    """Orientation rows are Jω (scaled), exact derivatives of -log3(R_des Rᵀ) at R = R_des."""
    pm = PartMap.from_string(
        "version: 1\nrobot: character\nparts:\n  right_hand: {frame: r_hand, task: pose}\n",
        robot,
    )
    ik = IkSolver(robot, pm)
    rng = np.random.default_rng(13)
    for _ in range(5):
        q = robot.random_q(rng)
        p, rot = robot.frame_pose(q, "r_hand")
        ik.set_target("right_hand", p, R=rot)
        _, jac = ik.task_jacobian(q)
        assert jac.shape == (6, robot.nq)
        np.testing.assert_allclose(jac, fd_jacobian(ik, q), atol=FD_TOL, rtol=0)


def test_reaches_fk_targets_within_1mm(ik: IkSolver, robot: RobotModel) -> None:
    """Targets from FK of random in-limit postures; Jacobian IK is local, so it starts from
    a posture within ±0.3 rad of the target posture on every joint."""
    rng = np.random.default_rng(21)
    for _ in range(24):
        q_goal = robot.random_q(rng)
        for part, frame in FRAMES.items():
            ik.set_target(part, robot.frame_pose(q_goal, frame)[0])
        ik.set_target("gaze", aim_point(robot, q_goal, 1.0))
        q0 = robot.clip(q_goal + rng.uniform(-0.3, 0.3, robot.nq))
        res = ik.solve(q0, tol_m=TOL_M, tol_rad=TOL_M / 1.0, max_iters=200)
        assert res.success, res
        assert res.error_m <= TOL_M
        assert robot.within_limits(res.q)
        for part, frame in FRAMES.items():
            p, _ = robot.frame_pose(res.q, frame)
            assert np.linalg.norm(p - ik.targets.p[ik.targets.slot(part)]) <= TOL_M


def test_from_neutral_with_joints_at_limits(ik: IkSolver, robot: RobotModel) -> None:
    """The elbows are at their lower limit in the neutral posture: freezing, not clipping."""
    q_goal = np.zeros(robot.nq)
    q_goal[robot.joint_index("r_shoulder_pitch")] = -0.8
    q_goal[robot.joint_index("r_elbow")] = 1.2
    ik.set_target("right_hand", robot.frame_pose(q_goal, "r_hand")[0])
    assert robot.neutral[robot.joint_index("r_elbow")] == robot.lower[robot.joint_index("r_elbow")]
    res = ik.solve(robot.neutral, tol_m=TOL_M, max_iters=200)
    assert res.success, res


def test_every_step_stays_within_limits_and_finite(ik: IkSolver, robot: RobotModel) -> None:
    """Random targets around the character, many out of reach."""
    rng = np.random.default_rng(31)
    lo, hi = np.array([-1.0, -1.5, 0.0]), np.array([1.8, 1.5, 2.5])
    q = np.array(ik.part_map.rest_q)
    vmax = robot.velocity_limit
    for _ in range(20):
        for part in ("right_hand", "left_hand", "head", "gaze"):
            ik.set_target(part, rng.uniform(lo, hi), v=rng.uniform(-1.0, 1.0, 3))
        for _ in range(25):
            q_next, dq = ik.step(q, None, 0.02)
            assert np.all(np.isfinite(q_next)) and np.all(np.isfinite(dq))
            assert np.all(q_next >= robot.lower) and np.all(q_next <= robot.upper)
            assert np.all(np.abs(dq) <= vmax * (1 + 1e-9))
            np.testing.assert_allclose(q + dq * 0.02, q_next, atol=1e-12)
            q = q_next


def test_step_respects_velocity_and_step_limits(robot: RobotModel, part_map: PartMap) -> None:
    ik = IkSolver(robot, part_map, IkSettings(max_joint_step_rad=0.01, velocity_scale=0.5))
    ik.set_target("right_hand", [0.6, -0.2, 1.5])
    q = np.array(part_map.rest_q)
    for dt in (0.001, 0.01, 0.1):
        q_next, dq = ik.step(q, None, dt)
        step = np.abs(q_next - q)
        assert np.all(step <= 0.01 + 1e-12)
        assert np.all(np.abs(dq) <= 0.5 * robot.velocity_limit * (1 + 1e-9))
        assert step.max() > 0.0


def test_null_space_pulls_toward_rest_without_moving_the_hand(
    ik: IkSolver, robot: RobotModel, part_map: PartMap
) -> None:
    rest = np.array(part_map.rest_q)
    q = rest.copy()
    for joint, value in (("r_shoulder_pitch", -1.2), ("r_shoulder_yaw", 0.8), ("r_elbow", 1.4),
                         ("r_wrist_pitch", 0.6), ("waist_yaw", 0.3)):  # fmt: skip
        q[robot.joint_index(joint)] = value
    target, _ = robot.frame_pose(q, "r_hand")
    ik.set_target("right_hand", target)
    w = part_map.weights
    arm = [robot.joint_index(n) for n in robot.joint_names if n.startswith(("r_", "waist"))]
    start = float(np.sqrt(np.sum(w[arm] * (q - rest)[arm] ** 2)))
    previous = start
    for _ in range(300):
        q, _ = ik.step(q, None, 0.01)
        hand, _ = robot.frame_pose(q, "r_hand")
        assert np.linalg.norm(hand - target) <= TOL_M
        dist = float(np.sqrt(np.sum(w[arm] * (q - rest)[arm] ** 2)))
        assert dist <= previous + 1e-9
        previous = dist
    assert previous < start
    # Joints that no task uses go all the way to rest: e^(-k t) = e^(-2 * 3) of the offset.
    assert np.allclose(q[robot.joint_index("neck_yaw")], rest[robot.joint_index("neck_yaw")])


def test_unreachable_target_gives_the_closest_pose(ik: IkSolver, robot: RobotModel) -> None:
    target = np.array([1.5, -0.6, 1.4])  # beyond the arm + lean
    ik.set_target("right_hand", target)
    res = ik.solve(ik.part_map.rest_q, tol_m=TOL_M, max_iters=400)
    assert not res.success
    assert np.all(np.isfinite(res.q)) and robot.within_limits(res.q)
    best = res.error_m
    assert best == pytest.approx(np.linalg.norm(robot.frame_pose(res.q, "r_hand")[0] - target))
    rng = np.random.default_rng(41)
    for _ in range(100):
        q = robot.clip(res.q + rng.uniform(-0.05, 0.05, robot.nq))
        d = float(np.linalg.norm(robot.frame_pose(q, "r_hand")[0] - target))
        assert d >= best - TOL_M
    # The arm is (nearly) straight: the elbow is within its first 0.2 rad of 2.5.
    assert res.q[robot.joint_index("r_elbow")] < 0.2


def test_singular_stretched_arm_gives_finite_output(ik: IkSolver, robot: RobotModel) -> None:
    q = np.zeros(robot.nq)
    q[robot.joint_index("r_shoulder_pitch")] = -np.pi / 2  # arm straight forward, elbow 0
    hand, _ = robot.frame_pose(q, "r_hand")
    shoulder, _ = robot.frame_pose(q, "r_shoulder_link")
    along = (hand - shoulder) / np.linalg.norm(hand - shoulder)
    for target in (hand + 0.5 * along, hand + 1e-9 * along, hand - 0.2 * along, hand):
        ik.set_target("right_hand", target)
        q_next, dq = ik.step(q, None, 0.01)
        assert np.all(np.isfinite(q_next)) and np.all(np.isfinite(dq))
        assert robot.within_limits(q_next)
    # From the singular posture, a target 0.2 m closer along the arm is still reached.
    ik.set_target("right_hand", hand - 0.2 * along)
    assert ik.solve(q, tol_m=TOL_M, max_iters=200).success


def test_feed_forward_tracks_a_moving_target(robot: RobotModel, part_map: PartMap) -> None:
    """A target moving at v: with feed-forward the lag vanishes; without, it tends to
    v / K for a first-order loop (K = position gain). A step from tick k aims at the
    target of tick k + 1, p0 + v (k + 1) dt. (The path ends 2 cm from the pelvis, inside
    the collision influence distance: collision avoidance is off for this test.)"""
    ik = IkSolver(robot, part_map, IkSettings(collision=False))
    q0 = np.array(ik.part_map.rest_q)
    p0, _ = robot.frame_pose(q0, "r_hand")
    v = np.array([0.0, 0.1, 0.05])
    dt = 0.005
    lags = {}
    for use_ff in (True, False):
        q = q0.copy()
        for k in range(200):
            ik.set_target("right_hand", p0 + v * k * dt, v=v if use_ff else None)
            q, _ = ik.step(q, None, dt)
        p, _ = robot.frame_pose(q, "r_hand")
        lags[use_ff] = float(np.linalg.norm(p0 + v * 200 * dt - p))
    k_gain = ik.settings.position_gain
    expected = float(np.linalg.norm(v)) / k_gain
    assert lags[True] < 0.1 * expected
    assert lags[False] == pytest.approx(expected, rel=0.02)


def test_inactive_parts_are_not_tasks(ik: IkSolver, robot: RobotModel, part_map: PartMap) -> None:
    q = robot.random_q(np.random.default_rng(51))
    other = IkSolver(robot, part_map)
    ik.set_target("right_hand", [0.4, -0.3, 1.2])
    other.set_target("right_hand", [0.4, -0.3, 1.2])
    other.set_target("left_hand", [0.4, 0.3, 1.2])
    other.deactivate("left_hand")
    assert other.targets.active_parts == ("right_hand",)
    a = ik.step(q, None, 0.01)
    b = other.step(q, None, 0.01)
    np.testing.assert_array_equal(a[0], b[0])
    # With no task at all the posture relaxes toward rest.
    ik.targets.clear()
    q_next, _ = ik.step(q, None, 0.01)
    assert np.linalg.norm(q_next - part_map.rest_q) < np.linalg.norm(q - part_map.rest_q)


def test_external_target_container(ik: IkSolver, robot: RobotModel, part_map: PartMap) -> None:
    targets = IkTargets(part_map)
    targets.set("left_hand", [0.3, 0.3, 1.1])
    q = np.array(part_map.rest_q)
    own = ik.step(q, None, 0.01)[0]
    ext = ik.step(q, targets, 0.01)[0]
    assert not np.array_equal(own, ext)  # own container is empty: rest pull only
    ik.set_target("left_hand", [0.3, 0.3, 1.1])
    np.testing.assert_array_equal(ik.step(q, None, 0.01)[0], ext)


def test_bad_targets_raise_and_keep_the_previous_target(ik: IkSolver) -> None:
    ik.set_target("right_hand", [0.4, -0.3, 1.2])
    for bad in ([np.nan, 0.0, 1.0], [np.inf, 0.0, 1.0], [1.0, 2.0]):
        with pytest.raises(IkTargetError):
            ik.set_target("right_hand", bad)
    with pytest.raises(IkTargetError):
        ik.set_target("right_hand", [0.4, -0.3, 1.2], v=[0.0, np.nan, 0.0])
    np.testing.assert_array_equal(ik.targets.p[ik.targets.slot("right_hand")], [0.4, -0.3, 1.2])
    with pytest.raises(IkTargetError, match="task 'none'"):
        ik.set_target("torso", [0.0, 0.0, 1.0])
    with pytest.raises(IkTargetError, match="'right_hand'"):
        ik.set_target("tail", [0.0, 0.0, 1.0])
    with pytest.raises(IkTargetError, match="pose"):
        ik.set_target("right_hand", [0.4, -0.3, 1.2], R=np.eye(3))
    q = np.zeros(ik.robot.nq)
    q[3] = np.nan
    with pytest.raises(IkTargetError):
        ik.step(q, None, 0.01)
    with pytest.raises(IkTargetError):
        ik.step(np.zeros(ik.robot.nq), None, 0.0)


def test_settings_are_validated() -> None:
    with pytest.raises(ConfigError):
        IkSettings(damping=0.0)
    with pytest.raises(ConfigError):
        IkSettings(velocity_scale=1.5)
    with pytest.raises(ConfigError):
        IkSettings(position_gain=float("nan"))


def test_part_poses_come_from_the_last_step(ik: IkSolver, robot: RobotModel) -> None:
    q = robot.random_q(np.random.default_rng(61))
    ik.set_target("right_hand", [0.4, -0.3, 1.2])
    ik.step(q, None, 0.01)
    poses = ik.part_poses()
    assert set(poses) == {"right_hand", "left_hand", "head", "gaze", "torso"}
    for part, (p, rot) in poses.items():
        frame = ik.part_map.part(part).frame
        p_ref, r_ref = robot.frame_pose(q, frame)
        np.testing.assert_allclose(p, p_ref, atol=1e-12)
        np.testing.assert_allclose(rot, r_ref, atol=1e-12)
    q2 = robot.random_q(np.random.default_rng(62))
    p2, _ = ik.part_poses(q2)["torso"]
    np.testing.assert_allclose(p2, robot.frame_pose(q2, "torso")[0], atol=1e-12)


def test_part_pose_arrays_and_poses_without_tasks(ik: IkSolver, robot: RobotModel) -> None:
    q = robot.random_q(np.random.default_rng(63))
    ik.targets.clear()
    ik.step(q, None, 0.01)  # no task: the kinematics must still be those of q
    positions, rotations = ik.part_pose_arrays()
    assert positions.shape == (5, 3) and rotations.shape == (5, 3, 3)
    for i, part in enumerate(ik.part_map.part_names):
        p_ref, r_ref = robot.frame_pose(q, ik.part_map.part(part).frame)
        np.testing.assert_allclose(positions[i], p_ref, atol=1e-12)
        np.testing.assert_allclose(rotations[i], r_ref, atol=1e-12)


def test_nan_written_in_place_gives_a_zero_step(ik: IkSolver, robot: RobotModel) -> None:
    q = np.array(ik.part_map.rest_q)
    ik.set_target("right_hand", [0.4, -0.3, 1.2])
    ik.targets.p[ik.targets.slot("right_hand")] = np.nan  # the unvalidated fast path
    q_next, dq = ik.step(q, None, 0.01)
    np.testing.assert_array_equal(q_next, q)
    np.testing.assert_array_equal(dq, 0.0)


def test_aim_with_an_oblique_axis_matches_finite_differences(robot: RobotModel) -> None:
    """An aim axis that is no frame axis: the rows use the whole triad, not a permutation."""
    pm = PartMap.from_string(
        "version: 1\nrobot: character\nparts:\n"
        "  gaze: {frame: gaze, task: aim, axis: [0.48, 0.6, 0.64]}\n",
        robot,
    )
    ik = IkSolver(robot, pm)
    rng = np.random.default_rng(14)
    for _ in range(8):
        q = robot.random_q(rng)
        ik.set_target("gaze", rng.uniform([-1.0, -1.0, 0.5], [1.5, 1.0, 2.0]), v=[0.2, 0.0, 0.1])
        _, jac = ik.task_jacobian(q)
        np.testing.assert_allclose(jac, fd_jacobian(ik, q), atol=FD_TOL, rtol=0)
    # Pointing the oblique axis at a point gives a zero residual there.
    p, rot = robot.frame_pose(q, "gaze")
    axis = np.array([0.48, 0.6, 0.64])
    ik.set_target("gaze", p + 0.9 * rot @ axis)
    np.testing.assert_allclose(ik.task_jacobian(q)[0], 0.0, atol=1e-12)
    assert ik.errors(q)[1] < 1e-7


def test_position_rows_are_pinocchio_frame_jacobians(ik: IkSolver, robot: RobotModel) -> None:
    """Position rows against pinocchio's own LOCAL_WORLD_ALIGNED frame Jacobian (to rounding)."""
    import pinocchio as pin

    for part, p in (("right_hand", [0.4, -0.3, 1.2]), ("left_hand", [0.3, 0.3, 1.0]),
                    ("head", [0.05, 0.0, 1.5])):  # fmt: skip
        ik.set_target(part, p)
    model = robot.model
    data = model.createData()
    rng = np.random.default_rng(15)
    for _ in range(10):
        q = robot.random_q(rng)
        _, jac = ik.task_jacobian(q)
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        for part, r0, n in ik.task_layout():
            fid = robot.frame_id(FRAMES[part])
            ref = pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            np.testing.assert_allclose(jac[r0 : r0 + n], ref[:3], atol=1e-12, rtol=0)


def test_aim_feed_forward_cancels_the_target_motion(ik: IkSolver, robot: RobotModel) -> None:
    """Aimed at a target moving sideways at v: one step with feed-forward keeps the aim to
    second order, without it the aim lags by the angle the target moved, |v| dt / dist."""
    q = np.array(ik.part_map.rest_q)  # at rest: no null-space pull
    p, rot = robot.frame_pose(q, "gaze")
    dist, dt = 1.3, 0.005
    t0 = p + dist * rot[:, 0]
    v = 0.5 * rot[:, 1]  # perpendicular to the gaze
    moved = float(np.linalg.norm(v)) * dt / dist  # [rad]
    lag = {}
    for use_ff in (True, False):
        ik.set_target("gaze", t0, v=v if use_ff else None)
        q_next, _ = ik.step(q, None, dt)
        ik.set_target("gaze", t0 + v * dt)
        lag[use_ff] = ik.errors(q_next)[1]
    assert lag[False] == pytest.approx(moved, rel=0.05)
    assert lag[True] < 0.05 * moved


def _step_of_fresh_solver(
    robot: RobotModel, part_map: PartMap, q: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    ik = IkSolver(robot, part_map)
    _set_cache_targets(ik)
    return ik.step(q.copy(), None, 0.01)


def _set_cache_targets(ik: IkSolver) -> None:
    ik.set_target("right_hand", [0.4, -0.3, 1.2], v=[0.0, 0.1, 0.0])
    ik.set_target("left_hand", [0.3, 0.35, 1.0])
    ik.set_target("gaze", [1.2, 0.3, 1.4], v=[0.0, 0.2, 0.0])


@pytest.mark.parametrize("case", ["same", "other", "in_place", "errors", "buffer_written"])
def test_reused_kinematics_give_the_step_of_a_fresh_solver(
    robot: RobotModel, part_map: PartMap, case: str
) -> None:
    """The step reuses the kinematics that part_pose_arrays / errors left at the same
    posture: the result must be that of a solver that computes them itself (exactly), and
    another posture, or the same array changed in place, must not reuse them."""
    rng = np.random.default_rng(72)
    q = robot.random_q(rng)
    ik = IkSolver(robot, part_map)
    _set_cache_targets(ik)
    if case == "errors":
        ik.errors(q)
    else:
        positions, rotations = ik.part_pose_arrays(q)
        if case == "buffer_written":  # the caller's arrays, not the solver's
            positions[:] = 0.0
            rotations[:] = 0.0
    if case == "other":
        q = robot.random_q(rng)
    elif case == "in_place":
        q[robot.joint_index("r_elbow")] += 0.2
    got = ik.step(q, None, 0.01)
    ref = _step_of_fresh_solver(robot, part_map, q)
    np.testing.assert_array_equal(got[0], ref[0])
    np.testing.assert_array_equal(got[1], ref[1])
    # And the part poses handed out after the step are those of q.
    positions, rotations = ik.part_pose_arrays()
    for i, part in enumerate(part_map.part_names):
        p_ref, r_ref = robot.frame_pose(q, part_map.part(part).frame)
        np.testing.assert_allclose(positions[i], p_ref, atol=1e-12)
        np.testing.assert_allclose(rotations[i], r_ref, atol=1e-12)


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")  # the 1e308 target
def test_set_position_is_the_checked_per_tick_path(ik: IkSolver) -> None:
    """set_position: same targets as set(), also for inactive parts, and finiteness checked."""
    t = ik.targets
    slot = t.slot("right_hand")
    t.set_position(slot, [0.4, -0.3, 1.2], [0.1, 0.0, 0.0])  # inactive: activates
    assert t.is_active("right_hand")
    version = t.version
    t.set_position(slot, (0.5, -0.3, 1.2), (0.0, 0.2, 0.0))  # the fast path
    assert t.version == version
    np.testing.assert_array_equal(t.p[slot], [0.5, -0.3, 1.2])
    np.testing.assert_array_equal(t.v[slot], [0.0, 0.2, 0.0])
    for p, v in (([np.nan, 0.0, 1.0], [0.0, 0.0, 0.0]), ([0.4, 0.0, 1.0], [0.0, np.inf, 0.0]),
                 ([1e308, 1e308, 1e308], [0.0, 0.0, 0.0]), ([0.4, 0.0], [0.0, 0.0, 0.0])):
        if np.isfinite(p + v).all() and len(p) == 3:  # finite, but the sum overflows: accepted
            t.set_position(slot, p, v)
            np.testing.assert_array_equal(t.p[slot], p)
            t.set_position(slot, (0.5, -0.3, 1.2), (0.0, 0.2, 0.0))
            continue
        with pytest.raises(IkTargetError):
            t.set_position(slot, p, v)
        np.testing.assert_array_equal(t.p[slot], [0.5, -0.3, 1.2])
    with pytest.raises(IkTargetError, match="'right_hand'"):
        t.set_position("tail", [0.0, 0.0, 1.0], [0.0, 0.0, 0.0])

"""PartMotion: commanded moves, re-planning when the target moves, following, stopping."""

from __future__ import annotations

import math

import numpy as np
import pytest

from motion_graph.geometry import exp3
from motion_graph.trajectory import MinJerk, PartMotion, PartMotionSettings, TrajectoryError

DT = 0.01  # control tick [s]
# Peak acceleration of a rest-to-rest minimum-jerk move of length D in time T:
# max |d²s/dτ²| = 10√3/3 ≈ 5.7735 (at τ = 1/2 ∓ √3/6), so |a| ≤ 5.7735 D / T².
PEAK_ACC = 10 * math.sqrt(3) / 3


def tick_time(i: int) -> float:
    return i * DT


def test_command_reaches_target_and_done_timing() -> None:
    pm = PartMotion("right_hand", p=[0.0, 0.0, 0.0])
    assert pm.done(0.0)  # nothing commanded
    target = np.array([0.3, -0.2, 0.1])
    pm.command(1.0, target, 0.8)
    assert not pm.done(1.0)
    assert not pm.done(1.79)
    assert pm.done(1.8)
    assert pm.end_time_s == pytest.approx(1.8)
    d = pm.update(1.4, target)  # halfway: s(1/2) = 1/2 of the way
    np.testing.assert_allclose(d.p, 0.5 * target, atol=1e-12)
    d = pm.update(1.8, target)
    np.testing.assert_allclose(d.p, target, atol=1e-12)
    np.testing.assert_allclose(d.v, 0.0, atol=1e-12)
    d = pm.update(5.0, target)
    np.testing.assert_array_equal(d.p, target)
    assert pm.replans == 0


def test_replan_does_not_move_done_time() -> None:
    pm = PartMotion()
    pm.command(0.0, [0.2, 0.0, 0.0], 1.0, follow_s=0.3)
    pm.update(0.95, [0.5, 0.0, 0.0])  # remaining 0.05 < follow_s: the plan now ends at 1.25
    assert pm.replans == 1
    assert pm.trajectory.t_end_s == pytest.approx(1.25)
    assert pm.done(1.0)


def test_replan_is_c2_at_the_switch() -> None:
    pm = PartMotion(p=[0.1, 0.1, 0.1])
    pm.command(0.0, [0.5, 0.0, 0.3], 1.0, follow_s=0.4)
    for t_switch, target in ((0.3, [0.6, 0.1, 0.2]), (0.55, [0.2, -0.3, 0.2])):
        old = pm.trajectory
        p_old, v_old, a_old = old.evaluate(t_switch)
        pm.update(t_switch, target)
        new = pm.trajectory
        assert new is not old
        # δ = 1e-12 after the switch: the new plan differs from the old state by at most
        # |v| δ, |a| δ, |jerk| δ, all < 1e-9 for |v|, |a|, |jerk| < 1e3.
        p, v, a = new.evaluate(t_switch + 1e-12)
        np.testing.assert_allclose(p, p_old, atol=1e-9)
        np.testing.assert_allclose(v, v_old, atol=1e-9)
        np.testing.assert_allclose(a, a_old, atol=1e-9)


def test_new_command_mid_motion_is_c2() -> None:
    pm = PartMotion()
    pm.command(0.0, [0.5, 0.2, 0.0], 1.0)
    p_old, v_old, a_old = pm.trajectory.evaluate(0.3)
    assert np.linalg.norm(a_old) > 0.1  # a real test: the old plan is accelerating
    pm.command(0.3, [-0.2, 0.4, 0.1], 0.6)
    p, v, a = pm.trajectory.evaluate(0.3 + 1e-12)  # as above: differences < 1e-9
    np.testing.assert_allclose(p, p_old, atol=1e-9)
    np.testing.assert_allclose(v, v_old, atol=1e-9)
    np.testing.assert_allclose(a, a_old, atol=1e-9)


def test_small_target_changes_below_tolerance_do_not_replan() -> None:
    pm = PartMotion(settings=PartMotionSettings(target_tolerance_m=1e-3))
    pm.command(0.0, [0.2, 0.0, 0.0], 1.0)
    pm.update(0.5, [0.2009, 0.0, 0.0])
    assert pm.replans == 0
    pm.update(0.6, [0.2011, 0.0, 0.0])
    assert pm.replans == 1


def follow(
    follow_s: float, every: int, v: np.ndarray, x0: np.ndarray, t_end: float
) -> list[tuple[float, np.ndarray, np.ndarray]]:
    """A target moving at constant v, sampled and held every `every` ticks."""
    pm = PartMotion(p=[0.0, 0.0, 0.0])
    pm.command(0.0, x0, 1.0, follow_s=follow_s)
    out = []
    for i in range(round(t_end / DT) + 1):
        t = tick_time(i)
        sample_t = tick_time((i // every) * every)
        d = pm.update(t, x0 + v * sample_t)
        out.append((t, d.p, d.v))
    return out


V = np.array([0.3, -0.1, 0.05])
X0 = np.array([0.1, 0.2, 0.3])


def test_sampled_moving_target_is_followed_exactly_at_constant_delay() -> None:
    # Sampled every follow_s. After the first sample with a velocity estimate, every plan
    # runs from (x(t - follow_s), v, 0) to (x(t), v, 0) in follow_s: exactly the line, so
    # the desired position is x(t - follow_s) up to rounding.
    follow_s = 0.3
    path = follow(follow_s, 30, V, X0, 4.0)
    steady = [(t, p, v) for t, p, v in path if t >= 2.0]
    assert len(steady) > 150
    for t, p, v in steady:
        np.testing.assert_allclose(p, X0 + V * (t - follow_s), atol=1e-9)
        np.testing.assert_allclose(v, V, atol=1e-9)


@pytest.mark.parametrize(("follow_s", "every"), [(0.2, 30), (0.5, 20), (0.3, 1)])
def test_sampled_moving_target_follow_other_sample_rates(follow_s: float, every: int) -> None:
    # follow_s shorter than the sample interval: plans end early and continue at constant
    # velocity, still on the line. Longer: each re-plan aims at a point on the delayed line
    # and the error from the start-up decays; "after a few intervals" it is within 1 mm.
    path = follow(follow_s, every, V, X0, 4.0)
    for t, p, _ in path:
        if t >= 2.5:
            assert np.linalg.norm(p - (X0 + V * (t - follow_s))) < 1e-3


def test_moving_target_never_stops_in_steady_state() -> None:
    path = follow(0.3, 30, V, X0, 4.0)
    speeds = [float(np.linalg.norm(v)) for t, _, v in path if t >= 2.0]
    assert min(speeds) == pytest.approx(float(np.linalg.norm(V)), abs=1e-9)


def test_single_jump_is_smooth_and_settles() -> None:
    a, b = np.array([0.2, 0.0, 0.3]), np.array([0.5, 0.2, 0.1])
    pm = PartMotion(p=a)
    pm.command(0.0, a, 1.0, follow_s=0.4)
    ps, vs = [], []
    for i in range(301):
        t = tick_time(i)
        d = pm.update(t, a if t < 2.0 else b)
        ps.append(d.p)
        vs.append(d.v)
    ps_a, vs_a = np.array(ps), np.array(vs)
    # A step long after the last change is a rest-to-rest move over follow_s; per tick the
    # velocity changes by at most peak |a| · dt.
    max_dv = PEAK_ACC * np.linalg.norm(b - a) / 0.4**2 * DT
    assert np.max(np.linalg.norm(np.diff(vs_a, axis=0), axis=1)) <= max_dv
    # No overshoot: progress along the jump is monotone and ends at the target, at rest.
    progress = (ps_a - a) @ (b - a) / float((b - a) @ (b - a))
    assert np.all(np.diff(progress) >= -1e-12)
    np.testing.assert_allclose(ps_a[240], b, atol=1e-12)
    np.testing.assert_allclose(vs_a[240], 0.0, atol=1e-12)
    np.testing.assert_allclose(ps_a[-1], b, atol=1e-12)


def test_jump_during_the_commanded_motion_keeps_the_arrival_time() -> None:
    pm = PartMotion()
    pm.command(0.0, [0.3, 0.0, 0.0], 1.0, follow_s=0.2)
    b = np.array([0.3, 0.3, 0.0])
    pm.update(0.5, b)
    assert pm.trajectory.t_end_s == pytest.approx(1.0)  # remaining 0.5 > follow_s
    np.testing.assert_allclose(pm.target_velocity, 0.0)  # first sample: a step
    d = pm.update(1.0, b)
    np.testing.assert_allclose(d.p, b, atol=1e-12)
    np.testing.assert_allclose(d.v, 0.0, atol=1e-12)


def test_estimated_speed_is_limited() -> None:
    pm = PartMotion(settings=PartMotionSettings(max_speed_mps=0.5))
    pm.command(0.0, [0.0, 0.0, 0.0], 0.1, follow_s=0.1)
    pm.update(0.2, [0.1, 0.0, 0.0])
    pm.update(0.3, [0.3, 0.0, 0.0])  # 2 m/s measured
    assert np.linalg.norm(pm.target_velocity) == pytest.approx(0.5)


def test_target_that_stops_is_reached_at_rest() -> None:
    pm = PartMotion()
    pm.command(0.0, X0, 1.0, follow_s=0.3)
    last = X0
    for i in range(501):
        t = tick_time(i)
        k = min(i // 30, 8)  # moves until sample 8 (t = 2.4 s), then stays
        last = X0 + V * (k * 30 * DT)
        d = pm.update(t, last)
    np.testing.assert_allclose(d.p, last, atol=1e-12)
    np.testing.assert_allclose(d.v, 0.0, atol=1e-12)


def test_invalid_target_holds_the_plan_end_without_drifting() -> None:
    pm = PartMotion()
    pm.command(0.0, X0, 1.0, follow_s=0.3)
    for i in range(301):  # follow the moving target until t = 3.0
        t = tick_time(i)
        d = pm.update(t, X0 + V * ((i // 30) * 30 * DT))
    assert np.linalg.norm(pm.target_velocity) > 0.0
    end = pm.trajectory.p_end.copy()
    for i in range(301, 700):
        d = pm.update(tick_time(i), [9.0, 9.0, 9.0], valid=False)
    np.testing.assert_allclose(d.p, end, atol=1e-12)
    np.testing.assert_allclose(d.v, 0.0, atol=1e-12)


def test_invalid_target_is_ignored() -> None:
    pm = PartMotion()
    pm.command(0.0, [0.2, 0.0, 0.0], 0.5)
    pm.update(0.2, [5.0, 5.0, 5.0], valid=False)
    assert pm.replans == 0
    np.testing.assert_allclose(pm.update(1.0, [5.0, 5.0, 5.0], valid=False).p, [0.2, 0.0, 0.0])


def test_orientation_command_and_replan() -> None:
    r1 = exp3([0.0, 0.0, 0.8])
    r2 = exp3([0.4, 0.0, 0.8])
    pm = PartMotion(R=np.eye(3))
    pm.command(0.0, [0.0, 0.0, 0.0], 1.0, follow_s=0.5, R_target=r1)
    d = pm.update(0.6, [0.0, 0.0, 0.0], R_target=r1)
    r_before = d.R.copy()
    d = pm.update(0.6, [0.0, 0.0, 0.0], R_target=r2)  # re-plan from the current orientation
    np.testing.assert_allclose(d.R, r_before, atol=1e-12)
    assert pm.orientation.t_end_s == pytest.approx(1.1)  # max(remaining 0.4, follow 0.5)
    d = pm.update(1.1, [0.0, 0.0, 0.0], R_target=r2)
    np.testing.assert_allclose(d.R, r2, atol=1e-12)
    np.testing.assert_allclose(d.omega, 0.0, atol=1e-12)


def test_position_only_command_leaves_orientation_alone() -> None:
    r1 = exp3([0.0, 0.5, 0.0])
    pm = PartMotion()
    pm.command(0.0, [0.1, 0.0, 0.0], 1.0, R_target=r1)
    pm.command(0.5, [0.2, 0.0, 0.0], 1.0)  # position only: the rotation completes
    d = pm.update(1.0, [0.2, 0.0, 0.0], R_target=np.eye(3))  # ignored: not tracked
    np.testing.assert_allclose(d.R, r1, atol=1e-12)


def test_reset_and_update_before_command() -> None:
    pm = PartMotion(p=[0.0, 0.0, 0.0])
    pm.command(0.0, [1.0, 0.0, 0.0], 1.0)
    pm.reset([0.5, 0.5, 0.5], np.eye(3))
    assert pm.done(0.0)
    d = pm.update(0.5, [2.0, 2.0, 2.0])  # no command: the target is ignored
    np.testing.assert_array_equal(d.p, [0.5, 0.5, 0.5])
    np.testing.assert_array_equal(d.v, 0.0)
    np.testing.assert_array_equal(d.R, np.eye(3))


def test_bad_arguments() -> None:
    pm = PartMotion()
    with pytest.raises(TrajectoryError, match="duration_s"):
        pm.command(0.0, [0, 0, 0], 0.0)
    with pytest.raises(TrajectoryError, match="follow_s"):
        pm.command(0.0, [0, 0, 0], 1.0, follow_s=-1.0)
    with pytest.raises(TrajectoryError, match="shape"):
        pm.command(0.0, [0, 0], 1.0)
    with pytest.raises(TrajectoryError, match="stop_factor"):
        PartMotionSettings(stop_factor=1.0)


def test_replanned_trajectory_is_the_plan_of_its_boundary_values() -> None:
    # The internal re-plan path makes the same plan as the public constructor would from
    # the plan's own boundary values (the same arithmetic on the same numbers).
    pm = PartMotion()
    pm.command(0.0, X0, 0.5, follow_s=0.2)
    for i in range(1, 40):  # a target moving every tick: a re-plan every tick
        pm.update(tick_time(i), X0 + V * tick_time(i))
    traj = pm.trajectory
    assert pm.replans == 39 and np.linalg.norm(traj.v_end) > 0.0
    rebuilt = MinJerk(
        traj.p_start,
        traj.p_end,
        traj.duration_s,
        traj.t0_s,
        v0=traj.v_start,
        vf=traj.v_end,
        a0=traj.a_start,
    )
    for t in np.linspace(traj.t0_s - 0.1, traj.t_end_s + 0.3, 23):
        for mine, theirs in zip(traj.evaluate(float(t)), rebuilt.evaluate(float(t)), strict=True):
            np.testing.assert_allclose(mine, theirs, rtol=0, atol=1e-12)
        d = pm.evaluate(float(t))
        np.testing.assert_allclose(d.p, rebuilt.evaluate(float(t))[0], rtol=0, atol=1e-12)
        np.testing.assert_allclose(d.v, rebuilt.evaluate(float(t))[1], rtol=0, atol=1e-12)


def test_target_velocity_is_the_plan_end_velocity() -> None:
    pm = PartMotion()
    pm.command(0.0, X0, 0.5, follow_s=0.2)
    np.testing.assert_array_equal(pm.target_velocity, 0.0)
    pm.update(0.01, X0 + V * 0.01)  # first sample: a step
    np.testing.assert_array_equal(pm.target_velocity, 0.0)
    pm.update(0.02, X0 + V * 0.02)  # second: (x2 - x1) / Δt
    np.testing.assert_allclose(pm.target_velocity, V, atol=1e-12)
    with pytest.raises(ValueError):
        pm.target_velocity[0] = 1.0
    pm.update(0.03, X0, valid=False)  # an invalid target stops the part
    np.testing.assert_array_equal(pm.target_velocity, 0.0)


def test_orientation_replan_from_a_moving_orientation_is_continuous() -> None:
    r1, r2 = exp3([0.0, 0.0, 1.2]), exp3([0.6, -0.3, 0.2])
    pm = PartMotion(R=np.eye(3))
    pm.command(0.0, [0.0, 0.0, 0.0], 1.0, follow_s=0.4, R_target=r1)
    mid = pm.update(0.3, [0.0, 0.0, 0.0], R_target=r1)
    d = pm.update(0.3, [0.0, 0.0, 0.0], R_target=r2)  # re-plan mid-rotation
    np.testing.assert_allclose(d.R, mid.R, atol=1e-12)
    with pytest.raises(ValueError):
        pm.orientation.r_start[0, 0] = 1.0
    d = pm.update(1.0, [0.0, 0.0, 0.0], R_target=r2)  # max(remaining 0.7, follow 0.4)
    np.testing.assert_allclose(d.R, r2, atol=1e-12)


def test_bad_orientation_targets() -> None:
    pm = PartMotion()
    pm.command(0.0, [0.0, 0.0, 0.0], 1.0, R_target=np.eye(3))
    with pytest.raises(TrajectoryError, match="shape"):
        pm.update(0.1, [0.0, 0.0, 0.0], R_target=np.eye(2))
    with pytest.raises(TrajectoryError, match="rotation"):
        pm.update(0.1, [0.0, 0.0, 0.0], R_target=2.0 * exp3([0.0, 0.0, 2.0]))


def test_update_position_is_update_in_plain_floats() -> None:
    """The tick's float path gives bit-identical positions and velocities to update()."""
    rng = np.random.default_rng(42)
    a, b = PartMotion("a", p=[0.1, 0.0, 0.2]), PartMotion("b", p=[0.1, 0.0, 0.2])
    for pm in (a, b):
        pm.command(0.0, [0.4, -0.2, 0.3], 0.6, follow_s=0.15)
    target = np.array([0.4, -0.2, 0.3])
    for i in range(400):
        t = tick_time(i)
        phase = (i // 40) % 4  # moving, still, invalid, jumping
        if phase == 0:
            target = target + rng.normal(0.0, 0.004, 3)
        elif phase == 3 and i % 10 == 0:
            target = target + rng.normal(0.0, 0.1, 3)
        valid = phase != 2
        p_ref, v_ref, _, _ = a.update(t, target, valid=valid)
        p, v = b.update_position(t, target.tolist() if valid else None)
        np.testing.assert_array_equal(p, p_ref)
        np.testing.assert_array_equal(v, v_ref)
    assert a.replans == b.replans > 40
    with pytest.raises(TrajectoryError, match="finite"):
        b.update_position(5.0, [math.nan, 0.0, 0.0])

"""The two example behaviours, run headless on the kinematic body with a scripted person."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from motion_graph.behavior import load_behavior
from motion_graph.demo.headless import wave_height
from motion_graph.demo.runner import load_character, run_behavior
from motion_graph.engine import MotionEngine
from motion_graph.errors import NameNotFoundError, ParameterError
from motion_graph.resources import behavior_file
from motion_graph.sim.person import demo_person, sweeping_hand

RATE_HZ = 200.0


@pytest.fixture(scope="module")
def character():
    return load_character()


def _wrist_at(person, t):
    return np.array([person.parts(x)["r_wrist"].p for x in t])


# A diagonal sweep 0.59 m long inside the right arm's workspace (both ends 0.52 m from the
# shoulder, inside hand_match's 0.54 m clamp, so the target is the wrist itself).
SWEEP_A = (0.30, -0.40, 1.05)
SWEEP_B = (0.45, 0.05, 1.40)


@pytest.mark.parametrize("interval_s", [0.1, 0.3, 0.45])
def test_hand_match_follows_moving_hand_within_2cm_after_the_delay(character, interval_s):
    robot, part_map = character
    speed = 0.3
    person = sweeping_hand(speed_mps=speed, start_s=1.0, sweeps=4, a=SWEEP_A, b=SWEEP_B)
    log = run_behavior(
        behavior_file("hand_match"),
        person=person,
        duration_s=person.end_s,
        robot=robot,
        part_map=part_map,
        params={"update_interval": interval_s},
    )
    assert log.state_mask("match").any(), "the hand was never matched"
    # The sweeps: constant-velocity segments between the keyframes after the 1 s hold.
    times = [k.t_s for k in person.keyframes]
    turns = times[2:-1]
    checked = 0
    for t0, t1 in itertools.pairwise(turns):
        # Steady state: exactly on the delayed line from the third sample after a turn on
        # (one to see the turn, one to estimate the new velocity, one to reach the line).
        start = max(t0 + 3 * interval_s + 0.1, 1.0 + 0.8 + 3 * interval_s)
        mask = (log.t >= start) & (log.t <= t1) & log.state_mask("match")
        if not mask.any():
            continue
        delayed = _wrist_at(person, log.t[mask] - interval_s)
        err = np.linalg.norm(log.measured["right_hand"][mask] - delayed, axis=1)
        assert err.max() < 0.02, f"segment {t0:.2f}-{t1:.2f} s: max error {err.max():.4f} m"
        # The target really moves at 0.3 m/s there.
        v = np.linalg.norm(person.velocity("r_wrist", 0.5 * (start + t1)))
        assert v == pytest.approx(speed, rel=1e-6)
        checked += int(mask.sum())
    assert checked > RATE_HZ * 0.5, "too little steady-state following was checked"


def test_hand_match_returns_to_rest_when_the_hand_goes_away(character):
    """6 s to settle: on the way to rest the forearm slides along the torso at the collision
    margin and the waist turns to let it pass; the rest point is torso-relative, so it moves
    while the waist turns back (3 s sufficed without self-collision avoidance)."""
    robot, part_map = character
    person = sweeping_hand(start_s=1.0, sweeps=2)
    log = run_behavior(
        behavior_file("hand_match"),
        person=person,
        duration_s=person.end_s + 6.0,
        robot=robot,
        part_map=part_map,
    )
    seq = [b for _, _, b in log.transitions]
    assert seq[:3] == ["match", "release", "idle"]
    rest = log.target["right_hand"][-1]
    assert np.linalg.norm(log.measured["right_hand"][-1] - rest) < 0.005


def test_wave_height_rises_monotonically_with_mood(character):
    robot, part_map = character
    heights = []
    for mood in (0.0, 0.25, 0.5, 0.75, 1.0):
        log = run_behavior(
            behavior_file("wave"),
            person=demo_person(),
            duration_s=6.0,
            robot=robot,
            part_map=part_map,
            params={"mood": mood},
        )
        heights.append(wave_height(log))
    assert np.all(np.diff(heights) > 0.0), heights
    # The blend spans the low and high wave centres: 0.72 - 0.28 = 0.44 m apart in height
    # (plus the swing's +0.02 m on the outward side at both ends).
    assert heights[-1] - heights[0] == pytest.approx(0.44, abs=0.02)


def test_wave_states_follow_the_person(character):
    robot, part_map = character
    person = demo_person()
    log = run_behavior(
        behavior_file("wave"),
        person=person,
        duration_s=25.0,
        robot=robot,
        part_map=part_map,
    )
    seq = [b for _, _, b in log.transitions]
    assert seq[0] == "greet"
    assert "wave_out" in seq and "wave_in" in seq and "pause" in seq
    # Four inward swings per wave, then a pause.
    first_pause = seq.index("pause")
    assert seq[:first_pause].count("wave_in") == 4
    assert seq[-2:] == ["lower", "idle"] or seq[-1] == "lower"
    # Every joint command stayed inside the limits.
    assert np.all(log.q_cmd >= log.lower - 1e-9) and np.all(log.q_cmd <= log.upper + 1e-9)
    assert np.all(np.isfinite(log.q_cmd))


def test_wave_direction_follows_the_person(character):
    """The wave's centre turns with the person: torso + Rz(yaw to the person) * blended offset."""
    from motion_graph.geometry import Pose
    from motion_graph.graph import StampedPose

    robot, part_map = character
    engine = MotionEngine(load_behavior(behavior_file("wave")), robot, part_map)
    engine.reset()
    torso = engine.inputs.parts["torso"].p
    low, high = np.array([0.28, -0.30, 0.28]), np.array([0.16, -0.32, 0.72])
    for head_xy, mood in (((0.95, 0.0), 0.5), ((0.95, 0.4), 0.5), ((0.6, -0.7), 1.0)):
        engine.set_param("mood", mood)
        head = np.array([head_xy[0], head_xy[1], 1.62])
        engine.inputs.people["1"] = {"head": StampedPose(Pose(head, np.eye(3)), 0.0)}
        engine.graph.evaluate(engine.inputs, 0.0)
        yaw = np.arctan2(head[1] - torso[1], head[0] - torso[0])
        c, s_ = np.cos(yaw), np.sin(yaw)
        Rz = np.array([[c, -s_, 0.0], [s_, c, 0.0], [0.0, 0.0, 1.0]])
        expected = torso + Rz @ ((1 - mood) * low + mood * high)
        got = engine.graph.output("hand_raise")
        assert got.valid
        np.testing.assert_allclose(got.p, expected, atol=1e-9)


def test_parameters_are_validated(character):
    robot, part_map = character
    engine = MotionEngine(load_behavior(behavior_file("wave")), robot, part_map)
    engine.set_param("mood", 1.0)
    with pytest.raises(ParameterError, match=r"\[0.0, 1.0\]"):
        engine.set_param("mood", 1.5)
    with pytest.raises(ParameterError, match="finite"):
        engine.set_param("mood", float("nan"))
    with pytest.raises(NameNotFoundError, match="'mood'"):
        engine.set_param("happiness", 0.3)
    assert engine.params["mood"] == 1.0


def test_events_drive_transitions(character):
    robot, part_map = character
    log = run_behavior(
        behavior_file("wave"),
        person=demo_person(),
        duration_s=7.0,
        robot=robot,
        part_map=part_map,
        events=[(6.0, "wave")],
    )
    # The pause lasts 4 s unless the 'wave' event ends it: it came at 6 s.
    pause_in = next(t for t, _, b in log.transitions if b == "pause")
    greet_again = [t for t, a, b in log.transitions if a == "pause" and b == "greet"]
    assert pause_in < 6.0 and greet_again
    assert greet_again[0] == pytest.approx(6.0, abs=1.5 / RATE_HZ)


def test_part_targets_track_their_graph_outputs_every_tick(character):
    """Each commanded part's target is its output's value on every tick: when the output is
    held (sample_hold between samples), when it moves, and across state changes."""
    from motion_graph.graph import StampedPose

    robot, part_map = character
    engine = MotionEngine(load_behavior(behavior_file("hand_match")), robot, part_map)
    person = sweeping_hand(start_s=0.5, sweeps=2)
    end_s = person.end_s + 2.0
    dt = 1.0 / RATE_HZ
    engine.reset()
    people = engine.inputs.people
    last_valid: dict[str, np.ndarray] = {}
    held = moved = 0
    targets_seen: set[str] = set()
    for i in range(int(end_s / dt)):
        t = i * dt
        parts = person.parts(t) if t < person.end_s else {}
        if parts:
            people[person.person_id] = {k: StampedPose(p, t) for k, p in parts.items()}
        else:
            people.clear()
        engine.tick(t, dt)
        for name, st in engine.parts.items():
            if st.command is None:
                continue
            targets_seen.add(st.command.target)
            value = engine.graph.value(st.command.target)
            assert st.target_valid == value.valid, (t, name)
            if value.valid:
                np.testing.assert_array_equal(st.target_p, value.p)
                before = last_valid.get(name)
                if before is not None:
                    if np.array_equal(before, st.target_p):
                        held += 1
                    else:
                        moved += 1
                last_valid[name] = st.target_p.copy()
    assert {"hand_goal", "hand_rest", "look_at_hand", "look_ahead"} <= targets_seen
    assert held > 100 and moved > 100, (held, moved)


@pytest.mark.parametrize("mood", [0.0, 1.0])
def test_a_mood_step_mid_wave_moves_the_hand_through_its_trajectories(character, mood):
    """The mood parameter jumps from 0.5 while the hand waves: the wave's targets move 0.22 m
    at once, and the hand's planned path moves there smoothly. A minimum-jerk motion over a
    distance D in T has peak speed 1.875 D / T and peak acceleration 5.77 D / T^2; with D the
    farthest apart two of the swing's targets ever are (both moods) and T its motions' 0.35 s,
    neither may be exceeded while it swings (a target jump into the path would be D / dt per
    tick, hundreds of times more)."""
    robot, part_map = character
    log = run_behavior(behavior_file("wave"), person=demo_person(), duration_s=6.0, robot=robot,
                       part_map=part_map, params={"mood": 0.5},
                       param_schedule=[(3.0, "mood", mood)])
    waving = np.isin(np.array(log.states), ["wave_out", "wave_in"])
    assert waving[log.t < 3.0].any() and waving[log.t > 3.0].any()  # it waved around the step
    p = log.desired["right_hand"]
    ok = log.target_valid["right_hand"] & waving
    targets = np.unique(np.round(log.target["right_hand"][ok], 6), axis=0)
    d_max = max(np.linalg.norm(a - b) for a, b in itertools.combinations(targets, 2))
    t_min = 0.35
    dt = np.diff(log.t)
    v = np.linalg.norm(np.diff(p, axis=0), axis=1) / dt
    acc = np.linalg.norm(np.diff(np.diff(p, axis=0), axis=0), axis=1) / dt[1:] ** 2
    after = log.t[1:] > 3.0
    v, acc = v[waving[1:]], acc[waving[2:]]  # while it waves (greet and lower have their own)
    after = after[waving[1:]]
    assert v[after].max() < 1.875 * d_max / t_min, (v[after].max(), d_max)
    assert acc.max() < 5.7735 * d_max / t_min**2, (acc.max(), d_max)
    # the step did reach the wave: its height changed toward the new mood
    z_before = p[(log.t > 2.0) & (log.t < 3.0), 2].mean()
    z_after = p[(log.t > 4.0) & (log.t < 5.0), 2].mean()
    assert (z_after - z_before) * (mood - 0.5) > 0.05, (z_before, z_after)

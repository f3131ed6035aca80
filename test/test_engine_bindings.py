"""The engine with run-time bindings, the agent's chosen person and the motion freeze option.

The engine runs the package's character at 100 Hz with hand-filled inputs (two people whose
right wrists are within reach). "No jump": the commanded hand path is a minimum-jerk move,
whose peak speed over a distance d in time T is 1.875 d / T; every tick's step of the
desired position must stay below that speed times the tick (plus 5 %), and the hand must be
at the new target when the command's duration has passed.
"""

from __future__ import annotations

import numpy as np
import pytest

from motion_graph.behavior import load_behavior_text
from motion_graph.control import BehaviorController
from motion_graph.demo.runner import load_character
from motion_graph.engine import MotionEngine
from motion_graph.geometry import Pose
from motion_graph.graph import StampedPose
from motion_graph.graph.bindings import BindingError

RATE_HZ = 100.0
DT = 1.0 / RATE_HZ
WRIST = {"1": (0.45, -0.12, 1.20), "2": (0.42, -0.38, 1.02)}

REACH = """
version: 1
name: reach
graph:
  nodes:
    - {name: wrist, type: person, part: r_wrist, person: "1"}
    - {name: goal, type: output, inputs: {target: wrist}}
machine:
  initial: reach
  states:
    - name: reach
      motions: [{part: right_hand, target: goal, duration_s: 1.0, follow_s: 0.3}]
"""

FREEZE = """
version: 1
name: freeze
graph:
  nodes:
    - {name: wrist, type: person, part: r_wrist, person: "1", timeout_s: 0.2}
    - {name: goal, type: output, inputs: {target: wrist}}
machine:
  initial: start
  states:
    - name: start
      transitions: [{to: follow, after_s: 0.05}]
    - name: follow
      motions: [{part: right_hand, target: goal, duration_s: 0.5, freeze: MODE}]
      transitions:
        - {to: follow, on: motion_done, guard: {not: {visits: follow, at_least: 3, since: start}}}
        - {to: start, on: motion_done}
"""


@pytest.fixture(scope="module")
def character():
    return load_character()


def _engine(character, text: str) -> MotionEngine:
    robot, part_map = character
    spec = load_behavior_text(text, part_names=part_map.parts.keys())
    engine = MotionEngine(spec, robot, part_map)
    engine.reset(t_s=0.0)
    return engine


def _people(t: float, wrists: dict[str, tuple[float, float, float]]) -> dict:
    return {pid: {"r_wrist": StampedPose(Pose(np.array(w, dtype=float), np.eye(3)), t),
                  "body": StampedPose(Pose(np.array([0.9, w[1], 1.1]), np.eye(3)), t)}
            for pid, w in wrists.items()}


def _run(engine: MotionEngine, t0: float, t1: float, wrists=WRIST, hook=None) -> np.ndarray:
    """Tick from t0 to t1 [s]; the desired right-hand positions, one row per tick."""
    out = []
    t = t0
    while t < t1 - 1e-9:
        if hook is not None:
            hook(t)
        engine.inputs.people = _people(t, wrists(t) if callable(wrists) else wrists)
        engine.tick(t, DT)
        out.append(engine.parts["right_hand"].desired_p.copy())
        t = round(t + DT, 9)
    return np.array(out)


def _hand(engine: MotionEngine) -> np.ndarray:
    return np.asarray(engine.ik.part_poses(engine.q)["right_hand"][0])


def _drifting(t: float) -> dict[str, tuple[float, float, float]]:
    """Person 1's wrist rises at 2 cm/s until 2 s, then stops; person 2's stands still."""
    x, y, z = WRIST["1"]
    return {"1": (x, y, z - 0.04 + 0.02 * min(t, 2.0)), "2": WRIST["2"]}


def test_rebinding_the_person_moves_the_hand_there_within_the_duration_without_a_jump(
        character) -> None:
    # The old target moved until the bind (sampled every tick) and follow_s (0.3 s) is
    # shorter than duration_s (1 s): the move to the new person must still be a fresh
    # 1 s move from rest at the target, not a 0.3 s dash toward a made-up velocity.
    engine = _engine(character, REACH)
    before = _run(engine, 0.0, 2.0, _drifting)
    np.testing.assert_allclose(before[-1], WRIST["1"], atol=0.01)  # 0.3 s behind 2 cm/s
    engine.bind("wrist", "2")
    after = _run(engine, 2.0, 3.5)
    d = float(np.linalg.norm(np.subtract(WRIST["2"], before[-1])))
    steps = np.linalg.norm(np.diff(np.vstack([before[-1:], after]), axis=0), axis=1)
    assert steps.max() <= 1.875 * d / 1.0 * DT * 1.05, steps.max()
    # C2: the second differences (accelerations * dt^2) stay at a min-jerk move's scale
    acc = np.linalg.norm(np.diff(np.vstack([before[-3:], after[:10]]), n=2, axis=0), axis=1)
    assert acc.max() <= 5.78 * d * DT**2 * 1.05, acc.max()  # 10/sqrt(3) d / T^2: peak accel
    i_end = round(1.0 / DT)  # the command's duration after the bind
    np.testing.assert_allclose(after[i_end], WRIST["2"], atol=1e-6)
    assert np.linalg.norm(_hand(engine) - np.array(WRIST["2"])) < 0.01


def test_rebind_to_a_person_not_there_holds_still_until_they_are_seen(character) -> None:
    engine = _engine(character, REACH)
    _run(engine, 0.0, 2.0)
    engine.bind("wrist", "3")
    held = _run(engine, 2.0, 2.5)  # nobody called 3: lost, the hand holds
    assert not engine.graph.binding("wrist").valid
    assert np.ptp(held, axis=0).max() < 1e-9
    wrists = {**WRIST, "3": (0.40, -0.30, 1.10)}
    after = _run(engine, 2.5, 4.0, wrists)
    np.testing.assert_allclose(after[round(1.0 / DT)], wrists["3"], atol=1e-6)


def test_chosen_person_moves_every_part_that_follows_the_choice(character) -> None:
    engine = _engine(character, REACH.replace('person: "1"', "person: chosen"))
    _run(engine, 0.0, 0.5)
    assert not engine.graph.binding("wrist").valid  # nobody chosen
    engine.choose_person("2")
    out = _run(engine, 0.5, 2.0)
    np.testing.assert_allclose(out[round(1.0 / DT)], WRIST["2"], atol=1e-6)
    engine.choose_person("1")
    out = _run(engine, 2.0, 3.5)
    d = float(np.linalg.norm(np.subtract(WRIST["2"], WRIST["1"])))
    steps = np.linalg.norm(np.diff(out, axis=0), axis=1)
    assert steps.max() <= 1.875 * d * DT * 1.05
    np.testing.assert_allclose(out[round(1.0 / DT)], WRIST["1"], atol=1e-6)
    with pytest.raises(BindingError, match="letters, digits and _"):
        engine.choose_person("a b")


def test_bad_bindings_are_refused_by_the_engine_and_change_nothing(character) -> None:
    engine = _engine(character, REACH)
    with pytest.raises(BindingError, match=r"valid: 'wrist'"):
        engine.bind("goal", "2")
    with pytest.raises(BindingError, match="a person is a rule"):
        engine.bind("wrist", "two people")
    assert engine.graph.binding("wrist").source == "1"


def test_a_reload_keeps_the_agents_bindings(character) -> None:
    robot, part_map = character
    spec = load_behavior_text(REACH, part_names=part_map.parts.keys())
    control = BehaviorController(MotionEngine(spec, robot, part_map))
    control.bind("wrist", "2")
    control.choose_person("2")
    control.swap(MotionEngine(spec, robot, part_map), 0.0, 0.0)
    assert control.engine.graph.binding("wrist").source == "2"
    assert control.engine.inputs.chosen_person == "2"


def _sweep(t: float) -> dict[str, tuple[float, float, float]]:
    """Person 1's wrist moves sideways at 0.2 m/s."""
    return {"1": (0.45, -0.30 + 0.2 * t, 1.15)}


def _visits(engine: MotionEngine, t1: float) -> list[tuple[float, np.ndarray]]:
    """Run to t1 [s] with the sweeping wrist; (time, target) at every tick in ``follow``."""
    rows = []
    t = 0.0
    while t < t1 - 1e-9:
        engine.inputs.people = _people(t, _sweep(t))
        engine.tick(t, DT)
        if engine.state == "follow":
            rows.append((t, engine.parts["right_hand"].target_p.copy()))
        t = round(t + DT, 9)
    return rows


def test_freeze_loop_takes_the_target_at_every_entry_and_holds_it_in_between(character) -> None:
    engine = _engine(character, FREEZE.replace("MODE", "loop"))
    entries: list[float] = []
    engine.add_transition_listener(lambda t, a, b: entries.append(t) if b == "follow" else None)
    rows = _visits(engine, 1.6)
    assert len(entries) == 3  # entered from start, then two loops
    for t_in in entries:
        held = [p for t, p in rows if t_in <= t < t_in + 0.5 - 1e-9]
        assert len(held) >= 49
        expected = np.array(_sweep(t_in)["1"])
        for p in held:  # the whole visit: the wrist at the entry, not where it is now
            np.testing.assert_allclose(p, expected, atol=1e-12)
    # the live target moved 0.1 m during each visit; the held one did not
    assert np.linalg.norm(rows[0][1] - rows[-1][1]) > 0.15


def test_freeze_entry_keeps_the_target_through_the_loops(character) -> None:
    engine = _engine(character, FREEZE.replace("MODE", "entry"))
    rows = _visits(engine, 1.6)
    first = np.array(_sweep(0.05)["1"])
    for _, p in rows:
        np.testing.assert_allclose(p, first, atol=1e-12)


def test_a_frozen_target_stays_valid_when_its_source_is_lost(character) -> None:
    engine = _engine(character, FREEZE.replace("MODE", "entry"))
    _run(engine, 0.0, 0.2, _sweep)
    assert engine.state == "follow"
    gone = _run(engine, 0.2, 0.5, {})  # the person left: the live output is lost
    assert not engine.graph.value("goal").valid
    assert engine.parts["right_hand"].target_valid
    np.testing.assert_allclose(gone[-1], engine.parts["right_hand"].target_p, atol=0.02)


def test_the_loader_reads_freeze_and_emit_and_names_the_choices(character) -> None:
    from motion_graph.errors import BehaviorError

    text = FREEZE.replace("MODE", "loop").replace(
        "    - name: start\n", "    - name: start\n      emit: [ready, go]\n")
    spec = load_behavior_text(text)
    assert spec.machine.state("start").emit == ("ready", "go")
    assert spec.machine.state("follow").motions[0].freeze == "loop"
    one = load_behavior_text(text.replace("emit: [ready, go]", "emit: released"))
    assert one.machine.state("start").emit == ("released",)
    with pytest.raises(BehaviorError, match=r"freeze: 'always' is not one of the choices; "
                       r"expected one of: entry, loop"):
        load_behavior_text(FREEZE.replace("MODE", "always"))
    with pytest.raises(BehaviorError, match=r"emit\[1\]: expected a non-empty text, got 3"):
        load_behavior_text(text.replace("emit: [ready, go]", "emit: [ready, 3]"))

"""The controller the motion node and the headless runs share, without ROS.

Start posture, holding while the body is silent, restarting after a clock jump, reload, and
the graph inputs from a TF frame buffer; plus the staged output jobs. Times: engine time
``t`` and the measurements' (monotonic) clock ``m`` are given explicitly, so nothing here
sleeps.
"""

from __future__ import annotations

import logging
import math
from pathlib import Path

import numpy as np
import pytest

from motion_graph.behavior import load_behavior
from motion_graph.control import (
    BehaviorController,
    ControllerSettings,
    FrameInputs,
    MeasuredPosture,
    choose_start_posture,
    load_engine,
)
from motion_graph.control.input_frames import behavior_person_parts, split_person_frame
from motion_graph.control.jobs import StagedJobs
from motion_graph.demo.runner import load_character
from motion_graph.engine import MotionEngine
from motion_graph.errors import BehaviorError, MotionGraphError
from motion_graph.resources import behavior_file
from motion_graph.robot import PartMap, RobotModel
from motion_graph.tf import FrameBuffer

DT = 0.01
IDENT = (0.0, 0.0, 0.0, 1.0)
HEAD = (0.8, 0.0, 1.6)
"""A person's head in front of the character (world) [m]."""


@pytest.fixture(scope="module")
def character() -> tuple[RobotModel, PartMap]:
    return load_character()


def _posture(part_map: PartMap, robot: RobotModel, joint: int, delta: float) -> np.ndarray:
    """The rest posture with joint ``joint`` moved by ``delta`` [rad], inside the limits."""
    q = np.array(part_map.rest_q, dtype=float)
    q[joint] = np.clip(q[joint] + delta, robot.lower[joint], robot.upper[joint])
    return q


def _widest_joint(robot: RobotModel) -> int:
    return int(np.argmax(np.asarray(robot.upper) - np.asarray(robot.lower)))


def _controller(character: tuple[RobotModel, PartMap], behavior: str = "wave",
                **settings: object) -> BehaviorController:
    robot, part_map = character
    engine = load_engine(behavior_file(behavior), robot, part_map)
    base = {"period_s": DT, "measurement": "/joint_states"}
    base.update(settings)
    return BehaviorController(engine, FrameInputs(FrameBuffer()),
                              ControllerSettings(**base))  # type: ignore[arg-type]


# ------------------------------------------------------------------ input frames (moved)
def test_split_person_frame() -> None:
    assert split_person_frame("r_wrist_1") == ("r_wrist", "1")
    assert split_person_frame("body_abc_2") == ("body", "abc_2")
    assert split_person_frame("head_") is None
    assert split_person_frame("target/hand_goal") is None
    assert split_person_frame("wrist_1") is None


def test_the_node_reads_only_the_person_parts_its_behaviour_uses(character) -> None:
    robot, part_map = character
    engine = MotionEngine(load_behavior(behavior_file("greet_and_match")), robot, part_map)
    # Its person nodes read the head and the right wrist; body and head choose "nearest".
    assert behavior_person_parts(engine) == {"head", "r_wrist", "body"}


# ------------------------------------------------------------------ start posture
def test_the_start_posture_takes_the_newest_knowledge_first() -> None:
    rest = np.zeros(3)
    measured = MeasuredPosture(rest)
    last = np.array([0.3, 0.0, 0.0])
    # nothing known: rest
    assert choose_start_posture(measured, None, now_s=10.0, fresh_s=2.0).source == "rest"
    assert choose_start_posture(measured, None, now_s=10.0, fresh_s=2.0).q is None
    # a command, nothing measured: the command
    got = choose_start_posture(measured, last, now_s=10.0, fresh_s=2.0)
    assert got.source == "last_command" and np.array_equal(got.q, last)
    # a measurement that is not fresh (3 s old, fresh_s 2 s): below the last command ...
    measured.update(np.array([0.0, 0.2, 0.0]), at_s=7.0)
    assert choose_start_posture(measured, last, now_s=10.0, fresh_s=2.0).source == "last_command"
    # ... and above rest
    got = choose_start_posture(measured, None, now_s=10.0, fresh_s=2.0)
    assert got.source == "old_measured" and np.array_equal(got.q, [0.0, 0.2, 0.0])
    # a fresh one (exactly fresh_s old counts) wins over the last command
    got = choose_start_posture(measured, last, now_s=9.0, fresh_s=2.0)
    assert got.source == "measured" and np.array_equal(got.q, [0.0, 0.2, 0.0])
    # the result is a copy: later measurements do not change it
    measured.q[1] = 5.0
    assert got.q is not None and got.q[1] == 0.2
    assert got.describe("/joint_states") == "measured /joint_states"


def test_start_refuses_without_a_fresh_measurement_when_required(character) -> None:
    robot, part_map = character
    c = _controller(character, require_measured=True, fresh_s=1.0)
    assert c.start(0.0, 100.0) is None
    assert not c.running and not c.engine.machine.started
    c.measure(_posture(part_map, robot, 0, 0.0), at_s=98.5)  # 1.5 s before: too old
    assert c.start(0.0, 100.0) is None
    q = _posture(part_map, robot, _widest_joint(robot), 0.3)
    c.measure(q, at_s=99.5)
    posture = c.start(0.0, 100.0)
    assert posture is not None and posture.source == "measured"
    assert c.running and c.engine.state == "idle"
    q_cmd, _ = c.tick(0.0, 100.0)
    # the first command starts where the body is: one 10 ms tick from it at most
    assert np.max(np.abs(q_cmd - q)) < 0.05


def test_a_reload_while_running_starts_from_the_fresh_measurement(character) -> None:
    """Not from the last command: the body did not follow it (torque off, blocked)."""
    robot, part_map = character
    c = _controller(character, fresh_s=1.0)
    c.measure(part_map.rest_q.copy(), 0.0)
    c.start(0.0, 0.0)
    for i in range(20):
        c.tick(i * DT, i * DT)
    held = _posture(part_map, robot, _widest_joint(robot), 0.4)
    c.measure(held, at_s=0.2)
    assert np.max(np.abs(c.last_command - held)) > 0.3
    restarts = []
    c.on_restart = restarts.append
    c.swap(c.prepare(behavior_file("hand_match")), t_s=0.2, mono_s=0.2)
    assert [p.source for p in restarts] == ["measured"]
    q_cmd, _ = c.tick(0.21, 0.21)
    assert np.max(np.abs(q_cmd - held)) < 0.05


# ------------------------------------------------------------------ holding
def test_it_holds_while_measurements_stop_and_restarts_from_the_new_posture(
        character, caplog) -> None:
    robot, part_map = character
    c = _controller(character, hold_after_s=0.5)
    c.measure(part_map.rest_q.copy(), 0.0)
    c.start(0.0, 0.0)
    for i in range(30):  # measured every tick, up to 0.3 s
        assert c.tick(i * DT, i * DT) is not None
        c.measure(c.last_command.copy(), i * DT)
    assert not c.holding
    caplog.set_level(logging.WARNING, "motion_graph.control")
    assert c.tick(0.6, 0.6) is not None  # 0.31 s without: still within hold_after_s
    assert c.tick(0.9, 0.9) is None and c.holding  # 0.61 s: holds
    assert "no /joint_states for 0.61 s: holding" in caplog.text
    assert c.tick(1.5, 1.5) is None
    # the body comes back somewhere else (a restarted driver)
    elsewhere = _posture(part_map, robot, _widest_joint(robot), -0.5)
    c.measure(elsewhere, 1.6)
    q_cmd, _ = c.tick(1.6, 1.6)
    assert not c.holding and "/joint_states are back" in caplog.text
    assert c.engine.state == "idle"  # the behaviour restarted
    assert np.max(np.abs(q_cmd - elsewhere)) < 0.05  # from the new posture: no jump back


def test_it_never_holds_with_hold_after_0(character) -> None:
    c = _controller(character, hold_after_s=0.0)
    c.start(0.0, 0.0)  # nothing measured: the rest posture
    assert c.tick(0.0, 1e6) is not None and not c.holding


# ------------------------------------------------------------------ clock
def test_a_paused_clock_gives_no_command_and_a_backward_jump_restarts(character, caplog) -> None:
    c = _controller(character)
    c.inputs.buffer.set_transform("world", "head_1", HEAD, IDENT, 10.0)
    c.start(10.0, 0.0)
    for i in range(50):
        c.tick(10.0 + i * DT, 0.0)
    assert c.tick(10.49, 0.0) is None  # the clock did not move
    last = c.last_command.copy()
    caplog.set_level(logging.WARNING, "motion_graph.control")
    q_cmd, _ = c.tick(2.0, 0.0)  # a simulation restarted
    assert c.clock_jumps_back == 1 and "clock jumped back 8.490 s" in caplog.text
    assert c.engine.t_s == 2.0 and c.engine.state == "idle"
    assert c.inputs.buffer.frames() == ()  # dynamic transforms dropped, as tf2 does
    assert np.max(np.abs(q_cmd - last)) < 0.05  # from the last command: no jump
    assert c.tick(2.01, 0.0) is not None


def test_a_long_stall_is_one_bounded_tick(character) -> None:
    robot, _ = character
    c = _controller(character)
    c.inputs.buffer.set_transform("world", "head_1", HEAD, IDENT, 0.0)
    c.start(0.0, 0.0)
    for i in range(3):  # the person is seen: greet, the hand is to rise
        c.tick(i * DT, 0.0)
    assert c.engine.state == "greet"
    q0 = c.last_command.copy()
    c.inputs.buffer.set_transform("world", "head_1", HEAD, IDENT, 5.0)
    _, dq = c.tick(5.0, 0.0)  # 5 s later (a stall): the trajectory is over, the target far
    step = c.last_command - q0
    assert np.abs(step).max() > 0.01  # it moved
    # the IK's step length (q + dq dt == q_next) was 10 periods, not the 5 s of the stall
    np.testing.assert_allclose(dq * 10 * DT, step, atol=1e-9)
    # so each joint moved at most its speed limit times 10 periods
    assert np.all(np.abs(step) <= np.asarray(robot.velocity_limit) * 10 * DT * (1 + 1e-9))


# ------------------------------------------------------------------ reload
def test_prepare_refuses_a_broken_file_and_the_running_engine_goes_on(character, tmp_path) -> None:
    c = _controller(character)
    c.start(0.0, 0.0)
    before = c.engine
    bad = tmp_path / "bad.yaml"
    bad.write_text(Path(behavior_file("wave")).read_text().replace("type: lerp", "type: lrep"))
    with pytest.raises(BehaviorError, match=rf"{bad}:\d+:"):
        c.stage(str(bad))
    assert not c.commit(0.1, 0.1)  # nothing staged
    with pytest.raises(MotionGraphError, match="no such file"):
        c.prepare("no_such_behaviour")
    assert c.engine is before and c.tick(0.01, 0.01) is not None


def test_swap_keeps_live_parameters_with_the_same_default_in_range(character, tmp_path) -> None:
    c = _controller(character)
    c.engine.set_param("mood", 0.9)
    old = c.engine
    c.stage(behavior_file("wave"))
    assert c.engine is old  # staged only
    assert c.commit(0.0, 0.0) and c.engine is not old
    assert not c.commit(0.0, 0.0)  # committed once
    assert c.engine.params["mood"] == 0.9  # same default: live value kept
    text = Path(behavior_file("wave")).read_text()
    other = tmp_path / "other_default.yaml"
    other.write_text(text.replace("default: 0.5", "default: 0.4", 1))
    c.swap(c.prepare(str(other)), 0.0, 0.0)
    assert c.engine.params["mood"] == 0.4  # another default: the new one
    c.swap(c.prepare(behavior_file("wave")), 0.0, 0.0)
    c.engine.set_param("mood", 0.9)
    narrow = tmp_path / "narrow.yaml"
    narrow.write_text(text.replace("max: 1.0", "max: 0.6", 1))
    c.swap(c.prepare(str(narrow)), 0.0, 0.0)
    assert c.engine.params["mood"] == 0.5  # live value outside the new range: the default


def test_transitions_are_heard_across_swaps_and_stopped_swaps_do_not_start(character) -> None:
    c = _controller(character)
    heard: list[tuple[str, str]] = []
    c.add_transition_listener(lambda t, a, b: heard.append((a, b)))
    c.swap(c.prepare(behavior_file("wave")), 0.0, 0.0)
    assert not c.engine.machine.started  # not running: the new engine waits for start
    c.inputs.buffer.set_transform("world", "head_1", HEAD, IDENT, 0.0)
    c.start(0.0, 0.0)
    for i in range(1, 20):
        c.inputs.buffer.set_transform("world", "head_1", HEAD, IDENT, i * DT)
        c.tick(i * DT, 0.0)
    assert ("idle", "greet") in heard


# ------------------------------------------------------------------ inputs from TF
def test_frame_inputs_read_frames_and_rep155_people_in_the_world_frame(character,
                                                                       tmp_path) -> None:
    robot, part_map = character
    text = Path(behavior_file("wave")).read_text().replace(
        "    - {name: torso, type: body_part, part: torso}\n",
        "    - {name: torso, type: body_part, part: torso}\n"
        "    - {name: cup, type: frame, frame: cup}\n", 1)
    path = tmp_path / "with_cup.yaml"
    path.write_text(text)
    engine = load_engine(path, robot, part_map)
    buf = FrameBuffer()
    inputs = FrameInputs(buf, person_timeout_s=1.0)
    inputs.bind(engine)
    assert inputs.frame_names == ("cup",)
    s = math.sqrt(0.5)
    buf.set_transform("world", "table", (1.0, 0.0, 0.7), (0.0, 0.0, s, s), 0.0, static=True)
    buf.set_transform("table", "cup", (0.1, 0.0, 0.05), IDENT, 4.0)
    buf.set_transform("world", "camera", (0.0, 0.0, 2.0), IDENT, 0.0, static=True)
    buf.set_transform("camera", "head_7", (0.8, 0.0, -0.4), IDENT, 4.5)
    buf.set_transform("world", "r_wrist_7", (0.5, -0.2, 1.2), IDENT, 4.5)  # not read: unused
    buf.set_transform("world", "head_8", (2.0, 0.0, 1.6), IDENT, 3.0)  # older than 1 s
    inputs.fill(engine.inputs, 5.0)
    cup = engine.inputs.frames["cup"]
    # cup in world: yaw 90 of (0.1, 0, 0.05) is (0, 0.1, 0.05), plus the table's (1, 0, 0.7)
    np.testing.assert_allclose(cup.pose.p, [1.0, 0.1, 0.75], atol=1e-12)
    assert cup.stamp_s == 4.0
    assert set(engine.inputs.people) == {"7"}
    assert set(engine.inputs.people["7"]) == {"head"}
    np.testing.assert_allclose(engine.inputs.people["7"]["head"].pose.p, HEAD, atol=1e-12)
    assert inputs.newest_person_s == 4.5
    buf.clear()  # the cup's transform gone: the frame is left out (the graph sees it lost)
    inputs.fill(engine.inputs, 5.0)
    assert "cup" not in engine.inputs.frames and engine.inputs.people == {}


def test_frame_inputs_drop_person_frames_on_loops_and_below_two_parents(character) -> None:
    robot, part_map = character
    engine = load_engine(behavior_file("wave"), robot, part_map)
    buf = FrameBuffer()
    inputs = FrameInputs(buf)
    inputs.bind(engine)
    # two senders disagree about head_1's parent, switching back and forth
    for k, t in enumerate((1.0, 1.1, 1.2, 1.3)):
        buf.set_transform("world" if k % 2 == 0 else "camera", "head_1", HEAD, IDENT, t)
    buf.set_transform("world", "camera", (0.0, 0.0, 0.0), IDENT, 0.0, static=True)
    # head_2 hangs below a loop a <-> b
    buf.set_transform("a", "b", (0.0, 0.0, 0.0), IDENT, 1.3)
    buf.set_transform("b", "a", (0.0, 0.0, 0.0), IDENT, 1.3)
    buf.set_transform("a", "head_2", HEAD, IDENT, 1.3)
    inputs.fill(engine.inputs, 1.4)
    assert engine.inputs.people == {}
    assert inputs.person_frames_two_parents == 1 and "head_1" in inputs.conflicts
    assert inputs.person_frames_in_loops == 1
    assert {"a", "b"} <= inputs.take_loop_frames() and inputs.loop_frames == set()


def test_frame_inputs_kept_lookups_equal_fresh_ones(character, tmp_path) -> None:
    """Lookups kept while the buffer is unchanged give what looking up every tick gives."""
    import random

    robot, part_map = character
    text = Path(behavior_file("greet_and_match")).read_text()
    text = text.replace("  nodes:\n", "  nodes:\n    - {name: cup, type: frame, frame: cup}\n", 1)
    path = tmp_path / "with_cup.yaml"
    path.write_text(text)
    engine = load_engine(path, robot, part_map)
    buf = FrameBuffer(conflict_window_s=0.3)
    kept = FrameInputs(buf, person_timeout_s=0.5)
    kept.bind(engine)
    assert kept.reads("cup") and kept.reads("r_wrist_3") and kept.reads("head_x")
    assert not kept.reads("l_ankle_3") and not kept.reads("camera")
    assert not kept.reads(robot.frame_names[-1])
    rng = random.Random(4)
    parents = ("world", "camera", "a", "b")
    children = ("head_1", "r_wrist_1", "body_2", "head_2", "cup", "camera", "a", "b")
    t = 0.0
    for step in range(1500):
        t += 0.01
        for _ in range(rng.choice((0, 0, 0, 1, 2))):  # mostly nothing new: lookups kept
            parent, child = rng.choice(parents), rng.choice(children)
            p = (rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(0, 2))
            buf.set_transform(parent, child, p, IDENT, t - rng.choice((0.0, 0.0, 0.2, 2.0)),
                              static=rng.random() < 0.1)
        if step % 400 == 399:
            buf.clear()
        fresh = FrameInputs(buf, person_timeout_s=0.5)  # no lookups kept
        fresh.bind(engine)
        fresh_inputs = copy_inputs = engine.inputs
        kept.fill(copy_inputs, t)
        got_frames = {k: (v.pose.p.tolist(), v.stamp_s) for k, v in copy_inputs.frames.items()}
        got_people = {pid: {part: (sp.pose.p.tolist(), sp.pose.R.tolist(), sp.stamp_s)
                            for part, sp in parts.items()}
                      for pid, parts in copy_inputs.people.items()}
        fresh.fill(fresh_inputs, t)
        assert got_frames == {k: (v.pose.p.tolist(), v.stamp_s)
                              for k, v in fresh_inputs.frames.items()}
        assert got_people == {pid: {part: (sp.pose.p.tolist(), sp.pose.R.tolist(), sp.stamp_s)
                                    for part, sp in parts.items()}
                              for pid, parts in fresh_inputs.people.items()}
        assert kept.newest_person_s == fresh.newest_person_s
        assert kept.conflicts == fresh.conflicts
        if step % 100 == 0:  # the drop counters count per tick, as a fresh fill counts them
            n_loop, n_two = kept.person_frames_in_loops, kept.person_frames_two_parents
            kept.fill(engine.inputs, t)
            assert kept.person_frames_in_loops - n_loop == fresh.person_frames_in_loops
            assert kept.person_frames_two_parents - n_two == fresh.person_frames_two_parents


# ------------------------------------------------------------------ staged jobs
def test_staged_jobs_run_one_stage_per_call_when_it_fits() -> None:
    left = [1.0]
    jobs = StagedJobs(max_delay_s=3600.0, time_left_s=lambda: left[0])
    done: list[str] = []

    def job():
        done.append("a")
        yield
        done.append("b")

    jobs.add("j", period_s=1.0, start=job, catch_up_s=0.1)
    jobs.run("j", 0.0)
    assert done == ["a"] and jobs.running("j")
    jobs.run("j", 0.1)  # a run is going: the schedule does not matter
    assert done == ["a", "b"] and not jobs.running("j")
    jobs.run("j", 0.5)  # not due before 1.0
    assert done == ["a", "b"]
    left[0] = 0.0  # no time left before the deadline: a stage that cost anything waits
    jobs.run("j", 1.0)
    jobs.run("j", 1.1)
    assert done == ["a", "b"] and jobs.running("j")  # due, started, waiting
    left[0] = 1.0
    jobs.run("j", 1.2)
    jobs.run("j", 1.3)
    assert done == ["a", "b", "a", "b"]
    jobs.run("j", 2.0, enabled=False)  # due but disabled: skipped, the schedule moves on
    jobs.run("j", 2.5)
    assert done == ["a", "b", "a", "b"]
    jobs.schedule_from(2.5)  # due now
    jobs.run("j", 2.5)
    assert done == ["a", "b", "a", "b", "a"]


def test_a_stage_leaves_the_reserve_before_the_deadline() -> None:
    """With a reserve, a stage runs only in a tick that leaves that much after it."""
    left = [0.0008]
    jobs = StagedJobs(max_delay_s=3600.0, time_left_s=lambda: left[0], reserve_s=0.0005)
    done: list[int] = []

    def job():
        done.append(0)
        yield
        done.append(1)
        yield

    jobs.add("j", period_s=1.0, start=job, catch_up_s=0.1)
    jobs.run("j", 0.0)  # 0.8 ms left, nothing known of its cost: it runs
    assert done == [0]
    jobs._cost_s[("j", 1)] = 0.0001  # the next stage cost 0.1 ms before
    left[0] = 0.0006  # a heavy tick: 0.6 - 0.15 < 0.5 ms would be left
    jobs.run("j", 0.001)
    assert done == [0] and jobs.running("j")
    left[0] = 0.0007  # a light one: 0.7 - 0.15 >= 0.5 ms
    jobs.run("j", 0.002)
    assert done == [0, 1]


def test_a_stage_that_waited_too_long_runs_anyway() -> None:
    jobs = StagedJobs(max_delay_s=0.0, time_left_s=lambda: 0.0)
    done: list[int] = []

    def job():
        for i in range(3):
            done.append(i)
            yield

    jobs.add("j", 1.0, job, catch_up_s=0.1)
    for _ in range(4):
        jobs.run("j", 0.0)
    assert done == [0, 1, 2] and not jobs.running("j")

"""Run a behaviour with a scripted person on any body, at a fixed control rate, and record it.

This is the headless core demo and the harness of the closed-loop tests: the
:class:`~motion_graph.control.BehaviorController` the motion node runs (graph + state machine +
trajectories + IK, start posture, inputs) drives a :class:`~motion_graph.bodies.base.Body` in
lockstep (or paced to the wall clock), and every tick is logged for plots and assertions.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from motion_graph.behavior import BehaviorSpec
from motion_graph.bodies.base import Body
from motion_graph.bodies.kinematic import KinematicBody
from motion_graph.control import BehaviorController, ControllerSettings, load_engine
from motion_graph.engine import MotionEngine
from motion_graph.errors import MotionGraphError, NameNotFoundError
from motion_graph.geometry import FloatArray, Pose
from motion_graph.graph import GraphInputs, StampedPose
from motion_graph.ik import IkSettings
from motion_graph.resources import DEFAULT_CHARACTER, character_part_map, character_urdf
from motion_graph.robot import PartMap, RobotModel, load_robot
from motion_graph.robot.joints import JointLayout
from motion_graph.sim.person import ScriptedPerson

PERSON_LOG_PARTS = ("head", "r_wrist", "body")


@dataclass
class RunLog:
    """Everything that happened in a run, one row per control tick.

    Attributes:
        behavior: Behaviour name.
        body: Body class name.
        rate_hz: Control rate [Hz].
        t: Tick times [s], shape (N,).
        states: Current state after each tick.
        parts: Body parts with a motion task.
        desired: Trajectory positions [m] per part, (N, 3).
        target: Target positions [m] per part, (N, 3) (NaN before the first command).
        target_valid: Whether the target was valid, per part, (N,).
        measured: Part frame positions [m] from the measured posture (FK), (N, 3).
        q_cmd: Commanded joint positions [rad], (N, nq), in the robot's layout.
        q_meas: Measured joint positions [rad], (N, nq).
        joint_names: Joint order of q_cmd and q_meas.
        lower: Joint lower limits [rad].
        upper: Joint upper limits [rad].
        person: Person part positions [m], (N, 3), NaN while absent (the first person).
        people: Every scripted person's part positions by id [m], (N, 3) each.
        params: Parameter values per tick, (N,) each.
        transitions: (t [s], from, to) for every state change.
        tick_us: Wall time of each control tick (inputs and engine) [µs], (N,).
    """

    behavior: str
    body: str
    rate_hz: float
    t: FloatArray
    states: list[str]
    parts: tuple[str, ...]
    desired: dict[str, FloatArray]
    target: dict[str, FloatArray]
    target_valid: dict[str, np.ndarray]
    measured: dict[str, FloatArray]
    q_cmd: FloatArray
    q_meas: FloatArray
    joint_names: tuple[str, ...]
    lower: FloatArray
    upper: FloatArray
    person: dict[str, FloatArray]
    params: dict[str, FloatArray]
    people: dict[str, dict[str, FloatArray]] = field(default_factory=dict)
    transitions: list[tuple[float, str, str]] = field(default_factory=list)
    tick_us: FloatArray = field(default_factory=lambda: np.zeros(0))
    layout: JointLayout | None = None
    """The robot's joint layout (None: one value per joint, the scalar convention)."""

    def state_mask(self, *names: str) -> np.ndarray:
        """Boolean mask of the ticks spent in any of the named states."""
        return np.isin(np.array(self.states), names)

    def joint_angles(self, name: str) -> tuple[FloatArray, FloatArray]:
        """Commanded and measured angle [rad] (N,) of a scalar joint.

        A one-angle joint by its name; a ball joint's component by its twin hinge's name
        (the scalar convention, :class:`~motion_graph.robot.joints.JointLayout`).

        Raises:
            NameNotFoundError: No such scalar joint (the message lists them).
        """
        layout = self.layout
        names = self.joint_names if layout is None else layout.scalar_names
        if name not in names:
            raise NameNotFoundError("joint", name, names)
        k = names.index(name)
        if layout is None or not layout.has_balls:
            return self.q_cmd[:, k], self.q_meas[:, k]
        cmd = np.array([layout.to_scalar(q)[0][k] for q in self.q_cmd])
        meas = np.array([layout.to_scalar(q)[0][k] for q in self.q_meas])
        return cmd, meas


def load_character(character: str = DEFAULT_CHARACTER) -> tuple[RobotModel, PartMap]:
    """One of the package's characters: robot model and part map.

    Args:
        character: Its name, one of :data:`~motion_graph.resources.CHARACTERS`.
    """
    return load_robot(character_urdf(character), character_part_map(character))


def run_behavior(
    behavior: BehaviorSpec | str | Path,
    *,
    person: ScriptedPerson | None,
    duration_s: float,
    body: Body | None = None,
    rate_hz: float = 200.0,
    robot: RobotModel | None = None,
    part_map: PartMap | None = None,
    params: Mapping[str, float] | None = None,
    param_schedule: Sequence[tuple[float, str, float]] = (),
    events: Sequence[tuple[float, str]] = (),
    people: Sequence[ScriptedPerson] = (),
    actions: Sequence[tuple[float, Callable[[BehaviorController], None]]] = (),
    ik_settings: IkSettings | None = None,
    realtime: bool = False,
    on_transition: Callable[[float, str, str], None] | None = None,
    progress: Callable[[float], None] | None = None,
    on_tick: Callable[[float], None] | None = None,
) -> RunLog:
    """Run ``behavior`` for ``duration_s`` [s] and return the log.

    Args:
        behavior: A loaded behaviour or the path of a behaviour file.
        person: The scripted person (None: nobody there).
        duration_s: How long to run [s].
        body: What executes the joint targets (default: a kinematic body).
        rate_hz: Control rate [Hz].
        robot: Robot model (default: the package's character).
        part_map: Part map (default: the character's).
        params: Parameter values to start with.
        param_schedule: ``(t_s, name, value)`` parameter changes during the run.
        events: ``(t_s, name)`` external events during the run.
        people: More scripted people (with ``person``, or instead of it), each with its
            own id.
        actions: ``(t_s, action)``: what an agent does during the run, e.g.
            ``lambda c: c.choose_person("2")`` or ``lambda c: c.bind("person_head", "1")``.
        ik_settings: IK settings (default: the solver's defaults).
        realtime: Pace the loop to the wall clock (for demos).
        on_transition: Called with ``(t_s, from, to)`` on each state change.
        progress: Called with the fraction done, every tenth of the run.
        on_tick: Called with the time [s] after each tick's body step (to read the body).
    """
    if robot is None or part_map is None:
        robot, part_map = load_character()
    if isinstance(behavior, BehaviorSpec):
        engine = MotionEngine(behavior, robot, part_map, ik_settings=ik_settings)
    else:
        engine = load_engine(behavior, robot, part_map, ik_settings=ik_settings)
    spec = engine.behavior
    for name, value in (params or {}).items():
        engine.set_param(name, value)
    if body is None:
        body = KinematicBody.for_robot(robot)
    dt = 1.0 / rate_hz
    n = round(duration_s * rate_hz)
    cast = ([person] if person is not None else []) + list(people)
    scripted = ScriptedInputs(cast[0] if cast else None, cast[1:])
    # Ticks in lockstep with the body: its readings come every tick, so it never holds, and
    # the simulated time is also the readings' clock.
    controller = BehaviorController(engine, scripted, ControllerSettings(period_s=dt))
    parts = tuple(engine.parts_with_tasks())
    log = _empty_log(spec.name, type(body).__name__, rate_hz, n, parts, robot, spec)
    log.people = {p.person_id: {k: np.full((n, 3), np.nan) for k in PERSON_LOG_PARTS}
                  for p in cast}
    names = part_map.part_names
    rows = [names.index(p) for p in parts]  # the logged parts' rows in the IK's part poses
    if on_transition is not None:
        controller.add_transition_listener(on_transition)
    controller.add_transition_listener(lambda t, a, b: log.transitions.append((t, a, b)))

    body.reset(part_map.rest_q)
    controller.measure(part_map.rest_q.copy(), 0.0)
    controller.start(0.0, 0.0)
    schedule = sorted(param_schedule)
    pending_events = sorted(events)
    pending_actions = sorted(actions, key=lambda a: a[0])
    wall0 = time.perf_counter()
    progress_step = max(duration_s / 10.0, dt)
    next_progress = progress_step
    for i in range(n):
        t = i * dt
        while schedule and schedule[0][0] <= t:
            _, pname, pvalue = schedule.pop(0)
            engine.set_param(pname, pvalue)
        while pending_events and pending_events[0][0] <= t:
            engine.post_event(pending_events.pop(0)[1])
        while pending_actions and pending_actions[0][0] <= t:
            pending_actions.pop(0)[1](controller)
        c0 = time.perf_counter()
        command = controller.tick(t, t)
        log.tick_us[i] = (time.perf_counter() - c0) * 1e6
        if command is None:  # cannot happen in lockstep: time moves, readings are fresh
            raise MotionGraphError(f"the controller gave no command at t = {t:.3f} s")
        q_cmd, dq_cmd = command
        body.send(q_cmd, dq_cmd)
        body.advance(dt)
        reading = body.read()
        if on_tick is not None:
            on_tick(t)
        controller.measure(reading.q, t)
        _record(log, engine, i, t, q_cmd, reading.q, scripted.seen, rows)
        for pid, seen in scripted.seen_by_id.items():
            for k, arr in log.people[pid].items():
                if k in seen:
                    arr[i] = seen[k].p
        if realtime:
            lag = wall0 + (i + 1) * dt - time.perf_counter()
            if lag > 0:
                time.sleep(lag)
        if progress is not None and t >= next_progress:
            progress(t / duration_s)
            next_progress += progress_step
    return log


class ScriptedInputs:
    """Scripted people as the controller's input source: what a tracker would see.

    Args:
        person: The scripted person (None: nobody there).
        others: More scripted people (ids distinct from ``person``'s).

    Attributes:
        seen: The first person's parts at the latest :meth:`fill` (empty while absent).
        seen_by_id: Every person's parts at the latest :meth:`fill`, by id.
    """

    def __init__(self, person: ScriptedPerson | None,
                 others: Sequence[ScriptedPerson] = ()) -> None:
        self.person = person
        self.others = tuple(others)
        self.seen: dict[str, Pose] = {}
        self.seen_by_id: dict[str, dict[str, Pose]] = {}

    def bind(self, engine: MotionEngine) -> None:
        """Nothing to read from the behaviour."""

    def restart(self) -> None:
        """Nothing stored."""

    def fill(self, inputs: GraphInputs, t_s: float) -> None:
        """Put the people's parts at ``t_s`` [s] into ``inputs.people``."""
        people = inputs.people
        person = self.person
        if person is None:
            people.clear()
            self.seen = {}
            return
        parts = self.seen = person.parts(t_s)
        if not parts:
            people.pop(person.person_id, None)
        else:
            people[person.person_id] = {k: StampedPose(pose, t_s) for k, pose in parts.items()}
        self.seen_by_id = {person.person_id: parts}
        for other in self.others:
            seen = self.seen_by_id[other.person_id] = other.parts(t_s)
            if seen:
                people[other.person_id] = {k: StampedPose(pose, t_s) for k, pose in seen.items()}
            else:
                people.pop(other.person_id, None)


def _empty_log(
    name: str,
    body: str,
    rate_hz: float,
    n: int,
    parts: tuple[str, ...],
    robot: RobotModel,
    spec: BehaviorSpec,
) -> RunLog:
    nj = robot.nq
    nan3 = lambda: np.full((n, 3), np.nan)  # noqa: E731
    return RunLog(
        behavior=name,
        body=body,
        rate_hz=rate_hz,
        t=np.zeros(n),
        states=[""] * n,
        parts=parts,
        desired={p: nan3() for p in parts},
        target={p: nan3() for p in parts},
        target_valid={p: np.zeros(n, dtype=bool) for p in parts},
        measured={p: nan3() for p in parts},
        q_cmd=np.zeros((n, nj)),
        q_meas=np.zeros((n, nj)),
        joint_names=tuple(robot.joint_names),
        lower=np.asarray(robot.lower, dtype=float).copy(),
        upper=np.asarray(robot.upper, dtype=float).copy(),
        person={p: nan3() for p in PERSON_LOG_PARTS},
        params={p: np.zeros(n) for p in spec.parameters},
        tick_us=np.zeros(n),
        layout=robot.layout,
    )


def _record(
    log: RunLog,
    engine: MotionEngine,
    i: int,
    t: float,
    q_cmd: FloatArray,
    q_meas: FloatArray,
    seen: dict[str, Pose],
    rows: Sequence[int],
) -> None:
    log.t[i] = t
    log.states[i] = engine.state
    log.q_cmd[i] = q_cmd
    log.q_meas[i] = q_meas
    # the parts' frames at the measured posture (into the IK's own buffers, no copies)
    positions, _ = engine.ik.part_pose_arrays(q_meas)
    for p, row in zip(log.parts, rows, strict=True):
        st = engine.parts[p]
        log.desired[p][i] = st.desired_p
        if st.command is not None:
            log.target[p][i] = st.target_p
        log.target_valid[p][i] = st.target_valid
        log.measured[p][i] = positions[row]
    for k in PERSON_LOG_PARTS:
        if k in seen:
            log.person[k][i] = seen[k].p
    for k, arr in log.params.items():
        arr[i] = engine.params[k]

"""The motion engine: one control tick = target graph + state machine + trajectories + IK.

The engine knows nothing about where its inputs come from (TF, a tracker, a script) or what
body executes its output (kinematic, MuJoCo, servos, ros2_control); the caller fills
:attr:`MotionEngine.inputs`, calls :meth:`MotionEngine.tick` at the control rate, and sends
the returned joint targets to its body.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from motion_graph.errors import BodyPartNotFoundError, NameNotFoundError, ParameterError
from motion_graph.geometry import FloatArray, Pose
from motion_graph.graph import GraphInputs, TargetGraph
from motion_graph.graph.bindings import BindingError, is_person_id
from motion_graph.graph.frozen import FrozenTarget
from motion_graph.graph.people import CHOSEN
from motion_graph.graph.values import Value
from motion_graph.ik import IkSettings, IkSolver, IkTargetError
from motion_graph.machine import StateMachine
from motion_graph.robot import PartMap, RobotModel
from motion_graph.spec.behavior import BehaviorSpec, MotionSpec, Number, ParamRef, StateSpec
from motion_graph.trajectory import PartMotion


@dataclass(frozen=True)
class EngineSettings:
    """Settings of the control tick.

    Attributes:
        aim_distance_m: For ``aim`` parts (gaze), the distance along the aim axis of the
            point the part is taken to look at when it starts [m].
        min_follow_s: Shortest time used to reach a moved target again [s]; guards against
            a zero re-plan time (a jump).
    """

    aim_distance_m: float = 1.0
    min_follow_s: float = 0.05


@dataclass
class PartState:
    """What one body part is doing (read by plots, markers and the ROS node).

    Attributes:
        name: Body part name.
        command: The motion command it follows (None: not commanded yet).
        desired_p: Trajectory position this tick [m], world frame.
        desired_v: Trajectory velocity this tick [m/s].
        target_p: Target position this tick [m] (the graph output).
        target_valid: Whether the target is currently valid.
    """

    name: str
    command: MotionSpec | None
    desired_p: FloatArray
    desired_v: FloatArray
    target_p: FloatArray
    target_valid: bool


class MotionEngine:
    """Runs a behaviour on a robot model.

    Args:
        behavior: The loaded behaviour.
        robot: The robot model the IK uses.
        part_map: Binds the behaviour's body parts to the robot's frames.
        ik_settings: IK settings.
        settings: Engine settings.

    Raises:
        MotionGraphError: The behaviour does not fit the robot (unknown parts, ...).
    """

    def __init__(
        self,
        behavior: BehaviorSpec,
        robot: RobotModel,
        part_map: PartMap,
        ik_settings: IkSettings | None = None,
        settings: EngineSettings | None = None,
    ) -> None:
        self.behavior = behavior
        self.robot = robot
        self.part_map = part_map
        self.settings = settings or EngineSettings()
        self.params: dict[str, float] = {
            n: float(p.default) for n, p in behavior.parameters.items()
        }
        self.graph = TargetGraph(
            behavior.graph, behavior.parameters, part_names=part_map.parts.keys()
        )
        self.machine = StateMachine(behavior.machine)
        self.ik = IkSolver(robot, part_map, ik_settings or IkSettings())
        self.inputs = GraphInputs(params=self.params)
        self._motion_parts = tuple(n for n, s in part_map.parts.items() if s.task != "none")
        for state in behavior.machine.states:
            for m in state.motions:
                if m.part not in self._motion_parts:
                    raise BodyPartNotFoundError(m.part, self._motion_parts)
        self.parts: dict[str, PartState] = {}
        self._motions: dict[str, PartMotion] = {}
        self._entry_motions: list[PartMotion] = []
        self._listeners: list[Callable[[float, str, str], None]] = []
        self.q: FloatArray = part_map.rest_q.copy()
        self.dq: FloatArray = np.zeros(robot.nv)
        self.t_s = 0.0
        self._started = False
        # Own part poses, updated in place every tick: Pose objects whose arrays are rows
        # of two buffers, so a refresh is two array copies.
        self._own_names = tuple(part_map.parts)
        k = len(self._own_names)
        self._own_p = np.zeros((k, 3))
        self._own_R = np.tile(np.eye(3), (k, 1, 1))
        self._own_poses = tuple(Pose(np.zeros(3), np.eye(3)) for _ in self._own_names)
        for i, pose in enumerate(self._own_poses):
            pose.p, pose.R = self._own_p[i], self._own_R[i]
        self._own_dict: dict[str, Pose] | None = None
        # Per commanded part, what the tick needs without dict lookups (see _issue).
        self._active: list[_ActivePart] = []
        self._frozen: dict[str, FrozenTarget] = {}  # part -> held target (motion freeze)

    # ------------------------------------------------------------------ set-up
    def reset(self, q0: FloatArray | None = None, t_s: float = 0.0) -> None:
        """Start (again) from posture ``q0`` [rad] (default: the rest posture) at time ``t_s``."""
        self.q = (self.part_map.rest_q if q0 is None else np.asarray(q0, dtype=float)).copy()
        self.dq = np.zeros(self.robot.nv)
        self.t_s = t_s
        self.graph.reset()
        self._refresh_own_parts()
        self._motions = {}
        self.parts = {}
        for name in self._motion_parts:
            pose = self._part_point(name)
            motion = PartMotion(name, pose.p, pose.R)
            self._motions[name] = motion
            self.parts[name] = PartState(
                name, None, pose.p.copy(), np.zeros(3), pose.p.copy(), False
            )
        self._entry_motions = []
        self._frozen = {}
        self._issue(self.machine.reset(t_s), t_s, None)
        self._started = True

    def reseed(self, q_measured: FloatArray, t_s: float) -> None:
        """Continue from the measured posture ``q_measured`` [rad] (the body did not follow).

        The IK's next step starts from it (clipped into the limits) and from rest, and every
        moving part's trajectory re-plans from where the part really is to where it was
        going (:meth:`PartMotion.restart_from`), so a held or blocked part is followed, and
        resumes smoothly when let go, instead of being pulled back along the old plan.
        """
        self.q = self.robot.clip(q_measured)
        self.dq = np.zeros_like(self.q)
        self.ik.reset_motion()
        self._refresh_own_parts()
        for name, motion in self._motions.items():
            pose = self._part_point(name)
            motion.restart_from(t_s, pose.p.tolist())

    def add_transition_listener(self, fn: Callable[[float, str, str], None]) -> None:
        """Call ``fn(t_s, from_state, to_state)`` on every state change."""
        self._listeners.append(fn)

    # ------------------------------------------------------------------ run-time inputs
    def set_param(self, name: str, value: float) -> None:
        """Set a behaviour parameter.

        Raises:
            NameNotFoundError: Not a declared parameter (lists the declared ones).
            ParameterError: Not a finite number inside the declared range.
        """
        spec = self.behavior.parameters.get(name)
        if spec is None:
            raise NameNotFoundError("parameter", name, self.behavior.parameters.keys())
        v = float(value)
        if not math.isfinite(v):
            raise ParameterError(name, value, "must be a finite number")
        if not spec.minimum <= v <= spec.maximum:
            raise ParameterError(
                name, value, f"must be in [{spec.minimum}, {spec.maximum}]{_unit(spec.unit)}"
            )
        self.params[name] = v

    def post_event(self, name: str) -> None:
        """Queue a named external event for the state machine."""
        self.machine.post_event(name)

    def bind(self, node: str, source: object) -> None:
        """Re-bind input node ``node`` to ``source`` (see :mod:`motion_graph.graph.bindings`).

        The node counts as lost until the new source is seen; parts moving to a target
        computed from it re-plan to its first new value as to a new command (smoothly, in at
        least the command's ``duration_s``), and a frozen target computed from it is taken
        again.

        Raises:
            BindingError: Unknown or unbindable node, or a malformed source (lists the
                valid choices); nothing changed then.
        """
        self._new_source(self.graph.bind(node, source), release=True)

    def choose_person(self, person_id: str | None) -> None:
        """The person an agent chose, for ``person`` nodes bound to ``chosen`` (None: nobody).

        Raises:
            BindingError: Not a valid person id.
        """
        if person_id is not None and not is_person_id(person_id):
            raise BindingError(f"a chosen person is an id of letters, digits and _, got "
                               f"{person_id!r}")
        if person_id == self.inputs.chosen_person:
            return
        self.inputs.chosen_person = person_id
        affected: set[str] = set()
        for name, b in self.graph.bindings().items():
            if b.source == CHOSEN:
                affected |= self.graph.downstream(name)
        self._new_source(frozenset(affected), release=True)

    def _new_source(self, affected: frozenset[str], release: bool) -> None:
        """Parts whose target is in ``affected`` expect a step; frozen ones are taken again."""
        for ap in self._active:
            command = ap.state.command
            if command is None or command.target not in affected:
                continue
            ap.motion.expect_step(max(self.resolve(command.duration_s), 1e-3))
            if release and ap.frozen is not None:
                ap.frozen.release()

    def parts_with_tasks(self) -> tuple[str, ...]:
        """Body parts that motions can move (part-map task other than ``none``)."""
        return self._motion_parts

    @property
    def state(self) -> str:
        """Name of the current state."""
        return self.machine.state

    @property
    def motions(self) -> Mapping[str, PartMotion]:
        """Each moving body part's trajectory (read-only view; replaced by :meth:`reset`)."""
        return MappingProxyType(self._motions)

    # ------------------------------------------------------------------ the tick
    def tick(self, t_s: float, dt_s: float) -> tuple[FloatArray, FloatArray]:
        """Run one control tick at time ``t_s`` [s] lasting ``dt_s`` [s].

        Returns:
            Joint position targets [rad] (nq,) and velocity targets [rad/s] (nv,), in
            ``robot.joint_names`` order and the robot's layout (``robot.layout``).
        """
        if not self._started:
            self.reset(t_s=t_s)
        self.t_s = t_s
        self._refresh_own_parts()
        graph = self.graph
        graph.evaluate(self.inputs, t_s)
        if graph.switched:  # a person node moved to someone else: a step, not a velocity
            self._new_source(frozenset().union(*map(graph.downstream, graph.switched)), False)
        before = self.machine.state
        entered = self.machine.step(t_s, self)
        if entered is not None:
            self._issue(entered, t_s, before)
            for fn in self._listeners:
                fn(t_s, before, entered.name)
        targets = self.ik.targets
        refused = False
        for ap in self._active:
            st, target = ap.state, ap.target
            if ap.frozen is not None and ap.frozen.armed:
                ap.frozen.update()
            valid = bool(target.valid)
            st.target_valid = valid
            if valid and target.version != ap.seen:  # copy only a changed target
                st.target_p[...] = target.pt
                ap.seen = target.version
            p: FloatArray | list[float]
            v: FloatArray | list[float]
            try:
                if ap.orientation:
                    R_t = target.R if target.has_rotation else None
                    p, v, R, w = ap.motion.update(t_s, st.target_p, R_t, valid=valid)
                    targets.set(ap.slot, p, v, R, w)
                else:  # st.target_p holds target.pt when valid
                    p, v = ap.motion.update_position(t_s, target.pt if valid else None)
                    targets.set_position(ap.slot, p, v)
            except IkTargetError:
                # A trajectory toward a target beyond ~1e154 m overflows (inf/NaN): refused.
                refused = True
            st.desired_p[...] = p
            st.desired_v[...] = v
        if refused:  # hold still this tick rather than steer by the other parts alone
            self.dq = np.zeros(self.robot.nv)
            return self.q, self.dq
        self.q, self.dq = self.ik.step(self.q, dt_s=dt_s)
        return self.q, self.dq

    # ------------------------------------------------------------------ ConditionContext
    def node_valid(self, name: str) -> bool:
        """Whether graph node ``name`` currently has a value."""
        return bool(self.graph.value(name).valid)

    def node_position(self, name: str) -> FloatArray:
        """Position [m] of graph node ``name`` (world frame)."""
        return self.graph.value(name).p

    def param(self, name: str) -> float:
        """Current value of parameter ``name``."""
        return self.params[name]

    def motions_done(self) -> bool:
        """Whether every motion issued on entry to the current state has reached its end."""
        t = self.t_s
        return all(m.done(t) for m in self._entry_motions)

    # ------------------------------------------------------------------ internals
    def resolve(self, n: Number | None, default: float = 0.0) -> float:
        """The value of a setting that may be a parameter reference."""
        if n is None:
            return default
        if isinstance(n, ParamRef):
            return self.params[n.name]
        return float(n)

    def _issue(self, state: StateSpec, t_s: float, before: str | None) -> None:
        """Issue the motions of ``state``, entered at ``t_s`` from ``before`` (None: reset)."""
        self._entry_motions = []
        for m in state.motions:
            motion = self._motions[m.part]
            st = self.parts[m.part]
            st.command = m
            target = self._held_target(m, state.name == before)
            duration = max(self.resolve(m.duration_s), 1e-3)
            follow = max(self.resolve(m.follow_s, duration), self.settings.min_follow_s)
            st.target_valid = bool(target.valid)
            if target.valid:
                st.target_p[:] = target.p
            R_t = target.R if (m.orientation and target.valid and target.has_rotation) else None
            motion.command(t_s, st.target_p.copy(), duration, follow_s=follow, R_target=R_t)
            self._entry_motions.append(motion)
        slots = self.ik.targets
        self._active = [
            _ActivePart(
                self._motions[name],
                st,
                self._frozen[name].value if name in self._frozen
                else self.graph.node(st.command.target).value,
                slots.slot(name),
                st.command.orientation,
                self._frozen.get(name),
            )
            for name, st in self.parts.items()
            if st.command is not None
        ]

    def _held_target(self, m: MotionSpec, loop: bool) -> Value:
        """The value motion ``m`` starts toward: the live output, or its frozen copy.

        With ``freeze`` the part's :class:`FrozenTarget` takes the output's value now (or
        its first valid one), except for ``freeze: entry`` on a loop into the same state,
        which keeps what it holds.
        """
        live = self.graph.node(m.target).value
        if not m.freeze:
            self._frozen.pop(m.part, None)
            return live
        frozen = self._frozen.get(m.part)
        if frozen is None or frozen.live is not live:
            frozen = self._frozen[m.part] = FrozenTarget(live)
            frozen.capture()
        elif not (m.freeze == "entry" and loop):
            frozen.capture()
        return frozen.value

    def _refresh_own_parts(self) -> None:
        """Update ``inputs.parts`` in place from forward kinematics at ``self.q``.

        The IK solver keeps these kinematics: the step at the same posture reuses them.
        """
        positions, rotations = self.ik.part_pose_arrays(self.q)
        self._own_p[...] = positions
        self._own_R[...] = rotations
        parts = self.inputs.parts
        if parts is not self._own_dict:  # a new inputs.parts: put the live poses in once
            parts.update(zip(self._own_names, self._own_poses, strict=True))
            self._own_dict = parts

    def _part_point(self, name: str) -> Pose:
        """The point a part's trajectory starts from: its frame, or its aim point."""
        pose = self.inputs.parts[name]
        spec = self.part_map.parts[name]
        if spec.task == "aim":
            axis = np.asarray(spec.axis, dtype=float)
            return Pose(pose.p + self.settings.aim_distance_m * (pose.R @ axis), pose.R.copy())
        return Pose(pose.p.copy(), pose.R.copy())


class _ActivePart:
    """A commanded part as the tick sees it: its motion, state, live target, IK slot.

    Attributes:
        motion: The part's trajectory.
        state: Its :class:`PartState`.
        target: The value it follows: the output node's live value, or its frozen copy.
        slot: Its IK target slot.
        orientation: Whether the command follows the target's orientation too.
        frozen: The frozen target (``freeze``), None when it follows the live value.
        seen: ``target.version`` last copied into ``state.target_p`` (-1: none yet).
    """

    __slots__ = ("frozen", "motion", "orientation", "seen", "slot", "state", "target")

    def __init__(
        self, motion: PartMotion, state: PartState, target: Value, slot: int, orientation: bool,
        frozen: FrozenTarget | None = None,
    ) -> None:
        self.motion = motion
        self.state = state
        self.target = target
        self.slot = slot
        self.orientation = orientation
        self.frozen = frozen
        self.seen = -1


def _unit(unit: str) -> str:
    return f" [{unit}]" if unit else ""


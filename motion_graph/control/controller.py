"""Run a behaviour on a body: the one controller behind the motion node and the headless runs.

:class:`BehaviorController` owns a :class:`~motion_graph.engine.MotionEngine` and everything
around its ticks that is not middleware:

* **start posture**: every (re)start takes its posture from
  :func:`~motion_graph.control.posture.choose_start_posture` (one priority order: a fresh
  measurement, the last command, an older measurement, the rest posture);
* **start and stop**: :meth:`~BehaviorController.start` restarts the engine from that
  posture (or refuses with ``require_measured`` when no fresh measurement is there);
* **staleness**: while running, when no measured posture came for ``hold_after_s`` the
  controller holds (no commands) until one comes, then restarts the behaviour from it (the
  body may have restarted somewhere else: following the old plan would make it jump);
* **clock jumps**: when the time goes back (a simulation or bag restarted) the engine, whose
  trajectories need monotonic time, restarts at the new time and the input source drops what
  it holds (tf2 does the same);
* **reload**: :meth:`~BehaviorController.prepare` loads and checks a behaviour file for the
  loaded robot without touching the running engine; :meth:`~BehaviorController.swap` then
  replaces the engine, carrying the live parameter values over (same default, in the new
  range) and, while running, restarting from the start posture. :meth:`stage` and
  :meth:`commit` are the same two steps for a caller that validates a change first and
  applies it later (a ROS parameter callback, then its post-set callback);
* **inputs**: an :class:`~motion_graph.control.frame_inputs.InputSource` refills the graph's
  inputs each tick (frames and people from a TF buffer, or a scripted person);
* **the measured body in the loop**: each tick compares the latest fresh measurement with the
  command it answers (the previous tick's); when a joint is off by more than its threshold
  (``reseed_rad``, per joint ``reseed_joint_rad``) the engine re-seeds from the measured
  posture (:meth:`~motion_graph.engine.MotionEngine.reseed`): the IK continues from where
  the body is and the trajectories re-plan from where the parts are, so a held or blocked
  arm is followed, never yanked back, and the hand resumes its task when let go. The
  tracking error and the re-seeds are counted (:attr:`~BehaviorController.tracking_error_rad`,
  :attr:`~BehaviorController.reseeds`; the motion node puts them on ``/diagnostics``).

It is not thread-safe: a caller with several threads (the node's control thread and its
executor) serialises every call with one lock.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

from motion_graph import jit
from motion_graph.behavior import load_behavior
from motion_graph.control.frame_inputs import InputSource
from motion_graph.control.posture import MeasuredPosture, StartPosture, choose_start_posture
from motion_graph.engine import MotionEngine
from motion_graph.errors import MotionGraphError
from motion_graph.geometry import FloatArray
from motion_graph.ik import IkSettings, kernel
from motion_graph.resources import behavior_file, character_part_map, character_urdf
from motion_graph.robot import PartMap, RobotModel, load_robot


class Log(Protocol):
    """Where the controller says what it did (a :class:`logging.Logger`, a ROS logger)."""

    def info(self, message: str, /) -> object:
        """An informational message."""

    def warning(self, message: str, /) -> object:
        """A warning."""


@dataclass(frozen=True)
class ControllerSettings:
    """Settings of a :class:`BehaviorController`.

    Attributes:
        period_s: Nominal tick length [s]: the first tick's, and 10 of them bound any later
            tick's (a stall does not make the trajectories leap).
        fresh_s: A measured posture at most this old is where the body is [s].
        require_measured: :meth:`BehaviorController.start` refuses without a fresh
            measurement (a real body must never be commanded from a guessed posture).
        hold_after_s: While running, hold when no measurement came for this long [s];
            0: never hold.
        measurement: What the measured postures are called in messages.
        reseed_rad: A measured joint this far from its command [rad] re-seeds the engine
            from the measured posture (0: never; the body is then open loop).
        reseed_joint_rad: Per-joint thresholds [rad] overriding ``reseed_rad``.
    """

    period_s: float = 0.005
    fresh_s: float = 2.0
    require_measured: bool = False
    hold_after_s: float = 0.0
    measurement: str = "joint readings"
    reseed_rad: float = 0.1
    reseed_joint_rad: tuple[tuple[str, float], ...] = ()


def behavior_path(behavior: str | Path) -> Path:
    """The file of a behaviour given as a path or as the name of a shipped one.

    Raises:
        MotionGraphError: There is no such file.
    """
    path = behavior_file(str(behavior))
    if not path.is_file():
        raise MotionGraphError(
            f"behaviour {str(behavior)!r}: no such file {path} (give a .yaml path or a "
            "shipped name such as 'wave' or 'hand_match')"
        )
    return path


def carry_bindings(old: MotionEngine, new: MotionEngine) -> None:
    """Keep an agent's bindings and chosen person across a reload.

    A binding is kept for a node of the new behaviour with the same name, type and file
    default that the agent had re-bound in the old one.
    """
    mine = new.graph.bindings()
    for name, b in old.graph.bindings().items():
        n = mine.get(name)
        if n is not None and n.type == b.type and n.default == b.default and b.source != b.default:
            new.bind(name, b.source)
    new.choose_person(old.inputs.chosen_person)


def load_engine(behavior: str | Path, robot: RobotModel, part_map: PartMap,
                ik_settings: IkSettings | None = None) -> MotionEngine:
    """Load and check a behaviour file for ``robot``; the engine that runs it.

    Raises:
        MotionGraphError: No such file, or the file has problems (``file:line`` each), or it
            does not fit the robot.
        OSError: The file cannot be read.
    """
    spec = load_behavior(behavior_path(behavior), part_names=part_map.parts.keys())
    return MotionEngine(spec, robot, part_map, ik_settings=ik_settings)


class BehaviorController:
    """Runs a behaviour's engine on a body (see the module docstring).

    Args:
        engine: The engine to run.
        inputs: Refills the graph's inputs each tick (None: the caller fills
            ``engine.inputs`` itself).
        settings: Settings.
        log: Where messages go (default: the ``motion_graph.control`` logger).
    """

    def __init__(self, engine: MotionEngine, inputs: InputSource | None = None,
                 settings: ControllerSettings | None = None, log: Log | None = None) -> None:
        self.settings = settings or ControllerSettings()
        self.inputs = inputs
        self.log: Log = log or logging.getLogger("motion_graph.control")
        self.robot = engine.robot
        self.part_map = engine.part_map
        self.joint_names = tuple(engine.robot.joint_names)
        self.joint_index = {n: i for i, n in enumerate(self.joint_names)}
        """Joint name -> position in the joint vectors."""
        self.measured = MeasuredPosture(engine.part_map.rest_q)
        self.last_command: FloatArray | None = None
        """The joint targets of the latest tick [rad] (a copy), None before the first."""
        self.running = False
        self.holding = False
        """Running, but without fresh measurements: no commands."""
        self.clock_jumps_back = 0
        self.on_restart: Callable[[StartPosture], None] | None = None
        """Called after every (re)start of the running engine (to republish its state)."""
        self.reseeds = 0
        """Re-seeds from the measured posture since the controller was made."""
        self.tracking_error_rad = 0.0
        """Largest |measured - commanded| joint angle of the latest tick [rad]."""
        self.tracking_joint = ""
        """The joint of :attr:`tracking_error_rad`."""
        self._threshold = self._thresholds(engine)
        self._staged: MotionEngine | None = None
        self._last_tick_s: float | None = None
        self._listeners: list[Callable[[float, str, str], None]] = []
        self._engine = engine
        self._bind(engine)

    @classmethod
    def from_files(cls, behavior: str | Path, urdf: str | Path | None = None,
                   part_map: str | Path | None = None, *, inputs: InputSource | None = None,
                   settings: ControllerSettings | None = None,
                   log: Log | None = None) -> BehaviorController:
        """Load robot, part map (defaults: the package's character) and behaviour.

        Args:
            behavior: Behaviour file, or the name of a shipped one.
            urdf: Robot description.
            part_map: Part map binding the behaviour's body parts to the robot.
            inputs: As for the constructor.
            settings: As for the constructor.
            log: As for the constructor.

        Raises:
            MotionGraphError: A file has problems (``file:line``) or they do not fit.
            OSError: A file cannot be read.
        """
        robot, pm = load_robot(urdf or character_urdf(), part_map or character_part_map())
        return cls(load_engine(behavior, robot, pm), inputs, settings, log)

    # ------------------------------------------------------------------ state
    @property
    def engine(self) -> MotionEngine:
        """The running engine (replaced by :meth:`swap`)."""
        return self._engine

    @property
    def last_tick_s(self) -> float | None:
        """The time of the latest tick [s], None before the first since a (re)start."""
        return self._last_tick_s

    def add_transition_listener(self, fn: Callable[[float, str, str], None]) -> None:
        """Call ``fn(t_s, from_state, to_state)`` on every state change, across swaps."""
        self._listeners.append(fn)
        self._engine.add_transition_listener(fn)

    def measure(self, q: FloatArray, at_s: float) -> None:
        """The body's measured joint positions ``q`` [rad] arrived at ``at_s`` [s] (monotonic)."""
        self.measured.update(q, at_s)

    # ------------------------------------------------------------------ start and stop
    def start_posture(self, mono_s: float) -> StartPosture:
        """The posture a (re)start at ``mono_s`` [s] would take."""
        return choose_start_posture(self.measured, self.last_command, mono_s,
                                    self.settings.fresh_s)

    def start(self, t_s: float, mono_s: float) -> StartPosture | None:
        """Start (again) at engine time ``t_s`` [s] from the start posture; then run.

        Args:
            t_s: Engine time of the start [s].
            mono_s: When the start was asked for, on the measurements' clock [s]: a
                measurement from up to ``fresh_s`` before it is fresh.

        Returns:
            The posture it started from; None when ``require_measured`` refused (no fresh
            measurement): nothing changed.
        """
        posture = self.start_posture(mono_s)
        if self.settings.require_measured and posture.source != "measured":
            return None
        self._restart(posture, t_s)
        self.running = True
        return posture

    def stop(self) -> None:
        """Stop running (ticks return nothing); the body holds the last command."""
        self.running = False

    def _restart(self, posture: StartPosture, t_s: float) -> None:
        self._engine.reset(posture.q, t_s=t_s)
        self.holding = False
        self._last_tick_s = None
        if self.on_restart is not None:
            self.on_restart(posture)

    # ------------------------------------------------------------------ the tick
    def tick(self, t_s: float, mono_s: float) -> tuple[FloatArray, FloatArray] | None:
        """One control tick at engine time ``t_s`` [s], measurements' clock at ``mono_s`` [s].

        Returns:
            Joint position [rad] and velocity [rad/s] targets (the engine's arrays), or None:
            not running, holding, or the clock did not move (simulated time paused).
        """
        if not self.running or self._hold(t_s, mono_s):
            return None
        engine = self._engine
        if t_s < engine.t_s:
            self._restart_after_clock_jump(t_s, mono_s)
        last = self._last_tick_s
        period = self.settings.period_s
        dt = period if last is None else t_s - last
        if last is not None and dt <= 0.0:
            return None
        dt = min(dt, 10.0 * period)
        self._last_tick_s = t_s
        if self.inputs is not None:
            self.inputs.fill(engine.inputs, t_s)
        self._follow_the_body(t_s, mono_s)
        q, dq = engine.tick(t_s, dt)
        self.last_command = np.array(q)
        return q, dq

    def _thresholds(self, engine: MotionEngine) -> FloatArray:
        names = engine.robot.joint_names
        th = np.full(len(names), self.settings.reseed_rad if self.settings.reseed_rad > 0.0
                     else np.inf)
        for name, value in self.settings.reseed_joint_rad:
            if name not in names:
                raise MotionGraphError(f"reseed_joint_rad names {name!r}, which is not a joint; "
                                       f"joints: {', '.join(names)}")
            th[names.index(name)] = value if value > 0.0 else np.inf
        return th

    def _follow_the_body(self, t_s: float, mono_s: float) -> None:
        """Compare the fresh measurement with the last command; re-seed when it is off."""
        last = self.last_command
        m = self.measured
        if last is None or not m.fresh(mono_s, 10.0 * self.settings.period_s):
            return
        err = self._engine.robot.joint_distances(last, m.q)
        k = int(np.argmax(err))
        self.tracking_error_rad = float(err[k])
        self.tracking_joint = self.joint_names[k]
        if np.any(err > self._threshold):
            self._engine.reseed(m.q, t_s)
            self.reseeds += 1

    def _hold(self, t_s: float, mono_s: float) -> bool:
        """Whether this tick holds for want of measurements (see the module docstring)."""
        timeout = self.settings.hold_after_s
        if timeout <= 0.0:
            return False
        name = self.settings.measurement
        age = self.measured.age_s(mono_s)
        if age > timeout:
            if not self.holding:
                self.holding = True
                self.log.warning(f"no {name} for {age:.2f} s: holding (no commands) until "
                                 "they come back")
            return True
        if self.holding:
            self._restart(self.start_posture(mono_s), t_s)
            self.log.warning(f"{name} are back: restarting the behaviour from the measured "
                             f"posture, state {self._engine.state!r}")
        return False

    def _restart_after_clock_jump(self, t_s: float, mono_s: float) -> None:
        back = self._engine.t_s - t_s
        self.clock_jumps_back += 1
        if self.inputs is not None:
            self.inputs.restart()
        posture = self.start_posture(mono_s)
        self._restart(posture, t_s)
        self.log.warning(
            f"clock jumped back {back:.3f} s: restarting the behaviour from the "
            f"{posture.describe(self.settings.measurement)} and clearing the dynamic inputs, "
            f"state {self._engine.state!r}")

    # ------------------------------------------------------------------ bindings
    def bind(self, node: str, source: object) -> None:
        """Re-bind input node ``node`` of the running engine to ``source``.

        The input source reads the new frames from the next tick (see
        :meth:`~motion_graph.engine.MotionEngine.bind`).

        Raises:
            BindingError: Unknown or unbindable node, or a malformed source; nothing changed.
        """
        self._engine.bind(node, source)
        self._bind(self._engine)

    def choose_person(self, person_id: str | None) -> None:
        """The person an agent chose (``person`` nodes bound to ``chosen``); None: nobody.

        Raises:
            BindingError: Not a valid person id.
        """
        self._engine.choose_person(person_id)

    # ------------------------------------------------------------------ reload
    def prepare(self, behavior: str | Path) -> MotionEngine:
        """Load and check ``behavior`` for the loaded robot: the engine :meth:`swap` takes.

        The running engine is not touched (a caller may run this outside its lock).

        Raises:
            MotionGraphError: No such file, or the file has problems.
            OSError: The file cannot be read.
        """
        if jit.ENABLED and not kernel.is_warm():
            self.log.info(
                "loading the compiled IK step (< 1 s from its cache; the first start after "
                "an install or an update compiles it, about 20 s on 2 cores)")
        return load_engine(behavior, self.robot, self.part_map)

    def swap(self, engine: MotionEngine, t_s: float, mono_s: float) -> None:
        """Run ``engine`` instead of the current one.

        A parameter the new behaviour still has, with the same default, keeps its live value
        when that is in the new range. While running, the new machine starts from the start
        posture at ``t_s`` [s].
        """
        old = self._engine
        for name, spec in engine.behavior.parameters.items():
            before = old.behavior.parameters.get(name)
            live = old.params.get(name)
            if (before is not None and live is not None and before.default == spec.default
                    and spec.minimum <= live <= spec.maximum):
                engine.params[name] = live
        carry_bindings(old, engine)
        self._engine = engine
        self._bind(engine)
        for fn in self._listeners:
            engine.add_transition_listener(fn)
        if self.running:
            self._restart(self.start_posture(mono_s), t_s)
        self.log.info(f"reloaded: behaviour {engine.behavior.name!r} ({engine.behavior.source})")

    def stage(self, behavior: str | Path) -> None:
        """:meth:`prepare` ``behavior`` and keep its engine for :meth:`commit`.

        Whatever was staged before is dropped first, so a staged engine always belongs to
        the latest call: a caller that stages in its validation step and commits in its
        apply step of the same change commits the engine it checked.

        Raises:
            MotionGraphError: As :meth:`prepare` (then nothing is staged).
            OSError: As :meth:`prepare`.
        """
        self._staged = None
        self._staged = self.prepare(behavior)

    def commit(self, t_s: float, mono_s: float) -> bool:
        """:meth:`swap` in the engine :meth:`stage` prepared; whether there was one."""
        staged, self._staged = self._staged, None
        if staged is None:
            return False
        self.swap(staged, t_s, mono_s)
        return True

    def _bind(self, engine: MotionEngine) -> None:
        self._threshold = self._thresholds(engine)
        if self.inputs is not None:
            self.inputs.bind(engine)


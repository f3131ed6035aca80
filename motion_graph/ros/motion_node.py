"""``motion_node``: the lifecycle node ``motion_graph`` that runs a behaviour on a robot.

ROS glue around a :class:`~motion_graph.control.BehaviorController`, which holds everything
that is not middleware: the start posture, holding while ``/joint_states`` are silent,
restarting after a clock jump, hot reload, and the graph inputs from a frame buffer (see
:mod:`motion_graph.control.controller`). The node feeds ``/tf``, ``/tf_static``,
``/joint_states`` and events into it (:mod:`~motion_graph.ros.motion_inputs`), ticks it on a
control thread and publishes what it returns (:mod:`~motion_graph.ros.motion_outputs`,
:mod:`~motion_graph.ros.motion_diagnostics`). Topics and parameters: docs/nodes.md and
:data:`~motion_graph.ros.motion_params.PARAMETERS`.

Lifecycle: ``configure`` loads the robot, part map and behaviour (a problem is logged with
its ``file:line`` and the transition FAILS; a later configure can succeed), declares the
behaviour's parameters as ``params.<name>`` (:mod:`~motion_graph.ros.behavior_params`) and
creates the publishers and subscriptions. ``activate`` waits up to
``measured_posture_timeout_s`` for ``/joint_states`` and starts the controller; with
``require_measured_posture`` (default) it FAILS, logging why, when none came.
``deactivate`` stops ticking (the robot holds the last command); ``cleanup``/``shutdown``
destroy everything and undeclare ``params.*``.

Threads: the ticks run on a control thread (``SCHED_FIFO`` at ``realtime_priority``); the
executor serves parameters, services, events and lifecycle transitions, under one lock with
the tick. Target frames, markers and diagnostics are built in stages between ticks
(:class:`~motion_graph.control.jobs.StagedJobs`). Hot reload: :mod:`~motion_graph.ros.hot_reload`.
"""

from __future__ import annotations

import contextlib
import sys
import threading
import time
from collections.abc import Iterator, Sequence
from dataclasses import replace
from functools import partial
from pathlib import Path
from typing import Any

import rclpy
import rclpy.exceptions
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import ROSClock
from rclpy.lifecycle import LifecycleState, TransitionCallbackReturn
from rclpy.parameter import Parameter
from rclpy.timer import Timer

from motion_graph import jit
from motion_graph.control import BehaviorController, FrameInputs
from motion_graph.control.humans import TrackedHumans
from motion_graph.control.jobs import StagedJobs
from motion_graph.control.loop import ControlLoop, start_control_loop, stop_control_loop
from motion_graph.control.posture import StartPosture
from motion_graph.control.tick_stats import TickStats
from motion_graph.errors import MotionGraphError
from motion_graph.resources import character_urdf
from motion_graph.ros.agent_outputs import AgentOutputs
from motion_graph.ros.behavior_params import BehaviorParams, apply_bindings, set_behavior_params
from motion_graph.ros.entry import run_node
from motion_graph.ros.hot_reload import HotReload
from motion_graph.ros.hri_input import HriInput
from motion_graph.ros.lifecycle_base import ReleasingLifecycleNode
from motion_graph.ros.motion_diagnostics import (
    motion_diagnostics,
    scheduling_text,
    status_values,
    tf_values,
)
from motion_graph.ros.motion_inputs import MotionInputs
from motion_graph.ros.motion_outputs import MotionOutputs
from motion_graph.ros.motion_params import (
    AUX_MAX_DELAY_S,
    BIND_PREFIX,
    BINDINGS_PERIOD_S,
    COMMAND_TOPICS,
    DIAGNOSTICS_PERIOD_S,
    JOINT_STATES_TOPIC,
    MARKER_RATE_HZ,
    NODE_NAME,
    PARAM_PREFIX,
    PARAMETERS,
    TARGET_TF_RATE_HZ,
    controller_settings,
    glitch_settings,
    loop_scheduling,
)
from motion_graph.ros.params import declare, get_bool, get_float, get_str
from motion_graph.tf import FrameBuffer


class MotionNode(ReleasingLifecycleNode):
    """The motion lifecycle node (see the module docstring).

    Args:
        node_name: Node name.
        **kwargs: Passed to :class:`rclpy.lifecycle.LifecycleNode`.
    """

    def __init__(self, node_name: str = NODE_NAME, **kwargs: Any) -> None:
        # Undeclared names reach the set callbacks, which refuse them naming the valid ones
        # (BehaviorParams): "bind.nope" is answered with the bindable nodes.
        kwargs.setdefault("allow_undeclared_parameters", True)
        super().__init__(node_name, **kwargs)
        declare(self, PARAMETERS)
        self.add_on_set_parameters_callback(self._check_params)
        self.add_post_set_parameters_callback(self._after_set)
        # The control thread and the executor's callbacks (parameters, events, reload,
        # lifecycle) both touch the controller: one lock, held for a whole tick.
        self._lock = threading.RLock()
        # Created in on_configure / on_activate, destroyed in on_cleanup.
        self._control: BehaviorController | None = None
        self._inputs: FrameInputs | None = None
        self._out: MotionOutputs | None = None
        self._io: MotionInputs | None = None
        self._agent: AgentOutputs | None = None
        self._hri: HriInput | None = None
        self._diag_timer: Timer | None = None
        self._loop: ControlLoop | None = None
        self._params = BehaviorParams(self)
        self._urdf_xml = ""
        self._publish_targets = True
        self._no_posture = False  # the last activate failed for want of /joint_states
        self._scheduling = ""  # how the control thread runs, in words
        self._stats = TickStats()
        self._jobs = StagedJobs(AUX_MAX_DELAY_S, self._time_left_s)
        for kind, rate_hz in (("targets", TARGET_TF_RATE_HZ), ("markers", MARKER_RATE_HZ)):
            self._jobs.add(kind, 1.0 / rate_hz, partial(self._output_job, kind), catch_up_s=0.1)
        self._jobs.add("diagnostics", DIAGNOSTICS_PERIOD_S, self._diagnostics_job,
                       catch_up_s=DIAGNOSTICS_PERIOD_S)
        self._jobs.add("bindings", BINDINGS_PERIOD_S, self._bindings_job,
                       catch_up_s=BINDINGS_PERIOD_S)
        self._reload = HotReload(self, self._lock, self._params, self._now_s,
                                 lambda: self._loop is not None)
        self._answer_during_transitions()
        if get_bool(self, "autostart"):
            self._schedule_autostart()

    # ------------------------------------------------------------------ parameters
    def _check_params(self, params: Sequence[Parameter[Any]]) -> SetParametersResult:
        """Validate a set: stage a new ``behavior``; ``params.*`` through the engine."""
        for p in params:
            if p.name == "behavior" and (refused := self._reload.check(str(p.value))) is not None:
                return refused
        with self._lock:
            control = self._control
            return set_behavior_params(control.engine if control else None, params)

    def _after_set(self, params: Sequence[Parameter[Any]]) -> None:
        control, inputs = self._control, self._inputs
        for p in params:
            if p.name == "behavior":
                self._reload.apply()
            elif p.name.startswith(PARAM_PREFIX):
                self.get_logger().info(f"{p.name} = {p.value}")
            elif p.name.startswith(BIND_PREFIX) or p.name == "chosen_person":
                self._agent_change(p)
            elif p.name == "publish_tf_targets":
                self._publish_targets = bool(p.value)
            elif control is None or inputs is None:
                continue  # the rest is read at configure
            elif p.name == "world_frame":
                inputs.world_frame = str(p.value)
                if self._out is not None:
                    self._out.world_frame = str(p.value)
            elif p.name == "person_timeout_s":
                inputs.person_timeout_s = float(p.value)
            elif p.name in ("person_max_speed_mps", "person_glitch_reset_s"):
                if inputs.glitches is not None:
                    inputs.glitches.settings = glitch_settings(self)
            elif p.name in ("joint_states_timeout_s", "require_measured_posture"):
                control.settings = replace(control.settings,
                                           hold_after_s=controller_settings(self).hold_after_s)

    def _agent_change(self, p: Parameter[Any]) -> None:
        """A ``bind.*`` or ``chosen_person`` set (checked already): apply it, tell the agent."""
        with self._lock:
            control = self._control
            if control is None:
                return
            if p.name == "chosen_person":
                control.choose_person(str(p.value) or None)
                changes = [f"chosen_person = {p.value!r}"]
            else:
                changes = apply_bindings(control, [p])
            if self._agent is not None:
                self._agent.publish_bindings(control.engine)
        for line in changes:
            self.get_logger().info(line)

    # ------------------------------------------------------------------ lifecycle
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Load robot, part map and behaviour; create publishers and subscriptions."""
        started = time.monotonic()
        if (failed := self._configure_step(self._load, (MotionGraphError, OSError))) is not None:
            return failed
        control = self._control
        assert control is not None and self._inputs is not None
        try:
            self._params.declare(control.engine)
        except (rclpy.exceptions.InvalidParameterValueException,
                rclpy.exceptions.ParameterException) as exc:
            self.get_logger().error(f"configure failed: behaviour parameter rejected: {exc}")
            self._release()
            return TransitionCallbackReturn.FAILURE
        self._create_handles(control)
        fmt = get_str(self, "command_topic_format")
        self.get_logger().info(
            f"configured in {time.monotonic() - started:.2f} s: behaviour "
            f"{control.engine.behavior.name!r} ({control.engine.behavior.source}), "
            f"{len(control.joint_names)} joints, frames {list(self._inputs.frame_names)}, "
            f"commands as {fmt} on {self.resolve_topic_name(COMMAND_TOPICS[fmt])} "
            f"(compiled IK: {jit.MODE})")
        return TransitionCallbackReturn.SUCCESS

    def _load(self) -> None:
        """Read the files and build the controller (off the executor: seconds on a busy host)."""
        urdf = Path(get_str(self, "urdf") or character_urdf())
        behavior, part_map = get_str(self, "behavior"), get_str(self, "part_map") or None
        inputs = FrameInputs(FrameBuffer(cache_time_s=10.0), get_str(self, "world_frame"),
                             get_float(self, "person_timeout_s"))
        inputs.humans = TrackedHumans()
        if inputs.glitches is not None:
            inputs.glitches.settings = glitch_settings(self)
        settings, log = controller_settings(self), self.get_logger()

        def load() -> tuple[str, BehaviorController]:
            return urdf.read_text(encoding="utf-8"), BehaviorController.from_files(
                behavior, urdf, part_map, inputs=inputs, settings=settings, log=log)

        self._urdf_xml, control = self._off_executor(load, "configure")
        self._inputs = inputs
        control.add_transition_listener(self._on_transition)
        control.on_restart = self._on_restart
        control.choose_person(get_str(self, "chosen_person") or None)
        self._control = self._reload.control = control
        self._publish_targets = get_bool(self, "publish_tf_targets")

    def _create_handles(self, control: BehaviorController) -> None:
        assert self._inputs is not None
        self._io = MotionInputs(self, self._inputs, control, self._on_event)
        self._out = MotionOutputs(self, get_str(self, "command_topic_format"),
                                  control.joint_names, get_str(self, "world_frame"),
                                  get_bool(self, "publish_robot_description"))
        self._diag_timer = self.create_timer(DIAGNOSTICS_PERIOD_S, self._diagnostics_timer)
        self._out.publish_description(self._urdf_xml)
        self._agent = AgentOutputs(self)
        self._agent.publish_bindings(control.engine)
        assert self._inputs.humans is not None
        self._hri = HriInput(self, self._inputs.humans, self._lock)

    def _activation_retry(self) -> str | None:
        """Autostart retries activation while no posture was measured (see the base)."""
        return "no /joint_states" if self._no_posture and self._control is not None else None

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Start the controller from the current posture and start the control thread."""
        control = self._control
        if control is None:
            self.get_logger().error("activate failed: not configured")
            return TransitionCallbackReturn.FAILURE
        control.settings = settings = controller_settings(self)
        self._no_posture = False
        start = time.monotonic()
        if self._io is not None:
            self._io.wait_for_posture(start, settings.fresh_s)
        with self._lock:
            posture = control.start(self._now_s(), start)
        if posture is None:
            self._no_posture = True
            self.get_logger().error(
                "activate failed: no /joint_states with this robot's joints within "
                f"measured_posture_timeout_s = {settings.fresh_s:g} s, and "
                "require_measured_posture is true (starting from a guessed posture could make "
                "the body jump); start the driver first, or set require_measured_posture "
                "false for a body without /joint_states")
            return TransitionCallbackReturn.FAILURE
        if self._out is not None:
            self._out.period_s = settings.period_s
        self._start_loop(settings.period_s)
        self.get_logger().info(
            f"active: {1.0 / settings.period_s:g} Hz ({self._scheduling}), starting from the "
            f"{posture.describe(self.resolve_topic_name(JOINT_STATES_TOPIC))}, "
            f"state {control.engine.state!r}")
        return super().on_activate(state)

    def _start_loop(self, period_s: float) -> None:
        """Start the control thread (see :mod:`motion_graph.control.loop`)."""
        self._jobs.clear()  # unfinished outputs of an earlier activation
        self._jobs.reserve_s = 0.5 * period_s  # optional stages only in the lighter ticks
        self._jobs.schedule_from(time.monotonic() + DIAGNOSTICS_PERIOD_S, "diagnostics")
        self._loop, middleware_threads, warnings = start_control_loop(
            period_s, self._tick, loop_scheduling(self), on_error=self._on_loop_error,
            name=f"{self.get_name()}_control")
        self._scheduling = scheduling_text(self._loop, middleware_threads)
        for text in warnings:
            self.get_logger().warning(text)
        # While active the control thread publishes the diagnostics: the timer would wake the
        # executor thread (~1 ms of Python holding the GIL, at normal priority: if it is
        # preempted meanwhile, the control thread waits for the GIL).
        if self._diag_timer is not None:
            self._diag_timer.cancel()

    def _on_loop_error(self, exc: BaseException) -> None:
        if self.context.ok():  # else shutting down: the handles are going away
            self._report("control tick", exc)

    def _report(self, what: str, exc: BaseException) -> None:
        """Count and log an unexpected error (a bug or bad data); the node stays alive."""
        self._stats.errors_total += 1
        with contextlib.suppress(Exception):  # logging itself may fail during shutdown
            self.get_logger().error(f"{what} failed: {type(exc).__name__}: {exc}",
                                    throttle_duration_sec=2.0)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Stop ticking; the robot holds the last command."""
        self._stop_loop()
        self.get_logger().info("inactive: holding the last command")
        return super().on_deactivate(state)

    def _stop_loop(self) -> None:
        """Stop the control thread (after its current tick); the diagnostics timer resumes."""
        loop, self._loop, self._scheduling = self._loop, None, ""
        if loop is not None:
            stop_control_loop(loop)
        if self._control is not None:
            self._control.stop()
        if self._diag_timer is not None and self._diag_timer.is_canceled():
            self._diag_timer.reset()

    def _release(self) -> None:
        self._stop_loop()
        if self._diag_timer is not None:
            self.destroy_timer(self._diag_timer)
        for handles in (self._out, self._io, self._agent, self._hri):
            if handles is not None:
                handles.destroy()
        self._diag_timer = self._out = self._io = self._agent = self._hri = None
        self._params.undeclare()
        self._control = self._inputs = self._reload.control = None

    # ------------------------------------------------------------------ inputs
    def _on_event(self, name: str) -> None:
        with self._lock:
            if self._control is not None:
                self._control.engine.post_event(name)
        self.get_logger().info(f"event {name!r}")

    def _drain(self) -> None:
        """Store every TF and joint state message waiting on the input node (never raises)."""
        if self._io is None:
            return
        try:
            self._io.drain()
        except Exception as exc:
            self._report("TF drain", exc)

    def _now_s(self) -> float:
        """The node's ROS time [s].

        Simulated (``/clock``) with ``use_sim_time``, else the wall clock: what
        ``Clock.now()`` reads then, without making a ``Time`` object.
        """
        clock = self.get_clock()
        if isinstance(clock, ROSClock) and not clock.ros_time_is_active:
            return time.time_ns() * 1e-9
        return float(clock.now().nanoseconds) * 1e-9

    def _time_left_s(self) -> float | None:
        loop = self._loop
        return None if loop is None else loop.next_deadline_s - time.monotonic()

    # ------------------------------------------------------------------ the tick
    def _tick(self, missed: int = 0) -> None:
        """One control tick, on the control thread (``missed``: deadlines missed before it).

        While active the diagnostics are published from here too: done by the executor
        thread (normal priority) they would hold the lock and the GIL that the tick needs,
        and a busy machine can preempt that thread for tens of ms while it holds them.
        """
        loop = self._loop
        if loop is not None:
            self._stats.add_lateness(loop.lateness_s * 1e6)
        with self._lock:
            self._tick_locked(missed)
            self._jobs.run("diagnostics", time.monotonic())

    def _tick_locked(self, missed: int) -> None:
        control, out, inputs = self._control, self._out, self._inputs
        if control is None or out is None or inputs is None:
            return
        t0 = time.perf_counter()
        self._drain()
        now = self._now_s()
        try:
            command = control.tick(now, time.monotonic())
        except Exception as exc:
            self._report("tick", exc)
            return
        if command is None:  # holding, or the clock did not move
            return
        out.publish_command(command[0], command[1], now)
        out.publish_state(control.engine.state)
        if inputs.newest_person_s is not None:
            self._stats.add_person_age((now - inputs.newest_person_s) * 1e3)
        # Target frames and markers cost up to a few ms of message building: they run in
        # stages of a fraction of a ms, one per tick, when the time left before the next
        # deadline allows (forced once a stage waited AUX_MAX_DELAY_S).
        self._jobs.run("targets", now, enabled=self._publish_targets)
        self._jobs.run("markers", now)
        self._jobs.run("bindings", now)
        self._stats.add((time.perf_counter() - t0) * 1e6, missed)

    def _on_transition(self, t_s: float, before: str, after: str) -> None:
        self.get_logger().info(f"state {before} -> {after}")
        control, agent = self._control, self._agent
        if control is not None and agent is not None:
            agent.publish_emitted(control.engine, after)

    def _on_restart(self, posture: StartPosture) -> None:
        """The controller (re)started its engine: the state and the schedule start again."""
        control, out = self._control, self._out
        if control is not None and out is not None:
            self._jobs.schedule_from(control.engine.t_s, "targets", "markers", "bindings")
            out.publish_state(control.engine.state, force=True)

    # ------------------------------------------------------------------ outputs
    def _output_job(self, kind: str) -> Iterator[None]:
        """The ``targets`` or ``markers`` job of the outputs, stamped with the last tick."""
        control, out = self._control, self._out
        if control is not None and out is not None:
            job = out.targets_job if kind == "targets" else out.markers_job
            yield from job(control.engine, control.last_tick_s)

    def _bindings_job(self) -> Iterator[None]:
        """Republish ``~/bindings`` when it changed (the tick holds the lock)."""
        control, agent = self._control, self._agent
        if control is not None and agent is not None:
            agent.publish_bindings(control.engine)
        yield

    def _diagnostics_timer(self) -> None:
        """Diagnostics while no control thread runs (it publishes them while active)."""
        if self._loop is None:
            for _ in self._diagnostics_job():
                pass

    def _diagnostics_job(self) -> Iterator[None]:
        """Publish ``/diagnostics``: take the values, then build and send the message."""
        if self._out is None:
            return
        with self._lock:
            if self._loop is None:  # inactive: keep the buffer current (no tick drains it)
                self._drain()
            values = self._stats.take()
            if self._inputs is not None and self._io is not None:
                values.update(tf_values(self._inputs, self._io.tf, self._now_s()))
        yield
        control, out = self._control, self._out
        if out is None:
            return
        lifecycle = str(self._state_machine.current_state[1])
        values.update(status_values(lifecycle, control, self._io, self._scheduling))
        out.diagnostics.publish(motion_diagnostics(
            self.get_fully_qualified_name().lstrip("/"),  # c1/motion_graph in namespace c1
            lifecycle, control, values, self._stats.errors_total,
            self.get_clock().now().to_msg()))


def main(args: Sequence[str] | None = None) -> int:
    """Entry point of the ``motion_node`` executable."""
    # Threads: one for a transition, the others answer the lifecycle services meanwhile.
    return run_node("motion_node", MotionNode, args, release=lambda n: n._release(),
                    threads=4)


if __name__ == "__main__":
    sys.exit(main())

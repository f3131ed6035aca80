"""The motion node's ``/diagnostics``: what its controller, TF input and ticks did.

One :class:`~diagnostic_msgs.msg.DiagnosticStatus` ``<node>: motion engine`` a second: the
lifecycle state, the behaviour and its state, the tick statistics of the window
(:class:`~motion_graph.control.tick_stats.TickStats`), the scheduling, holding, rejected
messages and the TF faults (loops, two parents, old stamps, resets), person frames rejected
as glitches (faster than ``person_max_speed_mps``), the ROS4HRI tracked bodies and persons,
clock jumps back.
Level WARN while holding, after missed deadlines or with TF tree faults; ERROR after a tick
error.
"""

from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

from motion_graph import jit
from motion_graph.control.controller import BehaviorController
from motion_graph.control.frame_inputs import FrameInputs
from motion_graph.control.loop import ControlLoop
from motion_graph.ros.conversions import diagnostic_status
from motion_graph.ros.motion_inputs import MotionInputs
from motion_graph.ros.tf_io import TfListener

Values = dict[str, object]


def tf_values(inputs: FrameInputs, listener: TfListener, now_s: float) -> Values:
    """What the TF input did: totals, and the frames of a broken tree now."""
    buf = inputs.buffer
    c = buf.counters()
    loops = set(buf.frames_in_loops()) | inputs.take_loop_frames()
    conflicts = inputs.conflicts or buf.parent_conflicts(now_s)
    return {
        "tf messages": listener.counters.messages,
        "tf transforms stored": listener.counters.stored,
        "tf superseded in a drain": listener.counters.superseded,
        "tf skipped (frames not read)": listener.counters.skipped,
        "tf ignored repeated stamps": c.ignored_repeated,
        # older than one received before for the same pair (the buffer inserts those
        # a drain hands it in stamp order, as tf2; the others were superseded)
        "tf older stamps": listener.counters.older,
        "tf history resets (jump back)": c.history_resets,
        "tf reparented": c.reparented,
        "tf loops formed": c.loops_formed,
        "tf frames in loops": ", ".join(sorted(loops)),
        "tf frames with two parents": ", ".join(
            f"{child} ({' | '.join(parents)})" for child, parents in sorted(conflicts.items())),
        "person frames dropped: loop": inputs.person_frames_in_loops,
        "person frames dropped: two parents": inputs.person_frames_two_parents,
        **glitch_values(inputs),
        **humans_values(inputs),
    }


def glitch_values(inputs: FrameInputs) -> Values:
    """Person frames rejected for moving faster than a person can."""
    g = inputs.glitches
    if g is None:
        return {}
    return {
        f"person frames rejected: faster than {g.settings.max_speed_mps:g} m/s": g.rejected,
        "person glitch, latest": g.last_glitch or "none",
    }


def humans_values(inputs: FrameInputs) -> Values:
    """What a ROS4HRI tracker said: tracked bodies and persons ("not received" before)."""
    h = inputs.humans
    if h is None:
        return {}
    return {
        "tracked bodies (/humans/bodies/tracked)":
            "not received" if h.bodies is None else ", ".join(sorted(h.bodies)) or "none",
        "tracked persons (/humans/persons/tracked)":
            "not received" if h.persons is None
            else ", ".join(f"{p} (body {b or '-'})" for p, b in sorted(h.persons.items()))
            or "none",
    }


def configured_text(took_s: float, control: BehaviorController, inputs: FrameInputs,
                    commands: str) -> str:
    """The log line of a configure that succeeded (``commands``: format and topic)."""
    behavior = control.engine.behavior
    return (f"configured in {took_s:.2f} s: behaviour {behavior.name!r} ({behavior.source}), "
            f"{len(control.joint_names)} joints, frames {list(inputs.frame_names)}, "
            f"commands as {commands} (compiled IK: {jit.MODE})")


def scheduling_text(loop: ControlLoop | None, middleware_threads: int) -> str:
    """How the control thread is scheduled, in words ("" when it is not running)."""
    if loop is None:
        return ""
    if loop.realtime:
        return f"SCHED_FIFO {loop.priority}, middleware threads: {middleware_threads}"
    if loop.priority_error:
        return f"normal (SCHED_FIFO {loop.priority} refused)"
    return "normal"


def status_values(lifecycle: str, controller: BehaviorController | None,
                  inputs: MotionInputs | None, scheduling: str) -> Values:
    """What the node and its controller are doing, as diagnostic values."""
    engine = controller.engine if controller is not None else None
    listener = inputs.tf.counters if inputs is not None else None
    period_s = controller.settings.period_s if controller is not None else 0.005
    return {
        "lifecycle": lifecycle,
        "behaviour": engine.behavior.name if engine is not None else "",
        # a configured node that never became active has no state yet
        "state": engine.state if engine is not None and engine.machine.started else "",
        "control rate [Hz]": f"{1.0 / period_s:g}",
        "scheduling": scheduling,
        "clock jumps back": controller.clock_jumps_back if controller is not None else 0,
        "tf rejected": inputs.tf_rejected if inputs is not None else 0,
        "tf invalid": listener.invalid if listener is not None else 0,
        "tf refused": listener.refused if listener is not None else 0,
        "joint_states received": controller.measured.known if controller is not None else False,
        "holding (no /joint_states)": controller.holding if controller is not None else False,
        "joint_states rejected": inputs.joint_states_rejected if inputs is not None else 0,
        "tracking error [rad]": (f"{controller.tracking_error_rad:.4f}"
                                 if controller is not None else "0"),
        "tracking error joint": controller.tracking_joint if controller is not None else "",
        "re-seeds from the measured posture": controller.reseeds if controller is not None
        else 0,
    }


def motion_diagnostics(
    name: str,
    lifecycle: str,
    controller: BehaviorController | None,
    inputs: MotionInputs | None,
    scheduling: str,
    values: Values,
    errors_total: int,
    stamp: object,
) -> DiagnosticArray:
    """The ``/diagnostics`` message, with its level and message from ``values``.

    Args:
        name: The node's name.
        lifecycle: Its lifecycle state's label.
        controller: Its controller (None while unconfigured).
        inputs: Its input handles (None while unconfigured).
        scheduling: How its control thread runs (:func:`scheduling_text`).
        values: The tick statistics and TF values; :func:`status_values` are added.
        errors_total: Tick errors since start.
        stamp: The header stamp.
    """
    values.update(status_values(lifecycle, controller, inputs, scheduling))
    level, message = DiagnosticStatus.OK, lifecycle
    if controller is not None and lifecycle == "active":
        message = f"active, state {controller.engine.state}"
        if controller.holding:
            level = DiagnosticStatus.WARN
            message += ", holding: no /joint_states"
        missed = values.get("missed deadlines in window", 0)
        if isinstance(missed, int) and missed > 0:
            level = DiagnosticStatus.WARN
            message += f", {missed} missed deadlines"
        if values.get("tf frames in loops") or values.get("tf frames with two parents"):
            level = DiagnosticStatus.WARN
            message += ", TF tree faults"
    if errors_total:
        level = DiagnosticStatus.ERROR
        message += f", {errors_total} tick errors"
    arr = DiagnosticArray()
    arr.header.stamp = stamp
    arr.status = [diagnostic_status(f"{name}: motion engine", _level(level), message, values)]
    return arr


def _level(level: object) -> int:
    """A ``DiagnosticStatus`` level (bytes in some distributions) as an int."""
    return level[0] if isinstance(level, bytes) else int(level)  # type: ignore[call-overload]

"""What a parameter set changes in a configured motion node, while it runs.

The node's set callbacks validate first (:mod:`~motion_graph.ros.behavior_params`,
:mod:`~motion_graph.ros.hot_reload`); these apply a set that passed. ``behavior`` and
``params.*`` are handled by the node (hot reload, the behaviour's own parameters); the rest of
the node's parameters are read at configure (docs/nodes.md).
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

from rclpy.node import Node
from rclpy.parameter import Parameter

from motion_graph.control import BehaviorController, FrameInputs
from motion_graph.ros.agent_outputs import AgentOutputs
from motion_graph.ros.behavior_params import apply_bindings
from motion_graph.ros.motion_outputs import MotionOutputs
from motion_graph.ros.motion_params import BIND_PREFIX, controller_settings, glitch_settings

LIVE_INPUT_PARAMS = frozenset((
    "world_frame", "person_timeout_s", "person_max_speed_mps", "person_glitch_reset_s",
    "joint_states_timeout_s", "require_measured_posture",
))
"""Node parameters that take effect at once in a configured node (:func:`apply_input_change`)."""


def is_agent_param(name: str) -> bool:
    """Whether ``name`` is what an agent sets: a ``bind.<node>`` or ``chosen_person``."""
    return name.startswith(BIND_PREFIX) or name == "chosen_person"


def apply_agent_change(control: BehaviorController, agent: AgentOutputs | None,
                       p: Parameter[Any]) -> list[str]:
    """Apply a (checked) ``bind.*`` or ``chosen_person``; republish ``~/bindings``.

    The caller holds the node's lock (the control thread reads the bindings).

    Returns:
        One line per change, for the log.
    """
    if p.name == "chosen_person":
        control.choose_person(str(p.value) or None)
        changes = [f"chosen_person = {p.value!r}"]
    else:
        changes = apply_bindings(control, [p])
    if agent is not None:
        agent.publish_bindings(control.engine)
    return changes


def apply_input_change(node: Node, control: BehaviorController, inputs: FrameInputs,
                       out: MotionOutputs | None, p: Parameter[Any]) -> None:
    """Apply one of :data:`LIVE_INPUT_PARAMS` (already set on ``node``) to the running parts."""
    if p.name == "world_frame":
        inputs.world_frame = str(p.value)
        if out is not None:
            out.world_frame = str(p.value)
    elif p.name == "person_timeout_s":
        inputs.person_timeout_s = float(p.value)
    elif p.name in ("person_max_speed_mps", "person_glitch_reset_s"):
        if inputs.glitches is not None:
            inputs.glitches.settings = glitch_settings(node)
    elif p.name in ("joint_states_timeout_s", "require_measured_posture"):
        control.settings = replace(control.settings,
                                   hold_after_s=controller_settings(node).hold_after_s)

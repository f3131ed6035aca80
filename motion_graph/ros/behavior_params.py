"""A behaviour's parameters and bindings as ROS parameters of the motion node.

* ``params.<name>``: each behaviour parameter, declared with its range in the descriptor; a
  change goes through :meth:`~motion_graph.engine.MotionEngine.set_param`, which checks it,
  all of a set or none.
* ``bind.<node>``: the source of each ``frame``, ``person`` and ``object`` input node
  (:mod:`motion_graph.graph.bindings`), declared at its current source; a change is checked
  first (:meth:`~motion_graph.graph.graph.TargetGraph.check_binding`: an unknown node or a
  malformed frame is refused with the valid names) and applied after the set
  (:meth:`~motion_graph.control.BehaviorController.bind`).

Both are declared at configure and again after a reload (a binding the agent made survives
the reload when the new behaviour has the same node). A set of a parameter the node does not
have is refused with the valid names too (the node allows undeclared names only so that this
callback, not rclpy, answers them).
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator, Sequence
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

from motion_graph.control import BehaviorController
from motion_graph.engine import MotionEngine
from motion_graph.errors import MotionGraphError
from motion_graph.graph.people import RULES
from motion_graph.ros.motion_params import BIND_PREFIX, PARAM_PREFIX

_SOURCE_TEXT = {
    "frame": "a TF frame name",
    "object": "a TF frame name (binding a held object lets go of it)",
    "person": "a person id, or one of " + ", ".join(RULES),
}


class BehaviorParams:
    """The ``params.*`` and ``bind.*`` a node declared for its engine's behaviour.

    Args:
        node: The node that declares them; its other parameters must be declared already
            (a set of any parameter it has not declared is refused from here on).
    """

    def __init__(self, node: Node) -> None:
        self.node = node
        self.names: tuple[str, ...] = ()
        self._declaring = False
        node.add_on_set_parameters_callback(self._refuse_undeclared)

    @contextlib.contextmanager
    def _declaration(self) -> Iterator[None]:
        self._declaring = True
        try:
            yield
        finally:
            self._declaring = False

    def declare(self, engine: MotionEngine) -> None:
        """Declare ``params.<name>`` and ``bind.<node>`` for the engine's behaviour.

        The ones declared before (for another engine) are undeclared first. A value given at
        start-up (``-p bind.head:=2``) is checked and applied like a later set.

        Raises:
            rclpy.exceptions.ParameterException: A value was refused (from an override).
        """
        self.undeclare()
        names: list[str] = []
        with self._declaration():
            for name, spec in engine.behavior.parameters.items():
                unit = f" [{spec.unit}]" if spec.unit else ""
                desc = ParameterDescriptor(
                    description=f"behaviour parameter: {spec.description}{unit}",
                    additional_constraints=f"in [{spec.minimum:g}, {spec.maximum:g}]",
                    dynamic_typing=True,
                )
                desc.floating_point_range = [FloatingPointRange(
                    from_value=float(spec.minimum), to_value=float(spec.maximum), step=0.0)]
                names.append(PARAM_PREFIX + name)
                self.names = tuple(names)
                self.node.declare_parameter(PARAM_PREFIX + name, float(engine.params[name]), desc)
            for name, b in engine.graph.bindings().items():
                desc = ParameterDescriptor(
                    description=(f"binding of the {b.type} node {name!r} (file: {b.default!r}); "
                                 "an agent may change it at run time"),
                    additional_constraints=_SOURCE_TEXT[b.type],
                    dynamic_typing=True,  # an id like 2 arrives as an integer from YAML
                )
                names.append(BIND_PREFIX + name)
                self.names = tuple(names)
                # a binding the agent made (kept across a reload) wins over the launch file's
                self.node.declare_parameter(BIND_PREFIX + name, b.source, desc,
                                            ignore_override=b.source != b.default)

    def undeclare(self) -> None:
        """Undeclare what :meth:`declare` declared."""
        for name in self.names:
            if self.node.has_parameter(name):
                self.node.undeclare_parameter(name)
        self.names = ()

    def _refuse_undeclared(self, params: Sequence[Parameter[Any]]) -> SetParametersResult:
        """Refuse a set of a parameter the node does not have, naming the valid ones."""
        if self._declaring:
            return SetParametersResult(successful=True)
        for p in params:
            if self.node.has_parameter(p.name):
                continue
            for prefix, what in ((BIND_PREFIX, "bindable node"),
                                 (PARAM_PREFIX, "behaviour parameter")):
                if p.name.startswith(prefix):
                    valid = [n[len(prefix):] for n in self.names if n.startswith(prefix)]
                    return SetParametersResult(successful=False, reason=(
                        f"{p.name}: no {what} {p.name[len(prefix):]!r}"
                        + (" (not configured)" if not self.names else "")
                        + "; valid: " + (", ".join(repr(v) for v in valid) or "(none)")))
            return SetParametersResult(
                successful=False, reason=f"{p.name}: the node has no such parameter")
        return SetParametersResult(successful=True)


def binding_value(p: Parameter[Any]) -> object:
    """A ``bind.*`` value as the graph takes it (an integer id as text)."""
    v = p.value
    return str(v) if isinstance(v, int) and not isinstance(v, bool) else v


def set_behavior_params(engine: MotionEngine | None,
                        params: Sequence[Parameter[Any]]) -> SetParametersResult:
    """Apply the ``params.*`` among ``params`` to ``engine`` and check the ``bind.*``.

    All of a set or none: the reason says what was refused. Bindings are only checked here;
    :func:`apply_bindings` applies them after the set.
    """
    changes = [p for p in params if p.name.startswith(PARAM_PREFIX)]
    bindings = [p for p in params if p.name.startswith(BIND_PREFIX)]
    if not changes and not bindings:
        return SetParametersResult(successful=True)
    if engine is None:
        return SetParametersResult(
            successful=False, reason="behaviour parameters exist only while configured")
    for p in bindings:
        try:
            engine.graph.check_binding(p.name[len(BIND_PREFIX):], binding_value(p))
        except MotionGraphError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
    old = dict(engine.params)
    for p in changes:
        value = p.value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            engine.params.update(old)
            return SetParametersResult(
                successful=False, reason=f"{p.name} must be a number, got {value!r}")
        try:
            engine.set_param(p.name[len(PARAM_PREFIX):], float(value))
        except MotionGraphError as exc:
            engine.params.update(old)
            return SetParametersResult(successful=False, reason=str(exc))
    return SetParametersResult(successful=True)


def apply_bindings(control: BehaviorController, params: Sequence[Parameter[Any]]) -> list[str]:
    """Apply the (checked) ``bind.*`` among ``params`` that change a binding.

    Returns:
        One line per change, for the log.
    """
    out = []
    graph = control.engine.graph
    for p in params:
        if not p.name.startswith(BIND_PREFIX):
            continue
        node, value = p.name[len(BIND_PREFIX):], binding_value(p)
        if node in graph.bindable and graph.binding(node).source != value:
            control.bind(node, value)
            out.append(f"{p.name} = {value}")
    return out

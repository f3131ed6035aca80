"""The target graph runtime: build once from a :class:`GraphSpec`, evaluate every tick.

``TargetGraph(spec)`` checks the spec against the node-type registry (a second safety net
behind the file loader, for graphs built in code), creates one node object per spec with a
preallocated :class:`~motion_graph.graph.values.Value`, and sorts the nodes topologically
once. ``evaluate(inputs, t_s)`` then runs the nodes in that order, each writing its value in
place.

Example::

    graph = TargetGraph(behavior.graph, behavior.parameters)
    graph.evaluate(inputs, t_s=0.0)
    target = graph.output("hand_target")   # Target(p, R, valid, has_rotation)
"""

from __future__ import annotations

from collections.abc import Callable, Collection, Iterable, Iterator, Mapping, Sequence
from types import MappingProxyType

import numpy as np

from motion_graph.errors import MotionGraphError, NameNotFoundError
from motion_graph.graph.bindings import Binding, BindingError, source_problem
from motion_graph.graph.inputs import INPUT_NODES, ObjectNode, PersonNode
from motion_graph.graph.outputs import OUTPUT_NODES
from motion_graph.graph.people import PersonChooser
from motion_graph.graph.transforms import TRANSFORM_NODES
from motion_graph.graph.values import GraphInputs, Node, Target, Value
from motion_graph.spec.behavior import GraphSpec, NodeSpec, ParameterSpec, ParamRef
from motion_graph.spec.node_types import NODE_TYPES, NodeType, SettingSpec, port_accepts

NODE_CLASSES: dict[str, type[Node]] = {
    cls.type_name: cls for cls in (*INPUT_NODES, *TRANSFORM_NODES, *OUTPUT_NODES)
}
"""Registry type name -> implementation; covers every entry of ``NODE_TYPES``."""

_NO_PARAMETERS: Mapping[str, ParameterSpec] = MappingProxyType({})


class GraphError(MotionGraphError, ValueError):
    """A graph spec is inconsistent; the message names the node and the valid choices.

    Args:
        message: What is wrong.
        node: Name of the node concerned ("" when none).
        line: Line of that node in the behaviour file (0 when unknown).
        valid: The valid names, listed in the message when given.

    Attributes:
        node: Name of the node concerned.
        line: Its line.
        valid: The valid names (sorted).
    """

    def __init__(
        self, message: str, node: str = "", line: int = 0, valid: Iterable[str] | None = None
    ) -> None:
        self.node = node
        self.line = line
        self.valid: tuple[str, ...] = () if valid is None else tuple(sorted(set(valid)))
        where = ""
        if node:
            where = f"node {node!r}" + (f" (line {line})" if line else "") + ": "
        text = where + message
        if valid is not None:
            text += f"; valid: {_listing(self.valid)}"
        self.message = text
        super().__init__(text)


def _listing(names: Sequence[str]) -> str:
    return ", ".join(repr(n) for n in names) if names else "(none)"


def _is_number(x: object) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _check_setting(
    spec: NodeSpec,
    s: SettingSpec,
    value: object,
    parameters: Mapping[str, ParameterSpec],
) -> None:
    """Raise GraphError when ``value`` does not fit setting ``s``."""

    def fail(message: str, valid: Iterable[str] | None = None) -> GraphError:
        return GraphError(f"setting {s.name!r}: {message}", spec.name, spec.line, valid)

    if s.kind == "number":
        if isinstance(value, ParamRef):
            if not s.param_ok:
                raise fail("takes a literal number here, not {param: ...}")
            if value.name not in parameters:
                raise fail(f"unknown parameter {value.name!r}", parameters.keys())
            return
        if not _is_number(value):
            raise fail(f"expected a number, got {value!r}")
        x = float(value)  # type: ignore[arg-type]
        if s.minimum is not None and x < s.minimum:
            raise fail(f"{x} is below the minimum {s.minimum}")
        if s.maximum is not None and x > s.maximum:
            raise fail(f"{x} is above the maximum {s.maximum}")
    elif s.kind == "vector3":
        if not (
            isinstance(value, (list, tuple)) and len(value) == 3 and all(map(_is_number, value))
        ):
            raise fail(f"expected three numbers [x, y, z], got {value!r}")
    elif s.kind == "string":
        if not isinstance(value, str) or (not value and not s.may_be_empty):
            raise fail(f"expected a non-empty string, got {value!r}")
    elif s.kind == "bool":
        if not isinstance(value, bool):
            raise fail(f"expected true or false, got {value!r}")
    elif s.kind == "enum" and value not in s.choices:
        raise fail(f"{value!r} is not one of the choices", s.choices)


def _check_node(
    spec: NodeSpec,
    node_type: NodeType,
    specs: Mapping[str, NodeSpec],
    parameters: Mapping[str, ParameterSpec],
    part_names: Collection[str] | None,
) -> None:
    """Raise GraphError for the first problem of one node (settings, ports, names)."""
    for key in spec.settings:
        if node_type.setting(key) is None:
            raise GraphError(
                f"unknown setting {key!r} for type {node_type.name!r}",
                spec.name,
                spec.line,
                [s.name for s in node_type.settings],
            )
    for s in node_type.settings:
        if s.name not in spec.settings:
            if s.required:
                raise GraphError(f"missing required setting {s.name!r}", spec.name, spec.line)
            continue
        _check_setting(spec, s, spec.settings[s.name], parameters)
    problem = node_type.check_settings(spec.settings)
    if problem is not None:
        raise GraphError(problem, spec.name, spec.line)

    if node_type.name == "parameter":
        name = spec.settings["parameter"]
        if name not in parameters:
            raise GraphError(f"unknown parameter {name!r}", spec.name, spec.line, parameters)
    for s in node_type.settings:
        part = node_type.value(s.name, spec.settings)
        if s.body_part and part_names is not None and part and part not in part_names:
            raise GraphError(f"unknown body part {part!r}", spec.name, spec.line,
                             part_names)

    for port_name, source in spec.inputs.items():
        port = node_type.port(port_name)
        if port is None:
            raise GraphError(
                f"unknown input port {port_name!r} for type {node_type.name!r}",
                spec.name,
                spec.line,
                [p.name for p in node_type.inputs],
            )
        if not isinstance(source, str) or source not in specs:
            raise GraphError(
                f"input {port_name!r} refers to unknown node {source!r}",
                spec.name,
                spec.line,
                specs,
            )
        source_type = NODE_TYPES[specs[source].type]
        if not port_accepts(port.type, source_type.output):
            accepted = [t for t in ("pose", "point", "scalar") if port_accepts(port.type, t)]
            raise GraphError(
                f"input {port_name!r} takes a {port.type}, but node {source!r} "
                f"({source_type.name}) gives a {source_type.output}",
                spec.name,
                spec.line,
                accepted,
            )
    for port in node_type.inputs:
        if port.required and port.name not in spec.inputs:
            raise GraphError(
                f"required input {port.name!r} is not connected",
                spec.name,
                spec.line,
                [p.name for p in node_type.inputs if p.required],
            )


def _topological_order(specs: Mapping[str, NodeSpec], file_order: Sequence[str]) -> list[str]:
    """Order nodes so every node comes after the nodes it takes input from.

    Depth-first in file order, so unrelated nodes keep their file order.

    Raises:
        GraphError: There is a cycle; the message names its nodes.
    """
    deps = {name: list(specs[name].inputs.values()) for name in file_order}
    order: list[str] = []
    done: set[str] = set()
    for root in file_order:
        if root in done:
            continue
        path = [root]
        on_path = {root}
        stack: list[Iterator[str]] = [iter(deps[root])]
        while stack:
            nxt = next(stack[-1], None)
            if nxt is None:
                stack.pop()
                name = path.pop()
                on_path.discard(name)
                done.add(name)
                order.append(name)
            elif nxt in on_path:
                cycle = [*path[path.index(nxt) :], nxt]
                raise GraphError(
                    "the graph has a cycle: "
                    + " <- ".join(repr(n) for n in cycle)
                    + " (each takes input from the next)",
                    nxt,
                    specs[nxt].line,
                )
            elif nxt not in done:
                path.append(nxt)
                on_path.add(nxt)
                stack.append(iter(deps[nxt]))
    return order


class TargetGraph:
    """A checked, sorted target graph with preallocated values.

    Args:
        spec: The graph spec (nodes in any order).
        parameters: Declared behaviour parameters; ``parameter`` nodes and ``{param: ...}``
            settings may only name these.
        part_names: The body parts of the part map; when given, ``body_part`` nodes must
            name one of them (None: not checked).

    Raises:
        GraphError: Duplicate node names, an unknown node type, setting, input port, node
            or parameter, an unconnected required input, a port fed the wrong type, an
            unknown body part, or a cycle. The message lists the valid names.
    """

    def __init__(
        self,
        spec: GraphSpec,
        parameters: Mapping[str, ParameterSpec] = _NO_PARAMETERS,
        part_names: Collection[str] | None = None,
    ) -> None:
        self.spec = spec
        self.parameters: Mapping[str, ParameterSpec] = dict(parameters)
        specs: dict[str, NodeSpec] = {}
        for ns in spec.nodes:
            if ns.name in specs:
                first = specs[ns.name]
                raise GraphError(
                    "duplicate node name"
                    + (f" (first on line {first.line})" if first.line else ""),
                    ns.name,
                    ns.line,
                )
            specs[ns.name] = ns
        for ns in spec.nodes:
            if ns.type not in NODE_TYPES:
                raise GraphError(f"unknown node type {ns.type!r}", ns.name, ns.line, NODE_TYPES)
        for ns in spec.nodes:
            _check_node(ns, NODE_TYPES[ns.type], specs, self.parameters, part_names)

        file_order = [ns.name for ns in spec.nodes]
        order = _topological_order(specs, file_order)
        nodes: dict[str, Node] = {}
        for name in order:
            ns = specs[name]
            sources = {port: nodes[src].value for port, src in ns.inputs.items()}
            nodes[name] = NODE_CLASSES[ns.type](ns, NODE_TYPES[ns.type], sources, self.parameters)
        self._nodes = nodes
        self._live: list[Value] = []  # values whose arrays were read: refreshed each tick
        for node in nodes.values():
            node.value.attach(self._live)
        self._chooser = PersonChooser()
        self.switched: list[str] = []
        """The person nodes that moved from one person to another in the latest evaluation
        (a rule picked someone else, or the agent's choice changed)."""
        for node in nodes.values():
            if isinstance(node, PersonNode):
                node.chooser = self._chooser
                node.switches = self.switched
        users: dict[str, list[str]] = {name: [] for name in order}
        for name in order:
            for src in specs[name].inputs.values():
                users[src].append(name)
        self._users = users
        self._downstream: dict[str, frozenset[str]] = {}
        self.bindable: tuple[str, ...] = tuple(
            ns.name for ns in spec.nodes if NODE_TYPES[ns.type].binding)
        """Names of the nodes an agent may re-bind (:meth:`bind`), in file order."""
        self._defaults = {
            ns.name: str(NODE_TYPES[ns.type].value(NODE_TYPES[ns.type].binding, ns.settings))
            for ns in spec.nodes if NODE_TYPES[ns.type].binding}
        self._order: tuple[Node, ...] = tuple(nodes[n] for n in order)
        self._evaluators: tuple[Callable[[GraphInputs, float], None], ...] = tuple(
            n.evaluator() for n in self._order
        )
        self.node_names: tuple[str, ...] = tuple(file_order)
        """Node names in file order."""
        self.evaluation_order: tuple[str, ...] = tuple(order)
        """Node names in the order they are evaluated (inputs before their users)."""
        self._outputs: dict[str, Node] = {
            ns.name: nodes[ns.name]
            for ns in spec.nodes
            if NODE_TYPES[ns.type].category == "output"
        }
        self.outputs: tuple[str, ...] = tuple(self._outputs)
        """Names of the ``output`` nodes (the targets motions refer to), in file order."""
        self.t_s: float | None = None
        """Time of the latest evaluation [s] (None before the first)."""

    def evaluate(self, inputs: GraphInputs, t_s: float) -> None:
        """Evaluate every node once, in topological order, writing values in place.

        Args:
            inputs: The world this tick (poses in the world frame).
            t_s: Current time [s], on the clock of the stamps in ``inputs``.
        """
        self._chooser.begin(inputs, t_s)
        if self.switched:
            self.switched.clear()
        for evaluate in self._evaluators:
            evaluate(inputs, t_s)
        for value in self._live:
            value.refresh()
        self.t_s = t_s

    def reset(self) -> None:
        """Forget all state (held samples, kept directions); every value becomes invalid."""
        for node in self._order:
            node.reset()
        self._chooser.reset()
        self.t_s = None

    # ------------------------------------------------------------------ bindings
    def _bindable_node(self, name: str) -> Node:
        node = self._nodes.get(name)
        if node is None or not node.node_type.binding:
            what = ("no such node" if node is None
                    else f"its type {node.node_type.name!r} has no source")
            raise BindingError(f"cannot bind {name!r}: {what}; bindable nodes are the "
                               "frame, person and object inputs", self.bindable)
        return node

    def check_binding(self, name: str, source: object) -> str:
        """Check that node ``name`` may read ``source``; return the source.

        Raises:
            BindingError: Unknown or unbindable node (lists the bindable ones), or a
                malformed source (says what is expected).
        """
        node = self._bindable_node(name)
        problem = source_problem(node.node_type, source)
        if problem is not None:
            raise BindingError(f"cannot bind {name!r} ({node.node_type.name}): {problem}")
        return str(source)

    def bind(self, name: str, source: object) -> frozenset[str]:
        """Make input node ``name`` read ``source`` from now on (see :mod:`.bindings`).

        The node and every node computed from it are reset: they are invalid (lost) until the
        new source has been seen, and hold nothing of the old one (a ``sample_hold`` samples
        the new source at once).

        Returns:
            The names of the node and of every node computed from it.

        Raises:
            BindingError: As :meth:`check_binding`; nothing changed then.
        """
        checked = self.check_binding(name, source)
        node = self._nodes[name]
        node.rebind(checked)  # type: ignore[attr-defined]
        affected = self.downstream(name)
        for n in self._order:
            if n.name in affected:
                n.reset()
        return affected

    def downstream(self, name: str) -> frozenset[str]:
        """Node ``name`` and every node computed from it (directly or not)."""
        cached = self._downstream.get(name)
        if cached is not None:
            return cached
        seen = {name}
        todo = [name]
        while todo:
            for user in self._users[todo.pop()]:
                if user not in seen:
                    seen.add(user)
                    todo.append(user)
        out = self._downstream[name] = frozenset(seen)
        return out

    def binding(self, name: str) -> Binding:
        """What bindable node ``name`` reads now.

        Raises:
            BindingError: Unknown or unbindable node (lists the bindable ones).
        """
        node = self._bindable_node(name)
        source = str(node.source)  # type: ignore[attr-defined]
        current = source
        size = None
        if isinstance(node, PersonNode):
            current = node.current_person or ""
        elif isinstance(node, ObjectNode):
            size = node.size
            if node.held_by:
                current = f"held by {node.held_by}"
        return Binding(name, node.node_type.name, source, self._defaults[name], current,
                       node.value.valid, size)

    def bindings(self) -> dict[str, Binding]:
        """Every bindable node's :meth:`binding`, in file order."""
        return {name: self.binding(name) for name in self.bindable}

    def node(self, name: str) -> Node:
        """Return the node object called ``name``.

        Raises:
            NameNotFoundError: No such node; the message lists the nodes.
        """
        try:
            return self._nodes[name]
        except KeyError:
            raise NameNotFoundError("graph node", name, self.node_names) from None

    def value(self, name: str) -> Value:
        """Return the live value of node ``name`` (overwritten by the next evaluation).

        Raises:
            NameNotFoundError: No such node; the message lists the nodes.
        """
        return self.node(name).value

    def output(self, name: str) -> Target:
        """Return a snapshot (copied arrays) of output ``name``.

        Raises:
            NameNotFoundError: No such output; the message lists the outputs.
        """
        node = self._outputs.get(name)
        if node is None:
            raise NameNotFoundError("output", name, self.outputs)
        v = node.value
        return Target(np.array(v.pt), np.array(v.Rt).reshape(3, 3), v.valid, v.has_rotation)

    def __contains__(self, name: object) -> bool:
        return name in self._nodes

    def __len__(self) -> int:
        return len(self._nodes)

    def __repr__(self) -> str:
        return f"TargetGraph({len(self._nodes)} nodes, outputs={list(self.outputs)})"

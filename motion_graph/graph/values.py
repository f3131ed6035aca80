"""What flows through the target graph: the world it reads, node values, targets it gives.

* :class:`GraphInputs` is the world as the graph sees it, filled by the caller each tick.
* :class:`Value` is a node's preallocated result; evaluation writes into it in place.
* :class:`Target` is a snapshot of an ``output`` node handed to motion commands.
* :class:`Node` is the base class of the node implementations in
  :mod:`motion_graph.graph.inputs`, :mod:`motion_graph.graph.transforms` and
  :mod:`motion_graph.graph.outputs`.

Every pose here is in the world frame (``world``, REP-105): the character stands at the
origin with its base at the pelvis, facing +x.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from motion_graph.geometry import IDENTITY9, FloatArray, Pose, Rot9
from motion_graph.spec.behavior import NodeSpec, ParameterSpec, ParamRef
from motion_graph.spec.node_types import NodeType, PortType


@dataclass
class StampedPose:
    """A pose in the world frame with the time it was measured.

    Attributes:
        pose: ``T_world_from_thing``: position [m] and orientation in the world frame.
        stamp_s: Time of the measurement [s], on the same clock as the graph's ``t_s``.
    """

    pose: Pose
    stamp_s: float


@dataclass
class GraphInputs:
    """The world as the graph sees it; the caller refills it every tick.

    All poses are in the world frame. Missing entries make the nodes that need them invalid;
    entries older than a node's ``timeout_s`` are stale and do the same.

    Attributes:
        frames: Frame name -> pose and stamp (e.g. TF frames of objects: ``"cup"``).
        people: Person id -> REP-155 part name (``"body"``, ``"head"``, ``"r_wrist"`` ...)
            -> pose and stamp.
        parts: The character's own body-part poses by part-map name (from forward kinematics,
            always current, so no stamp).
        params: Behaviour parameter values by name; a declared parameter missing here reads
            as its declared default.
        engagement: Person id -> ROS4HRI engagement level (``hri_msgs/EngagementLevel``:
            0 unknown, 1 disengaged, 2 engaging, 3 engaged, 4 disengaging), for the people
            a tracker reports it for (the ``engaged`` rule of ``person`` nodes).
        chosen_person: The person an agent chose (the ``chosen`` rule), None: nobody.
    """

    frames: dict[str, StampedPose] = field(default_factory=dict)
    people: dict[str, dict[str, StampedPose]] = field(default_factory=dict)
    parts: dict[str, Pose] = field(default_factory=dict)
    params: dict[str, float] = field(default_factory=dict)
    engagement: dict[str, int] = field(default_factory=dict)
    chosen_person: str | None = None


Vec3 = tuple[float, float, float]
"""A 3-vector as three Python floats (internal form of positions)."""

ORIGIN: Vec3 = (0.0, 0.0, 0.0)
"""The origin as three floats."""


class Value:
    """A node's result, allocated once and overwritten by every evaluation.

    Every value has all fields; which ones mean something depends on ``kind``.

    The nodes compute on Python floats (for 3-vectors much faster than numpy calls): the
    position and orientation live in the immutable tuples :attr:`pt` and :attr:`Rt`, and a
    node that does not change them keeps the same tuple objects. The numpy arrays :attr:`p`
    and :attr:`R` are preallocated once and refreshed in place from the tuples when read;
    once an array has been read, its :class:`~motion_graph.graph.graph.TargetGraph` also
    refreshes it at the end of every evaluation, so a reference kept to it stays live, as
    before.

    Attributes:
        kind: ``"pose"``, ``"point"`` or ``"scalar"`` (the node type's output type).
        pt: Position in the world frame as three floats [m] (pose and point).
        Rt: Orientation in the world frame as nine floats, row-major (pose; identity for
            points).
        scalar: The number (scalar).
        valid: Whether the value is current. The other fields of an invalid value are
            unspecified (they keep whatever was last written).
        has_rotation: Whether ``R`` is meaningful: true for poses, false for points and for
            an ``output`` node (or ``sample_hold``) fed by a point.
        version: Increases whenever the node writes new content (position, orientation,
            scalar or ``has_rotation``); downstream nodes skip their computation while the
            versions of their inputs (and their parameters) are unchanged. Not changed by
            validity alone.
    """

    __slots__ = (
        "Rt",
        "_R",
        "_R_flat",
        "_R_of",
        "_live",
        "_p",
        "_p_of",
        "has_rotation",
        "kind",
        "pt",
        "scalar",
        "valid",
        "version",
    )

    def __init__(self, kind: PortType) -> None:
        self.kind: PortType = kind
        self.pt: Vec3 = ORIGIN
        self.Rt: Rot9 = IDENTITY9
        self.scalar: float = 0.0
        self.valid: bool = False
        self.has_rotation: bool = kind == "pose"
        self.version: int = 0
        self._p: FloatArray = np.zeros(3)
        self._R: FloatArray = np.eye(3)
        self._R_flat: FloatArray = self._R.reshape(9)  # a view: writes go to _R
        self._p_of: Vec3 = ORIGIN  # the tuples the arrays were last refreshed from
        self._R_of: Rot9 = IDENTITY9
        self._live: list[Value] | None = None  # the graph's list of values read as arrays

    @property
    def p(self) -> FloatArray:
        """Position in the world frame, shape (3,) [m] (pose and point); updated in place."""
        if self._live is not None:
            self._go_live()
        if self._p_of is not self.pt:
            self._p[...] = self._p_of = self.pt
        return self._p

    @property
    def R(self) -> FloatArray:
        """Orientation in the world frame, shape (3, 3) (pose; identity for points)."""
        if self._live is not None:
            self._go_live()
        if self._R_of is not self.Rt:
            self._R_flat[...] = self._R_of = self.Rt
        return self._R

    def attach(self, live: list[Value]) -> None:
        """Make the graph refresh the arrays after each evaluation once they have been read.

        Args:
            live: The graph's list of values whose arrays have been read.
        """
        self._live = live

    def _go_live(self) -> None:
        """Put this value on its graph's list of values to refresh (arrays handed out)."""
        live = self._live
        assert live is not None
        live.append(self)
        self._live = None

    def refresh(self) -> None:
        """Bring :attr:`p` and :attr:`R` up to date with :attr:`pt` and :attr:`Rt`."""
        if self._p_of is not self.pt:
            self._p[...] = self._p_of = self.pt
        if self._R_of is not self.Rt:
            self._R_flat[...] = self._R_of = self.Rt

    def clear(self) -> None:
        """Return to the initial state: invalid, origin, identity, zero."""
        self.pt = ORIGIN
        self.Rt = IDENTITY9
        self.scalar = 0.0
        self.valid = False
        self.has_rotation = self.kind == "pose"
        self.version += 1
        self.refresh()

    def __repr__(self) -> str:
        if self.kind == "scalar":
            return f"Value(scalar={self.scalar}, valid={self.valid})"
        return (
            f"Value({self.kind}, p={list(self.pt)}, R={_rows(self.Rt)}, valid={self.valid}, "
            f"has_rotation={self.has_rotation})"
        )


def _rows(Rt: Rot9) -> list[list[float]]:
    """Nine row-major floats as nested rows."""
    return [list(Rt[0:3]), list(Rt[3:6]), list(Rt[6:9])]


@dataclass(frozen=True, eq=False)
class Target:
    """A snapshot of an ``output`` node: where a body part should go.

    The arrays are copies, so a target stays as it was when later ticks re-evaluate the graph.

    Attributes:
        p: Position in the world frame, shape (3,) [m].
        R: Orientation in the world frame, shape (3, 3); identity when ``has_rotation`` is false.
        valid: Whether the output is current (false while its input is lost).
        has_rotation: Whether ``R`` is meaningful (false when the output is fed a point).
    """

    p: FloatArray
    R: FloatArray
    valid: bool
    has_rotation: bool


class NumberSetting:
    """A number setting that is either fixed or read from a parameter every tick.

    Parameter values are clamped into the setting's ``[minimum, maximum]`` from the registry,
    so e.g. a ``weight`` parameter above 1 still gives a valid blend.

    Args:
        value: The literal number or the :class:`ParamRef`.
        minimum: Smallest allowed value (None: unbounded).
        maximum: Largest allowed value (None: unbounded).
        parameters: Declared parameters (for the default of a parameter missing from the
            inputs).
    """

    __slots__ = ("_default", "_fixed", "_hi", "_lo", "_name")

    def __init__(
        self,
        value: float | ParamRef,
        minimum: float | None,
        maximum: float | None,
        parameters: Mapping[str, ParameterSpec],
    ) -> None:
        self._lo = -np.inf if minimum is None else float(minimum)
        self._hi = np.inf if maximum is None else float(maximum)
        if isinstance(value, ParamRef):
            self._name: str | None = value.name
            self._default = float(parameters[value.name].default)
            self._fixed = 0.0
        else:
            self._name = None
            self._default = 0.0
            self._fixed = float(value)

    @property
    def param(self) -> str | None:
        """Name of the parameter it reads, or None for a fixed number."""
        return self._name

    def get(self, params: Mapping[str, float]) -> float:
        """Return the current value.

        Args:
            params: Parameter values of this tick (``GraphInputs.params``).
        """
        if self._name is None:
            return self._fixed
        v = float(params.get(self._name, self._default))
        if v < self._lo:
            return self._lo
        if v > self._hi:
            return self._hi
        return v


class Node:
    """Base class of a node implementation: owns a :class:`Value` and fills it each tick.

    Subclasses set ``type_name`` to the registry name, read their settings in :meth:`setup`
    and implement :meth:`evaluate` (or :meth:`ComputedNode.compute`). The graph builds them
    after checking the spec, so a subclass may assume its settings have the right kinds
    and its required ports are connected to values of an accepted type.

    Args:
        spec: The node's spec (name, settings, inputs).
        node_type: Its registry entry.
        sources: Input port name -> value of the node feeding it (connected ports only).
        parameters: Declared behaviour parameters.
    """

    type_name: ClassVar[str] = ""

    def __init__(
        self,
        spec: NodeSpec,
        node_type: NodeType,
        sources: Mapping[str, Value],
        parameters: Mapping[str, ParameterSpec],
    ) -> None:
        self.name = spec.name
        self.spec = spec
        self.node_type = node_type
        self.sources = dict(sources)
        self._inputs = tuple(self.sources.values())
        self.parameters = parameters
        self.value = Value(node_type.output)
        self.setup()

    def setup(self) -> None:
        """Read what the node needs from its settings and inputs (called once, on creation)."""

    def setting(self, name: str) -> object:
        """Return a setting from the spec, or the registry default when absent."""
        return self.node_type.value(name, self.spec.settings)

    def number(self, name: str) -> NumberSetting:
        """Return a number setting (literal or parameter) with its registry bounds."""
        s = self.node_type.setting(name)
        raw = self.setting(name)
        if isinstance(raw, ParamRef):
            value: float | ParamRef = raw
        elif isinstance(raw, (int, float)):
            value = float(raw)
        else:
            raise TypeError(f"setting {name!r} of node {self.name!r} is not a number: {raw!r}")
        return NumberSetting(
            value,
            None if s is None else s.minimum,
            None if s is None else s.maximum,
            self.parameters,
        )

    def vector3(self, name: str) -> tuple[float, float, float]:
        """Return a vector3 setting as three floats."""
        raw = self.setting(name)
        if not isinstance(raw, (list, tuple)) or len(raw) != 3:
            raise TypeError(f"setting {name!r} of node {self.name!r} is not a 3-vector: {raw!r}")
        return float(raw[0]), float(raw[1]), float(raw[2])

    def evaluator(self) -> Callable[[GraphInputs, float], None]:
        """The function the graph calls every tick: :meth:`evaluate` (or a faster equal)."""
        return self.evaluate

    def evaluate(self, inputs: GraphInputs, t_s: float) -> None:
        """Write this tick's result into :attr:`value`.

        Args:
            inputs: The world this tick.
            t_s: Current time [s], same clock as the stamps in ``inputs``.
        """
        raise NotImplementedError

    def reset(self) -> None:
        """Forget all state: the value becomes invalid until the next evaluation."""
        self.value.clear()


class ComputedNode(Node):
    """A node computed from its inputs (transforms, outputs): the template of their tick.

    :meth:`evaluate` is the same for all of them: the value is invalid while a connected
    input is (and keeps what it last held); otherwise it is recomputed by :meth:`compute`
    only when an input's version changed since the last computation, or (for a
    :class:`ParametricNode`) the tick's value of a setting read from a parameter. Versions
    only grow, so their sum changes exactly when one of them does.
    """

    dynamic: ClassVar[bool] = False
    """Whether :meth:`setting_now` is read every tick (see :class:`ParametricNode`)."""

    _seen = -1
    """Sum of the inputs' versions at the last computation (-1: none yet)."""
    _seen_x = 0.0
    """The :meth:`setting_now` of the last computation."""

    def evaluate(self, inputs: GraphInputs, t_s: float) -> None:
        """Recompute the value when an input (or the parameter setting) changed."""
        v = self.value
        total = 0
        for s in self._inputs:
            if not s.valid:
                v.valid = False
                return
            total += s.version
        v.valid = True
        x = self.setting_now(inputs) if self.dynamic else 0.0
        if total != self._seen or x != self._seen_x:
            self._seen = total
            self._seen_x = x
            self.compute(x)
            v.version += 1

    def evaluator(self) -> Callable[[GraphInputs, float], None]:
        """:meth:`evaluate`, written out for one or two inputs (the same test, faster)."""
        if not self.dynamic and len(self._inputs) == 1:
            return self._evaluate_one
        if not self.dynamic and len(self._inputs) == 2:
            return self._evaluate_two
        return self.evaluate

    def _evaluate_one(self, inputs: GraphInputs, t_s: float) -> None:
        v, a = self.value, self._inputs[0]
        if not a.valid:
            v.valid = False
            return
        v.valid = True
        if a.version != self._seen:
            self._seen = a.version
            self.compute(0.0)
            v.version += 1

    def _evaluate_two(self, inputs: GraphInputs, t_s: float) -> None:
        v, (a, b) = self.value, self._inputs
        if not (a.valid and b.valid):
            v.valid = False
            return
        v.valid = True
        total = a.version + b.version
        if total != self._seen:
            self._seen = total
            self.compute(0.0)
            v.version += 1

    def setting_now(self, inputs: GraphInputs) -> float:
        """The tick's value of the setting the computation reads (:class:`ParametricNode`)."""
        return 0.0

    def compute(self, x: float) -> None:
        """Write the value from the (valid) inputs.

        Args:
            x: The tick's :meth:`setting_now` (0 for nodes that read none).
        """
        raise NotImplementedError

    def reset(self) -> None:
        """Forget the value; the next valid evaluation computes it."""
        super().reset()
        self._seen = -1


class ParametricNode(ComputedNode):
    """A :class:`ComputedNode` that also reads a setting every tick (e.g. from a parameter).

    It is recomputed when an input's version or the setting's value (:meth:`setting_now`,
    handed to :meth:`compute`) changed.
    """

    dynamic = True

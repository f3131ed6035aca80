"""The in-memory form of a behaviour file: frozen dataclasses, validated by the loader.

The loader (:mod:`motion_graph.behavior`) turns YAML into these; the target graph
(:mod:`motion_graph.graph`) and the state machine (:mod:`motion_graph.machine`) are built
from them. Every spec keeps the 1-based ``line`` it came from, so
run-time messages and the editor can point back into the file (0 when built in code).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Literal

from motion_graph.errors import NameNotFoundError

SUPPORTED_VERSIONS = (1,)


@dataclass(frozen=True)
class ParamRef:
    """A number that is read from a behaviour parameter at run time.

    Attributes:
        name: Name of the parameter (declared under ``parameters:``).
    """

    name: str


Number = float | ParamRef
"""A setting that is either a literal number or a reference to a parameter."""


@dataclass(frozen=True)
class ParameterSpec:
    """A behaviour parameter, e.g. ``mood`` in [0, 1].

    Attributes:
        name: Parameter name, unique in the behaviour.
        default: Value before anyone sets it.
        minimum: Smallest accepted value (inclusive).
        maximum: Largest accepted value (inclusive).
        description: What it changes, for people and the editor.
        unit: Unit of the value, e.g. ``"s"``; empty when dimensionless.
        line: Line in the file.
    """

    name: str
    default: float
    minimum: float
    maximum: float
    description: str = ""
    unit: str = ""
    line: int = 0


@dataclass(frozen=True)
class NodeSpec:
    """One node of the target graph.

    Attributes:
        name: Node name, unique in the graph; outputs are named targets.
        type: Node type name, one of the registry's (see ``docs/behavior-reference.md``).
        inputs: Input port name -> name of the node that feeds it.
        settings: The node type's own settings (numbers may be :class:`ParamRef`).
        ui: Editor layout (``{"x": .., "y": ..}``), ignored by the runtime.
        line: Line in the file.
    """

    name: str
    type: str
    inputs: Mapping[str, str] = field(default_factory=dict)
    settings: Mapping[str, object] = field(default_factory=dict)
    ui: Mapping[str, float] | None = None
    line: int = 0


@dataclass(frozen=True)
class GraphSpec:
    """The target graph: nodes in file order (the runtime sorts them)."""

    nodes: tuple[NodeSpec, ...] = ()


@dataclass(frozen=True)
class DistanceCondition:
    """Distance between two graph values below and/or above a threshold [m].

    Attributes:
        a: Name of the first node (pose or point).
        b: Name of the second node (pose or point).
        below_m: Holds while the distance is below this [m] (None: no upper bound).
        above_m: Holds while the distance is above this [m] (None: no lower bound).
        line: Line in the file.
    """

    a: str
    b: str
    below_m: float | None = None
    above_m: float | None = None
    line: int = 0


@dataclass(frozen=True)
class ParamCondition:
    """A behaviour parameter above and/or below a threshold (strict comparisons).

    Attributes:
        name: Parameter name.
        above: Holds while the value is above this (None: no lower bound).
        below: Holds while the value is below this (None: no upper bound).
        line: Line in the file.
    """

    name: str
    above: float | None = None
    below: float | None = None
    line: int = 0


@dataclass(frozen=True)
class ValidityCondition:
    """A graph node's value is present (``seen``) or missing/stale (``lost``).

    Attributes:
        node: Node name.
        seen: True for ``seen:``, False for ``lost:``.
        line: Line in the file.
    """

    node: str
    seen: bool
    line: int = 0


@dataclass(frozen=True)
class VisitsCondition:
    """A state was entered at least ``at_least`` times (since the last entry into ``since``).

    Attributes:
        state: State whose entries are counted.
        at_least: Number of entries needed.
        since: Count only entries after the latest entry into this state (None: since start).
        line: Line in the file.
    """

    state: str
    at_least: int
    since: str | None = None
    line: int = 0


@dataclass(frozen=True)
class AllCondition:
    """Holds when every item holds."""

    items: tuple[Condition, ...]
    line: int = 0


@dataclass(frozen=True)
class AnyCondition:
    """Holds when at least one item holds."""

    items: tuple[Condition, ...]
    line: int = 0


@dataclass(frozen=True)
class NotCondition:
    """Holds when its item does not."""

    item: Condition
    line: int = 0


Condition = (
    DistanceCondition
    | ParamCondition
    | ValidityCondition
    | VisitsCondition
    | AllCondition
    | AnyCondition
    | NotCondition
)

TriggerKind = Literal["after", "motion_done", "when", "event"]
TRIGGER_KINDS: tuple[str, ...] = ("after", "motion_done", "when", "event")


@dataclass(frozen=True)
class TransitionSpec:
    """A transition out of a state; exactly one trigger is set.

    Attributes:
        to: Target state name.
        trigger: Which trigger fires it.
        after_s: For ``after``: time in the state [s].
        when: For ``when``: the condition.
        event: For ``event``: the event name.
        guard: Extra condition that must hold too (None: none).
        line: Line in the file.
    """

    to: str
    trigger: TriggerKind
    after_s: Number | None = None
    when: Condition | None = None
    event: str | None = None
    guard: Condition | None = None
    line: int = 0


FREEZE_MODES: tuple[str, ...] = ("entry", "loop")
"""Values of a motion's ``freeze``: take the target once on entering the state from another
state and hold it through the state's loops (``entry``), or take it again at every entry,
loops into the state itself included (``loop``: the paper's following by looping)."""


@dataclass(frozen=True)
class MotionSpec:
    """A motion command: move a body part to a target output in a given time.

    Attributes:
        part: Body part name (bound to a robot frame by the part map).
        target: Name of an ``output`` node of the graph.
        duration_s: Time to reach the target [s], > 0.
        orientation: Track the target's orientation too (``pose`` parts only).
        follow_s: Time to reach the target again after it moves [s]; None = ``duration_s``.
        freeze: "" (follow the live target), or one of :data:`FREEZE_MODES`: take the
            target's value once and hold it.
        line: Line in the file.
    """

    part: str
    target: str
    duration_s: Number
    orientation: bool = False
    follow_s: Number | None = None
    line: int = 0
    freeze: str = ""


@dataclass(frozen=True)
class StateSpec:
    """A state: the motions it issues on entry and its transitions, in priority order.

    ``emit`` names the events the state sends out when a transition enters it (for an agent
    or a gripper: on ROS, ``/motion_graph/emitted``); the initial entry at a (re)start sends
    nothing.
    """

    name: str
    motions: tuple[MotionSpec, ...] = ()
    transitions: tuple[TransitionSpec, ...] = ()
    description: str = ""
    ui: Mapping[str, float] | None = None
    line: int = 0
    emit: tuple[str, ...] = ()


@dataclass(frozen=True)
class MachineSpec:
    """The state machine: its states and the one it starts in."""

    initial: str
    states: tuple[StateSpec, ...]
    line: int = 0

    def state(self, name: str) -> StateSpec:
        """Return the state called ``name``.

        Raises:
            NameNotFoundError: No such state; the message lists the states.
        """
        for s in self.states:
            if s.name == name:
                return s
        raise NameNotFoundError("state", name, [s.name for s in self.states])


@dataclass(frozen=True)
class BehaviorSpec:
    """A whole behaviour file.

    Attributes:
        version: File format version.
        name: Behaviour name.
        description: What it does.
        parameters: Declared parameters by name.
        graph: The target graph.
        machine: The state machine.
        source: Path it was loaded from ("" when built in code).
    """

    version: int
    name: str
    graph: GraphSpec
    machine: MachineSpec
    parameters: Mapping[str, ParameterSpec] = field(default_factory=dict)
    description: str = ""
    source: str = ""

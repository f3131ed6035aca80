"""The node-type registry: every target-graph node type, its typed ports and its settings.

This table is the single source for the loader's checks, the published JSON schema, the
editor's palette, ``docs/behavior-reference.md`` and the graph runtime's checks, including
the rules between settings (:class:`NotAbove`). The evaluation code for each type lives in
:mod:`motion_graph.graph.inputs`, :mod:`motion_graph.graph.transforms` and
:mod:`motion_graph.graph.outputs`.

Port types:
    ``pose``: a frame (position [m] + orientation).
    ``point``: a position [m]; a ``pose`` may feed a ``point`` input (its position is used).
    ``scalar``: a number.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal

PortType = Literal["pose", "point", "scalar"]
PORT_TYPES: tuple[str, ...] = ("pose", "point", "scalar")
SettingKind = Literal["number", "vector3", "string", "bool", "enum"]
Category = Literal["input", "transform", "output"]

PERSON_PARTS: tuple[str, ...] = (
    "body",
    "head",
    "gaze",
    "r_wrist",
    "l_wrist",
    "r_elbow",
    "l_elbow",
    "r_shoulder",
    "l_shoulder",
)
"""Tracked-person parts, named after ROS4HRI / REP-155 frames (``head_<id>``, ``r_wrist_<id>``)."""


def port_accepts(port: PortType, value: PortType) -> bool:
    """Whether a value of type ``value`` may feed an input port of type ``port``."""
    return port == value or (port == "point" and value == "pose")


@dataclass(frozen=True)
class PortSpec:
    """An input port.

    Attributes:
        name: Port name, used as the key under ``inputs:``.
        type: What it takes.
        required: Whether the node is invalid without it.
        doc: One line for the reference and the editor.
    """

    name: str
    type: PortType
    required: bool = True
    doc: str = ""


@dataclass(frozen=True)
class SettingSpec:
    """A node setting (a key next to ``type:`` in the file).

    Attributes:
        name: Key in the file.
        kind: Value kind.
        default: Value when absent; None means the setting is required.
        minimum: Smallest allowed number (inclusive), for ``number``.
        maximum: Largest allowed number (inclusive), for ``number``.
        choices: Allowed values, for ``enum``.
        unit: Unit, e.g. ``"m"``, ``"rad"``, ``"s"``.
        param_ok: Whether ``{param: name}`` may stand in for a ``number``.
        doc: One line for the reference and the editor.
        body_part: The value names a body part of the part map (checked against the robot's
            parts when they are known).

    A ``string`` setting whose default is ``""`` is optional and may be empty (e.g. an
    object's ``held_by``: empty when nobody holds it); other strings must be non-empty.
    """

    name: str
    kind: SettingKind
    default: object = None
    minimum: float | None = None
    maximum: float | None = None
    choices: tuple[str, ...] = ()
    unit: str = ""
    param_ok: bool = False
    doc: str = ""
    body_part: bool = False

    @property
    def required(self) -> bool:
        """Whether the file must give this setting."""
        return self.default is None

    @property
    def may_be_empty(self) -> bool:
        """Whether a ``string`` setting accepts ``""`` (its default is ``""``)."""
        return self.kind == "string" and self.default == ""


@dataclass(frozen=True)
class NotAbove:
    """A rule between two number settings of a node type: ``low`` must not exceed ``high``.

    A setting the node leaves out takes its registry default; a ``{param: ...}`` setting is
    not checked here (its value is known at run time only).

    Attributes:
        low: The setting that must be the smaller (or equal).
        high: The setting that must be the larger (or equal).
    """

    low: str
    high: str

    def check(self, node_type: NodeType, settings: Mapping[str, object]) -> str | None:
        """Return why ``settings`` break the rule, or None."""
        lo, hi = node_type.value(self.low, settings), node_type.value(self.high, settings)
        if isinstance(lo, (int, float)) and isinstance(hi, (int, float)) and lo > hi:
            return f"{self.low} ({lo}) must not exceed {self.high} ({hi})"
        return None

    @property
    def doc(self) -> str:
        """The rule in words, for the reference."""
        return f"`{self.low}` ≤ `{self.high}`"


SettingRule = NotAbove
"""A rule between settings (one kind so far)."""


@dataclass(frozen=True)
class NodeType:
    """A node type.

    Attributes:
        name: Type name (``type:`` in the file).
        category: ``input``, ``transform`` or ``output``.
        output: Type of the value it produces.
        inputs: Its input ports.
        settings: Its settings.
        doc: What it computes, with frames and units.
        rules: Rules between its settings, checked by the loader and the graph.
        binding: For input nodes whose source an agent may change at run time (a
            *binding*, ``bind.<node>`` on the motion node): the setting a binding replaces
            (``frame``, ``person``); "" when the node cannot be re-bound.
    """

    name: str
    category: Category
    output: PortType
    inputs: tuple[PortSpec, ...] = ()
    settings: tuple[SettingSpec, ...] = ()
    doc: str = ""
    rules: tuple[SettingRule, ...] = ()
    binding: str = ""

    def port(self, name: str) -> PortSpec | None:
        """Return the input port called ``name``, or None."""
        for p in self.inputs:
            if p.name == name:
                return p
        return None

    def setting(self, name: str) -> SettingSpec | None:
        """Return the setting called ``name``, or None."""
        for s in self.settings:
            if s.name == name:
                return s
        return None

    def value(self, name: str, settings: Mapping[str, object]) -> object:
        """A setting's value in ``settings``, or its registry default when absent."""
        if name in settings:
            return settings[name]
        s = self.setting(name)
        return None if s is None else s.default

    def check_settings(self, settings: Mapping[str, object]) -> str | None:
        """Check the settings that are only wrong together (:attr:`rules`).

        Args:
            settings: A node's settings (absent ones take their registry defaults).

        Returns:
            What is wrong (the first broken rule), or None when they are consistent.
        """
        for rule in self.rules:
            problem = rule.check(self, settings)
            if problem is not None:
                return problem
        return None


_TIMEOUT = SettingSpec(
    "timeout_s",
    "number",
    default=0.5,
    minimum=0.0,
    unit="s",
    doc="Data older than this is stale: the node becomes invalid (lost).",
)
_POSITION = SettingSpec(
    "position", "vector3", default=(0.0, 0.0, 0.0), unit="m", doc="Position [x, y, z]."
)
_RPY = SettingSpec(
    "rpy",
    "vector3",
    default=(0.0, 0.0, 0.0),
    unit="rad",
    doc="Orientation as roll, pitch, yaw (fixed axes x, y, z).",
)

NODE_TYPES: dict[str, NodeType] = {
    t.name: t
    for t in (
        # ---- inputs
        NodeType(
            "frame",
            "input",
            "pose",
            settings=(
                SettingSpec(
                    "frame", "string",
                    doc="Frame name, e.g. a TF frame 'cup'; an agent may re-bind it.",
                ),
                _TIMEOUT,
            ),
            doc="A named frame in the world (fed from TF), as a pose in the world frame.",
            binding="frame",
        ),
        NodeType(
            "person",
            "input",
            "pose",
            settings=(
                SettingSpec(
                    "part",
                    "enum",
                    choices=PERSON_PARTS,
                    doc="Tracked body part (REP-155 frame name without the _<id> suffix).",
                ),
                SettingSpec(
                    "person",
                    "string",
                    default="nearest",
                    doc=(
                        "Which person: an id, or a rule: 'nearest' (closest to the character), "
                        "'recent' (the one who appeared last), 'engaged' (the nearest engaged "
                        "one, ROS4HRI engagement), 'chosen' (the one an agent chose); an agent "
                        "may re-bind it."
                    ),
                ),
                _TIMEOUT,
            ),
            doc="A tracked person's body part, as a pose in the world frame.",
            binding="person",
        ),
        NodeType(
            "object",
            "input",
            "pose",
            settings=(
                SettingSpec(
                    "frame", "string",
                    doc="The object's TF frame, e.g. 'cup'; an agent may re-bind it.",
                ),
                SettingSpec(
                    "size", "vector3", default=(0.0, 0.0, 0.0), unit="m",
                    doc="Extent along the object's x, y, z axes (a box; 0: a point); agents "
                    "read it in /motion_graph/bindings.",
                ),
                SettingSpec(
                    "held_by", "string", default="", body_part=True,
                    doc="A body part holding the object (empty: nobody); while held, the "
                    "object moves with that part and TF is not read.",
                ),
                SettingSpec(
                    "grasp", "vector3", default=(0.0, 0.0, 0.0), unit="m",
                    doc="Where a held object's centre is in the holding part's frame.",
                ),
                _TIMEOUT,
            ),
            doc=(
                "A named object, as a pose in the world frame: from its TF frame, or, while "
                "held_by a body part, at grasp in that part's frame. Re-binding it to a frame "
                "lets go of it (it is read from TF from then on)."
            ),
            binding="frame",
        ),
        NodeType(
            "parameter",
            "input",
            "scalar",
            settings=(
                SettingSpec("parameter", "string", doc="A parameter declared under parameters:."),
            ),
            doc="The current value of a behaviour parameter.",
        ),
        NodeType(
            "body_part",
            "input",
            "pose",
            settings=(
                SettingSpec("part", "string", doc="A body part of the part map.", body_part=True),
            ),
            doc="A body part of the character itself (e.g. torso), as a pose in the world frame.",
        ),
        NodeType(
            "constant",
            "input",
            "pose",
            settings=(_POSITION, _RPY),
            doc="A fixed pose in the world frame.",
        ),
        NodeType(
            "number",
            "input",
            "scalar",
            settings=(SettingSpec("value", "number", default=0.0, doc="The value."),),
            doc="A fixed number.",
        ),
        # ---- transforms
        NodeType(
            "offset",
            "transform",
            "pose",
            inputs=(PortSpec("frame", "pose", doc="The frame the offset is expressed in."),),
            settings=(_POSITION, _RPY),
            doc=(
                "A pose given in another frame's local coordinates (e.g. a cup's handle in the "
                "cup's frame): T_world_from_result = T_world_from_frame * T_frame_from_offset."
            ),
        ),
        NodeType(
            "translate",
            "transform",
            "pose",
            inputs=(PortSpec("frame", "pose", doc="The pose to move."),),
            settings=(
                SettingSpec(
                    "position", "vector3", default=(0.0, 0.0, 0.0), unit="m",
                    doc="Offset along the world axes [x, y, z].",
                ),
            ),
            doc="A pose moved along the world axes; its orientation is kept.",
        ),
        NodeType(
            "in_front_of",
            "transform",
            "pose",
            inputs=(
                PortSpec("object", "point", doc="The object."),
                PortSpec("viewer", "point", doc="Who looks at it, e.g. the character's torso."),
            ),
            settings=(
                SettingSpec(
                    "distance_m", "number", default=0.3, minimum=0.0, unit="m", param_ok=True,
                    doc="How far in front of the object, toward the viewer.",
                ),
                SettingSpec(
                    "horizontal", "bool", default=True,
                    doc="Measure the direction in the horizontal plane only.",
                ),
            ),
            doc=(
                "The point distance_m in front of the object as seen from the viewer; its x axis "
                "points at the object, z up."
            ),
        ),
        NodeType(
            "lerp",
            "transform",
            "pose",
            inputs=(
                PortSpec("a", "pose", doc="Result at t = 0."),
                PortSpec("b", "pose", doc="Result at t = 1."),
                PortSpec("t", "scalar", required=False, doc="Blend; overrides the setting."),
            ),
            settings=(
                SettingSpec(
                    "t", "number", default=0.5, param_ok=True,
                    doc="Blend when the t port is not connected.",
                ),
                SettingSpec("clamp", "bool", default=True, doc="Clamp t into [0, 1]."),
            ),
            doc="Interpolation between two poses: position linear, orientation slerp.",
        ),
        NodeType(
            "aim",
            "transform",
            "pose",
            inputs=(
                PortSpec("origin", "point", doc="Where the result is."),
                PortSpec("target", "point", doc="What it faces."),
            ),
            settings=(
                SettingSpec(
                    "horizontal", "bool", default=True,
                    doc="Turn about the vertical axis only (z stays up).",
                ),
            ),
            doc="A pose at origin whose x axis points at target (face the person).",
        ),
        NodeType(
            "midpoint",
            "transform",
            "point",
            inputs=(PortSpec("a", "point"), PortSpec("b", "point")),
            settings=(
                SettingSpec(
                    "weight", "number", default=0.5, minimum=0.0, maximum=1.0, param_ok=True,
                    doc="0 gives a, 1 gives b.",
                ),
            ),
            doc="Weighted average of two points: (1 - weight) * a + weight * b.",
        ),
        NodeType(
            "clamp_workspace",
            "transform",
            "point",
            inputs=(
                PortSpec("target", "point", doc="The point to clamp."),
                PortSpec("center", "point", doc="Centre of the workspace, e.g. the shoulder."),
            ),
            settings=(
                SettingSpec(
                    "min_radius_m", "number", default=0.0, minimum=0.0, unit="m",
                    doc="Nearest allowed distance from the centre.",
                ),
                SettingSpec(
                    "max_radius_m", "number", default=0.6, minimum=0.0, unit="m",
                    doc="Farthest allowed distance from the centre.",
                ),
                SettingSpec(
                    "min_z_m", "number", default=-1.0e3, unit="m",
                    doc="Lowest allowed height in the world frame.",
                ),
            ),
            doc="The target moved into the spherical shell around center (reachable workspace).",
            rules=(NotAbove("min_radius_m", "max_radius_m"),),
        ),
        NodeType(
            "sample_hold",
            "transform",
            "pose",
            inputs=(
                PortSpec(
                    "source", "point", doc="The value to sample; a pose keeps its orientation."
                ),
                PortSpec(
                    "interval", "scalar", required=False, doc="Interval [s]; overrides the setting."
                ),
            ),
            settings=(
                SettingSpec(
                    "interval_s", "number", default=0.5, minimum=0.0, unit="s", param_ok=True,
                    doc="Time between samples; 0 passes the source through.",
                ),
            ),
            doc=(
                "Samples its source every interval and holds it in between (the paper's delayed "
                "following). Validity follows the source at once."
            ),
        ),
        # ---- outputs
        NodeType(
            "output",
            "output",
            "pose",
            inputs=(PortSpec("target", "point", doc="The target; a pose keeps its orientation."),),
            doc="A named target that motion commands refer to by the node's name.",
        ),
    )
}

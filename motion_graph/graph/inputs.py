"""Input nodes: where the graph reads the world (frames, people, parameters, own body).

Every pose read here is in the world frame (see :class:`~motion_graph.graph.values.GraphInputs`).
An input node is invalid while its data is missing, or stale: older than ``timeout_s``, i.e.
``t_s - stamp_s > timeout_s``. An invalid node keeps its last value but nobody should use it.

``frame``, ``person`` and ``object`` nodes can be re-bound while the graph runs
(:meth:`rebind`, called by :meth:`~motion_graph.graph.graph.TargetGraph.bind`): a frame or
object node to another frame, a person node to another id or rule
(:mod:`~motion_graph.graph.people`).
"""

from __future__ import annotations

from motion_graph.geometry import Pose, rotate9, rpy_to_matrix
from motion_graph.graph.people import (
    NEAREST,
    REFERENCE_PARTS,
    RULES,
    PersonChooser,
    nearest_person,
)
from motion_graph.graph.values import GraphInputs, Node, Value

__all__ = [
    "INPUT_NODES",
    "NEAREST",
    "REFERENCE_PARTS",
    "BodyPartNode",
    "ConstantNode",
    "FrameNode",
    "NumberNode",
    "ObjectNode",
    "ParameterNode",
    "PersonNode",
    "nearest_person",
]

def _copy_pose(v: Value, pose: Pose) -> None:
    """Write a snapshot of ``pose`` into ``v``; a new version only when it changed."""
    x, y, z = pose.p.tolist()
    pt = (x, y, z)
    Rt = tuple(pose.R.ravel().tolist())
    if pt != v.pt or Rt != v.Rt:
        v.pt = pt
        v.Rt = Rt
        v.version += 1


class FrameNode(Node):
    """``frame``: a named frame's pose from ``GraphInputs.frames``; invalid if missing/stale."""

    type_name = "frame"

    def setup(self) -> None:
        """Read the settings and inputs."""
        self.frame = str(self.setting("frame"))
        self.timeout_s = self.number("timeout_s").get({})

    @property
    def source(self) -> str:
        """The frame it reads."""
        return self.frame

    def rebind(self, source: str) -> None:
        """Read frame ``source`` from now on (checked by the caller)."""
        self.frame = source

    def evaluate(self, inputs: GraphInputs, t_s: float) -> None:
        """Copy the frame's pose, or mark the value invalid."""
        v = self.value
        sp = inputs.frames.get(self.frame)
        if sp is None or t_s - sp.stamp_s > self.timeout_s:
            v.valid = False
            return
        _copy_pose(v, sp.pose)
        v.valid = True


class PersonNode(Node):
    """``person``: a tracked person's part from ``GraphInputs.people``.

    The ``person`` setting is a person id or a rule of
    :data:`~motion_graph.graph.people.RULES` (``nearest``, the default, re-picks the person
    every tick). Invalid while that person, or the part, is missing or stale.
    """

    type_name = "person"

    def setup(self) -> None:
        """Read the settings and inputs."""
        self.part = str(self.setting("part"))
        self.timeout_s = self.number("timeout_s").get({})
        self.rebind(str(self.setting("person")))
        self.current_person: str | None = None
        """The person id used in the latest evaluation (None when nobody was found)."""
        self.chooser: PersonChooser | None = None
        """Shared per-tick choices of the rules, set by the graph (None: a private one)."""
        self.switches: list[str] | None = None
        """Where the node notes its name when it moves from one person to another (set by
        the graph: :attr:`~motion_graph.graph.graph.TargetGraph.switched`)."""

    @property
    def source(self) -> str:
        """The person id or rule it follows."""
        return self.person

    def rebind(self, source: str) -> None:
        """Follow person id or rule ``source`` from now on (checked by the caller)."""
        self.person = source
        self._rule = source if source in RULES else None

    def evaluate(self, inputs: GraphInputs, t_s: float) -> None:
        """Copy the chosen person's part pose, or mark the value invalid."""
        v = self.value
        people = inputs.people
        rule = self._rule
        if rule is None:
            pid: str | None = self.person
        else:
            chooser = self.chooser
            if chooser is None:
                chooser = self.chooser = PersonChooser()
                chooser.begin(inputs, t_s)
            pid = chooser.choose(rule, inputs, t_s, self.timeout_s)
        if pid != self.current_person:
            if self.current_person is not None and pid is not None and self.switches is not None:
                self.switches.append(self.name)
            self.current_person = pid
        parts = None if pid is None else people.get(pid)
        sp = None if parts is None else parts.get(self.part)
        if sp is None or t_s - sp.stamp_s > self.timeout_s:
            v.valid = False
            return
        _copy_pose(v, sp.pose)
        v.valid = True

    def reset(self) -> None:
        """Forget the value and the chosen person."""
        super().reset()
        self.current_person = None


class ObjectNode(FrameNode):
    """``object``: a named object, from its TF frame or held by one of the character's parts.

    Not held (``held_by`` empty, or after a re-bind): the pose of frame ``frame`` from
    ``GraphInputs.frames``, invalid while missing or stale, as a ``frame`` node. Held: the
    holding part's pose from ``GraphInputs.parts`` composed with the ``grasp`` offset,
    ``T_world_from_object = T_world_from_part * Trans(grasp)`` (orientation of the part),
    valid while the part is known.
    """

    type_name = "object"

    def setup(self) -> None:
        """Read the settings and inputs."""
        super().setup()
        self.held_by = str(self.setting("held_by"))
        self.size = self.vector3("size")
        self._grasp = self.vector3("grasp")

    def rebind(self, source: str) -> None:
        """Read frame ``source`` from TF from now on: a held object is let go."""
        super().rebind(source)
        self.held_by = ""

    def evaluate(self, inputs: GraphInputs, t_s: float) -> None:
        """Copy the holding part's pose (at the grasp) or the frame's, or mark it invalid."""
        if not self.held_by:
            super().evaluate(inputs, t_s)
            return
        v = self.value
        part = inputs.parts.get(self.held_by)
        if part is None:
            v.valid = False
            return
        x, y, z = part.p.tolist()
        Rt = tuple(part.R.ravel().tolist())
        gx, gy, gz = rotate9(Rt, self._grasp)
        pt = (x + gx, y + gy, z + gz)
        if pt != v.pt or Rt != v.Rt:
            v.pt, v.Rt = pt, Rt
            v.version += 1
        v.valid = True


class ParameterNode(Node):
    """``parameter``: the value of a behaviour parameter; its declared default when unset."""

    type_name = "parameter"

    def setup(self) -> None:
        """Read the settings and inputs."""
        self.param = str(self.setting("parameter"))
        self.default = float(self.parameters[self.param].default)

    def evaluate(self, inputs: GraphInputs, t_s: float) -> None:
        """Read the parameter; always valid."""
        v = self.value
        x = float(inputs.params.get(self.param, self.default))
        if x != v.scalar:
            v.scalar = x
            v.version += 1
        v.valid = True


class BodyPartNode(Node):
    """``body_part``: the character's own part pose from ``GraphInputs.parts``.

    Invalid when the caller did not provide that part this tick.
    """

    type_name = "body_part"

    def setup(self) -> None:
        """Read the settings and inputs."""
        self.part = str(self.setting("part"))

    def evaluate(self, inputs: GraphInputs, t_s: float) -> None:
        """Copy the part's pose, or mark the value invalid."""
        v = self.value
        pose = inputs.parts.get(self.part)
        if pose is None:
            v.valid = False
            return
        _copy_pose(v, pose)
        v.valid = True


class ConstantNode(Node):
    """``constant``: a fixed pose in the world frame; always valid."""

    type_name = "constant"

    def setup(self) -> None:
        """Read the settings and inputs."""
        self.reset()

    def evaluate(self, inputs: GraphInputs, t_s: float) -> None:
        """Mark the (fixed) value valid."""
        self.value.valid = True

    def reset(self) -> None:
        """Write the fixed pose; invalid until the next evaluation."""
        v = self.value
        v.pt = self.vector3("position")
        v.Rt = tuple(rpy_to_matrix(self.vector3("rpy")).ravel().tolist())
        v.version += 1
        v.refresh()
        v.valid = False


class NumberNode(Node):
    """``number``: a fixed number; always valid."""

    type_name = "number"

    def setup(self) -> None:
        """Read the settings and inputs."""
        self._number = self.number("value")

    def evaluate(self, inputs: GraphInputs, t_s: float) -> None:
        """Write the number; always valid."""
        v = self.value
        x = self._number.get(inputs.params)
        if x != v.scalar:
            v.scalar = x
            v.version += 1
        v.valid = True


INPUT_NODES: tuple[type[Node], ...] = (
    FrameNode,
    PersonNode,
    ObjectNode,
    ParameterNode,
    BodyPartNode,
    ConstantNode,
    NumberNode,
)
"""The input node implementations."""

"""Part maps: which frame of a robot stands for which abstract body part, and how IK drives it.

A part map is a YAML file, ``config/part_maps/<robot>.yaml``::

    version: 1                      # format version, must be 1
    robot: character                # must equal the URDF's <robot name=...>
    parts:                          # body part -> {frame, task[, axis]}
      right_hand: {frame: r_hand, task: position}
      gaze: {frame: gaze, task: aim, axis: [1, 0, 0]}
      torso: {frame: torso, task: none}
      # optional per part: priority: <int> (default 0); see below
    rest_posture: {r_elbow: 0.3}    # optional, joint -> [rad]; other joints 0 (or the limit
                                    # nearest 0); must be inside the joint limits. A ball
                                    # joint takes its twin's three angles [a, b, c] [rad]
                                    # (docs/design.md, "Joint conventions")
    joint_weights: {waist_yaw: 4}   # optional, joint -> IK cost (> 0; higher = moves less);
                                    # other joints 1; a ball joint has one weight

Task kinds (:class:`TaskKind`):

- ``position``: the frame origin follows a target point (3 rows).
- ``pose``: position plus orientation (6 rows; orientation only when a rotation is given).
- ``aim``: the unit vector ``axis`` (in the frame's own coordinates, required) points at
  the target point (2 rows).
- ``none``: not an IK task; the part's frame is only read, e.g. as a graph input.

Priorities: ``priority`` (an integer, default 0; larger = more important) orders the tasks
into levels. Tasks of one level blend by the joint weights, as one weighted least squares;
a level is solved only in the null space of every more important level, so a task out of
reach (a gaze target behind the character) cannot pull a more important one (the hand) off
its target. The rest-posture pull is below every level. The shipped part maps put the hands
(2) above the head and gaze (1).

Every problem is reported as a :class:`~motion_graph.errors.ConfigError` with ``file:line``
(read with :mod:`motion_graph.config_yaml`).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from enum import Enum
from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING

import numpy as np

from motion_graph.config_yaml import ConfigMap, parse_config, read_config
from motion_graph.errors import BodyPartNotFoundError
from motion_graph.geometry import FloatArray

if TYPE_CHECKING:
    from motion_graph.robot.model import RobotModel


class TaskKind(str, Enum):
    """How the IK drives a body part."""

    POSITION = "position"
    POSE = "pose"
    AIM = "aim"
    NONE = "none"


@dataclass(frozen=True)
class PartSpec:
    """One body part of a part map.

    Attributes:
        name: Body part name, e.g. ``"right_hand"``.
        frame: Robot frame that stands for the part.
        frame_id: Pinocchio index of ``frame``.
        task: How IK drives the part.
        axis: Unit aim axis in the frame's coordinates for ``aim`` tasks, else None.
        line: Line of the part in the file (1-based; 0 when not from a file).
        priority: Task priority (larger = more important; tasks of a lower priority are
            solved in the null space of higher ones).
    """

    name: str
    frame: str
    frame_id: int
    task: TaskKind
    axis: tuple[float, float, float] | None = None
    line: int = 0
    priority: int = 0


class PartMap:
    """A loaded, validated part map for one robot model.

    Attributes:
        file: Source file (or ``"<string>"``).
        robot_name: Robot the map is for.
        joint_names: The robot's joint names, in ``q`` order.
        parts: Body part name -> :class:`PartSpec`, in file order (read-only mapping).
        rest_q: Rest posture [rad], shape (nq,), read-only.
        weights: IK joint weights (> 0; higher = moves less) per velocity entry, shape
            (nv,), read-only (a ball joint's weight on each of its three entries).
    """

    def __init__(
        self,
        file: str,
        robot_name: str,
        joint_names: tuple[str, ...],
        parts: Mapping[str, PartSpec],
        rest_q: FloatArray,
        weights: FloatArray,
    ) -> None:
        self.file = file
        self.robot_name = robot_name
        self.joint_names = joint_names
        self.parts: Mapping[str, PartSpec] = MappingProxyType(dict(parts))
        self.rest_q = np.array(rest_q, dtype=np.float64)
        self.rest_q.flags.writeable = False
        self.weights = np.array(weights, dtype=np.float64)
        self.weights.flags.writeable = False

    @classmethod
    def load(cls, path: str | Path, robot: RobotModel) -> PartMap:
        """Load and validate a part map file against a robot model.

        Args:
            path: The YAML file.
            robot: The robot the map must fit.

        Returns:
            The part map.

        Raises:
            ConfigError: Unreadable file or any invalid content, with ``file:line``.
        """
        return _parse(read_config(path, "part map", empty=_EXPECTED), robot)

    @classmethod
    def from_string(cls, text: str, robot: RobotModel, file: str = "<string>") -> PartMap:
        """Parse and validate a part map from YAML text.

        Args:
            text: The YAML document.
            robot: The robot the map must fit.
            file: File name used in error messages.

        Returns:
            The part map.

        Raises:
            ConfigError: Invalid content, with ``file:line``.
        """
        return _parse(parse_config(text, file, "part map", empty=_EXPECTED), robot)

    @property
    def part_names(self) -> tuple[str, ...]:
        """Every body part name, in file order."""
        return tuple(self.parts)

    def part(self, name: str) -> PartSpec:
        """Return the spec of body part ``name``.

        Raises:
            BodyPartNotFoundError: Unknown part; the message lists the parts.
        """
        try:
            return self.parts[name]
        except KeyError:
            raise BodyPartNotFoundError(name, self.parts) from None

    def __contains__(self, name: object) -> bool:
        return name in self.parts

    def __iter__(self) -> Iterator[str]:
        return iter(self.parts)

    def __repr__(self) -> str:
        return f"PartMap({self.file!r}, robot={self.robot_name!r}, parts={list(self.parts)})"


# --------------------------------------------------------------------------------- parsing
_TOP_KEYS = ("version", "robot", "mount", "parts", "rest_posture", "joint_weights")
"""``mount`` (the base pose in the world) is read before the robot exists: see loading.py."""
_PART_KEYS = ("frame", "task", "axis", "priority")
_EXPECTED = "expected version, robot, parts"


def _parse(top: ConfigMap, robot: RobotModel) -> PartMap:
    """Check a part map's top-level mapping against the robot and build the map."""
    top.check_keys(_TOP_KEYS, required=("version", "robot", "parts"))
    version = top.get("version")
    if version != 1 or isinstance(version, bool):
        raise top.error("version", f"unsupported version {version!r}; expected 1")
    robot_name = top.string("robot")
    if robot_name != robot.name:
        raise top.error(
            "robot",
            f"part map is for robot {robot_name!r} but the robot model is "
            f"{robot.name!r} ({robot.source})",
        )
    parts = _parts(top.sub("parts", "parts"), robot)
    rest = np.array(robot.neutral, dtype=np.float64)
    joints = {j.name: j for j in robot.layout.joints}
    if "rest_posture" in top:
        posture = _joint_values(top.sub("rest_posture", "rest_posture"), robot)
        for joint in posture:
            info = joints[joint]
            if info.ball is not None:
                _ball_rest(posture, joint, robot, rest)
                continue
            i = info.idx_q
            value = posture.number(joint, what=f"rest_posture {joint}")
            lo, hi = float(robot.lower[i]), float(robot.upper[i])
            if value < lo:
                raise posture.error(
                    joint,
                    f"rest_posture {joint} = {value} is below the lower limit {lo} of "
                    f"joint {joint!r}",
                )
            if value > hi:
                raise posture.error(
                    joint,
                    f"rest_posture {joint} = {value} is above the upper limit {hi} of "
                    f"joint {joint!r}",
                )
            rest[i] = value
    weights = np.ones(robot.nv)
    if "joint_weights" in top:
        given = _joint_values(top.sub("joint_weights", "joint_weights"), robot)
        for joint in given:
            value = given.number(joint, positive=True, what=f"joint_weights {joint}")
            info = joints[joint]
            weights[info.idx_v : info.idx_v + info.nv] = value
    return PartMap(top.file, robot_name, robot.joint_names, parts, rest, weights)


def _ball_rest(posture: ConfigMap, joint: str, robot: RobotModel, rest: FloatArray) -> None:
    """Write a ball joint's rest rotation, given as its twin's three angles, into ``rest``."""
    info = next(j for j in robot.layout.joints if j.name == joint)
    assert info.ball is not None
    hinges = ", ".join(info.ball.hinges)
    angles = posture.vector3(joint, what=f"rest_posture {joint} (the angles of {hinges}) [rad]")
    q = np.array(robot.neutral)
    pos, _ = robot.layout.to_scalar(q)
    pos = np.array(pos)
    pos[info.idx_v : info.idx_v + 3] = angles
    q, _ = robot.layout.from_scalar(pos)
    if not robot.layout.within_limits(q, robot.lower, robot.upper, 1e-9):
        b = info.ball
        raise posture.error(
            joint,
            f"rest_posture {joint} = {list(angles)} is outside the swing-twist limits of ball "
            f"joint {joint!r} (swing {list(b.swing_lower)}..{list(b.swing_upper)}, twist "
            f"[{b.twist_lower}, {b.twist_upper}] [rad])",
        )
    rest[info.idx_q : info.idx_q + 4] = q[info.idx_q : info.idx_q + 4]


def _joint_values(values: ConfigMap, robot: RobotModel) -> ConfigMap:
    """``values`` after checking that every key is a joint of the robot."""
    components = {h: b.name for _, b in robot.layout.balls for h in b.hinges}
    for joint in values:
        if joint in components:
            raise values.error(
                joint,
                f"{joint!r} is a hinge of ball joint {components[joint]!r}'s URDF twin; "
                f"{values.what} names the ball joint: {components[joint]!r}",
                at_key=True,
            )
        if joint not in robot.joint_names:
            raise values.error(
                joint,
                f"unknown joint {joint!r} in {values.what}; valid: "
                f"{_choices(robot.joint_names)}",
                at_key=True,
            )
    return values


def _parts(node: ConfigMap, robot: RobotModel) -> dict[str, PartSpec]:
    parts: dict[str, PartSpec] = {}
    if not len(node):
        raise node.error(None, "parts must name at least one body part")
    for name in node:
        if not name:
            raise node.error(name, "body part names must not be empty", at_key=True)
        fields = node.sub(name, f"part {name!r}")
        fields.check_keys(_PART_KEYS)
        for key in ("frame", "task"):
            if key not in fields:
                raise fields.error(None, f"part {name!r} is missing {key!r}")
        frame = fields.string("frame", what=f"frame of part {name!r}")
        if not robot.has_frame(frame):
            raise fields.error(
                "frame",
                f"unknown frame {frame!r} for part {name!r}; valid: "
                f"{_choices(robot.frame_names)}",
            )
        task_name = fields.string("task", what=f"task of part {name!r}")
        try:
            task = TaskKind(task_name)
        except ValueError:
            raise fields.error(
                "task",
                f"unknown task {task_name!r} for part {name!r}; valid: "
                f"{_choices(t.value for t in TaskKind)}",
            ) from None
        axis: tuple[float, float, float] | None = None
        if task is TaskKind.AIM:
            if "axis" not in fields:
                raise fields.error(None, f"aim part {name!r} needs axis: [x, y, z]")
            axis = _axis(fields, name)
        elif "axis" in fields:
            raise fields.error(
                "axis", f"axis only applies to aim tasks (part {name!r})", at_key=True
            )
        priority = 0
        if "priority" in fields:
            value = fields.get("priority")
            if isinstance(value, bool) or not isinstance(value, int):
                raise fields.error(
                    "priority",
                    f"priority of part {name!r} must be an integer (larger = more important), "
                    f"got {value!r}",
                )
            if task is TaskKind.NONE:
                raise fields.error(
                    "priority", f"priority only applies to IK tasks (part {name!r} has task "
                    "'none')", at_key=True,
                )
            priority = value
        parts[name] = PartSpec(
            name=name,
            frame=frame,
            frame_id=robot.frame_id(frame),
            task=task,
            axis=axis,
            line=node.key_line(name),
            priority=priority,
        )
    return parts


def _axis(fields: ConfigMap, part: str) -> tuple[float, float, float]:
    v = np.array(fields.vector3("axis", what=f"axis of part {part!r}"))
    norm = float(np.linalg.norm(v))
    if norm < 1e-9:
        raise fields.error("axis", f"axis of part {part!r} must not be zero")
    v /= norm
    return (float(v[0]), float(v[1]), float(v[2]))


def _choices(options: Iterable[str]) -> str:
    names = sorted(set(options))
    return ", ".join(repr(n) for n in names) if names else "(none)"

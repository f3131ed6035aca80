"""Where a controller's graph inputs come from: TF frames in a buffer, or a scripted person.

:class:`InputSource` is what :class:`~motion_graph.control.controller.BehaviorController`
calls once per tick to refill the engine's :class:`~motion_graph.graph.GraphInputs`.
:class:`FrameInputs` reads them from a :class:`~motion_graph.tf.FrameBuffer` (the motion
node feeds ``/tf`` into it); lookups never block, and a frame that cannot be looked up is
left out, so the graph sees it as lost:

* ``frame`` nodes: the pose ``world_frame <- <frame>`` at the latest common time (static
  chains are stamped "now");
* people: every REP-155 frame ``<part>_<id>`` in the buffer whose part the behaviour uses
  (:func:`~motion_graph.control.input_frames.behavior_person_parts`), as
  ``world_frame <- frame`` stamped with the frame's newest stamp. Frames older than
  ``person_timeout_s`` are dropped entirely (shorter staleness is the graph's ``timeout_s``);
  so is a frame on a loop of parent links or below a frame with two parents (two senders
  disagreeing), which is counted for the diagnostics. A frame that leaps faster than a person
  can is a glitch: its last good pose is used instead
  (:class:`~motion_graph.control.person_glitches.PersonGlitchFilter`);
* with a :class:`~motion_graph.control.humans.TrackedHumans` (ROS4HRI's tracked bodies and
  persons), only tracked bodies count, under their person's id when a person manager runs.

The lookups are kept while the buffer's :attr:`~motion_graph.tf.FrameBuffer.version` stays
the same (no transform came): a 1 kHz loop fed by a 100 Hz tracker looks each frame up only
when it moved. What depends on the tick's time (staleness, stamps of static frames, parent
conflicts) is applied every tick. :meth:`FrameInputs.reads` says which frames these are,
so whoever feeds the buffer can leave the others out.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from motion_graph.control.humans import TrackedHumans
from motion_graph.control.input_frames import (
    behavior_frames,
    behavior_person_parts,
    conflict_above,
    split_person_frame,
    transform_pose,
)
from motion_graph.control.person_glitches import PersonGlitchFilter
from motion_graph.engine import MotionEngine
from motion_graph.geometry import Pose
from motion_graph.graph import GraphInputs, StampedPose
from motion_graph.tf import FrameBuffer, FrameLoopError, TransformError


class InputSource(Protocol):
    """Fills the graph's inputs each tick."""

    def bind(self, engine: MotionEngine) -> None:
        """Read what the (new) engine's behaviour needs (on every engine swap)."""

    def fill(self, inputs: GraphInputs, t_s: float) -> None:
        """Refill ``inputs`` for the tick at ``t_s`` [s]."""

    def restart(self) -> None:
        """The clock went back: drop what is stamped in the new clock's future."""


@dataclass(frozen=True)
class _Looked:
    """A person frame as the latest lookups found it."""

    pid: str
    part: str
    stamp: float | None
    """The frame's own newest stamp [s] (None: static or a root)."""
    pose: StampedPose | None
    """None: the lookup failed (a loop: ``cycle``; else not connected to the world)."""
    cycle: tuple[str, ...] = ()


class FrameInputs:
    """Graph inputs from the frames of a :class:`~motion_graph.tf.FrameBuffer`.

    Args:
        buffer: The frames (fed by the caller).
        world_frame: The frame every input is expressed in.
        person_timeout_s: Person frames whose newest transform is older are left out [s].

    Attributes:
        person_frames_in_loops: Person frames left out for a loop of parents (total).
        person_frames_two_parents: Person frames left out for a parent conflict (total).
        loop_frames: Frames on a loop that a lookup ran into (since :meth:`take_loop_frames`).
        conflicts: The parent conflicts seen by the latest :meth:`fill`.
        newest_person_s: Stamp of the newest person transform the latest fill used [s].
        glitches: Rejects person frames that move too fast (None: none rejected).
        humans: Who a ROS4HRI tracker says is there (None: every REP-155 body counts).
    """

    def __init__(self, buffer: FrameBuffer, world_frame: str = "world",
                 person_timeout_s: float = 2.0) -> None:
        self.buffer = buffer
        self.world_frame = world_frame
        self.person_timeout_s = person_timeout_s
        self.person_frames_in_loops = 0
        self.person_frames_two_parents = 0
        self.loop_frames: set[str] = set()
        self.conflicts: dict[str, tuple[str, ...]] = {}
        self.newest_person_s: float | None = None
        self.glitches: PersonGlitchFilter | None = PersonGlitchFilter()
        self.humans: TrackedHumans | None = None
        self.reads_version = 0
        """Changes when :meth:`reads` answers differently (a new behaviour was bound)."""
        self._frames: tuple[str, ...] = ()
        self._frame_set: frozenset[str] = frozenset()
        self._person_parts: frozenset[str] = frozenset()
        self._robot_frames: frozenset[str] = frozenset()
        # the lookups of the buffer version _seen (world frame _seen_world)
        self._seen: int | None = None
        self._seen_world = ""
        self._frame_poses: list[tuple[str, Pose | None, float | None]] = []
        self._people: list[_Looked] = []

    @property
    def frame_names(self) -> tuple[str, ...]:
        """The frames the behaviour's ``frame`` nodes read."""
        return self._frames

    def bind(self, engine: MotionEngine) -> None:
        """Read the frames and person parts ``engine``'s behaviour uses."""
        self._frames = behavior_frames(engine)
        self._frame_set = frozenset(self._frames)
        self._person_parts = behavior_person_parts(engine)
        self._robot_frames = frozenset(engine.robot.frame_names)
        self.reads_version += 1
        self._seen = None

    def reads(self, frame: str) -> bool:
        """Whether :meth:`fill` reads ``frame``: a ``frame`` node's, or a used person part.

        Frames above these (their parents, up to the world frame) are needed for the
        lookups too; this does not name them (a TF listener learns them from the messages).
        """
        if frame in self._frame_set:
            return True
        if frame in self._robot_frames:
            return False
        if self.humans is not None and frame.startswith("person_"):
            return True  # ROS4HRI's person_<id> frame (the head of a person without a body)
        split = split_person_frame(frame)
        return split is not None and split[0] in self._person_parts

    def restart(self) -> None:
        """Drop the dynamic transforms (tf2 does the same when the clock goes back)."""
        self.buffer.clear()
        self._seen = None
        if self.glitches is not None:
            self.glitches.clear()

    def take_loop_frames(self) -> set[str]:
        """The frames on loops seen since the last call."""
        out, self.loop_frames = self.loop_frames, set()
        return out

    def fill(self, inputs: GraphInputs, t_s: float) -> None:
        """Refill ``inputs.frames`` and ``inputs.people`` from the buffer at ``t_s`` [s]."""
        buf = self.buffer
        conflicts = buf.parent_conflicts(t_s)
        self.conflicts = conflicts
        version = buf.version
        if version != self._seen or conflicts or self.world_frame != self._seen_world:
            self._look_up(t_s, conflicts)
            self._seen = None if conflicts else version  # conflicts end with time: look again
            self._seen_world = self.world_frame
        frames = inputs.frames
        for name, pose, stamp in self._frame_poses:
            if pose is None:
                frames.pop(name, None)
            else:
                frames[name] = StampedPose(pose, t_s if stamp is None else stamp)
        people: dict[str, dict[str, StampedPose]] = {}
        newest: float | None = None
        timeout = self.person_timeout_s
        for looked in self._people:
            stamp = looked.stamp
            if stamp is not None and t_s - stamp > timeout:
                continue
            sp = looked.pose
            if sp is None:
                if looked.cycle:
                    self.person_frames_in_loops += 1
                    self.loop_frames.update(looked.cycle)
                continue
            if stamp is None:  # a static person frame is current at every tick
                sp = StampedPose(sp.pose, t_s)
            if self.glitches is not None:  # a cached sample again is no leap: accepted again
                sp = self.glitches.filter(f"{looked.part}_{looked.pid}", sp)
            people.setdefault(looked.pid, {})[looked.part] = sp
            if stamp is not None and (newest is None or stamp > newest):
                newest = stamp
        humans = self.humans
        if humans is not None:
            people = humans.people(people, lambda pid: self._person_frame(pid, t_s))
            inputs.engagement = humans.engagement
        inputs.people = people
        self.newest_person_s = newest

    def _person_frame(self, person_id: str, t_s: float) -> StampedPose | None:
        """The ROS4HRI frame ``person_<id>`` in the world, None when unknown or too old."""
        frame = f"person_{person_id}"
        try:
            stamp = self.buffer.latest_common_time(self.world_frame, frame)
            if stamp is not None and t_s - stamp > self.person_timeout_s:
                return None
            T_world_from_frame = self.buffer.lookup(self.world_frame, frame)
        except TransformError:
            return None
        return StampedPose(transform_pose(T_world_from_frame), t_s if stamp is None else stamp)

    def _look_up(self, t_s: float, conflicts: dict[str, tuple[str, ...]]) -> None:
        """Look every frame and person part up in the buffer as it is now."""
        buf, world = self.buffer, self.world_frame
        frame_poses: list[tuple[str, Pose | None, float | None]] = []
        for name in self._frames:
            try:
                T_world_from_frame = buf.lookup(world, name)
                stamp = buf.latest_common_time(world, name)
            except TransformError:
                frame_poses.append((name, None, None))
                continue
            frame_poses.append((name, transform_pose(T_world_from_frame), stamp))
        self._frame_poses = frame_poses
        people: list[_Looked] = []
        robot_frames, person_parts = self._robot_frames, self._person_parts
        for frame in buf.frames():
            if frame in robot_frames:  # the robot's own links (r_wrist_link) are not people
                continue
            split = split_person_frame(frame)
            if split is None or split[0] not in person_parts:
                continue
            part, pid = split
            stamp = None
            try:
                stamp = buf.latest_stamp(frame)
                if conflicts and conflict_above(buf, frame, conflicts):
                    if stamp is None or t_s - stamp <= self.person_timeout_s:
                        self.person_frames_two_parents += 1  # ambiguous: where is it? lost
                    continue
                # The time the pose holds for is the path's latest common time: under a
                # camera whose newest sample is older, the wrist is interpolated back to it,
                # and its own newest stamp would pass that pose off as newer (the glitch
                # filter would then allow it a longer, faster leap).
                stamp = buf.latest_common_time(world, frame)
                T_world_from_frame = buf.lookup(world, frame)
            except FrameLoopError as exc:
                people.append(_Looked(pid, part, stamp, None, tuple(exc.cycle)))
                continue
            except TransformError:
                people.append(_Looked(pid, part, stamp, None))
                continue
            pose = StampedPose(transform_pose(T_world_from_frame),
                               t_s if stamp is None else stamp)
            people.append(_Looked(pid, part, stamp, pose))
        self._people = people

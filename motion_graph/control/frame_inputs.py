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
"""

from __future__ import annotations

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
        self._frames: tuple[str, ...] = ()
        self._person_parts: frozenset[str] = frozenset()
        self._robot_frames: frozenset[str] = frozenset()

    @property
    def frame_names(self) -> tuple[str, ...]:
        """The frames the behaviour's ``frame`` nodes read."""
        return self._frames

    def bind(self, engine: MotionEngine) -> None:
        """Read the frames and person parts ``engine``'s behaviour uses."""
        self._frames = behavior_frames(engine)
        self._person_parts = behavior_person_parts(engine)
        self._robot_frames = frozenset(engine.robot.frame_names)

    def restart(self) -> None:
        """Drop the dynamic transforms (tf2 does the same when the clock goes back)."""
        self.buffer.clear()
        if self.glitches is not None:
            self.glitches.clear()

    def take_loop_frames(self) -> set[str]:
        """The frames on loops seen since the last call."""
        out, self.loop_frames = self.loop_frames, set()
        return out

    def fill(self, inputs: GraphInputs, t_s: float) -> None:
        """Refill ``inputs.frames`` and ``inputs.people`` from the buffer at ``t_s`` [s]."""
        buf, world = self.buffer, self.world_frame
        frames = inputs.frames
        for name in self._frames:
            try:
                T_world_from_frame = buf.lookup(world, name)
                stamp = buf.latest_common_time(world, name)
            except TransformError:
                frames.pop(name, None)
                continue
            frames[name] = StampedPose(
                transform_pose(T_world_from_frame), t_s if stamp is None else stamp)
        people: dict[str, dict[str, StampedPose]] = {}
        newest: float | None = None
        robot_frames, person_parts = self._robot_frames, self._person_parts
        conflicts = buf.parent_conflicts(t_s)
        self.conflicts = conflicts
        for frame in buf.frames():
            if frame in robot_frames:  # the robot's own links (r_wrist_link) are not people
                continue
            split = split_person_frame(frame)
            if split is None or split[0] not in person_parts:
                continue
            try:
                stamp = buf.latest_stamp(frame)
                if stamp is not None and t_s - stamp > self.person_timeout_s:
                    continue
                if conflicts and conflict_above(buf, frame, conflicts):
                    self.person_frames_two_parents += 1  # ambiguous: where is it? lost
                    continue
                T_world_from_frame = buf.lookup(world, frame)
            except FrameLoopError as exc:
                self.person_frames_in_loops += 1
                self.loop_frames.update(exc.cycle)
                continue
            except TransformError:
                continue
            part, pid = split
            sample = StampedPose(transform_pose(T_world_from_frame),
                                 t_s if stamp is None else stamp)
            if self.glitches is not None:
                sample = self.glitches.filter(frame, sample)
            people.setdefault(pid, {})[part] = sample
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
            stamp = self.buffer.latest_stamp(frame)
            if stamp is not None and t_s - stamp > self.person_timeout_s:
                return None
            T_world_from_frame = self.buffer.lookup(self.world_frame, frame)
        except TransformError:
            return None
        return StampedPose(transform_pose(T_world_from_frame), t_s if stamp is None else stamp)

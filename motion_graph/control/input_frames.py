"""The TF frames a behaviour reads as inputs, and what is checked about them.

* the frames of the behaviour's ``frame`` and ``object`` nodes, as bound now
  (:func:`behavior_frames`);
* the person parts it can use (:func:`behavior_person_parts`);
* people: REP-155 frames ``<part>_<id>`` (:func:`split_person_frame`), left out when they or
  an ancestor have two parents (:func:`conflict_above`);
* a looked-up transform as the pose the engine takes (:func:`transform_pose`).
"""

from __future__ import annotations

from motion_graph.engine import MotionEngine
from motion_graph.geometry import Pose
from motion_graph.graph.inputs import REFERENCE_PARTS, PersonNode
from motion_graph.spec.node_types import PERSON_PARTS
from motion_graph.tf import FrameBuffer, StampedTransform

MAX_PARENT_WALK = 64
"""Most ancestors checked for a parent conflict above a person frame."""
_PERSON_PARTS_LONGEST_FIRST = tuple(sorted(PERSON_PARTS, key=len, reverse=True))
_SPLIT_CACHE: dict[str, tuple[str, str] | None] = {}


def split_person_frame(frame: str) -> tuple[str, str] | None:
    """Split a REP-155 frame name ``<part>_<id>`` into ``(part, id)``; None if it is not one.

    The part must be one of :data:`~motion_graph.spec.node_types.PERSON_PARTS` (the longest
    matching one wins, so ``r_wrist_1`` is part ``r_wrist``) and the id non-empty letters,
    digits or ``_``.
    """
    if frame in _SPLIT_CACHE:
        return _SPLIT_CACHE[frame]
    out = None
    for part in _PERSON_PARTS_LONGEST_FIRST:
        if frame.startswith(part + "_"):
            pid = frame[len(part) + 1:]
            if pid and all(c.isalnum() or c == "_" for c in pid):
                out = (part, pid)
            break
    if len(_SPLIT_CACHE) < 10_000:  # frame names come from outside: bounded
        _SPLIT_CACHE[frame] = out
    return out


def behavior_frames(engine: MotionEngine) -> tuple[str, ...]:
    """The TF frames the engine's ``frame`` and ``object`` nodes read now (as bound).

    A held object reads none.
    """
    return tuple(sorted({
        b.source for b in engine.graph.bindings().values()
        if b.type in ("frame", "object") and b.current == b.source
    }))


def behavior_person_parts(engine: MotionEngine) -> frozenset[str]:
    """The person parts the engine can use: its person nodes' and the reference parts.

    The reference parts choose the nearest person
    (:data:`~motion_graph.graph.inputs.REFERENCE_PARTS`). The node reads only these frames
    of each person from TF: a tracker publishes 15 or more parts per person, and each
    lookup costs tens of µs per tick.
    """
    graph = engine.graph
    used = set()
    for spec in engine.behavior.graph.nodes:
        node = graph.node(spec.name)
        if isinstance(node, PersonNode):
            used.add(node.part)
    return frozenset(used | set(REFERENCE_PARTS))


def conflict_above(buf: FrameBuffer, frame: str, conflicts: dict[str, tuple[str, ...]]) -> bool:
    """Whether ``frame`` or one of its ancestors has a parent conflict."""
    f: str | None = frame
    for _ in range(MAX_PARENT_WALK):
        if f is None:
            return False
        if f in conflicts:
            return True
        f = buf.parent(f)
    return False


def transform_pose(transform: StampedTransform) -> Pose:
    """A looked-up transform as a (writable) pose."""
    return Pose(transform.p, transform.R)  # Pose copies them

"""Which tracked person a ``person`` node reads: an id, or a rule evaluated every tick.

A ``person`` node's ``person`` setting (or its run-time binding, :mod:`.bindings`) is a
person id or one of the :data:`RULES`:

* ``nearest``: the person horizontally closest to the character (:func:`nearest_person`);
* ``recent``: the person who appeared last, i.e. whose tracking started most recently (a
  newcomer); who appeared when is remembered from tick to tick (:class:`PersonChooser`);
* ``engaged``: the nearest of the people whose ROS4HRI engagement level
  (``GraphInputs.engagement``) is :data:`ENGAGED`;
* ``chosen``: the person an agent chose (``GraphInputs.chosen_person``), shared by every
  node bound to it, so one choice moves head, gaze and hand targets together.

Only people with a fresh *reference part* (``body``, else ``head``; see
:data:`REFERENCE_PARTS`) are candidates of the rules, so every node of a graph that uses
the same rule picks the same person, whatever part it reads. Ties go to the smallest id.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from motion_graph.graph.values import GraphInputs, StampedPose

NEAREST = "nearest"
"""The rule that picks the tracked person closest to the character."""
RECENT = "recent"
"""The rule that picks the person who appeared most recently."""
ENGAGED_RULE = "engaged"
"""The rule that picks the nearest engaged person."""
CHOSEN = "chosen"
"""The rule that follows the person an agent chose."""
RULES: tuple[str, ...] = (NEAREST, RECENT, ENGAGED_RULE, CHOSEN)
"""Every person-selection rule; any other value of a ``person`` setting is a person id."""

ENGAGED = 3
"""``hri_msgs/EngagementLevel.ENGAGED``: the person is fully engaged with the robot."""

REFERENCE_PARTS: tuple[str, ...] = ("body", "head")
"""Parts that place a person for the rules, in order of preference."""

People = Mapping[str, Mapping[str, StampedPose]]
"""Person id -> part name -> pose in the world frame and stamp."""


def reference_pose(parts: Mapping[str, StampedPose], t_s: float,
                   timeout_s: float) -> StampedPose | None:
    """The person's fresh ``body`` pose, else their fresh ``head`` pose, else None."""
    for name in REFERENCE_PARTS:
        ref = parts.get(name)
        if ref is not None and t_s - ref.stamp_s <= timeout_s:
            return ref
    return None


def nearest_person(people: People, t_s: float, timeout_s: float,
                   among: Mapping[str, object] | None = None) -> str | None:
    """Id of the tracked person horizontally closest to the character.

    The character's base is at the world origin, so the distance is ``hypot(x, y)`` of the
    person's ``body`` pose, or of the ``head`` pose when ``body`` is missing or stale. People
    with neither fresh are not candidates. Ties go to the smallest id, so the choice is
    deterministic. Choosing by body/head only (not by the part a node asks for) makes every
    ``nearest`` node of a graph pick the same person.

    Args:
        people: Person id -> part name -> pose in the world frame and stamp.
        t_s: Current time [s].
        timeout_s: Poses older than this are stale [s].
        among: Only these ids are candidates (None: everybody).

    Returns:
        The person id, or None when nobody is tracked.
    """
    best: str | None = None
    best_d2 = math.inf
    for pid, parts in people.items():
        if among is not None and pid not in among:
            continue
        ref = reference_pose(parts, t_s, timeout_s)
        if ref is None:
            continue
        x, y, _z = ref.pose.p.tolist()
        d2 = x * x + y * y
        if d2 < best_d2 or (d2 == best_d2 and best is not None and pid < best):
            best, best_d2 = pid, d2
    return best


def most_recent_person(people: People, first_seen_s: Mapping[str, float], t_s: float,
                       timeout_s: float) -> str | None:
    """Id of the fresh person whose tracking started last (ties: the smallest id).

    Args:
        people: As for :func:`nearest_person`.
        first_seen_s: Person id -> when they appeared [s].
        t_s: Current time [s].
        timeout_s: Poses older than this are stale [s].
    """
    best: str | None = None
    best_t = -math.inf
    for pid, parts in people.items():
        if reference_pose(parts, t_s, timeout_s) is None:
            continue
        t0 = first_seen_s.get(pid, t_s)
        if t0 > best_t or (t0 == best_t and best is not None and pid < best):
            best, best_t = pid, t0
    return best


_UNKNOWN = object()
"""Marks a choice not made yet this tick."""


class PersonChooser:
    """The rules' choices of one tick, shared by the ``person`` nodes of a graph.

    :class:`~motion_graph.graph.graph.TargetGraph` calls :meth:`begin` at the start of every
    evaluation: it forgets the last tick's choices (each rule is then searched at most once
    per tick and ``timeout_s``, not once per node) and updates when each person appeared.
    """

    __slots__ = ("_first_seen", "_results")

    def __init__(self) -> None:
        self._results: dict[tuple[str, float], str | None] = {}
        self._first_seen: dict[str, float] = {}

    @property
    def first_seen_s(self) -> Mapping[str, float]:
        """Person id -> when the person appeared [s] (people currently in the inputs)."""
        return self._first_seen

    def begin(self, inputs: GraphInputs, t_s: float) -> None:
        """Start a tick: forget the choices; note who appeared, forget who left."""
        self._results.clear()
        people, seen = inputs.people, self._first_seen
        if len(seen) != len(people) or any(pid not in seen for pid in people):
            for pid in [p for p in seen if p not in people]:
                del seen[pid]
            for pid in people:
                seen.setdefault(pid, t_s)

    def reset(self) -> None:
        """Forget everything (the graph restarts)."""
        self._results.clear()
        self._first_seen.clear()

    def choose(self, rule: str, inputs: GraphInputs, t_s: float,
               timeout_s: float) -> str | None:
        """The person ``rule`` (one of :data:`RULES`) picks this tick, or None."""
        key = (rule, timeout_s)
        pid = self._results.get(key, _UNKNOWN)
        if pid is not _UNKNOWN:
            return pid  # type: ignore[return-value]
        people = inputs.people
        if rule == NEAREST:
            pid = nearest_person(people, t_s, timeout_s)
        elif rule == RECENT:
            pid = most_recent_person(people, self._first_seen, t_s, timeout_s)
        elif rule == ENGAGED_RULE:
            engaged = {p: 1 for p, level in inputs.engagement.items() if level == ENGAGED}
            pid = nearest_person(people, t_s, timeout_s, among=engaged) if engaged else None
        else:  # CHOSEN
            pid = inputs.chosen_person
        self._results[key] = pid
        return pid

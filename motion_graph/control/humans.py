"""Who is there according to a ROS4HRI (REP-155) tracker: bodies, persons, engagement.

A skeleton tracker publishes the ids of the bodies it tracks on ``/humans/bodies/tracked``
and their parts as TF frames ``<part>_<bodyID>``; a person manager publishes the persons on
``/humans/persons/tracked``, which body each one has (``/humans/persons/<id>/body_id``),
their engagement (``.../engagement_status``) and a frame ``person_<personID>`` near the head.
The ROS layer (``ros/hri_input.py``) feeds those messages into a :class:`TrackedHumans`;
:meth:`TrackedHumans.people` then turns the body frames a
:class:`~motion_graph.control.frame_inputs.FrameInputs` found into the people the graph sees:

* until a list of tracked bodies arrived, every body with frames counts (a tracker that
  publishes only TF frames, e.g. ``person_sim`` without the list); once one did, only the
  bodies it lists do (frames of a body the tracker dropped may linger on TF);
* while a person manager reports persons, people are the persons: a tracked person with a
  body gets that body's parts under the *person* id (persons are permanent, bodies are not),
  one without a body its ``person_<id>`` frame as its ``head``; bodies no person claims stay
  under their body id;
* engagement levels are by person id (``GraphInputs.engagement``).

Every table is bounded: ids come from outside.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping

from motion_graph.graph import StampedPose

MAX_IDS = 256
"""Most ids of each kind kept (an id list longer than this is cut)."""

PersonFrameLookup = Callable[[str], StampedPose | None]
"""``lookup(person_id)``: the pose of frame ``person_<person_id>`` in the world, or None."""


class TrackedHumans:
    """The ROS4HRI view of who is there (see the module docstring).

    Attributes:
        bodies: The tracked body ids (None until a list arrived: every body counts).
        persons: Tracked person id -> its body id ("" while it has none), None until a list
            of tracked persons arrived.
        engagement: Person id -> engagement level (``hri_msgs/EngagementLevel``).
    """

    def __init__(self) -> None:
        self.bodies: frozenset[str] | None = None
        self.persons: dict[str, str] | None = None
        self.engagement: dict[str, int] = {}
        self._body_of: dict[str, str] = {}

    def set_bodies(self, ids: Iterable[str]) -> None:
        """The list of tracked bodies (``/humans/bodies/tracked``)."""
        self.bodies = frozenset(list(ids)[:MAX_IDS])

    def set_persons(self, ids: Iterable[str]) -> None:
        """The list of tracked persons (``/humans/persons/tracked``)."""
        keep = list(dict.fromkeys(ids))[:MAX_IDS]
        self.persons = {pid: self._body_of.get(pid, "") for pid in keep}
        for table in (self._body_of, self.engagement):
            for pid in [p for p in table if p not in self.persons]:
                del table[pid]

    def set_body_of(self, person_id: str, body_id: str) -> None:
        """Which body a person has ("" for none; ``/humans/persons/<id>/body_id``)."""
        if self.persons is not None and person_id not in self.persons:
            return  # not (or no longer) tracked
        if person_id not in self._body_of and len(self._body_of) >= MAX_IDS:
            return
        self._body_of[person_id] = body_id
        if self.persons is not None:
            self.persons[person_id] = body_id

    def set_engagement(self, person_id: str, level: int) -> None:
        """A person's engagement level (``/humans/persons/<id>/engagement_status``)."""
        if self.persons is not None and person_id not in self.persons:
            return
        if person_id in self.engagement or len(self.engagement) < MAX_IDS:
            self.engagement[person_id] = int(level)

    def people(self, by_body: Mapping[str, dict[str, StampedPose]],
               person_frame: PersonFrameLookup) -> dict[str, dict[str, StampedPose]]:
        """The people the graph sees, from the body parts found on TF (by body id).

        Args:
            by_body: Body id -> part name -> pose (from the ``<part>_<bodyID>`` frames).
            person_frame: Looks up ``person_<id>`` frames (for persons without a body).
        """
        bodies = self.bodies
        if bodies is not None:
            by_body = {bid: parts for bid, parts in by_body.items() if bid in bodies}
        persons = self.persons
        if persons is None:
            return dict(by_body)
        out: dict[str, dict[str, StampedPose]] = {}
        claimed: set[str] = set()
        for pid, bid in persons.items():
            parts = by_body.get(bid) if bid else None
            if parts is not None:
                out[pid] = parts
                claimed.add(bid)
                continue
            head = person_frame(pid)
            if head is not None:
                out[pid] = {"head": head}
        for bid, parts in by_body.items():
            if bid not in claimed and bid not in out:
                out[bid] = parts
        return out

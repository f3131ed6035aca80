"""The motion node's ROS4HRI (REP-155) inputs: tracked bodies, persons and engagement.

What a ROS4HRI pipeline publishes, as its trackers do, into a
:class:`~motion_graph.control.humans.TrackedHumans` that the frame inputs consult:

* ``/humans/bodies/tracked`` (``hri_msgs/IdsList``): only these bodies' frames count;
* ``/humans/persons/tracked`` (``hri_msgs/IdsList``): the persons; for each one,
  ``/humans/persons/<id>/body_id`` (``std_msgs/String``, latched) says which body it has and
  ``/humans/persons/<id>/engagement_status`` (``hri_msgs/EngagementLevel``) how engaged it is.
  These per-person subscriptions are made when a person appears and destroyed when it leaves
  (at most :data:`MAX_PERSONS`).

Nothing is needed for a tracker that publishes only REP-155 TF frames: until a list arrives,
every body with frames counts. Updates take the node's lock (the control tick reads them).
Bad ids are refused and counted (:attr:`HriInput.rejected`).
"""

from __future__ import annotations

import threading
from typing import Any

from rclpy.node import Node
from rclpy.subscription import Subscription
from std_msgs.msg import String

from motion_graph.control.humans import MAX_IDS, TrackedHumans
from motion_graph.ros import qos
from motion_graph.ros.conversions import (
    ENGAGEMENT_TYPE,
    TRACKED_BODIES_TOPIC,
    TRACKED_IDS_TYPE,
    TRACKED_PERSONS_TOPIC,
    MessageError,
    engagement_from_msg,
    person_topic,
    tracked_ids_from_msg,
)

MAX_PERSONS = 32
"""Most persons whose ``body_id`` and engagement are subscribed to (ids come from outside)."""


class HriInput:
    """ROS4HRI subscriptions of the motion node (see the module docstring).

    Args:
        node: The node that subscribes (its executor delivers the messages).
        humans: Where what they say goes.
        lock: Held while ``humans`` is updated (the control tick's lock).

    Attributes:
        rejected: Messages refused (a bad id, a level out of range).
    """

    def __init__(self, node: Node, humans: TrackedHumans, lock: threading.RLock) -> None:
        self.node = node
        self.humans = humans
        self.lock = lock
        self.rejected = 0
        self._per_person: dict[str, list[Subscription[Any]]] = {}
        self._subs: list[Subscription[Any]] = [
            node.create_subscription(TRACKED_IDS_TYPE, TRACKED_BODIES_TOPIC, self._on_bodies,
                                     qos.EVENTS),
            node.create_subscription(TRACKED_IDS_TYPE, TRACKED_PERSONS_TOPIC, self._on_persons,
                                     qos.EVENTS),
        ]

    def destroy(self) -> None:
        """Destroy every subscription."""
        for sub in self._subs:
            self.node.destroy_subscription(sub)
        for pid in list(self._per_person):
            self._drop_person(pid)
        self._subs = []

    def _ids(self, msg: object, topic: str) -> tuple[str, ...] | None:
        try:
            return tracked_ids_from_msg(msg)
        except MessageError as exc:
            self.rejected += 1
            self.node.get_logger().warning(f"{topic} rejected: {exc}", throttle_duration_sec=5.0)
            return None

    def _on_bodies(self, msg: object) -> None:
        ids = self._ids(msg, TRACKED_BODIES_TOPIC)
        # A tracker repeats the list at its frame rate: the control tick's lock only when it
        # changed (a callback of the executor, at normal priority, must not hold the lock
        # the real-time tick waits for while another process preempts it)
        if ids is not None and self.humans.bodies != frozenset(ids[:MAX_IDS]):
            with self.lock:
                self.humans.set_bodies(ids)

    def _on_persons(self, msg: object) -> None:
        ids = self._ids(msg, TRACKED_PERSONS_TOPIC)
        if ids is None:
            return
        known = self.humans.persons
        if known is not None and list(known) == list(dict.fromkeys(ids))[:MAX_IDS]:
            return  # the same list again (see _on_bodies)
        with self.lock:
            self.humans.set_persons(ids)
        for pid in [p for p in self._per_person if p not in ids]:
            self._drop_person(pid)
        for pid in ids:
            if pid not in self._per_person and len(self._per_person) < MAX_PERSONS:
                self._add_person(pid)

    def _add_person(self, pid: str) -> None:
        node = self.node
        subs = [node.create_subscription(
            String, person_topic(pid, "body_id"),
            lambda msg, pid=pid: self._on_body_id(pid, msg), qos.LATCHED)]
        if ENGAGEMENT_TYPE is not None:
            subs.append(node.create_subscription(
                ENGAGEMENT_TYPE, person_topic(pid, "engagement_status"),
                lambda msg, pid=pid: self._on_engagement(pid, msg), qos.EVENTS))
        self._per_person[pid] = subs

    def _drop_person(self, pid: str) -> None:
        for sub in self._per_person.pop(pid, []):
            self.node.destroy_subscription(sub)

    def _on_body_id(self, pid: str, msg: String) -> None:
        body = msg.data.strip()
        if body and not all(c.isalnum() or c == "_" for c in body):
            self.rejected += 1
            return
        with self.lock:
            self.humans.set_body_of(pid, body)

    def _on_engagement(self, pid: str, msg: object) -> None:
        try:
            level = engagement_from_msg(msg)
        except MessageError as exc:
            self.rejected += 1
            self.node.get_logger().warning(f"engagement of {pid} rejected: {exc}",
                                           throttle_duration_sec=5.0)
            return
        with self.lock:
            self.humans.set_engagement(pid, level)

"""TF in and out without tf2_ros, with tf2_ros's topics and QoS.

A listener feeding a :class:`~motion_graph.tf.FrameBuffer`, and two broadcasters:

* :class:`TfListener` subscribes ``/tf`` and ``/tf_static`` (``tf2_msgs/msg/TFMessage``),
  validates every transform with :func:`~motion_graph.ros.conversions.transform_msg_to_pose`
  and stores it in the buffer. A bad transform is counted and reported to ``on_rejected``;
  the callback never raises (an exception in a subscription callback would stop the node's
  executor). Given ``reads`` (which frames its user reads), it stores only the dynamic
  transforms into those frames and into the frames above them (learned from the parents
  of what it stores); a tracker's other parts cost a byte comparison each.
* :class:`TfBroadcaster` publishes on ``/tf``.
* :class:`StaticTfBroadcaster` publishes on ``/tf_static``, latched. Like tf2_ros's static
  broadcaster it keeps every transform it was given (one per child frame, the newest wins)
  and republishes all of them in one message each time, so a late subscriber gets the whole
  set from the single latched message.

All three take the node they live on and create their handles in the constructor; a
lifecycle node creates them in ``on_configure`` and calls :meth:`destroy` in ``on_cleanup``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any, Protocol

from geometry_msgs.msg import TransformStamped
from rclpy.callback_groups import CallbackGroup
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.subscription import Subscription
from tf2_msgs.msg import TFMessage

from motion_graph.ros import qos
from motion_graph.ros.cdr import Key, ScannedTransform, TfLayouts, newest_per_pair, scan_tf_cdr
from motion_graph.ros.conversions import (
    QUAT_NORM_TOLERANCE,
    MessageError,
    transform_msg_to_pose,
)

__all__ = ["TF_STATIC_TOPIC", "TF_TOPIC", "ScannedTransform", "StaticTfBroadcaster",
           "TfBroadcaster", "TfListener", "TfListenerCounters", "TransformSink", "scan_tf_cdr"]

TF_TOPIC = "/tf"
TF_STATIC_TOPIC = "/tf_static"


class TransformSink(Protocol):
    """What the listener feeds: :meth:`motion_graph.tf.FrameBuffer.set_transform`."""

    def set_transform(
        self,
        parent: str,
        child: str,
        p: tuple[float, float, float],
        q_xyzw: tuple[float, float, float, float],
        stamp_s: float,
        static: bool = False,
        authority: str = "",
    ) -> bool:
        """Store ``T_parent_from_child``; return False when refused (bad or old data)."""
        ...


@dataclass
class TfListenerCounters:
    """What the listener did with the transforms it received.

    Attributes:
        messages: TFMessages received (both topics).
        transforms: Transforms in them that were handled.
        superseded: Transforms not handled because :meth:`TfListener.drain` took a newer one
            of the same pair in the same call.
        older: Transforms (stored or superseded) older than one received before them for
            the same pair by at most the buffer's ``jump_back_reset_s``: time went back
            (only counted by :meth:`TfListener.drain`).
        stored: Transforms the buffer stored.
        invalid: Transforms rejected by the message validation (NaN, bad quaternion,
            empty or equal frame names).
        refused: Valid transforms the buffer did not store (its own rejection, or an old or
            repeated stamp; see the buffer's counters for which).
        errors: Unexpected exceptions caught in the callback (a bug; should stay 0).
        skipped: Dynamic transforms into frames the user does not read (see ``reads`` of
            :class:`TfListener`), not stored.
    """

    messages: int = 0
    transforms: int = 0
    superseded: int = 0
    older: int = 0
    stored: int = 0
    invalid: int = 0
    refused: int = 0
    errors: int = 0
    skipped: int = 0


RejectedCallback = Callable[[TransformStamped, str], None]
"""Called with the refused transform and the reason (never raises into the listener)."""


class TfListener:
    """Feeds ``/tf`` and ``/tf_static`` into a frame buffer.

    Args:
        node: The node to create the subscriptions on.
        buffer: A :class:`~motion_graph.tf.FrameBuffer` (or anything with its
            ``set_transform``).
        on_rejected: Called with ``(transform, reason)`` for each transform that was invalid
            or not stored; exceptions it raises are caught and counted.
        callback_group: Callback group of the subscriptions (default: the node's).
        tf_topic: Topic of the dynamic transforms.
        tf_static_topic: Topic of the static transforms.
        reads: Whether the user reads a frame (by name); None: every frame. Dynamic
            transforms are stored only into frames it reads and into the frames above them:
            the parent of a stored transform is read from then on (from its next message),
            so a chain up to the root fills in within a message per level. Static
            transforms are always stored (they are sent once). Call :meth:`reads_changed`
            when its answers change.
    """

    def __init__(
        self,
        node: Node,
        buffer: TransformSink,
        on_rejected: RejectedCallback | None = None,
        *,
        callback_group: CallbackGroup | None = None,
        tf_topic: str = TF_TOPIC,
        tf_static_topic: str = TF_STATIC_TOPIC,
        reads: Callable[[str], bool] | None = None,
    ) -> None:
        self._node = node
        self._reads = reads
        self._read: dict[str, bool] = {}  # child frame as sent -> stored
        self._parents: set[str] = set()  # frames above a read one, learned
        self._layouts = {False: TfLayouts(), True: TfLayouts()}  # per topic: static or not
        self.buffer = buffer
        self.on_rejected = on_rejected
        self.counters = TfListenerCounters()
        self.last_rejection = ""
        self._newest_ns: dict[tuple[str, str], int] = {}  # per pair, as drain() saw them
        self._tf_topic = tf_topic
        self._tf_static_topic = tf_static_topic
        self._sub_tf: Subscription[Any] | None = node.create_subscription(
            TFMessage,
            tf_topic,
            lambda msg: self._on_message(msg, static=False, authority=tf_topic),
            qos.TF,
            callback_group=callback_group,
        )
        self._sub_static: Subscription[Any] | None = node.create_subscription(
            TFMessage,
            tf_static_topic,
            lambda msg: self._on_message(msg, static=True, authority=tf_static_topic),
            qos.TF_STATIC_LISTENER,
            callback_group=callback_group,
        )

    def drain(self, limit: int = 200) -> int:
        """Take every message already waiting on both topics and store it, without an executor.

        For a listener on a node that is not spun (the motion node polls its own once per
        control tick), or whose executor is busy: the buffer then holds the newest transforms
        instead of ones queued behind them. Messages are taken serialized and only scanned
        (:func:`~motion_graph.ros.cdr.newest_per_pair`, with the layouts of earlier messages
        remembered); of the transforms taken in one call only the newest of each
        ``(parent, child)`` pair the user reads is decoded and stored (the older ones would
        be superseded at once), so a fast publisher that filled the queue costs little.
        Returns how many messages were taken (at most ``limit`` per topic).
        """
        n = 0
        for sub, static, authority in ((self._sub_static, True, self._tf_static_topic),
                                       (self._sub_tf, False, self._tf_topic)):
            if sub is None:
                continue
            raws: list[bytes] = []
            with sub.handle:
                while len(raws) < limit:
                    taken = sub.handle.take_message(TFMessage, True)
                    if taken is None:
                        break
                    raws.append(taken[0])
            n += len(raws)
            self.counters.messages += len(raws)
            if not raws:
                continue
            keep = None if static or self._reads is None else self._keeps
            kept = newest_per_pair(raws, self._layouts[static], keep)
            self.counters.skipped += kept.skipped
            self.counters.superseded += kept.total - kept.skipped - len(kept.transforms)
            self._count_older(kept.stamps)
            for t in kept.transforms:
                self.counters.transforms += 1
                try:
                    if isinstance(t, ScannedTransform):
                        self._store_scanned(t, static, authority)
                    else:
                        self._store(t, static, authority)
                except Exception as exc:  # a bug: count it, keep the caller alive
                    self.counters.errors += 1
                    self._reject(t if isinstance(t, TransformStamped) else t.to_msg(),
                                 f"internal error: {type(exc).__name__}: {exc}")
        return n

    def reads_changed(self) -> None:
        """``reads`` answers differently now (its user reads other frames): ask it again.

        The frames learned as parents stay read (a few more transforms stored at most).
        """
        self._read.clear()
        for layouts in self._layouts.values():
            layouts.keep_changed()

    def _keeps(self, key: Key) -> bool:
        """Whether a dynamic transform ``(parent, child)`` (names as sent) is stored."""
        child = key[1]
        read = self._read.get(child)
        if read is None:
            name = child[1:] if child.startswith("/") else child
            read = self._reads is None or name in self._parents or self._reads(name)
            if len(self._read) < 10_000:  # frame names come from outside: bounded
                self._read[child] = read
        return read

    def _learn_parent(self, parent: str) -> None:
        """A stored transform hangs below ``parent``: read that frame's transforms too."""
        if (self._reads is None or parent in self._parents or self._reads(parent)
                or len(self._parents) >= 10_000):
            return
        self._parents.add(parent)
        self._read.pop(parent, None)
        self._read.pop("/" + parent, None)
        for layouts in self._layouts.values():
            layouts.keep_changed()

    def _count_older(self, stamps: list[list[tuple[tuple[str, str], int]]]) -> None:
        """Count the transforms older than one received before them for the same pair.

        The rule of the buffer, applied to every message (not only to the newest per pair
        that a drain stores): older by at most its ``jump_back_reset_s`` is counted (the
        buffer inserts it in stamp order); older by more restarts the pair's clock.
        """
        reset_ns = getattr(self.buffer, "jump_back_reset_s", math.inf) * 1e9
        newest = self._newest_ns
        c = self.counters
        for message in stamps:
            for key, ns in message:
                have = newest.get(key)
                if have is None or ns >= have or have - ns > reset_ns:
                    newest[key] = ns
                else:
                    c.older += 1
        if len(newest) > 10_000:  # bounded memory under a flood of frame names
            newest.clear()

    def _store_scanned(self, t: ScannedTransform, static: bool, authority: str) -> None:
        """:meth:`_store` for a scanned transform: the same checks, on plain floats."""
        parent, child = t.parent.lstrip("/"), t.child.lstrip("/")
        x, y, z, qx, qy, qz, qw = t.values
        reason = ""
        if not parent or not child:
            reason = f"transform with empty frame name (parent {parent!r}, child {child!r})"
        elif parent == child:
            reason = f"transform from frame {parent!r} to itself"
        elif not all(math.isfinite(v) for v in t.values):
            reason = f"{parent}->{child} has a NaN or inf: {list(t.values)}"
        else:
            n = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
            if abs(n - 1.0) > QUAT_NORM_TOLERANCE:
                reason = (f"rotation of {parent}->{child} is not a unit quaternion "
                          f"(norm {n:.6g}); expected norm 1")
        if reason:
            self.counters.invalid += 1
            self._reject(t.to_msg(), reason)
            return
        ok = self.buffer.set_transform(
            parent, child, (x, y, z), (qx / n, qy / n, qz / n, qw / n),
            float(t.sec) + 1e-9 * float(t.nanosec), static, authority)
        if ok:
            self.counters.stored += 1
            self._learn_parent(parent)
        else:
            self.counters.refused += 1
            self._reject(t.to_msg(),
                         str(getattr(self.buffer, "last_rejection", "") or "refused"))

    def _on_message(
        self, msg: TFMessage, *, static: bool, authority: str, count: bool = True,
    ) -> None:
        c = self.counters
        if count:
            c.messages += 1
        for t in msg.transforms:
            if not static and self._reads is not None and not self._keeps(
                    (t.header.frame_id, t.child_frame_id)):
                c.skipped += 1
                continue
            c.transforms += 1
            try:
                self._store(t, static, authority)
            except Exception as exc:  # never let a bad message stop the executor
                c.errors += 1
                self._reject(t, f"internal error: {type(exc).__name__}: {exc}")

    def _store(self, t: TransformStamped, static: bool, authority: str) -> None:
        try:
            parent, child, pose, stamp_s = transform_msg_to_pose(t)
        except MessageError as exc:
            self.counters.invalid += 1
            self._reject(t, str(exc))
            return
        r = t.transform.rotation
        n = math.sqrt(r.x * r.x + r.y * r.y + r.z * r.z + r.w * r.w)  # > 0: validated
        ok = self.buffer.set_transform(
            parent,
            child,
            (float(pose.p[0]), float(pose.p[1]), float(pose.p[2])),
            (r.x / n, r.y / n, r.z / n, r.w / n),
            stamp_s,
            static,
            authority,
        )
        if ok:
            self.counters.stored += 1
            self._learn_parent(parent)
        else:
            self.counters.refused += 1
            self._reject(t, str(getattr(self.buffer, "last_rejection", "") or "refused"))

    def _reject(self, t: TransformStamped, reason: str) -> None:
        self.last_rejection = reason
        if self.on_rejected is None:
            return
        try:
            self.on_rejected(t, reason)
        except Exception:
            self.counters.errors += 1

    def destroy(self) -> None:
        """Destroy the subscriptions (the listener stops receiving)."""
        for sub in (self._sub_tf, self._sub_static):
            if sub is not None:
                self._node.destroy_subscription(sub)
        self._sub_tf = None
        self._sub_static = None


def _as_list(transforms: TransformStamped | Iterable[TransformStamped]) -> list[TransformStamped]:
    if isinstance(transforms, TransformStamped):
        return [transforms]
    return list(transforms)


class TfBroadcaster:
    """Publishes transforms on ``/tf`` (tf2_ros ``TransformBroadcaster``).

    Args:
        node: The node to create the publisher on.
        topic: Topic (default ``/tf``).
    """

    def __init__(self, node: Node, topic: str = TF_TOPIC) -> None:
        self._node = node
        self._pub: Publisher[Any] | None = node.create_publisher(TFMessage, topic, qos.TF)

    def send_transform(self, transforms: TransformStamped | Iterable[TransformStamped]) -> None:
        """Publish one transform or several in one message."""
        if self._pub is None:
            return
        self._pub.publish(TFMessage(transforms=_as_list(transforms)))

    def send_serialized(self, data: bytes) -> None:
        """Publish a serialized TFMessage (e.g. from :class:`~motion_graph.ros.cdr.TfWriter`)."""
        if self._pub is not None:
            self._pub.publish(data)

    def destroy(self) -> None:
        """Destroy the publisher."""
        if self._pub is not None:
            self._node.destroy_publisher(self._pub)
        self._pub = None


class StaticTfBroadcaster:
    """Publishes latched transforms on ``/tf_static`` (tf2_ros ``StaticTransformBroadcaster``).

    Every transform sent is kept (one per child frame; a new one for the same child replaces
    it) and the whole set is republished in one message, so the single latched message a late
    subscriber receives holds all of them.

    Args:
        node: The node to create the publisher on.
        topic: Topic (default ``/tf_static``).
    """

    def __init__(self, node: Node, topic: str = TF_STATIC_TOPIC) -> None:
        self._node = node
        self._pub: Publisher[Any] | None = node.create_publisher(
            TFMessage, topic, qos.TF_STATIC_BROADCASTER)
        self._transforms: dict[str, TransformStamped] = {}

    @property
    def transforms(self) -> tuple[TransformStamped, ...]:
        """Every transform currently published, in the order first sent."""
        return tuple(self._transforms.values())

    def send_transform(self, transforms: TransformStamped | Iterable[TransformStamped]) -> None:
        """Add (or replace, by child frame) transforms and republish the whole set."""
        for t in _as_list(transforms):
            self._transforms[t.child_frame_id] = t
        if self._pub is not None:
            self._pub.publish(TFMessage(transforms=list(self._transforms.values())))

    def destroy(self) -> None:
        """Destroy the publisher (the latched transforms disappear with it)."""
        if self._pub is not None:
            self._node.destroy_publisher(self._pub)
        self._pub = None

"""Serialized messages read and written without rclpy's Python message objects.

Converting a Python message to its wire form (or back) makes one Python object per field,
nested message and string: a ``JointState`` of 18 joints costs ~20 µs to publish that way,
a ``TFMessage`` of a tracked person ~10 µs per transform to read. The motion node's control
tick handles such messages hundreds of times a second, so it works on the serialized bytes
(little-endian CDR, what every ROS 2 middleware sends) instead:

* :func:`scan_tf_cdr` reads a ``tf2_msgs/TFMessage``; :func:`newest_per_pair` coalesces a
  backlog of them to the newest transform of each frame pair, reading only the stamps of
  messages whose layout (frames, in order) it has seen before (:class:`TfLayouts`) and only
  the transforms a ``keep`` predicate wants;
* :class:`JointStateWriter`, :class:`TfWriter` and :class:`MarkerArrayWriter` build a
  message once (names, frame ids, colours) and then only overwrite the stamps and the
  numbers in place; ``Publisher.publish`` takes the bytes as they are.

What rclpy would make of the bytes is checked in ``test/test_ros_cdr.py`` (round trips
through ``rclpy.serialization``).
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import TransformStamped
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from tf2_msgs.msg import TFMessage

from motion_graph.ros.conversions import target_markers

_CDR_LE = (b"\x00\x01", b"\x00\x03")  # CDR / PL_CDR, little endian (XCDR1)
_U32 = struct.Struct("<I")
_TIME = struct.Struct("<iI")
_SEVEN_DOUBLES = struct.Struct("<7d")
_THREE_DOUBLES = struct.Struct("<3d")

Key = tuple[str, str]
"""A transform's ``(parent, child)`` frame names, as sent."""


@dataclass(frozen=True)
class ScannedTransform:
    """One transform of a serialized TFMessage, as :func:`scan_tf_cdr` read it."""

    parent: str
    child: str
    sec: int
    nanosec: int
    values: tuple[float, ...]
    """Translation x, y, z and rotation x, y, z, w."""

    def to_msg(self) -> TransformStamped:
        """The transform as a message (not validated: the listener does that)."""
        t = TransformStamped()
        t.header.frame_id = self.parent
        t.child_frame_id = self.child
        t.header.stamp.sec = self.sec
        t.header.stamp.nanosec = self.nanosec
        tr, rot = t.transform.translation, t.transform.rotation
        tr.x, tr.y, tr.z, rot.x, rot.y, rot.z, rot.w = self.values
        return t


def scan_tf_cdr(
    data: bytes, layout: list[tuple[int, int]] | None = None,
) -> list[ScannedTransform] | None:
    """Read a serialized ``tf2_msgs/TFMessage`` (little-endian CDR) without rclpy.

    About ten times faster than ``rclpy.serialization.deserialize_message``, which builds a
    Python message object per transform. Returns None when the data is not little-endian
    plain CDR or does not parse (the caller then deserializes it the usual way).

    Args:
        data: The serialized message.
        layout: If given, receives the byte ranges ``(start, end)`` of ``data`` that are
            neither a stamp nor a number (header, count, frame names, padding): two messages
            of the same length equal on these ranges hold the same frames in the same order.
            Range ``2 k`` ends at transform ``k``'s stamp, range ``2 k + 1`` at its numbers.
    """
    if len(data) < 8 or data[:2] not in _CDR_LE:
        return None
    body = memoryview(data)[4:]
    size = len(body)
    try:
        (count,) = _U32.unpack_from(body, 0)
        off = 4
        out = []
        spans = []
        fixed_from = -4  # offsets in data are 4 more than in body
        for _ in range(count):
            off = (off + 3) & ~3
            spans.append((fixed_from + 4, off + 4))
            sec, nanosec = _TIME.unpack_from(body, off)
            off += 8
            fixed_from = off
            names = []
            for _k in range(2):
                off = (off + 3) & ~3
                (n,) = _U32.unpack_from(body, off)
                off += 4
                if n < 1 or off + n > size or body[off + n - 1] != 0:
                    return None
                names.append(bytes(body[off:off + n - 1]).decode("utf-8"))
                off += n
            off = (off + 7) & ~7
            spans.append((fixed_from + 4, off + 4))
            values = _SEVEN_DOUBLES.unpack_from(body, off)
            off += 56
            fixed_from = off
            out.append(ScannedTransform(names[0], names[1], sec, nanosec, values))
    except (struct.error, UnicodeDecodeError):
        return None
    if off > size:
        return None
    if layout is not None:
        layout.extend(spans)
        layout.append((fixed_from + 4, len(data)))
    return out


@dataclass
class _Layout:
    """The frames of a TFMessage layout, where its stamps and numbers are, what is read."""

    size: int
    fixed: list[tuple[int, int, bytes]]
    """``(start, end, bytes)`` of the header and every name block."""
    stamp_at: list[int]
    values_at: list[int]
    keys: list[Key]
    kept: list[int] = field(default_factory=list)
    """Indices of the transforms ``keep`` wants, newest first, valid for ``kept_version``."""
    kept_version: int = -1


class TfLayouts:
    """The message layouts :func:`newest_per_pair` has seen, kept from one call to the next.

    A tracker sends the same frames in the same order in every message; once its layout is
    known, a message costs a length check, a few byte comparisons and one unpack per stamp.
    At most ``limit`` layouts are kept (the most recently used), so messages with ever new
    frame lists cannot grow it.
    """

    def __init__(self, limit: int = 8) -> None:
        self.limit = limit
        self.version = 0
        """Bumped by :meth:`keep_changed`: which transforms are read is worked out again."""
        self._layouts: list[_Layout] = []

    def keep_changed(self) -> None:
        """The ``keep`` predicate now answers differently (a frame became interesting)."""
        self.version += 1

    def match(self, raw: bytes) -> _Layout | None:
        """The known layout of ``raw`` (moved to the front), or None."""
        size = len(raw)
        layouts = self._layouts
        for i, lay in enumerate(layouts):
            if size == lay.size and all(raw[a:b] == ref for a, b, ref in lay.fixed):
                if i:
                    layouts.insert(0, layouts.pop(i))
                return lay
        return None

    def add(self, raw: bytes, spans: list[tuple[int, int]],
            scanned: list[ScannedTransform]) -> None:
        """Remember the layout of ``raw`` (as :func:`scan_tf_cdr` read it)."""
        # The structure is fixed by the header (count) and the name blocks (lengths and
        # names); padding between the numbers and the next stamp does not matter.
        fixed = [spans[0], *spans[1:-1:2]]
        self._layouts.insert(0, _Layout(
            len(raw), [(a, b, raw[a:b]) for a, b in fixed],
            [spans[2 * k][1] for k in range(len(scanned))],
            [spans[2 * k + 1][1] for k in range(len(scanned))],
            [(s.parent, s.child) for s in scanned]))
        del self._layouts[self.limit:]


@dataclass
class Kept:
    """What :func:`newest_per_pair` found in a backlog of messages."""

    transforms: list[TransformStamped | ScannedTransform]
    """The newest transform (by stamp) of each kept ``(parent, child)`` pair, in queue order."""
    total: int
    """Transforms in all the messages."""
    stamps: list[list[tuple[Key, int]]]
    """Per message, in queue order: the pair and stamp [ns] of each of its kept transforms."""
    skipped: int = 0
    """Transforms ``keep`` did not want (not read beyond their frame names)."""


def _stamp_ns(t: TransformStamped | ScannedTransform) -> int:
    if isinstance(t, ScannedTransform):
        return t.sec * 1_000_000_000 + t.nanosec
    return int(t.header.stamp.sec) * 1_000_000_000 + int(t.header.stamp.nanosec)


def _key(t: TransformStamped | ScannedTransform) -> Key:
    if isinstance(t, ScannedTransform):
        return t.parent, t.child
    return t.header.frame_id, t.child_frame_id


def newest_per_pair(
    raws: Sequence[bytes],
    layouts: TfLayouts | None = None,
    keep: Callable[[Key], bool] | None = None,
) -> Kept:
    """The transform with the newest stamp per frame pair in serialized TFMessages.

    ``raws`` are in queue order; on equal stamps the later one wins. They are read newest
    message first. A message with a layout already seen (same length, the same bytes
    everywhere but in the stamps and numbers: the same frames in the same order, as a
    tracker sends them) is not parsed: only its stamps are read, and a transform is unpacked
    only when its stamp is newer than the one kept, so a 10 kHz stream costs about a byte
    comparison per message.

    Args:
        raws: The serialized messages, oldest first.
        layouts: Layouts remembered across calls (default: only within this call).
        keep: Which pairs to read (default: all); the others are counted as skipped.
    """
    if layouts is None:
        layouts = TfLayouts()
    found: dict[Key, tuple[int, int, TransformStamped | ScannedTransform]] = {}
    stamps: list[list[tuple[Key, int]]] = [[] for _ in raws]
    total = skipped = 0
    version = layouts.version
    for i in range(len(raws) - 1, -1, -1):
        raw = raws[i]
        mine = stamps[i]
        layout = layouts.match(raw)
        if layout is not None:
            keys = layout.keys
            total += len(keys)
            if layout.kept_version != version:
                layout.kept = [k for k in range(len(keys) - 1, -1, -1)
                               if keep is None or keep(keys[k])]
                layout.kept_version = version
            skipped += len(keys) - len(layout.kept)
            for k in layout.kept:
                key = keys[k]
                sec, nsec = _TIME.unpack_from(raw, layout.stamp_at[k])
                ns = sec * 1_000_000_000 + nsec
                mine.append((key, ns))
                have = found.get(key)
                if have is not None and ns <= have[1]:
                    continue
                values = _SEVEN_DOUBLES.unpack_from(raw, layout.values_at[k])
                found[key] = (i, ns, ScannedTransform(key[0], key[1], sec, nsec, values))
            mine.reverse()
            continue
        spans: list[tuple[int, int]] = []
        scanned = scan_tf_cdr(raw, spans)
        if scanned is None:  # not plain little-endian CDR: decode it the slow way
            transforms: list[TransformStamped] | list[ScannedTransform] = list(
                deserialize_message(raw, TFMessage).transforms)
        else:
            transforms = scanned
            layouts.add(raw, spans, scanned)
        total += len(transforms)
        for t in reversed(transforms):  # the later one in a message wins, as in order
            key, ns = _key(t), _stamp_ns(t)
            if keep is not None and not keep(key):
                skipped += 1
                continue
            mine.append((key, ns))
            have = found.get(key)
            if have is not None and ns <= have[1]:
                continue
            found[key] = (i, ns, t)
        mine.reverse()
    ordered = sorted(found.values(), key=lambda it: it[0])
    return Kept([t for _, _, t in ordered], total, stamps, skipped)


def _encapsulated(data: bytes) -> bytearray:
    if data[:2] not in _CDR_LE:  # pragma: no cover - every Linux middleware sends LE
        raise RuntimeError("the middleware serializes big-endian CDR: not supported")
    return bytearray(data)


def _find_doubles(data: bytes, values: Sequence[float], what: str) -> int:
    """Offset of ``values`` packed as consecutive little-endian doubles in ``data``."""
    packed = struct.pack(f"<{len(values)}d", *values)
    at = data.find(packed)
    if at < 0 or data.find(packed, at + 1) >= 0:  # pragma: no cover - a serializer change
        raise RuntimeError(f"cannot locate {what} in the serialized message")
    return at


class JointStateWriter:
    """``sensor_msgs/JointState`` with fixed names, serialized once and patched per message.

    Args:
        names: The joint names, in the order of every ``q``.
    """

    def __init__(self, names: Sequence[str]) -> None:
        n = len(names)
        # Marker values, distinct and unlikely elsewhere, locate the arrays in the bytes.
        pos = [1.25e-300 * (k + 1) for k in range(n)]
        vel = [-1.5e-300 * (k + 1) for k in range(n)]
        msg = JointState(name=list(names), position=pos, velocity=vel)
        msg.header.stamp.sec, msg.header.stamp.nanosec = 0x5A5A5A5A, 0x3C3C3C3C
        self._buf = buf = _encapsulated(serialize_message(msg))
        self._stamp_at = bytes(buf).find(_TIME.pack(0x5A5A5A5A, 0x3C3C3C3C))
        self.n = n
        if n:
            self._q = np.frombuffer(buf, dtype="<f8", count=n,
                                    offset=_find_doubles(bytes(buf), pos, "position"))
            self._dq = np.frombuffer(buf, dtype="<f8", count=n,
                                     offset=_find_doubles(bytes(buf), vel, "velocity"))
        else:
            self._q = self._dq = np.zeros(0)

    def write(self, stamp_ns: int, q: np.ndarray, dq: np.ndarray) -> bytes:
        """The serialized message: stamp [ns since the epoch], position [rad], velocity [rad/s]."""
        buf = self._buf
        _TIME.pack_into(buf, self._stamp_at, stamp_ns // 1_000_000_000, stamp_ns % 1_000_000_000)
        self._q[:] = q
        self._dq[:] = dq
        return bytes(buf)


class TfWriter:
    """``tf2_msgs/TFMessage`` with fixed frames, serialized once and patched per message.

    Args:
        parent: ``header.frame_id`` of every transform.
        children: ``child_frame_id`` of each transform, in the order of every write.
    """

    def __init__(self, parent: str, children: Sequence[str]) -> None:
        transforms = []
        for child in children:
            t = TransformStamped()
            t.header.frame_id = parent
            t.child_frame_id = child
            t.transform.rotation.w = 1.0
            transforms.append(t)
        self.parent = parent
        self.children = tuple(children)
        raw = serialize_message(TFMessage(transforms=transforms))
        spans: list[tuple[int, int]] = []
        if scan_tf_cdr(raw, spans) is None:  # pragma: no cover - a serializer change
            raise RuntimeError("cannot read back a serialized TFMessage")
        self._buf = _encapsulated(raw)
        self._stamp_at = [spans[2 * k][1] for k in range(len(children))]
        self._values_at = [spans[2 * k + 1][1] for k in range(len(children))]

    def write(self, stamp_ns: int, values: Sequence[Sequence[float]]) -> bytes:
        """The serialized message: one stamp [ns], per child ``(x, y, z, qx, qy, qz, qw)``."""
        buf = self._buf
        sec, nsec = stamp_ns // 1_000_000_000, stamp_ns % 1_000_000_000
        for at, v_at, v in zip(self._stamp_at, self._values_at, values, strict=True):
            _TIME.pack_into(buf, at, sec, nsec)
            _SEVEN_DOUBLES.pack_into(buf, v_at, *v)
        return bytes(buf)


def _sentinels(start: int, n: int) -> list[float]:
    """``n`` distinct tiny doubles (never a real coordinate) to find numbers in the bytes."""
    return [math.ldexp(1.0 + (start + k) / 2**20, -1000) for k in range(n)]


class MarkerArrayWriter:
    """The targets-and-paths ``MarkerArray``, serialized once per layout and patched.

    The message is :func:`~motion_graph.ros.conversions.target_markers`'s.
    The layout is fixed by the frame, the target names with their validity (the colour) and
    the path names with their number of points; the stamp and the positions change.

    Args:
        frame: Frame of every position.
        targets: ``(name, valid)`` of each target.
        paths: Name of each planned path.
        n_points: Points of every path.
    """

    def __init__(self, frame: str, targets: Sequence[tuple[str, bool]], paths: Sequence[str],
                 n_points: int) -> None:
        self.targets = sorted(name for name, _ in targets)
        self.paths = sorted(paths)
        self.n_points = n_points
        tp = _sentinels(0, 3 * len(self.targets))
        pp = _sentinels(len(tp), 3 * n_points * len(self.paths))
        valid = dict(targets)
        marks = {name: (np.array(tp[3 * k:3 * k + 3]), valid[name])
                 for k, name in enumerate(self.targets)}
        lines = {name: np.array(pp[3 * n_points * k:3 * n_points * (k + 1)]).reshape(-1, 3)
                 for k, name in enumerate(self.paths)}
        msg = target_markers(frame, Time(sec=0x5A5A5A5A, nanosec=0x2A2A2A2A), marks, lines)
        raw = serialize_message(msg)
        self._buf = _encapsulated(raw)
        stamp = _TIME.pack(0x5A5A5A5A, 0x2A2A2A2A)
        self._stamps = []
        at = raw.find(stamp)
        while at >= 0:
            self._stamps.append(at)
            at = raw.find(stamp, at + 1)
        if len(self._stamps) != len(msg.markers):  # pragma: no cover - a serializer change
            raise RuntimeError("cannot locate the marker stamps in the serialized message")
        self._target_at = [_find_doubles(raw, tp[3 * k:3 * k + 3], "a target")
                           for k in range(len(self.targets))]
        self._path_at = [_find_doubles(raw, pp[3 * n_points * k:3 * n_points * (k + 1)],
                                       "a path") for k in range(len(self.paths))]
        self._path = struct.Struct(f"<{3 * n_points}d")

    def write(self, stamp_ns: int, targets: dict[str, Sequence[float]],
              paths: dict[str, Sequence[float]]) -> bytes:
        """The serialized message.

        Args:
            stamp_ns: Stamp of every marker [ns].
            targets: Each target's position [m].
            paths: Each path's points as ``x0, y0, z0, x1, ...`` [m].
        """
        buf = self._buf
        sec, nsec = stamp_ns // 1_000_000_000, stamp_ns % 1_000_000_000
        for at in self._stamps:
            _TIME.pack_into(buf, at, sec, nsec)
        for name, at in zip(self.targets, self._target_at, strict=True):
            x, y, z = targets[name]
            _THREE_DOUBLES.pack_into(buf, at, x, y, z)
        for name, at in zip(self.paths, self._path_at, strict=True):
            self._path.pack_into(buf, at, *paths[name])
        return bytes(buf)

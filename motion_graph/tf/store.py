"""The frames and their samples, with the input rules: :class:`TransformStore`.

The base of :class:`motion_graph.tf.FrameBuffer`, which adds the lookups. It stores
``T_parent_from_child`` per child frame (one :class:`~motion_graph.tf.edge.Edge` each), applies
tf2's input rules and the differences kept for safety (docs/tf.md), counts what it did, and
answers the questions about single frames (parent, staleness, history, tf2's text dumps).
"""

from __future__ import annotations

import math
import sys
import threading
from collections.abc import Sequence

import numpy as np

from motion_graph.tf import tree
from motion_graph.tf.conflicts import ParentSwitches
from motion_graph.tf.counters import COUNTER_NAMES, FrameBufferCounters
from motion_graph.tf.edge import Edge, Stored
from motion_graph.tf.errors import FrameLookupError, InvalidArgumentError
from motion_graph.tf.frames_yaml import all_frames_as_string, all_frames_as_yaml
from motion_graph.tf.transform import FloatArray, Quat, Vec3, normalise


def _three(v: Sequence[float] | FloatArray, what: str) -> tuple[float, ...]:
    values = v.tolist() if isinstance(v, np.ndarray) else list(v)
    if len(values) != 3:
        raise InvalidArgumentError(f"{what} needs 3 components (x, y, z), got {len(values)}")
    return tuple(float(x) for x in values)


class TransformStore:
    """Frames and their transforms, stored by tf2's input rules (docs/tf.md).

    Args:
        cache_time_s: How much history each dynamic edge keeps, before its newest stamp [s].
        max_history: Most samples a dynamic edge keeps, whatever their stamps.
        max_frames: Most frames the buffer knows; transforms adding more are rejected.
        jump_back_reset_s: A dynamic stamp older than the edge's newest by more than this
            restarts that edge's history (its sender's clock went back) [s]; None (default):
            ``cache_time_s``, so every late sample tf2 would store is stored; ``math.inf``:
            never restart, drop what is older than the cache time as tf2 does.
        quaternion_tolerance: Largest accepted ``| |q| - 1 |``; accepted ones are normalised.
        conflict_window_s: Two parent switches of one child within this time make it a
            parent conflict (see :meth:`parent_conflicts`) [s].

    Raises:
        InvalidArgumentError: A setting is out of range.
    """

    def __init__(
        self,
        cache_time_s: float = 10.0,
        *,
        max_history: int = 10_000,
        max_frames: int = 1_000,
        jump_back_reset_s: float | None = None,
        quaternion_tolerance: float = 1e-3,
        conflict_window_s: float = 1.0,
    ) -> None:
        if not (math.isfinite(cache_time_s) and cache_time_s > 0.0):
            raise InvalidArgumentError(f"cache_time_s must be > 0 [s], got {cache_time_s!r}")
        if max_history < 1:
            raise InvalidArgumentError(f"max_history must be >= 1, got {max_history!r}")
        if max_frames < 2:
            raise InvalidArgumentError(f"max_frames must be >= 2, got {max_frames!r}")
        if jump_back_reset_s is None:
            jump_back_reset_s = cache_time_s
        if not jump_back_reset_s >= 0.0:
            raise InvalidArgumentError(
                f"jump_back_reset_s must be >= 0 [s] (math.inf: never), got {jump_back_reset_s!r}"
            )
        if not 0.0 <= quaternion_tolerance < 1.0:
            raise InvalidArgumentError(
                f"quaternion_tolerance must be in [0, 1), got {quaternion_tolerance!r}"
            )
        if not (math.isfinite(conflict_window_s) and conflict_window_s >= 0.0):
            raise InvalidArgumentError(
                f"conflict_window_s must be >= 0 [s], got {conflict_window_s!r}")
        self.cache_time_s = float(cache_time_s)
        self.max_history = int(max_history)
        self.max_frames = int(max_frames)
        self.jump_back_reset_s = float(jump_back_reset_s)
        self.quaternion_tolerance = float(quaternion_tolerance)
        self.conflict_window_s = float(conflict_window_s)
        self._switches = ParentSwitches(self.conflict_window_s, self.max_frames)
        self._lock = threading.Lock()
        self._edges: dict[str, Edge] = {}  # child -> edge to its parent
        self._refs: dict[str, int] = {}  # known frame -> number of edges it is on
        self._counts = dict.fromkeys(COUNTER_NAMES, 0)
        self._last_rejection = ""
        self._clears = 0

    # ---------------------------------------------------------------- input

    def set_transform(
        self,
        parent: str,
        child: str,
        p: Sequence[float] | FloatArray,
        q_xyzw: Sequence[float] | FloatArray,
        stamp_s: float,
        static: bool = False,
        authority: str = "",
    ) -> bool:
        """Insert ``T_parent_from_child``: the pose of ``child`` in ``parent``.

        As tf2's ``setTransform``: one leading ``/`` of each name is stripped; a dynamic
        sample goes into its edge's history in stamp order (also a late one), and one whose
        stamp is already held replaces it. docs/tf.md lists every rule.

        Args:
            parent: Parent frame (``header.frame_id``).
            child: Child frame (``child_frame_id``).
            p: Position of the child origin in the parent frame, shape (3,) [m].
            q_xyzw: Rotation of the child in the parent, quaternion ``(x, y, z, w)``.
            stamp_s: Time of the transform [s]. Static transforms hold at all times; their
                stamp is kept for information only.
            static: True for a static transform (no history, valid at all times).
            authority: Who sent it (e.g. the publishing node), kept for diagnostics.

        Returns:
            True when stored; False when rejected or ignored (the reason is in
            :attr:`last_rejection` and the :meth:`counters`).

        Raises:
            InvalidArgumentError: ``p`` does not have 3 or ``q_xyzw`` not 4 components.
        """
        pv = _three(p, "position p")
        qv = q_xyzw.tolist() if isinstance(q_xyzw, np.ndarray) else list(q_xyzw)
        if len(qv) != 4:
            raise InvalidArgumentError(f"q_xyzw needs 4 components (x, y, z, w), got {len(qv)}")
        qx, qy, qz, qw = (float(x) for x in qv)
        stamp = float(stamp_s)
        parent = parent[1:] if parent.startswith("/") else parent  # as tf2's stripSlash
        child = child[1:] if child.startswith("/") else child
        with self._lock:
            if not parent or not child or parent.startswith("/") or child.startswith("/"):
                return self._reject(
                    "rejected_bad_frame",
                    f"frame names must be non-empty and start with at most one '/': "
                    f"{parent!r} -> {child!r}",
                )
            if parent == child:
                return self._reject(
                    "rejected_bad_frame", f"frame {child!r} cannot be its own parent"
                )
            if not all(math.isfinite(x) for x in (*pv, qx, qy, qz, qw, stamp)):
                return self._reject(
                    "rejected_non_finite",
                    f"non-finite value in {parent!r} -> {child!r}: p={pv}, "
                    f"q={(qx, qy, qz, qw)}, stamp={stamp}",
                )
            norm = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
            if abs(norm - 1.0) > self.quaternion_tolerance:
                return self._reject(
                    "rejected_bad_quaternion",
                    f"quaternion of {parent!r} -> {child!r} has norm {norm:.6g}, "
                    f"not 1 within {self.quaternion_tolerance:g}",
                )
            if abs(norm - 1.0) > 1e-6:
                self._counts["normalised"] += 1
            q = normalise((qx, qy, qz, qw))
            pos: Vec3 = (pv[0], pv[1], pv[2])
            return self._insert(parent, child, pos, q, stamp, static, authority)

    def _reject(self, counter: str, message: str) -> bool:
        self._counts[counter] += 1
        self._last_rejection = message
        return False

    def _insert(
        self, parent: str, child: str, p: Vec3, q: Quat, stamp: float, static: bool,
        authority: str,
    ) -> bool:
        counts = self._counts
        edge = self._edges.get(child)
        if edge is not None and edge.parent == parent and edge.static == static:
            edge.authority = authority
            if static:
                edge.set_static(stamp, p, q)
                counts["accepted"] += 1
                return True
            newest = edge.stamps[-1]
            if stamp > newest:  # the usual case: in order
                edge.append(stamp, p, q)
            elif not self._insert_older(edge, stamp, p, q, newest):
                return False
            old, overflow = edge.prune(self.cache_time_s, self.max_history)
            counts["dropped_old"] += old
            counts["dropped_overflow"] += overflow
            counts["accepted"] += 1
            return True
        # A new edge, or one replacing an edge with another parent or kind.
        refs = self._refs
        new_frames = (child not in refs) + (parent not in refs)
        if new_frames and len(refs) + new_frames > self.max_frames:
            return self._reject(
                "rejected_too_many_frames",
                f"{parent!r} -> {child!r} would exceed max_frames={self.max_frames}",
            )
        if edge is not None:
            if edge.parent != parent:
                counts["reparented"] += 1
                self._switches.note(child, edge.parent, parent, stamp)
            else:
                counts["kind_changed"] += 1
            self._remove(edge)
        self._edges[child] = Edge(parent, child, static, stamp, p, q, authority)
        refs[parent] = refs.get(parent, 0) + 1
        refs[child] = refs.get(child, 0) + 1
        counts["accepted"] += 1
        if tree.loop_through(self._edges, child) is not None:
            counts["loops_formed"] += 1
        return True

    def _insert_older(self, edge: Edge, stamp: float, p: Vec3, q: Quat, newest: float) -> bool:
        """Store a dynamic sample not newer than the edge's newest (see docs/tf.md)."""
        counts = self._counts
        name = f"{edge.parent!r} -> {edge.child!r}"
        if newest - stamp > self.jump_back_reset_s:  # the sender's clock went back
            counts["history_resets"] += 1
            edge.restart(stamp, p, q)
            return True
        if newest - stamp > self.cache_time_s:
            return self._reject(
                "ignored_too_old",
                f"{name}: stamp {stamp:.6f} s is older than the newest ({newest:.6f} s) by "
                f"more than cache_time_s = {self.cache_time_s:g} s; ignored (tf2's TF_OLD_DATA)",
            )
        stored = edge.insert(stamp, p, q)
        if stored is Stored.DUPLICATE:
            return self._reject(
                "ignored_repeated",
                f"{name}: repeated transform at {stamp:.6f} s (the same values) ignored",
            )
        counts["inserted_late" if stored is Stored.INSERTED else "replaced_repeated"] += 1
        return True

    def _remove(self, edge: Edge) -> None:
        del self._edges[edge.child]
        refs = self._refs
        for frame in (edge.parent, edge.child):
            n = refs[frame] - 1
            if n:
                refs[frame] = n
            else:
                del refs[frame]

    def clear(self, include_static: bool = False) -> None:
        """Forget the dynamic transforms (and the static ones too if ``include_static``).

        Frames that are then on no remaining edge are forgotten too. Counters are kept.
        Like tf2's ``clear()``, which keeps static transforms; tf2_ros's Buffer calls it
        when the ROS clock jumps back (the motion node does the same).
        """
        with self._lock:
            for edge in list(self._edges.values()):
                if include_static or not edge.static:
                    self._remove(edge)
            self._switches.clear()
            self._clears += 1

    # ---------------------------------------------------------------- queries

    @property
    def version(self) -> int:
        """A number that changes whenever the stored transforms change (a store, a clear).

        While it stays the same, every lookup at the latest common time gives the same
        answer, so a reader polling the buffer can keep what it looked up before.
        """
        return self._counts["accepted"] + self._clears

    @property
    def last_rejection(self) -> str:
        """Why the most recent rejected or ignored transform was not stored ("" if none)."""
        return self._last_rejection

    def counters(self) -> FrameBufferCounters:
        """A snapshot of the input counters."""
        with self._lock:
            return FrameBufferCounters(**self._counts)

    def frames(self) -> tuple[str, ...]:
        """All known frames (children and parents), sorted."""
        with self._lock:
            return self._frames_locked()

    def _frames_locked(self) -> tuple[str, ...]:
        return tuple(sorted(self._refs))

    def _edge(self, frame: str) -> Edge | None:
        """``frame``'s edge to its parent (None for a root); the caller holds the lock.

        Raises:
            FrameLookupError: ``frame`` is unknown.
        """
        if frame not in self._refs:
            raise FrameLookupError(frame, self._frames_locked())
        return self._edges.get(frame)

    def parent_conflicts(self, now_s: float) -> dict[str, tuple[str, ...]]:
        """Frames whose parent switched at least twice within ``conflict_window_s``.

        Args:
            now_s: Current time on the clock of the stamps [s]; a conflict ends
                ``conflict_window_s`` after the second-last switch.

        Returns:
            Child frame -> the parents of its last two switches (2 to 4, oldest first).
        """
        with self._lock:
            return self._switches.conflicts(now_s, self._edges)

    def frames_in_loops(self) -> tuple[str, ...]:
        """Every frame now on a loop of parent links (sorted; empty for a forest)."""
        with self._lock:
            looped: set[str] = set()
            for child in self._edges:
                if child not in looped and (cycle := tree.loop_through(self._edges, child)):
                    looped.update(cycle)
            return tuple(sorted(looped))

    def parent(self, frame: str) -> str | None:
        """Parent of ``frame``, None for a root (raises FrameLookupError when unknown)."""
        with self._lock:
            edge = self._edge(frame)
            return None if edge is None else edge.parent

    def is_static(self, frame: str) -> bool:
        """True when ``frame``'s edge to its parent is static (False for dynamic and roots).

        Raises:
            FrameLookupError: ``frame`` is unknown.
        """
        with self._lock:
            edge = self._edge(frame)
            return edge is not None and edge.static

    def authority(self, frame: str) -> str:
        """Who sent the newest transform into ``frame`` ("" for roots and unnamed senders).

        Raises:
            FrameLookupError: ``frame`` is unknown.
        """
        with self._lock:
            edge = self._edge(frame)
            return "" if edge is None else edge.authority

    def history_size(self, frame: str) -> int:
        """Number of samples held for ``frame``'s edge (1 for static, 0 for roots).

        Raises:
            FrameLookupError: ``frame`` is unknown.
        """
        with self._lock:
            edge = self._edge(frame)
            return 0 if edge is None else len(edge)

    def history(self, frame: str) -> list[tuple[float, Vec3, Quat]]:
        """The samples held for ``frame``'s edge, oldest first: ``(stamp [s], p [m], q)``.

        Raises:
            FrameLookupError: ``frame`` is unknown.
        """
        with self._lock:
            edge = self._edge(frame)
            return [] if edge is None else edge.samples()

    def memory_bytes(self) -> int:
        """Bytes allocated for the stored samples of all edges (for diagnostics) [B]."""
        with self._lock:
            return sum(
                sys.getsizeof(e.stamps) + sys.getsizeof(e.data) for e in self._edges.values()
            )

    def latest_stamp(self, frame: str) -> float | None:
        """Newest stamp of the dynamic transform into ``frame`` [s], for staleness checks.

        Returns:
            The stamp [s]; None when ``frame`` cannot go stale: its edge is static or it is a
            root (it has no parent).

        Raises:
            FrameLookupError: ``frame`` is unknown.
        """
        with self._lock:
            edge = self._edge(frame)
            return None if edge is None or edge.static else edge.newest_s

    def is_lost(self, frame: str, now_s: float, timeout_s: float) -> bool:
        """True when ``frame`` is unknown or its dynamic transform is older than ``timeout_s``.

        Only the frame's own edge counts; for a whole path use :meth:`latest_common_time`.

        Args:
            frame: The frame to check.
            now_s: Current time on the clock of the stamps [s].
            timeout_s: Age beyond which the frame counts as lost [s].
        """
        try:
            stamp = self.latest_stamp(frame)
        except FrameLookupError:
            return True
        return stamp is not None and now_s - stamp > timeout_s

    def all_frames_as_yaml(self, current_time_s: float | None = None) -> str:
        """Every frame with a parent as YAML, in tf2's ``allFramesAsYAML`` format.

        Args:
            current_time_s: Now [s]; when given, each frame also gets its
                ``transform_delay`` (now minus its newest stamp) [s].
        """
        with self._lock:
            return all_frames_as_yaml(self._edges, current_time_s)

    def all_frames_as_string(self) -> str:
        """``Frame <child> exists with parent <parent>.`` per line (tf2's format)."""
        with self._lock:
            return all_frames_as_string(self._edges)

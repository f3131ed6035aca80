""":class:`ServoChain`: the servos on the bus, their registers, the cycle read and every goal.

The driver's bus-facing half, used by :class:`~motion_graph.bodies.dynamixel.DynamixelBody`
and its fault handling (:mod:`.faults`, :mod:`.servo_setup`):

* register access by name with one retry of a lost reply (:meth:`ServoChain.write_checked`,
  :meth:`ServoChain.read_int`);
* group reads that fall back per servo: a Fast Sync Read whose blocks are checked one by
  one, then, in the same call, one plain Sync Read of only the servos whose block was bad,
  missing (a chain cut short by a silent servo) or physically impossible;
* the cycle read (:meth:`ServoChain.cycle_read`), converting, checking and storing every
  servo's reading with a few array operations: a reading is used only if its block was
  good and its implied speed is possible; a servo's last good reading is kept otherwise;
* every goal write (:meth:`ServoChain.write_goals`, :meth:`ServoChain.write_goal`): from
  the servo's last goal toward the wanted position by at most ``max_velocity_rad_s *
  min(dt, max_step_dt_s)``, ``dt`` being the time since that servo took its last goal, so
  no goal (command, hold or recovery) steps further than that plus one tick of rounding.
  Only a goal written with torque off (:meth:`ServoChain.set_goal_torque_off`) is exempt:
  it is the measured position, where the servo already is.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import numpy as np

from motion_graph.bodies.dynamixel import protocol as proto
from motion_graph.bodies.dynamixel.bus import DxlBus, Reply, fast_reply_fits
from motion_graph.bodies.dynamixel.config import ServoConfig
from motion_graph.bodies.dynamixel.cycle_packets import SyncWriteTemplate
from motion_graph.bodies.dynamixel.servo_state import ChainState, IntArray, ServoState
from motion_graph.errors import BodyError
from motion_graph.geometry import FloatArray

#: Failed transactions in a row after which a servo is offline.
OFFLINE_AFTER_FAILURES = 2


class ServoChain:
    """The servos of one bus: their state, register access, the cycle read and goal writes.

    Not thread safe: the body calls it with its lock held.

    Args:
        config: The servo configuration.
        clock: The body's clock [s].
    """

    def __init__(self, config: ServoConfig, clock: Callable[[], float]) -> None:
        self.cfg = config
        self.clock = clock
        self.bus = DxlBus(config.bus.port, config.bus.baud_rate, config.bus.latency_timer_ms)
        self.st = ChainState(config.joints)
        self.servos = [ServoState(j, i, self.st) for i, j in enumerate(config.joints)]
        self.by_id = {s.id: s for s in self.servos}
        self._counters = [self.bus.counter(s.id) for s in self.servos]
        self.ids = np.array([s.id for s in self.servos], dtype=np.int64)
        self.fast = False
        self.fast_failures = 0
        self.suspect_total = 0
        self.skipped = 0
        self._templates: dict[tuple[int, ...], SyncWriteTemplate] = {}
        self._ids_cache: dict[bytes, tuple[int, ...]] = {}
        self._max_step = config.safety.max_step_dt_s

    # ------------------------------------------------------------------ registers
    def write(self, s: ServoState, name: str, value: int) -> Reply:
        """Write register ``name`` of one servo and wait for its status."""
        reg = s.joint.info.register(name)
        data = int(value).to_bytes(reg.size, "little", signed=reg.signed and value < 0)
        return self.bus.write(s.id, reg.address, data)

    def write_checked(self, s: ServoState, name: str, value: int) -> None:
        """Write and confirm; a lost or garbled reply is retried once (never an error reply).

        Raises:
            BodyError: The write failed (the message names the servo and the register).
        """
        r = self.write(s, name, value)
        if r.comm != 0:
            r = self.write(s, name, value)
        if not r.ok:
            s.message = f"writing {name} = {value} failed: {r.describe()}"
            raise BodyError(f"{s.joint.name} (id {s.id}): {s.message}")

    def read_int(self, s: ServoState, name: str, *, required: bool = False) -> int | None:
        """Register ``name`` of one servo (one retry of a lost reply); None if it failed.

        Raises:
            BodyError: ``required`` and the read failed.
        """
        reg = s.joint.info.register(name)
        r = self.bus.read(s.id, reg.address, reg.size)
        if r.comm != 0:
            r = self.bus.read(s.id, reg.address, reg.size)
        if not r.ok:
            s.message = f"reading {name} failed: {r.describe()}"
            if required:
                raise BodyError(f"{s.joint.name} (id {s.id}): {s.message}")
            return None
        return int.from_bytes(r.data, "little", signed=reg.signed)

    def online(self) -> list[ServoState]:
        """The servos not given up on, in joint order."""
        return [s for s in self.servos if s.online]

    def maybe_offline(self, s: ServoState) -> None:
        """Give up on a servo after :data:`OFFLINE_AFTER_FAILURES` failures in a row."""
        if self.bus.counter(s.id).consecutive_failures >= OFFLINE_AFTER_FAILURES:
            s.lost()
            s.message = (
                f"not answering ({s.message}); probed every {self.cfg.safety.retry_period_s:g} s"
            )

    # ------------------------------------------------------------------ group reads
    def group_read(
        self, servos: Sequence[ServoState], address: int, length: int
    ) -> dict[int, Reply]:
        """One reply per servo: Fast Sync Read where possible, the failures redone plainly.

        The servos whose block was good keep it; only the others are read again, in one
        plain Sync Read in the same call (a silent servo, or one before it in a chain that
        waits, costs one timeout, not every servo's data).
        """
        ids = [s.id for s in servos]
        if not ids:
            return {}
        if not (self.fast and fast_reply_fits(len(ids), length)):
            return self.bus.sync_read(ids, address, length, fast=False)
        replies = self.bus.sync_read(ids, address, length, fast=True, count=False)
        redo = [sid for sid, r in replies.items() if r.comm != 0]
        for sid, r in replies.items():
            if r.comm == 0:
                self.bus.counter(sid).count(r.comm, r.error)
        if redo:
            self.fast_failures += 1
            replies.update(self.bus.sync_read(redo, address, length, fast=False))
        return replies

    # ------------------------------------------------------------------ the cycle read
    def cycle_read(self, now: float) -> None:
        """Read every online servo's Present Velocity + Position; store what is good.

        A servo whose reply failed, or whose reading implies an impossible speed, is read
        again once in the same call; a suspect reading is taken only if the second read
        confirms it. Failures keep the servo's last good reading (``read_ok`` false).
        """
        st = self.st
        st.fresh[:] = False
        idx = st.online.nonzero()[0]
        if not len(idx):
            return
        mono = time.monotonic()
        addr, length = proto.CYCLE_READ_ADDRESS, proto.CYCLE_READ_LENGTH
        ids = self.ids_of(idx)
        if self.fast and fast_reply_fits(len(ids), length):
            r = self.bus.fast_read(self.bus.parser(ids, length), addr)
            good = r.ok & ((r.error & 0x7F) == 0)
            if r.all_ok and bool(good.all()):
                sel, q, dq, err = idx, *st.decode(idx, r.data), r.error
            else:
                sel = idx[good]
                q, dq = st.decode(sel, r.data[good])
                err = r.error[good]
                for k in r.bad_crc.nonzero()[0]:
                    s = self.servos[int(idx[k])]
                    self.bus.counter(s.id).bad_blocks += 1
                    s.message = "fast sync read block with a bad CRC: read again"
                self.fast_failures += 1
            redo = list(idx[~good])
        else:
            sel, q, dq, err = idx[:0], np.zeros(0), np.zeros(0), np.zeros(0, dtype=np.uint8)
            redo = list(idx)
        suspect = st.implausible(sel, q, dq, mono)
        if suspect.any():
            for k in suspect.nonzero()[0]:
                redo.append(int(sel[k]))
            keep = ~suspect
            suspect_q = dict(zip(sel[suspect].tolist(), q[suspect].tolist(), strict=True))
            sel, q, dq, err = sel[keep], q[keep], dq[keep], err[keep]
        else:
            suspect_q = {}
        self._commit(sel, q, dq, err, now, mono)
        if redo:
            self._reread(sorted(int(i) for i in redo), suspect_q, now, mono)

    def _commit(
        self, idx: IntArray, q: FloatArray, dq: FloatArray, err: np.ndarray, now: float,
        mono: float,
    ) -> None:
        st = self.st
        st.q[idx], st.dq[idx], st.t_read[idx], st.t_mono[idx] = q, dq, now, mono
        st.read_ok[idx] = st.fresh[idx] = True
        counters = self._counters
        for i in idx.tolist():
            counters[i].consecutive_failures = 0
        alert = (err & 0x80) != 0
        for k in alert.nonzero()[0].tolist():
            self.servos[int(idx[k])].need_hw_read = True
        for i in idx[~alert].tolist():
            s = self.servos[i]
            if s.hw_error:
                s.hw_error = 0  # a status without the Alert bit: the error is gone

    def _reread(
        self, redo: list[int], suspect_q: dict[int, float], now: float, mono: float
    ) -> None:
        st = self.st
        servos = [self.servos[i] for i in redo]
        replies = self.bus.sync_read(
            [s.id for s in servos], proto.CYCLE_READ_ADDRESS, proto.CYCLE_READ_LENGTH,
            fast=False,
        )
        for s in servos:
            r = replies[s.id]
            if not r.ok:
                st.read_ok[s.index] = False
                s.message = f"position read failed: {r.describe()}"
                self.maybe_offline(s)
                continue
            q, dq = s.decode(r.data)
            i = np.array([s.index])
            first = suspect_q.get(s.index)
            if st.implausible(i, np.array([q]), np.array([dq]), mono)[0] and (
                first is None or abs(q - first) > float(st.slack_rad[s.index])
            ):
                s.suspect_reads += 1
                self.suspect_total += 1
                st.read_ok[s.index] = False
                s.message = (
                    f"reading {q:.3f} rad implies more than the servo's "
                    f"{float(st.vphys[s.index]):.1f} rad/s: not used, last good reading kept"
                )
                continue
            if first is not None:
                s.suspect_reads += 1
                self.suspect_total += 1
            s.measured(q, dq, now, mono)
            if r.alert:
                s.need_hw_read = True
            elif s.hw_error:
                s.hw_error = 0

    def ids_of(self, idx: IntArray) -> tuple[int, ...]:
        """The servo IDs at joint indices ``idx`` (cached: the same few sets every cycle)."""
        key = idx.tobytes()
        ids = self._ids_cache.get(key)
        if ids is None:
            if len(self._ids_cache) >= 64:
                self._ids_cache.clear()
            ids = self._ids_cache[key] = tuple(int(i) for i in self.ids[idx])
        return ids

    # ------------------------------------------------------------------ goals
    def template(self, ids: tuple[int, ...]) -> SyncWriteTemplate:
        """The (cached) Sync Write of Goal Position to ``ids``."""
        t = self._templates.get(ids)
        if t is None:
            if len(self._templates) >= 64:
                self._templates.clear()
            t = self._templates[ids] = SyncWriteTemplate(ids, proto.CYCLE_WRITE_ADDRESS, 4)
        return t

    def write_goals(self, idx: IntArray, desired: FloatArray, now: float) -> bool:
        """One Sync Write moving servos ``idx`` toward ``desired`` [rad], rate limited.

        Returns:
            Whether it was sent (the goals are then stored as taken).
        """
        if not len(idx):
            return True
        st = self.st
        goals = st.step_toward(idx, desired, now, self._max_step)
        ticks = st.ticks(idx, goals)
        ok = self.bus.write_sync(self.template(self.ids_of(idx)), ticks)
        if ok:
            st.goal[idx] = goals
            st.t_goal[idx] = now
        return ok

    def write_goal(self, s: ServoState, desired: float, now: float) -> Reply:
        """Write one servo's Goal Position toward ``desired`` [rad], rate limited."""
        i = np.array([s.index])
        goal = float(self.st.step_toward(i, np.array([desired]), now, self._max_step)[0])
        r = self.write(s, "goal_position", s.tick(goal))
        if r.ok:
            s.took_goal(goal, now)
        return r

    def set_goal_torque_off(self, s: ServoState, now: float) -> None:
        """Goal := measured position, written while torque is off (before turning it on).

        Raises:
            BodyError: No reading from this call, or the write failed.
        """
        if not s.fresh:
            raise BodyError(f"{s.joint.name}: no fresh position to enable from")
        g = s.limited(s.q)
        self.write_checked(s, "goal_position", s.tick(g))
        s.took_goal(g, now)
        self.st.hold[s.index] = np.nan

    def start_hold(self, servos: Sequence[ServoState] | None = None) -> None:
        """Hold ``servos`` (default: every servo read in this call) where they were measured.

        The goals walk there at the joints' speed limits (:meth:`hold_step`).
        """
        st = self.st
        for s in self.servos if servos is None else servos:
            if s.fresh:
                st.hold[s.index] = s.limited(s.q)

    def hold_step(self, now: float) -> bool:
        """Move every held servo read in this call a step toward its hold target.

        Written every cycle while the hold lasts (until commands resume), also once the
        goal is there: the first command after a hold then steps one cycle's worth.

        Returns:
            Whether a Sync Write went out (False when nothing is held or it failed).
        """
        st = self.st
        idx = np.flatnonzero(~np.isnan(st.hold) & st.fresh & st.online & ~np.isnan(st.goal))
        if not len(idx):
            return False
        return self.write_goals(idx, st.hold[idx], now)

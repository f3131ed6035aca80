"""Stalls, fired watchdogs and silent servos: handled in ``read()``, reported on diagnostics.

What :meth:`~motion_graph.bodies.dynamixel.DynamixelBody.read` runs besides the cycle read:

* :class:`FaultLog`: recent faults in words, newest first, each kept for
  :data:`EVENT_REPORT_S` and until ``diagnostics()`` returned it once, so a ROS node
  publishing ``/diagnostics`` every second shows it at WARN at least once.
* :class:`WatchdogMonitor`: measures how long each servo went without an instruction (on
  ``time.monotonic``, as the servos' watchdogs do), up to now and between any two
  instructions since its Bus Watchdog was last read (so a stall inside a transaction
  counts, whatever was sent after it). A gap near or past the Bus Watchdog time (a stalled
  process: swapping, a debugger, SIGSTOP, a starved thread) means the servo may have
  stopped and refuses goals; the same call then reads Bus Watchdog from every such servo
  that has one, and each that fired is cleared at once: goal stepped toward its measured
  position, watchdog re-armed. Firings are counted per servo and reported with the servos
  and the stall length. The periodic status reads catch the rest.
* :class:`OfflineProbe`: every ``retry_period_s`` one plain Sync Read asks every offline
  servo at once (one timeout at most, however many are silent), and each that answers is
  re-initialised from its measured position, as many as fit in :data:`REINIT_BUDGET_S`
  per cycle, the rest in the next cycles: a chain of servos that went silent together is
  back within ``retry_period_s`` plus a few cycles of the bus answering again.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from motion_graph.bodies.dynamixel import control_table as ct
from motion_graph.bodies.dynamixel import protocol as proto
from motion_graph.bodies.dynamixel.chain import ServoChain
from motion_graph.bodies.dynamixel.servo_state import ServoState

#: How long a fault stays in ``diagnostics().warnings`` (and a fired watchdog in
#: ``ServoStatus.watchdog_error``) after it happened, at least until reported once [s].
EVENT_REPORT_S = 5.0
#: A gap between cycles longer than this fraction of the watchdog time is a stall worth a
#: check of every servo's Bus Watchdog.
STALL_FRACTION = 0.8
#: Time per cycle spent re-initialising servos that answer again [s] (at least one).
REINIT_BUDGET_S = 0.02
#: Faults kept at most (a flood of them must not grow without bound).
MAX_EVENTS = 16


@dataclass
class _Event:
    text: str
    t_s: float
    reported: bool = False


def names(servos: list[ServoState]) -> str:
    """``"a (id 1), b (id 2)"``."""
    return ", ".join(f"{s.joint.name} (id {s.id})" for s in servos)


def hardware_errors(servos: list[ServoState]) -> str:
    """``"b (id 2): overload; c (id 3): overheating"``, or "" when no servo has an error."""
    return "; ".join(
        f"{s.joint.name} (id {s.id}): {', '.join(ct.hardware_error_names(s.hw_error))}"
        for s in servos
        if s.hw_error
    )


class FaultLog:
    """Recent faults in words (bounded; see the module docstring)."""

    def __init__(self) -> None:
        self._events: list[_Event] = []

    def add(self, text: str) -> None:
        """Record a fault now."""
        self._events.insert(0, _Event(text, time.monotonic()))
        del self._events[MAX_EVENTS:]

    def current(self, report: bool = True) -> tuple[str, ...]:
        """The faults to report now (newest first); marks them reported, with ``report``."""
        now = time.monotonic()
        self._events = [e for e in self._events if not e.reported or now - e.t_s < EVENT_REPORT_S]
        if report:
            for e in self._events:
                e.reported = True
        return tuple(e.text for e in self._events)


class WatchdogMonitor:
    """Stall detection and Bus Watchdog recovery (see the module docstring).

    Args:
        chain: The servos.
        log: Where faults are reported.
    """

    def __init__(self, chain: ServoChain, log: FaultLog) -> None:
        self._chain = chain
        self._log = log
        self.firings = 0

    @property
    def watchdog_s(self) -> float:
        """The configured Bus Watchdog time [s] (0: off)."""
        return self._chain.cfg.safety.watchdog_ms / 1000.0

    @property
    def longest_stall_ms(self) -> float:
        """The longest gap between two instructions of this driver [ms]."""
        return self._chain.bus.longest_gap * 1000.0

    def gap_s(self, mono: float) -> float:
        """The longest this driver went without an instruction since the last check [s].

        The larger of the time since its latest instruction and the longest gap between two
        of them since Bus Watchdog was last read (0 before the first instruction).
        """
        bus = self._chain.bus
        return max(0.0 if bus.last_tx is None else mono - bus.last_tx, bus.gap_max)

    def unfed_s(self, mono: float) -> NDArray[np.float64]:
        """By joint: the longest each servo went without an instruction since its check [s].

        The larger of the time since the latest instruction addressed to it and the longest
        gap between two of them since its Bus Watchdog was last read.
        """
        bus, ids = self._chain.bus, self._chain.ids
        out: NDArray[np.float64] = np.maximum(mono - bus.addressed[ids], bus.unfed_max[ids])
        return out

    def starved(self, unfed_s: NDArray[np.float64]) -> NDArray[np.bool_]:
        """By joint: online servos that went near or past their watchdog time unaddressed.

        Their watchdog may have fired: they then stop and refuse goals without a word (a
        Sync Write has no reply), so they get none until :meth:`check` looked.
        """
        wd = self.watchdog_s
        if not wd:
            return np.zeros(len(unfed_s), dtype=bool)
        out: NDArray[np.bool_] = self._chain.st.online & (unfed_s > STALL_FRACTION * wd)
        return out

    def check_starved(self, now: float, starved: NDArray[np.bool_]) -> None:
        """:meth:`check` the servos ``starved`` (by joint, from :meth:`starved`)."""
        self.check(now, [self._chain.servos[i] for i in starved.nonzero()[0]])

    def check(self, now: float, servos: list[ServoState] | None = None) -> None:
        """Read Bus Watchdog from servos that have one; recover the fired ones.

        A firing is reported with what let it happen: a stall of this driver, a bus busy
        with others (timeouts of silent servos), or neither (another program on the port?).

        Args:
            now: The body's clock [s].
            servos: The servos to check (default: every online one).
        """
        chain = self._chain
        if not self.watchdog_s:
            return
        mono = time.monotonic()
        unfed, gap = self.unfed_s(mono), self.gap_s(mono)  # before this read feeds them
        looked = [s for s in (chain.servos if servos is None else servos)
                  if s.online and s.fresh]
        watched = [s for s in looked if s.watchdog_supported]
        replies = chain.group_read(watched, *proto.WATCHDOG_BLOCK)
        chain.bus.watchdog_checked(
            [s.id for s in looked if not s.watchdog_supported or replies[s.id].ok])
        fired = [
            s for s in watched
            if replies[s.id].ok and replies[s.id].data[0] == ct.BUS_WATCHDOG_ERROR
        ]
        if not fired:
            return
        threshold = STALL_FRACTION * self.watchdog_s
        unfed_s = max(float(unfed[s.index]) for s in fired)
        if unfed_s <= threshold:
            stall = "(seen by the periodic check: another program on the port?)"
        elif gap > threshold:
            stall = f"after a {unfed_s * 1000.0:.0f} ms stall of this driver"
        else:
            stall = (f"after {unfed_s * 1000.0:.0f} ms without an instruction for them (the "
                     "bus was busy: timeouts of silent servos?)")
        fired = [s for s in fired if self.recover(s, now)]
        for s in fired:
            s.message = (f"bus watchdog ({self.watchdog_s * 1000.0:.0f} ms) fired {stall}; "
                         f"cleared, holding where it stopped (with {len(fired) - 1} others)")
        self.firings += len(fired)
        self._log.add(
            f"bus watchdog ({self.watchdog_s * 1000.0:.0f} ms) fired on {names(fired)} "
            f"{stall}: they stopped and refused goals until it was cleared; cleared, "
            f"holding where they stopped (firings so far: {self.firings})"
        )

    def recover(self, s: ServoState, now: float) -> bool:
        """Clear a fired Bus Watchdog: goal toward the measured position, re-arm.

        Returns:
            False when the servo was not read in this call (the next check does it).
        """
        chain = self._chain
        if not s.fresh:
            return False
        s.watchdog_firings += 1
        s.watchdog_unreported = True
        s.watchdog_reported_until = time.monotonic() + EVENT_REPORT_S
        chain.write(s, "bus_watchdog", 0)
        chain.write_goal(s, s.q, now)
        chain.st.hold[s.index] = s.limited(s.q)
        if chain.cfg.safety.watchdog_ms:
            chain.write(s, "bus_watchdog", chain.cfg.safety.watchdog_register)
        return True


class OfflineProbe:
    """Probes every offline servo at once and brings back those that answer.

    Args:
        chain: The servos.
        log: Where faults are reported.
        reinit: Re-initialises one servo that answers again; returns whether it worked.
    """

    def __init__(
        self,
        chain: ServoChain,
        log: FaultLog,
        reinit: Callable[[ServoState, float], bool],
    ) -> None:
        self._chain = chain
        self._log = log
        self._reinit = reinit
        self._next_t = -float("inf")
        self._online_before: set[int] = set()

    def soon(self) -> None:
        """Probe at the next cycle."""
        self._next_t = -float("inf")

    def note_losses(self) -> None:
        """Report servos that went offline together since the last call."""
        if len(self._online_before) == self._chain.st.n and self._chain.st.online.all():
            return
        online = {s.id for s in self._chain.servos if s.online}
        lost = [s for s in self._chain.servos if s.id in self._online_before - online]
        if len(lost) > 1:
            self._log.add(
                f"{len(lost)} servos stopped answering together: {names(lost)} (a broken "
                f"cable or chain?); the others go on, these are probed every "
                f"{self._chain.cfg.safety.retry_period_s:g} s"
            )
        self._online_before = online

    def step(self, now: float) -> None:
        """When due, ask every offline servo at once; re-initialise those that answer."""
        chain = self._chain
        if now < self._next_t or chain.st.online.all():
            return
        offline = [s for s in chain.servos if not s.online]
        self._next_t = now + chain.cfg.safety.retry_period_s
        replies = chain.bus.sync_read(
            [s.id for s in offline], proto.CYCLE_READ_ADDRESS, proto.CYCLE_READ_LENGTH,
            fast=False,
        )
        answered = [s for s in offline if replies[s.id].comm == 0]
        start = time.monotonic()
        back = []
        for k, s in enumerate(answered):
            if k and time.monotonic() - start > REINIT_BUDGET_S:
                self._next_t = now  # the rest in the next cycle
                break
            if self._reinit(s, now):
                back.append(s)
        if len(back) > 1:
            self._log.add(f"{len(back)} servos answer again: {names(back)}; back at their "
                          "measured positions")
        self._online_before |= {s.id for s in back}

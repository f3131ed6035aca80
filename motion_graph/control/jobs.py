"""Periodic optional work (markers, target frames, diagnostics) done in stages between ticks.

Building a few kB of messages costs milliseconds in Python: done in one go inside a control
tick it makes that tick miss its deadline. A job is a generator that yields between stages
of a fraction of a millisecond; :class:`StagedJobs` runs at most one stage of each job per
tick, and only when the time left before the next deadline is more than 1.5 times what that
stage cost before, plus a reserve. A stage that waited ``max_delay_s`` runs anyway, so every
job finishes.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass

JobStart = Callable[[], Iterator[None]]
"""Starts a job: a generator that does one stage per ``next()``."""


@dataclass
class _Periodic:
    period_s: float
    catch_up_s: float
    start: JobStart
    next_s: float = 0.0


class _Running:
    __slots__ = ("gen", "stage", "waiting_since_s")

    def __init__(self, gen: Iterator[None], waiting_since_s: float) -> None:
        self.gen = gen
        self.stage = 0
        self.waiting_since_s = waiting_since_s


class StagedJobs:
    """Named periodic jobs, each run stage by stage when the control loop has time.

    Args:
        max_delay_s: Longest wait of a stage for a tick with time to spare [s].
        time_left_s: Time before the next deadline [s], or None when there is no deadline
            (then every stage runs at once).
        reserve_s: Time a stage must leave before the deadline [s]: with half the period,
            optional work only fills ticks that used less than half of theirs, so it does
            not pile onto a tick that already did more than usual (new input to take).
    """

    def __init__(self, max_delay_s: float,
                 time_left_s: Callable[[], float | None] = lambda: None,
                 reserve_s: float = 0.0) -> None:
        self.max_delay_s = max_delay_s
        self.time_left_s = time_left_s
        self.reserve_s = reserve_s
        self._jobs: dict[str, _Periodic] = {}
        self._running: dict[str, _Running] = {}
        self._cost_s: dict[tuple[str, int], float] = {}

    def add(self, name: str, period_s: float, start: JobStart, catch_up_s: float) -> None:
        """Run ``start``'s job every ``period_s`` [s].

        Args:
            name: The job.
            period_s: Its period, on the clock :meth:`run` is given [s].
            start: Starts one run of it.
            catch_up_s: After a stall, the schedule restarts no more than this far back [s].
        """
        self._jobs[name] = _Periodic(period_s, catch_up_s, start)

    def schedule_from(self, now_s: float, *names: str) -> None:
        """Make the jobs ``names`` (default: all) due at ``now_s`` [s] (a new clock or start)."""
        for name in names or tuple(self._jobs):
            self._jobs[name].next_s = now_s

    def clear(self) -> None:
        """Drop the unfinished runs (of an earlier activation)."""
        self._running.clear()

    def running(self, name: str) -> bool:
        """Whether a run of ``name`` is unfinished."""
        return name in self._running

    def run(self, name: str, now_s: float, enabled: bool = True) -> None:
        """Start ``name`` when due (and ``enabled``), then run its next stage if it fits.

        Args:
            name: The job.
            now_s: The time on the job's clock [s].
            enabled: False skips a due run (its schedule still advances).
        """
        run = self._running.get(name)
        if run is None:
            job = self._jobs[name]
            if now_s < job.next_s:
                return
            job.next_s = max(job.next_s + job.period_s, now_s - job.catch_up_s)
            if not enabled:
                return
            run = self._running[name] = _Running(job.start(), time.monotonic())
        key = (name, run.stage)
        overdue = time.monotonic() - run.waiting_since_s > self.max_delay_s
        left = self.time_left_s()
        if (left is not None and not overdue
                and left - 1.5 * self._cost_s.get(key, 0.0) < self.reserve_s):
            return
        t = time.perf_counter()
        try:
            next(run.gen)
            run.stage += 1
            run.waiting_since_s = time.monotonic()
        except StopIteration:
            del self._running[name]
        cost = time.perf_counter() - t
        self._cost_s[key] = max(cost, 0.9 * self._cost_s.get(key, cost))

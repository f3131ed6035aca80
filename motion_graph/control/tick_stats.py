"""Tick durations, deadline misses and input ages of a control loop, for ``/diagnostics``."""

from __future__ import annotations

import time
from collections import deque

import numpy as np


class TickStats:
    """Tick durations and deadline misses since the last :meth:`take`."""

    def __init__(self) -> None:
        self.durations_us: deque[float] = deque(maxlen=5000)
        self.person_age_ms: deque[float] = deque(maxlen=5000)
        self.lateness_max_us = 0.0
        self.missed = 0
        self.missed_total = 0
        self.ticks_total = 0
        self.errors_total = 0
        self._window_start = time.monotonic()

    def add(self, duration_us: float, missed: int) -> None:
        """Record one tick [µs] and the deadlines missed before it."""
        self.durations_us.append(duration_us)
        self.ticks_total += 1
        self.missed += missed
        self.missed_total += missed

    def add_lateness(self, lateness_us: float) -> None:
        """Record how long after its deadline a tick started [µs]."""
        if lateness_us > self.lateness_max_us:
            self.lateness_max_us = lateness_us

    def add_person_age(self, age_ms: float) -> None:
        """Record how old the newest person transform a tick used was [ms]."""
        self.person_age_ms.append(age_ms)

    def take(self) -> dict[str, object]:
        """Summary of the window, then start a new one."""
        d = np.array(self.durations_us) if self.durations_us else np.zeros(1)
        a = np.array(self.person_age_ms) if self.person_age_ms else None
        now = time.monotonic()
        out: dict[str, object] = {
            "window [s]": f"{now - self._window_start:.4f}",
            "ticks in window": len(self.durations_us),
            "tick mean [us]": f"{float(d.mean()):.0f}",
            "tick p50 [us]": f"{float(np.median(d)):.0f}",
            "tick p99 [us]": f"{float(np.percentile(d, 99)):.0f}",
            "tick max [us]": f"{float(d.max()):.0f}",
            "start lateness max [us]": f"{self.lateness_max_us:.0f}",
            "missed deadlines in window": self.missed,
            "missed deadlines total": self.missed_total,
            "ticks total": self.ticks_total,
            "tick errors total": self.errors_total,
            "person input age p50 [ms]": "" if a is None else f"{float(np.median(a)):.1f}",
            "person input age max [ms]": "" if a is None else f"{float(a.max()):.1f}",
        }
        self.durations_us.clear()
        self.person_age_ms.clear()
        self.missed = 0
        self.lateness_max_us = 0.0
        self._window_start = now
        return out

"""How many missed deadlines a control loop may have on this host, right now.

A virtual machine's host takes its CPUs away for milliseconds at a time (steal time). A
thread asleep when that happens wakes late, whatever its priority, and a 200 Hz loop counts
a tick that starts more than 1.5 periods after the one before as a missed deadline
(:mod:`motion_graph.control.loop`). On a quiet host that is 0 %; on a busy one a bare
``SCHED_FIFO`` loop that does nothing but sleep to its deadlines was measured missing
0.4–1.9 % of them (2-vCPU Firecracker VM, December 2026), while the motion node beside it
missed 0.7–1.1 %.

So a test that claims "this fault costs the control loop at most 1 % of its deadlines" runs
this reference loop beside the node, over the same seconds, and allows the node the
reference's share on top (:func:`allowed_missed`). The reference sleeps to absolute deadlines
on the monotonic clock at the node's priority and period, and does no work, so it adds no
load: every deadline it misses was the host's.

Run as a child process::

    python test/_deadlines.py PERIOD_S PRIORITY DURATION_S

It prints ``reference ticks N late M`` at the end.
"""

from __future__ import annotations

import contextlib
import math
import os
import re
import sys
import time
from dataclasses import dataclass
from pathlib import Path

LATE_FACTOR = 1.5
"""A tick starting more than this many periods after the previous one is late (as the node)."""
SIGMAS = 3.0
"""Counting noise allowed on the reference's count (Poisson: sqrt of the expected count)."""


@dataclass(frozen=True)
class Reference:
    """What the reference loop measured: ticks run and ticks late."""

    ticks: int
    late: int

    @property
    def fraction(self) -> float:
        """Late ticks per tick (0 when it ran none)."""
        return self.late / self.ticks if self.ticks else 0.0


def reference_script() -> Path:
    """This file, to run as the reference loop's child process."""
    return Path(__file__)


def read_reference(text: str) -> Reference:
    """Parse the reference loop's last line; raises ``ValueError`` when it is missing."""
    m = re.search(r"reference ticks (\d+) late (\d+)", text)
    if m is None:
        raise ValueError(f"the reference loop printed no 'reference ticks N late M': {text!r}")
    return Reference(int(m.group(1)), int(m.group(2)))


def allowed_missed(ticks: int, own_fraction: float, reference: Reference) -> float:
    """Missed deadlines a loop of ``ticks`` ticks may have: its own share plus the host's.

    Args:
        ticks: Ticks the loop under test ran.
        own_fraction: The share the test allows the loop itself (e.g. 0.01).
        reference: The reference loop's count over the same seconds.

    Returns:
        ``own_fraction * ticks`` plus the host's expected count for ``ticks`` ticks, plus
        :data:`SIGMAS` standard deviations of that count (the two loops' late ticks are
        samples of the same host, not the same events). On a quiet host (0 late) it is
        exactly ``own_fraction * ticks``.
    """
    host = reference.fraction * ticks
    return own_fraction * ticks + host + (SIGMAS * math.sqrt(host) if host > 0 else 0.0)


def run(period_s: float, priority: int, duration_s: float) -> Reference:
    """Sleep to ``period_s`` deadlines for ``duration_s``; count the late ticks."""
    with contextlib.suppress(OSError):
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    late_after = LATE_FACTOR * period_s
    deadline = start = time.monotonic()
    last: float | None = None
    ticks = late = dropped = 0
    while True:
        delay = deadline - time.monotonic()
        if delay > 0.0:
            time.sleep(delay)
        now = time.monotonic()
        if now - start >= duration_s:
            return Reference(ticks, late)
        # counted as the node's ControlLoop counts: a late start, plus the deadlines dropped
        late += (1 + dropped) if last is not None and now - last > late_after else dropped
        dropped = 0
        last = now
        ticks += 1
        deadline += period_s
        if now - deadline > period_s:  # fell behind: no burst of catch-up ticks
            dropped = int((now - deadline) / period_s)
            deadline = now


def main(argv: list[str]) -> int:
    period_s, priority, duration_s = float(argv[0]), int(argv[1]), float(argv[2])
    ref = run(period_s, priority, duration_s)
    print(f"reference ticks {ref.ticks} late {ref.late}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

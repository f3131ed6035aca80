"""A periodic control loop on a thread of its own, as a real-time robot stack runs one.

ros2_control's ``controller_manager`` runs its update loop in a dedicated thread at
``SCHED_FIFO`` priority when it may (and warns when it may not), sleeping to absolute
deadlines. :class:`ControlLoop` does the same for a Python callback:

* The thread sleeps until the next deadline on the monotonic clock (``deadline += period``),
  so a tick's own duration and the executor's work do not shift the rate; after falling more
  than a period behind it restarts the schedule from now instead of bursting.
* With ``priority`` > 0 it switches itself to ``SCHED_FIFO`` at that priority, so other
  processes on the machine (``SCHED_OTHER``) cannot delay its wake-up. Refused (no
  ``CAP_SYS_NICE``, no ``ulimit -r``): it runs at normal priority and says why
  (:attr:`ControlLoop.priority_error`; the caller logs a warning).
* Python gives the GIL to a waiting thread only every :func:`sys.getswitchinterval` (5 ms by
  default, a whole period at 200 Hz); the node sets it shorter (:func:`sys.setswitchinterval`)
  so a woken control thread gets the GIL from another Python thread within that time.

The inputs the control thread reads are delivered by threads it does not own (the
middleware's receive threads, the executor): :func:`renice_threads` gives the process's
other threads a larger CPU share (a negative nice value), so a busy machine does not keep
them off the CPU for tens of ms; :func:`set_threads_fifo` puts the middleware's threads
(by name) into ``SCHED_FIFO`` below the control thread, as a real-time deployment configures
its DDS receive threads.

A tick is *late* when it starts more than 1.5 periods after the previous one, on the
monotonic clock; it then counts as one missed deadline plus one for each deadline the loop
dropped to catch up (no burst of ticks after a stall).
"""

from __future__ import annotations

import gc
import os
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

MISSED_FACTOR = 1.5
"""A tick starting more than this many periods after the previous one missed its deadline."""


def set_fifo_priority(priority: int) -> str:
    """Put the calling thread into ``SCHED_FIFO`` at ``priority``; "" or why it failed.

    Args:
        priority: 1..99; 0 leaves the thread at normal scheduling.
    """
    if priority <= 0:
        return ""
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (OSError, AttributeError) as exc:  # EPERM without CAP_SYS_NICE / rtprio limit
        return f"{type(exc).__name__}: {exc}"
    return ""


def renice_threads(nice: int, exclude: set[int]) -> str:
    """Set the nice value of every thread of this process but ``exclude``; "" or the error.

    Args:
        nice: -20..19 (negative needs ``CAP_SYS_NICE`` or ``RLIMIT_NICE``).
        exclude: Native thread ids to leave alone (the control thread).
    """
    try:
        tids = [int(t) for t in os.listdir("/proc/self/task")]
    except OSError as exc:
        return f"{type(exc).__name__}: {exc}"
    for tid in tids:
        if tid in exclude:
            continue
        try:
            os.setpriority(os.PRIO_PROCESS, tid, nice)
        except ProcessLookupError:  # the thread ended meanwhile
            continue
        except OSError as exc:
            return f"{type(exc).__name__}: {exc}"
    return ""


def set_threads_fifo(prefix: str, priority: int) -> tuple[int, str]:
    """Put this process's threads named ``prefix...`` into ``SCHED_FIFO`` at ``priority``.

    Returns:
        How many threads were changed, and "" or the error that stopped it.
    """
    changed = 0
    try:
        tids = os.listdir("/proc/self/task")
    except OSError as exc:
        return 0, f"{type(exc).__name__}: {exc}"
    for tid in tids:
        try:
            with open(f"/proc/self/task/{tid}/comm", encoding="utf-8") as f:
                name = f.read().strip()
            if name.startswith(prefix):
                os.sched_setscheduler(int(tid), os.SCHED_FIFO, os.sched_param(priority))
                changed += 1
        except (FileNotFoundError, ProcessLookupError):  # the thread ended meanwhile
            continue
        except OSError as exc:
            return changed, f"{type(exc).__name__}: {exc}"
    return changed, ""


class ControlLoop:
    """Calls ``tick(missed)`` every ``period_s`` from its own thread until :meth:`stop`.

    Args:
        period_s: Period [s] (> 0).
        tick: Called once per period with the number of deadlines missed since the previous
            tick (0 when on time; see the module docstring); exceptions are
            the callee's to handle (one that escapes is given to ``on_error`` and the loop
            goes on).
        priority: ``SCHED_FIFO`` priority of the thread (1..99), 0 for normal scheduling.
        on_error: Called with an exception that escaped ``tick``.
        name: Thread name.
    """

    def __init__(
        self,
        period_s: float,
        tick: Callable[[int], None],
        *,
        priority: int = 0,
        on_error: Callable[[BaseException], None] | None = None,
        name: str = "control_loop",
    ) -> None:
        if not period_s > 0.0:
            raise ValueError(f"period_s must be > 0 [s], got {period_s!r}")
        self.period_s = float(period_s)
        self.priority = int(priority)
        self.priority_error = ""
        """Why ``SCHED_FIFO`` was refused ("" when it was applied or not asked for)."""
        self.next_deadline_s = 0.0
        """``time.monotonic()`` at which the next tick is due (read it from ``tick``)."""
        self.lateness_s = 0.0
        """How long after its deadline the current tick started [s] (read it from ``tick``):
        the wake-up latency of the thread, or an overrun of the tick before."""
        self.native_id: int | None = None
        """The thread's kernel id, once started."""
        self._tick = tick
        self._on_error = on_error
        self._stop = threading.Event()
        self._started = threading.Event()
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)

    @property
    def realtime(self) -> bool:
        """Whether the thread runs at ``SCHED_FIFO`` (valid once :meth:`start` returned)."""
        return self.priority > 0 and not self.priority_error

    def start(self) -> None:
        """Start the thread; returns once it applied (or failed to apply) its priority."""
        self._thread.start()
        self._started.wait(5.0)

    def stop(self, timeout_s: float = 2.0) -> None:
        """Stop after the current tick and wait for the thread (not from the thread itself)."""
        self._stop.set()
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join(timeout_s)

    @property
    def running(self) -> bool:
        """Whether the thread is alive."""
        return self._thread.is_alive()

    def _run(self) -> None:
        self.native_id = threading.get_native_id()
        self.priority_error = set_fifo_priority(self.priority)
        self._started.set()
        period = self.period_s
        late_after = MISSED_FACTOR * period
        stop = self._stop
        deadline = time.monotonic()
        last_start: float | None = None
        dropped = 0  # deadlines skipped when the schedule restarted
        while not stop.is_set():
            delay = deadline - time.monotonic()
            if delay > 0.0:
                time.sleep(delay)
                if stop.is_set():
                    break
            start = time.monotonic()
            missed = (1 + dropped) if (last_start is not None
                                       and start - last_start > late_after) else dropped
            dropped = 0
            last_start = start
            self.next_deadline_s = deadline + period
            self.lateness_s = start - deadline
            try:
                self._tick(missed)
            except Exception as exc:  # keep the loop alive; the owner reports it
                if self._on_error is not None:
                    self._on_error(exc)
            deadline += period
            now = time.monotonic()
            if now - deadline > period:  # fell behind: no burst of catch-up ticks
                dropped = int((now - deadline) / period)
                deadline = now


@dataclass(frozen=True)
class LoopScheduling:
    """How a control loop and the threads feeding it are scheduled.

    Attributes:
        priority: ``SCHED_FIFO`` priority of the control thread (1..99), 0: normal.
        other_threads_nice: Nice value of the process's other threads, 0: leave them.
        middleware_priority: ``SCHED_FIFO`` priority of the threads named
            ``middleware_prefix...`` (they deliver the inputs), 0: leave them.
        middleware_prefix: Name prefix of the middleware's threads.
        switch_interval_s: :func:`sys.setswitchinterval` for the process [s], 0: leave it.
    """

    priority: int = 0
    other_threads_nice: int = 0
    middleware_priority: int = 0
    middleware_prefix: str = ""
    switch_interval_s: float = 0.0


def start_control_loop(
    period_s: float,
    tick: Callable[[int], None],
    scheduling: LoopScheduling,
    *,
    on_error: Callable[[BaseException], None] | None = None,
    name: str = "control_loop",
) -> tuple[ControlLoop, int, list[str]]:
    """Start a :class:`ControlLoop` scheduled as ``scheduling`` says.

    Python's cyclic collector would scan every object of the process (robot model,
    middleware, messages) in a full collection, tens of ms inside a tick: what exists now is
    frozen first, so collections only look at objects made since (:func:`stop_control_loop`
    unfreezes them).

    Returns:
        The running loop, how many middleware threads went to ``SCHED_FIFO``, and a warning
        for each setting that was refused (the loop runs anyway).
    """
    if scheduling.switch_interval_s > 0.0:
        sys.setswitchinterval(scheduling.switch_interval_s)
    gc.collect()
    gc.freeze()
    loop = ControlLoop(period_s, tick, priority=scheduling.priority, on_error=on_error,
                       name=name)
    loop.start()
    warnings = []
    nice = scheduling.other_threads_nice
    if nice != 0 and (err := renice_threads(nice, {loop.native_id or -1})):
        warnings.append(f"could not set the nice value {nice} of the other threads ({err}): "
                        "inputs may arrive late on a busy machine")
    middleware, n = scheduling.middleware_priority, 0
    if middleware > 0:
        n, err = set_threads_fifo(scheduling.middleware_prefix, middleware)
        if err:
            warnings.append(f"could not run the middleware threads at SCHED_FIFO {middleware} "
                            f"({err}): inputs may arrive late on a busy machine")
    if loop.priority_error:
        warnings.append(
            f"could not run the control thread at SCHED_FIFO priority {loop.priority} "
            f"({loop.priority_error}): it runs at normal priority and may miss deadlines on a "
            "busy machine; give the process CAP_SYS_NICE or an rtprio limit (ulimit -r, "
            "/etc/security/limits.conf), or set its priority to 0")
    return loop, n, warnings


def stop_control_loop(loop: ControlLoop) -> None:
    """Stop a loop :func:`start_control_loop` started (after its current tick)."""
    loop.stop()
    gc.unfreeze()  # what start froze may be garbage by now (a reloaded engine)

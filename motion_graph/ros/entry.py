"""The one ``main()`` every node executable shares.

It calls ``rclpy.init()`` explicitly, spins the node, treats a stop signal and an external
shutdown as a normal end, reports bad parameters (and the package's own errors) as exit
code 1, and always cleans up in ``finally``, so the same code runs on older ROS 2
distributions.

Stop signals: SIGINT and SIGTERM (:data:`STOP_SIGNALS`; rclpy's handlers see them too and
shut the context down), and what a node adds (SIGHUP: the terminal closed). They are noted,
never raised as ``KeyboardInterrupt``; the spin ends within :data:`SPIN_POLL_S` of one. A
node that drives hardware gives a ``stop`` hook (a robot's torque off), called on the signal
by a thread of its own within a millisecond, and again first when the spin ends.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import traceback
from collections.abc import Callable, Collection, Sequence
from typing import TypeVar

import rclpy
import rclpy.exceptions
from rclpy.executors import (
    Executor,
    ExternalShutdownException,
    MultiThreadedExecutor,
    SingleThreadedExecutor,
)
from rclpy.node import Node

from motion_graph.control.loop import set_fifo_priority
from motion_graph.errors import MotionGraphError

N = TypeVar("N", bound=Node)

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
"""Signals that end every node's spin: Ctrl-C, ``kill``, ``ros2 launch``'s shutdown."""
SPIN_POLL_S = 0.1
"""Longest the spin waits before it looks again for a stop signal or a shutdown [s]."""
STOP_PRIORITY = 70
"""``SCHED_FIFO`` priority of the thread that calls a node's ``stop`` hook on a signal: above
the control and bus loops (50 by default), since a torque off is the most urgent work."""


def _watch_signals(
    extra: Collection[signal.Signals], first: Callable[[], None], priority: int
) -> tuple[threading.Event, Callable[[], None]]:
    """Note :data:`STOP_SIGNALS` and ``extra`` and call ``first`` on each; the note, an undo.

    Call it before ``rclpy.init``, whose handlers then chain to these. Python runs signal
    handlers in the main thread between bytecodes, and the main thread may wait in the
    executor. The C-level handler also writes the signal's number to the wakeup fd, so a
    thread reading it sets the note and calls ``first`` within a millisecond, at
    ``SCHED_FIFO`` ``priority`` when that is > 0 and allowed (a loaded machine then cannot
    delay a torque off).
    """
    signalled = threading.Event()
    if threading.current_thread() is not threading.main_thread():
        return signalled, lambda: None
    signals = {*STOP_SIGNALS, *extra}
    r, w = os.pipe()
    os.set_blocking(w, False)
    previous_fd = signal.set_wakeup_fd(w, warn_on_full_buffer=False)
    previous = {sig: signal.signal(sig, lambda *_: signalled.set()) for sig in signals}
    wanted = {int(sig) for sig in signals}

    def watch() -> None:
        set_fifo_priority(priority)  # "" or why not: it then runs at normal scheduling
        while True:
            try:
                data = os.read(r, 64)
            except OSError:
                return
            if not data:
                return
            if wanted & set(data):
                signalled.set()
                try:
                    first()
                except Exception:  # the spin still ends (the note), and the node's
                    traceback.print_exc()  # clean-up calls ``stop`` once more

    watcher = threading.Thread(target=watch, name="signal_watch", daemon=True)
    watcher.start()

    def undo() -> None:
        signal.set_wakeup_fd(previous_fd)
        for sig, handler in previous.items():
            if handler is not None:  # None: not set from Python, nothing to give back
                signal.signal(sig, handler)
        os.close(w)  # the watcher reads EOF and ends
        watcher.join(1.0)
        os.close(r)

    return signalled, undo


def run_node(
    exe: str,
    factory: Callable[[], N],
    args: Sequence[str] | None = None,
    release: Callable[[N], None] | None = None,
    *,
    stop: Callable[[N], None] | None = None,
    shutdown_signals: Collection[signal.Signals] = (),
    threads: int = 1,
) -> int:
    """Create the node with ``factory``, spin it until shutdown, clean up; return the exit code.

    Args:
        exe: Executable name, for error messages.
        factory: Builds the node (after ``rclpy.init``).
        args: Command-line arguments (default ``sys.argv``).
        release: Called with the node before it is destroyed (e.g. a lifecycle node that
            must let go of its body even when shutdown skipped its transitions).
        stop: Called with the node first, as soon as the spin ends, before the executor is
            shut down (which waits up to 1 s for a running callback), and on a stop signal
            (:data:`STOP_SIGNALS` and ``shutdown_signals``) from the thread that sees it,
            within a millisecond, at ``SCHED_FIFO`` :data:`STOP_PRIORITY` when allowed:
            what must not wait, e.g. a robot's torque off. It must be idempotent and thread
            safe, and leave the ROS handles to ``release``.
        shutdown_signals: Signals that end the spin besides :data:`STOP_SIGNALS`, e.g.
            ``(signal.SIGHUP,)``; the spin ends within :data:`SPIN_POLL_S`.
        threads: Executor threads: 1, a ``SingleThreadedExecutor``; more, a
            ``MultiThreadedExecutor`` (for a node whose services answer during its long
            callbacks, see :mod:`motion_graph.ros.lifecycle_base`).
    """
    made: list[N] = []

    def stop_now() -> None:
        if stop is not None:
            for each in list(made):  # a copy: the clean-up below may clear it meanwhile
                stop(each)

    # SIGINT and SIGTERM also go to rclpy's own handlers, which shut the context down;
    # rclpy.init installs them after these, and they chain to them. Python's default SIGINT
    # handler would raise KeyboardInterrupt at whatever bytecode runs then: inside rclpy's
    # Task constructor that left a half-made Future whose __del__ printed a traceback, and
    # it could cut short the clean-up below. These only note the signal (and call ``stop``
    # from their thread), and the spin looks at the note and at the context every
    # SPIN_POLL_S: rclpy's shutdown does not always wake a waiting executor (it triggers the
    # executors' guard conditions first and shuts the context down after, from another
    # thread), and a signal that comes before rclpy.init would otherwise be lost.
    signalled, undo_signals = _watch_signals(
        shutdown_signals, stop_now, STOP_PRIORITY if stop is not None else 0)
    try:
        rclpy.init(args=None if args is None else list(args))
    except BaseException:
        undo_signals()
        raise
    executor: Executor = (SingleThreadedExecutor() if threads <= 1
                          else MultiThreadedExecutor(num_threads=threads))
    node: N | None = None
    code = 0
    try:
        node = factory()
        made.append(node)
        executor.add_node(node)
        while rclpy.ok() and not signalled.is_set():
            executor.spin_once(timeout_sec=SPIN_POLL_S)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (MotionGraphError, rclpy.exceptions.InvalidParameterValueException) as exc:
        print(f"{exe}: error: {exc}", file=sys.stderr)
        code = 1
    except Exception:
        if rclpy.ok():  # a real failure; after a SIGINT, a callback may race the shutdown
            raise
    finally:
        if node is not None and stop is not None:
            stop(node)
        made.clear()  # no reference from the watcher: the node must go with destroy_node()
        executor.shutdown(timeout_sec=1.0)
        if node is not None:
            if release is not None:
                release(node)
            node.destroy_node()
        rclpy.try_shutdown()
        undo_signals()
    return code

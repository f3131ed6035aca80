"""The one ``main()`` every node executable shares.

It calls ``rclpy.init()`` explicitly, spins the node, treats Ctrl-C and an external shutdown
as a normal end, reports bad parameters (and the package's own errors) as exit code 1, and
always cleans up in ``finally``, so the same code runs on older ROS 2 distributions.
A node that drives hardware can ask for more signals to end the spin (SIGHUP: the
terminal closed) and for a ``stop`` hook that runs first, before the executor's shutdown.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from collections.abc import Callable, Collection, Sequence
from typing import Any, TypeVar

import rclpy
import rclpy.exceptions
from rclpy.executors import (
    Executor,
    ExternalShutdownException,
    MultiThreadedExecutor,
    SingleThreadedExecutor,
)
from rclpy.node import Node

from motion_graph.errors import MotionGraphError

N = TypeVar("N", bound=Node)

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
"""Signals that end every node's spin: Ctrl-C, ``kill``, ``ros2 launch``'s shutdown."""
SPIN_POLL_S = 0.1
"""Longest the spin waits before it looks again for a stop signal or a shutdown [s]."""


def _end_spin_on(
    signals: Collection[signal.Signals], first: Callable[[], None]
) -> Callable[[], None]:
    """Make each of ``signals`` call ``first``, then shut rclpy down; returns an undo.

    Python runs signal handlers in the main thread between bytecodes, and the main thread
    may wait in the executor for seconds. The C-level handler also writes the signal's
    number to the wakeup fd, so a thread reading it acts within a millisecond.
    """
    if not signals or threading.current_thread() is not threading.main_thread():
        return lambda: None
    r, w = os.pipe()
    os.set_blocking(w, False)
    previous_fd = signal.set_wakeup_fd(w, warn_on_full_buffer=False)
    previous = {sig: signal.signal(sig, lambda *_: None) for sig in signals}
    wanted = {int(sig) for sig in signals}

    def watch() -> None:
        while True:
            try:
                data = os.read(r, 64)
            except OSError:
                return
            if not data:
                return
            if wanted & set(data):
                try:
                    first()
                finally:
                    rclpy.try_shutdown()

    watcher = threading.Thread(target=watch, name="signal_watch", daemon=True)
    watcher.start()

    def undo() -> None:
        signal.set_wakeup_fd(previous_fd)
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        os.close(w)  # the watcher reads EOF and ends
        watcher.join(1.0)
        os.close(r)

    return undo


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
            shut down (which waits up to 1 s for a running callback), and on one of
            ``shutdown_signals`` from the thread that sees it: what must not wait, e.g. a
            robot's torque off. It must be idempotent and thread safe, and leave the ROS
            handles to ``release``.
        shutdown_signals: Signals that end the spin as SIGINT and SIGTERM (rclpy's) do,
            e.g. ``(signal.SIGHUP,)``; handled within a millisecond whatever the main
            thread waits in.
        threads: Executor threads: 1, a ``SingleThreadedExecutor``; more, a
            ``MultiThreadedExecutor`` (for a node whose services answer during its long
            callbacks, see :mod:`motion_graph.ros.lifecycle_base`).
    """
    # SIGINT and SIGTERM end the spin through rclpy's own handler, which shuts the context
    # down; rclpy chains to the Python handlers set here first. Python's default SIGINT
    # handler would also raise KeyboardInterrupt at whatever bytecode runs then: inside
    # rclpy's Task constructor that left a half-made Future whose __del__ printed a
    # traceback, and it could cut short the clean-up below. These only note the signal, and
    # the spin below checks both every SPIN_POLL_S: rclpy's shutdown does not always wake a
    # waiting executor (a node with no timer, unconfigured, waited on), and a signal that
    # comes before rclpy.init installed its handler would be lost.
    signalled = threading.Event()
    previous: dict[signal.Signals, Any] = {}
    if threading.current_thread() is threading.main_thread():
        for sig in STOP_SIGNALS:
            previous[sig] = signal.signal(sig, lambda *_: signalled.set())
    rclpy.init(args=None if args is None else list(args))
    made: list[N] = []

    def stop_now() -> None:
        if made and stop is not None:
            stop(made[0])

    undo_signals = _end_spin_on(shutdown_signals, stop_now)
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
        for sig, handler in previous.items():
            if handler is not None:  # None: not set from Python, nothing to give back
                signal.signal(sig, handler)
    return code

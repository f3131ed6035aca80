"""Torque off when the process ends: at interpreter exit always, on signals when asked.

Every :class:`~motion_graph.bodies.dynamixel.DynamixelBody` registers here while open.

* At interpreter exit (normal end, an uncaught exception, ``sys.exit``) an ``atexit`` hook
  stops every open body: torque off, port closed.
* Signals are the program's business, not a driver's: a body installs process-wide
  handlers only when created with ``handle_signals=True`` (a plain script without a
  framework). Then SIGTERM and SIGHUP turn torque off and do what the signal did before
  (call the previous handler, or terminate with the signal). A ROS node leaves
  ``handle_signals`` off: :func:`motion_graph.ros.entry.run_node` ends the spin on SIGINT,
  SIGTERM and SIGHUP and turns torque off first.

SIGKILL cannot be caught: the servos stay torqued and hold their last goal until their
Bus Watchdog (``safety.watchdog_ms``) stops them.
"""

from __future__ import annotations

import atexit
import os
import signal
import threading
import weakref
from types import FrameType
from typing import Any, Protocol


class Stoppable(Protocol):
    """What this module needs of a body."""

    def emergency_stop(self) -> None:
        """Torque off and close, from a signal handler or at exit (best effort)."""


_BODIES: weakref.WeakSet[Any] = weakref.WeakSet()
_PREVIOUS: dict[int, Any] = {}
#: The signals ``handle_signals=True`` takes (SIGINT stays Python's KeyboardInterrupt).
SIGNALS = (signal.SIGTERM, signal.SIGHUP)


def register(body: Stoppable) -> None:
    """Stop ``body`` at exit (and on the handled signals)."""
    _BODIES.add(body)


def unregister(body: Stoppable) -> None:
    """``body`` is closed: nothing to stop any more."""
    _BODIES.discard(body)


def stop_all() -> None:
    """Stop every registered body (torque off, port closed)."""
    for body in list(_BODIES):
        body.emergency_stop()


def _on_signal(signum: int, frame: FrameType | None) -> None:
    stop_all()
    previous = _PREVIOUS.get(signum, signal.SIG_DFL)
    if callable(previous):
        previous(signum, frame)
    elif previous != signal.SIG_IGN:
        signal.signal(signum, signal.SIG_DFL)
        os.kill(os.getpid(), signum)


def install_signal_handlers() -> bool:
    """Take SIGTERM and SIGHUP (see the module docstring); False outside the main thread."""
    if threading.current_thread() is not threading.main_thread():
        return False
    for sig in SIGNALS:
        current = signal.getsignal(sig)
        if current is _on_signal:
            continue
        _PREVIOUS[sig] = current
        signal.signal(sig, _on_signal)
    return True


atexit.register(stop_all)

"""Why the body holds its posture instead of following commands, and the holds themselves.

Two reasons, checked in every :meth:`~motion_graph.bodies.dynamixel.DynamixelBody.read`:

* **Stale commands**: no ``send()`` for ``command_timeout_s`` while enabled. Every servo
  read in this call is held where it was measured; the next ``send()`` ends it.
* **Hardware errors**, as ``on_hardware_error`` says: ``report`` does nothing more;
  ``hold`` holds every servo and ignores ``send()`` until no servo reports an error;
  ``torque_off`` tells the body to turn every servo off and disable itself.

A hold walks each goal to the hold target at the joint's speed limit and keeps writing it
every cycle (:meth:`~motion_graph.bodies.dynamixel.chain.ServoChain.hold_step`), so neither
the hold nor the first command after it steps further than one cycle allows.
"""

from __future__ import annotations

import math

import numpy as np

from motion_graph.bodies.dynamixel.chain import ServoChain
from motion_graph.bodies.dynamixel.faults import hardware_errors


class Holds:
    """The hold state of the body (see the module docstring).

    Args:
        chain: The servos.
    """

    def __init__(self, chain: ServoChain) -> None:
        self._chain = chain
        #: Why ``send()`` is ignored (a hardware error), or None.
        self.reason: str | None = None
        #: The command stream timed out; the servos hold their measured posture.
        self.stale = False
        #: Times the command stream went stale.
        self.stale_holds = 0
        self._last_cmd_t = -math.inf
        self._enable_t = -math.inf

    def enabled(self, now: float) -> None:
        """Torque went on at ``now``: no reason to hold, the command timeout starts."""
        self._enable_t = now
        self.stale = False
        self.reason = None

    def disabled(self) -> None:
        """Torque went off: nothing to hold."""
        self.stale = False
        self._chain.st.hold[:] = np.nan

    def commanded(self, now: float) -> None:
        """``send()`` was called at ``now``."""
        self._last_cmd_t = now

    def step(self, now: float, enabled: bool) -> str | None:
        """Apply the hardware-error policy, start a stale hold when due, walk the holds.

        Returns:
            A reason to turn every servo off and disable the body (``torque_off``), or None.
        """
        off = self._error_policy(enabled)
        if off is not None:
            return off
        cfg = self._chain.cfg.safety
        quiet_s = now - max(self._last_cmd_t, self._enable_t)
        if enabled and not self.stale and self.reason is None and quiet_s > cfg.command_timeout_s:
            self.stale = True
            self.stale_holds += 1
            self._chain.start_hold()
        if enabled:
            self._chain.hold_step(now)
        return None

    def _error_policy(self, enabled: bool) -> str | None:
        what = hardware_errors(self._chain.servos)
        if not what:
            if self.reason is not None and self.reason.startswith("hardware error"):
                self.reason = None
                if not self.stale:
                    self._chain.st.hold[:] = np.nan  # commands take over from the goals
            return None
        policy = self._chain.cfg.safety.on_hardware_error
        if policy == "hold" and enabled:
            if self.reason is None:
                self._chain.start_hold()
            self.reason = f"hardware error on {what}"
        elif policy == "torque_off" and enabled:
            self.reason = None
            return f"torque off after hardware error on {what}"
        return None

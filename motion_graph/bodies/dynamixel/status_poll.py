"""The slow status reads: one group read per cycle, every ``diagnostics_period_s``.

Only of the servos read in the same cycle: one that just failed would cost another timeout,
and its watchdog-fed neighbours the wait.

Three reads on three consecutive cycles, so no cycle carries more than one:

0. Torque Enable .. Hardware Error Status (7 bytes): torque as the servos say, and
   hardware errors (also read at once when a status packet has the Alert bit);
1. Present Current/Load .. Present Temperature (21 bytes): effort, voltage, temperature;
2. Bus Watchdog (1 byte): a fired watchdog this driver did not see coming is cleared
   (:meth:`~motion_graph.bodies.dynamixel.faults.WatchdogMonitor.check`).
"""

from __future__ import annotations

import math

from motion_graph.bodies.dynamixel import control_table as ct
from motion_graph.bodies.dynamixel import protocol as proto
from motion_graph.bodies.dynamixel.chain import ServoChain
from motion_graph.bodies.dynamixel.faults import WatchdogMonitor


class StatusPoll:
    """Runs the three status reads in turn (see the module docstring).

    Args:
        chain: The servos.
        watchdog: Checks the Bus Watchdog in the third read.
    """

    def __init__(self, chain: ServoChain, watchdog: WatchdogMonitor) -> None:
        self._chain = chain
        self._watchdog = watchdog
        self._next_t = math.inf
        self._stage = 0

    def start(self, now: float) -> None:
        """Poll from the next cycle on."""
        self._next_t = now
        self._stage = 0

    def step(self, now: float) -> None:
        """The next status read, when due."""
        if now < self._next_t:
            return
        chain, stage = self._chain, self._stage
        online = [s for s in chain.online() if s.fresh]  # not the ones that just failed
        if stage == 0:
            replies = chain.group_read(online, *proto.TORQUE_BLOCK)
            for s in online:
                r = replies[s.id]
                if r.ok:
                    s.torque = r.data[0] == 1
                    hw = r.data[6]
                    if hw and hw != s.hw_error:
                        s.message = "hardware error: " + ", ".join(ct.hardware_error_names(hw))
                    s.hw_error = hw
                else:
                    chain.maybe_offline(s)
        elif stage == 1:
            replies = chain.group_read(online, *proto.STATUS_BLOCK)
            for s in online:
                r = replies[s.id]
                if r.ok:
                    info = s.joint.info
                    raw = int.from_bytes(r.data[0:2], "little", signed=True)
                    s.effort = raw * info.effort_unit
                    s.voltage_v = int.from_bytes(r.data[18:20], "little") * ct.VOLTAGE_UNIT_V
                    s.temperature_c = float(r.data[20])
                else:
                    chain.maybe_offline(s)
        else:
            self._watchdog.check(now)
        self._stage = (stage + 1) % 3
        if self._stage == 0:
            self._next_t = now + chain.cfg.safety.diagnostics_period_s

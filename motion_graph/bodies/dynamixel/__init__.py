"""DYNAMIXEL X-series servos as a body: control tables, config files, the bus and the driver.

* :class:`DynamixelBody` (``driver``): the :class:`~motion_graph.bodies.base.Body`.
* :func:`load_servo_config` (``config``): ``config/servos/*.yaml``.
* ``diagnostics``: what ``DynamixelBody.diagnostics()`` returns.
* ``control_table``: model facts (addresses, units, firmware features).
* ``protocol``: Protocol 2.0 framing and :func:`wire_time_ms`, the bus time of a cycle.
* ``bus``: transactions on the ROBOTIS SDK that report failures instead of raising.
* ``cycle_packets``: the cycle's Sync Write and Fast Sync Read reply, precomputed and
  checked block by block.
* ``servo_state``, ``chain``: the servos' state, the cycle read and every goal write.
* ``servo_setup``, ``faults``: configuring servos; stalls, watchdogs, silent servos.
* ``safety``: the rate limit and clamp as a pure function; ``process_exit``: torque off
  at exit and (when asked) on signals.

See ``docs/dynamixel.md``.
"""

from motion_graph.bodies.dynamixel.config import (
    BusConfig,
    JointServo,
    PositionGains,
    SafetyConfig,
    ServoConfig,
    load_servo_config,
    parse_servo_config,
)
from motion_graph.bodies.dynamixel.diagnostics import (
    BusDiagnostics,
    BusTiming,
    OpTiming,
    ServoStatus,
)
from motion_graph.bodies.dynamixel.driver import DynamixelBody
from motion_graph.bodies.dynamixel.protocol import wire_time_ms

__all__ = [
    "BusConfig",
    "BusDiagnostics",
    "BusTiming",
    "DynamixelBody",
    "JointServo",
    "OpTiming",
    "PositionGains",
    "SafetyConfig",
    "ServoConfig",
    "ServoStatus",
    "load_servo_config",
    "parse_servo_config",
    "wire_time_ms",
]

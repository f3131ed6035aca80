"""A DYNAMIXEL Protocol 2.0 bus emulator on a pseudo-terminal, for tests without servos.

:class:`DxlEmulator` opens a pseudo-terminal pair (``os.openpty``) in raw mode, gives the
program under test a stable path to the terminal side (a symlink, :attr:`DxlEmulator.port`)
and answers on the other side from a background thread, as a chain of servos would:

* instructions Ping, Read, Write, Reboot, Sync Read, Sync Write and Fast Sync Read, with
  CRC checks (a packet with a bad CRC addressed to one servo gets a CRC-error status) and
  byte stuffing (Fast Sync Read replies are not stuffed, as on real servos); each block of
  a Fast Sync Read reply carries the CRC of the packet up to it (:mod:`.protocol`);
* one servo model per ID (:class:`EmulatedServo`, :mod:`.servo`): the X-series control
  table of its model, position tracking of Goal Position limited by Profile Velocity /
  Profile Acceleration, Present Velocity, a current/load reading, temperature rising with
  load, Moving, Realtime Tick, Torque Enable, Status Return Level, EEPROM write protection
  while torque is on, Goal Position checked against the position limits in Position
  Control Mode (not in Current-based Position Control Mode, as the e-Manual says);
* Hardware Error Status with the Alert bit (0x80) in every status packet; errors whose bit is
  set in Shutdown (63) turn torque off until a reboot, as the firmware does;
* Bus Watchdog (98) as the e-Manual describes it: while torque is on, a servo that receives
  no instruction addressed to it (its ID, the broadcast ID, or a Sync/Fast Sync instruction
  listing it) for longer than the watchdog time stops where it is, Bus Watchdog reads -1
  (0xFF), and goal writes get a Data Range Error until 0 is written to Bus Watchdog;
* fault injection: servos that stop answering (:meth:`DxlEmulator.disconnect`, several at
  once), a Fast Sync Read chain that waits for a silent servo
  (:attr:`DxlEmulator.chain_waits`), corrupted replies (:meth:`DxlEmulator.corrupt_replies`),
  a Fast Sync Read block garbled before the servos after it checksum it, so the packet's
  final CRC is valid (:meth:`DxlEmulator.garble_fast_block`), a wrong reading in an intact
  packet (:meth:`DxlEmulator.glitch_reading`), hardware errors
  (:meth:`DxlEmulator.inject_hardware_error`), an unplugged adapter (:meth:`DxlEmulator.unplug`
  closes the pseudo-terminal and removes the symlink; :meth:`DxlEmulator.replug` opens a new
  one, whose /dev/pts number differs, and points the same symlink at it);
* an optional bus timing model (:mod:`.transport`): each packet occupies the bus for
  ``bytes x 10 / baud`` seconds and each reply waits the servo's Return Delay Time (factory
  value 500 us; in a Fast Sync Read the servos' delays add up), so benchmarks and the
  Return Delay Time check see wire time.

Simplifications, to keep in mind when reading test results: every servo on a plain Sync
Read answers as soon as it can, whatever the servos before it did; in a Fast Sync Read the
first servo that answers writes the packet header (with the length for all servos asked),
so a silent servo leaves the packet short and the host times out (the servos after it
answer, shifted, unless :attr:`DxlEmulator.chain_waits`); there is no gravity: a servo with
torque off stays where it is unless a test moves it (:meth:`DxlEmulator.move`).

Command line (for demos): ``python -m motion_graph.testing.dxl_emulator --config
config/servos/servo_humanoid.yaml`` prints the port path and runs until Ctrl-C
(:mod:`.cli`).
"""

from motion_graph.testing.dxl_emulator.cli import main
from motion_graph.testing.dxl_emulator.emulator import DxlEmulator
from motion_graph.testing.dxl_emulator.protocol import InstructionRecord
from motion_graph.testing.dxl_emulator.servo import (
    ERR_ACCESS,
    ERR_CRC,
    ERR_DATA_LENGTH,
    ERR_DATA_LIMIT,
    ERR_DATA_RANGE,
    ERR_INSTRUCTION,
    ERR_RESULT_FAIL,
    TABLE_SIZE,
    EmulatedServo,
    EmulatorError,
    GoalWrite,
    servos_for_ids,
)

__all__ = [
    "ERR_ACCESS",
    "ERR_CRC",
    "ERR_DATA_LENGTH",
    "ERR_DATA_LIMIT",
    "ERR_DATA_RANGE",
    "ERR_INSTRUCTION",
    "ERR_RESULT_FAIL",
    "TABLE_SIZE",
    "DxlEmulator",
    "EmulatedServo",
    "EmulatorError",
    "GoalWrite",
    "InstructionRecord",
    "main",
    "servos_for_ids",
]

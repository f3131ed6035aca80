"""One emulated DYNAMIXEL X-series servo: its control table and a simple motor model.

:class:`EmulatedServo` holds the control table of its model (addresses, sizes, access and
power-on values from :mod:`motion_graph.bodies.dynamixel.control_table`) and models what the
driver depends on: goal tracking limited by Profile Velocity / Profile Acceleration, Present
Velocity, a current/load reading, temperature rising with load, Moving, Realtime Tick,
Torque Enable, Status Return Level, EEPROM write protection while torque is on, Hardware
Error Status with Shutdown, Reboot, and the Bus Watchdog.

Goal Position is checked against Min/Max Position Limit (52/48) in Position Control Mode
(3) only: the X430 e-Manual says those limits "are not used in Extended Position Control
Mode and Current-based Position Control Mode", so in mode 5 any goal in
-1,048,575..1,048,575 is taken.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

from motion_graph.bodies.dynamixel import protocol as p
from motion_graph.bodies.dynamixel.control_table import (
    ACCELERATION_UNIT_RPM2,
    BUS_WATCHDOG_MAX,
    BUS_WATCHDOG_UNIT_MS,
    HARDWARE_ERROR_BITS,
    TICKS_PER_REV,
    VELOCITY_UNIT_RPM,
    ModelInfo,
    Register,
    model_info,
)
from motion_graph.errors import MotionGraphError

ERR_RESULT_FAIL = 0x01
ERR_INSTRUCTION = 0x02
ERR_CRC = 0x03
ERR_DATA_RANGE = 0x04
ERR_DATA_LENGTH = 0x05
ERR_DATA_LIMIT = 0x06
ERR_ACCESS = 0x07

#: Size of the emulated control table [bytes] (up to Indirect Data 56 of the X430 series).
TABLE_SIZE = 662
#: Ticks/s per Profile Velocity count.
_TICKS_S_PER_VEL = VELOCITY_UNIT_RPM * TICKS_PER_REV / 60.0
#: Ticks/s^2 per Profile Acceleration count.
_TICKS_S2_PER_ACC = ACCELERATION_UNIT_RPM2 * TICKS_PER_REV / 3600.0
_GOALS = ("goal_pwm", "goal_current", "goal_velocity", "goal_position")
#: Operating modes that track Goal Position: position (3), current-based position (5).
_POSITION_MODES = (3, 5)
#: The one mode that applies Min/Max Position Limit to Goal Position (e-Manual).
_LIMITED_MODE = 3
#: Goal Position range of the multi-turn modes (-256 .. 256 rev) [ticks].
_MULTI_TURN_GOAL = 1_048_575


class EmulatorError(MotionGraphError):
    """The emulator was used wrongly (unknown servo ID, not started, ...)."""


@dataclass(frozen=True)
class GoalWrite:
    """A Goal Position value a servo accepted.

    Attributes:
        t_s: Time of the write [s] (``time.monotonic``).
        tick: The value [ticks].
        via: ``"write"`` or ``"sync_write"``.
        torque_on: Whether torque was on when it was written (a goal written with torque
            off moves nothing until torque goes on).
    """

    t_s: float
    tick: int
    via: str
    torque_on: bool = True


class EmulatedServo:
    """One emulated servo: a control table plus a simple motor model.

    Use it through :class:`DxlEmulator` (its methods take the emulator's lock); reading
    attributes directly from a test is fine.

    Args:
        servo_id: ID (0..252).
        model: Model name (e.g. ``"XM430-W350"``) or :class:`ModelInfo`.
        firmware: Firmware version reported in Firmware Version (6).
        position_ticks: Initial position [ticks].
        voltage_v: Supply voltage [V] (default: 12 V, 5 V for the XL330).
        ambient_c: Ambient temperature [degC].
    """

    def __init__(
        self,
        servo_id: int,
        model: str | ModelInfo,
        *,
        firmware: int = 48,
        position_ticks: float = 2048.0,
        voltage_v: float | None = None,
        ambient_c: float = 25.0,
    ) -> None:
        if not 0 <= servo_id <= p.MAX_ID:
            raise EmulatorError(f"servo id must be 0..{p.MAX_ID}, got {servo_id}")
        self.id = servo_id
        self.info = model if isinstance(model, ModelInfo) else model_info(model)
        self.firmware = firmware
        self.table = bytearray(TABLE_SIZE)
        self.position = float(position_ticks)
        self.velocity = 0.0  # [ticks/s]
        self.ambient_c = ambient_c
        self.temperature_c = ambient_c
        self.voltage_v = (
            voltage_v
            if voltage_v is not None
            else (5.0 if self.info.name.startswith("XL330") else 12.0)
        )
        #: External load as a fraction of the servo's maximum torque (tests set it).
        self.load = 0.0
        self.connected = True
        self.rebooting_until = 0.0
        self.last_addressed_s = time.monotonic()
        self.overload_since: float | None = None
        self.goal_writes: list[GoalWrite] = []
        self.watchdog_trips = 0
        self.reboots = 0
        #: The next ``glitch_count`` reads of Present Position report it off by
        #: ``glitch_ticks`` (an encoder glitch: the reply itself is intact).
        self.glitch_count = 0
        self.glitch_ticks = 0
        self._next_slow_s = 0.0
        self._layout: dict[str, tuple[int, int, int, bool]] = {
            r.name: (r.address, r.address + r.size, r.size, r.signed)
            for r in self.info.registers.values()
        }
        self._starts: dict[int, Register] = {r.address: r for r in self.info.registers.values()}
        self._reset_table(eeprom=True)

    # ------------------------------------------------------------------ registers
    def _reg(self, name: str) -> Register:
        return self.info.register(name)

    def get(self, name: str) -> int:
        """Value of register ``name`` (signed where the register is)."""
        try:
            a, e, _, signed = self._layout[name]
        except KeyError:
            self._reg(name)  # raises the error listing the registers
            raise
        return int.from_bytes(self.table[a:e], "little", signed=signed)

    def set(self, name: str, value: int) -> None:
        """Set register ``name`` directly, bypassing access rules (test set-up)."""
        try:
            a, e, size, signed = self._layout[name]
        except KeyError:
            self._reg(name)
            raise
        self.table[a:e] = int(value).to_bytes(size, "little", signed=signed and value < 0)

    def _reset_table(self, *, eeprom: bool) -> None:
        for name, value in self.info.defaults.items():
            r = self.info.registers.get(name)
            if r is None or (r.area == "eeprom" and not eeprom):
                continue
            self.set(name, value)
        if eeprom:
            self.set("id", self.id)
        self.set("model_number", self.info.model_number)
        self.set("firmware_version", self.firmware)
        self.set("hardware_error_status", 0)
        self.set("goal_position", round(self.position))
        self._publish(time.monotonic())

    @property
    def torque_enabled(self) -> bool:
        """Torque Enable (64)."""
        return self.get("torque_enable") == 1

    @property
    def hardware_error(self) -> int:
        """Hardware Error Status (70) bits."""
        return self.get("hardware_error_status")

    @property
    def goal_position(self) -> int:
        """Goal Position (116) [ticks]."""
        return self.get("goal_position")

    @property
    def present_position(self) -> int:
        """Present Position (132) [ticks]."""
        return round(self.position)

    @property
    def watchdog_error(self) -> bool:
        """Whether the Bus Watchdog fired (register reads -1)."""
        return self.get("bus_watchdog") == -1

    def available(self, now: float) -> bool:
        """Whether the servo hears and answers instructions now."""
        return self.connected and now >= self.rebooting_until

    def set_hardware_error(self, bits: int) -> None:
        """Raise hardware error ``bits``; bits in Shutdown (63) turn torque off."""
        self.set("hardware_error_status", self.hardware_error | bits)
        if self.hardware_error & self.get("shutdown"):
            self._torque_off()

    def _torque_off(self) -> None:
        self.set("torque_enable", 0)
        self.velocity = 0.0

    # ------------------------------------------------------------------ model
    def step(self, dt: float, now: float) -> None:
        """Advance the motor model by ``dt`` [s] to time ``now`` [s]."""
        if dt <= 0.0:
            return
        on = self.table[64] == 1
        if on:
            self._watchdog(now)
            self._track(dt)
            self._overload(now)
        else:
            self.velocity = 0.0
            self.overload_since = None
        self._thermal(dt, now)

    def _watchdog(self, now: float) -> None:
        wd = self.table[98]
        if not 1 <= wd <= BUS_WATCHDOG_MAX:
            return
        if now - self.last_addressed_s > wd * BUS_WATCHDOG_UNIT_MS / 1000.0:
            self.set("bus_watchdog", -1)
            self.set("goal_position", round(self.position))
            self.velocity = 0.0
            self.watchdog_trips += 1

    def _track(self, dt: float) -> None:
        if self.get("operating_mode") not in _POSITION_MODES or self.watchdog_error:
            self.velocity = 0.0
            return
        goal = float(self.goal_position)
        pv = self.get("profile_velocity") or self.get("velocity_limit")
        vmax = max(pv, 1) * _TICKS_S_PER_VEL
        pa = self.get("profile_acceleration")
        amax = pa * _TICKS_S2_PER_ACC if pa > 0 else math.inf
        err = goal - self.position
        if abs(err) < 0.5 and abs(self.velocity) <= amax * dt:
            self.position, self.velocity = goal, 0.0
            return
        v_new = math.copysign(min(vmax, math.sqrt(2.0 * amax * abs(err))), err)
        if math.isfinite(amax):
            v_new = min(self.velocity + amax * dt, max(self.velocity - amax * dt, v_new))
        step = v_new * dt
        if (err > 0 and step >= err) or (err < 0 and step <= err):
            self.position, self.velocity = goal, 0.0  # would overshoot: land on the goal
        else:
            self.position += step
            self.velocity = v_new

    def _overload(self, now: float) -> None:
        if abs(self.load) > 1.0:
            if self.overload_since is None:
                self.overload_since = now
            elif now - self.overload_since > 1.0:
                self.set_hardware_error(HARDWARE_ERROR_BITS["overload"])
        else:
            self.overload_since = None

    def _effort_fraction(self) -> float:
        if not self.torque_enabled:
            return 0.0
        vlim = max(self.get("velocity_limit"), 1) * _TICKS_S_PER_VEL
        return self.load + 0.1 * self.velocity / vlim

    def _thermal(self, dt: float, now: float) -> None:
        frac = self._effort_fraction() if self.table[64] == 1 else 0.0
        heat = 2.0 * frac * frac  # [degC/s] at full load
        cool = (self.temperature_c - self.ambient_c) / 300.0
        self.temperature_c += (heat - cool) * dt
        if now < self._next_slow_s:
            return
        self._next_slow_s = now + 0.05
        if self.temperature_c >= self.get("temperature_limit"):
            self.set_hardware_error(HARDWARE_ERROR_BITS["overheating"])
        volts = round(self.voltage_v * 10)
        if not self.get("min_voltage_limit") <= volts <= self.get("max_voltage_limit"):
            self.set_hardware_error(HARDWARE_ERROR_BITS["input_voltage"])

    def _publish(self, now: float, lo: int = 0, hi: int = TABLE_SIZE) -> None:
        """Write the model's state into the measured registers overlapping ``[lo, hi)``."""
        if lo < 148 and hi > 120:
            raw_v = round(self.velocity / _TICKS_S_PER_VEL)
            self.set("present_velocity", raw_v)
            self.set("present_position", round(self.position))
            if hi > 136:
                self.set("velocity_trajectory", raw_v)
                self.set("position_trajectory", self.goal_position)
                self.set("present_input_voltage", round(self.voltage_v * 10))
                self.set("present_temperature", max(0, min(255, round(self.temperature_c))))
            if lo < 128:
                self.set("realtime_tick", int(now * 1000) % 32768)
                self.set("moving", 1 if abs(raw_v) > self.get("moving_threshold") else 0)
                frac = max(-2.0, min(2.0, self._effort_fraction()))
                if self.info.effort_register == "present_load":
                    self.set("present_load", round(frac * 1000))
                else:
                    self.set("present_current", round(frac * self.get("current_limit")))

    # ------------------------------------------------------------------ access
    def read(self, address: int, length: int, now: float | None = None) -> tuple[int, bytes]:
        """Read ``length`` bytes at ``address``: ``(error number, data)``."""
        if address < 0 or length < 1 or address + length > TABLE_SIZE:
            return ERR_ACCESS, b""
        self._publish(time.monotonic() if now is None else now, address, address + length)
        data = self.table[address : address + length]
        pos = 132 - address  # Present Position (132, 4 bytes) inside the read
        if self.glitch_count > 0 and 0 <= pos <= length - 4:
            self.glitch_count -= 1
            data = bytearray(data)
            value = int.from_bytes(data[pos : pos + 4], "little", signed=True) + self.glitch_ticks
            data[pos : pos + 4] = value.to_bytes(4, "little", signed=True)
        return 0, bytes(data)

    def write(self, address: int, data: bytes, now: float, via: str = "write") -> int:
        """Write ``data`` at ``address`` with the firmware's checks; return the error number."""
        end = address + len(data)
        if address < 0 or not data or end > TABLE_SIZE:
            return ERR_ACCESS
        touched = [
            r
            for a in range(max(0, address - 3), end)
            if (r := self._starts.get(a)) is not None and a + r.size > address
        ]
        values: dict[str, int] = {}
        for r in touched:
            if r.address < address or r.address + r.size > end:
                return ERR_DATA_LENGTH
            if r.access == "R":
                return ERR_ACCESS
            if r.area == "eeprom" and self.torque_enabled:
                return ERR_ACCESS
            off = r.address - address
            values[r.name] = int.from_bytes(data[off : off + r.size], "little", signed=r.signed)
        if self.watchdog_error and any(g in values for g in _GOALS):
            return ERR_DATA_RANGE
        if "goal_position" in values:
            mode = self.get("operating_mode")
            if mode == _LIMITED_MODE:
                lo, hi = self.get("min_position_limit"), self.get("max_position_limit")
            else:
                lo, hi = -_MULTI_TURN_GOAL, _MULTI_TURN_GOAL
            if not lo <= values["goal_position"] <= hi:
                return ERR_DATA_LIMIT
        if "torque_enable" in values:
            if values["torque_enable"] not in (0, 1):
                return ERR_DATA_RANGE
            if values["torque_enable"] == 1 and self.hardware_error & self.get("shutdown"):
                return ERR_RESULT_FAIL
        if "bus_watchdog" in values and not 0 <= values["bus_watchdog"] <= BUS_WATCHDOG_MAX:
            return ERR_DATA_RANGE
        was_on = self.torque_enabled
        self.table[address:end] = data
        if "goal_position" in values:
            self.goal_writes.append(GoalWrite(now, values["goal_position"], via, was_on))
        if "torque_enable" in values and not self.torque_enabled and was_on:
            self.velocity = 0.0
        if "id" in values and values["id"] != self.id:
            self.set("id", self.id)  # ID changes are not modelled
            return ERR_ACCESS
        return 0

    def reboot(self, now: float, reboot_time_s: float) -> None:
        """Reboot: RAM back to power-on values, errors cleared, deaf for ``reboot_time_s``."""
        self.velocity = 0.0
        self.overload_since = None
        self.temperature_c = min(self.temperature_c, self.get("temperature_limit") - 5.0)
        self._reset_table(eeprom=False)
        self.rebooting_until = now + reboot_time_s
        self.reboots += 1


def servos_for_ids(
    ids: Sequence[int], model: str = "XM430-W350", **kwargs: object
) -> list[EmulatedServo]:
    """``EmulatedServo`` objects of one model for ``ids`` (benchmarks, quick tests)."""
    return [EmulatedServo(i, model, **kwargs) for i in ids]  # type: ignore[arg-type]

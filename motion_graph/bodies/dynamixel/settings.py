"""The servo configuration as frozen dataclasses: bus, safety and per-joint servo maps.

What :func:`~motion_graph.bodies.dynamixel.config.load_servo_config` returns; the file format
is in :mod:`motion_graph.bodies.dynamixel.config` and ``docs/dynamixel.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Literal

from motion_graph.bodies.dynamixel.control_table import BUS_WATCHDOG_UNIT_MS, MODELS, ModelInfo
from motion_graph.errors import JointNotFoundError

HardwareErrorPolicy = Literal["report", "hold", "torque_off"]
HARDWARE_ERROR_POLICIES: tuple[HardwareErrorPolicy, ...] = ("report", "hold", "torque_off")
#: Operating modes the driver can run a joint in (position control only).
DRIVER_OPERATING_MODES: tuple[str, ...] = ("position", "current_based_position")


@dataclass(frozen=True)
class BusConfig:
    """The serial bus.

    Attributes:
        port: Serial device path.
        baud_rate: Bus speed [bit/s].
        protocol: DYNAMIXEL protocol version (2.0).
        latency_timer_ms: Latency timer the SDK assumes in its timeouts [ms]
            (``dynamixel_sdk.port_handler.LATENCY_TIMER``); set the USB adapter's to match.
        fast_sync_read: True / False to force Fast Sync Read on / off, None for automatic
            (on when every servo's firmware supports it).
        return_delay_us: Return Delay Time to write to every servo [us] (0 by default: the
            factory 500 us per reply makes the replies of 9 or more servos arrive after the
            SDK's timeout), or None (``keep`` in the file) to leave the servos' own, which
            connect then checks against that timeout.
    """

    port: str
    baud_rate: int = 1_000_000
    protocol: float = 2.0
    latency_timer_ms: int = 1
    fast_sync_read: bool | None = None
    return_delay_us: int | None = 0


@dataclass(frozen=True)
class SafetyConfig:
    """What the driver does when things go wrong.

    Attributes:
        command_timeout_s: A command stream older than this is stale: hold [s].
        on_hardware_error: ``"report"``, ``"hold"`` (every joint holds its measured posture
            and commands are ignored until the error is cleared) or ``"torque_off"`` (every
            servo goes limp and the body is disabled).
        watchdog_ms: Bus Watchdog time written to each servo that has one [ms]; 0 = off.
        diagnostics_period_s: Period of the slow status reads (temperature, voltage,
            current/load, hardware error, watchdog) [s].
        retry_period_s: Period of port reopen attempts and of pings to a silent servo [s].
        resume_after_reconnect: Whether a servo that answers again (or the bus after the port
            came back) is torqued on again, from its measured position, while the body is
            enabled.
        max_step_dt_s: Longest time step the rate limiter credits: a goal (command, hold
            or recovery) moves from the servo's last goal by at most
            ``max_velocity_rad_s * min(dt, max_step_dt_s)``, so a late command after a pause
            cannot jump; set it to the bus cycle period (a driver node passes its own
            ``1 / rate`` as a further bound) [s].
    """

    command_timeout_s: float = 0.5
    on_hardware_error: HardwareErrorPolicy = "hold"
    watchdog_ms: int = 100
    diagnostics_period_s: float = 0.5
    retry_period_s: float = 0.5
    resume_after_reconnect: bool = True
    max_step_dt_s: float = 0.05

    @property
    def watchdog_register(self) -> int:
        """Bus Watchdog (98) register value (units of 20 ms)."""
        return self.watchdog_ms // BUS_WATCHDOG_UNIT_MS


@dataclass(frozen=True)
class PositionGains:
    """Raw Position P/I/D Gain register values (0..16383)."""

    p: int
    i: int
    d: int


@dataclass(frozen=True)
class JointServo:
    """One joint driven by one servo.

    Attributes:
        name: Joint name (as in the URDF).
        id: Servo ID (0..252).
        model: Model name, a key of :data:`~motion_graph.bodies.dynamixel.control_table.MODELS`.
        zero_offset_ticks: Servo position at joint angle zero [ticks] (may be fractional).
        direction: +1 when the joint angle grows with the servo position, -1 otherwise.
        min_rad: Lower joint limit [rad].
        max_rad: Upper joint limit [rad].
        max_velocity_rad_s: Commands are rate limited to this joint speed [rad/s].
        operating_mode: ``"position"`` or ``"current_based_position"``.
        profile_velocity_rad_s: Profile Velocity to write [rad/s] (0 = none), or None.
        profile_acceleration_rad_s2: Profile Acceleration to write [rad/s^2], or None.
        position_gains: Position gains to write, or None to leave the servo's.
    """

    name: str
    id: int
    model: str
    zero_offset_ticks: float
    direction: int
    min_rad: float
    max_rad: float
    max_velocity_rad_s: float
    operating_mode: str = "position"
    profile_velocity_rad_s: float | None = None
    profile_acceleration_rad_s2: float | None = None
    position_gains: PositionGains | None = None

    @property
    def info(self) -> ModelInfo:
        """The servo model's control-table facts."""
        return MODELS[self.model]

    def ticks(self, q_rad: float) -> float:
        """Servo position for joint angle ``q_rad`` [ticks, unrounded]."""
        return self.zero_offset_ticks + self.direction * q_rad * self.info.ticks_per_rad

    def rad(self, ticks: float) -> float:
        """Joint angle for servo position ``ticks`` [rad]."""
        return self.direction * (ticks - self.zero_offset_ticks) / self.info.ticks_per_rad

    def velocity_rad_s(self, raw: int) -> float:
        """Joint speed for a raw Present Velocity value [rad/s]."""
        return self.direction * raw * self.info.rad_s_per_velocity_unit

    @property
    def tick_limits(self) -> tuple[int, int]:
        """Servo position range inside the joint limits ``(low, high)`` [ticks]."""
        a, b = self.ticks(self.min_rad), self.ticks(self.max_rad)
        lo, hi = min(a, b), max(a, b)
        return math.ceil(lo - 1e-6), math.floor(hi + 1e-6)

    def goal_tick(self, q_rad: float) -> int:
        """Goal Position for joint angle ``q_rad``, rounded and kept inside the limits [ticks]."""
        lo, hi = self.tick_limits
        return min(hi, max(lo, round(self.ticks(q_rad))))

    @property
    def profile_velocity_raw(self) -> int | None:
        """Profile Velocity (112) register value, or None when not configured."""
        if self.profile_velocity_rad_s is None:
            return None
        return round(self.profile_velocity_rad_s / self.info.rad_s_per_velocity_unit)

    @property
    def profile_acceleration_raw(self) -> int | None:
        """Profile Acceleration (108) register value, or None when not configured."""
        if self.profile_acceleration_rad_s2 is None:
            return None
        return round(self.profile_acceleration_rad_s2 / self.info.rad_s2_per_acceleration_unit)


@dataclass(frozen=True)
class ServoConfig:
    """A whole servo configuration file.

    Attributes:
        bus: The serial bus.
        safety: Safety behaviour.
        joints: Joint servos in joint order.
        source: The file it was loaded from (or ``"<string>"``).
    """

    bus: BusConfig
    safety: SafetyConfig
    joints: tuple[JointServo, ...]
    source: str = "<string>"

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Joint names in joint order."""
        return tuple(j.name for j in self.joints)

    @property
    def ids(self) -> tuple[int, ...]:
        """Servo IDs in joint order."""
        return tuple(j.id for j in self.joints)

    def with_port(self, port: str) -> ServoConfig:
        """The same configuration on another serial port (e.g. an emulator's)."""
        return replace(self, bus=replace(self.bus, port=port))

    def joint(self, name: str) -> JointServo:
        """The joint servo called ``name``.

        Raises:
            JointNotFoundError: No such joint (the message lists the joints).
        """
        for j in self.joints:
            if j.name == name:
                return j
        raise JointNotFoundError(name, self.joint_names)

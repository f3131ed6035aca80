"""What :meth:`DynamixelBody.diagnostics` returns: frozen snapshots of the bus and each servo.

A ROS node turns them into ``diagnostic_msgs`` (``motion_graph.ros.conversions``); nothing
here talks to the bus.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from motion_graph.bodies.dynamixel.control_table import hardware_error_names

if TYPE_CHECKING:
    from motion_graph.bodies.dynamixel.bus import CommCounters
    from motion_graph.bodies.dynamixel.servo_state import ServoState


@dataclass(frozen=True)
class OpTiming:
    """Software time of one kind of bus operation, measured around the SDK calls.

    Attributes:
        count: Operations measured.
        last_ms: The latest [ms].
        mean_ms: Mean [ms].
        max_ms: Largest [ms].
    """

    count: int
    last_ms: float
    mean_ms: float
    max_ms: float


@dataclass(frozen=True)
class BusTiming:
    """Timing counters of the cycle.

    Attributes:
        write: The Sync Write of goals in :meth:`DynamixelBody.send`.
        read: The group read of positions and velocities in :meth:`DynamixelBody.read`.
        extra: Everything else :meth:`DynamixelBody.read` did on the bus (status reads,
            holds, pings, reconnects, watchdog recovery).
    """

    write: OpTiming
    read: OpTiming
    extra: OpTiming


class OpTimer:
    """Running count, mean, last and largest of one operation's duration (mutable)."""

    def __init__(self) -> None:
        self.count = 0
        self.total = 0.0
        self.last = 0.0
        self.max = 0.0

    def add(self, ms: float) -> None:
        """Account for one operation of ``ms`` [ms]."""
        self.count += 1
        self.total += ms
        self.last = ms
        if ms > self.max:
            self.max = ms

    def snapshot(self) -> OpTiming:
        """The counters as a frozen :class:`OpTiming`."""
        mean = self.total / self.count if self.count else 0.0
        return OpTiming(self.count, self.last, mean, self.max)


@dataclass(frozen=True)
class ServoStatus:
    """Status of one servo, as last measured.

    Attributes:
        joint: Joint name.
        id: Servo ID.
        model: Model name.
        firmware: Firmware version (None until known).
        online: Answering (not given up on).
        read_ok: The last read of its position succeeded.
        torque_enabled: Torque Enable as last read or written (None if unknown).
        hardware_error: Hardware Error Status bits.
        hardware_errors: Names of those bits.
        watchdog_error: Its Bus Watchdog fired recently: set from the firing until it has
            been reported by :meth:`DynamixelBody.diagnostics` and
            :data:`~motion_graph.bodies.dynamixel.faults.EVENT_REPORT_S` have passed (the
            driver clears the watchdog itself as soon as it sees it).
        temperature_c: Present Temperature [degC].
        input_voltage_v: Present Input Voltage [V].
        effort: Present Current [mA] or Present Load [%] (see ``effort_unit``).
        effort_unit: ``"mA"`` or ``"%"``.
        position_rad: Last measured joint angle [rad].
        velocity_rad_s: Last measured joint speed [rad/s].
        goal_rad: Last goal written [rad] (None before the first).
        age_s: Time since the last successful position read [s].
        timeouts: Replies that did not come.
        crc_errors: Replies with a bad CRC.
        bad_replies: Replies with the wrong length or ID.
        status_errors: Replies reporting an instruction error.
        reconnects: Times it came back after being offline.
        message: The latest problem, in words ("" when none).
        bad_blocks: Its blocks of Fast Sync Read replies whose own CRC was wrong (never
            used; the servo was re-read).
        suspect_reads: Readings that implied a speed above the servo's physical maximum
            (re-read; used only when a second read confirmed them).
        watchdog_firings: Times its Bus Watchdog fired.
    """

    joint: str
    id: int
    model: str
    firmware: int | None
    online: bool
    read_ok: bool
    torque_enabled: bool | None
    hardware_error: int
    hardware_errors: tuple[str, ...]
    watchdog_error: bool
    temperature_c: float | None
    input_voltage_v: float | None
    effort: float | None
    effort_unit: str
    position_rad: float
    velocity_rad_s: float
    goal_rad: float | None
    age_s: float
    timeouts: int
    crc_errors: int
    bad_replies: int
    status_errors: int
    reconnects: int
    message: str
    bad_blocks: int = 0
    suspect_reads: int = 0
    watchdog_firings: int = 0


@dataclass(frozen=True)
class BusDiagnostics:
    """Status of the whole bus (what a ROS node publishes as ``diagnostic_msgs``).

    Attributes:
        port: Serial port path.
        port_open: Whether it is open.
        enabled: Whether the body is enabled (torque on).
        fast_sync_read: Whether the cycle read is a Fast Sync Read.
        hold_reason: Why commands are being ignored (hardware error), or None.
        stale: The command stream timed out; the body holds its measured posture.
        port_losses: Times the port failed and was closed.
        reconnects: Times it was reopened.
        fast_read_failures: Fast Sync Reads with a missing or bad block, whose servos were
            read again with a plain Sync Read in the same call.
        commands_ignored: :meth:`DynamixelBody.send` calls not written (disabled, held).
        goals_skipped: Per-servo goals not written because the servo's last read failed
            or the port was closed.
        stale_holds: Times the command stream went stale.
        latency_timer_ms: The SDK latency timer in use [ms].
        usb_latency_timer_ms: The USB-serial adapter's latency timer, if readable [ms].
        warnings: What to warn about, newest fault first: faults of the last
            :data:`~motion_graph.bodies.dynamixel.faults.EVENT_REPORT_S` (a fired bus
            watchdog with the servos and the stall, servos lost together, ...), then set-up
            problems (slow adapter latency timer, unsupported features, refused real-time
            scheduling).
        last_error: The latest bus-level problem ("" when none).
        timing: Software time per operation.
        servos: Per-servo status, in joint order.
        bad_blocks: Fast Sync Read blocks with a bad CRC, over all servos.
        suspect_reads: Readings refused as physically impossible, over all servos.
        watchdog_firings: Bus Watchdog firings, over all servos.
        longest_stall_ms: Longest gap between two instructions of this driver [ms], inside
            a cycle too (a gap longer than the watchdog time lets the servos' watchdogs
            fire).
    """

    port: str
    port_open: bool
    enabled: bool
    fast_sync_read: bool
    hold_reason: str | None
    stale: bool
    port_losses: int
    reconnects: int
    fast_read_failures: int
    commands_ignored: int
    goals_skipped: int
    stale_holds: int
    latency_timer_ms: int
    usb_latency_timer_ms: int | None
    warnings: tuple[str, ...]
    last_error: str
    timing: BusTiming
    servos: tuple[ServoStatus, ...]
    bad_blocks: int = 0
    suspect_reads: int = 0
    watchdog_firings: int = 0
    longest_stall_ms: float = 0.0

    @property
    def ok(self) -> bool:
        """Port open, every servo online and reading, no hardware error, no hold."""
        return (
            self.port_open
            and self.hold_reason is None
            and all(s.online and s.read_ok and not s.hardware_error for s in self.servos)
        )


def servo_status(
    s: ServoState, c: CommCounters, now: float, mono: float, report: bool = True
) -> ServoStatus:
    """Snapshot of one servo; with ``report``, a fired watchdog counts as reported from here on.

    Args:
        s: The servo.
        c: Its communication counters.
        now: The body's clock [s].
        mono: ``time.monotonic()`` [s].
        report: Whether the snapshot is shown to someone (see
            :meth:`~motion_graph.bodies.dynamixel.DynamixelBody.diagnostics`).
    """
    watchdog = s.watchdog_unreported or mono < s.watchdog_reported_until
    if report:
        s.watchdog_unreported = False
    return ServoStatus(
        joint=s.joint.name, id=s.id, model=s.joint.model, firmware=s.firmware,
        online=s.online, read_ok=s.read_ok, torque_enabled=s.torque,
        hardware_error=s.hw_error, hardware_errors=hardware_error_names(s.hw_error),
        watchdog_error=watchdog, temperature_c=s.temperature_c, input_voltage_v=s.voltage_v,
        effort=s.effort, effort_unit=s.joint.info.effort_unit_name, position_rad=s.q,
        velocity_rad_s=s.dq, goal_rad=s.goal, age_s=now - s.t_read, timeouts=c.timeouts,
        crc_errors=c.crc_errors, bad_replies=c.bad_replies, status_errors=c.status_errors,
        reconnects=s.reconnects, message=s.message, bad_blocks=c.bad_blocks,
        suspect_reads=s.suspect_reads, watchdog_firings=s.watchdog_firings,
    )

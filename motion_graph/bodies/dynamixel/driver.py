"""``DynamixelBody``: DYNAMIXEL X-series servos as a :class:`~motion_graph.bodies.base.Body`.

Life cycle (what a ROS lifecycle node maps its transitions to)::

    body = DynamixelBody(load_servo_config("config/servos/servo_humanoid.yaml"))  # configure
    body.enable()        # activate: torque on, holding the measured posture
    reading = body.read(); body.send(q, dq)   # every control cycle
    body.disable()       # deactivate: torque off, still connected
    body.close()         # cleanup / shutdown: torque off, port closed

Each cycle costs one Sync Write of Goal Position (in :meth:`DynamixelBody.send`) and one
group read of Present Velocity + Present Position (in :meth:`DynamixelBody.read`): a Fast
Sync Read when every servo's firmware supports it, else a Sync Read. Every
``diagnostics_period_s`` three more reads follow on consecutive cycles (torque + hardware
error status, current/load + voltage + temperature, bus watchdog).

Safety rules, in the modules that keep them (``docs/dynamixel.md`` has the fault table):
torque goes on only in :meth:`~DynamixelBody.enable`, each servo's goal first set to its
measured position; no goal (command, hold or recovery) steps further than the joint's
speed limit allows in one cycle, plus a tick (:mod:`.chain`); a reading is used only when
its reply checked out, block by block, and its implied speed is possible (:mod:`.chain`);
stale commands and hardware errors hold the posture (:mod:`.holds`); stalls, fired bus
watchdogs and silent servos are handled and reported (:mod:`.faults`); torque goes off on
:meth:`~DynamixelBody.disable`, :meth:`~DynamixelBody.close` and at exit
(:mod:`.process_exit`). An exception from the serial port closes it; :meth:`read` reopens
it every ``retry_period_s`` and re-initialises the servos that answer.
"""

from __future__ import annotations

import contextlib
import math
import threading
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np

from motion_graph.bodies.base import JointReading
from motion_graph.bodies.dynamixel import control_table as ct
from motion_graph.bodies.dynamixel import process_exit
from motion_graph.bodies.dynamixel import servo_setup as setup
from motion_graph.bodies.dynamixel.bus import PortLostError, monotonic_ms
from motion_graph.bodies.dynamixel.chain import OFFLINE_AFTER_FAILURES, ServoChain
from motion_graph.bodies.dynamixel.config import ServoConfig, load_servo_config
from motion_graph.bodies.dynamixel.diagnostics import (
    BusDiagnostics,
    BusTiming,
    OpTimer,
    servo_status,
)
from motion_graph.bodies.dynamixel.faults import FaultLog, OfflineProbe, WatchdogMonitor
from motion_graph.bodies.dynamixel.holds import Holds
from motion_graph.bodies.dynamixel.safety import checked_vector
from motion_graph.bodies.dynamixel.servo_state import ServoState
from motion_graph.bodies.dynamixel.status_poll import StatusPoll
from motion_graph.errors import BodyError, NameNotFoundError
from motion_graph.geometry import FloatArray

__all__ = ["ENABLE_LIMIT_TOLERANCE_RAD", "OFFLINE_AFTER_FAILURES", "DynamixelBody"]

#: How far outside its limits a joint may be at :meth:`DynamixelBody.enable` [rad].
ENABLE_LIMIT_TOLERANCE_RAD = 0.05
#: How long :meth:`DynamixelBody.reboot` waits for the servo to answer again [s].
REBOOT_TIMEOUT_S = 2.0


class DynamixelBody:
    """A chain of DYNAMIXEL servos on one serial port, driven as a body.

    Args:
        config: The servo configuration (see :mod:`motion_graph.bodies.dynamixel.config`).
        connect: Connect now (:meth:`connect`); else call it before anything else.
        clock: Time source for measurements, timeouts and the rate limit [s] (default
            ``time.monotonic``).
        handle_signals: Install process-wide SIGTERM / SIGHUP handlers that turn torque
            off (:mod:`.process_exit`); off by default: the program owns its signals (a ROS
            node: :func:`motion_graph.ros.entry.run_node`).
        cycle_s: The bus cycle period [s], if known (a node's ``1 / rate``): one goal
            then steps by at most ``max_velocity_rad_s`` times it, even after a pause.

    Raises:
        BodyError: ``connect`` and the port cannot be opened, a servo does not answer, or a
            servo is not the configured model or has a Return Delay Time that does not fit.
    """

    def __init__(
        self,
        config: ServoConfig,
        *,
        connect: bool = True,
        clock: Callable[[], float] = time.monotonic,
        handle_signals: bool = False,
        cycle_s: float | None = None,
    ) -> None:
        if cycle_s is not None:
            if not cycle_s > 0.0:
                raise BodyError(f"cycle_s must be > 0 [s], got {cycle_s!r}")
            step = min(config.safety.max_step_dt_s, cycle_s)
            config = replace(config, safety=replace(config.safety, max_step_dt_s=step))
        self._cfg = config
        self._names = config.joint_names
        self._clock = clock
        self._lock = threading.RLock()
        self._chain = ServoChain(config, clock)
        self._servos = self._chain.servos
        self._bus = self._chain.bus
        self._faults = FaultLog()
        self._watchdog = WatchdogMonitor(self._chain, self._faults)
        self._probe = OfflineProbe(self._chain, self._faults, self._reinit)
        self._poll = StatusPoll(self._chain, self._watchdog)
        self._enabled = False
        self._closed = False
        self._connected = False
        self._holds = Holds(self._chain)
        self._next_retry_t = -math.inf
        self._reconnects = 0
        self._ignored = 0
        self._warnings: list[str] = []
        self._extra_warnings: list[str] = []
        self._usb_latency: int | None = None
        self._t_write, self._t_read, self._t_extra = OpTimer(), OpTimer(), OpTimer()
        if handle_signals:
            process_exit.install_signal_handlers()
        process_exit.register(self)
        if connect:
            self.connect()

    @classmethod
    def from_file(
        cls, path: str | Path, *, port: str | None = None, **kwargs: Any
    ) -> DynamixelBody:
        """A body from a servo config file, optionally on another port."""
        config = load_servo_config(path)
        if port is not None:
            config = config.with_port(port)
        return cls(config, **kwargs)

    # ------------------------------------------------------------------ Body protocol
    @property
    def joint_names(self) -> tuple[str, ...]:
        """Names of the driven joints, in the order of every joint vector."""
        return self._names

    @property
    def config(self) -> ServoConfig:
        """The servo configuration (with ``max_step_dt_s`` at most ``cycle_s``)."""
        return self._cfg

    @property
    def enabled(self) -> bool:
        """Whether torque is on (between :meth:`enable` and :meth:`disable`)."""
        return self._enabled

    def reset(self, q: FloatArray) -> None:
        """Restart the command stream at the *measured* posture; ``q`` is not commanded.

        A physical body must not jump, so ``q`` is only checked for shape. When enabled,
        every joint's goal walks to its measured posture and the next :meth:`send` is rate
        limited from there.
        """
        self._checked(q, "q")
        with self._lock:
            if not self._enabled or not self._bus.is_open:
                return
            now = self._clock()
            try:
                self._chain.cycle_read(now)
                self._chain.start_hold()
                self._chain.hold_step(now)
            except PortLostError:
                self._port_lost(now)

    def send(self, q_target: FloatArray, dq_target: FloatArray) -> None:
        """Command joint targets; writes one Sync Write of Goal Position.

        Args:
            q_target: Joint angles [rad], clamped to the limits and rate limited.
            dq_target: Joint speeds [rad/s]; checked, not used (position control).

        Raises:
            BodyError: Wrong shape, NaN/inf, or the body is closed.
        """
        q = self._checked(q_target, "q_target")
        self._checked(dq_target, "dq_target")
        with self._lock:
            if self._closed:
                raise BodyError("the Dynamixel body is closed")
            now = self._clock()
            self._holds.commanded(now)
            if not self._enabled or self._holds.reason is not None:
                self._ignored += 1
                return
            chain, st = self._chain, self._chain.st
            if not self._bus.is_open:
                chain.skipped += st.n
                return
            self._holds.stale = False
            ready = st.online & st.read_ok & ~np.isnan(st.goal)
            wd = self._watchdog
            starved = wd.starved(wd.unfed_s(time.monotonic())) & ready
            if starved.any():  # their watchdog may have fired and would refuse goals unheard
                try:
                    wd.check_starved(now, starved)
                except PortLostError:
                    self._port_lost(now)
                    return
            idx = ready.nonzero()[0]
            chain.skipped += st.n - len(idx)
            if not len(idx):
                return
            t0 = monotonic_ms()
            try:
                if chain.write_goals(idx, q[idx], now):
                    st.hold[idx] = np.nan
            except PortLostError:
                self._port_lost(now)
            finally:
                self._t_write.add(monotonic_ms() - t0)

    def read(self) -> JointReading:
        """Read the servos (one group read) and return the latest measured posture.

        Also runs the slow work when due: stall and watchdog checks, hardware-error
        handling, holds, status reads, probes of silent servos and port reopening. Never
        raises for bus trouble: joints whose read failed keep their last good values, and
        ``t_s`` is the time of the oldest of the values returned [s, on the body's clock].
        """
        with self._lock:
            if self._closed or not self._connected:
                return self._reading()
            now = self._clock()
            try:
                if not self._bus.is_open:
                    t0 = monotonic_ms()
                    self._maybe_reconnect(now)
                    self._t_extra.add(monotonic_ms() - t0)
                if self._bus.is_open:
                    t0 = monotonic_ms()
                    self._chain.cycle_read(now)
                    t1 = monotonic_ms()
                    self._t_read.add(t1 - t0)
                    # After the read, before any goal (holds): a stall anywhere until now.
                    wd = self._watchdog
                    starved = wd.starved(wd.unfed_s(time.monotonic()))
                    if self._enabled and starved.any():
                        wd.check_starved(now, starved)
                    self._slow_work(now)
                    self._t_extra.add(monotonic_ms() - t1)
            except PortLostError:
                self._port_lost(now)
            return self._reading()

    def advance(self, dt_s: float) -> None:
        """Nothing to do: a physical body runs on its own."""

    def close(self) -> None:
        """Turn torque off and close the port (idempotent; never raises for bus trouble)."""
        with self._lock:
            if self._closed:
                return
            with contextlib.suppress(Exception):
                self.disable()
            self._bus.close()
            self._closed = True
            process_exit.unregister(self)

    def __enter__(self) -> DynamixelBody:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def __del__(self) -> None:
        if not getattr(self, "_closed", True):
            with contextlib.suppress(Exception):
                self.close()

    # ------------------------------------------------------------------ life cycle
    def connect(self) -> None:
        """Open the port, check every servo's model and configure it, torque off.

        Writes, with torque off: Torque Enable 0, Status Return Level 2 (if needed),
        Operating Mode, Drive Mode 0 (direction is handled here), Min/Max Position Limit
        from the joint limits and Return Delay Time (``return_delay_us``, 0 by default;
        EEPROM items only when they differ), then Profile Velocity/Acceleration and position
        gains if configured and Bus Watchdog (0, then the configured time where the
        firmware has it).

        Raises:
            BodyError: The port cannot be opened, a servo is missing or of another model,
                a configuration write fails, or (``return_delay_us: keep``) a servo's
                Return Delay Time makes the group reads time out.
        """
        with self._lock:
            if self._closed:
                raise BodyError("the Dynamixel body is closed")
            if not self._bus.open():
                raise BodyError(self._bus.last_error)
            try:
                self._connect()
            except PortLostError as exc:
                raise BodyError(str(exc)) from exc
            except BodyError:
                self._bus.close()
                raise

    def _connect(self) -> None:
        self._usb_latency = setup.usb_latency_timer(self._cfg.bus.port)
        now = self._clock()
        self._warnings = setup.connect_all(self._chain, now, self._usb_latency)
        self._connected = True
        self._poll.start(now)
        self._probe.note_losses()

    def enable(self) -> None:
        """Turn torque on, every servo holding its measured position.

        Already enabled: only servos whose torque is off are enabled.

        Raises:
            BodyError: The body is closed, the port is closed and cannot be reopened, a
                servo is offline or has a hardware error, a position read fails, a joint is
                outside its limits by more than :data:`ENABLE_LIMIT_TOLERANCE_RAD`, or a
                write fails (torque is then turned off again).
        """
        with self._lock:
            if self._closed or not self._connected:
                raise BodyError("the Dynamixel body is closed or not connected")
            now = self._clock()
            try:
                self._enable(now)
            except PortLostError as exc:
                self._port_lost(now)
                raise BodyError(f"cannot enable: {exc}") from exc
            except BodyError:
                if not self._enabled:
                    try:
                        setup.torque_off_all(self._chain)
                    except PortLostError:
                        self._port_lost(now)
                raise
            if not self._enabled:
                self._enabled = True
                self._holds.enabled(now)

    def _enable(self, now: float) -> None:
        if not self._bus.is_open:
            self._next_retry_t = -math.inf
            self._maybe_reconnect(now)
            if not self._bus.is_open:
                raise BodyError(f"cannot enable: {self._bus.last_error}")
        for s in self._servos:
            if not s.online:
                self._reinit(s, now)
        setup.check_enable(self._chain, now, ENABLE_LIMIT_TOLERANCE_RAD)
        for s in [s for s in self._servos if not (self._enabled and s.torque)]:
            setup.torque_on_here(self._chain, s, now)

    def disable(self) -> None:
        """Turn torque off on every servo (the body goes limp); stays connected."""
        with self._lock:
            self._enabled = False
            self._holds.disabled()
            try:
                setup.torque_off_all(self._chain)
            except PortLostError:
                self._port_lost(self._clock())

    def reboot(self, joint: str | int) -> None:
        """Reboot one servo (clears its hardware error) and re-initialise it.

        The servo comes back with torque off; while the body is enabled (and not disabled
        by ``on_hardware_error: torque_off``) it is torqued on again at its measured
        position.

        Args:
            joint: Joint name or servo ID.

        Raises:
            NameNotFoundError: No such joint or ID.
            BodyError: The port is closed, or the servo did not answer again within
                :data:`REBOOT_TIMEOUT_S`.
        """
        with self._lock:
            s = self._lookup(joint)
            if not self._bus.is_open:
                raise BodyError(
                    f"cannot reboot {s.joint.name}: port {self._cfg.bus.port} is closed"
                )
            try:
                setup.reboot_and_wait(self._chain, s, REBOOT_TIMEOUT_S)
                if not self._reinit(s, self._clock(), resume=True):
                    raise BodyError(
                        f"cannot re-initialise {s.joint.name} after reboot: {s.message}"
                    )
                self._holds_step(self._clock())
            except PortLostError as exc:
                self._port_lost(self._clock())
                raise BodyError(f"cannot reboot {s.joint.name}: {exc}") from exc

    # ------------------------------------------------------------------ inspection
    def diagnostics(self, *, report: bool = True) -> BusDiagnostics:
        """Structured status of the bus and of each servo.

        Args:
            report: Whether this snapshot is shown to someone (published on /diagnostics,
                logged): a fault it returns then counts as reported, and goes once it has
                been for :data:`~.faults.EVENT_REPORT_S`. False for a look that shows
                nobody (e.g. which servos still have torque), so the faults stay until a
                report has shown them.
        """
        with self._lock:
            now, mono = self._clock(), time.monotonic()
            servos = tuple(
                servo_status(s, self._bus.counter(s.id), now, mono, report) for s in self._servos
            )
            totals = [self._bus.counter(s.id) for s in self._servos]
            return BusDiagnostics(
                port=self._cfg.bus.port,
                port_open=self._bus.is_open,
                enabled=self._enabled,
                fast_sync_read=self._chain.fast,
                hold_reason=self._holds.reason,
                stale=self._holds.stale,
                port_losses=self._bus.port_losses,
                reconnects=self._reconnects,
                fast_read_failures=self._chain.fast_failures,
                commands_ignored=self._ignored,
                goals_skipped=self._chain.skipped,
                stale_holds=self._holds.stale_holds,
                latency_timer_ms=self._cfg.bus.latency_timer_ms,
                usb_latency_timer_ms=self._usb_latency,
                warnings=(*self._faults.current(report), *self._warnings, *self._extra_warnings),
                last_error=self._bus.last_error,
                timing=self.timing(),
                servos=servos,
                bad_blocks=sum(c.bad_blocks for c in totals),
                suspect_reads=self._chain.suspect_total,
                watchdog_firings=self._watchdog.firings,
                longest_stall_ms=self._watchdog.longest_stall_ms,
            )

    def timing(self) -> BusTiming:
        """Software time per bus operation (see :class:`BusTiming`)."""
        return BusTiming(
            self._t_write.snapshot(), self._t_read.snapshot(), self._t_extra.snapshot()
        )

    def reset_timing(self) -> None:
        """Forget the timing counters."""
        with self._lock:
            self._t_write, self._t_read, self._t_extra = OpTimer(), OpTimer(), OpTimer()

    def add_warning(self, text: str) -> None:
        """Report a set-up problem found outside the body in ``diagnostics().warnings``.

        E.g. refused real-time scheduling of the thread that runs the cycle.
        """
        with self._lock:
            if text not in self._extra_warnings:
                self._extra_warnings.append(text)

    def emergency_stop(self) -> None:
        """Torque off and close, from a signal handler or at exit (best effort).

        Waits up to 1 s for the lock (another thread may be mid-transaction); if it does not
        come, sends the torque-off Sync Write anyway and closes the port.
        """
        if self._lock.acquire(timeout=1.0):
            try:
                self.close()
            except Exception:
                pass
            finally:
                self._lock.release()
            return
        with contextlib.suppress(Exception):
            self._bus.sync_write(64, 1, {s.id: b"\x00" for s in self._servos})
        with contextlib.suppress(Exception):
            self._bus.close()
        self._closed = True

    # ------------------------------------------------------------------ internals
    def _lookup(self, joint: str | int) -> ServoState:
        for s in self._servos:
            if (isinstance(joint, str) and s.joint.name == joint) or s.id == joint:
                return s
        valid = [*self.joint_names, *(str(s.id) for s in self._servos)]
        raise NameNotFoundError("joint or servo id", str(joint), valid)

    def _checked(self, v: FloatArray, what: str) -> FloatArray:
        return checked_vector(v, self._names, what)

    def _reading(self) -> JointReading:
        st = self._chain.st
        return JointReading(q=st.q.copy(), dq=st.dq.copy(), t_s=float(st.t_read.min()))

    def _reinit(self, s: ServoState, now: float, *, resume: bool | None = None) -> bool:
        if resume is None:
            resume = self._cfg.safety.resume_after_reconnect
        return setup.reinit(self._chain, s, now, enabled=self._enabled, resume=resume)

    # --- slow work of read()
    def _slow_work(self, now: float) -> None:
        chain = self._chain
        for s in self._servos:
            if s.need_hw_read and s.online:
                v = chain.read_int(s, "hardware_error_status")
                if v is not None:
                    s.need_hw_read = False
                    if v and v != s.hw_error:
                        s.message = "hardware error: " + ", ".join(ct.hardware_error_names(v))
                    s.hw_error = v
        self._holds_step(now)
        self._poll.step(now)
        self._probe.note_losses()
        self._probe.step(now)

    def _holds_step(self, now: float) -> None:
        off = self._holds.step(now, self._enabled)
        if off is not None:
            self._enabled = False
            setup.torque_off_all(self._chain)
            self._bus.last_error = off

    def _maybe_reconnect(self, now: float) -> None:
        if now < self._next_retry_t:
            return
        self._next_retry_t = now + self._cfg.safety.retry_period_s
        if not self._bus.open():
            return
        self._reconnects += 1
        for s in self._servos:
            self._reinit(s, now)

    def _port_lost(self, now: float) -> None:
        self._bus.close()
        for s in self._servos:
            s.lost()
        self._next_retry_t = now

"""Setting the servos up: model checks, configuration, Return Delay Time, torque, return.

Functions on a :class:`~motion_graph.bodies.dynamixel.chain.ServoChain` that the body calls
at connect, enable, disable and when a servo answers again:

* :func:`connect_all`: everything ``connect`` does after opening the port.
* :func:`check_servos`: every configured servo answers with its configured model number.
* :func:`configure`: torque off, then the EEPROM items (only where they differ: EEPROM
  wears) and the RAM items of the configuration.
* :func:`check_return_delays`: with ``return_delay_us: keep``, a Return Delay Time (the
  factory value is 500 us) that makes the replies of a group read arrive after the SDK
  stopped waiting is refused, with the servos and the fix named.
* :func:`check_enable`: what must hold before torque goes on.
* :func:`torque_on_here`, :func:`torque_off_all`: torque changes, never with a jump.
* :func:`reinit`: a servo that answers again, re-initialised from its measured position.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

from motion_graph.bodies.dynamixel import control_table as ct
from motion_graph.bodies.dynamixel import protocol as proto
from motion_graph.bodies.dynamixel.chain import ServoChain
from motion_graph.bodies.dynamixel.servo_state import ServoState
from motion_graph.errors import BodyError

#: A group read's replies may take at most this share of the SDK's timeout for them.
REPLY_TIME_SHARE = 0.8


def connect_all(chain: ServoChain, now: float, usb_latency: int | None) -> list[str]:
    """Check and configure every servo (torque off) and read where they are.

    Returns:
        The set-up warnings.

    Raises:
        BodyError: A servo is missing or another model, a configuration write fails, a
            Return Delay Time does not fit, or a position cannot be read.
    """
    check_servos(chain)
    for s in chain.servos:
        s.firmware = chain.read_int(s, "firmware_version", required=True)
        configure(chain, s)
        s.online = True
    choose_read_mode(chain)
    warnings = setup_warnings(chain, usb_latency) + check_return_delays(chain)
    chain.cycle_read(now)
    if not all(s.read_ok for s in chain.servos):
        chain.cycle_read(now)  # one retry
    bad = [s for s in chain.servos if not s.read_ok]
    if bad:
        raise BodyError(
            "cannot read positions of " + ", ".join(f"{s.joint.name} ({s.message})" for s in bad)
        )
    for s in chain.servos:
        s.took_goal(s.limited(s.q), now)
        s.torque = False
    return warnings


def check_enable(chain: ServoChain, now: float, limit_tolerance_rad: float) -> None:
    """Check that torque may go on: every servo online, error free, read now, in its limits.

    Reads every servo (one retry), so the goals of :func:`torque_on_here` are measured now.

    Raises:
        BodyError: What is wrong, with the servos named and the fix.
    """
    servos = chain.servos
    offline = [s for s in servos if not s.online]
    if offline:
        raise BodyError(
            "cannot enable: servos not answering: "
            + ", ".join(f"{s.joint.name} (id {s.id})" for s in offline)
        )
    errors = [s for s in servos if s.hw_error]
    if errors:
        raise BodyError(
            "cannot enable: hardware errors on "
            + ", ".join(
                f"{s.joint.name} (id {s.id}): " + ", ".join(ct.hardware_error_names(s.hw_error))
                for s in errors
            )
            + "; reboot them first (DynamixelBody.reboot)"
        )
    chain.cycle_read(now)
    if not all(s.fresh for s in servos):
        chain.cycle_read(now)  # one retry
    bad = [s for s in servos if not s.fresh]
    if bad:
        raise BodyError(
            "cannot enable: reading "
            + ", ".join(f"{s.joint.name} failed ({s.message})" for s in bad)
        )
    tol = limit_tolerance_rad
    far = [s for s in servos if not s.joint.min_rad - tol <= s.q <= s.joint.max_rad + tol]
    if far:
        raise BodyError(
            "cannot enable: joints outside their limits: "
            + ", ".join(
                f"{s.joint.name} at {s.q:.3f} rad, limits "
                f"[{s.joint.min_rad:g}, {s.joint.max_rad:g}]"
                for s in far
            )
            + "; move them inside by hand (torque is off)"
        )


def check_servos(chain: ServoChain) -> None:
    """Ping every servo (one retry) and check its model number.

    Raises:
        BodyError: Servos that do not answer, or that are another model, all named.
    """
    missing, wrong = [], []
    for s in chain.servos:
        reply, model = chain.bus.ping(s.id)
        if reply.comm != 0:
            reply, model = chain.bus.ping(s.id)
        if reply.comm != 0:
            missing.append(f"{s.joint.name} (id {s.id}): {reply.describe()}")
        elif model != s.joint.info.model_number:
            actual = ct.model_by_number(model)
            wrong.append(
                f"{s.joint.name} (id {s.id}): configured {s.joint.model} (model number "
                f"{s.joint.info.model_number}), the servo reports model number {model}"
                + (f" ({actual.name})" if actual else " (not a supported model)")
            )
    if missing or wrong:
        parts = []
        if missing:
            parts.append(
                "servos not answering on " + chain.cfg.bus.port + ": " + "; ".join(missing)
            )
        if wrong:
            parts.append("wrong servo models: " + "; ".join(wrong))
        raise BodyError(". ".join(parts))


def configure(chain: ServoChain, s: ServoState) -> None:
    """Torque off, then the configured EEPROM items (only if different) and RAM items.

    Raises:
        BodyError: A write failed or could not be confirmed.
    """
    srl = chain.read_int(s, "status_return_level")
    if srl != 2:
        chain.write(s, "status_return_level", 2)  # may not be confirmed at level 0/1
    chain.write_checked(s, "torque_enable", 0)
    s.torque = False
    j = s.joint
    lo, hi = j.tick_limits
    eeprom = [
        ("operating_mode", ct.OPERATING_MODES[j.operating_mode]),
        ("drive_mode", 0),
        ("min_position_limit", lo),
        ("max_position_limit", hi),
    ]
    delay = chain.cfg.bus.return_delay_us
    if delay is not None:
        eeprom.append(("return_delay_time", delay // ct.RETURN_DELAY_UNIT_US))
    for name, value in eeprom:
        if chain.read_int(s, name, required=True) != value:
            chain.write_checked(s, name, value)
    if j.profile_velocity_raw is not None:
        chain.write_checked(s, "profile_velocity", j.profile_velocity_raw)
    if j.profile_acceleration_raw is not None:
        chain.write_checked(s, "profile_acceleration", j.profile_acceleration_raw)
    if j.position_gains is not None:
        chain.write_checked(s, "position_p_gain", j.position_gains.p)
        chain.write_checked(s, "position_i_gain", j.position_gains.i)
        chain.write_checked(s, "position_d_gain", j.position_gains.d)
    if s.watchdog_supported:
        chain.write_checked(s, "bus_watchdog", 0)
        if chain.cfg.safety.watchdog_ms:
            chain.write_checked(s, "bus_watchdog", chain.cfg.safety.watchdog_register)
    s.hw_error = chain.read_int(s, "hardware_error_status") or 0


def check_return_delays(chain: ServoChain) -> list[str]:
    """Check the servos' Return Delay Time against the SDK's wait for a group read.

    Only with ``return_delay_us: keep`` (else :func:`configure` wrote it). Each servo waits
    its delay before it answers; the delays of one group read add up, and the SDK waits
    :func:`~motion_graph.bodies.dynamixel.protocol.sdk_read_timeout_ms` for the lot.

    Returns:
        Warnings (delays that fit but cost time every cycle).

    Raises:
        BodyError: The replies would not fit :data:`REPLY_TIME_SHARE` of the timeout; the
            message names the servos and the fix.
    """
    if chain.cfg.bus.return_delay_us is not None:
        return []
    delays = {}
    for s in chain.servos:
        v = chain.read_int(s, "return_delay_time", required=True)
        delays[s.id] = (v or 0) * ct.RETURN_DELAY_UNIT_US
    slow = [s for s in chain.servos if delays[s.id]]
    if not slow:
        return []
    bus, n = chain.cfg.bus, len(chain.servos)
    length = proto.CYCLE_READ_LENGTH
    need = proto.read_reply_time_ms(
        n, length, bus.baud_rate, list(delays.values()), fast=chain.fast
    )
    budget = proto.sdk_read_timeout_ms(n, length, bus.baud_rate, bus.latency_timer_ms)
    listed = ", ".join(f"{s.joint.name} (id {s.id}): {delays[s.id]} us" for s in slow)
    if need <= REPLY_TIME_SHARE * budget:
        return [f"Return Delay Time of {listed}: every group read waits "
                f"{sum(delays.values()) / 1000.0:.1f} ms for it; set bus.return_delay_us: 0"]
    factory = " (500 us is the factory value)" if 500 in delays.values() else ""
    raise BodyError(
        f"Return Delay Time too long on {listed}{factory}: the replies of a group read of "
        f"{n} servos take {need:.1f} ms, and the SDK waits {budget:.1f} ms for them "
        f"(latency_timer_ms {bus.latency_timer_ms}); every cycle would time out. Fix: set "
        f"bus.return_delay_us: 0 in {chain.cfg.source} (the driver then writes it at "
        "connect), or write 0 to Return Delay Time (9) of these servos (e.g. with DYNAMIXEL "
        "Wizard 2.0)"
    )


def choose_read_mode(chain: ServoChain) -> None:
    """Fast Sync Read when every servo's firmware has it (or as the config forces)."""
    supported = all(
        s.firmware is not None and s.joint.info.supports_fast_sync_read(s.firmware)
        for s in chain.servos
    )
    want = chain.cfg.bus.fast_sync_read
    chain.fast = supported if want is None else want


def usb_latency_timer(port: str) -> int | None:
    """The USB-serial adapter's latency timer behind ``port`` [ms], if Linux says."""
    name = os.path.basename(os.path.realpath(port))
    try:
        return int(Path(f"/sys/bus/usb-serial/devices/{name}/latency_timer").read_text().strip())
    except (OSError, ValueError):
        return None


def setup_warnings(chain: ServoChain, usb_latency: int | None) -> list[str]:
    """Set-up problems: a slow adapter, forced features the firmware lacks, no watchdog."""
    cfg, w = chain.cfg, []
    if usb_latency is not None and usb_latency > cfg.bus.latency_timer_ms:
        name = os.path.basename(os.path.realpath(cfg.bus.port))
        w.append(
            f"the USB-serial latency timer of {name} is {usb_latency} ms (config: "
            f"{cfg.bus.latency_timer_ms} ms); every reply waits that long: "
            f"echo {cfg.bus.latency_timer_ms} > /sys/bus/usb-serial/devices/{name}/latency_timer"
        )
    if cfg.bus.fast_sync_read and not all(
        s.firmware is not None and s.joint.info.supports_fast_sync_read(s.firmware)
        for s in chain.servos
    ):
        w.append("fast_sync_read is forced on but some servos' firmware lacks it")
    if cfg.safety.watchdog_ms:
        old = [s for s in chain.servos if not s.watchdog_supported]
        if old:
            w.append(
                "no Bus Watchdog (firmware too old) on "
                + ", ".join(f"{s.joint.name} (v{s.firmware})" for s in old)
            )
    return w


def torque_on_here(chain: ServoChain, s: ServoState, now: float) -> None:
    """Goal := measured position (read in this call, torque off), watchdog re-armed, torque on."""
    chain.set_goal_torque_off(s, now)
    if s.watchdog_supported and chain.cfg.safety.watchdog_ms:
        chain.write_checked(s, "bus_watchdog", 0)
        chain.write_checked(s, "bus_watchdog", chain.cfg.safety.watchdog_register)
    chain.write_checked(s, "torque_enable", 1)
    s.torque = True


def torque_off_all(chain: ServoChain) -> None:
    """Torque off on every servo: one Sync Write to all, then confirmed per online servo."""
    if not chain.bus.is_open:
        return
    # Every configured servo hears the Sync Write, offline ones too: a servo given up on
    # after two failed replies may hear again (a flaky cable) and must not stay on.
    chain.bus.sync_write(64, 1, {s.id: b"\x00" for s in chain.servos})
    for s in chain.online():
        for _ in range(2):
            if chain.write(s, "torque_enable", 0).ok:
                s.torque = False
                break
        else:
            s.message = "torque off not confirmed"


def reboot_and_wait(chain: ServoChain, s: ServoState, timeout_s: float) -> None:
    """Send Reboot to one servo and wait (reading the others) until it answers again.

    Raises:
        BodyError: It did not answer within ``timeout_s`` [s].
    """
    chain.bus.reboot(s.id)
    s.lost()
    deadline = time.monotonic() + timeout_s
    while True:
        time.sleep(0.01)
        chain.cycle_read(chain.clock())  # keeps the others' watchdogs fed
        reply, _ = chain.bus.ping(s.id)
        if reply.comm == 0:
            return
        if time.monotonic() > deadline:
            s.message = "did not answer after reboot"
            raise BodyError(
                f"{s.joint.name} (id {s.id}) did not answer within {timeout_s} s of its reboot"
            )


def reinit(
    chain: ServoChain, s: ServoState, now: float, *, enabled: bool, resume: bool
) -> bool:
    """Bring back a servo that answers again: state, configuration, torque.

    Powered on again (torque off): configured again, goal := measured, and torqued on if
    ``enabled`` and ``resume``. Still torqued (only the link was lost): a fired watchdog is
    cleared and the goal steps toward the measured position at the joint's speed limit.

    Returns:
        Whether it is back online.
    """
    try:
        reply, model = chain.bus.ping(s.id)
        if reply.comm != 0:
            s.message = f"not answering: {reply.describe()}"
            return False
        if model != s.joint.info.model_number:
            s.message = (
                f"answers with model number {model}, configured {s.joint.model} "
                f"({s.joint.info.model_number}); left offline"
            )
            return False
        fw = chain.read_int(s, "firmware_version")
        block = chain.bus.read(s.id, *proto.TORQUE_BLOCK)
        pos = chain.bus.read(s.id, proto.CYCLE_READ_ADDRESS, proto.CYCLE_READ_LENGTH)
        if fw is None or not block.ok or not pos.ok:
            s.message = "re-initialisation reads failed"
            return False
        s.firmware = fw
        s.measured(*s.decode(pos.data), now, time.monotonic())
        s.hw_error = block.data[6]
        torque_on = block.data[0] == 1
        if not torque_on:
            configure(chain, s)  # power cycled or rebooted: RAM settings are gone
            s.took_goal(s.limited(s.q), now)  # where it is; nothing moves with torque off
        else:
            if s.watchdog_supported and chain.read_int(s, "bus_watchdog") == -1:
                chain.write_checked(s, "bus_watchdog", 0)
            if s.goal is None:
                s.took_goal(s.limited(s.q), now)
            r = chain.write_goal(s, s.q, now)
            if not r.ok:
                raise BodyError(f"goal write failed: {r.describe()}")
            chain.st.hold[s.index] = s.limited(s.q)
            if s.watchdog_supported and chain.cfg.safety.watchdog_ms:
                chain.write_checked(s, "bus_watchdog", chain.cfg.safety.watchdog_register)
        s.torque = torque_on
        s.online = True
        s.reconnects += 1
        s.message = ""
        choose_read_mode(chain)
        if enabled and not s.hw_error:
            if resume:
                if not torque_on:
                    torque_on_here(chain, s, now)
            elif torque_on:
                chain.write_checked(s, "torque_enable", 0)
                s.torque = False
                s.message = "answers again; torque off until enable()"
        elif not enabled and torque_on:
            chain.write_checked(s, "torque_enable", 0)
            s.torque = False
        return True
    except BodyError as exc:
        s.lost()
        s.message = f"re-initialisation failed: {exc}"
        return False

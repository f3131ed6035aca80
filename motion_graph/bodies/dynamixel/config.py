"""Servo configuration files (``config/servos/*.yaml``): bus, safety and per-joint servo maps.

The format (documented with examples in ``docs/dynamixel.md``)::

    version: 1
    bus:
      port: /dev/ttyUSB0          # serial device (a /dev/serial/by-id/... path is stabler)
      baud_rate: 1000000          # [bit/s]; must match the servos' Baud Rate (8)
      protocol: 2.0               # only Protocol 2.0 is supported
      latency_timer_ms: 1         # the SDK's timeout margin; set the adapter's to match
      fast_sync_read: auto        # auto | true | false
      return_delay_us: 0          # written to Return Delay Time (9); keep: leave the servos'
                                  # (checked at connect); default 0
    safety:
      command_timeout_s: 0.5      # no send() for this long -> hold the measured posture
      on_hardware_error: hold     # report | hold | torque_off
      watchdog_ms: 100            # Bus Watchdog (98); 0 = off; multiple of 20 up to 2540
      diagnostics_period_s: 0.5   # temperature / voltage / error status poll period
      retry_period_s: 0.5         # reopen a lost port / ping a silent servo this often
      resume_after_reconnect: true
      max_step_dt_s: 0.05         # a goal moves at most max_velocity * this (the cycle)
    joints:                       # joint name -> servo; this order is the joint order
      r_sho_pitch:
        id: 1
        model: XM430-W350
        zero_offset_ticks: 2048   # or zero_offset_rad: raw servo angle at joint zero
        direction: 1              # +1: joint angle grows with ticks; -1: opposite
        min_rad: -3.0
        max_rad: 1.0
        max_velocity_rad_s: 3.0   # commands are rate limited to this speed
        operating_mode: position  # optional: position | current_based_position
        profile_velocity_rad_s: 0 # optional: Profile Velocity (112); 0 = no limit
        profile_acceleration_rad_s2: 0  # optional: Profile Acceleration (108)
        position_gains: {p: 800, i: 0, d: 0}  # optional raw Position P/I/D Gain values

Joint angle and servo ticks: ``ticks = zero_offset_ticks + direction * q * 4096 / (2 pi)``.
Read with the package's config reader (:mod:`motion_graph.config_yaml`): every problem is
reported as a :class:`~motion_graph.errors.ConfigError` with the file and line, and lists
the valid choices where there is a fixed set.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import cast

import yaml

from motion_graph.bodies.dynamixel.control_table import (
    BUS_WATCHDOG_MAX,
    BUS_WATCHDOG_UNIT_MS,
    MODELS,
    OPERATING_MODES,
    RETURN_DELAY_UNIT_US,
    SDK_BAUD_RATES,
)
from motion_graph.bodies.dynamixel.settings import (
    DRIVER_OPERATING_MODES,
    HARDWARE_ERROR_POLICIES,
    BusConfig,
    HardwareErrorPolicy,
    JointServo,
    PositionGains,
    SafetyConfig,
    ServoConfig,
)
from motion_graph.config_yaml import ConfigMap, parse_config, read_config

__all__ = [
    "DRIVER_OPERATING_MODES",
    "HARDWARE_ERROR_POLICIES",
    "BusConfig",
    "HardwareErrorPolicy",
    "JointServo",
    "PositionGains",
    "SafetyConfig",
    "ServoConfig",
    "load_servo_config",
    "parse_servo_config",
    "servo_config_from_mapping",
]

SUPPORTED_VERSIONS = (1,)
"""Format versions this loader reads."""
_WHAT = "servo config"
_EMPTY = "expected keys version, bus, safety, joints"
_TOP_KEYS = ("version", "bus", "safety", "joints")
_BUS_KEYS = (
    "port",
    "baud_rate",
    "protocol",
    "latency_timer_ms",
    "fast_sync_read",
    "return_delay_us",
)
_SAFETY_KEYS = (
    "command_timeout_s",
    "on_hardware_error",
    "watchdog_ms",
    "diagnostics_period_s",
    "retry_period_s",
    "resume_after_reconnect",
    "max_step_dt_s",
)
_JOINT_KEYS = (
    "id",
    "model",
    "zero_offset_ticks",
    "zero_offset_rad",
    "direction",
    "min_rad",
    "max_rad",
    "max_velocity_rad_s",
    "operating_mode",
    "profile_velocity_rad_s",
    "profile_acceleration_rad_s2",
    "position_gains",
)
_JOINT_REQUIRED = ("id", "model", "direction", "min_rad", "max_rad", "max_velocity_rad_s")
_GAIN_KEYS = ("p", "i", "d")
_GAIN_MAX = 16383
"""Largest Position P/I/D Gain register value."""
_PROFILE_MAX = 32767
"""Largest Profile Velocity / Acceleration register value."""


def load_servo_config(path: str | Path) -> ServoConfig:
    """Load and check a servo configuration file.

    Args:
        path: The YAML file.

    Returns:
        The configuration.

    Raises:
        ConfigError: The file is missing, is not valid YAML, or breaks a rule; the error
            carries the file and line.
    """
    return _parse(read_config(path, _WHAT, empty=_EMPTY))


def parse_servo_config(text: str, file: str = "<string>") -> ServoConfig:
    """Parse a servo configuration from YAML text (see :func:`load_servo_config`)."""
    return _parse(parse_config(text, file, _WHAT, empty=_EMPTY))


def servo_config_from_mapping(data: Mapping[str, object], file: str = "<mapping>") -> ServoConfig:
    """Build a configuration from an already-parsed mapping (e.g. a ROS parameter dict)."""
    return parse_servo_config(yaml.safe_dump(dict(data), sort_keys=False), file)


def _parse(top: ConfigMap) -> ServoConfig:
    top.check_keys(_TOP_KEYS, required=("version", "bus", "joints"))
    top.integer("version", choices=SUPPORTED_VERSIONS, noun="version")
    bus = _parse_bus(top.sub("bus"))
    safety = _parse_safety(top.sub("safety", default_empty=True))
    joints_map = top.sub("joints")
    if not len(joints_map):
        raise joints_map.error(None, "joints: at least one joint is needed")
    joints: list[JointServo] = []
    seen_ids: dict[int, tuple[str, int]] = {}
    for name in joints_map:
        j = _parse_joint(name, joints_map.sub(name))
        line = joints_map.key_line(name)
        if j.id in seen_ids:
            other, other_line = seen_ids[j.id]
            raise joints_map.error(
                name,
                f"{joints_map.name(name)}: id {j.id} is already used by joint {other!r} "
                f"(line {other_line})",
                at_key=True,
            )
        seen_ids[j.id] = (name, line)
        joints.append(j)
    return ServoConfig(bus=bus, safety=safety, joints=tuple(joints), source=top.file)


def _parse_bus(m: ConfigMap) -> BusConfig:
    m.check_keys(_BUS_KEYS, required=("port",))
    port = m.string("port")
    baud = m.integer("baud_rate", 1_000_000, choices=SDK_BAUD_RATES, noun="baud rate")
    protocol = m.number("protocol", 2.0)
    if protocol != 2.0:
        raise m.error(
            "protocol", f"{m.name('protocol')}: unsupported protocol {protocol:g}; valid: 2.0"
        )
    latency = m.integer("latency_timer_ms", 1, minimum=1, maximum=255)
    fast: bool | None = None  # auto
    if "fast_sync_read" in m and m.word("fast_sync_read", ("auto",)) is None:
        fast = m.boolean("fast_sync_read", or_words=("auto",))
    delay: int | None = None
    if m.word("return_delay_us", ("keep",)) is None:
        delay = m.integer(
            "return_delay_us",
            BusConfig.return_delay_us,
            minimum=0,
            maximum=254 * RETURN_DELAY_UNIT_US,
            or_words=("keep",),
        )
        if delay % RETURN_DELAY_UNIT_US:
            raise m.error(
                "return_delay_us",
                f"{m.name('return_delay_us')} must be a multiple "
                f"of {RETURN_DELAY_UNIT_US} us (the register's unit), got {delay}",
            )
    return BusConfig(
        port=port,
        baud_rate=baud,
        protocol=protocol,
        latency_timer_ms=latency,
        fast_sync_read=fast,
        return_delay_us=delay,
    )


def _parse_safety(m: ConfigMap) -> SafetyConfig:
    d = SafetyConfig()
    m.check_keys(_SAFETY_KEYS)
    max_wd = BUS_WATCHDOG_MAX * BUS_WATCHDOG_UNIT_MS
    watchdog = m.integer("watchdog_ms", d.watchdog_ms, minimum=0, maximum=max_wd)
    if watchdog % BUS_WATCHDOG_UNIT_MS:
        raise m.error(
            "watchdog_ms",
            f"{m.name('watchdog_ms')} must be 0 (off) or a multiple of {BUS_WATCHDOG_UNIT_MS} "
            f"ms up to {max_wd} ms (the register's unit), got {watchdog}",
        )
    policy = m.choice(
        "on_hardware_error", HARDWARE_ERROR_POLICIES, d.on_hardware_error, noun="policy"
    )
    return SafetyConfig(
        command_timeout_s=m.number("command_timeout_s", d.command_timeout_s, positive=True),
        on_hardware_error=cast(HardwareErrorPolicy, policy),
        watchdog_ms=watchdog,
        diagnostics_period_s=m.number(
            "diagnostics_period_s", d.diagnostics_period_s, positive=True
        ),
        retry_period_s=m.number("retry_period_s", d.retry_period_s, positive=True),
        resume_after_reconnect=m.boolean("resume_after_reconnect", d.resume_after_reconnect),
        max_step_dt_s=m.number("max_step_dt_s", d.max_step_dt_s, positive=True),
    )


def _parse_joint(name: str, m: ConfigMap) -> JointServo:
    m.check_keys(_JOINT_KEYS, required=_JOINT_REQUIRED)
    sid = m.integer("id", minimum=0, maximum=252)
    model = m.choice("model", sorted(MODELS), noun="servo model")
    info = MODELS[model]
    if ("zero_offset_ticks" in m) == ("zero_offset_rad" in m):
        raise m.error(None, f"{m.what}: give exactly one of zero_offset_ticks, zero_offset_rad")
    if "zero_offset_ticks" in m:
        zero = m.number("zero_offset_ticks", minimum=0.0, maximum=float(info.max_position_tick))
    else:
        zero = m.number("zero_offset_rad", minimum=0.0, maximum=2.0 * math.pi) * info.ticks_per_rad
    direction = m.integer("direction")
    if direction not in (1, -1):
        raise m.error("direction", f"{m.name('direction')} must be 1 or -1, got {direction}")
    lo = m.number("min_rad")
    hi = m.number("max_rad")
    if not lo < hi:
        raise m.error(
            "max_rad", f"{m.name('max_rad')} must be greater than min_rad ({lo:g}), got {hi:g}"
        )
    vmax = m.number("max_velocity_rad_s", positive=True)
    mode = m.choice("operating_mode", DRIVER_OPERATING_MODES, "position", noun="operating mode")
    if OPERATING_MODES[mode] not in info.operating_modes:
        valid = [n for n in DRIVER_OPERATING_MODES if OPERATING_MODES[n] in info.operating_modes]
        raise m.error(
            "operating_mode",
            f"{m.name('operating_mode')}: {model} has no {mode!r} "
            f"mode; valid for it: {', '.join(valid)}",
        )
    pv = m.number("profile_velocity_rad_s", minimum=0.0) if "profile_velocity_rad_s" in m else None
    pa = (
        m.number("profile_acceleration_rad_s2", minimum=0.0)
        if "profile_acceleration_rad_s2" in m
        else None
    )
    gains = None
    if "position_gains" in m:
        g = m.sub("position_gains")
        g.check_keys(_GAIN_KEYS, required=_GAIN_KEYS)
        p, i, d = (g.integer(k, minimum=0, maximum=_GAIN_MAX) for k in _GAIN_KEYS)
        gains = PositionGains(p=p, i=i, d=d)
    joint = JointServo(
        name=name,
        id=sid,
        model=model,
        zero_offset_ticks=zero,
        direction=direction,
        min_rad=lo,
        max_rad=hi,
        max_velocity_rad_s=vmax,
        operating_mode=mode,
        profile_velocity_rad_s=pv,
        profile_acceleration_rad_s2=pa,
        position_gains=gains,
    )
    for key, q in (("min_rad", lo), ("max_rad", hi)):
        t = joint.ticks(q)
        if not -0.5 <= t <= info.max_position_tick + 0.5:
            raise m.error(
                key,
                f"{m.name(key)}: {q:g} rad maps to servo position {t:.0f} ticks, outside 0..."
                f"{info.max_position_tick} of {model} in {mode} mode "
                f"(zero_offset_ticks {zero:g}, direction {direction})",
            )
    if (joint.profile_velocity_raw or 0) > _PROFILE_MAX:
        raise m.error(
            "profile_velocity_rad_s",
            f"{m.name('profile_velocity_rad_s')}: {pv:g} rad/s exceeds the register's range",
        )
    if (joint.profile_acceleration_raw or 0) > _PROFILE_MAX:
        raise m.error(
            "profile_acceleration_rad_s2",
            f"{m.name('profile_acceleration_rad_s2')}: {pa:g} rad/s^2 exceeds the register's range",
        )
    return joint

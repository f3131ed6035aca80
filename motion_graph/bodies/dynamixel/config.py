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
Every problem is reported as a :class:`~motion_graph.errors.ConfigError` with the file and
line, and lists the valid choices where there is a fixed set.
"""

from __future__ import annotations

import contextlib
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
from motion_graph.errors import ConfigError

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

# ----------------------------------------------------------------------------- loading

_SCALAR_LOADER = yaml.SafeLoader("")


class _Map:
    """A YAML mapping with line numbers, for strict reading with good messages."""

    def __init__(self, node: yaml.Node, file: str, what: str) -> None:
        self.file = file
        self.what = what
        self.line = node.start_mark.line + 1
        if not isinstance(node, yaml.MappingNode):
            raise ConfigError(file, self.line, f"{what} must be a mapping")
        self.items: dict[str, tuple[int, yaml.Node]] = {}
        for key_node, value_node in node.value:
            key = (
                _SCALAR_LOADER.construct_object(key_node)
                if isinstance(key_node, yaml.ScalarNode)
                else None
            )
            line = key_node.start_mark.line + 1
            if not isinstance(key, str):
                raise ConfigError(file, line, f"{what}: keys must be strings, got {key!r}")
            if key in self.items:
                first = self.items[key][0]
                raise ConfigError(
                    file, line, f"{what}: duplicate key {key!r} (first on line {first})"
                )
            self.items[key] = (line, value_node)

    def check_keys(self, required: tuple[str, ...], optional: tuple[str, ...] = ()) -> None:
        valid = (*required, *optional)
        for key, (line, _) in self.items.items():
            if key not in valid:
                raise ConfigError(
                    self.file,
                    line,
                    f"{self.what}: unknown key {key!r}; valid: {', '.join(valid)}",
                )
        for key in required:
            if key not in self.items:
                raise ConfigError(self.file, self.line, f"{self.what}: missing key {key!r}")

    def has(self, key: str) -> bool:
        return key in self.items

    def line_of(self, key: str) -> int:
        return self.items[key][0] if key in self.items else self.line

    def node(self, key: str) -> yaml.Node:
        return self.items[key][1]

    def sub(self, key: str) -> _Map:
        return _Map(self.node(key), self.file, f"{self.what}.{key}")

    def _scalar(self, key: str) -> object:
        node = self.node(key)
        if not isinstance(node, yaml.ScalarNode):
            raise ConfigError(self.file, self.line_of(key), f"{self.what}.{key} must be a value")
        return _SCALAR_LOADER.construct_object(node)

    def error(self, key: str, message: str) -> ConfigError:
        return ConfigError(self.file, self.line_of(key), f"{self.what}.{key}: {message}")

    def number(
        self,
        key: str,
        default: float | None = None,
        *,
        lo: float | None = None,
        hi: float | None = None,
        lo_open: bool = False,
    ) -> float:
        if not self.has(key):
            if default is None:
                raise ConfigError(self.file, self.line, f"{self.what}: missing key {key!r}")
            return default
        v = self._scalar(key)
        if isinstance(v, str):
            with contextlib.suppress(ValueError):
                v = float(v)
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise self.error(key, f"expected a number, got {v!r}")
        x = float(v)
        if lo is not None and (x <= lo if lo_open else x < lo):
            raise self.error(key, f"must be {'>' if lo_open else '>='} {lo:g}, got {x:g}")
        if hi is not None and x > hi:
            raise self.error(key, f"must be <= {hi:g}, got {x:g}")
        return x

    def integer(
        self, key: str, default: int | None = None, *, lo: int | None = None, hi: int | None = None
    ) -> int:
        if not self.has(key):
            if default is None:
                raise ConfigError(self.file, self.line, f"{self.what}: missing key {key!r}")
            return default
        v = self._scalar(key)
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.error(key, f"expected an integer, got {v!r}")
        if lo is not None and v < lo:
            raise self.error(key, f"must be >= {lo}, got {v}")
        if hi is not None and v > hi:
            raise self.error(key, f"must be <= {hi}, got {v}")
        return v

    def string(self, key: str, default: str | None = None) -> str:
        if not self.has(key):
            if default is None:
                raise ConfigError(self.file, self.line, f"{self.what}: missing key {key!r}")
            return default
        v = self._scalar(key)
        if not isinstance(v, str) or not v:
            raise self.error(key, f"expected a non-empty string, got {v!r}")
        return v

    def choice(self, key: str, choices: tuple[str, ...], default: str) -> str:
        v = self.string(key, default)
        if v not in choices:
            raise self.error(key, f"unknown value {v!r}; valid: {', '.join(choices)}")
        return v

    def boolean(self, key: str, default: bool) -> bool:
        if not self.has(key):
            return default
        v = self._scalar(key)
        if not isinstance(v, bool):
            raise self.error(key, f"expected true or false, got {v!r}")
        return v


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
    file = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(file, 0, f"cannot read servo config: {exc.strerror or exc}") from exc
    return parse_servo_config(text, file)


def parse_servo_config(text: str, file: str = "<string>") -> ServoConfig:
    """Parse a servo configuration from YAML text (see :func:`load_servo_config`)."""
    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark is not None else 0
        raise ConfigError(file, line, f"invalid YAML: {exc.problem or exc}") from exc
    except yaml.YAMLError as exc:
        raise ConfigError(file, 0, f"invalid YAML: {exc}") from exc
    if root is None:
        raise ConfigError(file, 1, "empty servo config; expected keys version, bus, safety, joints")
    top = _Map(root, file, "servo config")
    top.check_keys(("version", "bus", "joints"), ("safety",))
    version = top.integer("version")
    if version != 1:
        raise top.error("version", f"unsupported version {version}; valid: 1")
    bus = _parse_bus(top.sub("bus"))
    safety = _parse_safety(top.sub("safety")) if top.has("safety") else SafetyConfig()
    joints_map = top.sub("joints")
    if not joints_map.items:
        raise ConfigError(file, joints_map.line, "joints: at least one joint is needed")
    joints: list[JointServo] = []
    seen_ids: dict[int, tuple[str, int]] = {}
    for name in joints_map.items:
        j = _parse_joint(name, joints_map.sub(name))
        jm_line = joints_map.line_of(name)
        if j.id in seen_ids:
            other, other_line = seen_ids[j.id]
            raise ConfigError(
                file,
                jm_line,
                f"joints.{name}: id {j.id} is already used by joint {other!r} (line {other_line})",
            )
        seen_ids[j.id] = (name, jm_line)
        joints.append(j)
    return ServoConfig(bus=bus, safety=safety, joints=tuple(joints), source=file)


def _parse_bus(m: _Map) -> BusConfig:
    m.check_keys(
        ("port",),
        ("baud_rate", "protocol", "latency_timer_ms", "fast_sync_read", "return_delay_us"),
    )
    port = m.string("port")
    baud = m.integer("baud_rate", 1_000_000)
    if baud not in SDK_BAUD_RATES:
        raise m.error(
            "baud_rate",
            f"unsupported baud rate {baud}; valid: {', '.join(str(b) for b in SDK_BAUD_RATES)}",
        )
    protocol = m.number("protocol", 2.0)
    if protocol != 2.0:
        raise m.error("protocol", f"unsupported protocol {protocol:g}; valid: 2.0")
    latency = m.integer("latency_timer_ms", 1, lo=1, hi=255)
    fast: bool | None = None
    if m.has("fast_sync_read"):
        v = m._scalar("fast_sync_read")
        if isinstance(v, bool):
            fast = v
        elif v != "auto":
            raise m.error("fast_sync_read", f"unknown value {v!r}; valid: auto, true, false")
    delay: int | None = BusConfig.return_delay_us
    raw_delay = m._scalar("return_delay_us") if m.has("return_delay_us") else None
    if raw_delay == "keep":
        delay = None
    elif isinstance(raw_delay, str):
        raise m.error("return_delay_us", f"expected a time [us] or keep, got {raw_delay!r}")
    elif m.has("return_delay_us"):
        delay = m.integer("return_delay_us", lo=0, hi=254 * RETURN_DELAY_UNIT_US)
        if delay % RETURN_DELAY_UNIT_US:
            raise m.error(
                "return_delay_us", f"must be a multiple of {RETURN_DELAY_UNIT_US} us, got {delay}"
            )
    return BusConfig(
        port=port,
        baud_rate=baud,
        protocol=protocol,
        latency_timer_ms=latency,
        fast_sync_read=fast,
        return_delay_us=delay,
    )


def _parse_safety(m: _Map) -> SafetyConfig:
    d = SafetyConfig()
    m.check_keys(
        (),
        (
            "command_timeout_s",
            "on_hardware_error",
            "watchdog_ms",
            "diagnostics_period_s",
            "retry_period_s",
            "resume_after_reconnect",
            "max_step_dt_s",
        ),
    )
    max_wd = BUS_WATCHDOG_MAX * BUS_WATCHDOG_UNIT_MS
    watchdog = m.integer("watchdog_ms", d.watchdog_ms, lo=0, hi=max_wd)
    if watchdog % BUS_WATCHDOG_UNIT_MS:
        raise m.error(
            "watchdog_ms",
            f"must be 0 (off) or a multiple of {BUS_WATCHDOG_UNIT_MS} ms up to {max_wd} ms "
            f"(the register's unit), got {watchdog}",
        )
    return SafetyConfig(
        command_timeout_s=m.number("command_timeout_s", d.command_timeout_s, lo=0.0, lo_open=True),
        on_hardware_error=cast(
            HardwareErrorPolicy,
            m.choice("on_hardware_error", HARDWARE_ERROR_POLICIES, d.on_hardware_error),
        ),
        watchdog_ms=watchdog,
        diagnostics_period_s=m.number(
            "diagnostics_period_s", d.diagnostics_period_s, lo=0.0, lo_open=True
        ),
        retry_period_s=m.number("retry_period_s", d.retry_period_s, lo=0.0, lo_open=True),
        resume_after_reconnect=m.boolean("resume_after_reconnect", d.resume_after_reconnect),
        max_step_dt_s=m.number("max_step_dt_s", d.max_step_dt_s, lo=0.0, lo_open=True),
    )


def _parse_joint(name: str, m: _Map) -> JointServo:
    m.check_keys(
        ("id", "model", "direction", "min_rad", "max_rad", "max_velocity_rad_s"),
        (
            "zero_offset_ticks",
            "zero_offset_rad",
            "operating_mode",
            "profile_velocity_rad_s",
            "profile_acceleration_rad_s2",
            "position_gains",
        ),
    )
    sid = m.integer("id", lo=0, hi=252)
    model = m.string("model")
    if model not in MODELS:
        raise m.error("model", f"unknown servo model {model!r}; valid: {', '.join(sorted(MODELS))}")
    info = MODELS[model]
    if m.has("zero_offset_ticks") == m.has("zero_offset_rad"):
        raise ConfigError(
            m.file, m.line, f"{m.what}: give exactly one of zero_offset_ticks, zero_offset_rad"
        )
    if m.has("zero_offset_ticks"):
        zero = m.number("zero_offset_ticks", lo=0.0, hi=float(info.max_position_tick))
    else:
        zero_rad = m.number("zero_offset_rad", lo=0.0, hi=2.0 * math.pi)
        zero = zero_rad * info.ticks_per_rad
    direction = m.integer("direction")
    if direction not in (1, -1):
        raise m.error("direction", f"must be 1 or -1, got {direction}")
    lo = m.number("min_rad")
    hi = m.number("max_rad")
    if not lo < hi:
        raise m.error("max_rad", f"must be greater than min_rad ({lo:g}), got {hi:g}")
    vmax = m.number("max_velocity_rad_s", lo=0.0, lo_open=True)
    mode = m.choice("operating_mode", DRIVER_OPERATING_MODES, "position")
    if OPERATING_MODES[mode] not in info.operating_modes:
        valid = [n for n in DRIVER_OPERATING_MODES if OPERATING_MODES[n] in info.operating_modes]
        raise m.error(
            "operating_mode", f"{model} has no {mode!r} mode; valid for it: {', '.join(valid)}"
        )
    pv = m.number("profile_velocity_rad_s", lo=0.0) if m.has("profile_velocity_rad_s") else None
    pa = (
        m.number("profile_acceleration_rad_s2", lo=0.0)
        if m.has("profile_acceleration_rad_s2")
        else None
    )
    gains = None
    if m.has("position_gains"):
        g = m.sub("position_gains")
        g.check_keys(("p", "i", "d"))
        gains = PositionGains(
            p=g.integer("p", lo=0, hi=16383),
            i=g.integer("i", lo=0, hi=16383),
            d=g.integer("d", lo=0, hi=16383),
        )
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
                f"{q:g} rad maps to servo position {t:.0f} ticks, outside 0..."
                f"{info.max_position_tick} of {model} in {mode} mode "
                f"(zero_offset_ticks {zero:g}, direction {direction})",
            )
    if (joint.profile_velocity_raw or 0) > 32767:
        raise m.error("profile_velocity_rad_s", f"{pv:g} rad/s exceeds the register's range")
    if (joint.profile_acceleration_raw or 0) > 32767:
        raise m.error("profile_acceleration_rad_s2", f"{pa:g} rad/s^2 exceeds the register's range")
    return joint


def servo_config_from_mapping(data: Mapping[str, object], file: str = "<mapping>") -> ServoConfig:
    """Build a configuration from an already-parsed mapping (e.g. a ROS parameter dict)."""
    return parse_servo_config(yaml.safe_dump(dict(data), sort_keys=False), file)

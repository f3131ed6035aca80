"""Helpers shared by the DYNAMIXEL tests: configs, a fake clock, the emulator fixtures.

The config is four joints with different offsets, directions and models; the fixtures give
an emulator answering for them and bodies (through the real ``dynamixel_sdk``) that are
closed after the test.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator
from itertools import pairwise
from pathlib import Path

import numpy as np
import pytest

from motion_graph.bodies.dynamixel import DynamixelBody, ServoConfig, parse_servo_config
from motion_graph.bodies.dynamixel import protocol as p
from motion_graph.testing.dxl_emulator import DxlEmulator, GoalWrite

ROOT = Path(__file__).resolve().parents[1]
TPR = 4096 / (2 * math.pi)  # ticks per radian

# Four joints with different offsets, directions and models. latency_timer_ms 16 keeps
# spurious timeouts away on a loaded test machine (a silent servo costs ~35 ms).
JOINTS = """\
  a: {id: 1, model: XM430-W350, zero_offset_ticks: 2048, direction: 1,
      min_rad: -1.0, max_rad: 1.0, max_velocity_rad_s: 2.0,
      position_gains: {p: 900, i: 10, d: 20}}
  b: {id: 2, model: XM430-W350, zero_offset_ticks: 1024, direction: -1,
      min_rad: -1.2, max_rad: 1.2, max_velocity_rad_s: 2.0}
  c: {id: 3, model: XL430-W250, zero_offset_rad: 3.0, direction: 1,
      min_rad: -0.5, max_rad: 0.8, max_velocity_rad_s: 3.0}
  d: {id: 4, model: XL330-M288, zero_offset_ticks: 3000.5, direction: -1,
      min_rad: -1.5, max_rad: 1.5, max_velocity_rad_s: 3.0,
      profile_velocity_rad_s: 0.5}
"""


def config_text(
    port: str,
    *,
    policy: str = "hold",
    timeout_s: float = 0.5,
    watchdog_ms: int = 100,
    extra_bus: str = "",
    joints: str = JOINTS,
    latency_ms: int = 16,
    retry_s: float = 0.05,
    max_step_s: float = 0.05,
) -> str:
    return (
        "version: 1\n"
        "bus:\n"
        f"  port: {port}\n"
        "  baud_rate: 1000000\n"
        f"  latency_timer_ms: {latency_ms}\n"
        f"{extra_bus}"
        "safety:\n"
        f"  command_timeout_s: {timeout_s}\n"
        f"  on_hardware_error: {policy}\n"
        f"  watchdog_ms: {watchdog_ms}\n"
        "  diagnostics_period_s: 0.02\n"
        f"  retry_period_s: {retry_s}\n"
        f"  max_step_dt_s: {max_step_s}\n"
        "joints:\n" + joints
    )


def chain_joints(n: int) -> str:
    """``n`` XM430-W350 joints j1..jn with IDs 1..n, +-1.5 rad, 3 rad/s."""
    return "".join(
        f"  j{i}: {{id: {i}, model: XM430-W350, zero_offset_ticks: 2048, direction: 1, "
        f"min_rad: -1.5, max_rad: 1.5, max_velocity_rad_s: 3.0}}\n"
        for i in range(1, n + 1)
    )


def make_config(port: str, **kwargs: object) -> ServoConfig:
    return parse_servo_config(config_text(port, **kwargs))  # type: ignore[arg-type]


class FakeClock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


@pytest.fixture
def emu() -> Iterator[DxlEmulator]:
    cfg = make_config("/dev/null")
    with DxlEmulator.from_config(cfg) as e:
        yield e


@pytest.fixture
def make_body(emu: DxlEmulator) -> Iterator[Callable[..., DynamixelBody]]:
    bodies: list[DynamixelBody] = []

    def make(clock: Callable[[], float] = time.monotonic, **kwargs: object) -> DynamixelBody:
        body = DynamixelBody(make_config(emu.port, **kwargs), clock=clock, handle_signals=False)
        bodies.append(body)
        return body

    yield make
    for b in bodies:
        b.close()


def expected_tick(offset: float, direction: int, q: float) -> int:
    return round(offset + direction * q * TPR)


def goal(emu: DxlEmulator, sid: int) -> int:
    """Goal Position of a servo once the emulator has handled every write sent so far."""
    emu.settle()
    return emu.servo(sid).goal_position


OFFSETS = {1: (2048.0, 1), 2: (1024.0, -1), 3: (3.0 * TPR, 1), 4: (3000.5, -1)}


def sync_write_ids(emu: DxlEmulator) -> list[set[int]]:
    """IDs in each Sync Write of Goal Position the emulator received."""
    emu.settle()
    out = []
    for r in emu.instructions():
        if r.instruction == p.INST_SYNC_WRITE and r.params[:2] == bytes((116, 0)):
            out.append(set(r.params[4::5]))
    return out


def run(
    body: DynamixelBody,
    q: np.ndarray,
    cycles: int,
    clock: FakeClock | None = None,
    dt: float = 0.01,
) -> None:
    for _ in range(cycles):
        if clock is not None:
            clock.t += dt
        body.read()
        body.send(q, np.zeros_like(q))


# ------------------------------------------------------------------ set-up


def goal_steps(writes: list[GoalWrite]) -> list[int]:
    """Each goal's step from the goal before it [ticks], for the goals written with torque
    on (a goal written with torque off moves nothing: the one after it counts from it)."""
    return [abs(b.tick - a.tick) for a, b in pairwise(writes) if b.torque_on]

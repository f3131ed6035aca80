"""Bus faults real servo chains produce, through the real dynamixel_sdk and the emulator.

Each test injects one fault of issue 12 and checks what the driver does about it: a Fast
Sync Read block garbled in the middle of the chain (the packet's last CRC still valid), a
reading that implies an impossible speed, several consecutive servos going silent in a
chain that waits for them, a stall of the driver past the servos' Bus Watchdog, and the
factory Return Delay Time. The last test runs them all in one session and checks that no
servo was ever sent a goal further than one cycle at its speed limit allows (+1 tick).
"""

from __future__ import annotations

import math
import re
import time
from collections.abc import Callable

import numpy as np
import pytest
from _dxl_helpers import (
    TPR,
    FakeClock,
    chain_joints,
    emu,
    goal_steps,
    make_body,
    make_config,
    run,
)

from motion_graph.bodies.dynamixel import DynamixelBody, faults
from motion_graph.bodies.dynamixel.chain import ServoChain
from motion_graph.errors import BodyError
from motion_graph.testing.dxl_emulator import DxlEmulator

__all__ = ["emu", "make_body"]  # fixtures

HALF_TURN = 2048  # ticks: the garble and the glitch below move a reading by pi rad


def test_a_garbled_fast_sync_read_block_is_never_used(
    emu: DxlEmulator, make_body: Callable[..., DynamixelBody]
) -> None:
    body = make_body()
    body.enable()
    truth = body.read().q.copy()
    emu.garble_fast_block(2)  # servo 2 (joint b) is in the middle of the chain 1..4
    reading = body.read()
    assert reading.q[1] == pytest.approx(truth[1], abs=2 / TPR)  # read again: the truth
    d = body.diagnostics()
    assert d.servos[1].bad_blocks == 1 and d.bad_blocks == 1
    assert [s.bad_blocks for s in d.servos] == [0, 1, 0, 0]  # the others' blocks were good
    assert d.servos[1].read_ok and d.fast_read_failures == 1


def test_a_hold_in_a_cycle_with_a_garbled_block_does_not_move_the_servo(
    emu: DxlEmulator, make_body: Callable[..., DynamixelBody]
) -> None:
    # The case: the one cycle that reads a garbled block also holds the posture.
    clock = FakeClock()
    body = make_body(clock=clock)
    body.enable()
    run(body, np.array([0.5, 0.5, 0.3, 0.3]), 40, clock)
    for _ in range(30):  # the servos arrive (the reads feed their bus watchdog)
        body.read()
        time.sleep(0.01)
    b = emu.servo(2)
    emu.settle()
    before = b.goal_position
    emu.clear_log()
    emu.garble_fast_block(2)
    clock.t += 0.6  # no command for 0.6 s: this read holds the measured posture
    body.read()
    for _ in range(5):
        clock.t += 0.01
        body.read()
    emu.settle()
    assert b.goal_writes and all(abs(w.tick - before) <= 1 for w in b.goal_writes)
    assert body.diagnostics().stale and body.diagnostics().servos[1].bad_blocks == 1


def test_a_reading_implying_an_impossible_speed_is_read_again(
    emu: DxlEmulator, make_body: Callable[..., DynamixelBody]
) -> None:
    body = make_body()
    body.enable()
    truth = body.read().q.copy()
    emu.glitch_reading(2, HALF_TURN)  # pi rad in one cycle: far above 5 rad/s
    reading = body.read()
    assert reading.q[1] == pytest.approx(truth[1], abs=2 / TPR)
    d = body.diagnostics()
    assert d.servos[1].suspect_reads == 1 and d.suspect_reads == 1 and d.servos[1].read_ok
    assert d.servos[1].bad_blocks == 0  # the packet was intact


def test_several_silent_servos_come_back_within_a_second_without_a_jump() -> None:
    cfg = make_config("/dev/null", joints=chain_joints(10), retry_s=0.5, timeout_s=5.0)
    silent = (4, 5, 6, 7)
    with DxlEmulator.from_config(cfg, chain_waits=True) as e:
        body = DynamixelBody(cfg.with_port(e.port))
        try:
            body.enable()
            q = np.full(10, 0.2)
            for _ in range(40):  # 0.2 rad at 3 rad/s: every goal gets there
                body.read()
                body.send(q, np.zeros(10))
                time.sleep(0.005)
            e.disconnect(*silent)  # the servos after them wait for them in a Fast Sync Read
            for _ in range(20):
                body.read()
                body.send(np.full(10, 0.3), np.zeros(10))
                time.sleep(0.005)
            d = body.diagnostics()
            assert [s.online for s in d.servos] == [i not in silent for i in range(1, 11)]
            assert all(s.read_ok for s in d.servos[7:])  # read with a plain Sync Read
            e.settle()
            assert all(e.servo(i).goal_position == round(2048 + 0.3 * TPR) for i in (8, 9, 10))
            for i in silent:
                e.servo(i).goal_writes.clear()
            e.reconnect(*silent)
            start = time.monotonic()
            while not all(s.online for s in body.diagnostics().servos):
                assert time.monotonic() - start < 3.0, body.diagnostics()
                body.read()
                body.send(np.full(10, 0.3), np.zeros(10))
                time.sleep(0.005)
            back_s = time.monotonic() - start
            for _ in range(40):
                body.read()
                body.send(np.full(10, 0.3), np.zeros(10))
                time.sleep(0.005)
            e.settle()
        finally:
            body.close()
        assert back_s <= 1.0, f"{back_s:.2f} s"
        assert any("4 servos stopped answering together" in w for w in d.warnings)
        for i in silent:
            writes = e.servo(i).goal_writes
            # first goal: where the servo held (its last goal, 0.2 rad), then toward 0.3 rad
            assert abs(writes[0].tick - round(2048 + 0.2 * TPR)) <= 1
            assert max(goal_steps(writes)) <= 3.0 * 0.05 * TPR + 1
            assert writes[-1].tick == round(2048 + 0.3 * TPR)


def test_a_driver_stall_past_the_watchdog_is_reported_and_recovered(
    emu: DxlEmulator, make_body: Callable[..., DynamixelBody]
) -> None:
    body = make_body(timeout_s=5.0)
    body.enable()
    q = np.full(4, 0.2)
    for _ in range(20):
        body.read()
        body.send(q, np.zeros(4))
        time.sleep(0.005)
    time.sleep(0.35)  # the driver stalls: 350 ms > the servos' 100 ms watchdog
    with emu.lock:
        assert all(s.watchdog_error for s in emu.servos.values())  # they stopped
    body.read()
    d = body.diagnostics()
    for s in d.servos:  # reported, though already cleared
        assert s.watchdog_error and "watchdog" in s.message
    assert d.watchdog_firings == 4 and [s.watchdog_firings for s in d.servos] == [1] * 4
    first = d.warnings[0]
    assert "bus watchdog (100 ms) fired on a (id 1), b (id 2), c (id 3), d (id 4)" in first
    stall = re.search(r"after a (\d+) ms stall", first)
    assert stall is not None and 340 <= int(stall[1]) < 3000, first
    assert body.diagnostics().servos[0].watchdog_error  # still reported a moment later
    emu.settle()
    with emu.lock:
        assert not any(s.watchdog_error for s in emu.servos.values())
        assert all(s.torque_enabled for s in emu.servos.values())
    # goals are taken again: the servos move on from where they stopped
    q2 = np.full(4, 0.3)
    for _ in range(40):
        body.read()
        body.send(q2, np.zeros(4))
        time.sleep(0.005)
    emu.settle()
    assert emu.servo(1).goal_position == round(2048 + 0.3 * TPR)
    assert body.diagnostics().watchdog_firings == 4  # no more firings


def test_a_stall_in_the_middle_of_a_read_of_an_idle_body_is_reported_with_its_length(
    emu: DxlEmulator, make_body: Callable[..., DynamixelBody], monkeypatch: pytest.MonkeyPatch
) -> None:
    body = make_body(timeout_s=0.05)
    body.enable()
    for _ in range(20):
        body.read()
        time.sleep(0.005)
    assert body.diagnostics().stale  # idle: the hold writes the goals every cycle
    cycle_read = ServoChain.cycle_read

    def stalled(self: ServoChain, now: float) -> None:
        cycle_read(self, now)
        time.sleep(0.35)  # descheduled right after the reply came: 350 ms > the 100 ms watchdog

    monkeypatch.setattr(ServoChain, "cycle_read", stalled)
    body.read()  # the stall, then the rest of this read (the hold writes the goals)
    monkeypatch.undo()
    body.read()
    d = body.diagnostics()
    assert d.warnings, d
    first = d.warnings[0]
    assert "bus watchdog (100 ms) fired on a (id 1), b (id 2), c (id 3), d (id 4)" in first
    stall = re.search(r"after a (\d+) ms stall of this driver", first)
    assert stall is not None and 340 <= int(stall[1]) < 3000, first
    assert d.longest_stall_ms >= 340.0 and d.watchdog_firings == 4, d
    for s in d.servos:
        assert s.watchdog_error and re.search(r"fired after a \d+ ms stall", s.message), s
    emu.settle()
    with emu.lock:
        assert not any(s.watchdog_error for s in emu.servos.values())
        assert all(s.torque_enabled for s in emu.servos.values())


def test_a_fired_watchdog_stays_until_a_report_has_shown_it(
    emu: DxlEmulator, make_body: Callable[..., DynamixelBody], monkeypatch: pytest.MonkeyPatch
) -> None:
    # A look that shows nobody (the node asking which servos have torque) must not use up
    # the one report /diagnostics is owed, however long its period.
    monkeypatch.setattr(faults, "EVENT_REPORT_S", 0.0)  # kept only until reported once
    body = make_body(timeout_s=5.0)
    body.enable()
    for _ in range(10):
        body.read()
        body.send(np.full(4, 0.2), np.zeros(4))
        time.sleep(0.005)
    time.sleep(0.35)  # a stall past the 100 ms watchdog
    body.read()
    for _ in range(3):
        d = body.diagnostics(report=False)
        assert d.warnings and "bus watchdog (100 ms) fired" in d.warnings[0], d.warnings
        assert all(s.watchdog_error for s in d.servos)
    d = body.diagnostics()  # the report
    assert d.warnings and "bus watchdog (100 ms) fired" in d.warnings[0], d.warnings
    assert all(s.watchdog_error for s in d.servos)
    d = body.diagnostics()
    assert not d.warnings and not any(s.watchdog_error for s in d.servos), d
    assert d.watchdog_firings == 4  # the count stays


def test_the_factory_return_delay_time_is_set_at_connect(
    emu: DxlEmulator, make_body: Callable[..., DynamixelBody]
) -> None:
    assert [s.get("return_delay_time") for s in emu.servos.values()] == [250] * 4  # 500 us
    make_body()
    assert [s.get("return_delay_time") for s in emu.servos.values()] == [0] * 4


def test_a_kept_return_delay_time_that_would_time_out_is_refused() -> None:
    keep = "  return_delay_us: keep\n"
    cfg = make_config("/dev/null", joints=chain_joints(10), extra_bus=keep, latency_ms=1)
    with DxlEmulator.from_config(cfg) as e:
        with pytest.raises(BodyError) as info:
            DynamixelBody(cfg.with_port(e.port))
        msg = str(info.value)
        assert "Return Delay Time too long on j1 (id 1): 500 us" in msg and "j10 (id 10)" in msg
        assert "(500 us is the factory value)" in msg
        assert "set bus.return_delay_us: 0" in msg and "Return Delay Time (9)" in msg
        assert [s.get("return_delay_time") for s in e.servos.values()] == [250] * 10
    cfg4 = make_config("/dev/null", extra_bus=keep, latency_ms=1)
    with DxlEmulator.from_config(cfg4) as e:  # 4 servos: 2 ms of delays fit, with a warning
        body = DynamixelBody(cfg4.with_port(e.port))
        try:
            assert any("Return Delay Time of a (id 1): 500 us" in w
                       for w in body.diagnostics().warnings)
        finally:
            body.close()


def test_no_goal_steps_further_than_one_cycle_allows_over_a_fault_run(emu: DxlEmulator) -> None:
    cycle = 0.01
    cfg = make_config(emu.port, max_step_s=cycle, timeout_s=0.3, retry_s=0.05)
    clock = FakeClock()
    body = DynamixelBody(cfg, clock=clock)
    vmax = {j.id: j.max_velocity_rad_s for j in cfg.joints}

    def cycles(n: int, *, send: bool = True, sleep_s: float = 0.002) -> None:
        for _ in range(n):
            clock.t += cycle
            body.read()
            if send:  # a sweep beyond the limits: clamped, and faster than 3 rad/s
                body.send(np.full(4, 2.0 * math.sin(7.0 * clock.t)), np.zeros(4))
            time.sleep(sleep_s)

    try:
        body.enable()
        cycles(40)
        emu.garble_fast_block(2)
        cycles(5)
        emu.glitch_reading(3, HALF_TURN)
        cycles(5)
        emu.corrupt_replies(3, servo_id=4)
        cycles(10)
        emu.disconnect(1, 2)
        cycles(20)
        emu.reconnect(1, 2)
        cycles(40)
        cycles(40, send=False)  # commands stop: stale hold
        emu.garble_fast_block(3)
        cycles(5, send=False)
        cycles(20)
        time.sleep(0.3)  # a stall past the watchdog
        cycles(20)
        emu.inject_hardware_error(2, "overload")  # policy hold
        cycles(10)
        body.reboot("b")
        cycles(40)
        emu.unplug()
        cycles(5)
        time.sleep(0.2)
        emu.replug()
        cycles(60)
        emu.settle()
    finally:
        body.close()
    for sid, s in emu.servos.items():
        steps = goal_steps(s.goal_writes)
        limit = vmax[sid] * cycle * TPR + 1  # max_velocity x cycle, + 1 tick of rounding
        assert len(steps) > 100 and max(steps) <= limit, (sid, max(steps), limit)
    d = body.diagnostics()  # and every fault was met
    assert d.bad_blocks >= 2 and d.suspect_reads >= 1 and d.watchdog_firings >= 4

"""DynamixelBody through the real dynamixel_sdk against the pseudo-terminal bus emulator."""

from __future__ import annotations

import math
import signal
import subprocess
import sys
import textwrap
import time
from collections.abc import Callable
from itertools import pairwise
from pathlib import Path

import numpy as np
import pytest
from _dxl_helpers import (
    JOINTS,
    OFFSETS,
    ROOT,
    TPR,
    FakeClock,
    config_text,
    emu,
    expected_tick,
    goal,
    make_body,
    make_config,
    run,
    sync_write_ids,
)

from motion_graph.bodies.base import Body
from motion_graph.bodies.dynamixel import DynamixelBody, load_servo_config
from motion_graph.bodies.dynamixel import protocol as p
from motion_graph.errors import BodyError, ConfigError, NameNotFoundError
from motion_graph.testing.dxl_emulator import DxlEmulator

__all__ = ["emu", "make_body"]  # fixtures


def test_connect_configures_the_servos_torque_off(
    emu: DxlEmulator, make_body: Callable[..., DynamixelBody]
) -> None:
    body = make_body()
    assert isinstance(body, Body)
    assert body.joint_names == ("a", "b", "c", "d")
    assert not body.enabled
    for s in emu.servos.values():
        assert not s.torque_enabled
        assert s.get("operating_mode") == 3 and s.get("drive_mode") == 0
        assert s.get("bus_watchdog") == 5  # 100 ms / 20 ms: the watchdog register is written
    j = body.config.joint("b")
    lo, hi = j.tick_limits
    assert (emu.servo(2).get("min_position_limit"), emu.servo(2).get("max_position_limit")) == (
        lo,
        hi,
    )
    assert (lo, hi) == (math.ceil(1024 - 1.2 * TPR), math.floor(1024 + 1.2 * TPR))
    s1 = emu.servo(1)
    assert (s1.get("position_p_gain"), s1.get("position_i_gain"), s1.get("position_d_gain")) == (
        900,
        10,
        20,
    )
    assert emu.servo(4).get("profile_velocity") == round(0.5 / (0.229 * 2 * math.pi / 60))
    d = body.diagnostics()
    assert d.port_open and d.fast_sync_read and d.ok
    assert [s.firmware for s in d.servos] == [48] * 4
    assert np.allclose(body.read().q, 0.0, atol=1 / TPR)


def test_connect_reports_missing_and_wrong_servos(emu: DxlEmulator) -> None:
    emu.disconnect(3)
    with pytest.raises(BodyError, match=r"not answering.*c \(id 3\)"):
        DynamixelBody(make_config(emu.port), handle_signals=False)
    emu.reconnect(3)
    wrong = JOINTS.replace("id: 3, model: XL430-W250", "id: 3, model: XM430-W350")
    with pytest.raises(BodyError, match=r"configured XM430-W350.*1060 \(XL430-W250\)"):
        DynamixelBody(make_config(emu.port, joints=wrong), handle_signals=False)
    with pytest.raises(BodyError, match="cannot open"):
        DynamixelBody(make_config(emu.port + ".nothing"), handle_signals=False)


def test_fast_sync_read_only_when_every_firmware_has_it() -> None:
    cfg = make_config("/dev/null")
    for firmware, fast in ((48, True), ({1: 48, 2: 44, 3: 48, 4: 48}, False), ({4: 45}, False)):
        fw = firmware if isinstance(firmware, int) else {**{1: 48, 2: 48, 3: 48, 4: 48}, **firmware}
        with DxlEmulator.from_config(cfg, firmware=fw) as e:
            body = DynamixelBody(cfg.with_port(e.port), handle_signals=False)
            try:
                e.clear_log()
                body.read()
                kinds = {r.instruction for r in e.instructions()}
                assert body.diagnostics().fast_sync_read is fast
                assert (p.INST_FAST_SYNC_READ in kinds) is fast
                assert (p.INST_SYNC_READ in kinds) is not fast
            finally:
                body.close()


def test_old_firmware_gets_no_watchdog_and_a_warning() -> None:
    cfg = make_config("/dev/null")
    with DxlEmulator.from_config(cfg, firmware={1: 37, 2: 48, 3: 48, 4: 48}) as e:
        body = DynamixelBody(cfg.with_port(e.port), handle_signals=False)
        try:
            assert e.servo(1).get("bus_watchdog") == 0
            assert e.servo(2).get("bus_watchdog") == 5
            assert any("Bus Watchdog" in w and "a (v37)" in w for w in body.diagnostics().warnings)
        finally:
            body.close()


# ------------------------------------------------------------------ commands


def test_goals_reach_the_servos_in_ticks_as_configured(
    emu: DxlEmulator, make_body: Callable[..., DynamixelBody]
) -> None:
    clock = FakeClock()
    body = make_body(clock=clock)
    body.enable()
    q = np.array([0.5, -0.7, 0.3, 0.4])
    run(body, q, 40, clock)  # 0.4 s of commands at <= 3 rad/s: every goal gets there
    for sid, (offset, direction) in OFFSETS.items():
        assert goal(emu, sid) == expected_tick(offset, direction, q[sid - 1]), sid
    deadline = time.monotonic() + 5.0  # wait (real time) for the emulated motors to arrive,
    while time.monotonic() < deadline:  # reading meanwhile: the bus watchdog is 100 ms
        body.read()
        if all(s.present_position == s.goal_position for s in emu.servos.values()):
            break
        time.sleep(0.02)
    reading = body.read()
    for sid, (offset, direction) in OFFSETS.items():
        tick = expected_tick(offset, direction, q[sid - 1])
        assert reading.q[sid - 1] == pytest.approx(direction * (tick - offset) / TPR, abs=1e-12)
    assert reading.t_s == clock.t


def test_enable_starts_from_the_measured_posture(
    emu: DxlEmulator, make_body: Callable[..., DynamixelBody]
) -> None:
    body = make_body()
    hand = {1: 2300, 2: 700, 3: 2000, 4: 3400}  # moved by hand while limp
    for sid, tick in hand.items():
        emu.move(sid, tick)
    emu.clear_log()
    body.enable()
    for sid, tick in hand.items():
        s = emu.servo(sid)
        assert s.torque_enabled
        assert [w.tick for w in s.goal_writes] == [tick]  # the only goal: where it was
    reading = body.read()
    for sid, tick in hand.items():
        offset, direction = OFFSETS[sid]
        assert reading.q[sid - 1] == pytest.approx(direction * (tick - offset) / TPR)


def test_enable_refuses_a_joint_far_outside_its_limits(
    emu: DxlEmulator, make_body: Callable[..., DynamixelBody]
) -> None:
    body = make_body()
    emu.move(1, 2048 + 1.3 * TPR)  # a: max 1.0 rad
    with pytest.raises(BodyError, match=r"outside their limits: a at 1\.29\d rad"):
        body.enable()
    assert not any(s.torque_enabled for s in emu.servos.values())


def test_commands_beyond_a_limit_are_clamped(
    emu: DxlEmulator, make_body: Callable[..., DynamixelBody]
) -> None:
    clock = FakeClock()
    body = make_body(clock=clock)
    body.enable()
    run(body, np.array([5.0, -5.0, 5.0, -5.0]), 150, clock)
    emu.settle()
    # a and c at their max, b and d at their min; the tick nearest the limit on the inside
    a_max = math.floor(2048 + 1.0 * TPR)
    b_min = math.floor(1024 + 1.2 * TPR)  # direction -1: the minimum is the high tick
    c_max = math.floor(3 * TPR + 0.8 * TPR)
    d_min = math.floor(3000.5 + 1.5 * TPR)
    for sid, last in ((1, a_max), (2, b_min), (3, c_max), (4, d_min)):
        ticks = [w.tick for w in emu.servo(sid).goal_writes]
        assert ticks[-1] == last
        assert all(t <= last for t in ticks)


def test_goals_are_rate_limited_to_the_joint_speed(
    emu: DxlEmulator, make_body: Callable[..., DynamixelBody]
) -> None:
    clock = FakeClock()
    body = make_body(clock=clock)
    body.enable()
    emu.clear_log()
    target = np.array([1.0, 0.0, 0.0, 0.0])
    for _ in range(20):
        clock.t += 0.01
        body.send(target, np.zeros(4))
    emu.settle()
    ticks = [w.tick for w in emu.servo(1).goal_writes]
    assert len(ticks) == 20
    step = 2.0 * 0.01 * TPR  # max_velocity 2 rad/s for 10 ms
    for k, t in enumerate(ticks, start=1):
        assert t == round(2048 + k * step)  # exactly the speed limit, no more
    clock.t += 5.0  # a long pause is credited only max_step_dt_s (0.05 s)
    body.send(target, np.zeros(4))
    emu.settle()
    assert emu.servo(1).goal_writes[-1].tick == round(2048 + 20 * step + 2.0 * 0.05 * TPR)


def test_a_stale_command_stream_holds_the_measured_posture(
    emu: DxlEmulator, make_body: Callable[..., DynamixelBody]
) -> None:
    clock = FakeClock()
    body = make_body(clock=clock)
    body.enable()
    # joint d moves at 0.5 rad/s (profile velocity): its goal runs ahead of it
    run(body, np.array([0.0, 0.0, 0.0, -1.5]), 20, clock, dt=0.05)
    d = emu.servo(4)
    emu.settle()
    far_goal = expected_tick(3000.5, -1, -1.5)
    assert d.goal_position == far_goal and d.present_position != far_goal
    emu.clear_log()
    clock.t += 0.6  # no send for 0.6 s > command_timeout_s
    reading = body.read()
    assert body.diagnostics().stale and body.diagnostics().stale_holds == 1
    held = body.config.joint("d").goal_tick(reading.q[3])
    # The goal walks back to where d was measured, one speed-limited step per cycle (3 rad/s
    # for the 0.05 s credited after the pause, then for each 10 ms cycle), and stays there.
    for _ in range(60):
        clock.t += 0.01
        body.read()
    assert goal(emu, 4) == held  # now aiming at where it was measured
    ticks = [far_goal, *(w.tick for w in d.goal_writes)]
    assert ticks[-1] == held and len(ticks) > 2
    assert abs(ticks[1] - ticks[0]) <= 3.0 * 0.05 * TPR + 1
    assert max(abs(b - a) for a, b in pairwise(ticks[1:])) <= 3.0 * 0.01 * TPR + 1
    for _ in range(10):
        time.sleep(0.01)
        body.read()  # the fake clock stands still: still stale, no new hold
    assert body.diagnostics().stale_holds == 1
    deadline = time.monotonic() + 5.0  # d comes to rest at the hold (0.5 rad/s)
    while abs(d.present_position - held) > 1 and time.monotonic() < deadline:
        body.read()
        time.sleep(0.02)
    assert abs(d.present_position - held) <= 1
    clock.t += 0.01
    body.send(np.array([0.0, 0.0, 0.0, -1.5]), np.zeros(4))
    assert not body.diagnostics().stale
    step = 3.0 * 0.01 * TPR
    assert abs(goal(emu, 4) - held) <= math.ceil(step)


def test_nan_commands_are_refused(
    emu: DxlEmulator, make_body: Callable[..., DynamixelBody]
) -> None:
    body = make_body()
    body.enable()
    emu.clear_log()
    with pytest.raises(BodyError, match="NaN"):
        body.send(np.array([0.1, math.nan, 0.0, 0.0]), np.zeros(4))
    with pytest.raises(BodyError, match="shape"):
        body.send(np.zeros(3), np.zeros(3))
    assert sync_write_ids(emu) == []


def test_disable_and_close_turn_torque_off(
    emu: DxlEmulator, make_body: Callable[..., DynamixelBody]
) -> None:
    body = make_body()
    body.enable()
    assert all(s.torque_enabled for s in emu.servos.values())
    body.disable()
    assert not any(s.torque_enabled for s in emu.servos.values())
    emu.clear_log()
    body.send(np.full(4, 0.3), np.zeros(4))  # disabled: nothing is written
    assert sync_write_ids(emu) == []
    body.enable()
    assert all(s.torque_enabled for s in emu.servos.values())
    body.close()
    assert not any(s.torque_enabled for s in emu.servos.values())
    body.close()  # idempotent
    with pytest.raises(BodyError, match="closed"):
        body.send(np.zeros(4), np.zeros(4))


# ------------------------------------------------------------------ faults


def test_overload_is_reported_and_held_until_reboot(
    emu: DxlEmulator, make_body: Callable[..., DynamixelBody]
) -> None:
    # timeout_s: a loaded machine may take > 0.5 s to the last send; no stale hold then
    body = make_body(policy="hold", timeout_s=5.0)
    body.enable()
    emu.inject_hardware_error(2, "overload")
    body.read()
    d = body.diagnostics()
    b = d.servos[1]
    assert b.hardware_errors == ("overload",) and "overload" in b.message
    assert d.hold_reason is not None and "b (id 2): overload" in d.hold_reason
    assert not d.ok
    assert not emu.servo(2).torque_enabled  # the servo's own Shutdown reaction
    goals = [goal(emu, sid) for sid in emu.servos]
    body.send(np.full(4, 0.4), np.zeros(4))
    assert [goal(emu, sid) for sid in emu.servos] == goals  # held: ignored
    assert body.diagnostics().commands_ignored == 1
    body.reboot("b")
    assert emu.servo(2).reboots == 1 and emu.servo(2).torque_enabled
    assert goal(emu, 2) == emu.servo(2).present_position  # back on, where it is
    d = body.diagnostics()
    assert d.hold_reason is None and d.servos[1].hardware_error == 0
    time.sleep(0.02)
    body.read()
    body.send(np.full(4, 0.4), np.zeros(4))
    assert goal(emu, 1) == goals[0] + round(2.0 * 0.05 * TPR)  # at most max_step_dt_s


def test_overload_with_torque_off_policy_disables_the_body(
    emu: DxlEmulator, make_body: Callable[..., DynamixelBody]
) -> None:
    body = make_body(policy="torque_off")
    body.enable()
    emu.inject_hardware_error(3, "overheating")
    body.read()
    assert not body.enabled
    assert not any(s.torque_enabled for s in emu.servos.values())
    with pytest.raises(BodyError, match=r"c \(id 3\): overheating; reboot"):
        body.enable()
    body.reboot(3)
    body.enable()
    assert all(s.torque_enabled for s in emu.servos.values())


def test_overload_with_report_policy_keeps_the_others_going(
    emu: DxlEmulator, make_body: Callable[..., DynamixelBody]
) -> None:
    clock = FakeClock()
    body = make_body(policy="report", clock=clock)
    body.enable()
    emu.inject_hardware_error(1, "overload")
    run(body, np.array([0.0, 0.3, 0.0, 0.0]), 30, clock)
    d = body.diagnostics()
    assert d.enabled and d.hold_reason is None
    assert d.servos[0].hardware_errors == ("overload",)
    assert goal(emu, 2) == expected_tick(1024, -1, 0.3)


def test_a_silent_servo_is_reported_and_the_others_keep_working(
    emu: DxlEmulator, make_body: Callable[..., DynamixelBody]
) -> None:
    body = make_body()
    body.enable()
    emu.disconnect(3)
    body.read()
    assert not body.diagnostics().servos[2].read_ok
    emu.clear_log()
    q = np.array([0.2, 0.2, 0.2, 0.2])
    body.send(q, np.zeros(4))
    assert sync_write_ids(emu) == [{1, 2, 4}]  # no goal after a failed read
    for _ in range(60):
        body.read()
        body.send(q, np.zeros(4))
        time.sleep(0.002)
    c = body.diagnostics().servos[2]
    assert not c.online and c.timeouts >= 1 and "not answering" in c.message
    assert goal(emu, 1) == expected_tick(2048, 1, 0.2)
    assert goal(emu, 4) == expected_tick(3000.5, -1, 0.2)
    assert all(3 not in ids for ids in sync_write_ids(emu))
    emu.reconnect(3)
    deadline = time.monotonic() + 3.0
    while not body.diagnostics().servos[2].online and time.monotonic() < deadline:
        body.read()
        body.send(q, np.zeros(4))
        time.sleep(0.005)
    c = body.diagnostics().servos[2]
    assert c.online and c.reconnects == 1
    for _ in range(60):
        body.read()
        body.send(q, np.zeros(4))
        time.sleep(0.002)
    assert emu.servo(3).torque_enabled
    assert goal(emu, 3) == expected_tick(3 * TPR, 1, 0.2)


def test_no_goal_is_written_after_a_failed_read(
    emu: DxlEmulator, make_body: Callable[..., DynamixelBody]
) -> None:
    body = make_body()
    body.enable()
    before = goal(emu, 2)
    emu.corrupt_replies(2, servo_id=2)  # the Fast Sync Read, then the Sync Read redo
    body.read()
    d = body.diagnostics()
    assert not d.servos[1].read_ok and d.servos[1].crc_errors == 1
    assert d.fast_read_failures == 1 and d.servos[0].read_ok
    emu.clear_log()
    body.send(np.full(4, 0.3), np.zeros(4))
    assert sync_write_ids(emu) == [{1, 3, 4}]
    assert goal(emu, 2) == before
    # every reply corrupted: nothing is written at all
    body.read()
    emu.corrupt_replies(1000)
    body.read()
    emu.clear_log()
    body.send(np.full(4, 0.3), np.zeros(4))
    assert sync_write_ids(emu) == []
    emu.clear_corruption()
    deadline = time.monotonic() + 3.0
    while not body.diagnostics().ok and time.monotonic() < deadline:
        body.read()
        time.sleep(0.01)
    assert body.diagnostics().ok


def test_unplugging_the_port_and_plugging_it_back_recovers(
    emu: DxlEmulator, make_body: Callable[..., DynamixelBody]
) -> None:
    body = make_body()
    body.enable()
    run(body, np.full(4, 0.1), 5)
    emu.unplug()
    body.read()
    body.send(np.full(4, 0.2), np.zeros(4))  # no exception, nothing written
    d = body.diagnostics()
    assert not d.port_open and d.port_losses == 1 and not any(s.online for s in d.servos)
    time.sleep(0.2)  # longer than the 100 ms watchdog: the servos stop by themselves
    assert all(s.watchdog_error for s in emu.servos.values())
    for _ in range(5):
        body.read()  # reopening fails while the port is gone
        time.sleep(0.01)
    emu.replug()
    deadline = time.monotonic() + 3.0
    while not body.diagnostics().ok and time.monotonic() < deadline:
        body.read()
        time.sleep(0.01)
    d = body.diagnostics()
    assert d.ok and d.port_open and d.reconnects == 1 and d.enabled
    for s in emu.servos.values():
        assert s.torque_enabled and not s.watchdog_error and s.get("bus_watchdog") == 5
    q = np.full(4, 0.2)
    for _ in range(40):
        body.read()
        body.send(q, np.zeros(4))
        time.sleep(0.002)
    assert goal(emu, 1) == expected_tick(2048, 1, 0.2)


def test_a_fired_bus_watchdog_is_cleared_without_a_jump(
    emu: DxlEmulator, make_body: Callable[..., DynamixelBody]
) -> None:
    body = make_body(timeout_s=5.0)
    body.enable()
    with emu.paused():  # freeze the bus so nothing is answered, as if this process hung
        for s in emu.servos.values():
            s.last_addressed_s -= 1.0
    for _ in range(3):  # the emulator notices at its next step
        time.sleep(0.01)
    assert all(s.watchdog_error for s in emu.servos.values())
    for _ in range(10):
        body.read()
        time.sleep(0.025)
    emu.settle()
    for s in emu.servos.values():
        assert not s.watchdog_error and s.torque_enabled
        assert s.goal_position == s.present_position
    assert "watchdog" in body.diagnostics().servos[0].message


def test_diagnostics_report_temperature_voltage_and_effort(
    emu: DxlEmulator, make_body: Callable[..., DynamixelBody]
) -> None:
    body = make_body()
    body.enable()
    emu.set_load(2, 0.5)
    for _ in range(8):
        body.read()
        time.sleep(0.025)
    d = body.diagnostics()
    b, c, dd = d.servos[1], d.servos[2], d.servos[3]
    assert b.input_voltage_v == pytest.approx(12.0) and dd.input_voltage_v == pytest.approx(5.0)
    assert b.temperature_c is not None and b.temperature_c >= 25.0
    assert b.effort_unit == "mA" and c.effort_unit == "%"
    assert b.effort == pytest.approx(round(0.5 * 1193) * 2.69)  # 0.5 x Current Limit
    assert b.torque_enabled is True
    t = d.timing
    assert t.read.count >= 8 and t.read.mean_ms > 0 and t.write.count == 0


def test_reboot_of_an_unknown_joint_lists_the_joints(
    make_body: Callable[..., DynamixelBody],
) -> None:
    body = make_body()
    with pytest.raises(NameNotFoundError, match="'a'"):
        body.reboot("elbow")


# ------------------------------------------------------------------ process exit


def _driver_script(config_path: Path, tail: str, handle_signals: bool) -> str:
    return textwrap.dedent(
        f"""
        import sys, time
        import numpy as np
        from motion_graph.bodies.dynamixel import DynamixelBody, load_servo_config
        body = DynamixelBody(load_servo_config({str(config_path)!r}),
                             handle_signals={handle_signals!r})
        body.enable()
        print("enabled", flush=True)
        """
    ) + textwrap.dedent(tail)


def _run_driver(
    emu: DxlEmulator, tmp_path: Path, tail: str, handle_signals: bool = False
) -> subprocess.Popen[str]:
    cfg = tmp_path / "servos.yaml"
    cfg.write_text(config_text(emu.port))
    proc = subprocess.Popen(
        [sys.executable, "-c", _driver_script(cfg, tail, handle_signals)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert proc.stdout is not None
    line = proc.stdout.readline().strip()
    if line != "enabled":
        proc.kill()
        raise AssertionError(f"driver process failed: {line!r} {proc.communicate()[1]}")
    return proc


def test_sigterm_leaves_torque_off(emu: DxlEmulator, tmp_path: Path) -> None:
    proc = _run_driver(
        emu,
        tmp_path,
        """
        while True:
            body.read()
            body.send(np.full(4, 0.2), np.zeros(4))
            time.sleep(0.005)
        """,
        handle_signals=True,
    )
    try:
        time.sleep(0.2)
        assert all(s.torque_enabled for s in emu.servos.values())
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=10) == -signal.SIGTERM
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert not any(s.torque_enabled for s in emu.servos.values())


def test_the_body_leaves_signals_to_the_program_by_default(
    make_body: Callable[..., DynamixelBody],
) -> None:
    config = make_body().config
    before = {sig: signal.signal(sig, signal.SIG_DFL) for sig in (signal.SIGTERM, signal.SIGHUP)}
    try:
        DynamixelBody(config, connect=False).close()
        assert all(signal.getsignal(sig) is signal.SIG_DFL for sig in before)
    finally:
        for sig, handler in before.items():
            signal.signal(sig, handler)


def test_exiting_without_close_leaves_torque_off(emu: DxlEmulator, tmp_path: Path) -> None:
    proc = _run_driver(emu, tmp_path, "body.read()\nraise SystemExit(3)\n")
    try:
        assert proc.wait(timeout=10) == 3
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert not any(s.torque_enabled for s in emu.servos.values())


# ------------------------------------------------------------------ config files


def _error(tmp_path: Path, text: str) -> ConfigError:
    f = tmp_path / "servos.yaml"
    f.write_text(text)
    with pytest.raises(ConfigError) as info:
        load_servo_config(f)
    assert info.value.file == str(f)
    return info.value


def test_the_shipped_config_loads() -> None:
    cfg = load_servo_config(ROOT / "config" / "servos" / "servo_humanoid.yaml")
    assert cfg.ids == tuple(range(1, 9))
    assert cfg.joint("head_pan").model == "XL430-W250"
    assert {j.model for j in cfg.joints if j.name.startswith(("r_", "l_"))} == {"XM430-W350"}
    assert cfg.bus.baud_rate == 1_000_000 and cfg.bus.fast_sync_read is None


def test_config_errors_carry_file_and_line(tmp_path: Path) -> None:
    good = config_text("/dev/ttyUSB0")
    lines = good.splitlines()

    def line_of(fragment: str) -> int:
        return next(i for i, t in enumerate(lines, start=1) if fragment in t)

    e = _error(tmp_path, good.replace("model: XL430-W250", "model: XL430"))
    assert e.line == line_of("id: 3,")
    assert "unknown servo model 'XL430'" in e.message and "XH430-W350, XL330-M288" in e.message
    e = _error(
        tmp_path,
        good.replace("direction: -1,\n      min_rad: -1.2", "direction: 2,\n      min_rad: -1.2"),
    )
    assert e.line == line_of("id: 2,") and "must be 1 or -1" in e.message
    e = _error(
        tmp_path,
        good.replace(
            "max_rad: 1.0, max_velocity_rad_s: 2.0,\n      position",
            "max_rad: 4.0, max_velocity_rad_s: 2.0,\n      position",
        ),
    )
    assert "4 rad maps to servo position" in e.message and "outside 0...4095" in e.message
    e = _error(tmp_path, good.replace("id: 2,", "id: 1,"))
    assert e.line == line_of("  b: {") and "id 1 is already used by joint 'a'" in e.message
    e = _error(tmp_path, good.replace("watchdog_ms: 100", "watchdog_ms: 30"))
    assert e.line == line_of("watchdog_ms") and "multiple of 20" in e.message
    e = _error(tmp_path, good.replace("on_hardware_error: hold", "on_hardware_error: panic"))
    assert e.line == line_of("on_hardware_error") and "valid: report, hold, torque_off" in e.message
    e = _error(tmp_path, good.replace("baud_rate: 1000000", "baud_rate: 1234"))
    assert e.line == line_of("baud_rate") and "4000000" in e.message
    e = _error(
        tmp_path, good.replace("  baud_rate: 1000000\n", "  baud_rate: 1000000\n  parity: odd\n")
    )
    assert e.line == line_of("baud_rate") + 1 and "unknown key 'parity'" in e.message
    e = _error(tmp_path, good.replace("zero_offset_ticks: 1024, ", ""))
    assert e.line == line_of("  b: {") and "zero_offset_ticks, zero_offset_rad" in e.message
    e = _error(tmp_path, good.replace("min_rad: -0.5", "min_rad: 0.9"))
    assert "must be greater than min_rad" in e.message
    e = _error(
        tmp_path,
        good.replace(
            "model: XL430-W250, zero",
            "model: XL430-W250, operating_mode: current_based_position, zero",
        ),
    )
    assert "XL430-W250 has no 'current_based_position' mode; valid for it: position" in e.message
    e = _error(tmp_path, good.replace("version: 1", "version: 2"))
    assert e.line == 1 and "valid: 1" in e.message
    e = _error(tmp_path, "version: 1\nbus: [1, 2\n")
    assert e.line >= 2 and "invalid YAML" in e.message
    e = _error(tmp_path, good.replace("joints:\n", "joints:\n  a: {id: 9}\n", 1))
    assert "duplicate key 'a'" in e.message
    with pytest.raises(ConfigError, match=r"nothing\.yaml:0: cannot read"):
        load_servo_config(tmp_path / "nothing.yaml")

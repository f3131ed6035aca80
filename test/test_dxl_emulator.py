"""The Protocol 2.0 framing and the bus emulator, checked against the e-Manual and the real SDK."""

from __future__ import annotations

import os
import select
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import dynamixel_sdk as sdk
import dynamixel_sdk.port_handler as sdk_port_handler
import pytest

from motion_graph.bodies.dynamixel import protocol as p
from motion_graph.bodies.dynamixel.bus import WaitingPortHandler
from motion_graph.bodies.dynamixel.control_table import (
    HARDWARE_ERROR_BITS,
    MODELS,
    hardware_error_names,
    model_by_number,
    model_info,
)
from motion_graph.errors import NameNotFoundError
from motion_graph.testing.dxl_emulator import (
    ERR_ACCESS,
    ERR_CRC,
    ERR_DATA_LIMIT,
    ERR_DATA_RANGE,
    DxlEmulator,
    EmulatedServo,
    servos_for_ids,
)

ROOT = Path(__file__).resolve().parents[1]
# The SDK's default; generous on a shared machine (a reply that does not come costs ~34 ms).
LATENCY_MS = 16


@pytest.fixture(autouse=True)
def _latency() -> Iterator[None]:
    old = sdk_port_handler.LATENCY_TIMER
    sdk_port_handler.LATENCY_TIMER = LATENCY_MS
    yield
    sdk_port_handler.LATENCY_TIMER = old


@pytest.fixture
def emu() -> Iterator[DxlEmulator]:
    servos = [
        EmulatedServo(1, "XM430-W350", position_ticks=1000),
        EmulatedServo(2, "XL430-W250", position_ticks=2000),
        EmulatedServo(3, "XL330-M288", position_ticks=3000),
    ]
    with DxlEmulator(servos) as e:
        yield e


def _open(port: str, baud: int = 1_000_000) -> tuple[sdk.PortHandler, sdk.PacketHandler]:
    # The SDK's own PortHandler spins while it waits and, in the emulator's process, keeps
    # the emulator thread from the GIL; the driver's subclass waits in select() instead.
    handler = WaitingPortHandler(port)
    assert handler.openPort()
    assert handler.setBaudRate(baud)
    return handler, sdk.PacketHandler(2.0)


def _raw_exchange(port: str, packet: bytes, wait_s: float = 0.2) -> bytes:
    fd = os.open(port, os.O_RDWR | os.O_NOCTTY)
    try:
        import tty

        tty.setraw(fd)
        os.write(fd, packet)
        out = b""
        deadline = time.monotonic() + wait_s
        while time.monotonic() < deadline:
            ready, _, _ = select.select([fd], [], [], 0.01)
            if ready:
                out += os.read(fd, 4096)
            elif out:
                break
        return out
    finally:
        os.close(fd)


# ------------------------------------------------------------------ framing


def test_packets_match_the_emanual_examples() -> None:
    # Ping ID 1, Read 4 bytes at 132 of ID 1, Sync Read, Sync Write: e-Manual Protocol 2.0.
    assert p.instruction_packet(1, p.INST_PING).hex(" ") == "ff ff fd 00 01 03 00 01 19 4e"
    read = p.instruction_packet(1, p.INST_READ, [0x84, 0x00, 0x04, 0x00])
    assert read.hex(" ") == "ff ff fd 00 01 07 00 02 84 00 04 00 1d 15"
    status = p.status_packet(1, 0, [0xA6, 0, 0, 0])
    assert status.hex(" ") == "ff ff fd 00 01 08 00 55 00 a6 00 00 00 8c c0"
    sync_read = p.instruction_packet(0xFE, p.INST_SYNC_READ, [0x84, 0, 4, 0, 1, 2])
    assert sync_read[-2:] == bytes((0xCE, 0xFA))
    sync_write = p.instruction_packet(
        0xFE, p.INST_SYNC_WRITE, [0x74, 0, 4, 0, 1, 0x96, 0, 0, 0, 2, 0xAA, 0, 0, 0]
    )
    assert sync_write[-2:] == bytes((0x82, 0x87))
    # Fast Sync Read reply of IDs 3, 7, 4 (example of the e-Manual, every block CRC).
    reply = p.fast_sync_read_reply(
        [
            (0, 3, bytes((0xA6, 0, 0, 0))),
            (0, 7, bytes((0x1F, 8, 0, 0))),
            (0, 4, bytes((0xFF, 3, 0, 0))),
        ],
        3,
    )
    assert reply.hex(" ") == (
        "ff ff fd 00 fe 19 00 55 00 03 a6 00 00 00 84 08 00 07 1f 08 00 00 16 ca "
        "00 04 ff 03 00 00 d1 9e"
    )


def test_crc_agrees_with_the_sdk() -> None:
    ph = sdk.PacketHandler(2.0)
    data = list(range(256)) * 3
    assert p.crc16(data) == ph.updateCRC(0, data, len(data))
    # continuing a running CRC equals one pass
    assert p.crc16(data[100:], p.crc16(data[:100])) == p.crc16(data)


def test_byte_stuffing_round_trip() -> None:
    body = bytes((0x03, 0xFF, 0xFF, 0xFD, 0x01, 0xFF, 0xFF, 0xFD, 0xFD))
    stuffed = p.stuff(body)
    assert stuffed == bytes((0x03, 0xFF, 0xFF, 0xFD, 0xFD, 0x01, 0xFF, 0xFF, 0xFD, 0xFD, 0xFD))
    assert p.unstuff(stuffed) == body


def test_wire_time_arithmetic() -> None:
    # 20 servos, Fast Sync Read of 8 bytes: write 14 + 20*5, request 14 + 20, reply 8 + 20*12
    n_bytes = (14 + 100) + (14 + 20) + (8 + 240)
    assert p.wire_time_ms(20, 1_000_000) == pytest.approx(n_bytes * 10 / 1000)
    assert p.wire_time_ms(20, 4_000_000) == pytest.approx(n_bytes * 10 / 4000)
    plain = (14 + 100) + (14 + 20) + 20 * (11 + 8)
    assert p.wire_time_ms(20, 1_000_000, fast_sync_read=False) == pytest.approx(plain / 100)
    with pytest.raises(ValueError):
        p.wire_time_ms(0, 1_000_000)


def test_control_table_facts() -> None:
    assert {m.model_number for m in MODELS.values()} == {1200, 1060, 1020, 1000}
    xm = model_info("XM430-W350")
    for name, addr, size in [
        ("torque_enable", 64, 1),
        ("led", 65, 1),
        ("hardware_error_status", 70, 1),
        ("position_d_gain", 80, 2),
        ("position_i_gain", 82, 2),
        ("position_p_gain", 84, 2),
        ("bus_watchdog", 98, 1),
        ("profile_acceleration", 108, 4),
        ("profile_velocity", 112, 4),
        ("goal_position", 116, 4),
        ("moving", 122, 1),
        ("present_current", 126, 2),
        ("present_velocity", 128, 4),
        ("present_position", 132, 4),
        ("present_input_voltage", 144, 2),
        ("present_temperature", 146, 1),
        ("operating_mode", 11, 1),
        ("max_position_limit", 48, 4),
        ("min_position_limit", 52, 4),
    ]:
        r = xm.register(name)
        assert (r.address, r.size) == (addr, size), name
    assert model_info("XL430-W250").effort_register == "present_load"
    assert not model_info("XL430-W250").supports_fast_sync_read(44)
    assert model_info("XL430-W250").supports_fast_sync_read(45)
    assert not model_info("XL330-M288").supports_fast_sync_read(45)
    assert model_info("XL330-M288").supports_bus_watchdog(0)
    assert not model_info("XH430-W350").supports_bus_watchdog(37)
    assert model_by_number(1020) is xm and model_by_number(1) is None
    assert hardware_error_names(0x24) == ("overheating", "overload")
    with pytest.raises(NameNotFoundError, match="XM430-W350"):
        model_info("XM430")


# ------------------------------------------------------------------ emulator through the SDK


def test_ping_read_write_through_the_sdk(emu: DxlEmulator) -> None:
    port, ph = _open(emu.port)
    try:
        assert ph.ping(port, 1)[:2] == (1020, 0)
        assert ph.ping(port, 2)[:2] == (1060, 0)
        assert ph.ping(port, 3)[:2] == (1200, 0)
        assert ph.ping(port, 9)[1] == sdk.COMM_RX_TIMEOUT
        assert ph.read4ByteTxRx(port, 2, 132) == (2000, 0, 0)
        assert ph.read1ByteTxRx(port, 1, 6)[0] == 48  # firmware
        assert ph.write4ByteTxRx(port, 1, 116, 1500) == (0, 0)
        assert emu.servo(1).goal_position == 1500
        # EEPROM is locked while torque is on; read-only items refuse writes
        assert ph.write1ByteTxRx(port, 1, 64, 1) == (0, 0)
        assert ph.write1ByteTxRx(port, 1, 11, 4) == (0, ERR_ACCESS)
        assert ph.write4ByteTxRx(port, 1, 132, 5) == (0, ERR_ACCESS)
        # Goal Position outside the position limits
        assert ph.write4ByteTxRx(port, 1, 116, 5000) == (0, ERR_DATA_LIMIT)
    finally:
        port.closePort()


def test_byte_stuffing_both_ways(emu: DxlEmulator) -> None:
    """Data containing FF FF FD goes out stuffed (SDK) and comes back stuffed (emulator)."""
    port, ph = _open(emu.port)
    try:
        pattern = [0xFF, 0xFF, 0xFD, 0x42]
        assert ph.writeTxRx(port, 1, 224, 4, pattern) == (0, 0)  # Indirect Data 1..4
        assert bytes(emu.servo(1).table[224:228]) == bytes(pattern)
        data, comm, err = ph.readTxRx(port, 1, 224, 4)
        assert (comm, err, list(data)) == (0, 0, pattern)
    finally:
        port.closePort()


def test_sync_write_sync_read_fast_sync_read(emu: DxlEmulator) -> None:
    port, ph = _open(emu.port)
    try:
        write = sdk.GroupSyncWrite(port, ph, 116, 4)
        for sid, tick in ((1, 100), (2, 200), (3, 300)):
            write.addParam(sid, list(tick.to_bytes(4, "little")))
        assert write.txPacket() == 0
        time.sleep(0.02)
        assert [emu.servo(i).goal_position for i in (1, 2, 3)] == [100, 200, 300]
        assert [w.via for w in emu.servo(3).goal_writes] == ["sync_write"]
        read = sdk.GroupSyncRead(port, ph, 132, 4)
        for sid in (1, 2, 3):
            read.addParam(sid)
        assert read.txRxPacket() == 0
        assert [read.getData(i, 132, 4) for i in (1, 2, 3)] == [1000, 2000, 3000]
        assert read.fastSyncRead() == 0
        assert [read.getData(i, 132, 4) for i in (1, 2, 3)] == [1000, 2000, 3000]
        kinds = [r.instruction for r in emu.instructions()]
        assert kinds == [p.INST_SYNC_WRITE, p.INST_SYNC_READ, p.INST_FAST_SYNC_READ]
    finally:
        port.closePort()


def test_fast_sync_read_reply_bytes_on_the_wire() -> None:
    servos = [
        EmulatedServo(3, "XM430-W350", position_ticks=166),
        EmulatedServo(7, "XM430-W350", position_ticks=2079),
        EmulatedServo(4, "XM430-W350", position_ticks=1023),
    ]
    with DxlEmulator(servos) as e:
        request = p.instruction_packet(0xFE, p.INST_FAST_SYNC_READ, [0x84, 0, 4, 0, 3, 7, 4])
        assert request[-2:] == bytes((0x20, 0xF2))  # the e-Manual's instruction packet
        reply = _raw_exchange(e.port, request)
    assert reply.hex(" ") == (
        "ff ff fd 00 fe 19 00 55 00 03 a6 00 00 00 84 08 00 07 1f 08 00 00 16 ca "
        "00 04 ff 03 00 00 d1 9e"
    )


def test_bad_crc_gets_a_crc_error_status(emu: DxlEmulator) -> None:
    packet = bytearray(p.instruction_packet(1, p.INST_PING))
    packet[-1] ^= 0xFF
    reply = _raw_exchange(emu.port, bytes(packet))
    assert reply == p.status_packet(1, ERR_CRC)
    assert emu.crc_errors_received == 1


def test_hardware_error_sets_alert_and_cuts_torque(emu: DxlEmulator) -> None:
    port, ph = _open(emu.port)
    try:
        assert ph.write1ByteTxRx(port, 1, 64, 1) == (0, 0)
        emu.inject_hardware_error(1, "overload")
        data, comm, err = ph.read1ByteTxRx(port, 1, 70)
        assert (data, comm, err) == (HARDWARE_ERROR_BITS["overload"], 0, 0x80)
        assert ph.read1ByteTxRx(port, 1, 64)[0] == 0  # Shutdown (63) = 52 includes overload
        assert ph.write1ByteTxRx(port, 1, 64, 1)[1] == 0x80 | 0x01  # Result Fail until reboot
        assert ph.reboot(port, 1) == (0, 0x80)
        time.sleep(emu.reboot_time_s + 0.03)
        assert ph.read1ByteTxRx(port, 1, 70) == (0, 0, 0)
        assert emu.servo(1).reboots == 1
    finally:
        port.closePort()


def test_bus_watchdog_stops_the_servo_and_locks_goals(emu: DxlEmulator) -> None:
    port, ph = _open(emu.port)
    try:
        assert ph.write1ByteTxRx(port, 1, 98, 1) == (0, 0)  # 20 ms
        assert ph.write1ByteTxRx(port, 1, 64, 1) == (0, 0)
        assert ph.write4ByteTxRx(port, 1, 116, 3000) == (0, 0)
        time.sleep(0.1)  # no instruction for 100 ms > 20 ms
        assert emu.servo(1).watchdog_error
        assert emu.servo(1).watchdog_trips == 1
        assert ph.read1ByteTxRx(port, 1, 98)[0] == 0xFF
        assert ph.write4ByteTxRx(port, 1, 116, 2000) == (0, ERR_DATA_RANGE)
        stopped = emu.servo(1).present_position
        assert 1000 < stopped < 3000 or stopped == 3000
        assert emu.servo(1).goal_position == stopped  # it stopped where it was
        assert ph.write1ByteTxRx(port, 1, 98, 0) == (0, 0)  # clears the error
        assert ph.write4ByteTxRx(port, 1, 116, 2000) == (0, 0)
        assert emu.servo(1).torque_enabled  # the watchdog stops, it does not cut torque
    finally:
        port.closePort()


def test_disconnected_servo_is_silent_and_the_others_answer(emu: DxlEmulator) -> None:
    port, ph = _open(emu.port)
    try:
        emu.disconnect(2)
        assert ph.ping(port, 2)[1] == sdk.COMM_RX_TIMEOUT
        assert ph.ping(port, 3)[1] == 0
        emu.reconnect(2)
        assert ph.ping(port, 2)[1] == 0
    finally:
        port.closePort()


def test_corrupted_replies_fail_the_crc_check(emu: DxlEmulator) -> None:
    port, ph = _open(emu.port)
    try:
        emu.corrupt_replies(1, servo_id=1)
        assert ph.read4ByteTxRx(port, 1, 132)[1] == sdk.COMM_RX_CORRUPT
        assert ph.read4ByteTxRx(port, 1, 132)[:2] == (1000, 0)
        read = sdk.GroupSyncRead(port, ph, 132, 4)
        for sid in (1, 2, 3):
            read.addParam(sid)
        emu.corrupt_replies(1, servo_id=2)
        assert read.fastSyncRead() == sdk.COMM_RX_CORRUPT
        assert read.fastSyncRead() == 0
    finally:
        port.closePort()


def _fast_read(port: sdk.PortHandler, ph: sdk.PacketHandler, ids: list[int]) -> tuple[int, bytes]:
    """A Fast Sync Read of Present Position through the SDK: (result, the raw data)."""
    assert ph.syncReadTx(port, 132, 4, ids, len(ids), True) == 0
    data, comm, _ = ph.fastSyncReadRx(port, 0xFE, 8 * len(ids))
    return comm, bytes(data)


def test_a_garbled_block_keeps_the_packets_final_crc_valid(emu: DxlEmulator) -> None:
    port, ph = _open(emu.port)
    try:
        emu.garble_fast_block(2)  # the middle one of 1, 2, 3
        comm, data = _fast_read(port, ph, [1, 2, 3])
        assert comm == sdk.COMM_SUCCESS  # the SDK checks the last CRC only: it passes
        # data: ERR ID pos(4) CRC(2) per servo; servo 2 reads 2000 ^ 0x800 (half a turn)
        assert int.from_bytes(data[8 + 2 : 8 + 6], "little") == 2000 ^ 0x800
        packet = bytes.fromhex("ff ff fd 00 fe 19 00 55") + data
        own_crc = int.from_bytes(packet[8 + 14 : 8 + 16], "little")
        assert own_crc != ph.updateCRC(0, list(packet), 8 + 14)  # servo 2's own CRC is wrong
        assert _fast_read(port, ph, [1, 2, 3]) == (0, _fast_read(port, ph, [1, 2, 3])[1])
    finally:
        port.closePort()


def test_a_chain_that_waits_goes_silent_after_a_silent_servo(emu: DxlEmulator) -> None:
    port, ph = _open(emu.port)
    try:
        emu.disconnect(1)
        comm, _ = _fast_read(port, ph, [1, 2, 3])
        assert comm == sdk.COMM_RX_CORRUPT  # short: 2 and 3 answered, shifted
        emu.chain_waits = True
        comm, _ = _fast_read(port, ph, [1, 2, 3])
        assert comm == sdk.COMM_RX_TIMEOUT  # nobody answered
        read = sdk.GroupSyncRead(port, ph, 132, 4)  # plain Sync Read: each answers alone
        for sid in (2, 3):
            read.addParam(sid)
        assert read.txRxPacket() == 0 and read.getData(3, 132, 4) == 3000
    finally:
        port.closePort()


def test_a_glitch_is_a_wrong_value_in_an_intact_packet(emu: DxlEmulator) -> None:
    port, ph = _open(emu.port)
    try:
        emu.glitch_reading(2, 2048)
        assert ph.read4ByteTxRx(port, 2, 132) == (4048, 0, 0)  # good CRC, wrong value
        assert ph.read4ByteTxRx(port, 2, 132) == (2000, 0, 0)  # once
    finally:
        port.closePort()


def test_position_limits_apply_in_position_mode_only() -> None:
    # e-Manual (X430): Min/Max Position Limit "are not used in Extended Position Control
    # Mode and Current-based Position Control Mode".
    s = EmulatedServo(1, "XM430-W350")
    s.set("max_position_limit", 3000)
    goal = (3500).to_bytes(4, "little")
    assert s.write(116, goal, 0.0) == ERR_DATA_LIMIT
    s.set("operating_mode", 5)
    assert s.write(116, goal, 0.0) == 0 and s.goal_position == 3500


def test_return_delays_add_up_in_a_fast_sync_read() -> None:
    servos = servos_for_ids(range(1, 11))  # factory Return Delay Time: 250 x 2 us each
    with DxlEmulator(servos, bus_timing=True) as e:
        port, ph = _open(e.port)
        try:
            t0 = time.perf_counter()
            comm, _ = _fast_read(port, ph, list(range(1, 11)))
            dt_ms = (time.perf_counter() - t0) * 1000
        finally:
            port.closePort()
    delays = 10 * 0.5  # [ms]
    wire = p.bytes_time_ms(p.sync_read_request_bytes(10) + p.fast_sync_read_reply_bytes(10, 4),
                           1_000_000)
    assert comm == 0 and dt_ms >= delays + wire


def test_unplug_and_replug_keep_the_port_path() -> None:
    with DxlEmulator(servos_for_ids([1])) as e:
        path = e.port
        first = e.pty_path
        assert os.path.realpath(path) == first
        port, ph = _open(path)
        assert ph.ping(port, 1)[1] == 0
        e.unplug()
        assert not os.path.exists(path) and not e.plugged
        with pytest.raises(Exception):  # noqa: B017 - pyserial raises SerialException/OSError
            for _ in range(3):
                ph.ping(port, 1)
        port.closePort()
        e.replug()
        assert e.plugged and os.path.realpath(path) == e.pty_path
        port, ph = _open(path)
        assert ph.ping(port, 1)[1] == 0
        port.closePort()
    assert not os.path.exists(path)


def test_profile_velocity_bounds_the_motion(emu: DxlEmulator) -> None:
    port, ph = _open(emu.port)
    try:
        assert ph.write4ByteTxRx(port, 1, 112, 10) == (0, 0)  # 10 x 0.229 rev/min
        assert ph.write1ByteTxRx(port, 1, 64, 1) == (0, 0)
        t0 = time.monotonic()
        assert ph.write4ByteTxRx(port, 1, 116, 4000) == (0, 0)
        time.sleep(0.3)
        moved = emu.servo(1).position - 1000
        elapsed = time.monotonic() - t0
        vmax = 10 * 0.229 * 4096 / 60  # [ticks/s]
        assert 0 < moved <= vmax * elapsed + 1
        vel, comm, _ = ph.read4ByteTxRx(port, 1, 128)
        assert comm == 0 and vel == 10  # Present Velocity in 0.229 rev/min units
    finally:
        port.closePort()


def test_servo_model_heats_under_load_then_overheats() -> None:
    s = EmulatedServo(1, "XM430-W350")
    s.set("torque_enable", 1)
    s.load = 0.9
    t = 0.0
    for _ in range(10):
        t += 1.0
        s.step(1.0, t)
    assert s.temperature_c > 30.0 and not s.hardware_error
    for _ in range(60):
        t += 1.0
        s.step(1.0, t)
    assert s.hardware_error & HARDWARE_ERROR_BITS["overheating"]
    assert not s.torque_enabled


def test_sustained_overload_raises_the_overload_error() -> None:
    s = EmulatedServo(1, "XL430-W250")
    s.set("torque_enable", 1)
    s.load = 1.3
    for k in range(1, 10):
        s.step(0.1, 0.1 * k)
    assert not s.hardware_error  # 0.8 s of overload: not yet
    for k in range(10, 14):
        s.step(0.1, 0.1 * k)
    assert s.hardware_error & HARDWARE_ERROR_BITS["overload"]
    assert not s.torque_enabled
    assert s.read(126, 2)[1] == (0).to_bytes(2, "little")  # no effort without torque


def test_bus_timing_model_adds_wire_time() -> None:
    servos = servos_for_ids(range(1, 21))
    with DxlEmulator(servos, bus_timing=True, baud_rate=57_600) as e:
        port, ph = _open(e.port, 57_600)
        read = sdk.GroupSyncRead(port, ph, 128, 8)
        for sid in range(1, 21):
            read.addParam(sid)
        for s in servos:
            s.set("return_delay_time", 0)
        t0 = time.perf_counter()
        assert read.txRxPacket() == 0
        dt_ms = (time.perf_counter() - t0) * 1000
        port.closePort()
    wire = p.bytes_time_ms(p.sync_read_request_bytes(20) + p.sync_read_reply_bytes(20, 8), 57_600)
    assert dt_ms >= wire  # 400 bytes at 57.6 kbit/s: about 69 ms


def test_command_line_prints_the_port_and_stops_on_sigterm(tmp_path: Path) -> None:
    link = tmp_path / "ttyDEMO"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "motion_graph.testing.dxl_emulator",
            "--config",
            str(ROOT / "config" / "servos" / "servo_humanoid.yaml"),
            "--link",
            str(link),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert proc.stdout is not None
        line = proc.stdout.readline().strip()
        assert line == str(link)
        port, ph = _open(line)
        assert ph.ping(port, 7)[:2] == (1060, 0)  # head_pan: XL430-W250
        assert ph.ping(port, 1)[:2] == (1020, 0)  # r_sho_pitch: XM430-W350
        port.closePort()
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=5) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert not link.exists()


def test_command_line_reports_config_errors(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("version: 1\nbus: {port: /dev/null}\njoints:\n  a: {id: 1}\n")
    out = subprocess.run(
        [sys.executable, "-m", "motion_graph.testing.dxl_emulator", "--config", str(bad)],
        capture_output=True,
        text=True,
        timeout=20,
    )
    assert out.returncode == 2
    assert f"{bad}:4:" in out.stderr and "joints.a: missing required key 'model'" in out.stderr

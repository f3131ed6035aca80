"""The cycle's precomputed packets against the ROBOTIS e-Manual's bytes and the real SDK.

The expected bytes here are not built by the code under test: they are the e-Manual's
examples (Protocol 2.0, Fast Sync Read), the SDK's own ``GroupSyncWrite`` / ``syncReadTx``
output (captured from a port double), and the SDK's ``updateCRC``.
"""

from __future__ import annotations

import dynamixel_sdk as sdk
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from motion_graph.bodies.dynamixel import cycle_packets as cp
from motion_graph.bodies.dynamixel import protocol as p

# e-Manual, Protocol 2.0, Fast Sync Read (0x8A), example: Present Position (132, 4 bytes) of
# ID 3 = 166, ID 7 = 2079, ID 4 = 1023. Instruction packet, then the one status packet that
# the three servos build in turn (ERR, ID, 4 data bytes, CRC each).
EMANUAL_REQUEST = "ff ff fd 00 fe 0a 00 8a 84 00 04 00 03 07 04 20 f2"
EMANUAL_REPLY = (
    "ff ff fd 00 fe 19 00 55"
    " 00 03 a6 00 00 00 84 08"
    " 00 07 1f 08 00 00 16 ca"
    " 00 04 ff 03 00 00 d1 9e"
)


class CapturePort:
    """A port double for the SDK: records what it writes, feeds it bytes to read."""

    def __init__(self, rx: bytes = b"") -> None:
        self.is_using = False
        self.written = b""
        self._rx = bytearray(rx)

    def clearPort(self) -> None:
        pass

    def writePort(self, packet: list[int]) -> int:
        self.written = bytes(packet)
        return len(packet)

    def readPort(self, length: int) -> list[int]:
        out, self._rx = self._rx[:length], self._rx[length:]
        return list(out)

    def setPacketTimeout(self, n: int) -> None:
        pass

    def isPacketTimeout(self) -> bool:
        return True


def _sdk_crc(data: bytes) -> int:
    return int(sdk.PacketHandler(2.0).updateCRC(0, list(data), len(data)))


def _with_block_crcs(reply: bytearray, n: int, length: int) -> bytearray:
    """Rewrite every block's CRC as each servo computes it: over all it heard (SDK CRC)."""
    block = length + 4
    for k in range(n):
        end = 8 + k * block + 2 + length
        crc = _sdk_crc(bytes(reply[:end]))
        reply[end : end + 2] = bytes((crc & 0xFF, crc >> 8))
    return reply


def test_the_emanual_fast_sync_read_reply_parses() -> None:
    parser = cp.FastReplyParser([3, 7, 4], 4)
    r = parser.parse(bytes.fromhex(EMANUAL_REPLY))
    assert r.header_ok and r.all_ok and r.blocks == 3
    assert not r.bad_crc.any() and list(r.error) == [0, 0, 0]
    assert [int.from_bytes(bytes(d), "little") for d in r.data] == [166, 2079, 1023]
    assert parser.size == len(bytes.fromhex(EMANUAL_REPLY))
    assert cp.fast_sync_read_request((3, 7, 4), 132, 4) == bytes.fromhex(EMANUAL_REQUEST)


def test_every_block_crc_covers_the_packet_up_to_its_data() -> None:
    # the e-Manual's CRCs are the SDK's CRC of everything from the header to each data end
    raw = bytes.fromhex(EMANUAL_REPLY)
    assert _with_block_crcs(bytearray(raw), 3, 4) == bytearray(raw)


def test_a_garbled_middle_block_passes_the_sdk_and_fails_here() -> None:
    # Position of ID 7 garbled by one bit on its way to ID 4, which checksums what it
    # heard: ID 7's own CRC is wrong, ID 4's (the packet's last) is right.
    garbled = bytearray(bytes.fromhex(EMANUAL_REPLY))
    garbled[8 + 8 + 3] ^= 0x08  # ID 7, data byte 1: 2079 -> 2079 ^ 0x800 = 31
    for k in (2,):  # only the servo after it recomputes (it heard the flipped byte)
        end = 8 + k * 8 + 6
        crc = _sdk_crc(bytes(garbled[:end]))
        garbled[end : end + 2] = bytes((crc & 0xFF, crc >> 8))
    ph = sdk.PacketHandler(2.0)
    data, comm, _ = ph.fastSyncReadRx(CapturePort(bytes(garbled)), 0xFE, 24)
    assert comm == sdk.COMM_SUCCESS  # the SDK takes it: only the final CRC is checked
    assert int.from_bytes(bytes(data[8 + 2 : 8 + 6]), "little") == 31
    r = cp.FastReplyParser([3, 7, 4], 4).parse(bytes(garbled))
    assert list(r.ok) == [True, False, True]
    assert list(r.bad_crc) == [False, True, False]


def test_a_reply_cut_short_by_a_silent_servo_keeps_the_good_blocks() -> None:
    # ID 7 silent: the header still announces three blocks; ID 4 answers after ID 3
    raw = bytes.fromhex(EMANUAL_REPLY)
    short = _with_block_crcs(bytearray(raw[:16] + raw[24:]), 2, 4)
    r = cp.FastReplyParser([3, 7, 4], 4).parse(bytes(short))
    assert list(r.ok) == [True, False, True] and not r.bad_crc.any()
    assert int.from_bytes(bytes(r.data[2]), "little") == 1023
    # and a bad header or length gives nothing at all
    assert not cp.FastReplyParser([3, 7], 4).parse(raw).ok.any()


@settings(max_examples=60, deadline=None)
@given(
    ids=st.lists(st.integers(0, 252), min_size=1, max_size=30, unique=True),
    seed=st.integers(0, 2**31),
)
def test_the_sync_write_template_builds_the_sdks_bytes(ids: list[int], seed: int) -> None:
    rng = np.random.default_rng(seed)
    ticks = rng.integers(-1_048_575, 1_048_576, size=len(ids))
    port, ph = CapturePort(), sdk.PacketHandler(2.0)
    group = sdk.GroupSyncWrite(port, ph, 116, 4)
    for sid, t in zip(ids, ticks, strict=True):
        group.addParam(sid, list(int(t).to_bytes(4, "little", signed=True)))
    assert group.txPacket() == sdk.COMM_SUCCESS
    packet = cp.SyncWriteTemplate(ids, 116, 4).build_i32(ticks)
    if b"\xff\xff\xfd" in port.written[7:-2] or packet is None:
        assert packet is None  # byte stuffing needed: the caller sends it through the SDK
    else:
        assert packet == port.written


def test_the_fast_sync_read_request_is_the_sdks() -> None:
    port, ph = CapturePort(), sdk.PacketHandler(2.0)
    ids = list(range(1, 21))
    assert ph.syncReadTx(port, 128, 8, ids, len(ids), True) == sdk.COMM_SUCCESS
    assert cp.fast_sync_read_request(tuple(ids), 128, 8) == port.written


@settings(max_examples=60, deadline=None)
@given(st.binary(min_size=0, max_size=400))
def test_the_table_crc_is_the_sdks(data: bytes) -> None:
    assert cp.crc_of(np.frombuffer(data, dtype=np.uint8)) == p.crc16(data) == _sdk_crc(data)


def test_twenty_servo_replies_round_trip() -> None:
    ids = list(range(1, 21))
    blocks = [(0x80 if i == 5 else 0, i, bytes(range(i, i + 8))) for i in ids]
    raw = p.fast_sync_read_reply(blocks, len(ids))
    r = cp.FastReplyParser(ids, 8).parse(raw)
    assert r.all_ok and list(r.error) == [0x80 if i == 5 else 0 for i in ids]
    assert [bytes(d) for d in r.data] == [b for _, _, b in blocks]

"""The two packets of every bus cycle, built and checked in one precomputed numpy step.

Every cycle sends one Sync Write of Goal Position and one Fast Sync Read of Present
Velocity + Present Position. The SDK builds and parses both byte by byte in Python
(``GroupSyncWrite``, ``updateCRC``, ``rxPacket``), which was most of the driver's CPU time,
and its ``fastSyncReadRx`` checks only the CRC at the end of the reply. Here:

* :class:`SyncWriteTemplate`: a Sync Write to a fixed list of IDs with everything but the
  data precomputed: header, IDs, and the CRC of the packet with zero data. Protocol 2.0's
  CRC-16 (polynomial 0x8005, initial value 0, no final XOR) is linear over GF(2):
  ``crc(a ^ b) == crc(a) ^ crc(b)`` for messages of one length, so the CRC of the packet is
  the template's CRC XOR, for each data byte, the CRC of that byte followed by as many zero
  bytes as follow it in the packet: one table lookup per data byte, all in one numpy
  gather. A packet that would need byte stuffing (``FF FF FD`` inside it; goal positions
  in 0..4095 never do) is refused, and the caller sends it through the SDK instead.
* :class:`FastReplyParser`: the reply of a Fast Sync Read. Each servo appends
  ``ERR ID data CRC``; its CRC covers the whole packet from the first header byte to the
  end of its own data, earlier blocks' CRC bytes included (the e-Manual's examples, and
  the reason the last block's CRC is the packet's CRC, which is all ``fastSyncReadRx``
  checks). The parser checks every block's CRC against the running CRC of the bytes
  received, every ID, the header and the length, and returns each block's verdict, so a
  block garbled in the middle of the chain, which the servos after it checksummed as they
  heard it (the final CRC is then valid), is caught, and the blocks of a packet cut short
  by a silent servo are still used.

The running CRC at the end of block ``k`` is ``Z(c[k-1]) ^ s[k]``: ``s[k]`` is the CRC of the
``L + 4`` bytes since the previous block's data (its CRC, then ``ERR ID data``), all blocks
in one gather, and ``Z`` advances a CRC register over ``L + 4`` zero bytes (two 256-entry
tables); only that chain is a Python loop, one step per servo.

Both are checked byte for byte against the SDK (``test_dxl_cycle_packets.py``): the Sync
Write against ``GroupSyncWrite.txPacket``, the reply against the e-Manual's example bytes.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from motion_graph.bodies.dynamixel import protocol as proto

U8 = NDArray[np.uint8]
_TABLE = np.array(proto.CRC_TABLE, dtype=np.uint16)
#: Bytes before the first block of a Fast Sync Read reply: header 4, ID, LEN 2, INST.
REPLY_HEADER = 8


def crc_rows(n_rows: int) -> NDArray[np.uint16]:
    """Table ``M`` with ``M[d, b]`` = CRC of byte ``b`` followed by ``d`` zero bytes.

    The CRC of a message ``x`` of ``N`` bytes is then ``XOR_i M[N - 1 - i, x[i]]``.
    """
    rows = np.empty((max(n_rows, 1), 256), dtype=np.uint16)
    rows[0] = _TABLE
    for d in range(1, n_rows):
        prev = rows[d - 1].astype(np.uint32)
        rows[d] = ((prev << 8) & 0xFFFF) ^ _TABLE[prev >> 8]
    return rows


def crc_of(message: U8) -> int:
    """CRC-16 of ``message`` by the table method (equals :func:`protocol.crc16`)."""
    n = len(message)
    if n == 0:
        return 0
    rows = crc_rows(n)
    return int(np.bitwise_xor.reduce(rows[np.arange(n - 1, -1, -1), message]))


_STUFF = bytes((0xFF, 0xFF, 0xFD))


class SyncWriteTemplate:
    """A Sync Write of ``length`` bytes at ``address`` to the servos ``ids``, in that order.

    Args:
        ids: Servo IDs (0..252), one block each.
        address: Control-table address.
        length: Bytes per servo (>= 1).
    """

    def __init__(self, ids: Sequence[int], address: int, length: int) -> None:
        if not ids or length < 1:
            raise ValueError(f"need IDs and a length >= 1, got {list(ids)} and {length}")
        self.ids = tuple(int(i) for i in ids)
        self.id_index = np.array(self.ids, dtype=np.intp)
        self.address = address
        self.length = length
        n = len(self.ids)
        params = n * (length + 1)
        pkt_len = params + 7  # INST, address 2, length 2, CRC 2 + the blocks
        total = 7 + pkt_len
        head = [*proto.HEADER, proto.BROADCAST_ID, pkt_len & 0xFF, pkt_len >> 8,
                proto.INST_SYNC_WRITE, address & 0xFF, address >> 8, length & 0xFF, length >> 8]
        pkt = np.zeros(total, dtype=np.uint8)
        pkt[:12] = head
        starts = 12 + np.arange(n) * (length + 1)
        pkt[starts] = self.ids
        self._data_pos = (starts[:, None] + 1 + np.arange(length)[None, :]).ravel()
        crc_len = total - 2
        # one flat table: the CRC term of data byte j with value b is _lut[_offset[j] + b]
        self._lut = crc_rows(crc_len)[crc_len - 1 - self._data_pos].ravel()
        self._offset = np.arange(len(self._data_pos)) * 256
        self._base_crc = crc_of(pkt[:crc_len])
        self._packet = pkt
        self.size = total

    def build(self, data: U8) -> bytes | None:
        """The packet carrying ``data`` (shape ``(len(ids), length)``).

        Returns None if the packet would need byte stuffing (send it through the SDK then).
        """
        flat = np.ascontiguousarray(data, dtype=np.uint8).reshape(-1)
        pkt = self._packet
        pkt[self._data_pos] = flat
        body = pkt[:-2].tobytes()
        if _STUFF in body[7:]:
            return None
        crc = self._base_crc ^ int(np.bitwise_xor.reduce(self._lut.take(self._offset + flat)))
        return body + bytes((crc & 0xFF, crc >> 8))

    def build_i32(self, values: NDArray[np.int64]) -> bytes | None:
        """The packet writing one little-endian 4-byte value per servo (``length`` 4)."""
        return self.build(np.asarray(values, dtype="<i4").view(np.uint8).reshape(-1, 4))


@lru_cache(maxsize=64)
def fast_sync_read_request(ids: tuple[int, ...], address: int, length: int) -> bytes:
    """The Fast Sync Read instruction packet for ``ids`` (the SDK's ``syncReadTx`` bytes)."""
    params = (address & 0xFF, address >> 8, length & 0xFF, length >> 8, *ids)
    return proto.instruction_packet(proto.BROADCAST_ID, proto.INST_FAST_SYNC_READ, params)


@dataclass(frozen=True)
class FastReply:
    """What a Fast Sync Read reply says about each servo asked, in request order.

    Attributes:
        ok: The servo's block came, with a good CRC and its own ID.
        error: Its error byte (0 where not ``ok``; bit 7 is the Alert bit).
        data: Its data, shape ``(n, length)`` (zeros where not ``ok``).
        bad_crc: A block came for it whose own CRC is wrong, and the block before it was
            good (the first of a run of bad blocks is the one to blame).
        header_ok: The packet started with the expected header and length.
        blocks: Complete blocks received.
    """

    ok: NDArray[np.bool_]
    error: U8
    data: U8
    bad_crc: NDArray[np.bool_]
    header_ok: bool
    blocks: int

    @property
    def all_ok(self) -> bool:
        """Every servo's block is good."""
        return bool(self.ok.all())


class FastReplyParser:
    """Checks and unpacks the Fast Sync Read replies for one list of IDs and data length.

    Args:
        ids: The servo IDs asked, in order.
        length: Data bytes per servo.
    """

    def __init__(self, ids: Sequence[int], length: int) -> None:
        self.ids = tuple(int(i) for i in ids)
        self.id_index = np.array(self.ids, dtype=np.intp)
        self.length = length
        n = len(self.ids)
        block = length + 4
        self.block = block
        pkt_len = 1 + n * block
        self.header = bytes(
            (*proto.HEADER, proto.BROADCAST_ID, pkt_len & 0xFF, pkt_len >> 8, proto.INST_STATUS)
        )
        self.size = REPLY_HEADER + n * block
        first = REPLY_HEADER + 2 + length  # header + ERR ID data of the first block
        # Byte i of the reply (up to the last block's data) ends up in the running CRC at
        # the end of its segment: segment 0 is bytes [0, first), segment k >= 1 the `block`
        # bytes before the end of block k's data. Its CRC term is _lut[_offset[i] + byte].
        end = self.size - 2
        seg_end = np.maximum(first, first + ((np.arange(end) - first) // block + 1) * block)
        rows = crc_rows(max(first, block))
        self._lut = rows.ravel()
        self._offset = (seg_end - 1 - np.arange(end)) * 256
        self._seg_starts = np.concatenate(([0], first + np.arange(n - 1) * block))
        self._first = first
        # CRC register advanced over `block` zero bytes, split by its high and low byte
        hi = np.arange(256, dtype=np.uint32) << 8
        lo = np.arange(256, dtype=np.uint32)
        for _ in range(block):
            hi = ((hi << 8) & 0xFFFF) ^ _TABLE[hi >> 8]
            lo = ((lo << 8) & 0xFFFF) ^ _TABLE[lo >> 8]
        self._zhi = [int(v) for v in hi]
        self._zlo = [int(v) for v in lo]
        self._ids_bytes = bytes(self.ids)
        self._slot = [-1] * 256
        for k, sid in enumerate(self.ids):
            self._slot[sid] = k
        self._all = np.ones(n, dtype=bool)
        self._none = np.zeros(n, dtype=bool)
        self._all.flags.writeable = False
        self._none.flags.writeable = False

    def find_start(self, buf: bytes | bytearray) -> int:
        """Index of this reply's header in ``buf`` (-1 if absent)."""
        return bytes(buf).find(self.header)

    def parse(self, buf: bytes | bytearray) -> FastReply:
        """Check a received reply (``buf`` starts at its header; it may be cut short)."""
        n, ln, block, first = len(self.ids), self.length, self.block, self._first
        raw = bytes(buf)
        header_ok = raw[:REPLY_HEADER] == self.header
        m = min(n, (len(raw) - REPLY_HEADER) // block) if header_ok else 0
        if m <= 0:
            return FastReply(
                np.zeros(n, dtype=bool), np.zeros(n, dtype=np.uint8),
                np.zeros((n, ln), dtype=np.uint8), np.zeros(n, dtype=bool), header_ok, 0,
            )
        arr = np.frombuffer(raw, dtype=np.uint8)
        end = REPLY_HEADER + m * block - 2  # the end of the last complete block's data
        terms = self._lut.take(self._offset[:end] + arr[:end])
        seg_crc = np.bitwise_xor.reduceat(terms, self._seg_starts[:m]).tolist()
        lo = raw[first : end + 2 : block]  # each block's received CRC
        hi = raw[first + 1 : end + 2 : block]
        zhi, zlo = self._zhi, self._zlo
        c = seg_crc[0]
        good = [c == lo[0] | hi[0] << 8]
        for k in range(1, m):
            c = zhi[c >> 8] ^ zlo[c & 0xFF] ^ seg_crc[k]
            good.append(c == lo[k] | hi[k] << 8)
        blocks = arr[REPLY_HEADER : REPLY_HEADER + m * block].reshape(m, block)
        ids_at = raw[REPLY_HEADER + 1 : end : block]
        if m == n and all(good) and ids_at == self._ids_bytes:
            return FastReply(
                self._all, blocks[:, 0], blocks[:, 2 : 2 + ln], self._none, True, m
            )
        # slow path: place each block by its ID (a silent servo shifts the ones after it)
        ok = np.zeros(n, dtype=bool)
        bad = np.zeros(n, dtype=bool)
        error = np.zeros(n, dtype=np.uint8)
        data = np.zeros((n, ln), dtype=np.uint8)
        slots = self._slot
        for k in range(m):
            slot = int(slots[ids_at[k]])
            if good[k]:
                if slot >= 0 and not ok[slot]:
                    ok[slot] = True
                    error[slot] = blocks[k, 0]
                    data[slot] = blocks[k, 2 : 2 + ln]
            elif k == 0 or good[k - 1]:  # the first of a run of bad blocks is to blame
                bad[slot if slot >= 0 else k] = True
        bad &= ~ok
        return FastReply(ok, error, data, bad, True, m)

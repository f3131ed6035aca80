"""DYNAMIXEL Protocol 2.0 framing: CRC-16, byte stuffing, packet sizes and bus time.

The driver talks to the servos through the ROBOTIS ``dynamixel_sdk``; this module is for
the bus emulator (:mod:`motion_graph.testing.dxl_emulator`), for tests that check bytes,
and for the bytes-on-the-wire arithmetic of ``docs/dynamixel.md``.

Packet layout (all multi-byte fields little endian)::

    instruction: FF FF FD 00 | ID | LEN_L LEN_H | INST | params...      | CRC_L CRC_H
    status:      FF FF FD 00 | ID | LEN_L LEN_H | 0x55 | ERR | params... | CRC_L CRC_H

``LEN`` counts INST (+ ERR) + params + CRC. The CRC is CRC-16 with polynomial 0x8005,
initial value 0, no reflection, computed over everything from the first header byte to
the last parameter, after byte stuffing. Byte stuffing: inside INST..params, every
``FF FF FD`` is followed by an extra ``FD`` (counted in LEN). A Fast Sync Read reply is
one status packet from ID 0xFE built by all servos in turn, each appending
``ERR ID data CRC``, where each CRC covers the whole packet up to it; it is not stuffed.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

HEADER = bytes((0xFF, 0xFF, 0xFD, 0x00))
BROADCAST_ID = 0xFE
MAX_ID = 0xFC

INST_PING = 0x01
INST_READ = 0x02
INST_WRITE = 0x03
INST_REG_WRITE = 0x04
INST_ACTION = 0x05
INST_FACTORY_RESET = 0x06
INST_REBOOT = 0x08
INST_CLEAR = 0x10
INST_STATUS = 0x55
INST_SYNC_READ = 0x82
INST_SYNC_WRITE = 0x83
INST_FAST_SYNC_READ = 0x8A
INST_BULK_READ = 0x92
INST_BULK_WRITE = 0x93

#: Bits per byte on the wire: 1 start + 8 data + 1 stop, no parity.
BITS_PER_BYTE = 10
#: Bytes of a status packet besides its data: header 4, ID, LEN 2, INST, ERR, CRC 2.
STATUS_OVERHEAD = 11
#: Bytes of a Sync Read / Sync Write instruction besides its ID list or data:
#: header 4, ID, LEN 2, INST, address 2, length 2, CRC 2.
SYNC_OVERHEAD = 14


def _make_table(poly: int) -> tuple[int, ...]:
    table = []
    for byte in range(256):
        crc = byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ poly) if crc & 0x8000 else (crc << 1)
        table.append(crc & 0xFFFF)
    return tuple(table)


#: CRC-16 lookup table of Protocol 2.0 (polynomial 0x8005): ``CRC_TABLE[b]`` is the CRC of
#: the single byte ``b``; the SDK's ``updateCRC`` spells out the same 256 values.
CRC_TABLE = _make_table(0x8005)


def crc16(data: Iterable[int], crc: int = 0) -> int:
    """CRC-16 of ``data`` as Protocol 2.0 defines it (poly 0x8005, init 0, MSB first).

    Args:
        data: Bytes to checksum.
        crc: Running value to continue from (0 to start).
    """
    for b in data:
        crc = ((crc << 8) ^ CRC_TABLE[((crc >> 8) ^ b) & 0xFF]) & 0xFFFF
    return crc


def stuff(body: Sequence[int]) -> bytes:
    """Byte-stuff an INST..params body: insert ``FD`` after every ``FF FF FD``."""
    out = bytearray()
    for i, b in enumerate(body):
        out.append(b)
        if b == 0xFD and i >= 2 and body[i - 1] == 0xFF and body[i - 2] == 0xFF:
            out.append(0xFD)
    return bytes(out)


def unstuff(body: Sequence[int]) -> bytes:
    """Undo :func:`stuff`: drop the ``FD`` that follows each ``FF FF FD`` of the body."""
    out = bytearray()
    i = 0
    n = len(body)
    while i < n:
        b = body[i]
        out.append(b)
        stuffed = b == 0xFD and len(out) >= 3 and out[-2] == 0xFF and out[-3] == 0xFF
        if stuffed and i + 1 < n and body[i + 1] == 0xFD:
            i += 1
        i += 1
    return bytes(out)


def _frame(packet_id: int, body: bytes) -> bytes:
    length = len(body) + 2
    head = HEADER + bytes((packet_id, length & 0xFF, length >> 8))
    crc = crc16(head + body)
    return head + body + bytes((crc & 0xFF, crc >> 8))


def instruction_packet(packet_id: int, instruction: int, params: Sequence[int] = ()) -> bytes:
    """Build a complete (stuffed, checksummed) instruction packet."""
    return _frame(packet_id, stuff(bytes((instruction, *params))))


def status_packet(packet_id: int, error: int, params: Sequence[int] = ()) -> bytes:
    """Build a complete (stuffed, checksummed) status packet."""
    return _frame(packet_id, stuff(bytes((INST_STATUS, error, *params))))


def fast_sync_read_reply(blocks: Sequence[tuple[int, int, bytes]], n_requested: int) -> bytes:
    """Build the bytes of a Fast Sync Read reply.

    Args:
        blocks: ``(error, id, data)`` of every servo that answers, in request order.
        n_requested: Number of servos asked; ``LEN`` is sized for all of them, as the first
            servo writes it, so a missing servo leaves the packet short (a bus timeout).

    Returns:
        The header written by the first servo followed by each servo's block, each block
        ending with the CRC of everything sent before it. Not byte stuffed.
    """
    if not blocks:
        return b""
    dl = len(blocks[0][2])
    length = 1 + n_requested * (dl + 4)
    out = bytearray(HEADER + bytes((BROADCAST_ID, length & 0xFF, length >> 8, INST_STATUS)))
    crc, done = 0, 0
    for error, sid, data in blocks:
        out += bytes((error, sid)) + data
        crc, done = crc16(out[done:], crc), len(out)
        out += bytes((crc & 0xFF, crc >> 8))
    return bytes(out)


def sync_write_bytes(n_servos: int, data_length: int) -> int:
    """Size of a Sync Write instruction writing ``data_length`` bytes to each servo [bytes]."""
    return SYNC_OVERHEAD + n_servos * (1 + data_length)


def sync_read_request_bytes(n_servos: int) -> int:
    """Size of a Sync Read or Fast Sync Read instruction for ``n_servos`` IDs [bytes]."""
    return SYNC_OVERHEAD + n_servos


def sync_read_reply_bytes(n_servos: int, data_length: int) -> int:
    """Bytes of the ``n_servos`` status packets answering a plain Sync Read [bytes]."""
    return n_servos * (STATUS_OVERHEAD + data_length)


def fast_sync_read_reply_bytes(n_servos: int, data_length: int) -> int:
    """Size of the single status packet answering a Fast Sync Read [bytes].

    Header 4, ID, LEN 2, INST, then per servo ERR, ID, data and CRC 2.
    """
    return 8 + n_servos * (data_length + 4)


def bytes_time_ms(n_bytes: int, baud: int) -> float:
    """Time to send ``n_bytes`` at ``baud`` bit/s, 10 bits per byte [ms]."""
    return n_bytes * BITS_PER_BYTE * 1000.0 / baud


#: What the driver reads every cycle: Present Velocity (128, 4 bytes) and Present Position
#: (132, 4 bytes) as one block.
CYCLE_READ_ADDRESS = 128
CYCLE_READ_LENGTH = 8
#: What the driver writes every cycle: Goal Position (116, 4 bytes).
CYCLE_WRITE_ADDRESS = 116
CYCLE_WRITE_LENGTH = 4
#: The driver's slow status reads, ``(address, length)``: Torque Enable .. Hardware Error
#: Status; Present Current/Load .. Present Temperature; Bus Watchdog.
TORQUE_BLOCK = (64, 7)
STATUS_BLOCK = (126, 21)
WATCHDOG_BLOCK = (98, 1)


def sdk_read_timeout_ms(n_servos: int, length: int, baud: int, latency_timer_ms: int) -> float:
    """How long the SDK waits for the replies of a (Fast) Sync Read [ms].

    ``syncReadTx`` arms ``setPacketTimeout((11 + length) * n_servos)``, which is
    ``tx_time_per_byte * (11 + length) * n + 2 * LATENCY_TIMER + 2`` ms with
    ``tx_time_per_byte = 10000 / baud`` ms.
    """
    return 10_000.0 / baud * (11 + length) * n_servos + 2.0 * latency_timer_ms + 2.0


def read_reply_time_ms(
    n_servos: int, length: int, baud: int, return_delays_us: Sequence[float], *, fast: bool
) -> float:
    """Wire time of a (Fast) Sync Read request and its replies, with the servos' delays [ms].

    Each servo waits its Return Delay Time before it answers (in a Fast Sync Read after the
    block before it), so the delays add up.
    """
    reply = (
        fast_sync_read_reply_bytes(n_servos, length)
        if fast
        else sync_read_reply_bytes(n_servos, length)
    )
    wire = bytes_time_ms(sync_read_request_bytes(n_servos) + reply, baud)
    return wire + sum(return_delays_us) / 1000.0


def wire_time_ms(
    n_servos: int,
    baud: int,
    *,
    fast_sync_read: bool = True,
    read_length: int = CYCLE_READ_LENGTH,
    write_length: int = CYCLE_WRITE_LENGTH,
    return_delay_us: float = 0.0,
) -> float:
    """Bytes-on-the-wire time of one driver cycle: one Sync Write plus one group read [ms].

    The cycle is a Sync Write of Goal Position to every servo, then a Sync Read request and
    its replies (one packet per servo, or a single packet with Fast Sync Read). Each byte
    takes 10 bit times (8N1). Not included: USB transfers and the USB-serial latency timer,
    the host's software time, and the servos' processing time beyond ``return_delay_us``.

    Args:
        n_servos: Servos on the bus.
        baud: Bus speed [bit/s].
        fast_sync_read: Whether the read is a Fast Sync Read (else a plain Sync Read).
        read_length: Bytes read from each servo.
        write_length: Bytes written to each servo.
        return_delay_us: Each servo's Return Delay Time before it answers [us]; counted
            once per answering servo (the e-Manual default is 500 us, 0 is common).

    Returns:
        The cycle's bus time [ms].
    """
    if n_servos < 1:
        raise ValueError(f"n_servos must be >= 1, got {n_servos}")
    if baud <= 0:
        raise ValueError(f"baud must be > 0, got {baud}")
    write = sync_write_bytes(n_servos, write_length)
    request = sync_read_request_bytes(n_servos)
    if fast_sync_read:
        reply = fast_sync_read_reply_bytes(n_servos, read_length)
    else:
        reply = sync_read_reply_bytes(n_servos, read_length)
    return bytes_time_ms(write + request + reply, baud) + n_servos * return_delay_us / 1000.0

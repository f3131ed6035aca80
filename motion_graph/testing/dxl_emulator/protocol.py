"""The emulator's Protocol 2.0 side: instruction packets in, status packets out.

:class:`BusProtocol` cuts the byte stream from the host into packets (header, length),
checks each CRC (a packet with a bad CRC addressed to one servo gets a CRC-error status),
removes byte stuffing and answers Ping, Read, Write, Reboot, Sync Read, Sync Write and Fast
Sync Read as a chain of servos would, restarting the Bus Watchdog of each servo an
instruction addresses.

Fast Sync Read: every servo that answers appends ``ERR ID data CRC`` to one status packet,
the CRC covering the whole packet up to its data (e-Manual, Protocol 2.0); the first one
writes the header, with the length for every servo asked. Replies are not byte stuffed.

Faults it injects (set through :class:`~motion_graph.testing.dxl_emulator.DxlEmulator`):

* corrupted replies: a plain status packet with a wrong CRC; in a Fast Sync Read, a
  flipped bit in a servo's block after every CRC was computed (as the host's receiver
  garbling it), so that block's CRC, every later one and the packet's final CRC fail;
* a garbled Fast Sync Read block: a bit of one servo's block flipped between it and the
  servos after it, which hear, forward and checksum the flipped byte: only that block's
  own CRC is wrong; the packet's final CRC is valid, so the SDK takes the packet;
* a chain that waits: with :attr:`BusProtocol.chain_waits`, the servos after a silent one
  in a Fast Sync Read stay silent too (some firmware waits for the servo before it).

Return Delay Time: each reply waits its servo's delay; in a Fast Sync Read each servo waits
its own after the block before it, so the delays add up.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

from motion_graph.bodies.dynamixel import protocol as p
from motion_graph.bodies.dynamixel.control_table import ALERT_BIT, RETURN_DELAY_UNIT_US
from motion_graph.testing.dxl_emulator.servo import (
    ERR_CRC,
    ERR_DATA_LENGTH,
    ERR_INSTRUCTION,
    EmulatedServo,
)
from motion_graph.testing.dxl_emulator.transport import PtyWire

#: Largest packet the parser takes (the SDK's TXPACKET_MAX_LEN) [bytes].
_MAX_PACKET = 1024
#: Garble: the bits flipped in the second byte of Present Position (133) when the read
#: covers it (else in the read's second byte): bit 3 there is 2048 ticks, half a turn.
GARBLE_ADDRESS = 133
GARBLE_MASK = 0x08


@dataclass(frozen=True)
class InstructionRecord:
    """One instruction packet the emulator received (with a good CRC).

    Attributes:
        t_s: Arrival time [s] (``time.monotonic``).
        packet_id: Packet ID (0xFE for broadcast and sync instructions).
        instruction: Instruction code, e.g. 0x83 for Sync Write.
        params: Parameters after byte-stuffing removal.
    """

    t_s: float
    packet_id: int
    instruction: int
    params: bytes


def _take(counts: dict[int | None, int], sid: int) -> bool:
    for key in (sid, None):
        if counts.get(key, 0) > 0:
            counts[key] -= 1
            return True
    return False


class BusProtocol:
    """Answers the instruction packets in a byte stream from the servos' control tables.

    Not thread safe: the emulator calls it with its lock held.

    Args:
        servos: The servos by ID.
        wire: Where replies go.
        reboot_time_s: How long a rebooting servo stays silent [s].
    """

    def __init__(
        self, servos: Mapping[int, EmulatedServo], wire: PtyWire, reboot_time_s: float
    ) -> None:
        self.servos = servos
        self.wire = wire
        self.reboot_time_s = reboot_time_s
        #: Fast Sync Read: the servos after a silent one stay silent too.
        self.chain_waits = False
        #: Pending faults by servo ID (None: any servo): corrupted replies, garbled blocks.
        self.corrupt: dict[int | None, int] = {}
        self.garble: dict[int | None, int] = {}
        self.log: deque[InstructionRecord] = deque(maxlen=20000)
        self.buf = bytearray()
        #: Packets received with a good CRC, and with a bad one.
        self.packets_received = 0
        self.crc_errors_received = 0

    # ------------------------------------------------------------------ packets
    def parse(self, now: float) -> None:
        """Handle every complete packet in :attr:`buf`; keep the incomplete rest."""
        buf = self.buf
        while True:
            i = buf.find(p.HEADER)
            if i < 0:
                del buf[: max(0, len(buf) - 3)]
                return
            if i:
                del buf[:i]
            if len(buf) < 7:
                return
            length = buf[5] | buf[6] << 8
            if length < 3 or length > _MAX_PACKET:
                del buf[:1]
                continue
            total = 7 + length
            if len(buf) < total:
                return
            packet = bytes(buf[:total])
            del buf[:total]
            self.handle(packet, now)

    def handle(self, packet: bytes, now: float) -> None:
        """Answer one complete instruction packet."""
        pid = packet[4]
        rx_len = len(packet)
        if p.crc16(packet[:-2]) != (packet[-2] | packet[-1] << 8):
            self.crc_errors_received += 1
            s = self.servos.get(pid)
            if s is not None and s.available(now):
                self._reply(s, ERR_CRC, b"", rx_len, now)
            return
        body = p.unstuff(packet[7:-2])
        inst, params = body[0], bytes(body[1:])
        self.packets_received += 1
        self.log.append(InstructionRecord(now, pid, inst, params))
        self._touch(pid, inst, params, now)
        if inst == p.INST_PING:
            self._ping(pid, rx_len, now)
        elif inst == p.INST_READ:
            self._read(pid, params, rx_len, now)
        elif inst == p.INST_WRITE:
            self._write(pid, params, rx_len, now)
        elif inst == p.INST_REBOOT:
            self._reboot(pid, rx_len, now)
        elif inst in (p.INST_SYNC_READ, p.INST_FAST_SYNC_READ):
            self._sync_read(pid, inst, params, rx_len, now)
        elif inst == p.INST_SYNC_WRITE:
            self._sync_write(pid, params, rx_len, now)
        else:
            s = self.servos.get(pid)
            if s is not None and s.available(now):
                self._reply(s, ERR_INSTRUCTION, b"", rx_len, now)
            else:
                self.wire.occupy(rx_len, now)

    def _touch(self, pid: int, inst: int, params: bytes, now: float) -> None:
        """Restart the Bus Watchdog timers of the servos this instruction addresses."""
        if pid != p.BROADCAST_ID:
            ids: Iterable[int] = (pid,)
        elif inst in (p.INST_SYNC_READ, p.INST_FAST_SYNC_READ):
            ids = params[4:]
        elif inst == p.INST_SYNC_WRITE and len(params) >= 4:
            dl = params[2] | params[3] << 8
            ids = params[4 :: dl + 1] if dl > 0 else ()
        else:
            ids = self.servos
        for sid in ids:
            s = self.servos.get(sid)
            if s is not None and s.available(now):
                s.last_addressed_s = now

    # ------------------------------------------------------------------ instructions
    def _ping(self, pid: int, rx_len: int, now: float) -> None:
        targets = sorted(self.servos) if pid == p.BROADCAST_ID else [pid]
        answered = False
        for sid in targets:
            s = self.servos.get(sid)
            if s is None or not s.available(now):
                continue
            m = s.info.model_number
            self._reply(s, 0, bytes((m & 0xFF, m >> 8, s.firmware)), rx_len, now)
            rx_len = 0
            answered = True
        if not answered:
            self.wire.occupy(rx_len, now)

    def _read(self, pid: int, params: bytes, rx_len: int, now: float) -> None:
        s = self.servos.get(pid)
        if s is None or not s.available(now) or s.get("status_return_level") < 1:
            self.wire.occupy(rx_len, now)
            return
        if len(params) != 4:
            self._reply(s, ERR_DATA_LENGTH, b"", rx_len, now)
            return
        addr, ln = params[0] | params[1] << 8, params[2] | params[3] << 8
        err, data = s.read(addr, ln, now)
        self._reply(s, err, data, rx_len, now)

    def _write(self, pid: int, params: bytes, rx_len: int, now: float) -> None:
        if len(params) < 3:
            s = self.servos.get(pid)
            if s is not None and s.available(now):
                self._reply(s, ERR_DATA_LENGTH, b"", rx_len, now)
            return
        addr, data = params[0] | params[1] << 8, params[2:]
        if pid == p.BROADCAST_ID:
            for s in self.servos.values():
                if s.available(now):
                    s.write(addr, data, now)
            self.wire.occupy(rx_len, now)
            return
        s = self.servos.get(pid)
        if s is None or not s.available(now):
            self.wire.occupy(rx_len, now)
            return
        err = s.write(addr, data, now)
        if s.get("status_return_level") >= 2:
            self._reply(s, err, b"", rx_len, now)
        else:
            self.wire.occupy(rx_len, now)

    def _reboot(self, pid: int, rx_len: int, now: float) -> None:
        targets = list(self.servos) if pid == p.BROADCAST_ID else [pid]
        for sid in targets:
            s = self.servos.get(sid)
            if s is None or not s.available(now):
                continue
            if pid != p.BROADCAST_ID and s.get("status_return_level") >= 2:
                self._reply(s, 0, b"", rx_len, now)
            s.reboot(now, self.reboot_time_s)

    def _sync_read(self, pid: int, inst: int, params: bytes, rx_len: int, now: float) -> None:
        if pid != p.BROADCAST_ID or len(params) < 5:
            self.wire.occupy(rx_len, now)
            return
        addr, ln = params[0] | params[1] << 8, params[2] | params[3] << 8
        ids = list(params[4:])
        if inst == p.INST_FAST_SYNC_READ:
            self._fast_sync_read(ids, addr, ln, rx_len, now)
            return
        answered = False
        for sid in ids:
            s = self.servos.get(sid)
            if s is None or not s.available(now) or s.get("status_return_level") < 1:
                continue
            err, data = s.read(addr, ln, now)
            self._reply(s, err, data if not err else b"", rx_len, now)
            rx_len = 0
            answered = True
        if not answered:
            self.wire.occupy(rx_len, now)

    def _fast_sync_read(self, ids: list[int], addr: int, ln: int, rx_len: int, now: float) -> None:
        length = 1 + len(ids) * (ln + 4)
        out = bytearray(p.HEADER + bytes((p.BROADCAST_ID, length & 0xFF, length >> 8)))
        out.append(p.INST_STATUS)
        delay_us = 0.0
        answered: list[tuple[int, int]] = []  # (servo id, offset of its block)
        crc, done = 0, 0  # the running CRC of out[:done]
        for sid in ids:
            s = self.servos.get(sid)
            if s is None or not s.available(now) or s.get("status_return_level") < 1:
                if self.chain_waits:
                    break  # the next servo waits for this one's block, which never comes
                continue
            err, data = s.read(addr, ln, now)
            start = len(out)
            out += bytes((self._err(s, err), sid)) + (data if not err else bytes(ln))
            # what this servo checksums: everything it heard, and its own block
            crc, done = p.crc16(out[done:], crc), len(out)
            out += bytes((crc & 0xFF, crc >> 8))
            delay_us += s.get("return_delay_time") * RETURN_DELAY_UNIT_US
            answered.append((sid, start))
            if ln and _take(self.garble, sid):  # garbled on the way to the servos after it
                off = GARBLE_ADDRESS - addr
                out[start + 2 + (off if 0 <= off < ln else min(1, ln - 1))] ^= GARBLE_MASK
                crc, done = p.crc16(out[:-2]), len(out) - 2  # the others hear the flipped byte
        if not answered:
            self.wire.occupy(rx_len, now)
            return
        for sid, start in answered:  # garbled on the way to the host
            if _take(self.corrupt, sid):
                out[start + 2 if ln else start] ^= 0x01
        self.wire.send(bytes(out), rx_len, now, delay_us * 1e-6)

    def _sync_write(self, pid: int, params: bytes, rx_len: int, now: float) -> None:
        self.wire.occupy(rx_len, now)
        if pid != p.BROADCAST_ID or len(params) < 4:
            return
        addr, ln = params[0] | params[1] << 8, params[2] | params[3] << 8
        if ln < 1:
            return
        body = params[4:]
        for k in range(0, len(body) - ln, ln + 1):
            s = self.servos.get(body[k])
            if s is not None and s.available(now):
                s.write(addr, body[k + 1 : k + 1 + ln], now, via="sync_write")

    # ------------------------------------------------------------------ replies
    @staticmethod
    def _err(s: EmulatedServo, err: int) -> int:
        return err | (ALERT_BIT if s.hardware_error else 0)

    def _reply(self, s: EmulatedServo, err: int, data: bytes, rx_len: int, now: float) -> None:
        packet = bytearray(p.status_packet(s.id, self._err(s, err), data))
        if _take(self.corrupt, s.id):
            packet[-1] ^= 0x01
        delay = s.get("return_delay_time") * RETURN_DELAY_UNIT_US * 1e-6
        self.wire.send(bytes(packet), rx_len, now, delay)

"""The serial bus, on the ROBOTIS ``dynamixel_sdk``: transactions that report, never crash.

:class:`DxlBus` wraps one ``dynamixel_sdk.PortHandler`` and the Protocol 2.0 packet
handler. Every transaction returns a result (success, SDK communication code, the servo's
error byte, the data) and counts failures per servo; an exception from the serial layer
(the adapter was unplugged, the device vanished) closes the port and raises
:class:`PortLostError`, which the driver turns into a reconnect.

How the SDK waits, and what this module changes about it:

* ``PortHandler.setPacketTimeout(n)`` arms a timeout of
  ``tx_time_per_byte * n + 2 * LATENCY_TIMER + 2.0`` ms, where ``tx_time_per_byte`` is
  ``10000 / baud`` ms and ``LATENCY_TIMER`` is the *module global*
  ``dynamixel_sdk.port_handler.LATENCY_TIMER`` (default 16 ms, so a servo that does not
  answer costs about 34 ms; with 1 about 4 ms). ``import dynamixel_sdk`` copies the name
  into the package namespace, so setting ``dynamixel_sdk.LATENCY_TIMER`` changes nothing:
  :meth:`DxlBus.open` sets ``dynamixel_sdk.port_handler.LATENCY_TIMER``, for the whole
  process. The timeout runs on the wall clock (``time.time``).
* The SDK receive loop polls the port without sleeping. :class:`WaitingPortHandler`
  overrides ``readPort`` to read the device without pyserial's per-call overhead and to
  block in ``select`` (at most 2 ms, never past the armed timeout) while no byte is
  waiting: it returns as soon as a byte arrives, frees the CPU and lets other threads run.
* Sync Read replies are received with the SDK's ``rxPacket`` one status packet at a time and
  assigned by ID, so one silent servo costs only its own data (the SDK's ``GroupSyncRead``
  stops at the first missing servo and drops the servo after it, whose packet the search
  for the missing one consumed), and each servo's error byte (with the Alert bit) is kept.
* The two packets of every cycle (:mod:`.cycle_packets`): the Sync Write of goals is built
  from a precomputed template, and the Fast Sync Read reply is received through the SDK's
  port handler and its timeout and checked block by block, each block's own CRC included
  (the SDK's ``fastSyncReadRx`` checks only the last). Every other transaction is the
  SDK's packet handler's.
"""

from __future__ import annotations

import contextlib
import os
import select
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import dynamixel_sdk
import dynamixel_sdk.port_handler as sdk_port_handler
import numpy as np
from dynamixel_sdk import robotis_def as rd
from numpy.typing import NDArray

from motion_graph.bodies.dynamixel.cycle_packets import (
    FastReply,
    FastReplyParser,
    SyncWriteTemplate,
    fast_sync_read_request,
)
from motion_graph.errors import BodyError

#: SDK communication results by code, for messages.
COMM_NAMES: Mapping[int, str] = {
    rd.COMM_SUCCESS: "success",
    rd.COMM_PORT_BUSY: "port busy",
    rd.COMM_TX_FAIL: "transmit failed",
    rd.COMM_RX_FAIL: "receive failed",
    rd.COMM_TX_ERROR: "bad instruction packet",
    rd.COMM_RX_WAITING: "receiving",
    rd.COMM_RX_TIMEOUT: "timeout",
    rd.COMM_RX_CORRUPT: "corrupt reply (CRC or truncated)",
    rd.COMM_NOT_AVAILABLE: "not available",
}
#: Extra code used here: the reply had a good CRC but the wrong shape (length, ID).
COMM_BAD_REPLY = -3900

_MAX_PACKET = 1024  # the SDK's RXPACKET_MAX_LEN / TXPACKET_MAX_LEN


class PortLostError(BodyError):
    """The serial port failed (unplugged adapter, vanished device); it has been closed."""


class WaitingPortHandler(dynamixel_sdk.PortHandler):  # type: ignore[misc]
    """The SDK's port handler, waiting in ``select`` instead of spinning while no byte is in.

    ``readPort`` and ``writePort`` go to the device's file descriptor (the one pyserial
    opened, non-blocking) without pyserial's per-call overhead; opening, the baud rate,
    timeouts and ``clearPort`` stay the SDK's.

    Args:
        port_name: Serial device path.
    """

    def writePort(self, packet: Any) -> int:  # noqa: N802 - SDK method name
        """Write ``packet`` to the device; the number of bytes written."""
        fd = self.ser.fileno()
        data = memoryview(bytes(packet))
        done = 0
        while done < len(data):
            try:
                done += os.write(fd, data[done:])
            except BlockingIOError:
                select.select([], [fd], [], 0.01)
        return done

    def readPort(self, length: int) -> Any:  # noqa: N802 - SDK method name
        """Read up to ``length`` bytes; wait (<= 2 ms, <= the armed timeout) if none are in.

        Raises:
            OSError: The device reports data but gives none (unplugged), or fails.
        """
        fd = self.ser.fileno()  # non-blocking, and VMIN = VTIME = 0: b"" when none are in
        try:
            data = os.read(fd, length)
        except BlockingIOError:
            data = b""
        if data:
            return data
        left_ms = self.packet_timeout - (self.getCurrentTime() - self.packet_start_time)
        wait_s = min(max(left_ms, 0.0) / 1000.0, 0.002)
        if wait_s <= 0.0 or not select.select([fd], [], [], wait_s)[0]:
            return b""
        try:
            data = os.read(fd, length)
        except BlockingIOError:
            return b""
        if not data:  # as pyserial: readable but empty means the device went away
            raise OSError("device reports readiness to read but returned no data")
        return data


@dataclass
class CommCounters:
    """Communication failures with one servo (mutable; copied into diagnostics).

    Attributes:
        timeouts: No (complete) reply in time.
        crc_errors: Reply with a bad CRC.
        bad_replies: Reply with a good CRC but the wrong length or ID.
        status_errors: Reply whose error byte reports an instruction error.
        tx_errors: Transmit failures.
        consecutive_failures: Failed transactions since the last success.
        bad_blocks: Its blocks of Fast Sync Read replies with a wrong CRC of their own
            (counted here only, not as a failed transaction: the servo is re-read).
    """

    timeouts: int = 0
    crc_errors: int = 0
    bad_replies: int = 0
    status_errors: int = 0
    tx_errors: int = 0
    consecutive_failures: int = 0
    bad_blocks: int = 0

    def count(self, comm: int, error: int) -> None:
        """Account for one transaction's outcome."""
        if comm == rd.COMM_SUCCESS and not error & 0x7F:
            self.consecutive_failures = 0
            return
        self.consecutive_failures += 1
        if comm == rd.COMM_SUCCESS:
            self.status_errors += 1
        elif comm == rd.COMM_RX_TIMEOUT:
            self.timeouts += 1
        elif comm == rd.COMM_RX_CORRUPT:
            self.crc_errors += 1
        elif comm == COMM_BAD_REPLY:
            self.bad_replies += 1
        else:
            self.tx_errors += 1


@dataclass(frozen=True)
class Reply:
    """Outcome of one transaction with one servo.

    Attributes:
        comm: SDK communication result (``COMM_SUCCESS`` = 0, timeouts etc. < 0).
        error: The servo's error byte (bit 7: Alert; bits 0..6: instruction error).
        data: Data read (empty for writes and failures).
    """

    comm: int
    error: int = 0
    data: bytes = b""

    @property
    def ok(self) -> bool:
        """A reply came back and reports no instruction error (the Alert bit aside)."""
        return self.comm == rd.COMM_SUCCESS and not self.error & 0x7F

    @property
    def alert(self) -> bool:
        """The servo reports a hardware error (Alert bit)."""
        return self.comm == rd.COMM_SUCCESS and bool(self.error & 0x80)

    def describe(self) -> str:
        """Short human-readable outcome."""
        if self.comm != rd.COMM_SUCCESS:
            return COMM_NAMES.get(self.comm, "bad reply" if self.comm == COMM_BAD_REPLY else "?")
        if self.error & 0x7F:
            from motion_graph.bodies.dynamixel.control_table import STATUS_ERRORS

            return STATUS_ERRORS.get(self.error & 0x7F, f"error {self.error & 0x7F}")
        return "ok"


@dataclass
class DxlBus:
    """One serial port and the servos' communication counters.

    Args:
        port: Serial device path.
        baud_rate: Bus speed [bit/s].
        latency_timer_ms: Value for ``dynamixel_sdk.port_handler.LATENCY_TIMER`` [ms].
    """

    port: str
    baud_rate: int
    latency_timer_ms: int
    counters: dict[int, CommCounters] = field(default_factory=dict)
    port_losses: int = 0
    open_failures: int = 0
    last_error: str = ""
    _handler: Any = None
    _ph: Any = None
    _parsers: dict[tuple[tuple[int, ...], int], FastReplyParser] = field(default_factory=dict)
    #: ``time.monotonic()`` when the latest transaction started (None before the first).
    last_tx: float | None = None
    #: By servo ID, ``time.monotonic()`` of the latest instruction addressed to it: how
    #: long its Bus Watchdog has gone unfed.
    addressed: NDArray[np.float64] = field(default_factory=lambda: np.full(256, -np.inf))
    #: By servo ID, the longest it went without an instruction, measured as each one went
    #: out, since :meth:`watchdog_checked` [s]: a stall anywhere (inside a transaction, too)
    #: shows here, whatever was sent after it.
    unfed_max: NDArray[np.float64] = field(default_factory=lambda: np.zeros(256))
    #: The longest gap between two consecutive transactions since :meth:`watchdog_checked`
    #: [s] (not counting the time the port was closed).
    gap_max: float = 0.0
    #: The longest gap between two consecutive transactions ever [s].
    longest_gap: float = 0.0

    @property
    def is_open(self) -> bool:
        """Whether the port is open."""
        return self._handler is not None

    def counter(self, servo_id: int) -> CommCounters:
        """The counters of servo ``servo_id`` (created on first use)."""
        c = self.counters.get(servo_id)
        if c is None:
            c = self.counters[servo_id] = CommCounters()
        return c

    def open(self) -> bool:
        """Open the port (closing it first if open); False with :attr:`last_error` set."""
        self.close()
        sdk_port_handler.LATENCY_TIMER = self.latency_timer_ms
        handler = WaitingPortHandler(self.port)
        try:
            if not handler.openPort() or not handler.setBaudRate(self.baud_rate):
                raise OSError(f"cannot set {self.baud_rate} bit/s")
        except Exception as exc:  # serial.SerialException, OSError, termios.error
            self.open_failures += 1
            self.last_error = f"cannot open {self.port}: {exc}"
            try:
                if handler.ser is not None:
                    handler.ser.close()
            except Exception:
                pass
            return False
        self._handler = handler
        self._ph = dynamixel_sdk.PacketHandler(2.0)
        self.last_error = ""
        self.last_tx = None  # the time it was closed is no stall of this driver
        return True

    def close(self) -> None:
        """Close the port (idempotent, never raises)."""
        handler, self._handler = self._handler, None
        if handler is not None and handler.ser is not None:
            with contextlib.suppress(Exception):
                handler.closePort()

    def _lost(self, exc: BaseException) -> PortLostError:
        self.close()
        self.port_losses += 1
        self.last_error = f"port {self.port} lost: {exc}"
        return PortLostError(self.last_error)

    def _need(self, ids: Any) -> tuple[Any, Any]:
        """The port and packet handler for a transaction addressing ``ids`` (int or list)."""
        if self._handler is None:
            raise PortLostError(f"port {self.port} is not open")
        self._handler.is_using = False
        now = time.monotonic()
        if self.last_tx is not None:
            gap = now - self.last_tx
            self.gap_max = max(self.gap_max, gap)
            self.longest_gap = max(self.longest_gap, gap)
        unfed = now - self.addressed[ids]
        self.unfed_max[ids] = np.maximum(self.unfed_max[ids], np.where(unfed < np.inf, unfed, 0.0))
        self.last_tx = now
        self.addressed[ids] = now
        return self._handler, self._ph

    def watchdog_checked(self, ids: Sequence[int]) -> None:
        """The Bus Watchdog of servos ``ids`` was just read: their stalls are accounted for."""
        self.unfed_max[list(ids)] = 0.0
        self.gap_max = 0.0

    # ------------------------------------------------------------------ single servo
    def ping(self, servo_id: int) -> tuple[Reply, int]:
        """Ping a servo: ``(reply, model number)``."""
        port, ph = self._need(servo_id)
        try:
            model, comm, error = ph.ping(port, servo_id)
        except Exception as exc:
            raise self._lost(exc) from exc
        reply = Reply(comm, error)
        self.counter(servo_id).count(comm, error)
        return reply, int(model)

    def read(self, servo_id: int, address: int, length: int) -> Reply:
        """Read ``length`` bytes at ``address`` of one servo."""
        port, ph = self._need(servo_id)
        try:
            data, comm, error = ph.readTxRx(port, servo_id, address, length)
        except Exception as exc:
            raise self._lost(exc) from exc
        if comm == rd.COMM_SUCCESS and len(data) != length and not error & 0x7F:
            comm = COMM_BAD_REPLY
        self.counter(servo_id).count(comm, error)
        return Reply(comm, error, bytes(data) if comm == rd.COMM_SUCCESS else b"")

    def write(self, servo_id: int, address: int, data: bytes) -> Reply:
        """Write ``data`` at ``address`` of one servo and wait for its status."""
        port, ph = self._need(servo_id)
        try:
            comm, error = ph.writeTxRx(port, servo_id, address, len(data), list(data))
        except Exception as exc:
            raise self._lost(exc) from exc
        self.counter(servo_id).count(comm, error)
        return Reply(comm, error)

    def reboot(self, servo_id: int) -> Reply:
        """Send Reboot to one servo."""
        port, ph = self._need(servo_id)
        try:
            comm, error = ph.reboot(port, servo_id)
        except Exception as exc:
            raise self._lost(exc) from exc
        self.counter(servo_id).count(comm, error)
        return Reply(comm, error)

    # ------------------------------------------------------------------ groups
    def sync_write(self, address: int, length: int, values: Mapping[int, bytes]) -> bool:
        """One Sync Write (``GroupSyncWrite``) of ``length`` bytes per servo; no reply."""
        if not values:
            return True
        port, ph = self._need(list(values))
        group = dynamixel_sdk.GroupSyncWrite(port, ph, address, length)
        for sid, data in values.items():
            group.addParam(sid, list(data))
        try:
            comm = group.txPacket()
        except Exception as exc:
            raise self._lost(exc) from exc
        if comm != rd.COMM_SUCCESS:
            self.last_error = f"sync write failed: {COMM_NAMES.get(comm, comm)}"
            return False
        return True

    def sync_read(
        self, ids: Sequence[int], address: int, length: int, *, fast: bool, count: bool = True
    ) -> dict[int, Reply]:
        """Read ``length`` bytes at ``address`` from every servo in ``ids`` in one exchange.

        Args:
            ids: Servo IDs, in the order they answer.
            address: Start address.
            length: Bytes per servo.
            fast: Fast Sync Read (one reply packet) instead of Sync Read.
            count: Add the outcome to the per-servo counters.

        Returns:
            A reply per ID. With Fast Sync Read each block is judged on its own (see
            :meth:`fast_read`): a good block is a success, a block with a bad CRC a corrupt
            reply, a missing one a timeout.
        """
        if not ids:
            return {}
        if fast:
            replies = self._fast_replies(ids, address, length)
        else:
            port, ph = self._need(list(ids))
            try:
                comm = ph.syncReadTx(port, address, length, list(ids), len(ids), False)
                if comm != rd.COMM_SUCCESS:
                    replies = {sid: Reply(comm) for sid in ids}
                else:
                    replies = self._plain_rx(ph, port, ids, length)
            except Exception as exc:
                raise self._lost(exc) from exc
        if count:
            for sid, r in replies.items():
                self.counter(sid).count(r.comm, r.error)
        return replies

    def parser(self, ids: Sequence[int], length: int) -> FastReplyParser:
        """The (cached) Fast Sync Read reply parser for ``ids`` and ``length``."""
        key = (tuple(ids), length)
        p = self._parsers.get(key)
        if p is None:
            if len(self._parsers) >= 64:
                self._parsers.clear()
            p = self._parsers[key] = FastReplyParser(key[0], length)
        return p

    def _fast_replies(self, ids: Sequence[int], address: int, length: int) -> dict[int, Reply]:
        r = self.fast_read(self.parser(ids, length), address)
        out: dict[int, Reply] = {}
        for k, sid in enumerate(ids):
            if r.ok[k]:
                out[sid] = Reply(rd.COMM_SUCCESS, int(r.error[k]), r.data[k].tobytes())
            elif r.bad_crc[k]:
                self.counter(sid).bad_blocks += 1
                out[sid] = Reply(rd.COMM_RX_CORRUPT)
            else:
                out[sid] = Reply(rd.COMM_RX_TIMEOUT)
        return out

    # ------------------------------------------------------------------ the cycle
    def write_sync(self, template: SyncWriteTemplate, values: Any) -> bool:
        """One Sync Write of one 4-byte value per servo of ``template`` (no reply).

        Built from the template; sent through the SDK's ``GroupSyncWrite`` instead when the
        packet would need byte stuffing.
        """
        packet = template.build_i32(values)
        if packet is None:
            data = {
                sid: int(v).to_bytes(4, "little", signed=True)
                for sid, v in zip(template.ids, values, strict=True)
            }
            return self.sync_write(template.address, template.length, data)
        port, _ = self._need(template.id_index)
        try:
            port.clearPort()
            written = port.writePort(packet)
        except Exception as exc:
            raise self._lost(exc) from exc
        if written != len(packet):
            self.last_error = "sync write failed: transmit failed"
            return False
        return True

    def fast_read(self, parser: FastReplyParser, address: int) -> FastReply:
        """One Fast Sync Read of ``parser.length`` bytes at ``address`` from ``parser.ids``.

        The request is precomputed; the reply is received through the SDK's port handler
        within the SDK's timeout for it (``syncReadTx``'s) and checked block by block
        (:class:`~motion_graph.bodies.dynamixel.cycle_packets.FastReplyParser`). Nothing
        is counted here: the caller knows which failures it redoes.
        """
        port, _ = self._need(parser.id_index)
        request = fast_sync_read_request(parser.ids, address, parser.length)
        header, size = parser.header, parser.size
        buf = bytearray()
        start = -1
        try:
            port.clearPort()
            if port.writePort(request) != len(request):
                return parser.parse(b"")
            port.setPacketTimeout((11 + parser.length) * len(parser.ids))
            while True:
                got = port.readPort(size - (len(buf) - max(start, 0)))
                if got:
                    buf += got
                    if start < 0:
                        start = buf.find(header)
                        if start < 0 and len(buf) > len(header):
                            del buf[: len(buf) - len(header)]  # keep a split header
                    if start >= 0 and len(buf) - start >= size:
                        break
                elif port.isPacketTimeout():
                    break
        except Exception as exc:
            raise self._lost(exc) from exc
        finally:
            port.is_using = False
        return parser.parse(buf[start : start + size] if start >= 0 else b"")

    @staticmethod
    def _plain_rx(ph: Any, port: Any, ids: Sequence[int], length: int) -> dict[int, Reply]:
        pending = set(ids)
        got: dict[int, Reply] = {}
        while pending:
            rx, comm = ph.rxPacket(port, False)
            if comm == rd.COMM_SUCCESS:
                sid = rx[4]
                if sid not in pending:
                    continue  # a late reply to something else
                pending.discard(sid)
                n = (rx[5] | rx[6] << 8) - 4
                error = rx[8]
                if n != length and not error & 0x7F:
                    got[sid] = Reply(COMM_BAD_REPLY, error)
                else:
                    got[sid] = Reply(comm, error, bytes(rx[9 : 9 + n]))
                continue
            complete = len(rx) >= 11 and len(rx) >= (rx[5] | rx[6] << 8) + 7
            if comm == rd.COMM_RX_CORRUPT and complete:
                sid = rx[4]
                if sid in pending:
                    pending.discard(sid)
                    got[sid] = Reply(comm)
                continue  # a whole packet with a bad CRC: the others may still come
            break  # timeout: whatever is missing now will not come
        for sid in pending:
            got[sid] = Reply(rd.COMM_RX_TIMEOUT)
        return {sid: got[sid] for sid in ids}


def fast_reply_fits(n_servos: int, length: int) -> bool:
    """Whether a Fast Sync Read reply for ``n_servos`` x ``length`` bytes fits the SDK buffer."""
    return 1 + n_servos * (length + 4) <= _MAX_PACKET


def monotonic_ms() -> float:
    """``time.perf_counter`` in [ms], for the driver's timing counters."""
    return time.perf_counter() * 1000.0

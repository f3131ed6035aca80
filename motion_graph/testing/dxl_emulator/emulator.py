""":class:`DxlEmulator`: a chain of emulated servos on a pseudo-terminal, with fault injection.

It ties the pieces together: the servos (:mod:`.servo`), the wire (:mod:`.transport`) and
the protocol (:mod:`.protocol`), answered by a background thread that also advances the
servos' motor models. Tests reach every servo (:meth:`DxlEmulator.servo`) and inject faults
through it; see the package docstring for what is modelled and what is simplified.
"""

from __future__ import annotations

import os
import select
import threading
import time
from collections import deque
from collections.abc import Iterable, Iterator, Mapping
from contextlib import contextmanager, suppress
from pathlib import Path
from types import TracebackType

from motion_graph.bodies.dynamixel.config import ServoConfig
from motion_graph.bodies.dynamixel.control_table import HARDWARE_ERROR_BITS
from motion_graph.testing.dxl_emulator.protocol import BusProtocol, InstructionRecord
from motion_graph.testing.dxl_emulator.servo import EmulatedServo, EmulatorError
from motion_graph.testing.dxl_emulator.transport import PtyWire

#: Bytes of an incomplete packet are dropped after this long without more [s].
_STALE_BYTES_S = 0.05


class DxlEmulator:
    """A Protocol 2.0 servo bus on a pseudo-terminal, answered by a background thread.

    Args:
        servos: The servos on the bus.
        baud_rate: Bus speed used by the timing model [bit/s].
        bus_timing: Whether replies are delayed by their bytes-on-the-wire time and the
            servos' Return Delay Time (off: replies are written as fast as possible).
        link_path: Stable path of the port (a symlink to the current pseudo-terminal);
            default: ``ttyDXL`` in a new temporary directory.
        reboot_time_s: How long a rebooting servo stays silent [s].
        chain_waits: In a Fast Sync Read, the servos after a silent one stay silent too
            (some firmware waits for the block of the servo before it); settable later as
            :attr:`chain_waits`.

    Use as a context manager, or call :meth:`start` and :meth:`stop`.
    """

    def __init__(
        self,
        servos: Iterable[EmulatedServo],
        *,
        baud_rate: int = 1_000_000,
        bus_timing: bool = False,
        link_path: str | Path | None = None,
        reboot_time_s: float = 0.05,
        chain_waits: bool = False,
    ) -> None:
        self._servos: dict[int, EmulatedServo] = {}
        for s in servos:
            if s.id in self._servos:
                raise EmulatorError(f"two emulated servos have id {s.id}")
            self._servos[s.id] = s
        #: The emulator's lock: hold it to read several servo fields consistently.
        self.lock = threading.RLock()
        self._wire = PtyWire(link_path, baud_rate, bus_timing)
        self._protocol = BusProtocol(self._servos, self._wire, reboot_time_s)
        self._protocol.chain_waits = chain_waits
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._wake_r, self._wake_w = os.pipe()
        self._requests: deque[tuple[str, threading.Event]] = deque()
        self._loops = 0
        self._last_rx = 0.0
        self._last_update = time.monotonic()

    @classmethod
    def from_config(
        cls,
        config: ServoConfig,
        *,
        posture: Mapping[str, float] | None = None,
        firmware: int | Mapping[int, int] = 48,
        **kwargs: object,
    ) -> DxlEmulator:
        """An emulator with the servos of a servo configuration.

        Args:
            config: The configuration (IDs, models, zero offsets).
            posture: Initial joint angles by joint name [rad]; default: each joint at 0
                (clamped into its limits).
            firmware: Firmware version of every servo, or by ID.
            **kwargs: Passed to the constructor (``bus_timing``, ``link_path``, ...).
        """
        servos = []
        for j in config.joints:
            q = (posture or {}).get(j.name, 0.0)
            q = min(j.max_rad, max(j.min_rad, q))
            fw = firmware if isinstance(firmware, int) else firmware.get(j.id, 48)
            servos.append(EmulatedServo(j.id, j.model, firmware=fw, position_ticks=j.ticks(q)))
        kwargs.setdefault("baud_rate", config.bus.baud_rate)
        return cls(servos, **kwargs)  # type: ignore[arg-type]

    # ------------------------------------------------------------------ settings, counters
    @property
    def baud_rate(self) -> int:
        """Bus speed of the timing model [bit/s]."""
        return self._wire.baud_rate

    @property
    def bus_timing(self) -> bool:
        """Whether replies wait for their wire time and the servos' Return Delay Time."""
        return self._wire.bus_timing

    @bus_timing.setter
    def bus_timing(self, on: bool) -> None:
        with self.lock:
            self._wire.bus_timing = on

    @property
    def reboot_time_s(self) -> float:
        """How long a rebooting servo stays silent [s]."""
        return self._protocol.reboot_time_s

    @reboot_time_s.setter
    def reboot_time_s(self, seconds: float) -> None:
        with self.lock:
            self._protocol.reboot_time_s = seconds

    @property
    def chain_waits(self) -> bool:
        """Fast Sync Read: the servos after a silent one stay silent too."""
        return self._protocol.chain_waits

    @chain_waits.setter
    def chain_waits(self, on: bool) -> None:
        with self.lock:
            self._protocol.chain_waits = on

    @property
    def packets_received(self) -> int:
        """Instruction packets received with a good CRC."""
        return self._protocol.packets_received

    @property
    def crc_errors_received(self) -> int:
        """Instruction packets received with a bad CRC."""
        return self._protocol.crc_errors_received

    @property
    def replies_sent(self) -> int:
        """Status packets written."""
        return self._wire.replies_sent

    @property
    def replies_dropped(self) -> int:
        """Status packets dropped because the terminal was full."""
        return self._wire.replies_dropped

    # ------------------------------------------------------------------ life cycle
    @property
    def port(self) -> str:
        """The stable port path to give the program under test (a symlink)."""
        return str(self._wire.link)

    @property
    def pty_path(self) -> str | None:
        """The current pseudo-terminal (``/dev/pts/N``), None while unplugged."""
        return self._wire.pty_name

    @property
    def plugged(self) -> bool:
        """Whether the port exists (not :meth:`unplug` ged)."""
        return self._wire.fd is not None

    @property
    def servos(self) -> Mapping[int, EmulatedServo]:
        """The servos by ID."""
        return self._servos

    def servo(self, servo_id: int) -> EmulatedServo:
        """The servo with ID ``servo_id``."""
        try:
            return self._servos[servo_id]
        except KeyError:
            raise EmulatorError(
                f"no emulated servo with id {servo_id}; ids: {sorted(self._servos)}"
            ) from None

    def start(self) -> DxlEmulator:
        """Start answering (idempotent); returns self."""
        if self._thread is None:
            self._stop.clear()
            self._thread = threading.Thread(target=self._run, name="dxl-emulator", daemon=True)
            self._thread.start()
        return self

    def stop(self) -> None:
        """Stop the thread, close the pseudo-terminal, remove the symlink (idempotent)."""
        if self._thread is not None:
            self._stop.set()
            os.write(self._wake_w, b"x")
            self._thread.join(timeout=2.0)
            self._thread = None
        with self.lock:
            self._wire.close()
        for fd in (self._wake_r, self._wake_w):
            with suppress(OSError):
                os.close(fd)
        self._wake_r = self._wake_w = -1

    def __enter__(self) -> DxlEmulator:
        return self.start()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.stop()

    def unplug(self) -> None:
        """Pull the adapter: close the pseudo-terminal and remove the port path."""
        self._request("unplug")

    def replug(self) -> None:
        """Plug the adapter back: a new pseudo-terminal behind the same port path."""
        self._request("replug")

    # ------------------------------------------------------------------ fault injection
    def disconnect(self, *servo_ids: int) -> None:
        """These servos stop hearing and answering (a cut cable); they keep running."""
        with self.lock:
            for sid in servo_ids:
                self.servo(sid).connected = False

    def reconnect(self, *servo_ids: int) -> None:
        """Undo :meth:`disconnect`."""
        with self.lock:
            for sid in servo_ids:
                self.servo(sid).connected = True

    def inject_hardware_error(self, servo_id: int, error: str | int) -> None:
        """Raise a hardware error on a servo.

        Args:
            servo_id: The servo.
            error: A bit name of
                :data:`~motion_graph.bodies.dynamixel.control_table.HARDWARE_ERROR_BITS`
                (``"overload"``, ...) or raw bits.
        """
        if isinstance(error, str):
            if error not in HARDWARE_ERROR_BITS:
                raise EmulatorError(
                    f"unknown hardware error {error!r}; valid: {', '.join(HARDWARE_ERROR_BITS)}"
                )
            bits = HARDWARE_ERROR_BITS[error]
        else:
            bits = error
        with self.lock:
            self.servo(servo_id).set_hardware_error(bits)

    def corrupt_replies(self, count: int = 1, servo_id: int | None = None) -> None:
        """Corrupt the next ``count`` replies (of one servo, or of any servo).

        A corrupted plain status packet has a wrong CRC; in a Fast Sync Read reply, the
        servo's block has a flipped data bit as the host receives it, which breaks that
        block's CRC, every later block's and the packet's final CRC.
        """
        with self.lock:
            self._protocol.corrupt[servo_id] = self._protocol.corrupt.get(servo_id, 0) + count

    def garble_fast_block(self, servo_id: int | None = None, count: int = 1) -> None:
        """Garble this servo's block in the next ``count`` Fast Sync Read replies.

        One bit of its data (half a turn of Present Position when the read covers it:
        :data:`~.protocol.GARBLE_MASK` at :data:`~.protocol.GARBLE_ADDRESS`) flips between
        it and the servos after it, which checksum the flipped byte: only
        this block's own CRC is wrong, and for a servo in the middle of the chain the
        packet's final CRC is valid (the SDK's ``fastSyncReadRx`` accepts the packet).
        """
        with self.lock:
            self._protocol.garble[servo_id] = self._protocol.garble.get(servo_id, 0) + count

    def glitch_reading(self, servo_id: int, ticks: int, count: int = 1) -> None:
        """The servo's next ``count`` readings of Present Position are off by ``ticks``.

        An encoder or firmware glitch: the status packets are intact (every CRC good),
        only the value is wrong.
        """
        with self.lock:
            s = self.servo(servo_id)
            s.glitch_count, s.glitch_ticks = count, ticks

    def clear_corruption(self) -> None:
        """Cancel the corruptions and garbles asked for that are still pending."""
        with self.lock:
            self._protocol.corrupt.clear()
            self._protocol.garble.clear()

    def move(self, servo_id: int, position_ticks: float) -> None:
        """Move a servo by hand (e.g. a limp one) to ``position_ticks``."""
        with self.lock:
            s = self.servo(servo_id)
            s.position = float(position_ticks)
            if not s.torque_enabled:
                s.set("goal_position", round(position_ticks))
            s._publish(time.monotonic())

    def set_load(self, servo_id: int, fraction: float) -> None:
        """Apply an external load, as a fraction of the servo's maximum torque."""
        with self.lock:
            self.servo(servo_id).load = fraction

    # ------------------------------------------------------------------ inspection
    def instructions(self) -> list[InstructionRecord]:
        """The instruction packets received so far (oldest first, at most 20000)."""
        with self.lock:
            return list(self._protocol.log)

    def clear_log(self) -> None:
        """Forget the recorded instructions and goal writes."""
        with self.lock:
            self._protocol.log.clear()
            for s in self._servos.values():
                s.goal_writes.clear()

    def settle(self, timeout_s: float = 2.0) -> None:
        """Wait until every byte written to the port so far has been handled.

        Instructions without a reply (Sync Write, broadcasts) are handled by the emulator's
        thread some time after the writer returned; call this before checking their effect.
        """
        if self._thread is None or not self._thread.is_alive():
            return
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            start = self._loops
            while self._loops < start + 2 and time.monotonic() < deadline:
                time.sleep(0.0005)
            with self.lock:
                fd = self._wire.fd
                pending = fd is not None and bool(select.select([fd], [], [], 0)[0])
                if not pending and not self._protocol.buf:
                    return
        raise EmulatorError(f"the emulator did not settle within {timeout_s} s")

    @contextmanager
    def paused(self) -> Iterator[None]:
        """Hold the emulator's lock: nothing is answered or simulated meanwhile."""
        with self.lock:
            yield

    # ------------------------------------------------------------------ thread
    def _request(self, op: str) -> None:
        if self._thread is None or not self._thread.is_alive():
            with self.lock:
                self._do(op)
            return
        done = threading.Event()
        self._requests.append((op, done))
        os.write(self._wake_w, b"x")
        if not done.wait(timeout=2.0):
            raise EmulatorError(f"emulator thread did not {op} in time")

    def _do(self, op: str) -> None:
        if op == "unplug":
            self._wire.unplug()
        elif op == "replug" and self._wire.fd is None:
            self._wire.replug()
            self._protocol.buf.clear()

    def _run(self) -> None:
        wire, protocol = self._wire, self._protocol
        while not self._stop.is_set():
            while self._requests:
                op, done = self._requests.popleft()
                with self.lock:
                    self._do(op)
                done.set()
            fd = wire.fd
            chunk = b""
            try:
                watch = [self._wake_r] if fd is None else [fd, self._wake_r]
                ready, _, _ = select.select(watch, [], [], 0.002)
            except (OSError, ValueError):
                continue
            if self._wake_r in ready:
                with suppress(OSError):
                    os.read(self._wake_r, 64)
            if fd is not None and fd in ready:
                chunk = wire.read()
            now = time.monotonic()
            with self.lock:
                if chunk and fd == wire.fd:
                    protocol.buf += chunk
                    self._last_rx = now
                self._update(now)
                if wire.fd is not None:
                    protocol.parse(now)
                    wire.flush()
                if protocol.buf and now - self._last_rx > _STALE_BYTES_S:
                    protocol.buf.clear()
            self._loops += 1

    def _update(self, now: float) -> None:
        dt = now - self._last_update
        if dt < 0.001:
            return
        self._last_update = now
        for s in self._servos.values():
            s.step(dt, now)

"""The emulator's side of the wire: a pseudo-terminal, a stable port path, bus timing.

:class:`PtyWire` opens a pseudo-terminal pair (``os.openpty``) in raw mode and points a
symlink (the port path given to the program under test) at its terminal side; the emulator
reads instructions from and writes replies to the other side. :meth:`PtyWire.unplug` closes
the pair and removes the symlink, as a pulled USB adapter would; :meth:`PtyWire.replug`
opens a new pair (its ``/dev/pts`` number differs) behind the same path.

With ``bus_timing`` on, each packet occupies the bus for ``bytes x 10 / baud`` seconds and a
reply leaves after the delay it is given (the servos' Return Delay Time), so what the host
sees includes wire time; off, replies are written as fast as possible.
"""

from __future__ import annotations

import errno
import os
import tempfile
import time
import tty
import weakref
from contextlib import suppress
from pathlib import Path

from motion_graph.bodies.dynamixel import protocol as p


def _remove_paths(link: str, own_dir: str | None) -> None:
    with suppress(OSError):
        if os.path.islink(link):
            os.unlink(link)
    if own_dir is not None:
        with suppress(OSError):
            os.rmdir(own_dir)


def _sleep_until(t: float) -> None:
    while True:
        left = t - time.monotonic()
        if left <= 0:
            return
        if left > 0.0015:
            time.sleep(left - 0.001)


class PtyWire:
    """A pseudo-terminal behind a stable symlink, with an optional bus timing model.

    Not thread safe: the emulator calls it with its lock held.

    Args:
        link_path: Path of the port symlink; default ``ttyDXL`` in a new temporary
            directory (removed with the symlink).
        baud_rate: Bus speed of the timing model [bit/s].
        bus_timing: Whether replies wait for their wire time and their delay.
    """

    def __init__(self, link_path: str | Path | None, baud_rate: int, bus_timing: bool) -> None:
        self.baud_rate = baud_rate
        self.bus_timing = bus_timing
        self._own_dir: str | None = None
        if link_path is None:
            self._own_dir = tempfile.mkdtemp(prefix="dxl-emu-")
            link_path = Path(self._own_dir) / "ttyDXL"
        self.link = Path(link_path)
        # removes the symlink and temporary directory even if close() is never called
        self._finalizer = weakref.finalize(self, _remove_paths, str(self.link), self._own_dir)
        self.fd: int | None = None  # the emulator's side
        self._slave: int | None = None
        self.pty_name: str | None = None
        self._out = bytearray()
        self._bus_free_at = 0.0
        #: Replies written, and replies dropped because the terminal was full.
        self.replies_sent = 0
        self.replies_dropped = 0
        self.replug()

    # ------------------------------------------------------------------ plugging
    def replug(self) -> None:
        """Open a new pseudo-terminal and point the symlink at it (no-op when plugged)."""
        if self.fd is not None:
            return
        master, slave = os.openpty()
        tty.setraw(slave)
        os.set_blocking(master, False)
        self.fd, self._slave = master, slave
        self.pty_name = os.ttyname(slave)
        self._out.clear()
        tmp = self.link.with_name(self.link.name + ".tmp")
        with suppress(FileNotFoundError):
            tmp.unlink()
        os.symlink(self.pty_name, tmp)
        os.replace(tmp, self.link)

    def unplug(self) -> None:
        """Close the pseudo-terminal and remove the symlink (no-op when unplugged)."""
        for fd in (self.fd, self._slave):
            if fd is not None:
                with suppress(OSError):
                    os.close(fd)
        self.fd = self._slave = None
        self.pty_name = None
        with suppress(FileNotFoundError):
            self.link.unlink()

    def close(self) -> None:
        """Unplug and remove the temporary directory (idempotent)."""
        self.unplug()
        self._finalizer()
        self._own_dir = None

    # ------------------------------------------------------------------ bytes
    def read(self) -> bytes:
        """Whatever the host wrote since the last call (b"" when nothing or unplugged)."""
        if self.fd is None:
            return b""
        try:
            return os.read(self.fd, 4096)
        except OSError:
            return b""

    def occupy(self, rx_len: int, now: float) -> None:
        """An instruction of ``rx_len`` bytes that gets no reply has used the bus."""
        if self.bus_timing and rx_len:
            start = max(now, self._bus_free_at)
            self._bus_free_at = start + p.bytes_time_ms(rx_len, self.baud_rate) / 1000.0

    def send(self, packet: bytes, rx_len: int, now: float, delay_s: float) -> None:
        """Reply ``packet`` to an instruction of ``rx_len`` bytes, after ``delay_s`` [s].

        Without bus timing the reply is queued for :meth:`flush`; with it, the call waits
        until the instruction and the reply would have been on the wire, then writes.
        """
        if not self.bus_timing:
            self._out += packet
            return
        start = max(now, self._bus_free_at)
        t = start + p.bytes_time_ms(rx_len + len(packet), self.baud_rate) / 1000.0 + delay_s
        self._bus_free_at = t
        _sleep_until(t)
        self._write_out(packet)

    def flush(self) -> None:
        """Write the queued replies."""
        if self._out:
            data, self._out = bytes(self._out), bytearray()
            self._write_out(data)

    def _write_out(self, packet: bytes) -> None:
        fd = self.fd
        if fd is None:
            return
        view = memoryview(packet)
        while view:
            try:
                n = os.write(fd, view)
            except BlockingIOError:
                self.replies_dropped += 1
                return
            except OSError as exc:
                if exc.errno in (errno.EIO, errno.EBADF):
                    return
                raise
            view = view[n:]
        self.replies_sent += 1

"""Benchmark of the Dynamixel driver: time and CPU of one bus cycle, and the wire time.

The driver (:class:`~motion_graph.bodies.dynamixel.DynamixelBody`, through the real
``dynamixel_sdk``'s port handler) drives 20 emulated XM430-W350 servos; the emulator
(:mod:`motion_graph.testing.dxl_emulator`) runs as its own process, as a bus would, with its
timing model off, so what is measured is host software time (driver, SDK, pseudo-terminal
and the emulator's turnaround), not bytes on the wire. The wire time of the same cycle is
computed by :func:`~motion_graph.bodies.dynamixel.wire_time_ms`.

Keys: ``dxl_cycle_ms_median`` (wall time of ``read()`` + ``send()``);
``dxl_cpu_ms_per_cycle`` (this process's CPU time, user + system of all its threads,
``time.process_time``, over the same cycles, divided by their number: the driver alone,
the emulator is another process); ``dxl_block_check_ms_per_cycle`` (what checking every
Fast Sync Read block's own CRC adds to parsing a 20-servo reply, against checking its
final CRC only); ``dxl_wire_ms_1mbps``.
"""

from __future__ import annotations

import contextlib
import math
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

N_SERVOS = 20
BAUD = 1_000_000
START_TIMEOUT_S = 20.0


def servo_config_text(port: str, n_servos: int = N_SERVOS) -> str:
    """A servo config of ``n_servos`` XM430-W350 on ``port`` (IDs 1..n, +-1.5 rad).

    ``latency_timer_ms: 16`` only lengthens the SDK's reply timeouts (a reply that comes is
    taken when it comes), so a loaded machine does not turn a late reply into a timeout.
    """
    joints = "".join(
        f"  j{i:02d}: {{id: {i}, model: XM430-W350, zero_offset_ticks: 2048, direction: 1, "
        f"min_rad: -1.5, max_rad: 1.5, max_velocity_rad_s: 6.0}}\n"
        for i in range(1, n_servos + 1)
    )
    return (
        "version: 1\n"
        f"bus: {{port: {port}, baud_rate: {BAUD}, latency_timer_ms: 16, return_delay_us: 0}}\n"
        "joints:\n" + joints
    )


def _wait_for_port(proc: subprocess.Popen[str], link: Path) -> None:
    deadline = time.monotonic() + START_TIMEOUT_S
    while not link.exists():
        if proc.poll() is not None:
            err = proc.stderr.read() if proc.stderr else ""
            raise RuntimeError(f"the emulator exited with code {proc.returncode}: {err}")
        if time.monotonic() > deadline:
            raise RuntimeError(f"the emulator did not create {link} in {START_TIMEOUT_S:g} s")
        time.sleep(0.05)


def cycle_times_ms(cycles: int = 1500, n_servos: int = N_SERVOS) -> tuple[np.ndarray, float]:
    """Wall time of ``read()`` + ``send()`` for each of ``cycles`` cycles [ms], and the CPU.

    Starts the emulator (``python -m motion_graph.testing.dxl_emulator``) for ``n_servos``
    servos, connects and enables the driver, runs 50 warm-up cycles, then measures
    back-to-back cycles of one group read and one Sync Write of goals moving on a sine
    (every ``diagnostics_period_s`` the driver's slow status reads fall into a cycle, as in
    use). Torque goes off and the emulator stops at the end.

    Args:
        cycles: Cycles to measure.
        n_servos: Servos on the bus.

    Returns:
        The cycle times [ms], and this process's CPU time (user + system) per cycle over
        them [ms].
    """
    # dynamixel_sdk: loaded only for the servo benchmark
    from motion_graph.bodies.dynamixel import DynamixelBody, parse_servo_config

    with tempfile.TemporaryDirectory(prefix="motion_graph_bench_dxl_") as tmp:
        link = Path(tmp) / "ttyDXL"
        cfg_file = Path(tmp) / "servos.yaml"
        cfg_file.write_text(servo_config_text(str(link), n_servos), encoding="utf-8")
        proc = subprocess.Popen(
            [sys.executable, "-m", "motion_graph.testing.dxl_emulator", "--config",
             str(cfg_file), "--link", str(link)],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
            text=True, start_new_session=True,
        )
        try:
            _wait_for_port(proc, link)
            config = parse_servo_config(cfg_file.read_text(encoding="utf-8"), str(cfg_file))
            body = DynamixelBody(config)
            try:
                body.enable()
                q0 = body.read().q.copy()
                dq = np.zeros(n_servos)
                phase = np.linspace(0.0, math.pi, n_servos)
                out = np.empty(cycles)
                cpu0 = 0.0
                for k in range(-50, cycles):
                    if k == 0:
                        cpu0 = time.process_time()
                    q = q0 + 0.3 * np.sin(0.02 * k + phase)
                    t0 = time.perf_counter()
                    body.read()
                    body.send(q, dq)
                    t1 = time.perf_counter()
                    if k >= 0:
                        out[k] = (t1 - t0) * 1000.0
                cpu_ms = (time.process_time() - cpu0) * 1000.0 / cycles
            finally:
                body.close()
        finally:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGTERM)
            try:
                proc.wait(5.0)
            except subprocess.TimeoutExpired:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(proc.pid, signal.SIGKILL)
                proc.wait(2.0)
            if proc.stderr is not None:
                proc.stderr.close()
    return out, cpu_ms


def block_check_ms(n_servos: int = N_SERVOS, repeats: int = 3000) -> float:
    """What the per-block CRC checks add to parsing one Fast Sync Read reply [ms].

    Both parse the same ``n_servos`` x 8-byte reply in this process: the driver's parser
    (header, every block's CRC and ID), and the same unpacking with only the packet's final
    CRC checked (all the SDK's ``fastSyncReadRx`` checks), by the same table method.
    Medians of ``repeats`` calls each, interleaved.
    """
    from motion_graph.bodies.dynamixel import cycle_packets as cp
    from motion_graph.bodies.dynamixel import protocol as proto

    ids = list(range(1, n_servos + 1))
    reply = proto.fast_sync_read_reply([(0, i, bytes(range(i, i + 8))) for i in ids], n_servos)
    parser = cp.FastReplyParser(ids, 8)
    rows = cp.crc_rows(len(reply) - 2)
    offsets = (len(reply) - 3 - np.arange(len(reply) - 2)) * 256
    table = rows.ravel()

    def final_crc_only() -> bool:
        arr = np.frombuffer(reply, dtype=np.uint8)
        crc = int(np.bitwise_xor.reduce(table.take(offsets + arr[:-2])))
        blocks = arr[cp.REPLY_HEADER :].reshape(n_servos, 12)
        _ = blocks[:, 0], blocks[:, 2:10]
        return crc == reply[-2] | reply[-1] << 8

    assert parser.parse(reply).all_ok and final_crc_only()
    full, final = np.empty(repeats), np.empty(repeats)
    for k in range(repeats):
        t0 = time.perf_counter()
        parser.parse(reply)
        t1 = time.perf_counter()
        final_crc_only()
        t2 = time.perf_counter()
        full[k], final[k] = t1 - t0, t2 - t1
    return max(0.0, float(np.median(full) - np.median(final)) * 1000.0)


def dxl_results(quick: bool = False) -> dict[str, float]:
    """The benchmark's keys (see the module docstring), 20 servos, software only."""
    # dynamixel_sdk: loaded only for the servo benchmark
    from motion_graph.bodies.dynamixel import wire_time_ms

    ms, cpu_ms = cycle_times_ms(300 if quick else 1500)
    return {
        "dxl_cycle_ms_median": float(np.median(ms)),
        "dxl_cpu_ms_per_cycle": float(cpu_ms),
        "dxl_block_check_ms_per_cycle": block_check_ms(repeats=500 if quick else 3000),
        "dxl_wire_ms_1mbps": float(wire_time_ms(N_SERVOS, BAUD)),
    }

"""Command line: ``python -m motion_graph.testing.dxl_emulator --config FILE``.

Emulates the servos of a servo config on a pseudo-terminal, prints the port path (stdout)
and runs until Ctrl-C or SIGTERM; for demos and launch files without servos.
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from collections.abc import Sequence

from motion_graph.bodies.dynamixel.config import load_servo_config
from motion_graph.errors import MotionGraphError
from motion_graph.testing.dxl_emulator.emulator import DxlEmulator


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: emulate the servos of a servo config until Ctrl-C."""
    ap = argparse.ArgumentParser(
        prog="python -m motion_graph.testing.dxl_emulator",
        description="Emulate a DYNAMIXEL Protocol 2.0 bus on a pseudo-terminal. Prints the "
        "port path; point the servo config's bus.port (or the driver) at it.",
    )
    ap.add_argument("--config", required=True, help="servo config YAML (config/servos/*.yaml)")
    ap.add_argument("--link", help="path of the port symlink to create (default: a temp dir)")
    ap.add_argument("--bus-timing", action="store_true", help="delay replies by wire time")
    ap.add_argument("--firmware", type=int, default=48, help="firmware version of the servos")
    args = ap.parse_args(argv)
    try:
        config = load_servo_config(args.config)
    except MotionGraphError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    emu = DxlEmulator.from_config(
        config, firmware=args.firmware, link_path=args.link, bus_timing=args.bus_timing
    )
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    with emu:
        print(emu.port, flush=True)
        models = ", ".join(sorted({j.model for j in config.joints}))
        print(
            f"emulating {len(config.joints)} servos ({models}) at {config.bus.baud_rate} bit/s "
            f"on {emu.pty_path}; Ctrl-C to stop",
            file=sys.stderr,
            flush=True,
        )
        try:
            while not stop.wait(0.5):
                pass
        except KeyboardInterrupt:
            pass
    return 0

"""Stop ``run_node`` with a signal at random moments, many times in one process (a child).

    python test/_run_node_signals.py ITERATIONS SEED

Each iteration runs :func:`motion_graph.ros.entry.run_node` with a plain node that has no
timer (nothing but the signal can wake its executor), and a thread sends SIGINT or SIGTERM
(in turn) to the process 0–30 ms after the iteration began: during ``rclpy.init``, the
node's construction or the spin. Prints ``I SIGNAL CODE SECONDS`` per iteration and ``done``
at the end; an iteration that never ends leaves the output short (the caller's timeout).
A signal that came outside ``run_node`` (the thread ran late) is caught here and printed as
``stray``.
"""

from __future__ import annotations

import os
import random
import signal
import sys
import threading
import time


def main(argv: list[str]) -> int:
    from rclpy.node import Node

    from motion_graph.ros.entry import run_node

    iterations, seed = int(argv[0]), int(argv[1])
    rng = random.Random(seed)

    def outside(signum: int, _frame: object) -> None:
        print(f"stray {signal.Signals(signum).name}", flush=True)

    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, outside)
    for i in range(iterations):
        sig = (signal.SIGINT, signal.SIGTERM)[i % 2]
        delay_s = rng.uniform(0.0, 0.03)

        def fire(sig: signal.Signals = sig, delay_s: float = delay_s) -> None:
            time.sleep(delay_s)
            os.kill(os.getpid(), sig)

        t0 = time.monotonic()
        thread = threading.Thread(target=fire, daemon=True)
        thread.start()
        code = run_node("signal_stress", lambda: Node(f"signal_stress_{os.getpid()}"), [])
        took = time.monotonic() - t0
        thread.join()
        print(f"{i} {sig.name} {code} {took:.3f}", flush=True)
    print("done", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

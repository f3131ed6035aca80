"""Benchmark: the motion node's own tick, its memory and its start-up, over DDS.

Each node runs in its own process, as a user runs them (see docs/benchmarks.md):

* ``ros_time_to_active_s``: the motion node with the character (``greet_and_match``,
  ``autostart``, the default parameters) is started :data:`STARTS` times in a row while this
  process plays its body (the character's rest posture on ``/joint_states`` at 50 Hz, as
  ``sim_node`` sends it); each time, from the process start (``Popen``) to its ``active:``
  log line; the median.
* ``ros_tick_us_median`` / ``ros_tick_us_p99``: the last of those nodes runs at 1 kHz while
  ``person_sim`` publishes a person (the ``sweep`` script: 15 REP-155 frames) at 100 Hz.
  The node measures its own ticks (from taking the waiting messages to the last output
  stage, :class:`~motion_graph.control.tick_stats.TickStats`) and reports a median and a
  p99 per one-second window on ``/diagnostics``; the keys are the medians of those over
  the windows after a warm-up. ``ros_tick_missed_fraction``: the deadlines it missed.
* ``ros_rss_mb_motion_node``: that node's resident memory (``VmRSS``) at the end of the
  run, in steady state [MB].
"""

from __future__ import annotations

import contextlib
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from typing import IO

from motion_graph.errors import MotionGraphError
from motion_graph.ros.diagnostics_watch import DiagnosticsWatch

BEHAVIOR = "greet_and_match"
RATE_HZ = 1000.0
PERSON_RATE_HZ = 100.0
STARTS = 5
"""Process starts timed for ``ros_time_to_active_s``."""
ACTIVE_MARK = "]: active: "
"""What the motion node's log says when it became active."""


class NodeBenchError(MotionGraphError):
    """The motion-node benchmark could not run."""


def isolated_env(salt: int) -> dict[str, str]:
    """The environment for the benchmark's processes: a machine-local domain of their own."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(1 + (os.getpid() * 11 + salt) % 200)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.pop("ROS_STATIC_PEERS", None)
    env["PYTHONUNBUFFERED"] = "1"
    env["RCUTILS_LOGGING_BUFFERED_STREAM"] = "0"
    return env


class NodeProcess:
    """A node executable run as ``python -m motion_graph.ros.<module>``; its output kept.

    Args:
        module: The module under ``motion_graph.ros``.
        ros_args: ``-p name:=value`` and the like, after ``--ros-args``.
        env: Environment.
        log: File the output is copied to.
    """

    def __init__(self, module: str, ros_args: Sequence[str], env: dict[str, str],
                 log: Path) -> None:
        self.started_s = time.monotonic()
        self.proc = subprocess.Popen(
            [sys.executable, "-m", f"motion_graph.ros.{module}", "--ros-args", *ros_args],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
            env=env, start_new_session=True, text=True, bufsize=1)
        self.lines: list[tuple[float, str]] = []
        self._log = log.open("w", encoding="utf-8")
        self._cond = threading.Condition()
        self._reader = threading.Thread(target=self._read, args=(self.proc.stdout,),
                                        daemon=True)
        self._reader.start()

    def _read(self, stream: IO[str] | None) -> None:
        if stream is None:
            return
        for line in stream:
            with self._cond:
                self.lines.append((time.monotonic(), line))
                self._log.write(line)
                self._cond.notify_all()

    def wait_for(self, mark: str, timeout_s: float) -> float | None:
        """Time [s, monotonic] of the first output line holding ``mark``; None on timeout."""
        end = time.monotonic() + timeout_s
        with self._cond:
            while True:
                for t, line in self.lines:
                    if mark in line:
                        return t
                left = end - time.monotonic()
                if left <= 0.0 or self.proc.poll() is not None:
                    return None
                self._cond.wait(min(left, 0.2))

    def output(self) -> str:
        """Everything the process printed so far."""
        with self._cond:
            return "".join(line for _, line in self.lines)

    def rss_mb(self) -> float | None:
        """The process's ``VmRSS`` [MB] (None once it is gone)."""
        return rss_mb(self.proc.pid)

    def stop(self, timeout_s: float = 5.0) -> int | None:
        """SIGINT, then SIGKILL after ``timeout_s``; the exit code."""
        if self.proc.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.proc.pid, signal.SIGINT)
            with contextlib.suppress(subprocess.TimeoutExpired):
                self.proc.wait(timeout_s)
        with contextlib.suppress(ProcessLookupError):
            os.killpg(self.proc.pid, signal.SIGKILL)
        code = None
        with contextlib.suppress(subprocess.TimeoutExpired):
            code = self.proc.wait(2.0)
        self._reader.join(1.0)
        self._log.close()
        return code


def rss_mb(pid: int) -> float | None:
    """``VmRSS`` of process ``pid`` [MB]; None when it is gone."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        return None
    return None


def motion_node_args(behavior: str, rate_hz: float, *extra: str) -> list[str]:
    """``--ros-args`` of a self-starting motion node."""
    return ["-p", f"behavior:={behavior}", "-p", f"control_rate:={float(rate_hz)!r}",
            "-p", "autostart:=true", *extra]


def time_to_active(env: dict[str, str], log_dir: Path, starts: int) -> tuple[list[float],
                                                                            NodeProcess]:
    """Start the motion node ``starts`` times; the seconds to active of each, the last node.

    Every node but the last is stopped (SIGINT) before the next starts; the last is left
    running at :data:`RATE_HZ` for the tick measurement.
    """
    times: list[float] = []
    node: NodeProcess | None = None
    for k in range(starts):
        node = NodeProcess("motion_node", motion_node_args(BEHAVIOR, RATE_HZ), env,
                           log_dir / f"motion_node_{k}.log")
        t = node.wait_for(ACTIVE_MARK, 120.0)
        if t is None:
            out = node.output()
            node.stop()
            raise NodeBenchError(f"the motion node did not become active:\n{out[-3000:]}")
        times.append(t - node.started_s)
        if k < starts - 1:
            node.stop()
    assert node is not None
    return times, node


def node_results(quick: bool) -> dict[str, object]:
    """The keys of the ``ros_node`` benchmark (see the module docstring)."""
    env = isolated_env(5)
    saved = {k: os.environ.get(k) for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")}
    os.environ.update({k: env[k] for k in saved})  # the watch joins the same domain
    tmp = tempfile.TemporaryDirectory(prefix="motion_graph_bench_node_")
    log_dir = Path(tmp.name)
    person = NodeProcess("person_sim", ["-p", "script:=sweep", "-p",
                                        f"rate:={PERSON_RATE_HZ!r}"], env,
                         log_dir / "person_sim.log")
    watch = DiagnosticsWatch("motion_graph_bench_node", joint_states=True)
    node = None
    try:
        times, node = time_to_active(env, log_dir, 2 if quick else STARTS)
        windows = 4 if quick else 12
        warmup = 2
        end = time.monotonic() + 2.0 * (windows + warmup) + 10.0
        while len(watch.active()) < windows + warmup and time.monotonic() < end:
            if node.proc.poll() is not None:
                raise NodeBenchError(f"the motion node exited:\n{node.output()[-3000:]}")
            time.sleep(0.2)
        rss = node.rss_mb()
        got = watch.active()[warmup:]
        if not got:
            raise NodeBenchError("no /diagnostics from the active motion node")
    finally:
        watch.close()
        if node is not None:
            node.stop()
        person.stop()
        tmp.cleanup()
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    ticks = sum(int(w["ticks in window"]) for w in got)
    missed = sum(int(w["missed deadlines in window"]) for w in got)
    return {
        "ros_tick_us_median": statistics.median(float(w["tick p50 [us]"]) for w in got),
        "ros_tick_us_p99": statistics.median(float(w["tick p99 [us]"]) for w in got),
        "ros_tick_missed_fraction": missed / max(1, ticks + missed),
        "ros_rss_mb_motion_node": float(rss or 0.0),
        "ros_time_to_active_s": statistics.median(times),
    }


if __name__ == "__main__":  # a quick look: python -m motion_graph.bench.ros_node [--quick]
    import json

    print(json.dumps(node_results("--quick" in sys.argv), indent=2))

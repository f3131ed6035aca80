"""Helpers for the ROS tests: an isolated DDS domain, child processes, a probe node.

Importing this module puts the test process (and every child it starts) into its own
ROS domain (1..200, from the pid) with discovery limited to this machine, so parallel test
runs do not see each other. Children run in their own process group and are always killed
in ``finally`` blocks (see :func:`stop`).
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

DOMAIN_ID = 1 + os.getpid() % 200
os.environ["ROS_DOMAIN_ID"] = str(DOMAIN_ID)
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.pop("ROS_STATIC_PEERS", None)

REPO = Path(__file__).resolve().parents[1]
PY = sys.executable


def child_env() -> dict[str, str]:
    """Environment for child processes: the same isolated domain, unbuffered output."""
    env = dict(os.environ)
    env["PYTHONUNBUFFERED"] = "1"
    env["RCUTILS_LOGGING_BUFFERED_STREAM"] = "0"
    return env


def spawn(args: Sequence[str], log: Path) -> subprocess.Popen[bytes]:
    """Start ``python args...`` in its own session, output into ``log``."""
    fh = log.open("wb")
    try:
        return subprocess.Popen(
            [PY, *args], stdout=fh, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
            env=child_env(), cwd=REPO, start_new_session=True,
        )
    finally:
        fh.close()


def spawn_node(module: str, log: Path, *ros_args: str) -> subprocess.Popen[bytes]:
    """Start ``python -m motion_graph.ros.<module> --ros-args <ros_args>``."""
    return spawn(["-m", f"motion_graph.ros.{module}", "--ros-args", *ros_args], log)


def stop(proc: subprocess.Popen[bytes], timeout_s: float = 5.0) -> int | None:
    """SIGINT the process group, then SIGKILL it if still there; return the exit code."""
    if proc.poll() is None:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGINT)
        with contextlib.suppress(subprocess.TimeoutExpired):
            proc.wait(timeout_s)
    with contextlib.suppress(ProcessLookupError):
        os.killpg(proc.pid, signal.SIGKILL)
    try:
        return proc.wait(2.0)
    except subprocess.TimeoutExpired:
        return None


def pid_gone(pid: int) -> bool:
    """True when no process (not even a zombie) has this pid."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError, IndexError):
        return True
    return state in ("X",)


class Probe:
    """An rclpy node in the test process, in its own context, spun on demand."""

    def __init__(self, name: str = "test_probe") -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions

        self.context = rclpy.Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node(f"{name}_{os.getpid()}", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_for(self, seconds: float) -> None:
        """Process callbacks for ``seconds``."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.02)

    def spin_until(self, cond: Callable[[], bool], timeout_s: float) -> bool:
        """Process callbacks until ``cond()`` holds; False after ``timeout_s``."""
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            if cond():
                return True
            self.executor.spin_once(timeout_sec=0.02)
        return cond()

    def close(self) -> None:
        """Destroy the node and shut the context down."""
        import rclpy

        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def log_text(log: Path) -> str:
    """What a child wrote so far."""
    return log.read_text(errors="replace") if log.exists() else ""


def assert_clean_exit(code: int | None, log: Path) -> None:
    """A child stopped by :func:`stop` exited cleanly: code 0 or -2 (SIGINT), no traceback."""
    text = log_text(log)
    assert code in (0, -2), f"exit code {code}\n{text}"
    assert "Traceback" not in text, text

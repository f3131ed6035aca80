"""Benchmark: latency from a person's TF message to the joint commands computed from it.

Across processes over DDS, at 200 Hz control with no configured delay (see
docs/benchmarks.md for the method and how to read the figures):

* the motion node runs in its own process with ``latency_probe.yaml``: the right hand's
  target is the wrist of person ``bench``, passed through unchanged (no sample-and-hold, no
  clamping), re-planned over the shortest time (50 ms);
* this process publishes ``world -> r_wrist_bench`` on ``/tf`` and listens to
  ``/joint_commands``. Once the commanded hand has settled, the wrist jumps to the other of
  two points (13 cm apart, alternately), at a random phase of the control period, more than
  ``max_sample_gap_s`` after the previous jump (so each jump is a step, not a velocity).

For each jump, from the commands received after it (hand positions by forward kinematics of
the commanded joints, projected on the jump direction):

* ``first motion``: the first command whose hand has moved toward the new wrist (> 0.05 mm);
* ``latency``: the command *computed from* the jump: the one just before the first motion.
  The engine starts a new minimum-jerk plan at rest in the tick that takes the new target
  (the commanded path is C2), so that tick's command equals the previous one, and the hand
  moves from the next tick on (test/test_bench_ros_latency.py checks this on the engine).
  A sample counts only when the two commands are consecutive ticks (header stamps less than
  1.5 periods apart, so none was lost in between) and the tick's header stamp is not
  earlier than the TF message's stamp (causal); the others are counted as rejected.

Both are receive times in this process minus the send time of the TF message, on the system
clock: the receive time is the middleware's reception timestamp of the command (DDS
``reception_timestamp``), not the moment this process's Python callback ran, which a busy
machine delays by up to several ms (measured: 0.25-3.8 ms) and which is this observer's
cost, not the motion node's. The send time is taken just before the publish call.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from motion_graph.errors import MotionGraphError
from motion_graph.geometry import Pose

PROBE_BEHAVIOR = Path(__file__).with_name("latency_probe.yaml")
PERSON_FRAME = "r_wrist_bench"
POINT_A = np.array([0.35, -0.26, 1.20])
POINT_B = np.array([0.37, -0.14, 1.25])
"""Two wrist positions in front of the character's right shoulder, in reach [m]."""
MOVED_M = 5e-5
"""A commanded hand displaced this far toward the new wrist has moved [m]."""
SETTLED_M = 5e-6
"""The hand is settled when the last 20 commands span less than this [m]."""
GAP_S = 0.55
"""Least time between jumps [s] (above the engine's ``max_sample_gap_s``, 0.5 s)."""


class BenchError(MotionGraphError):
    """The ROS latency benchmark could not run."""


@dataclass
class LatencyResult:
    """What the benchmark measured.

    Attributes:
        latency_ms: Per jump: TF sent -> command computed from it received [ms].
        first_motion_ms: Per jump: TF sent -> first command whose hand moved received [ms].
        rejected: Jumps whose commands were not consecutive ticks, or not causal.
        missed: Jumps with no moving command within 1 s.
        rate_hz: Control rate.
    """

    latency_ms: list[float] = field(default_factory=list)
    first_motion_ms: list[float] = field(default_factory=list)
    rejected: int = 0
    missed: int = 0
    rate_hz: float = 200.0


@dataclass
class _Command:
    recv_ns: int
    stamp_s: float
    q: np.ndarray


class _Commands:
    """``/joint_commands`` as they arrive (filled from the observer's spin thread)."""

    def __init__(self, joint_order: tuple[str, ...]) -> None:
        self.order = joint_order
        self.rows: list[_Command] = []
        self._index: dict[tuple[str, ...], list[int]] = {}

    def __call__(self, msg: Any, recv_ns: int) -> None:
        names = tuple(msg.name)
        idx = self._index.get(names)
        if idx is None:
            pos = {n: i for i, n in enumerate(names)}
            idx = [pos[n] for n in self.order]
            self._index[names] = idx
        q = np.asarray(msg.position, dtype=float)[idx]
        stamp = float(msg.header.stamp.sec) + 1e-9 * float(msg.header.stamp.nanosec)
        self.rows.append(_Command(recv_ns, stamp, q))


def _spawn_motion_node(rate_hz: float, log: Path) -> subprocess.Popen[bytes]:
    env = dict(os.environ)
    env["PYTHONUNBUFFERED"] = "1"
    with log.open("wb") as fh:
        return subprocess.Popen(
            [sys.executable, "-m", "motion_graph.ros.motion_node", "--ros-args",
             "-p", f"behavior:={PROBE_BEHAVIOR}", "-p", f"control_rate:={float(rate_hz)!r}",
             "-p", "autostart:=true",
             "-p", "require_measured_posture:=false"],  # no body: nothing measures joints
            stdout=fh, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=env,
            start_new_session=True,
        )


def _stop(proc: subprocess.Popen[bytes]) -> None:
    if proc.poll() is None:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGINT)
        with contextlib.suppress(subprocess.TimeoutExpired):
            proc.wait(5.0)
    with contextlib.suppress(ProcessLookupError):
        os.killpg(proc.pid, signal.SIGKILL)
    with contextlib.suppress(subprocess.TimeoutExpired):
        proc.wait(2.0)


def _isolated_env() -> dict[str, str | None]:
    """Put this process (and its children) in a machine-local domain; return what was set."""
    keys = ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")
    saved = {k: os.environ.get(k) for k in keys}
    os.environ["ROS_DOMAIN_ID"] = str(1 + (os.getpid() * 7 + 3) % 200)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    return saved


def _restore_env(saved: dict[str, str | None]) -> None:
    for k, v in saved.items():
        if v is None:
            os.environ.pop(k, None)
        else:
            os.environ[k] = v


def measure_ros_latency(samples: int = 60, rate_hz: float = 200.0,
                        startup_timeout_s: float = 60.0, seed: int = 1) -> LatencyResult:
    """Run the benchmark (see the module docstring); takes about ``0.7 * samples + 6`` s.

    Raises:
        BenchError: ROS is not available, or the motion node did not start.
    """
    try:
        # ROS is optional: loaded only for the ROS runs
        from motion_graph.ros.observer import Observer
    except ImportError as exc:
        raise BenchError(f"the ROS benchmark needs rclpy and tf2_msgs: {exc}") from exc
    from motion_graph.demo.runner import load_character

    robot, part_map = load_character()
    hand = robot.frame_id(part_map.part("right_hand").frame)
    commands = _Commands(tuple(robot.joint_names))
    rng = np.random.default_rng(seed)
    period_ns = round(1e9 / rate_hz)
    result = LatencyResult(rate_hz=rate_hz)
    saved = _isolated_env()
    tmp = tempfile.TemporaryDirectory(prefix="motion_graph_bench_")
    log = Path(tmp.name) / "motion_node.log"
    proc = _spawn_motion_node(rate_hz, log)
    obs = None
    try:
        obs = Observer("motion_graph_bench", tf=False, joint_states=False,
                       on_joint_commands=commands)

        def fk(q: np.ndarray) -> np.ndarray:
            return np.asarray(robot.frame_pose(q, hand)[0])

        def send(p: np.ndarray) -> tuple[int, float]:
            t_ns = time.time_ns()
            stamp = obs.send_transform("world", PERSON_FRAME, Pose(p.copy(), np.eye(3)))
            return t_ns, stamp

        def alive() -> None:
            if proc.poll() is not None:
                raise BenchError(f"the motion node exited ({proc.returncode}):\n"
                                 f"{log.read_text(errors='replace')[-2000:]}")

        deadline = time.monotonic() + startup_timeout_s
        while len(commands.rows) < 20:
            alive()
            if time.monotonic() > deadline:
                raise BenchError("no /joint_commands from the motion node in "
                                 f"{startup_timeout_s:g} s:\n{log.read_text(errors='replace')}")
            time.sleep(0.05)
        current = POINT_A
        last_send_s = 0.0

        def settle(target: np.ndarray, timeout_s: float) -> bool:
            nonlocal last_send_s
            end = time.monotonic() + timeout_s
            while time.monotonic() < end:
                alive()
                if time.monotonic() - last_send_s > 1.0:  # keep the person fresh
                    send(target)
                    last_send_s = time.monotonic()
                rows = commands.rows[-20:]
                if len(rows) == 20 and time.monotonic() - last_jump_s > GAP_S:
                    ps = np.array([fk(r.q) for r in rows])
                    span = float(np.max(np.ptp(ps, axis=0)))
                    if span < SETTLED_M and np.linalg.norm(ps[-1] - target) < 0.005:
                        return True
                time.sleep(0.02)
            return False

        last_jump_s = 0.0
        send(current)
        last_send_s = time.monotonic()
        if not settle(current, 10.0):
            raise BenchError("the commanded hand did not settle at the first wrist position")
        for _ in range(samples):
            target = POINT_B if current is POINT_A else POINT_A
            if not settle(current, 5.0):
                result.missed += 1
                current = target
                continue
            n_before = len(commands.rows)
            p_ref = fk(commands.rows[-1].q)
            time.sleep(float(rng.uniform(0.0, period_ns * 1e-9)))  # random tick phase
            t_send, stamp_send = send(target)
            last_send_s = last_jump_s = time.monotonic()
            u = (target - p_ref) / float(np.linalg.norm(target - p_ref))
            sample = _wait_first_motion(commands, n_before, t_send, p_ref, u, fk, 1.0)
            current = target
            if sample is None:
                result.missed += 1
                continue
            m = sample
            rows = commands.rows
            result.first_motion_ms.append((rows[m].recv_ns - t_send) * 1e-6)
            j = m - 1
            consecutive = rows[m].stamp_s - rows[j].stamp_s < 1.5 * period_ns * 1e-9
            if not consecutive or rows[j].stamp_s < stamp_send:
                result.rejected += 1
                continue
            result.latency_ms.append((rows[j].recv_ns - t_send) * 1e-6)
    finally:
        if obs is not None:
            obs.close()
        _stop(proc)
        tmp.cleanup()
        _restore_env(saved)
    return result


def _wait_first_motion(commands: _Commands, start: int, t_send_ns: int, p_ref: np.ndarray,
                       u: np.ndarray, fk: Any, timeout_s: float) -> int | None:
    """Index of the first command received after the send whose hand moved along ``u``."""
    end = time.monotonic() + timeout_s
    k = start
    while time.monotonic() < end:
        rows = commands.rows
        while k < len(rows):
            r = rows[k]
            if r.recv_ns > t_send_ns:
                moved = float(np.dot(fk(r.q) - p_ref, u))
                if moved > MOVED_M:
                    return k
            k += 1
        time.sleep(0.002)
    return None


def ros_results(quick: bool) -> dict[str, object]:
    """The ``ros`` benchmark's keys for ``motion-graph bench``."""
    res = measure_ros_latency(samples=15 if quick else 60)
    if not res.latency_ms:
        raise BenchError(f"no latency samples ({res.rejected} rejected, {res.missed} missed)")
    lat = np.array(res.latency_ms)
    first = np.array(res.first_motion_ms)
    return {
        "ros_latency_ms_median": float(np.median(lat)),
        "ros_latency_ms_p99": float(np.percentile(lat, 99)),
        "ros_first_motion_ms_median": float(np.median(first)),
        "ros_latency_samples": len(lat),
        "ros_latency_rejected": res.rejected + res.missed,
    }


if __name__ == "__main__":  # a quick look: python -m motion_graph.bench.ros_latency [N]
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 20
    r = measure_ros_latency(samples=n)
    print(f"latency ms: {np.round(r.latency_ms, 2).tolist()}")
    print(f"first motion ms: {np.round(r.first_motion_ms, 2).tolist()}")
    print(f"rejected {r.rejected}, missed {r.missed}")

"""Benchmark: how many characters (sim_node + motion node each) this machine runs over DDS.

``ros_characters_at_100hz``: the largest N for which N characters, each started as a user
starts one (``motion-graph launch sim.launch.yaml namespace:=cK``, the first with the
scripted person, the others ``person:=none``; MuJoCo body, ``greet_and_match`` at 100 Hz),
all keep their deadlines: every motion node misses at most 1 % of them over
:data:`TRIAL_S` seconds after a warm-up (its own ``/diagnostics``). N is tried 1, 2, 3, ...
until one fails twice in a row (a burst on the host can fail a single trial), each trial with
fresh processes. ``ros_characters_missed_by_n``: the worst node's missed fraction at each N.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from motion_graph.bench.ros_node import NodeBenchError, isolated_env
from motion_graph.ros.diagnostics_watch import DiagnosticsWatch

RATE_HZ = 100.0
MAX_MISSED = 0.01
TRIAL_S = 10.0
WARMUP_WINDOWS = 2
MAX_CHARACTERS = 12


class _Launch:
    """One ``motion-graph launch`` process (its output in a file)."""

    def __init__(self, args: list[str], env: dict[str, str], log: Path) -> None:
        self.log = log
        fh = log.open("wb")
        try:
            self.proc = subprocess.Popen(
                [sys.executable, "-m", "motion_graph.cli", "launch", "sim.launch.yaml", *args],
                stdout=fh, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=env,
                start_new_session=True)
        finally:
            fh.close()

    def stop(self) -> None:
        """SIGINT (the launcher stops its nodes), then SIGKILL."""
        if self.proc.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.proc.pid, signal.SIGINT)
            with contextlib.suppress(subprocess.TimeoutExpired):
                self.proc.wait(20.0)
        with contextlib.suppress(ProcessLookupError):
            os.killpg(self.proc.pid, signal.SIGKILL)
        with contextlib.suppress(subprocess.TimeoutExpired):
            self.proc.wait(5.0)


def trial(n: int, duration_s: float = TRIAL_S, body: str = "mujoco") -> float:
    """Run ``n`` characters; the largest missed-deadline fraction of their motion nodes.

    Raises:
        NodeBenchError: A character did not come up.
    """
    env = isolated_env(17 + n)
    keys = ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")
    with tempfile.TemporaryDirectory(prefix="motion_graph_bench_chars_") as tmp:
        saved = {k: os.environ.get(k) for k in keys}
        os.environ.update({k: env[k] for k in keys})  # the watch joins their domain
        watch = DiagnosticsWatch("motion_graph_bench_chars")
        launches: list[_Launch] = []
        try:
            for k in range(1, n + 1):
                args = [f"namespace:=c{k}", f"body:={body}", f"rate:={RATE_HZ!r}",
                        "behavior:=greet_and_match"]
                if k > 1:
                    args.append("person:=none")
                launches.append(_Launch(args, env, Path(tmp) / f"c{k}.log"))
            names = [f"c{k}/motion_graph" for k in range(1, n + 1)]
            deadline = time.monotonic() + 60.0 + 15.0 * n
            while not all(len(watch.active(m)) > WARMUP_WINDOWS for m in names):
                if time.monotonic() > deadline or any(
                        la.proc.poll() is not None for la in launches):
                    late = [m for m in names if len(watch.active(m)) <= WARMUP_WINDOWS]
                    logs = "\n".join(la.log.read_text(errors="replace")[-1500:]
                                     for la in launches)
                    raise NodeBenchError(f"{n} characters: {late} did not come up\n{logs}")
                time.sleep(0.5)
            seen = {m: len(watch.active(m)) for m in names}
            time.sleep(duration_s)
            worst = 0.0
            for m in names:
                windows = watch.active(m)[seen[m]:]
                ticks = sum(int(w["ticks in window"]) for w in windows)
                missed = sum(int(w["missed deadlines in window"]) for w in windows)
                if ticks < 0.5 * RATE_HZ * duration_s:  # starved: counts as failing
                    missed = max(missed, ticks)
                worst = max(worst, missed / max(1, ticks + missed))
            return worst
        finally:
            for la in reversed(launches):
                la.stop()
            watch.close()
            for key, value in saved.items():
                if value is None:
                    os.environ.pop(key, None)
                else:
                    os.environ[key] = value


def characters_at_100hz(quick: bool) -> tuple[int, dict[int, float]]:
    """Largest N whose worst motion node missed at most 1 %; the worst fraction per N."""
    duration = 4.0 if quick else TRIAL_S
    limit = 2 if quick else MAX_CHARACTERS
    tried: dict[int, float] = {}
    good = 0
    for n in range(1, limit + 1):
        tried[n] = trial(n, duration)
        if tried[n] > MAX_MISSED:
            tried[n] = min(tried[n], trial(n, duration))  # once more: a burst on the host
        if tried[n] > MAX_MISSED:
            break
        good = n
    return good, tried


def characters_results(quick: bool) -> dict[str, object]:
    """The keys of the ``ros_characters`` benchmark."""
    n, tried = characters_at_100hz(quick)
    return {"ros_characters_at_100hz": n,
            "ros_characters_missed_by_n": {str(k): v for k, v in sorted(tried.items())}}


if __name__ == "__main__":  # python -m motion_graph.bench.ros_characters [--quick]
    import json

    print(json.dumps(characters_results("--quick" in sys.argv), indent=2))

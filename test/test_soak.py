"""Soak: the simulated demo for 10 minutes, checking memory, deadlines and logs.

``sim_node`` (MuJoCo body), ``person_sim`` and the motion node (``greet_and_match`` at
100 Hz, the demo's settings) run through :class:`~motion_graph.testing.SimWorld`, each in
its own process. The person plays the demo script in a loop (arrives, offers a hand, leaves:
23.5 s) and is dragged around at random (seeded) on top of it: every 1-4 s the right wrist,
the head, or both are moved to a random point, or released to the script.

Checked, over ``MOTION_GRAPH_SOAK_S`` seconds (default 600):

* memory: every process's RSS (``VmRSS`` of ``/proc/<pid>/status``), sampled every 2 s, grows
  by less than 20 MB from the end of the warm-up to the end (each the median of 5 samples).
  The warm-up is min(60 s, a quarter of the run): two loops of the person's script, so every
  state, both the person-present and person-absent paths, the DDS history queues and
  Python's allocator pools have all been through once before the baseline is taken;
* deadlines (the motion node's ``/diagnostics``, one window per second): no window with more
  than 5 missed deadlines (a burst: see ``BURST_MISSED``), and at most 1 % missed in total;
* logs: no ``[ERROR]`` and no ``Traceback`` in any node's output, no failed tick and no
  second spent holding for ``/joint_states`` (``/diagnostics``);
* the behaviour keeps working: it enters ``match`` again after the warm-up.

The summary (``summary.json``), a plot of RSS and missed deadlines over time
(``soak.png``) and the nodes' logs go to ``out/soak/``. Run with ``./dev soak``.
"""

from __future__ import annotations

import json
import os
import random
import re
import statistics
import time
from pathlib import Path
from typing import Any

import pytest

pytest.importorskip("rclpy")
pytest.importorskip("mujoco")

from _ros_helpers import REPO, Probe

from motion_graph.bench.ros_node import rss_mb

pytestmark = [pytest.mark.slow, pytest.mark.ros]

DURATION_S = float(os.environ.get("MOTION_GRAPH_SOAK_S", "600"))
"""How long the world runs once it is up [s]."""
WARMUP_S = min(60.0, DURATION_S / 4)
SEED = 8
SAMPLE_PERIOD_S = 2.0
RSS_GROWTH_MAX_MB = 20.0
BURST_MISSED = 5
"""Most missed deadlines allowed in one 1 s diagnostics window. A missed deadline is a tick
that starts more than 1.5 periods (15 ms at 100 Hz) after the previous one; scattered ones
come from the scheduler on a busy machine. More than 5 in one second means the loop stalled
for at least ~30 ms in total within that second (6 ticks each >= 5 ms late), or repeatedly:
a garbage collection of a grown heap, a blocked executor, work that grows with the run time.
That is the signature of the faults a soak looks for, and it is far below the 0.5 s without
commands after which ``sim_node`` holds the body (``command_timeout_s``)."""
MISSED_MAX_FRACTION = 0.01
RATE_HZ = 100.0
OUT = REPO / "out" / "soak"
_LOG_BAD = re.compile(r"\[ERROR\]|Traceback")
# The person's reachable region and where a dragged wrist or head may go, world frame [m].
WRIST_BOX = ((0.25, 0.75), (-0.55, 0.25), (0.85, 1.5))
HEAD_BOX = ((0.7, 1.4), (-0.5, 0.5), (1.45, 1.75))


def _children(root: int) -> dict[int, str]:
    """Every descendant of process ``root``: pid -> the ``motion_graph.ros`` module it runs."""
    parent: dict[int, int] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                stat = Path(f"/proc/{entry}/stat").read_text()
                parent[int(entry)] = int(stat.rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
    found: dict[int, str] = {}
    todo = [root]
    while todo:
        p = todo.pop()
        for pid, ppid in parent.items():
            if ppid == p and pid not in found:
                try:
                    argv = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
                except OSError:
                    continue
                words = [a.decode(errors="replace") for a in argv if a]
                module = next((w for w in words if w.startswith("motion_graph.")), None)
                found[pid] = module.rsplit(".", 1)[-1] if module else f"pid {pid}"
                todo.append(pid)
    return found


def _random_point(rng: random.Random, box: tuple[tuple[float, float], ...]) -> list[float]:
    return [rng.uniform(lo, hi) for lo, hi in box]


def _move_person(world: Any, rng: random.Random) -> str:
    """One random action on the person; its name."""
    action = rng.choice(("release", "wrist", "head", "both", "wrist"))
    if action == "release":
        world.release_person()
    if action in ("wrist", "both"):
        world.move_person("r_wrist", _random_point(rng, WRIST_BOX))
    if action in ("head", "both"):
        world.move_person("head", _random_point(rng, HEAD_BOX))
    if action == "wrist":
        world.release_person("head")
    if action == "head":
        world.release_person("r_wrist")
    return action


class _Diagnostics:
    """The motion node's /diagnostics windows: (receive time [s], values)."""

    def __init__(self, probe: Probe) -> None:
        from diagnostic_msgs.msg import DiagnosticArray

        from motion_graph.ros import qos

        self.windows: list[tuple[float, dict[str, str]]] = []
        probe.node.create_subscription(DiagnosticArray, "/diagnostics", self._on, qos.EVENTS)

    def _on(self, msg: Any) -> None:
        for s in msg.status:
            if "motion engine" in s.name:
                self.windows.append((time.monotonic(), {kv.key: kv.value for kv in s.values}))


def _median_rss(samples: list[tuple[float, float]], t_s: float, n: int = 5) -> float:
    """Median of the ``n`` samples nearest to ``t_s`` (at or after it when possible)."""
    after = [r for t, r in samples if t >= t_s][:n]
    return statistics.median(after if len(after) == n else [r for _, r in samples][-n:])


def _plot(path: Path, rss: dict[str, list[tuple[float, float]]],
          windows: list[tuple[float, int]], warmup_s: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(10, 7), sharex=True)
    for name, s in sorted(rss.items()):
        ax1.plot([t for t, _ in s], [r for _, r in s], label=name)
    ax1.axvline(warmup_s, color="grey", ls="--", label="end of warm-up")
    ax1.set_ylabel("RSS [MB]")
    ax1.legend(loc="best", fontsize=8)
    ax2.bar([t for t, _ in windows], [m for _, m in windows], width=1.0, color="tab:red")
    ax2.axhline(BURST_MISSED, color="grey", ls="--", label=f"burst limit ({BURST_MISSED}/s)")
    ax2.set_ylabel("missed deadlines per 1 s")
    ax2.set_xlabel("time since start [s]")
    ax2.legend(loc="best", fontsize=8)
    fig.suptitle("soak: memory and deadlines (sim_node, person_sim, motion node)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def test_soak_demo() -> None:
    from motion_graph.testing.sim_world import SimWorld

    OUT.mkdir(parents=True, exist_ok=True)
    logs = OUT / "logs"
    rng = random.Random(SEED)
    load_start = os.getloadavg()
    probe = Probe("soak_probe")
    rss: dict[str, list[tuple[float, float]]] = {}
    actions: dict[str, int] = {}
    try:
        diags = _Diagnostics(probe)
        world = SimWorld("greet_and_match", logs, body="mujoco", person="demo",
                         person_loop=True, rate_hz=RATE_HZ, startup_timeout_s=120.0)
        try:
            procs = _children(os.getpid())
            assert {"sim_node", "person_sim", "motion_node"} <= set(procs.values()), procs
            t0 = time.monotonic()
            next_sample = t0
            next_move = t0 + rng.uniform(1.0, 4.0)
            while (now := time.monotonic()) < t0 + DURATION_S:
                if now >= next_sample:
                    next_sample += SAMPLE_PERIOD_S
                    for pid, name in procs.items():
                        mb = rss_mb(pid)
                        assert mb is not None, f"{name} (pid {pid}) died\n{world.report()}"
                        rss.setdefault(name, []).append((now - t0, mb))
                if now >= next_move:
                    a = _move_person(world, rng)
                    actions[a] = actions.get(a, 0) + 1
                    next_move = now + rng.uniform(1.0, 4.0)
                probe.spin_for(0.1)
            duration = time.monotonic() - t0
            matches_after_warmup = sum(
                1 for c in world.observer.states if c.state == "match" and c.t_s > t0 + WARMUP_S)
            report = world.report()
        finally:
            world.close()
    finally:
        probe.close()
    log_text = {p.stem: p.read_text(errors="replace") for p in sorted(logs.glob("*.log"))}
    bad_lines = {n: [ln for ln in t.splitlines() if _LOG_BAD.search(ln)][:5]
                 for n, t in log_text.items()}
    bad_lines = {n: v for n, v in bad_lines.items() if v}

    active = [(t - t0, w) for t, w in diags.windows if w.get("lifecycle") == "active" and t >= t0]
    per_window = [(t, int(w["missed deadlines in window"])) for t, w in active]
    ticks = sum(int(w["ticks in window"]) for _, w in active)
    missed = sum(m for _, m in per_window)
    bursts = [(round(t, 1), m) for t, m in per_window if m > BURST_MISSED]
    tick_errors = int(active[-1][1]["tick errors total"]) if active else None
    holding = sum(1 for _, w in active if w.get("holding (no /joint_states)") == "True")
    growth = {n: _median_rss(s, s[-1][0] - 4 * SAMPLE_PERIOD_S) - _median_rss(s, WARMUP_S)
              for n, s in rss.items()}
    summary = {
        "duration_s": round(duration, 1),
        "warmup_s": WARMUP_S,
        "seed": SEED,
        "control_rate_hz": RATE_HZ,
        "cpus": os.cpu_count(),
        "load_average_1_5_15_start": [round(x, 2) for x in load_start],
        "load_average_1_5_15_end": [round(x, 2) for x in os.getloadavg()],
        "rss_mb": {n: {"start": round(s[0][1], 1),
                       "after_warmup": round(_median_rss(s, WARMUP_S), 1),
                       "end": round(_median_rss(s, s[-1][0] - 4 * SAMPLE_PERIOD_S), 1),
                       "max": round(max(r for _, r in s), 1),
                       "growth_after_warmup": round(growth[n], 2)} for n, s in rss.items()},
        "diagnostics_windows": len(active),
        "ticks": ticks,
        "missed_deadlines": missed,
        "missed_fraction": round(missed / ticks, 5) if ticks else None,
        "max_missed_in_a_window": max((m for _, m in per_window), default=0),
        "burst_windows": bursts,
        # what those windows' ticks did: long ticks (work, preemption inside a tick) or
        # late starts (the thread woke late: the CPU or the GIL was taken)
        "burst_windows_ticks": [{k: w.get(k) for k in (
            "ticks in window", "tick p99 [us]", "tick max [us]", "start lateness max [us]")}
            for t, w in active if int(w["missed deadlines in window"]) > BURST_MISSED],
        "tick_errors": tick_errors,
        "windows_holding_for_joint_states": holding,
        "match_entered_after_warmup": matches_after_warmup,
        "person_actions": actions,
        "log_error_lines": bad_lines,
    }
    (OUT / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    _plot(OUT / "soak.png", rss, per_window, WARMUP_S)
    text = json.dumps(summary, indent=1)
    print(text)

    assert duration >= DURATION_S - 1.0
    # The node stayed active and reported throughout (1 window per second).
    windows_after_start = [w for t, w in diags.windows if t >= t0]
    assert all(w.get("lifecycle") == "active" for w in windows_after_start), report
    assert len(active) >= 0.9 * duration, (len(active), report)
    for name, g in growth.items():
        assert g < RSS_GROWTH_MAX_MB, f"{name} grew {g:.1f} MB\n{text}"
    assert tick_errors == 0 and holding == 0, text
    assert not bursts, text
    assert missed <= MISSED_MAX_FRACTION * ticks, text
    assert not bad_lines, text
    assert matches_after_warmup >= 1, f"{text}\n{report}"

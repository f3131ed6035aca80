"""Scaling benchmarks: tick time against the number of joints, characters per process.

* ``tick_us_by_dof``: the core tick benchmark (:func:`motion_graph.bench.core.tick_times_us`,
  three parts re-planning every tick) on the generated humanoids of
  :mod:`motion_graph.bench.models` (18, 30, 48, 60 DoF).
* ``characters_at_100hz``: the largest number N of characters one process runs at 100 Hz,
  each with its own engine (its own target graph, state machine, trajectories and IK) on
  the 18-DoF character, all following the same moving person, with at most 1 % missed
  deadlines over the trial. N comes from the 99th percentile of a period's work, measured at
  N = 1, 2, 4, ... and interpolated, then confirmed by a trial (:func:`characters_at_100hz`).

``python -m motion_graph.bench.scale [--quick] [--plots DIR]`` prints the keys as JSON and
writes the plots (``tick_vs_dof.png``, ``missed_vs_characters.png``) into ``DIR``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from motion_graph.behavior import load_behavior
from motion_graph.bench import core
from motion_graph.bench.models import SIZES, load_humanoid
from motion_graph.control.loop import set_fifo_priority
from motion_graph.demo.runner import load_character
from motion_graph.engine import MotionEngine
from motion_graph.graph import StampedPose
from motion_graph.sim.person import sweeping_hand

Results = dict[str, object]

RATE_HZ = 100.0
MAX_MISSED = 0.01
"""Largest allowed fraction of missed deadlines."""
MAX_CHARACTERS = 512
PRIORITY = 30
"""``SCHED_FIFO`` priority of the characters' loop: below the motion node's default (50)."""


def tick_us_by_dof(quick: bool) -> dict[int, float]:
    """Median tick time [µs] per model size (DoF), medians over repeats."""
    out: dict[int, float] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for dof in sorted(SIZES):
            character = load_humanoid(dof, Path(tmp))
            meds = [
                float(np.median(core.tick_times_us(400 if quick else 2000, character=character)))
                for _ in range(1 if quick else 3)
            ]
            out[dof] = float(np.median(meds))
    return out


def _run(n: int, duration_s: float, rate_hz: float, stop_early: bool) -> tuple[list[float], int]:
    """Tick ``n`` engines every period for ``duration_s``: each period's work [s], missed.

    Each period ticks every engine once; a period whose work ends after its deadline is
    missed, and the next period then starts at once (no catching up). With ``stop_early`` it
    stops once more than :data:`MAX_MISSED` of the periods have been missed.
    """
    robot, part_map = load_character()
    spec = load_behavior(core.THREE_PARTS)
    engines = [MotionEngine(spec, robot, part_map) for _ in range(n)]
    for engine in engines:
        engine.reset(part_map.rest_q, 0.0)
    person = sweeping_hand(start_s=0.5, sweeps=200)
    period = 1.0 / rate_hz
    n_periods = max(1, round(duration_s * rate_hz))
    allowed = math.floor(MAX_MISSED * n_periods)
    warmup = 20
    missed = 0
    work: list[float] = []
    clock = time.perf_counter
    start = clock()
    for k in range(-warmup, n_periods):
        t = (k + warmup) * period
        parts = {name: StampedPose(p, t) for name, p in person.parts(t).items()}
        began = clock()
        for engine in engines:
            engine.inputs.people[person.person_id] = parts
            engine.tick(t, period)
        now = clock()
        if k >= 0:
            work.append(now - began)
        deadline = start + period
        if now > deadline:
            if k >= 0:
                missed += 1
                if stop_early and missed > allowed:
                    break
            start = now
        else:
            time.sleep(deadline - now)
            start = deadline
    return work, missed


def missed_fraction(n: int, duration_s: float, rate_hz: float = RATE_HZ) -> float:
    """Run ``n`` characters at ``rate_hz`` for ``duration_s``; fraction of missed deadlines.

    Stops early (and returns the fraction so far, > :data:`MAX_MISSED`) once the trial
    cannot pass any more.
    """
    work, missed = _run(n, duration_s, rate_hz, stop_early=True)
    return missed / max(1, len(work))


def work_p99_s(n: int, duration_s: float, rate_hz: float = RATE_HZ) -> float:
    """The 99th percentile of one period's work with ``n`` characters [s]."""
    work, _ = _run(n, duration_s, rate_hz, stop_early=False)
    return float(np.percentile(work, 100.0 * (1.0 - MAX_MISSED)))


def characters_at_100hz(quick: bool) -> tuple[int, dict[int, float]]:
    """Largest N with at most 1 % missed deadlines, and the missed fraction of each N tried.

    A period misses its deadline when its work (every engine's tick) takes longer than the
    period, so at most 1 % missed means: the 99th percentile of the period's work fits the
    period. Measuring that percentile is far steadier than counting misses, which bursts on
    the host decide: a pass/fail search on misses gave 11, 44 and 100 within ten minutes on
    one idle machine (its first guess and a 150 s budget decided where it stopped). The
    percentile does not grow in proportion to N: once the engines' data outgrow the caches
    each tick costs several times a lone engine's. So N is found in two steps:

    1. calibrate: the p99 of the period's work (a run of 3 s; 1 s with ``quick``) at
       N = 1, 2, 4, ... until it exceeds the period, then bisected until the N below and
       above the period are within 10 % of each other; N* is where the line between them
       meets the period;
    2. confirm: N* runs for 10 s (2 s with ``quick``); while it misses more than 1 % (tried
       twice: a burst can fail one trial), N* goes down by 5 % (at least 1), at most 6 times.
    """
    period = 1.0 / RATE_HZ
    calib_s, duration = (1.0, 2.0) if quick else (3.0, 10.0)
    lo_n, lo_p = 0, 0.0
    n = 1
    while True:
        p = work_p99_s(n, calib_s)
        if p > period or n >= MAX_CHARACTERS:
            break
        lo_n, lo_p = n, p
        n = min(MAX_CHARACTERS, 2 * n)
    hi_n, hi_p = n, p
    while hi_p > period and hi_n - lo_n > max(1, lo_n // 10):
        mid = (lo_n + hi_n) // 2
        p = work_p99_s(mid, calib_s)
        if p > period:
            hi_n, hi_p = mid, p
        else:
            lo_n, lo_p = mid, p
    # (hi_p <= period only when even MAX_CHARACTERS fit)
    n = max(1, hi_n if hi_p <= period
            else int(lo_n + (period - lo_p) / (hi_p - lo_p) * (hi_n - lo_n)))
    tried: dict[int, float] = {}
    for _ in range(7):
        tried[n] = missed_fraction(n, duration)
        if tried[n] > MAX_MISSED:
            tried[n] = min(tried[n], missed_fraction(n, duration))
        if tried[n] <= MAX_MISSED:
            return n, tried
        if n == 1:
            break
        n = max(1, min(n - 1, int(0.95 * n)))
    return 0, tried


def scale_results(quick: bool) -> tuple[Results, dict[int, float]]:
    """The scaling keys, and the missed-deadline fraction of every N tried (for the plot).

    The characters run at ``SCHED_FIFO`` :data:`PRIORITY` when the process may (as the motion
    node's control thread does), so the figure is this machine's capacity, not what other
    processes leave of it at the moment; ``characters_realtime`` says whether it did.
    """
    by_dof = tick_us_by_dof(quick)
    realtime = set_fifo_priority(PRIORITY) == ""
    try:
        n, tried = characters_at_100hz(quick)
    finally:
        if realtime:
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    results: Results = {
        "tick_us_by_dof": {str(k): v for k, v in by_dof.items()},
        "characters_at_100hz": n,
        "characters_realtime": realtime,
    }
    return results, tried


def write_plots(results: Results, tried: dict[int, float], out_dir: Path) -> list[Path]:
    """Write ``tick_vs_dof.png`` and ``missed_vs_characters.png`` into ``out_dir``."""
    # matplotlib is heavy: loaded only to plot
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    by_dof = results["tick_us_by_dof"]
    assert isinstance(by_dof, dict)
    dofs = sorted(int(k) for k in by_dof)
    fig, ax = plt.subplots(figsize=(5, 3.2))
    ax.plot(dofs, [by_dof[str(d)] for d in dofs], "o-")
    ax.set_xlabel("degrees of freedom")
    ax.set_ylabel("tick median [µs]")
    ax.set_title("Control tick (3 parts re-planning) vs model size")
    ax.set_ylim(bottom=0)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    paths = [out_dir / "tick_vs_dof.png"]
    fig.savefig(paths[0], dpi=110)
    plt.close(fig)
    ns = sorted(tried)
    fig, ax = plt.subplots(figsize=(5, 3.2))
    ax.plot(ns, [100.0 * tried[n] for n in ns], "o-")
    ax.axhline(100.0 * MAX_MISSED, color="r", linestyle="--", label="1 % limit")
    ax.set_xscale("log", base=2)
    ax.set_xlabel("characters in one process")
    ax.set_ylabel("missed deadlines [%]")
    ax.set_title("100 Hz, 18-DoF characters")
    ax.legend()
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    paths.append(out_dir / "missed_vs_characters.png")
    fig.savefig(paths[1], dpi=110)
    plt.close(fig)
    return paths


def main(argv: list[str] | None = None) -> int:
    """Command line: print the scaling keys as JSON, optionally write the plots."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--quick", action="store_true", help="short trials")
    parser.add_argument("--plots", type=Path, help="folder for the PNG plots")
    args = parser.parse_args(argv)
    results, tried = scale_results(args.quick)
    results["characters_missed_fraction_by_n"] = {str(k): v for k, v in sorted(tried.items())}
    if args.plots is not None:
        for path in write_plots(results, tried, args.plots):
            print(path, file=sys.stderr)
    print(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())

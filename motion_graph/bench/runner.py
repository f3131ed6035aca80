"""Run every benchmark and collect one flat dict of results (see docs/benchmarks.md)."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from collections.abc import Callable, Sequence

import numpy as np

from motion_graph.bench.stats import UNSTABLE_SPREAD, fold_repeats, unstable_keys
from motion_graph.errors import MotionGraphError, NameNotFoundError

Results = dict[str, object]


def _core(quick: bool) -> Results:
    # each benchmark loads only what it measures
    from motion_graph.bench import core
    from motion_graph.demo.runner import load_character

    reps = 2 if quick else 5
    med, p99, ball = [], [], []
    ball_character = load_character("ball")
    for _ in range(reps):  # the two characters in turns, so they see the same machine
        t = core.tick_times_us(n_ticks=600 if quick else 3000)
        med.append(float(np.median(t)))
        p99.append(float(np.percentile(t, 99)))
        t = core.tick_times_us(n_ticks=600 if quick else 3000, character=ball_character)
        ball.append(float(np.median(t)))
    step = [float(np.median(core.ik_step_us(500 if quick else 2000))) for _ in range(reps)]
    solve_med, success = [], []
    for _ in range(reps):
        ms, ok = core.ik_solves()
        solve_med.append(float(np.median(ms)))
        success.append(float(np.mean(ok)))
    return {
        "tick_us_median": float(np.median(med)),
        "tick_us_p99": float(np.median(p99)),
        "ball_character_tick_us_median": float(np.median(ball)),
        "ik_step_us_median": float(np.median(step)),
        "ik_solve_ms_median": float(np.median(solve_med)),
        "ik_success_rate": float(min(success)),
    }


def _sim(quick: bool) -> Results:
    # each benchmark loads only what it measures
    from motion_graph.bench.sim import measure_realtime_factor

    duration_s = 2.0 if quick else 5.0
    return {
        "sim_realtime_factor": float(measure_realtime_factor(duration_s)),
        "ball_character_sim_realtime_factor": float(
            measure_realtime_factor(duration_s, character="ball")
        ),
    }


def _dxl(quick: bool) -> Results:
    # each benchmark loads only what it measures
    from motion_graph.bench.dxl import dxl_results

    return dict(dxl_results(quick))


def _ros_skipped() -> bool:
    # each benchmark loads only what it measures
    from motion_graph.demo.ros_demo import ros_available

    why = ros_available()
    if why is not None:  # a machine without the ROS layer: the other benchmarks still run
        print(f"      ros skipped: {why}", file=sys.stderr, flush=True)
    return why is not None


def _ros(quick: bool) -> Results:
    from motion_graph.bench.ros_latency import ros_results

    return {} if _ros_skipped() else ros_results(quick)


def _ros_node(quick: bool) -> Results:
    from motion_graph.bench.ros_node import node_results

    return {} if _ros_skipped() else node_results(quick)


def _ros_characters(quick: bool) -> Results:
    from motion_graph.bench.ros_characters import characters_results

    return {} if _ros_skipped() else characters_results(quick)


def _pink(quick: bool) -> Results:
    # optional benchmark dependency (pink, daqp)
    from motion_graph.bench.pink_compare import pink_results

    results = pink_results(quick)
    if not results.get("pink_available"):
        print(f"      pink skipped: {results.get('pink_unavailable_reason')}", file=sys.stderr)
    return results


def _scale(quick: bool) -> Results:
    # each benchmark loads only what it measures
    from motion_graph.bench.scale import scale_results

    results, _ = scale_results(quick)
    return results


def _body(quick: bool) -> Results:
    # each benchmark loads only what it measures
    from motion_graph.bench.body_aware import body_aware_results

    return body_aware_results(quick)


BENCHMARKS: dict[str, Callable[[bool], Results]] = {
    "core": _core, "pink": _pink, "scale": _scale, "sim": _sim, "dxl": _dxl, "ros": _ros,
    "ros_node": _ros_node, "ros_characters": _ros_characters,
    "body": _body,
}


DEFAULT_REPEATS = 3
"""Runs of every benchmark in a full ``motion-graph bench``; each key is their median."""


def run_benchmarks(
    quick: bool = False,
    progress: bool = True,
    repeats: int | None = None,
    only: Sequence[str] | None = None,
) -> Results:
    """Run the benchmarks; progress goes to stderr so stdout stays one JSON object.

    Each benchmark runs ``repeats`` times, each time in a fresh Python process
    (:func:`run_one_isolated`): what one leaves behind (a large heap after the scaling runs'
    hundreds of engines, warmed caches, threads) would otherwise change the figures of the
    next, and the order would matter. The repeats go in rounds (every benchmark once, then
    again), so a slow phase of the machine spreads over all keys instead of spoiling one.
    Every numeric key is the median over the repeats; every timing key gets
    ``<key>_spread`` (max / min), and ``unstable_keys`` lists those whose spread is above
    :data:`motion_graph.bench.stats.UNSTABLE_SPREAD` (also printed as a warning).

    Args:
        quick: Short runs (a smoke test); then one repeat unless ``repeats`` says otherwise.
        progress: Human-readable progress lines (else one terse line per benchmark).
        repeats: Runs per benchmark (default :data:`DEFAULT_REPEATS`, 1 with ``quick``).
        only: Names of the benchmarks to run (default: all of :data:`BENCHMARKS`).

    Raises:
        MotionGraphError: An unknown benchmark name, ``repeats`` < 1, or a benchmark failed.
    """
    names = list(BENCHMARKS) if not only else list(only)
    unknown = [n for n in names if n not in BENCHMARKS]
    if unknown:
        raise NameNotFoundError("benchmark", unknown[0], tuple(BENCHMARKS))
    n_runs = repeats if repeats is not None else (1 if quick else DEFAULT_REPEATS)
    if n_runs < 1:
        raise MotionGraphError(f"repeats must be at least 1, got {n_runs}")
    runs: dict[str, list[Results]] = {name: [] for name in names}
    total = len(names) * n_runs
    for r in range(n_runs):
        for i, name in enumerate(names):
            k = r * len(names) + i + 1
            where = f"[{k}/{total}] {name}" + (f" (repeat {r + 1}/{n_runs})" if n_runs > 1 else "")
            print(where + " ..." if progress else f"bench: {where}", file=sys.stderr, flush=True)
            c0 = time.perf_counter()
            runs[name].append(run_one_isolated(name, quick))
            print(f"      {name} took {time.perf_counter() - c0:.1f} s", file=sys.stderr,
                  flush=True)
    results: Results = {"bench_repeats": n_runs}
    for name in names:
        results.update(fold_repeats(runs[name]))
    unstable = unstable_keys(results)
    results["unstable_keys"] = unstable
    if unstable:
        print(f"bench: warning: spread above {UNSTABLE_SPREAD} (max/min over {n_runs} repeats) "
              f"for {', '.join(unstable)}: the machine's speed changed during the run; measure "
              "these again before comparing them", file=sys.stderr, flush=True)
    return results


def run_one_isolated(name: str, quick: bool) -> Results:
    """Run benchmark ``name`` in a child Python process and return its keys.

    Raises:
        MotionGraphError: The child failed (its stderr is in the message).
    """
    cmd = [sys.executable, "-m", "motion_graph.bench.runner", name] + (["--quick"] if quick else [])
    proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=None, text=True, check=False)
    if proc.returncode != 0:
        raise MotionGraphError(f"benchmark {name!r} failed (exit {proc.returncode}); see above")
    lines = proc.stdout.strip().splitlines()
    try:
        out: Results = json.loads(lines[-1]) if lines else {}
    except json.JSONDecodeError as exc:
        raise MotionGraphError(f"benchmark {name!r} printed no JSON result: {exc}") from exc
    return out


def _main_one(argv: list[str]) -> int:
    """``python -m motion_graph.bench.runner NAME [--quick]``: one benchmark's keys as JSON."""
    args = [a for a in argv if a != "--quick"]
    if len(args) != 1 or args[0] not in BENCHMARKS:
        print(f"usage: python -m motion_graph.bench.runner {{{','.join(BENCHMARKS)}}} [--quick]",
              file=sys.stderr)
        return 2
    print(json.dumps(BENCHMARKS[args[0]]("--quick" in argv)))
    return 0


def format_table(results: Results) -> str:
    """Results as a plain-text table."""
    width = max(len(k) for k in results) if results else 0
    lines = [f"{'key'.ljust(width)}  value", f"{'-' * width}  -----"]
    for k in sorted(results):
        v = results[k]
        shown = f"{v:.4g}" if isinstance(v, float) else str(v)
        lines.append(f"{k.ljust(width)}  {shown}")
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(_main_one(sys.argv[1:]))

"""The headless core demo: a behaviour, a scripted person and a body, with plots."""

from __future__ import annotations

import sys
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from motion_graph.bodies.base import Body
from motion_graph.demo.plots import plot_mood_sweep, plot_run
from motion_graph.demo.runner import RunLog, load_character, run_behavior
from motion_graph.errors import MotionGraphError
from motion_graph.resources import behavior_file
from motion_graph.sim.person import ScriptedPerson, demo_person, sweeping_hand

PERSONS = ("demo", "sweep", "none")
BODIES = ("kinematic", "mujoco")
PLOT_JOINTS = ("r_shoulder_pitch", "r_shoulder_roll", "r_elbow")


def make_person(name: str) -> ScriptedPerson | None:
    """A scripted person by name: ``demo``, ``sweep`` or ``none``."""
    if name == "demo":
        return demo_person()
    if name == "sweep":
        return sweeping_hand()
    if name == "none":
        return None
    raise MotionGraphError(f"unknown person script {name!r}; valid: {', '.join(PERSONS)}")


def make_body(name: str, realtime: bool = False, character: str = "hinge") -> Body | None:
    """A body by name; None means the runner's default kinematic body."""
    if name == "kinematic":
        return None
    if name == "mujoco":
        # MuJoCo is heavy: loaded only for this body
        from motion_graph.bodies.mujoco_body import MujocoBody

        return MujocoBody.for_character(realtime=realtime, character=character)
    raise MotionGraphError(f"unknown body {name!r}; valid: {', '.join(BODIES)}")


def _print_transition(t: float, a: str, b: str) -> None:
    print(f"  t={t:6.2f} s  {a} -> {b}", flush=True)


def run_headless(
    behavior: str,
    duration_s: float,
    out_dir: Path,
    body: str = "kinematic",
    person: str = "demo",
    params: Mapping[str, float] | None = None,
    rate_hz: float = 200.0,
    realtime: bool = False,
    character: str = "hinge",
) -> tuple[RunLog, Path]:
    """Run one behaviour headless, print its state changes, write its plot; return both."""
    path = behavior_file(behavior)
    print(f"running {path} for {duration_s:g} s on the {body} body of the {character} "
          f"character, person: {person}", flush=True)
    robot, part_map = load_character(character)
    log = run_behavior(
        path,
        person=make_person(person),
        duration_s=duration_s,
        body=make_body(body, realtime=realtime, character=character),
        robot=robot,
        part_map=part_map,
        rate_hz=rate_hz,
        params=params,
        realtime=realtime,
        on_transition=_print_transition,
        progress=lambda f: print(f"  ... {100 * f:3.0f} % simulated", flush=True),
    )
    suffix = "" if character == "hinge" else f"_{character}"
    png = plot_run(
        log,
        out_dir / f"{log.behavior}_{body}{suffix}.png",
        joints=PLOT_JOINTS if body != "kinematic" else (),
    )
    print(f"  tick: median {np.median(log.tick_us):.0f} us, p99 "
          f"{np.percentile(log.tick_us, 99):.0f} us; plot: {png}", flush=True)
    return log, png


def wave_height(log: RunLog) -> float:
    """Highest right-hand point while waving [m]."""
    mask = log.state_mask("wave_out", "wave_in")
    if not mask.any():
        raise MotionGraphError("the run never reached the waving states")
    return float(np.nanmax(log.measured["right_hand"][mask, 2]))


def mood_sweep(moods: Sequence[float], out_dir: Path, character: str = "hinge") -> list[float]:
    """Wave once per mood value; return the wave heights and write their plot."""
    heights = []
    robot, part_map = load_character(character)
    for m in moods:
        log = run_behavior(
            behavior_file("wave"), person=demo_person(), duration_s=9.0, params={"mood": m},
            robot=robot, part_map=part_map,
        )
        heights.append(wave_height(log))
        print(f"  mood {m:.2f}: wave height {heights[-1]:.3f} m", flush=True)
    plot_mood_sweep(moods, heights, out_dir / "wave_mood_sweep.png")
    return heights


def main_demo(out_dir: Path, character: str = "hinge") -> int:
    """The core demo without ROS: both example behaviours and a mood sweep."""
    out_dir.mkdir(parents=True, exist_ok=True)
    run_headless("wave", 24.0, out_dir, character=character)
    run_headless("hand_match", 24.0, out_dir, character=character)
    print("mood sweep (wave height vs mood):", flush=True)
    mood_sweep([0.0, 0.25, 0.5, 0.75, 1.0], out_dir, character=character)
    print(f"done; plots in {out_dir}/", file=sys.stderr)
    return 0

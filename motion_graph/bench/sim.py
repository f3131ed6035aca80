"""Benchmark of the simulated character: how much faster than real time the full loop runs."""

from __future__ import annotations

import time

from motion_graph.bodies.mujoco_body import MujocoBody
from motion_graph.demo.runner import load_character, run_behavior
from motion_graph.ik import kernel
from motion_graph.resources import behavior_file
from motion_graph.sim.person import demo_person


def measure_realtime_factor(
    duration_s: float = 5.0, rate_hz: float = 200.0, behavior: str = "wave",
    character: str = "hinge",
) -> float:
    """Simulated time per wall-clock time of the whole loop on the MuJoCo body.

    One loop tick is what the demo does: the engine (graph, state machine, trajectories,
    IK) at ``rate_hz``, then ``MujocoBody.send``/``advance``/``read`` with the physics at the
    config's step (1 ms: 5 steps per 200 Hz tick), plus the run log. The scripted demo
    person walks up, so the behaviour really moves. Model building and loading the
    compiled IK step are not timed.

    Args:
        duration_s: Simulated time to run [s].
        rate_hz: Control rate [Hz].
        behavior: Shipped behaviour to run.
        character: The package's character (``hinge``, or ``ball``: its ball joints' PD on
            SO(3) runs at every physics step).

    Returns:
        Realtime factor: simulated seconds per wall-clock second (10 means 10x real time).
    """
    robot, part_map = load_character(character)
    body = MujocoBody.for_character(character=character)
    kernel.warm_up()  # the once-per-process load of the compiled IK step is not the loop
    try:
        t0 = time.perf_counter()
        run_behavior(
            behavior_file(behavior),
            person=demo_person(),
            duration_s=duration_s,
            body=body,
            rate_hz=rate_hz,
            robot=robot,
            part_map=part_map,
        )
        wall = time.perf_counter() - t0
    finally:
        body.close()
    return duration_s / wall

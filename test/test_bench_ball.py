"""The ball character's bench keys: measured in the same run as the hinge character's.

``motion-graph bench``'s ``core`` benchmark times the engine tick on both characters in
turns, ``sim`` the headless loop on both MuJoCo bodies; each gives the ball character's key
beside the hinge one's (issue 16). The wiring is checked with stand-in measurements; one
short real loop shows the ball body (PD on SO(3)) is what the ball figure times.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from motion_graph.bench import core, runner
from motion_graph.bench import sim as bench_sim
from motion_graph.bodies.mujoco_body import MujocoBody


def test_core_times_both_characters_in_turns(monkeypatch: pytest.MonkeyPatch) -> None:
    order: list[str] = []

    def ticks(n_ticks: int = 3000, character: Any = None, **_: Any) -> np.ndarray:
        name = "hinge" if character is None else (
            "ball" if character[0].layout.has_balls else "other")
        order.append(name)
        return np.full(n_ticks, 100.0 if name == "hinge" else 130.0)

    monkeypatch.setattr(core, "tick_times_us", ticks)
    monkeypatch.setattr(core, "ik_step_us", lambda n: np.full(n, 5.0))
    monkeypatch.setattr(core, "ik_solves", lambda: (np.array([1.0]), np.array([True])))
    out = runner._core(quick=True)
    assert order == ["hinge", "ball", "hinge", "ball"]  # in turns: the same machine
    assert out["tick_us_median"] == 100.0
    assert out["ball_character_tick_us_median"] == 130.0


def test_sim_measures_both_characters(monkeypatch: pytest.MonkeyPatch) -> None:
    asked: list[str] = []

    def factor(duration_s: float, character: str = "hinge", **_: Any) -> float:
        asked.append(character)
        return 10.0 if character == "hinge" else 8.0

    monkeypatch.setattr(bench_sim, "measure_realtime_factor", factor)
    out = runner._sim(quick=True)
    assert asked == ["hinge", "ball"]
    assert out == {"sim_realtime_factor": 10.0, "ball_character_sim_realtime_factor": 8.0}


def test_the_ball_loop_runs_on_the_ball_body(monkeypatch: pytest.MonkeyPatch) -> None:
    made: list[MujocoBody] = []
    for_character = MujocoBody.for_character.__func__  # type: ignore[attr-defined]

    def spy(cls: type[MujocoBody], *args: Any, **kwargs: Any) -> MujocoBody:
        body: MujocoBody = for_character(cls, *args, **kwargs)
        made.append(body)
        return body

    monkeypatch.setattr(MujocoBody, "for_character", classmethod(spy))
    factor = bench_sim.measure_realtime_factor(0.3, character="ball")
    assert factor > 0.0 and np.isfinite(factor)
    assert len(made) == 1 and any(made[0].character.ball)

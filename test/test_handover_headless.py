"""The hand-over behaviour headless: two scripted people, an agent's timed choices.

The kinematic character at 100 Hz (motion_graph.demo.scenario, the README picture's run):
the agent chooses person 2 at 6 s and person 1 at 15 s. Tolerances: the object is released
when the person's wrist is within 0.10 m of it (the behaviour's distance condition); the
gaze is on a person when its heading is within 3 degrees of theirs (the IK converges to the
aim within that in a second).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from motion_graph.demo.scenario import (
    CHOOSE_FIRST_S,
    CHOOSE_SECOND_S,
    GREET_SECOND_S,
    gaze_yaw,
    plot_scenario,
    run_scenario,
)


@pytest.fixture(scope="module")
def log():
    return run_scenario()


def test_nothing_happens_before_the_agent_chooses(log) -> None:
    before = log.t < CHOOSE_FIRST_S
    assert set(np.array(log.states)[before]) == {"idle"}


def test_waves_at_the_chosen_person_then_hands_over_and_releases(log) -> None:
    order = [b for _, _, b in log.transitions]
    first = order[: order.index("done") + 1]
    assert first[:2] == ["greet", "wave_out"] and first[-4:] == ["ready", "offer", "release",
                                                                "done"], first
    i = log.states.index("release")
    cup = log.measured["right_hand"][i]  # the object is 4 cm in front of the palm
    wrist = log.people["2"]["r_wrist"][i]
    assert np.linalg.norm(cup - wrist) < 0.10 + 0.04
    assert log.t[i] < CHOOSE_SECOND_S


def test_turns_to_the_other_person_and_waves_without_a_second_offer(log) -> None:
    yaw = gaze_yaw(log)
    head1 = log.people["1"]["head"]
    k = np.searchsorted(log.t, CHOOSE_SECOND_S + 1.0)
    assert abs(math.degrees(yaw[k] - math.atan2(head1[k, 1], head1[k, 0]))) < 3.0
    after = [b for t, _, b in log.transitions if t >= GREET_SECOND_S]
    assert after[0] == "greet" and after[-1] == "done" and "offer" not in after, after


def test_the_picture(log, tmp_path) -> None:
    path = plot_scenario(log, tmp_path / "scenario.png")
    assert path.stat().st_size > 20_000

"""examples/handover_agent.py runs the two-person scenario against the real nodes.

The script is what docs/agents.md shows: an rclpy agent that waits for two people, chooses
one (``chosen_person``), lets the character wave and hand over its object (``released`` on
``/motion_graph/emitted``), then chooses the other and has the character wave at them.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("rclpy")
pytest.importorskip("hri_msgs.msg")

pytest_plugins = ["motion_graph.testing.fixtures"]
pytestmark = pytest.mark.ros

SCRIPT = Path(__file__).resolve().parents[1] / "examples" / "handover_agent.py"


def test_the_example_agent_plays_the_two_person_scenario(start_sim, tmp_path: Path) -> None:
    world = start_sim("handover", body="kinematic", people=["1:left", "2:right"])
    out = subprocess.run([sys.executable, str(SCRIPT), "--timeout", "40"], capture_output=True,
                         text=True, timeout=240)
    report = f"{out.stdout}\n{out.stderr}\n{world.report()}"
    assert out.returncode == 0, report
    for step in ("chose person 2", "the object released", "chose person 1",
                 "looking at 1", "waving at 1"):
        assert step in out.stderr, report
    assert world.emitted.count("released") == 1, report
    states = world.states
    assert states.index("release") < states.index("done") < len(states) - 1, states

"""/joint_commands intake shared by the sim and Dynamixel nodes: validation, counters, warnings."""

from __future__ import annotations

import math

import numpy as np
from sensor_msgs.msg import JointState

from motion_graph.ros.joint_command_intake import (
    REJECTED_THROTTLE_S,
    UNNAMED_THROTTLE_S,
    JointCommandIntake,
)

NAMES = ("a", "b")
INDEX = {"a": 0, "b": 1}


class RecordingLogger:
    """Keeps every warning with its throttle period (a stand-in for the node's logger)."""

    def __init__(self) -> None:
        self.warnings: list[tuple[str, float]] = []

    def warning(self, text: str, throttle_duration_sec: float = 0.0) -> None:
        self.warnings.append((text, throttle_duration_sec))


def message(
    names: list[str], position: list[float], velocity: list[float] | None = None
) -> JointState:
    msg = JointState()
    msg.name = names
    msg.position = position
    msg.velocity = velocity or []
    return msg


def test_a_valid_command_gives_new_arrays_and_leaves_the_inputs() -> None:
    intake, log = JointCommandIntake(), RecordingLogger()
    q, dq = np.array([0.1, 0.2]), np.array([0.0, 0.5])
    out = intake.take(message(["b", "x"], [1.5, 9.0], [0.25, 1.0]), NAMES, INDEX, q, dq, log)
    assert out is not None
    q_new, dq_new = out
    np.testing.assert_array_equal(q_new, [0.1, 1.5])  # "a" keeps its value; "x" is ignored
    np.testing.assert_array_equal(dq_new, [0.0, 0.25])
    np.testing.assert_array_equal(q, [0.1, 0.2])
    np.testing.assert_array_equal(dq, [0.0, 0.5])
    assert (intake.received, intake.rejected, log.warnings) == (1, 0, [])


def test_invalid_and_unnamed_commands_are_counted_and_warned_about() -> None:
    intake, log = JointCommandIntake(), RecordingLogger()
    q, dq = np.zeros(2), np.zeros(2)
    assert intake.take(message(["a"], [math.nan]), NAMES, INDEX, q, dq, log) is None
    assert intake.take(message(["a", "b"], [1.0]), NAMES, INDEX, q, dq, log) is None
    assert intake.take(message(["x"], [1.0]), NAMES, INDEX, q, dq, log) is None
    assert (intake.received, intake.rejected) == (0, 3)
    (nan_text, t1), (len_text, t2), (none_text, t3) = log.warnings
    assert "rejected" in nan_text and "NaN or inf" in nan_text and t1 == REJECTED_THROTTLE_S
    assert "2 names but 1 positions" in len_text and t2 == REJECTED_THROTTLE_S
    assert "names none of the joints ['a', 'b'] (got ['x'])" in none_text
    assert t3 == UNNAMED_THROTTLE_S
    np.testing.assert_array_equal(q, 0.0)

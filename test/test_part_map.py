"""Part maps: the character's map loads; bad files give file:line errors naming valid options."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from motion_graph.errors import BodyPartNotFoundError, ConfigError
from motion_graph.robot import PartMap, RobotModel, TaskKind

ROOT = Path(__file__).resolve().parents[1]
PART_MAP = ROOT / "config" / "part_maps" / "character.yaml"

GOOD = """\
version: 1
robot: character
parts:
  right_hand: {frame: r_hand, task: position}
  gaze: {frame: gaze, task: aim, axis: [2, 0, 0]}
  torso: {frame: torso, task: none}
rest_posture:
  r_elbow: 0.3
joint_weights:
  waist_yaw: 4
"""


def load(text: str, robot: RobotModel) -> PartMap:
    return PartMap.from_string(text, robot, file="map.yaml")


def error(text: str, robot: RobotModel) -> ConfigError:
    with pytest.raises(ConfigError) as exc:
        load(text, robot)
    return exc.value


def test_character_map_loads(robot: RobotModel) -> None:
    pm = PartMap.load(PART_MAP, robot)
    assert pm.robot_name == "character"
    assert set(pm.parts) == {"right_hand", "left_hand", "head", "gaze", "torso"}
    assert pm.part("right_hand").frame == "r_hand"
    assert pm.part("right_hand").task is TaskKind.POSITION
    assert pm.part("gaze").task is TaskKind.AIM
    assert pm.part("gaze").axis == (1.0, 0.0, 0.0)
    assert pm.part("torso").task is TaskKind.NONE
    assert robot.within_limits(pm.rest_q)
    assert np.all(pm.weights > 0.0)
    assert pm.part("torso").frame_id == robot.frame_id("torso")


def test_values_defaults_and_normalised_axis(robot: RobotModel) -> None:
    pm = load(GOOD, robot)
    assert pm.part("gaze").axis == (1.0, 0.0, 0.0)  # [2, 0, 0] normalised
    assert pm.part("gaze").line == 5
    i = robot.joint_index("r_elbow")
    expected_rest = np.array(robot.neutral)
    expected_rest[i] = 0.3
    np.testing.assert_array_equal(pm.rest_q, expected_rest)
    expected_w = np.ones(robot.nq)
    expected_w[robot.joint_index("waist_yaw")] = 4.0
    np.testing.assert_array_equal(pm.weights, expected_w)
    with pytest.raises(ValueError):
        pm.rest_q[0] = 1.0  # read-only


def test_unknown_part_lists_parts(robot: RobotModel) -> None:
    pm = load(GOOD, robot)
    with pytest.raises(BodyPartNotFoundError) as exc:
        pm.part("left_foot")
    assert "'right_hand'" in str(exc.value) and "'torso'" in str(exc.value)


def test_unknown_frame_lists_frames_with_line(robot: RobotModel) -> None:
    err = error(GOOD.replace("frame: r_hand", "frame: r_palm"), robot)
    assert (err.file, err.line) == ("map.yaml", 4)
    assert str(err).startswith("map.yaml:4: ")
    assert "'r_palm'" in err.message and "'r_hand'" in err.message and "'gaze'" in err.message


def test_unknown_joint_in_rest_posture_lists_joints(robot: RobotModel) -> None:
    err = error(GOOD.replace("  r_elbow: 0.3", "  r_knee: 0.3"), robot)
    assert err.line == 8
    assert "'r_knee'" in err.message and "'r_elbow'" in err.message
    assert "'waist_yaw'" in err.message


def test_unknown_joint_in_weights_lists_joints(robot: RobotModel) -> None:
    err = error(GOOD.replace("  waist_yaw: 4", "  hip: 4"), robot)
    assert err.line == 10
    assert "'hip'" in err.message and "'neck_pitch'" in err.message


def test_rest_outside_limits_names_the_limit(robot: RobotModel) -> None:
    err = error(GOOD.replace("r_elbow: 0.3", "r_elbow: 3.0"), robot)
    assert err.line == 8
    assert "upper limit 2.5" in err.message and "r_elbow" in err.message
    err = error(GOOD.replace("r_elbow: 0.3", "r_elbow: -0.1"), robot)
    assert "lower limit 0.0" in err.message


@pytest.mark.parametrize(
    ("old", "new", "line", "words"),
    [
        ("task: position", "task: reach", 4, ["'reach'", "'position'", "'aim'", "'pose'"]),
        ("task: aim, axis: [2, 0, 0]", "task: aim", 5, ["needs axis"]),
        ("axis: [2, 0, 0]", "axis: [0, 0, 0]", 5, ["must not be zero"]),
        ("axis: [2, 0, 0]", "axis: [1, 0]", 5, ["list of 3 numbers"]),
        ("task: position}", "task: position, axis: [1, 0, 0]}", 4, ["only applies to aim"]),
        ("task: position}", "task: position, weight: 2}", 4, ["'weight'", "'frame'"]),
        ("robot: character", "robot: nao", 2, ["'nao'", "'character'"]),
        ("version: 1", "version: 2", 1, ["unsupported version"]),
        ("waist_yaw: 4", "waist_yaw: -1", 10, ["must be > 0"]),
        ("waist_yaw: 4", "waist_yaw: heavy", 10, ["finite number", "'heavy'"]),
        ("r_elbow: 0.3", "r_elbow: .nan", 8, ["finite number"]),
        ("rest_posture:", "rest_pose:", 7, ["'rest_pose'", "'rest_posture'"]),
        (
            "  torso: {frame: torso, task: none}\n",
            "  torso: {frame: torso}\n",
            6,
            ["missing 'task'"],
        ),
        (
            "  torso: {frame: torso, task: none}\n",
            "  gaze: {frame: torso, task: none}\n",
            6,
            ["duplicate key 'gaze'"],
        ),
        (
            "  gaze: {frame: gaze, task: aim, axis: [2, 0, 0]}\n",
            "  gaze: [gaze, aim]\n",
            5,
            ["must be a mapping"],
        ),
    ],
)
def test_bad_content_is_reported_with_line(
    robot: RobotModel, old: str, new: str, line: int, words: list[str]
) -> None:
    assert old in GOOD
    err = error(GOOD.replace(old, new), robot)
    assert err.line == line, err
    for word in words:
        assert word in err.message, err


def test_missing_sections_and_yaml_errors(robot: RobotModel) -> None:
    err = error("version: 1\nrobot: character\n", robot)
    assert "missing required key 'parts'" in err.message
    err = error(GOOD.replace("  r_elbow: 0.3", "  r_elbow: [0.3"), robot)
    assert "invalid YAML" in err.message and err.line >= 8
    err = error("", robot)
    assert "empty" in err.message
    err = error("- 1\n- 2\n", robot)
    assert err.line == 1 and "mapping" in err.message


def test_missing_file(robot: RobotModel, tmp_path: Path) -> None:
    with pytest.raises(ConfigError) as exc:
        PartMap.load(tmp_path / "nope.yaml", robot)
    assert "cannot read" in exc.value.message

"""People in the inputs, without ROS: glitches, ROS4HRI tracked bodies and persons, bindings.

A person frame faster than ``max_speed_mps`` (5 m/s) is rejected, counted once and replaced
by its last good pose; a ROS4HRI tracker's lists decide who counts and under which id.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from motion_graph.control import FrameInputs, load_engine
from motion_graph.control.controller import BehaviorController
from motion_graph.control.humans import TrackedHumans
from motion_graph.control.person_glitches import GlitchSettings, PersonGlitchFilter
from motion_graph.demo.runner import load_character
from motion_graph.errors import ParameterError
from motion_graph.geometry import Pose
from motion_graph.graph import StampedPose
from motion_graph.resources import behavior_file
from motion_graph.tf import FrameBuffer

IDENT = (0.0, 0.0, 0.0, 1.0)


def sp(p: object, t: float) -> StampedPose:
    return StampedPose(Pose(np.array(p, dtype=float), np.eye(3)), t)


@pytest.fixture(scope="module")
def character():
    return load_character()


# ---- the glitch filter


def test_a_100_m_jump_is_rejected_counted_once_and_the_last_good_pose_used() -> None:
    f = PersonGlitchFilter()
    assert f.filter("r_wrist_1", sp([0.5, 0.0, 1.2], 0.0)).pose.p[0] == 0.5
    moved = f.filter("r_wrist_1", sp([0.6, 0.0, 1.2], 0.1))  # 1 m/s: a person
    assert moved.stamp_s == 0.1
    for _ in range(3):  # looked up on three ticks: one glitch
        out = f.filter("r_wrist_1", sp([100.6, 0.0, 1.2], 0.12))
        assert out.stamp_s == 0.1 and out.pose.p[0] == pytest.approx(0.6)
    assert f.rejected == 1
    assert "r_wrist_1 moved 100 m at 5e+03 m/s (limit 5 m/s)" in f.last_glitch
    back = f.filter("r_wrist_1", sp([0.62, 0.0, 1.2], 0.14))
    assert back.stamp_s == 0.14 and f.rejected == 1


def test_the_speed_limit_and_the_noise_allowance() -> None:
    f = PersonGlitchFilter(GlitchSettings(max_speed_mps=5.0, slack_m=0.05))
    f.filter("head_1", sp([1.0, 0.0, 1.6], 0.0))
    # 0.1 s: 5 m/s * 0.1 s + 0.05 m = 0.55 m allowed
    assert f.filter("head_1", sp([1.54, 0.0, 1.6], 0.1)).stamp_s == 0.1
    assert f.filter("head_1", sp([2.1, 0.0, 1.6], 0.2)).stamp_s == 0.1  # 0.56 m: rejected
    assert f.rejected == 1
    # jitter at the same stamp within the allowance is fine
    g = PersonGlitchFilter()
    g.filter("head_2", sp([1.0, 0.0, 1.6], 0.0))
    assert g.filter("head_2", sp([1.03, 0.0, 1.6], 0.0)).pose.p[0] == pytest.approx(1.03)


def test_a_track_that_really_moved_is_taken_again_after_reset_after_s() -> None:
    f = PersonGlitchFilter(GlitchSettings(reset_after_s=1.0))
    f.filter("body_3", sp([1.0, 0.0, 1.0], 0.0))
    assert f.filter("body_3", sp([4.0, 0.0, 1.0], 0.5)).stamp_s == 0.0
    assert f.filter("body_3", sp([4.0, 0.0, 1.0], 1.5)).stamp_s == 1.5  # 1.5 s later: anew
    assert PersonGlitchFilter(GlitchSettings(max_speed_mps=0.0)).filter(
        "x_1", sp([9.0, 9.0, 9.0], 0.0)).stamp_s == 0.0
    with pytest.raises(ParameterError, match="max_speed_mps"):
        GlitchSettings(max_speed_mps=-1.0)


def test_frame_inputs_reject_a_wrist_that_jumps_100_m(character) -> None:
    robot, part_map = character
    engine = load_engine(behavior_file("hand_match"), robot, part_map)
    buf = FrameBuffer()
    inputs = FrameInputs(buf)
    inputs.bind(engine)
    buf.set_transform("world", "r_wrist_1", (0.45, -0.2, 1.2), IDENT, 1.0)
    inputs.fill(engine.inputs, 1.0)
    buf.set_transform("world", "r_wrist_1", (100.45, -0.2, 1.2), IDENT, 1.02)
    inputs.fill(engine.inputs, 1.02)
    wrist = engine.inputs.people["1"]["r_wrist"]
    np.testing.assert_allclose(wrist.pose.p, [0.45, -0.2, 1.2], atol=1e-12)
    assert wrist.stamp_s == 1.0 and inputs.glitches is not None
    assert inputs.glitches.rejected == 1


def test_a_person_pose_holds_for_its_paths_latest_common_time(character) -> None:
    """Under a camera whose newest sample is older than the wrist's, the lookup interpolates
    the wrist back to the camera's stamp: the pose carries that time, not the wrist's own."""
    robot, part_map = character
    engine = load_engine(behavior_file("hand_match"), robot, part_map)
    buf = FrameBuffer()
    inputs = FrameInputs(buf)
    inputs.bind(engine)
    for t in (1.0, 1.3):
        buf.set_transform("world", "camera", (0.0, 0.0, 1.5), IDENT, t)
    buf.set_transform("camera", "r_wrist_1", (0.45, -0.2, -0.3), IDENT, 1.0)
    inputs.fill(engine.inputs, 1.0)
    # The tracker's next skeleton is a 100 m glitch 0.3 s later; the camera's sample of
    # 1.3 s came 1 ms before the wrist's (1.301 s), so the wrist at 1.3 s is 99.67 % of
    # the way: rejected, however much time passed since 1.0 s.
    buf.set_transform("camera", "r_wrist_1", (100.45, -0.2, -0.3), IDENT, 1.301)
    inputs.fill(engine.inputs, 1.31)
    wrist = engine.inputs.people["1"]["r_wrist"]
    assert wrist.stamp_s == 1.0 and inputs.glitches is not None and inputs.glitches.rejected == 1
    # The good skeleton again: at the camera's stamp (1.6 s) the wrist is interpolated
    # 0.299 / 0.3 of the way back from the glitch, 0.33 m from the last good pose. By the
    # camera's stamp that is within 5 m/s x 0.6 s + 0.05 m: it is taken, with that stamp.
    buf.set_transform("world", "camera", (0.0, 0.0, 1.5), IDENT, 1.6)
    buf.set_transform("camera", "r_wrist_1", (0.45, -0.2, -0.3), IDENT, 1.601)
    inputs.fill(engine.inputs, 1.61)
    wrist = engine.inputs.people["1"]["r_wrist"]
    assert wrist.stamp_s == pytest.approx(1.6, abs=1e-12)
    np.testing.assert_allclose(wrist.pose.p, [0.45 + 100.0 * 0.001 / 0.3, -0.2, 1.2], atol=1e-9)


# ---- ROS4HRI tracked bodies and persons


def _bodies() -> dict[str, dict[str, StampedPose]]:
    return {"b1": {"head": sp([1.0, 0.3, 1.6], 0.0)}, "b2": {"head": sp([1.5, -0.3, 1.6], 0.0)},
            "b3": {"head": sp([2.0, 0.0, 1.6], 0.0)}}


def test_without_lists_every_body_counts() -> None:
    assert set(TrackedHumans().people(_bodies(), lambda pid: None)) == {"b1", "b2", "b3"}


def test_only_the_tracked_bodies_count() -> None:
    h = TrackedHumans()
    h.set_bodies(["b1", "b3"])
    assert set(h.people(_bodies(), lambda pid: None)) == {"b1", "b3"}
    h.set_bodies([])
    assert h.people(_bodies(), lambda pid: None) == {}


def test_persons_take_their_bodys_parts_or_their_person_frame() -> None:
    h = TrackedHumans()
    h.set_bodies(["b1", "b2", "b3"])
    h.set_persons(["anna", "ben", "carl"])
    h.set_body_of("anna", "b2")
    h.set_engagement("anna", 3)
    h.set_engagement("stranger", 3)  # not tracked: ignored
    frames = {"ben": sp([0.9, 0.0, 1.5], 0.0)}
    people = h.people(_bodies(), frames.get)
    assert set(people) == {"anna", "ben", "b1", "b3"}  # carl: no body, no frame
    np.testing.assert_allclose(people["anna"]["head"].pose.p, [1.5, -0.3, 1.6])  # body b2
    assert set(people["ben"]) == {"head"}
    assert h.engagement == {"anna": 3}
    h.set_persons(["ben"])  # anna left: her body and engagement are forgotten
    assert h.engagement == {} and h.persons == {"ben": ""}


def test_frame_inputs_use_the_person_ids_of_a_person_manager(character) -> None:
    robot, part_map = character
    engine = load_engine(behavior_file("wave"), robot, part_map)
    buf = FrameBuffer()
    inputs = FrameInputs(buf)
    inputs.humans = TrackedHumans()
    inputs.bind(engine)
    buf.set_transform("world", "body_b7", (1.0, 0.0, 1.0), IDENT, 1.0)
    buf.set_transform("body_b7", "head_b7", (0.0, 0.0, 0.6), IDENT, 1.0)
    buf.set_transform("world", "person_zoe", (2.0, 1.0, 1.6), IDENT, 1.0)
    inputs.humans.set_bodies(["b7"])
    inputs.humans.set_persons(["max", "zoe"])
    inputs.humans.set_body_of("max", "b7")
    inputs.humans.set_engagement("max", 3)
    inputs.fill(engine.inputs, 1.0)
    people = engine.inputs.people
    assert set(people) == {"max", "zoe"}
    np.testing.assert_allclose(people["max"]["head"].pose.p, [1.0, 0.0, 1.6], atol=1e-12)
    np.testing.assert_allclose(people["zoe"]["head"].pose.p, [2.0, 1.0, 1.6], atol=1e-12)
    assert engine.inputs.engagement == {"max": 3}


def test_a_bound_frame_is_looked_up_from_the_next_tick(character, tmp_path: Path) -> None:
    robot, part_map = character
    text = Path(behavior_file("wave")).read_text().replace(
        "    - {name: torso, type: body_part, part: torso}\n",
        "    - {name: torso, type: body_part, part: torso}\n"
        "    - {name: cup, type: object, frame: cup, size: [0.08, 0.08, 0.1]}\n", 1)
    path = tmp_path / "with_cup.yaml"
    path.write_text(text)
    buf = FrameBuffer()
    inputs = FrameInputs(buf)
    control = BehaviorController(load_engine(path, robot, part_map), inputs)
    assert inputs.frame_names == ("cup",)
    control.bind("cup", "mug_2")
    assert inputs.frame_names == ("mug_2",)
    buf.set_transform("world", "mug_2", (0.5, 0.0, 0.8), IDENT, 1.0)
    inputs.fill(control.engine.inputs, 1.0)
    assert "mug_2" in control.engine.inputs.frames

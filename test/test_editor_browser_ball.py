"""The ball-jointed character in the editor's 3D preview (Debian's Chromium, ``--no-ros``).

The page loads the URDF with urdf-loader, which shows a ball joint as its twin (three
hinges; ``<ball_joint>`` is not a URDF element it reads), and moves it with the joint values
the preview sends (the scalar convention). Checked: every link the page draws sits where
the ball model (Pinocchio, spherical joints) puts it at those values (float32 in three.js:
1e-5 m). Saves ``out/editor_ball.png``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from _editor_helpers import REPO, editor, need_browser, run_script

from motion_graph.resources import character_part_map, character_urdf
from motion_graph.robot import load_robot

SCREENSHOT = REPO / "out" / "editor_ball.png"
LINKS = ("torso", "head", "gaze", "r_upper_arm", "r_forearm", "r_hand", "l_hand",
         "r_shoulder_pitch_link")


def test_the_preview_shows_the_ball_character(tmp_path: Path) -> None:
    need_browser()
    SCREENSHOT.parent.mkdir(parents=True, exist_ok=True)
    with editor(["--no-ros", "--character", "ball"], tmp_path / "editor.log") as ed:
        result = run_script("editor_ball.mjs", {
            "url": ed.url, "links": list(LINKS), "screenshot": str(SCREENSHOT),
        }, tmp_path, 120, extra=lambda: f"\n--- editor:\n{ed.output()[-3000:]}")
    assert result["page_errors"] == []
    assert "r_shoulder_pitch_link" in result["links"]  # the twin's links are drawn
    robot, _ = load_robot(character_urdf("ball"), character_part_map("ball"))
    joints = result["sample"]["joints"]
    assert set(joints) == set(robot.layout.scalar_names)
    pos = np.array([joints[n] for n in robot.layout.scalar_names])
    q = robot.layout.from_scalar(pos)[0]
    for name in LINKS[:-1]:
        shown = result["sample"]["links"][name]
        assert shown is not None, name
        np.testing.assert_allclose(shown, robot.frame_pose(q, name)[0], atol=1e-5, err_msg=name)

"""The editor's no-ROS preview on the ball-jointed character: what the page's 3D view gets.

The page loads ``robot_description`` with urdf-loader, which reads ``<link>``, ``<joint>``
and ``<material>`` and skips other elements (``<ball_joint>``): it shows the URDF twin, so
the preview sends the twin's hinge angles (the scalar convention). Checked here: the names
and values it sends put every link of the twin where the ball model has it.
"""

from __future__ import annotations

import time

import numpy as np

from motion_graph.editor.live import LiveHub
from motion_graph.editor.preview import PreviewLink
from motion_graph.resources import behavior_file, character_urdf
from motion_graph.robot import RobotModel


def test_preview_sends_the_twins_joints() -> None:
    hub = LiveHub()
    link = PreviewLink(hub, character="ball")
    ok, why = link.reload(behavior_file("wave"))
    assert ok, why
    link.start()
    try:
        deadline = time.monotonic() + 20.0
        while time.monotonic() < deadline:  # the person walks up: the hand moves
            msg = hub.latest("joint_states")
            if msg is not None and link._engine is not None and link._engine.state != "idle":
                break
            time.sleep(0.05)
        msg = hub.latest("joint_states")
        assert msg is not None
        description = hub.latest("robot_description")
    finally:
        link.close()
    assert description is not None and "<ball_joint" in description["urdf"]
    ball = link.robot
    assert tuple(msg["names"]) == ball.layout.scalar_names
    twin = RobotModel.from_urdf(character_urdf("ball"), base_position=ball.base_position,
                                ball_joints=False)
    pos = np.array(msg["positions"])
    q = ball.layout.from_scalar(pos)[0]
    for frame in ("r_hand", "l_hand", "gaze", "r_forearm", "torso"):
        np.testing.assert_allclose(twin.frame_pose(pos, frame)[0], ball.frame_pose(q, frame)[0],
                                   atol=1e-9)  # fmt: skip

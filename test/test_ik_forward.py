"""The IK's compiled forward kinematics against Pinocchio's (the reference), every robot.

Every joint's and part frame's world pose, at seeded random postures within the limits, for
the hinge character, the ball-jointed one (spherical joints), the 48-joint humanoid and the
servo humanoid (unaligned axes). Tolerance: a chain of about ten 4 x 4 products of entries
below ~2 m, each exact to a few ulp: 1e-12.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from motion_graph import jit
from motion_graph.ik.kinematics import Kinematics
from motion_graph.robot import PartMap, RobotModel

ROOT = Path(__file__).resolve().parents[1]
ROBOTS = ("character", "ball_character", "humanoid_48dof", "servo_humanoid")


@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("compiled", [True, False])
def test_poses_match_pinocchio(name: str, compiled: bool) -> None:
    if compiled and not jit.ENABLED:
        pytest.skip("numba is not installed or MOTION_GRAPH_JIT=0")
    robot = RobotModel.from_urdf(ROOT / "urdf" / f"{name}.urdf", base_position=(0.1, -0.2, 0.95))
    pm = PartMap.load(ROOT / "config" / "part_maps" / f"{name}.yaml", robot)
    frames = tuple(sp.frame_id for sp in pm.parts.values())
    kin = Kinematics(robot.model, frames, compiled)
    model, data = robot.model, robot.model.createData()
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = robot.random_q(rng)
        kin.at(q)
        pin.forwardKinematics(model, data, q)
        for i in range(model.njoints):
            np.testing.assert_allclose(kin.joint_poses[i], data.oMi[i].homogeneous, atol=1e-12)
        for row, fid in enumerate(frames):
            ref = pin.updateFramePlacement(model, data, fid).homogeneous
            np.testing.assert_allclose(kin.poses[row], ref, atol=1e-12)
        pin.computeJointJacobians(model, data, q)
        np.testing.assert_array_equal(kin.jacobians, data.J)

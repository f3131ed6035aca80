"""The ball-jointed character beside the hinge one: the paper's examples, and gimbal lock.

- Both example behaviours (and the demo's greet_and_match) run on both characters with the
  demo's scripted person; the IK keeps the ball character's hand on its trajectory as well
  as the hinge character's (RMS within 10 %).
- A sweep of the right hand over the arm's reachable workspace: the arm's Jacobian (the
  hand's twist from the shoulder and the elbow) of the ball character never loses rank;
  the hinge character's three-hinge shoulder does, at roll = -pi/2, inside its limits.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from motion_graph.demo.runner import RunLog, load_character, run_behavior
from motion_graph.ik import IkSolver
from motion_graph.resources import behavior_file
from motion_graph.robot import PartMap, RobotModel
from motion_graph.sim.person import demo_person

BEHAVIORS = ("wave", "hand_match", "greet_and_match")
DURATION_S = 30.0
ARM_M = 0.6
"""Length [m] that turns the arm Jacobian's angular rows into metres (the arm's reach)."""
RANK_BOUND_M = 0.1
"""The smallest singular value [m] the ball arm's Jacobian keeps everywhere (measured:
0.16 over the sweep)."""


def hand_error(log: RunLog) -> np.ndarray:
    """Distance [m] between the hand (FK of the IK's posture) and its trajectory, per tick."""
    return np.linalg.norm(log.measured["right_hand"] - log.desired["right_hand"], axis=1)


@pytest.fixture(scope="module")
def characters() -> dict[str, tuple[RobotModel, PartMap]]:
    return {name: load_character(name) for name in ("hinge", "ball")}


@pytest.mark.parametrize("behavior", BEHAVIORS)
def test_ik_follows_the_paper_examples_as_well_as_on_the_hinge_character(
    characters: dict[str, tuple[RobotModel, PartMap]], behavior: str
) -> None:
    rms = {}
    logs = {}
    for name, (robot, part_map) in characters.items():
        log = run_behavior(behavior_file(behavior), person=demo_person(),
                           duration_s=DURATION_S, robot=robot, part_map=part_map)  # fmt: skip
        logs[name] = log
        rms[name] = float(np.sqrt(np.mean(hand_error(log) ** 2)))
    # the same behaviour ran: the same states at the same times
    assert logs["ball"].transitions == logs["hinge"].transitions
    assert len(logs["ball"].transitions) >= 3
    assert rms["ball"] <= 1.1 * rms["hinge"], rms
    assert float(hand_error(logs["ball"]).max()) < 0.02


def arm_sigma_min(robot: RobotModel, q: np.ndarray, columns: list[int]) -> float:
    """Smallest singular value [m] of the hand's 6D Jacobian on the arm's columns."""
    data = robot.model.createData()
    jac = pin.computeFrameJacobian(
        robot.model, data, q, robot.frame_id("r_hand"), pin.LOCAL_WORLD_ALIGNED
    )[:, columns]
    jac[3:] *= ARM_M
    return float(np.linalg.svd(jac, compute_uv=False).min())


def arm_columns(robot: RobotModel) -> list[int]:
    """Velocity columns of the right shoulder (3) and elbow (1)."""
    info = {j.name: j for j in robot.layout.joints}
    if "r_shoulder" in info:
        v = info["r_shoulder"].idx_v
        return [v, v + 1, v + 2, info["r_elbow"].idx_v]
    names = ("r_shoulder_pitch", "r_shoulder_roll", "r_shoulder_yaw", "r_elbow")
    return [info[n].idx_v for n in names]


def sweep(robot: RobotModel, part_map: PartMap, n: int = 300) -> list[np.ndarray]:
    """IK postures for hand targets all over the arm's reach (0.2-0.6 m from the shoulder,
    every direction); only the targets the IK reaches (1 mm) count."""
    ik = IkSolver(robot, part_map)
    shoulder = robot.frame_pose(part_map.rest_q, "r_upper_arm")[0]
    rng = np.random.default_rng(0)
    out = []
    for _ in range(n):
        d = rng.normal(size=3)
        target = shoulder + rng.uniform(0.2, 0.6) * d / np.linalg.norm(d)
        ik.targets.clear()
        ik.set_target("right_hand", target)
        res = ik.solve(part_map.rest_q, tol_m=1e-3)
        if res.success:
            out.append(res.q)
    return out


def test_the_ball_arm_never_loses_rank_the_hinge_shoulder_locks(
    characters: dict[str, tuple[RobotModel, PartMap]],
) -> None:
    ball, ball_map = characters["ball"]
    cols = arm_columns(ball)
    postures = sweep(ball, ball_map)
    assert len(postures) > 200  # most of the sphere of targets is reachable
    sigma = [arm_sigma_min(ball, q, cols) for q in postures]
    assert min(sigma) > RANK_BOUND_M, min(sigma)
    # ... and at any posture within the limits, not only the IK's
    rng = np.random.default_rng(1)
    assert min(arm_sigma_min(ball, ball.random_q(rng), cols) for _ in range(2000)) > RANK_BOUND_M

    hinge, hinge_map = characters["hinge"]
    cols = arm_columns(hinge)
    sigma = [arm_sigma_min(hinge, q, cols) for q in sweep(hinge, hinge_map)]
    assert min(sigma) < RANK_BOUND_M  # the sweep runs into the lock's neighbourhood
    roll = hinge.joint_index("r_shoulder_roll")
    assert hinge.lower[roll] < -np.pi / 2 < hinge.upper[roll]
    q = np.array(hinge_map.rest_q)
    q[hinge.joint_index("r_shoulder_pitch")] = 0.0
    q[roll] = -np.pi / 2  # the arm out to the side: yaw axis = pitch axis
    assert arm_sigma_min(hinge, q, cols) < 1e-9

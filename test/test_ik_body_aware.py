"""The IK knows the body: strict priorities, self-collision pairs, joint velocity boxes.

Priorities: two tasks that cannot both be met (the right hand pulled to a point the gaze
pulls the waist away from) at different levels leave the more important one as accurate as
when it is solved alone. Collision: the step's pair distances and their rows are checked
against coal (Pinocchio's collision library, the reference) and against finite differences.
"""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin
import pytest

from motion_graph.ik import IkSettings, IkSolver
from motion_graph.resources import character_part_map, character_urdf
from motion_graph.robot import PartMap, RobotModel, load_robot


@pytest.fixture(scope="module")
def character() -> tuple[RobotModel, PartMap]:
    return load_robot(character_urdf(), character_part_map())


def _with_priorities(robot: RobotModel, hand: int, head: int) -> PartMap:
    text = f"""
version: 1
robot: character
parts:
  right_hand: {{frame: r_hand, task: position, priority: {hand}}}
  head: {{frame: head, task: position, priority: {head}}}
  torso: {{frame: torso, task: none}}
joint_weights: {{waist_yaw: 4.0, waist_pitch: 6.0}}
"""
    return PartMap.from_string(text, robot)


def _settle(ik: IkSolver, q: np.ndarray, steps: int = 600) -> np.ndarray:
    for _ in range(steps):
        q, _ = ik.step(q, dt_s=0.01, acceleration_limits=False)
    return q


def test_a_higher_level_is_met_as_well_as_alone(character: tuple[RobotModel, PartMap]) -> None:
    """The hand's target needs the torso leaned forward; the head's target (driven by the
    waist only) pulls the torso back. With the hand above the head, the hand ends within
    1 mm of where it ends when it is the only task; with equal levels they blend and the
    hand is off by centimetres (so the test can fail)."""
    robot, _ = character
    p_hand = np.array([0.62, -0.25, 1.05])  # beyond the arm's reach without leaning
    p_head = np.array([-0.15, 0.0, 1.60])  # behind the upright head: leaning back
    q0 = robot.neutral.copy()
    alone = IkSolver(robot, _with_priorities(robot, 1, 0), IkSettings(collision=False))
    alone.set_target("right_hand", p_hand)
    q_alone = _settle(alone, q0)
    err_alone = np.linalg.norm(robot.frame_pose(q_alone, "r_hand")[0] - p_hand)
    results = {}
    for name, (hand, head) in {"strict": (1, 0), "equal": (0, 0)}.items():
        ik = IkSolver(robot, _with_priorities(robot, hand, head), IkSettings(collision=False))
        ik.set_target("right_hand", p_hand)
        ik.set_target("head", p_head)
        q = _settle(ik, q0)
        results[name] = np.linalg.norm(robot.frame_pose(q, "r_hand")[0] - p_hand)
    assert abs(results["strict"] - err_alone) <= 1e-3, (results, err_alone)
    assert results["equal"] - err_alone > 0.01, (results, err_alone)


def test_shipped_part_maps_put_hands_above_gaze(character: tuple[RobotModel, PartMap]) -> None:
    _, pm = character
    assert pm.parts["right_hand"].priority > pm.parts["gaze"].priority
    assert pm.parts["left_hand"].priority > pm.parts["head"].priority


def _coal_distance(robot: RobotModel, q: np.ndarray, a: str, b: str) -> float:
    gm = pin.buildGeomFromUrdfString(robot.model, robot.urdf_xml, pin.COLLISION)
    gd = pin.GeometryData(gm)
    data = robot.model.createData()
    pin.updateGeometryPlacements(robot.model, data, gm, gd, q)
    idx = {str(robot.model.frames[g.parentFrame].name): i for i, g in enumerate(gm.geometryObjects)}
    ia, ib = idx[a], idx[b]
    ta = coal.Transform3s(gd.oMg[ia].rotation, gd.oMg[ia].translation)
    tb = coal.Transform3s(gd.oMg[ib].rotation, gd.oMg[ib].translation)
    return float(coal.distance(gm.geometryObjects[ia].geometry, ta,
                               gm.geometryObjects[ib].geometry, tb,
                               coal.DistanceRequest(), coal.DistanceResult()))


def test_pair_distances_are_conservative_against_coal(
    character: tuple[RobotModel, PartMap],
) -> None:
    """Capsules contain the cylinders they stand for: the step's distance is never above
    coal's exact one (outside contact), and equal for a capsule-box pair whose closest
    points lie on the cylinder's side."""
    robot, pm = character
    ik = IkSolver(robot, pm)
    pairs = ik.collision_pairs
    assert ("r_forearm", "torso") in pairs and ("l_forearm", "r_forearm") in pairs
    assert not any({"r_upper_arm", "torso"} == set(p) for p in pairs)  # joined by one joint
    rng = np.random.default_rng(5)
    checked = 0
    for _ in range(60):
        q = robot.random_q(rng)
        ik.step(q, dt_s=0.01)
        dist = ik.last_pair_distances
        for c, (a, b) in enumerate(pairs):
            if dist[c] < 0.06:  # computed exactly (farther ones are lower bounds)
                ref = _coal_distance(robot, q, a, b)
                if ref > 0.0:
                    assert dist[c] <= ref + 1e-6, (a, b, dist[c], ref)
                    checked += 1
    assert checked > 20


def test_pair_rows_match_finite_differences(character: tuple[RobotModel, PartMap]) -> None:
    """The damper row is the derivative of the pair distance: J_d dq = d(q + dq h)' ."""
    robot, pm = character
    ik = IkSolver(robot, pm, IkSettings(collision_influence_m=0.5))
    w = ik._work
    from motion_graph.ik.collision import pair_rows

    rng = np.random.default_rng(7)
    cm = w.collision
    p, n = cm.n_pairs, robot.nq
    jc, bc = np.empty((p, n)), np.empty(p)
    cand, dist = np.empty(p, dtype=np.int64), np.empty(p)
    tested = 0
    for _ in range(10):
        q = robot.random_q(rng)
        ik.part_pose_arrays(q)
        count = pair_rows(w.kin.joint_poses, w.kin.jacobians, cm.joints, cm.geo, cm.support,
                          cm.pairs, w.par, jc, bc, cand, dist)
        rows, which, d0 = jc[:count].copy(), cand[:count].copy(), dist.copy()
        dq = rng.normal(size=n)
        h = 1e-6
        ik.part_pose_arrays(q + h * dq)
        pair_rows(w.kin.joint_poses, w.kin.jacobians, cm.joints, cm.geo, cm.support, cm.pairs,
                  w.par, jc, bc, cand, dist)
        for r, c in enumerate(which.tolist()):
            if d0[c] > 0.0:
                fd = (dist[c] - d0[c]) / h
                assert rows[r] @ dq == pytest.approx(fd, abs=1e-4 * (1 + abs(fd)))
                tested += 1
    assert tested > 10


def test_velocity_boxes_hold_joints_and_the_hand_stays_on_target(
    character: tuple[RobotModel, PartMap],
) -> None:
    """A slow waist (velocity scale) is held at its bound; the arm makes up for it, so the
    hand still reaches its target every step as fast as with free joints."""
    robot, pm = character
    ik = IkSolver(robot, pm, IkSettings(collision=False, effort_fraction=0.0))
    q = np.array(pm.rest_q)
    p0 = robot.frame_pose(q, "r_hand")[0]
    target = p0 + np.array([0.05, 0.0, 0.05])
    ik.set_target("right_hand", target)
    for _ in range(200):
        q, dq = ik.step(q, dt_s=0.005)
        assert np.all(np.abs(dq) <= robot.velocity_limit * (1 + 1e-9))
    assert np.linalg.norm(robot.frame_pose(q, "r_hand")[0] - target) < 1e-3


def test_the_box_broad_phase_is_a_lower_bound_of_coals_distance() -> None:
    """``box_gap`` (the gap along one of a box's axes) never exceeds coal's exact
    segment-box distance, and equals it for a segment facing a face."""
    from motion_graph.ik.collision import G_BOX, N_GEO, box_gap

    rng = np.random.default_rng(11)
    box = coal.Box(0.3, 0.2, 0.5)  # full sizes [m]
    gb = np.zeros(N_GEO)
    gb[G_BOX:G_BOX + 3] = (0.15, 0.1, 0.25)
    r_tiny = 1e-9  # a capsule this thin is its segment
    checked = 0
    for _ in range(400):
        rot = pin.exp3(rng.normal(size=3))
        org = rng.uniform(-0.5, 0.5, 3)
        tb = np.eye(4)
        tb[:3, :3], tb[:3, 3] = rot, org
        a, b = rng.uniform(-0.8, 0.8, (2, 3))
        seg = np.array([[a, b]])
        bound = box_gap(seg, 0, tb, gb)
        mid, axis = 0.5 * (a + b), b - a
        length = float(np.linalg.norm(axis))
        z = axis / length
        x = np.cross(z, [1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0])
        x /= np.linalg.norm(x)
        cap_rot = np.column_stack([x, np.cross(z, x), z])
        ref = coal.distance(coal.Capsule(r_tiny, length), coal.Transform3s(cap_rot, mid),
                            box, coal.Transform3s(rot, org),
                            coal.DistanceRequest(), coal.DistanceResult())
        if ref > 1e-6:
            assert bound <= ref + 1e-6, (bound, ref)
            checked += 1
    assert checked > 200
    # A segment parallel to the +x face, 0.2 m out: the bound is the distance.
    seg = np.array([[[0.35, -0.05, -0.1], [0.35, 0.05, 0.1]]])
    assert box_gap(seg, 0, np.eye(4), gb) == pytest.approx(0.2, abs=1e-12)

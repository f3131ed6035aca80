"""Benchmarks of the body-aware IK (issue 15): collisions, priorities, effort saturation.

- ``self_collision_min_mm``: the smallest distance between two links that are not joined by
  one joint, over a ``greet_and_match`` run on the MuJoCo body (:func:`greet_person`),
  measured on the simulated postures with MuJoCo's own geometry and distance code
  (``mj_geomDistance``), not the IK's capsules.
- ``priority_higher_error_mm``: two conflicting tasks (the hand beyond reach without
  leaning, the head pulled back), the hand above the head: how much further the hand ends
  from its target than when it is the only task [mm].
- ``effort_saturated_fraction``: the gaze-jump case (:func:`gaze_jump_person`): share of the
  control ticks in which some joint's motor torque sits at its effort limit.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from motion_graph.bodies.mujoco_body import MujocoBody
from motion_graph.demo.runner import load_character, run_behavior
from motion_graph.ik import IkSettings, IkSolver
from motion_graph.resources import behavior_file
from motion_graph.robot import PartMap, RobotModel
from motion_graph.sim.person import PersonKeyframe, ScriptedPerson

Results = dict[str, object]
RATE_HZ = 200.0
SATURATED = 0.999
"""A torque at this share of its limit or more counts as saturated."""


def greet_person() -> ScriptedPerson:
    """Walks up (the wave), offers the right hand, moves it across and down, lets it drop."""
    a, b = (0.42, -0.32, 1.22), (0.42, 0.04, 1.22)
    k = [PersonKeyframe(0.0, (3.0, 0.0), present=False), PersonKeyframe(0.5, (3.0, 0.0)),
         PersonKeyframe(3.0, (1.1, 0.0)), PersonKeyframe(8.0, (0.95, 0.0)),
         PersonKeyframe(8.5, (0.95, 0.0), r_wrist=a), PersonKeyframe(10.0, (0.95, 0.0), r_wrist=b),
         PersonKeyframe(11.5, (0.95, 0.0), r_wrist=a),
         PersonKeyframe(13.0, (0.95, 0.0), r_wrist=(0.40, -0.25, 1.0)),
         PersonKeyframe(14.0, (0.95, 0.0)), PersonKeyframe(20.0, (0.95, 0.0))]
    return ScriptedPerson(k)


def gaze_jump_person() -> ScriptedPerson:
    """Stands in front; at 2 s a hand appears low on the right.

    The gaze jumps from the face to the hand and the hand reaches for it (the character
    leans to look down).
    """
    k = [PersonKeyframe(0.0, (0.95, 0.0)), PersonKeyframe(2.0, (0.95, 0.0)),
         PersonKeyframe(2.01, (0.95, 0.0), r_wrist=(0.45, -0.30, 0.95)),
         PersonKeyframe(5.0, (0.95, 0.0), r_wrist=(0.45, -0.30, 0.95))]
    return ScriptedPerson(k)


def _geom_pairs(body: MujocoBody) -> list[tuple[int, int]]:
    """Collision geom pairs of bodies MuJoCo lets collide (not parent-child, not excluded)."""
    m = body.model
    excluded = {(int(a), int(b)) for a, b in zip(m.exclude_signature >> 16,
                                                  m.exclude_signature & 0xFFFF, strict=True)}
    geoms = [g for g in range(m.ngeom) if m.geom_contype[g] or m.geom_conaffinity[g]]
    geoms = [g for g in geoms if m.geom_bodyid[g] != 0]  # not the floor
    pairs = []
    for i, ga in enumerate(geoms):
        for gb in geoms[i + 1:]:
            ba, bb = int(m.geom_bodyid[ga]), int(m.geom_bodyid[gb])
            if ba == bb or m.body_parentid[ba] == bb or m.body_parentid[bb] == ba:
                continue
            if (min(ba, bb), max(ba, bb)) in excluded or (ba, bb) in excluded:
                continue
            if m.body_weldid[ba] == m.body_weldid[bb]:
                continue  # rigidly joined links (the legs and the pelvis)
            pairs.append((ga, gb))
    return pairs


def min_link_distance_m(body: MujocoBody, postures: np.ndarray) -> float:
    """Smallest distance [m] between collision geoms of non-adjacent links over postures."""
    m = body.model
    data = mujoco.MjData(m)
    pairs = _geom_pairs(body)
    fromto = np.zeros(6)
    best = math.inf
    qadr = body.character.qpos_adr
    order = [body.character.joint_names.index(n) for n in body.joint_names]
    for q in postures:
        data.qpos[qadr[order]] = q
        mujoco.mj_kinematics(m, data)
        for ga, gb in pairs:
            best = min(best, mujoco.mj_geomDistance(m, data, ga, gb, 0.2, fromto))
    return best


def self_collision_min_mm(duration_s: float = 20.0) -> float:
    """``self_collision_min_mm`` (module docstring)."""
    robot, pm = load_character()
    body = MujocoBody.for_character()
    log = run_behavior(behavior_file("greet_and_match"), person=greet_person(),
                       duration_s=duration_s, body=body, rate_hz=RATE_HZ, robot=robot,
                       part_map=pm)
    return 1e3 * min_link_distance_m(body, log.q_meas)


def _priority_map(robot: RobotModel, hand: int, head: int) -> PartMap:
    return PartMap.from_string(f"""
version: 1
robot: character
parts:
  right_hand: {{frame: r_hand, task: position, priority: {hand}}}
  head: {{frame: head, task: position, priority: {head}}}
joint_weights: {{waist_yaw: 4.0, waist_pitch: 6.0}}
""", robot)


def priority_higher_error_mm() -> float:
    """``priority_higher_error_mm`` (module docstring; the test's case)."""
    robot, _ = load_character()
    p_hand, p_head = np.array([0.62, -0.25, 1.05]), np.array([-0.15, 0.0, 1.60])
    errors = []
    for with_head in (False, True):
        ik = IkSolver(robot, _priority_map(robot, 1, 0), IkSettings(collision=False))
        ik.set_target("right_hand", p_hand)
        if with_head:
            ik.set_target("head", p_head)
        q = robot.neutral.copy()
        for _ in range(600):
            q, _ = ik.step(q, dt_s=0.01, acceleration_limits=False)
        errors.append(float(np.linalg.norm(robot.frame_pose(q, "r_hand")[0] - p_hand)))
    return 1e3 * abs(errors[1] - errors[0])


def effort_saturated_fraction(duration_s: float = 5.0) -> float:
    """``effort_saturated_fraction`` (module docstring)."""
    robot, pm = load_character()
    body = MujocoBody.for_character()
    limit = body.torque_limit_nm
    saturated = []

    def tick(_t: float) -> None:
        saturated.append(bool(np.any(np.abs(body.applied_torque()) >= SATURATED * limit)))

    run_behavior(behavior_file("greet_and_match"), person=gaze_jump_person(),
                 duration_s=duration_s, body=body, rate_hz=RATE_HZ, robot=robot, part_map=pm,
                 on_tick=tick)
    return float(np.mean(saturated))


def body_aware_results(quick: bool) -> Results:
    """The keys of this module."""
    return {
        "self_collision_min_mm": self_collision_min_mm(12.0 if quick else 20.0),
        "priority_higher_error_mm": priority_higher_error_mm(),
        "effort_saturated_fraction": effort_saturated_fraction(),
    }

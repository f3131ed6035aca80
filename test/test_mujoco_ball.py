"""The ball-jointed character's MuJoCo body: PD on SO(3), against Pinocchio and physics.

The body (urdf/ball_character.urdf + config/mujoco_body_ball.yaml) has six MuJoCo ball joints
driven by tau = kp log(R^T R*) + kd (w* - w) + g(q), clipped (motion_graph/bodies/ball_pd.py),
and two hinge elbows. Expected values come from Pinocchio (frames, gravity) and from the
gains and inertias (tracking error), not from the body itself.
"""

from __future__ import annotations

import itertools
from dataclasses import replace
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from motion_graph.bodies.base import Body
from motion_graph.bodies.mujoco_body import MujocoBody
from motion_graph.bodies.mujoco_config import GainRule, MujocoBodyConfig, load_mujoco_config
from motion_graph.bodies.mujoco_model import build_mujoco_model
from motion_graph.robot import PartMap, RobotModel
from motion_graph.robot.joints import JointInfo

ROOT = Path(__file__).resolve().parents[1]
URDF = ROOT / "urdf" / "ball_character.urdf"
CONFIG = ROOT / "config" / "mujoco_body_ball.yaml"


@pytest.fixture(scope="module")
def robot() -> RobotModel:
    return RobotModel.from_urdf(URDF, base_position=(0.0, 0.0, 0.95))


@pytest.fixture(scope="module")
def config() -> MujocoBodyConfig:
    return load_mujoco_config(CONFIG)


def make_body(robot: RobotModel, config: MujocoBodyConfig) -> MujocoBody:
    return MujocoBody(build_mujoco_model(URDF, config), robot.joint_names)


@pytest.fixture()
def body(robot: RobotModel, config: MujocoBodyConfig) -> MujocoBody:
    return make_body(robot, config)


def joint(robot: RobotModel, name: str) -> JointInfo:
    return next(j for j in robot.layout.joints if j.name == name)


def free_posture(robot: RobotModel, body: MujocoBody, rng: np.random.Generator) -> np.ndarray:
    """A random posture within the limits with no contact (self or floor)."""
    while True:
        q = robot.random_q(rng)
        body.set_posture_kinematic(q)
        mujoco.mj_collision(body.model, body.data)
        if body.data.ncon == 0:
            return q


def test_is_a_body_with_ball_joints(robot: RobotModel, body: MujocoBody) -> None:
    assert isinstance(body, Body)
    kinds = {n: int(body.model.jnt_type[i]) for i, n in enumerate(body.character.joint_names)}
    balls = [n for n, b in zip(body.character.joint_names, body.character.ball, strict=True) if b]
    assert sorted(balls) == sorted(b.name for _, b in robot.layout.balls)
    assert all(kinds[n] == mujoco.mjtJoint.mjJNT_BALL for n in balls)
    assert kinds["r_elbow"] == mujoco.mjtJoint.mjJNT_HINGE
    assert (body.model.nq, body.model.nv) == (robot.nq, robot.nv)
    r = body.read()
    assert r.q.shape == (robot.nq,) and r.dq.shape == (robot.nv,)


def test_every_link_agrees_with_pinocchio(robot: RobotModel, body: MujocoBody) -> None:
    """Every MuJoCo body that is a link of the model sits where Pinocchio puts it (1e-6 m)."""
    links = [str(body.model.body(i).name) for i in range(1, body.model.nbody)]
    links = [n for n in links if robot.has_frame(n)]
    assert {"torso", "head", "r_upper_arm", "r_forearm", "r_hand_link", "r_hand"} <= set(links)
    rng = np.random.default_rng(7)
    worst_p = worst_r = 0.0
    for _ in range(200):
        q = robot.random_q(rng)
        body.set_posture_kinematic(q)
        for name in links:
            p, rot = robot.frame_pose(q, name)
            b = body.model.body(name).id
            worst_p = max(worst_p, float(np.abs(body.data.xpos[b] - p).max()))
            worst_r = max(worst_r, float(np.abs(body.data.xmat[b].reshape(3, 3) - rot).max()))
    assert worst_p < 1e-6 and worst_r < 1e-6
    # the twin's links between the hinges are massless and ride with the ball joint
    assert body.model.body("r_shoulder_pitch_link").mass == 0.0


def test_masses_equal_the_urdf(robot: RobotModel, body: MujocoBody) -> None:
    total = sum(i.mass for i in robot.model.inertias)
    assert float(body.model.body_mass.sum()) == pytest.approx(total, abs=1e-9)


def test_holds_a_posture_against_gravity(robot: RobotModel, body: MujocoBody) -> None:
    """With g(q) compensated the PD's equilibrium is the target itself: it holds exactly."""
    rng = np.random.default_rng(3)
    for _ in range(5):
        q0 = free_posture(robot, body, rng)
        body.reset(q0)
        body.send(q0, np.zeros(robot.nv))
        body.advance(2.0)
        r = body.read()
        assert np.abs(robot.difference(q0, r.q)).max() < 1e-9
        assert np.abs(r.dq).max() < 1e-9


def test_without_compensation_the_sag_is_kp_inverse_gravity(
    robot: RobotModel, config: MujocoBodyConfig
) -> None:
    """Without g(q) the equilibrium is kp log(R^T R*) = g(q) per ball joint (kp (q* - q) =
    g(q) at the elbows): gravity from Pinocchio at the measured posture, in each joint's
    own frame (spherical joints' velocity convention)."""
    body = make_body(robot, replace(config, gravity_compensation=False))
    rng = np.random.default_rng(5)
    q0 = free_posture(robot, body, rng)
    body.reset(q0)
    body.send(q0, np.zeros(robot.nv))
    body.advance(4.0)
    r = body.read()
    g = pin.computeGeneralizedGravity(robot.model, robot.model.createData(), r.q)
    pd = body.kp * robot.difference(r.q, q0)  # log(R^T R*) per ball joint, q* - q per hinge
    assert np.all(np.abs(body.applied_torque()) < body.torque_limit_nm)  # no saturation
    np.testing.assert_allclose(pd, g, atol=1e-6)
    assert np.abs(g).max() > 1.0  # a real load


def test_the_torque_turns_the_joint_toward_its_target(
    robot: RobotModel, config: MujocoBodyConfig
) -> None:
    """No gravity, no contacts: a shoulder 0.05 rad from its target gets the torque along the
    rotation toward it (kp log(R^T R*) = +0.05 kp n at rest), its error shrinks, it settles."""
    cfg = replace(config, gravity_m_s2=(0.0, 0.0, 0.0), contacts=False)
    body = make_body(robot, cfg)
    sh = joint(robot, "r_shoulder")
    q0 = np.array(robot.neutral)
    n = np.array([0.3, -0.8, 0.52]) / np.linalg.norm([0.3, -0.8, 0.52])
    target = q0.copy()
    target[sh.idx_q : sh.idx_q + 4] = pin.Quaternion(pin.exp3(0.05 * n)).coeffs()
    body.reset(q0)
    body.send(target, np.zeros(robot.nv))
    body.advance(body.timestep_s)
    tau = body.applied_torque()[sh.idx_v : sh.idx_v + 3]  # the first step's, from rest
    kp = body.kp[sh.idx_v]
    assert np.all(np.abs(tau) < body.torque_limit_nm[sh.idx_v : sh.idx_v + 3])  # unclipped
    np.testing.assert_allclose(tau, kp * 0.05 * n, rtol=0, atol=1e-9 * kp)
    err = [0.05]
    for _ in range(50):
        body.advance(body.timestep_s)
        err.append(float(np.linalg.norm(robot.difference(body.read().q, target))))
    assert all(b < a for a, b in itertools.pairwise(err))
    body.advance(3.0)
    assert np.linalg.norm(robot.difference(body.read().q, target)) < 1e-6


def test_tracks_a_moving_target_rotation(robot: RobotModel, body: MujocoBody) -> None:
    """The shoulder follows R*(t) = R0 exp(θ(t) n), θ = A (1 - cos 2πft), with ω* = θ' n.

    Without acceleration feed-forward the error is the inertial torque over the stiffness:
    |e| <= (I α + I ω²) / (kp - I (2πf)²), with I the shoulder's largest inertia (0.41
    kg·m², config/mujoco_body_ball.yaml), α = A (2πf)² and ω = 2πfA the target's peak
    acceleration and speed (the gyroscopic and Coriolis torques are below I ω²).
    """
    sh = joint(robot, "r_shoulder")
    amp, f = 0.4, 0.5
    n = np.array([0.2, -1.0, 0.3]) / np.linalg.norm([0.2, -1.0, 0.3])
    q0 = PartMap.load(ROOT / "config" / "part_maps" / "ball_character.yaml", robot).rest_q
    q0 = np.array(q0)
    r0 = pin.Quaternion(q0[sh.idx_q : sh.idx_q + 4]).toRotationMatrix()
    body.reset(q0)
    dt = 0.005
    worst = 0.0
    for k in range(round(4.0 / dt)):
        t = k * dt
        th = amp * (1 - np.cos(2 * np.pi * f * t))
        dth = amp * 2 * np.pi * f * np.sin(2 * np.pi * f * t)
        q = q0.copy()
        q[sh.idx_q : sh.idx_q + 4] = pin.Quaternion(r0 @ pin.exp3(th * n)).coeffs()
        dq = np.zeros(robot.nv)
        dq[sh.idx_v : sh.idx_v + 3] = dth * n
        body.send(q, dq)
        body.advance(dt)
        meas = body.read().q[sh.idx_q : sh.idx_q + 4]
        r_meas = pin.Quaternion(meas).toRotationMatrix()
        t_next = t + dt
        r_tgt = r0 @ pin.exp3(amp * (1 - np.cos(2 * np.pi * f * t_next)) * n)
        worst = max(worst, float(np.linalg.norm(pin.log3(r_meas.T @ r_tgt))))
    inertia, kp = 0.4114, body.kp[sh.idx_v]
    w2 = (2 * np.pi * f) ** 2
    bound = (inertia * amp * w2 + inertia * amp**2 * w2) / (kp - inertia * w2)
    print(f"tracking: worst {worst:.5f} rad, bound {bound:.5f} rad")
    assert worst < bound, (worst, bound)
    assert worst > 0.1 * bound  # the bound is the right size, not a loose one


def test_torque_limit_clips_the_law(robot: RobotModel, config: MujocoBodyConfig) -> None:
    """A shoulder limited to 5 N·m per axis cannot hold the arm forward (10 N·m of gravity)."""
    weak = GainRule("r_shoulder", torque_limit_nm=5.0)
    body = make_body(robot, replace(config, rules=(*config.rules, weak)))
    sh = joint(robot, "r_shoulder")
    q = np.array(robot.neutral)
    q[sh.idx_q : sh.idx_q + 4] = pin.Quaternion(pin.exp3(np.array([0.0, -np.pi / 2, 0.0]))).coeffs()
    body.reset(q)
    body.send(q, np.zeros(robot.nv))
    np.testing.assert_array_equal(body.torque_limit_nm[sh.idx_v : sh.idx_v + 3], 5.0)
    for _ in range(300):
        body.advance(body.timestep_s)
        assert np.all(np.abs(body.applied_torque()[sh.idx_v : sh.idx_v + 3]) <= 5.0 * (1 + 1e-9))
    assert np.linalg.norm(robot.difference(q, body.read().q)) > 0.05  # it sags


def test_shipped_limits_are_the_hinges_efforts(robot: RobotModel, body: MujocoBody) -> None:
    np.testing.assert_array_equal(body.torque_limit_nm, robot.effort_limit)


def test_a_minute_of_moving_commands_stays_finite(robot: RobotModel, body: MujocoBody) -> None:
    """Random smooth rotations of every joint for 60 s: no instability, no NaN."""
    rng = np.random.default_rng(11)
    a, b = robot.random_q(rng), robot.random_q(rng)
    body.reset(a)
    dt = 0.005
    for k in range(round(60.0 / dt)):
        if k % 400 == 0:
            a, b = b, robot.random_q(rng)
        s = (k % 400) / 400.0
        v = robot.difference(a, b)
        q = robot.integrate(a, s * v)
        body.send(q, v / 2.0)
        body.advance(dt)
    r = body.read()
    assert np.all(np.isfinite(r.q)) and np.all(np.isfinite(r.dq))


def test_the_renderer_draws_the_ball_character(tmp_path: Path) -> None:
    """The README's picture: render_contact_sheet runs a behaviour on the ball body."""
    from motion_graph.demo.render import RenderError, render_contact_sheet

    try:
        out = render_contact_sheet(tmp_path / "ball.png", "wave", duration_s=1.2, frames=2,
                                   columns=2, width=120, height=150, start_s=0.5,
                                   character="ball")
    except RenderError as exc:
        pytest.skip(f"no offscreen OpenGL here: {exc}")
    assert out.is_file() and out.stat().st_size > 10_000


def test_the_readme_shows_the_ball_character_and_design_explains_the_conventions() -> None:
    root = ROOT
    picture = "docs/images/ball_wave_contact_sheet.png"
    assert f"]({picture})" in (root / "README.md").read_text(encoding="utf-8")
    assert (root / picture).stat().st_size > 100_000
    design = (root / "docs" / "design.md").read_text(encoding="utf-8")
    assert "## Joint conventions: the hinge and the ball-jointed character" in design

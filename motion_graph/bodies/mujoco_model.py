"""The MuJoCo model of a character: built from the same URDF the IK uses, plus PD actuators.

:func:`build_mujoco_model` loads the URDF with MuJoCo's own URDF importer (``MjSpec``), so
joint names, axes, limits, link frames and inertias are exactly the URDF's, then adds what a
URDF cannot say:

* the root link is welded to the world at ``base_position_m`` (a fixed base);
* every URDF link stays a MuJoCo body (``fusestatic`` off), so fixed tip frames such as
  ``r_hand`` or ``gaze`` keep their names; sites are added at the link frames listed in the
  config, so their world positions can be read;
* visual geoms are kept for looks (group 1, no contacts); collision geoms (group 0) collide
  with each other and with an optional floor plane, except links joined by one joint:
  MuJoCo skips parent-child pairs, and ``joint_neighbour_filter`` extends that to joints
  made of several hinges chained through geometry-free links (shoulder, elbow, wrist);
* joint limits are MuJoCo limit constraints with a short time constant
  (``limit_timeconst_s``): near-hard stops;
* inertias come from the URDF ``<inertial>`` only (a link without one is massless, as in
  Pinocchio), never from the geoms;
* one PD actuator per joint (see below), gravity on, the configured integrator and step.

Every URDF revolute joint stays one MuJoCo hinge, so the kinematics agree with Pinocchio's
exactly. A ball joint the URDF declares (``<ball_joint>``, the convention of
:mod:`motion_graph.robot.ball_joints`) becomes one MuJoCo ball joint, as it becomes one
Pinocchio spherical joint: its first hinge turns into the ball joint, the other two are
removed and the twin's links between them stay as massless bodies welded to it (the
character's hinge shoulders of urdf/character.urdf are plain hinges and stay hinges). A
ball joint's limits are its swing-twist limits, which the IK keeps; MuJoCo's own ball limit
(a cone on the rotation angle) is not used.

PD control, in native MuJoCo actuators, so ``MujocoBody.advance`` runs all physics steps of a
control tick in one call (measured here: about twice as fast as setting a Python-computed
torque before every 1 ms step, which also integrates the damping explicitly). Per joint
``i``::

    tau_i = clip(kp_i (q*_i - q_i) + kd_i (dq*_i - dq_i) + g_i(q), -tau_max_i, tau_max_i)

* The PD part is one ``general`` actuator with gain 1 and affine bias ``[0, -kp, -kd]`` on
  the joint; its control is ``kp q* + kd dq*`` [N·m], set by :class:`MujocoBody.send`. The
  velocity term is inside the actuator bias, so the ``implicitfast`` integrator treats the
  damping implicitly: stiff damping on light links (the hand) stays stable at 1 ms.
* ``g(q)`` is optional gravity compensation: MuJoCo's body ``gravcomp`` routed through the
  actuators (joint ``actuatorgravcomp``), i.e. the motors supply the torque that holds the
  measured posture against gravity. Without it a PD joint sags by ``kp^-1 g(q)`` (about
  0.03 rad at a horizontal shoulder, 0.05 rad at the wrist with the gains shipped), which
  is centimetres at the hand; with it the equilibrium is exactly ``q*``. Only gravity is
  compensated, not the Coriolis and centrifugal terms of ``qfrc_bias``: they vanish at rest,
  are small at these speeds, and a velocity-dependent feed-forward evaluated explicitly at
  the measured velocity would undo part of the implicit damping.
* The clip is the joint's actuator force range (``actuatorfrcrange``), which MuJoCo applies to
  the sum of the PD force and the gravity compensation. Its default is the URDF ``effort``.

A ball joint gets PD on SO(3) instead (:mod:`motion_graph.bodies.ball_pd`): three actuators
(gear = its x, y, z axis) with the damping in their bias, as above, and controls set every
physics step from ``kp log(Rᵀ R*)``; gravity compensation goes through them too, and the
clip, per axis, is computed with the law (MuJoCo has no actuator force range for ball
joints).

URDF velocity limits are not enforced by the simulation (the trajectories and the IK respect
them). URDF meshes are not supported (the character has none).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from motion_graph.bodies.mujoco_config import INTEGRATORS, MujocoBodyConfig
from motion_graph.errors import ConfigError, RobotModelError
from motion_graph.geometry import FloatArray
from motion_graph.robot.ball_joints import read_ball_joints


# ----------------------------------------------------------------------------- the model
@dataclass(frozen=True)
class MujocoCharacter:
    """A compiled MuJoCo character and where its joints, actuators and sites are.

    Joint arrays are in :attr:`joint_names` order: the URDF's (MuJoCo's) joint order.

    Attributes:
        model: The compiled ``mujoco.MjModel``.
        joint_names: Joint names (hinges and ball joints), in MuJoCo order.
        qpos_adr: First ``qpos`` index of each joint (a ball joint's quaternion
            ``(w, x, y, z)`` starts there).
        dof_adr: First ``qvel`` index of each joint.
        actuator_ids: PD actuator of each joint (a ball joint's first of three).
        lower: Lower joint limits [rad] (-inf for ball joints: swing-twist limits).
        upper: Upper joint limits [rad] (+inf for ball joints).
        axes: Joint axes in their link frames (unit vectors), shape (n, 3); zero for ball
            joints.
        kp: Position gains [N·m/rad].
        kd: Velocity gains [N·m·s/rad].
        torque_limit_nm: Motor torque limits [N·m] (a ball joint's largest).
        site_ids: Site index by link frame name.
        config: The config it was built with.
        urdf: Where the URDF came from.
        ball: Whether each joint is a ball joint.
        ball_torque_limit_nm: A ball joint's torque limit about its x, y, z axes [N·m]
            (zeros for hinges), shape (n, 3).
    """

    model: Any
    joint_names: tuple[str, ...]
    qpos_adr: np.ndarray
    dof_adr: np.ndarray
    actuator_ids: np.ndarray
    lower: FloatArray
    upper: FloatArray
    axes: FloatArray
    kp: FloatArray
    kd: FloatArray
    torque_limit_nm: FloatArray
    site_ids: Mapping[str, int] = field(default_factory=dict)
    config: MujocoBodyConfig = field(default_factory=MujocoBodyConfig)
    urdf: str = ""
    ball: tuple[bool, ...] = ()
    ball_torque_limit_nm: FloatArray = field(default_factory=lambda: np.zeros((0, 3)))


def _mujoco_urdf(xml: str, source: str) -> str:
    """Return the URDF with a ``<mujoco><compiler/>`` block that keeps every link and visual."""
    try:
        root = ET.fromstring(xml)
    except ET.ParseError as exc:
        raise RobotModelError(f"{source}: invalid URDF XML: {exc}") from exc
    if root.tag != "robot":
        raise RobotModelError(f"{source}: not a URDF: root element is <{root.tag}>, not <robot>")
    ext = root.find("mujoco")
    if ext is None:
        ext = ET.SubElement(root, "mujoco")
    compiler = ext.find("compiler")
    if compiler is None:
        compiler = ET.SubElement(ext, "compiler")
    compiler.set("fusestatic", "false")  # keep tip frames (r_hand, gaze) as named bodies
    compiler.set("discardvisual", "false")  # visual geoms for looks
    compiler.set("inertiafromgeom", "false")  # masses from <inertial> only, as Pinocchio does
    return ET.tostring(root, encoding="unicode")


def _add_scenery(spec: Any, floor: bool) -> None:
    """Floor, light and a front camera: only for looks and contacts with the floor."""
    spec.visual.headlight.ambient = [0.4, 0.4, 0.4]
    spec.visual.global_.offwidth = 1280  # offscreen rendering up to 1280 x 960 px
    spec.visual.global_.offheight = 960
    spec.add_texture(
        name="sky",
        type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
        rgb1=[0.75, 0.85, 0.95],
        rgb2=[0.25, 0.3, 0.4],
        width=256,
        height=256,
    )
    spec.worldbody.add_light(
        name="sun", pos=[1.5, -1.0, 3.0], dir=[-0.45, 0.3, -0.85], diffuse=[0.7, 0.7, 0.7]
    )
    spec.worldbody.add_camera(
        name="front", pos=[2.6, 0.0, 1.35], xyaxes=[0, 1, 0, -0.08, 0, 1], fovy=45.0
    )
    if floor:
        spec.add_texture(
            name="grid",
            type=mujoco.mjtTexture.mjTEXTURE_2D,
            builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
            rgb1=[0.82, 0.82, 0.80],
            rgb2=[0.68, 0.68, 0.66],
            width=256,
            height=256,
        )
        mat = spec.add_material(name="floor", texrepeat=[6, 6], reflectance=0.05)
        mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "grid"
        spec.worldbody.add_geom(
            name="floor",
            type=mujoco.mjtGeom.mjGEOM_PLANE,
            size=[3.0, 3.0, 0.05],
            material="floor",
        )


def _collides(body: Any) -> bool:
    return any(g.contype or g.conaffinity for g in body.geoms)


def _joint_neighbours(spec: Any) -> list[tuple[str, str]]:
    """Link pairs joined by one (multi-hinge) joint that MuJoCo's parent filter misses.

    MuJoCo never lets a body collide with its parent: geometry always overlaps near a
    joint. A ball joint built from hinges (the paper's shoulders) puts geometry-free links
    between the two real limbs, so the limb and the torso would collide although they are
    joined by one joint. For every link with collision geometry, this walks up through
    ancestors without collision geometry to the first that has some, and pairs the two
    when that is not already the parent.
    """
    pairs: list[tuple[str, str]] = []
    for body in spec.bodies:
        if body.name == "world" or not _collides(body):
            continue
        parent = body.parent
        up = parent
        while up is not None and up.name != "world" and not _collides(up):
            up = up.parent
        if up is not None and up.name not in ("world", parent.name):
            pairs.append((str(up.name), str(body.name)))
    return pairs


def build_mujoco_model(
    urdf: str | Path, config: MujocoBodyConfig | None = None, *, xml: str | None = None
) -> MujocoCharacter:
    """Build the MuJoCo character from a URDF.

    Args:
        urdf: URDF file (or, with ``xml``, just the name used in messages).
        config: Physics and gains; defaults when None.
        xml: URDF text to use instead of reading ``urdf``.

    Returns:
        The compiled model and its joint/actuator/site indices.

    Raises:
        RobotModelError: The URDF cannot be read or compiled, or has a joint that is not a
            hinge.
        ConfigError: The config names a site link or a joint pattern that does not exist.
    """
    cfg = config or MujocoBodyConfig()
    source = str(urdf)
    if xml is None:
        try:
            xml = Path(urdf).read_text(encoding="utf-8")
        except OSError as exc:
            raise RobotModelError(f"{source}: cannot read URDF: {exc}") from exc
    try:
        spec = mujoco.MjSpec.from_string(_mujoco_urdf(xml, source))
    except ValueError as exc:
        raise RobotModelError(f"{source}: MuJoCo cannot load the URDF: {exc}") from exc

    spec.option.timestep = cfg.timestep_s
    spec.option.integrator = INTEGRATORS[cfg.integrator]
    spec.option.gravity = list(cfg.gravity_m_s2)
    if not cfg.contacts:
        spec.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    root = spec.worldbody.first_body()
    if root is None:
        raise RobotModelError(f"{source}: the URDF has no links")
    root.pos = list(cfg.base_position_m)  # welded to the world: the URDF root has no joint
    _add_scenery(spec, cfg.floor)

    ball_limits = _make_ball_joints(spec, read_ball_joints(xml, source))
    joints = list(spec.joints)
    for j in joints:
        if j.type != mujoco.mjtJoint.mjJNT_HINGE and str(j.name) not in ball_limits:
            raise RobotModelError(
                f"{source}: joint {j.name!r} is not a revolute joint; the MuJoCo body "
                "supports revolute joints and declared ball joints only"
            )
    names = [str(j.name) for j in joints]
    gains = cfg.gains_for(names)

    links = {str(b.name): b for b in spec.bodies if b.name and b.name != "world"}
    for site in cfg.sites:
        if site not in links:
            raise ConfigError(
                cfg.source,
                cfg.sites_line,
                f"site link {site!r} is not a link of {source}; links: " + ", ".join(links),
            )
        links[site].add_site(
            name=site,
            pos=[0.0, 0.0, 0.0],
            size=[0.012, 0.0, 0.0],
            rgba=[1.0, 0.2, 0.2, 0.0],
            group=4,
        )

    if cfg.joint_neighbour_filter:
        for a, b in _joint_neighbours(spec):
            spec.add_exclude(bodyname1=a, bodyname2=b)
    for i, (a, b) in enumerate(cfg.contact_exclude):
        for link in (a, b):
            if link not in links:
                line = cfg.exclude_lines[i] if i < len(cfg.exclude_lines) else 0
                raise ConfigError(
                    cfg.source,
                    line,
                    f"contact_exclude link {link!r} is not a link of {source}; links: "
                    + ", ".join(links),
                )
        spec.add_exclude(bodyname1=a, bodyname2=b)

    if cfg.gravity_compensation:
        for b in links.values():
            b.gravcomp = 1.0
    for j in joints:
        g = gains[str(j.name)]
        if str(j.name) in ball_limits:
            _ball_actuators(spec, j, g.kd, cfg.gravity_compensation)
            if g.torque_limit_nm is not None:
                ball_limits[str(j.name)] = np.full(3, g.torque_limit_nm)
            continue
        if g.torque_limit_nm is not None:
            j.actfrcrange = [-g.torque_limit_nm, g.torque_limit_nm]
        lo, hi = (float(v) for v in j.actfrcrange)
        if not (hi > 0.0 and lo == -hi):
            raise RobotModelError(
                f"{source}: joint {j.name!r} has no torque limit (URDF effort); set "
                f"torque_limit_nm for it in {cfg.source}"
            )
        j.actfrclimited = mujoco.mjtLimited.mjLIMITED_TRUE
        j.solref_limit = [cfg.limit_timeconst_s, 1.0]  # critically damped stop
        j.actgravcomp = bool(cfg.gravity_compensation)
        act = spec.add_actuator(name=f"pd_{j.name}", target=str(j.name))
        act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        act.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        act.gainprm[0] = 1.0  # ctrl is kp q* + kd dq* [N·m]
        act.biasprm[0:3] = [0.0, -g.kp, -g.kd]
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_FALSE

    try:
        model = spec.compile()
    except ValueError as exc:
        raise RobotModelError(f"{source}: MuJoCo cannot compile the character: {exc}") from exc

    jid = list(range(model.njnt))  # MuJoCo (depth-first URDF) order
    names = [str(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, i)) for i in jid]
    is_ball = tuple(n in ball_limits for n in names)
    aid = [
        mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"pd_{n}_x" if b else f"pd_{n}")
        for n, b in zip(names, is_ball, strict=True)
    ]
    sid = {s: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, s) for s in cfg.sites}
    ball_tau = np.array([ball_limits.get(n, np.zeros(3)) for n in names]).reshape(-1, 3)
    inf = float("inf")
    jb = list(zip(jid, is_ball, strict=True))
    return MujocoCharacter(
        model=model,
        joint_names=tuple(names),
        qpos_adr=np.array([model.jnt_qposadr[i] for i in jid], dtype=np.intp),
        dof_adr=np.array([model.jnt_dofadr[i] for i in jid], dtype=np.intp),
        actuator_ids=np.array(aid, dtype=np.intp),
        lower=np.array([-inf if b else model.jnt_range[i][0] for i, b in jb]),
        upper=np.array([inf if b else model.jnt_range[i][1] for i, b in jb]),
        axes=np.array([(0.0, 0.0, 0.0) if b else model.jnt_axis[i] for i, b in jb]),
        kp=np.array([gains[n].kp for n in names], dtype=np.float64),
        kd=np.array([gains[n].kd for n in names], dtype=np.float64),
        torque_limit_nm=np.array(
            [ball_tau[k].max() if b else model.jnt_actfrcrange[i][1] for k, (i, b) in enumerate(jb)]
        ),
        site_ids=sid,
        config=cfg,
        urdf=source,
        ball=is_ball,
        ball_torque_limit_nm=ball_tau,
    )


def _make_ball_joints(spec: Any, balls: tuple[Any, ...]) -> dict[str, FloatArray]:
    """Turn each declared ball joint's three hinges into one MuJoCo ball joint.

    Returns:
        Ball joint name -> its torque limits about its x, y, z axes [N·m] (the hinges'
        URDF efforts).
    """
    out: dict[str, FloatArray] = {}
    for b in balls:
        hinges = [spec.joint(h) for h in b.hinges]
        tau = np.zeros(3)
        for h, axis in zip(hinges, b.axes, strict=True):
            tau[axis] = float(h.actfrcrange[1])
        first = hinges[0]
        first.type = mujoco.mjtJoint.mjJNT_BALL
        first.name = b.name
        first.axis = [0.0, 0.0, 1.0]
        first.range = [0.0, 0.0]
        first.limited = mujoco.mjtLimited.mjLIMITED_FALSE
        for h in hinges[1:]:
            spec.delete(h)
        out[b.name] = tau
    return out


def _ball_actuators(spec: Any, joint: Any, kd: float, gravcomp: bool) -> None:
    """A ball joint's three PD actuators; their controls are set per step (:mod:`.ball_pd`)."""
    joint.actfrclimited = mujoco.mjtLimited.mjLIMITED_FALSE  # clipped with the law
    joint.actgravcomp = bool(gravcomp)
    for axis, tag in enumerate("xyz"):
        act = spec.add_actuator(name=f"pd_{joint.name}_{tag}", target=str(joint.name))
        act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        gear = [0.0] * 6
        gear[axis] = 1.0
        act.gear = gear
        act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        act.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        act.gainprm[0] = 1.0
        act.biasprm[0:3] = [0.0, 0.0, -kd]
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_FALSE

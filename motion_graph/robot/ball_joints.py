"""Ball joints in a URDF: the convention, and the Pinocchio model with spherical joints.

URDF has no ball joint, so a ball joint is written as its *twin*: three revolute joints
through one point, and one line that says they are one joint::

    <ball_joint name="r_shoulder" hinges="r_shoulder_x r_shoulder_y r_shoulder_z"/>

    <joint name="r_shoulder_x" type="revolute"> <parent link="torso"/>
      <child link="r_shoulder_x_link"/> <origin xyz="0 -0.2 0.38"/> <axis xyz="1 0 0"/>
      <limit lower="-2.8" upper="1.0" effort="40" velocity="4"/> </joint>
    <link name="r_shoulder_x_link"/>
    <joint name="r_shoulder_y" type="revolute"> <parent link="r_shoulder_x_link"/>
      <child link="r_shoulder_y_link"/> <axis xyz="0 1 0"/> <limit .../> </joint>
    <link name="r_shoulder_y_link"/>
    <joint name="r_shoulder_z" type="revolute"> <parent link="r_shoulder_y_link"/>
      <child link="r_upper_arm"/> <axis xyz="0 0 1"/> <limit .../> </joint>

Rules, checked with the joint's name in every message:

- ``hinges`` names three revolute joints, each the child of the one before; the second and
  third have no ``<origin>`` offset (they turn about the first one's point);
- their axes are the three coordinate axes ``+x``, ``+y``, ``+z`` of their frames, in any
  order: the ball joint's rotation is then ``R = R_i(a) R_j(b) R_k(c)``, Tait-Bryan angles
  for that axis sequence (:mod:`motion_graph.geometry.euler`), which is what the twin's
  hinge angles are on ``/joint_states``;
- the two links between the hinges carry nothing (no ``<inertial>``, ``<visual>`` or
  ``<collision>``): they exist only in the twin;
- the third hinge's axis is the twist axis (along the limb), and the limits of the three
  hinges are the ball joint's swing-twist limits: the swing's components on the first and
  second axes within the quadrant ellipse of their limits (each ``lower < 0 < upper``, at
  most ``MAX_SWING_RAD``), the twist within the third's (``lower <= 0 <= upper``, at most
  pi); the ball joint's speed and torque limit about each axis are that hinge's.

Every tool that does not know the convention (RViz, robot_state_publisher, urdf-loader, a
plain URDF parser) sees the twin; :func:`merge_ball_joints` turns the twin into one
Pinocchio spherical joint (``nq`` 4, ``nv`` 3) and the MuJoCo body into one MuJoCo ball
joint (:mod:`motion_graph.bodies.mujoco_model`), both from the same file.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin

from motion_graph.errors import RobotModelError
from motion_graph.robot.joints import BallJoint

MAX_SWING_RAD = 3.0
"""Largest swing limit [rad]: the swing-twist split is singular at pi (the limb turned back)."""

_AXES = {(1.0, 0.0, 0.0): 0, (0.0, 1.0, 0.0): 1, (0.0, 0.0, 1.0): 2}


def _floats(text: str | None, default: str) -> tuple[float, ...]:
    return tuple(float(v) for v in (text or default).split())


def read_ball_joints(xml: str, source: str = "<urdf>") -> tuple[BallJoint, ...]:
    """The ball joints a URDF declares with ``<ball_joint>``, checked (module docstring).

    Raises:
        RobotModelError: Not XML, or a ``<ball_joint>`` breaks a rule (naming it).
    """
    try:
        root = ET.fromstring(xml)
    except ET.ParseError as exc:
        raise RobotModelError(f"{source}: invalid URDF XML: {exc}") from exc
    decls = root.findall("ball_joint")
    if not decls:
        return ()
    joints = {str(j.get("name")): j for j in root.findall("joint")}
    links = {str(link.get("name")): link for link in root.findall("link")}
    used: set[str] = set()
    out: list[BallJoint] = []
    for decl in decls:
        name = str(decl.get("name") or "")
        where = f"{source}: ball_joint {name!r}"
        if not name:
            raise RobotModelError(f"{source}: a <ball_joint> needs a name")
        if name in joints or name in links or any(b.name == name for b in out):
            raise RobotModelError(f"{where}: the name is already a joint, link or ball joint")
        hinges = tuple((decl.get("hinges") or "").split())
        if len(hinges) != 3:
            raise RobotModelError(
                f"{where}: hinges must name three revolute joints, got {decl.get('hinges')!r}"
            )
        axes: list[int] = []
        limits: list[tuple[float, float, float, float]] = []
        parent_link = ""
        for n, h in enumerate(hinges):
            j = joints.get(h)
            if j is None:
                raise RobotModelError(
                    f"{where}: {h!r} is not a joint of the URDF; joints: {', '.join(joints)}"
                )
            if h in used:
                raise RobotModelError(f"{where}: hinge {h!r} belongs to another ball joint")
            used.add(h)
            if j.get("type") != "revolute":
                raise RobotModelError(f"{where}: hinge {h!r} must be revolute, is {j.get('type')}")
            parent = j.find("parent")
            child = j.find("child")
            p_link = str(parent.get("link")) if parent is not None else ""
            c_link = str(child.get("link")) if child is not None else ""
            if n and p_link != parent_link:
                raise RobotModelError(
                    f"{where}: hinge {h!r} must hang from {parent_link!r} (the link of "
                    f"{hinges[n - 1]!r}), hangs from {p_link!r}"
                )
            if n:
                origin = j.find("origin")
                off = (
                    _floats(origin.get("xyz"), "0 0 0") + _floats(origin.get("rpy"), "0 0 0")
                    if origin is not None
                    else (0.0,) * 6
                )
                if any(v != 0.0 for v in off):
                    raise RobotModelError(
                        f"{where}: hinge {h!r} must have no <origin> offset (the three hinges "
                        "turn about one point)"
                    )
            if n < 2:
                link = links.get(c_link)
                if link is not None and (
                    link.find("inertial") is not None
                    or link.find("visual") is not None
                    or link.find("collision") is not None
                ):
                    raise RobotModelError(
                        f"{where}: link {c_link!r} between the hinges must carry no inertial, "
                        "visual or collision (it exists only in the twin)"
                    )
            ax_el = j.find("axis")
            axis = _floats(ax_el.get("xyz") if ax_el is not None else None, "1 0 0")
            norm = math.sqrt(sum(v * v for v in axis)) if len(axis) == 3 else 0.0
            key = tuple(round(v / norm, 12) + 0.0 for v in axis) if norm > 0 else ()
            if key not in _AXES:
                raise RobotModelError(
                    f"{where}: hinge {h!r} must turn about +x, +y or +z of its frame, got "
                    f"axis {axis}"
                )
            axes.append(_AXES[key])  # type: ignore[index]
            lim = j.find("limit")
            if lim is None:
                raise RobotModelError(f"{where}: hinge {h!r} needs a <limit>")
            lo = float(lim.get("lower", "nan"))
            hi = float(lim.get("upper", "nan"))
            limits.append((lo, hi, float(lim.get("effort", "0")), float(lim.get("velocity", "0"))))
            parent_link = c_link
        if sorted(axes) != [0, 1, 2]:
            raise RobotModelError(f"{where}: the hinges' axes must be x, y and z, once each")
        for n in (0, 1):
            lo, hi = limits[n][:2]
            if not (-MAX_SWING_RAD <= lo < 0.0 < hi <= MAX_SWING_RAD):
                raise RobotModelError(
                    f"{where}: swing limits of {hinges[n]!r} must satisfy -{MAX_SWING_RAD} <= "
                    f"lower < 0 < upper <= {MAX_SWING_RAD} [rad], got [{lo}, {hi}]"
                )
        lo, hi = limits[2][:2]
        if not (-math.pi <= lo <= 0.0 <= hi <= math.pi):
            raise RobotModelError(
                f"{where}: twist limits of {hinges[2]!r} must satisfy -pi <= lower <= 0 <= "
                f"upper <= pi [rad], got [{lo}, {hi}]"
            )
        mid = joints[hinges[0]].find("child"), joints[hinges[1]].find("child")
        out.append(
            BallJoint(
                name=name,
                hinges=(hinges[0], hinges[1], hinges[2]),
                axes=(axes[0], axes[1], axes[2]),
                swing_lower=(limits[0][0], limits[1][0]),
                swing_upper=(limits[0][1], limits[1][1]),
                twist_lower=limits[2][0],
                twist_upper=limits[2][1],
                links=tuple(str(m.get("link")) if m is not None else "" for m in mid),  # type: ignore[arg-type]
            )
        )
    return tuple(out)


def merge_ball_joints(model: pin.Model, balls: tuple[BallJoint, ...]) -> pin.Model:
    """The model with each ball joint's three hinges replaced by one spherical joint.

    The spherical joint sits where the first hinge is; the third hinge's body (inertia,
    frames) hangs from it; the twin's intermediate links and hinge frames are left out, and
    the ball joint gets a joint frame of its own name. Its speed and torque limits about
    each axis are the hinges' about that axis; its configuration bounds are +-1 (a unit
    quaternion; the swing-twist limits are the layout's).

    Args:
        model: The Pinocchio model of the twin (all hinges), as read from the URDF.
        balls: The ball joints (from :func:`read_ball_joints`).
    """
    first = {b.hinges[0]: b for b in balls}
    inner = {h for b in balls for h in b.hinges[1:]}
    dropped_links = {link for b in balls for link in b.links}
    new = pin.Model()
    new.name = model.name
    new.inertias[0] = model.inertias[0]  # the links welded to the world (base, legs)
    jmap = {0: 0}
    for j in range(1, model.njoints):
        name = str(model.names[j])
        if name in inner:
            continue
        parent = jmap[int(model.parents[j])]
        if name in first:
            ball = first[name]
            ids = [model.getJointId(h) for h in ball.hinges]
            effort, velocity = np.zeros(3), np.zeros(3)
            for jid, axis in zip(ids, ball.axes, strict=True):
                iv = model.joints[jid].idx_v
                effort[axis] = model.effortLimit[iv]
                velocity[axis] = model.velocityLimit[iv]
            jid = new.addJoint(
                parent, pin.JointModelSpherical(), model.jointPlacements[j], ball.name,
                effort, velocity, -np.ones(4), np.ones(4),
            )  # fmt: skip
            for old in ids:
                jmap[old] = jid
            new.appendBodyToJoint(jid, model.inertias[ids[2]], pin.SE3.Identity())
        else:
            jm = model.joints[j]
            iq, iv = jm.idx_q, jm.idx_v
            jid = new.addJoint(
                parent, jm, model.jointPlacements[j], name,
                model.effortLimit[iv : iv + 1], model.velocityLimit[iv : iv + 1],
                model.lowerPositionLimit[iq : iq + 1], model.upperPositionLimit[iq : iq + 1],
            )  # fmt: skip
            jmap[j] = jid
            new.appendBodyToJoint(jid, model.inertias[j], pin.SE3.Identity())
    fmap = {0: 0}
    ball_frame = {b.hinges[0]: b.name for b in balls}
    for fid in range(1, model.nframes):
        f = model.frames[fid]
        fname = str(f.name)
        if fname in inner or fname in dropped_links:  # children hang from the ball's frame
            fmap[fid] = fmap.get(int(f.parentFrame), 0)
            continue
        if fname in ball_frame and f.type == pin.FrameType.JOINT:
            fname = ball_frame[fname]
        parent_frame = fmap.get(int(f.parentFrame), 0)
        frame = pin.Frame(
            fname, jmap[int(f.parentJoint)], parent_frame, f.placement, f.type, f.inertia
        )
        fmap[fid] = new.addFrame(frame, False)  # inertias are in the joints' already
    return new

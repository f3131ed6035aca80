"""Forward kinematics for the IK step: every joint's and frame's world pose, compiled.

Pinocchio computes the same poses (``forwardKinematics``, ``updateFramePlacement``), and the
IK keeps using its joint Jacobians; but reading a pose back into numpy costs about 1 µs per
frame from Python, more than all of the arithmetic. The step needs the poses of the part
frames and of every link that carries a collision body (nine frames for the character), so
they are computed here, in one compiled call, from a table of the model's joints:

    oMi[i] = oMi[parent[i]] · jointPlacement[i] · X_i(q)

with ``X_i`` the joint's own motion: a rotation by ``q`` about its axis (revolute), a
translation by ``q`` along it (prismatic), the rotation of its unit quaternion
``(x, y, z, w)`` (spherical, Pinocchio's order). A frame is ``oMi[joint] · placement``.
``test_ik_forward.py`` checks every pose against Pinocchio's.

Arrays: ``parent`` (nj,) int64, ``kind`` (nj,) int64 (:data:`REVOLUTE`, :data:`PRISMATIC`,
:data:`SPHERICAL`; joint 0, the universe, is the world), ``axis`` (nj, 3) (the unit axis in
the joint's frame), ``iq`` (nj,) int64 (first ``q`` index), ``place`` (nj, 4, 4) (each
joint's placement in its parent joint's frame; the base mount is in the root joints').
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from motion_graph.geometry import FloatArray
from motion_graph.ik.layout import IntArray
from motion_graph.jit import ahead, njit

#: Joint kinds of the joint table.
REVOLUTE, PRISMATIC, SPHERICAL = 0, 1, 2


@dataclass(frozen=True)
class JointTable:
    """A model's joints as the compiled forward kinematics reads them (module docstring)."""

    parent: IntArray
    kind: IntArray
    axis: FloatArray
    iq: IntArray
    place: FloatArray


def joint_table(model: pin.Model) -> JointTable:
    """The joint table of a Pinocchio model (1-DoF revolute / prismatic and spherical joints).

    Each 1-DoF joint's axis is read from Pinocchio itself: its motion subspace in its own
    frame (angular part for a revolute joint, linear for a prismatic one).

    Raises:
        ValueError: A joint of another kind (a free flyer, a planar joint).
    """
    nj = model.njoints
    parent = np.zeros(nj, dtype=np.int64)
    kind = np.zeros(nj, dtype=np.int64)
    axis = np.zeros((nj, 3))
    iq = np.zeros(nj, dtype=np.int64)
    place = np.tile(np.eye(4), (nj, 1, 1))
    data = model.createData()
    pin.computeJointJacobians(model, data, pin.neutral(model))
    for i in range(1, nj):
        jm = model.joints[i]
        parent[i] = model.parents[i]
        iq[i] = jm.idx_q
        place[i] = model.jointPlacements[i].homogeneous
        if jm.shortname() == "JointModelSpherical":
            kind[i] = SPHERICAL
            continue
        if jm.nq != 1 or jm.nv != 1:
            raise ValueError(f"joint {model.names[i]!r} is a {jm.shortname()}")
        s = np.asarray(pin.getJointJacobian(model, data, i, pin.LOCAL)[:, jm.idx_v])
        lin, ang = s[:3], s[3:]
        if np.linalg.norm(ang) > 0.5:
            kind[i], axis[i] = REVOLUTE, ang / np.linalg.norm(ang)
        else:
            kind[i], axis[i] = PRISMATIC, lin / np.linalg.norm(lin)
    return JointTable(parent, kind, axis, iq, place)


@njit
def joint_motion(kind: int, ax: FloatArray, q: FloatArray, i: int, out: FloatArray) -> None:
    """The joint's own motion ``X(q)`` (4, 4) into ``out`` (see the module docstring)."""
    for r in range(4):
        for c in range(4):
            out[r, c] = 1.0 if r == c else 0.0
    if kind == SPHERICAL:
        x, y, z, w = q[i], q[i + 1], q[i + 2], q[i + 3]
        out[0, 0] = 1.0 - 2.0 * (y * y + z * z)
        out[0, 1] = 2.0 * (x * y - z * w)
        out[0, 2] = 2.0 * (x * z + y * w)
        out[1, 0] = 2.0 * (x * y + z * w)
        out[1, 1] = 1.0 - 2.0 * (x * x + z * z)
        out[1, 2] = 2.0 * (y * z - x * w)
        out[2, 0] = 2.0 * (x * z - y * w)
        out[2, 1] = 2.0 * (y * z + x * w)
        out[2, 2] = 1.0 - 2.0 * (x * x + y * y)
    elif kind == PRISMATIC:
        for r in range(3):
            out[r, 3] = ax[r] * q[i]
    else:  # Rodrigues: R = I + sin(a) [k]x + (1 - cos(a)) [k]x²
        a = q[i]
        # (math.sin raises on inf in plain Python; a non-finite posture gives NaN poses)
        sn, cs = (math.sin(a), math.cos(a)) if math.isfinite(a) else (math.nan, math.nan)
        t = 1.0 - cs
        kx, ky, kz = ax[0], ax[1], ax[2]
        out[0, 0] = cs + t * kx * kx
        out[0, 1] = t * kx * ky - sn * kz
        out[0, 2] = t * kx * kz + sn * ky
        out[1, 0] = t * kx * ky + sn * kz
        out[1, 1] = cs + t * ky * ky
        out[1, 2] = t * ky * kz - sn * kx
        out[2, 0] = t * kx * kz - sn * ky
        out[2, 1] = t * ky * kz + sn * kx
        out[2, 2] = cs + t * kz * kz


@njit
def mul_h(a: FloatArray, b: FloatArray, out: FloatArray) -> None:
    """``out = a · b`` for homogeneous transforms (4, 4) (their last rows ``0 0 0 1``)."""
    for r in range(3):
        for c in range(4):
            acc = a[r, 0] * b[0, c] + a[r, 1] * b[1, c] + a[r, 2] * b[2, c]
            if c == 3:
                acc += a[r, 3]
            out[r, c] = acc
    out[3, 0], out[3, 1], out[3, 2], out[3, 3] = 0.0, 0.0, 0.0, 1.0


@njit
def joint_poses(
    q: FloatArray,
    parent: IntArray,
    kind: IntArray,
    axis: FloatArray,
    iq: IntArray,
    place: FloatArray,
    out: FloatArray,
) -> None:
    """Every joint's world pose ``oMi`` (nj, 4, 4) at ``q`` into ``out`` (module docstring)."""
    tmp = np.empty((4, 4))
    x = np.empty((4, 4))
    for r in range(4):
        for c in range(4):
            out[0, r, c] = 1.0 if r == c else 0.0
    for i in range(1, parent.shape[0]):
        mul_h(out[parent[i]], place[i], tmp)
        joint_motion(kind[i], axis[i], q, iq[i], x)
        mul_h(tmp, x, out[i])


@njit
def frame_poses(
    joint_h: FloatArray, frame_joint: IntArray, frame_place: FloatArray, out: FloatArray
) -> None:
    """World poses of frames (k, 4, 4): ``oMi[frame_joint[f]] · frame_place[f]``."""
    for f in range(frame_joint.shape[0]):
        mul_h(joint_h[frame_joint[f]], frame_place[f], out[f])


# the ahead-of-time build when it runs (motion_graph.aot)
joint_poses = ahead(joint_poses)
frame_poses = ahead(frame_poses)


def warm_up() -> None:
    """Compile (or load from the disk cache) this module's kernels for the IK's types."""
    q = np.zeros(1)
    one = np.zeros(2, dtype=np.int64)
    out = np.tile(np.eye(4), (2, 1, 1))
    joint_poses(q, one, one, np.zeros((2, 3)), one, out.copy(), out)
    frame_poses(out, one, out.copy(), np.zeros((2, 4, 4)))

"""The IK step on the configuration manifold: postures ``q`` (nq) and velocities ``v`` (nv).

A one-coordinate joint (revolute, prismatic) has its ``q`` entry ``qcol[j]`` for its
velocity column ``j``; a ball joint has a unit quaternion ``(x, y, z, w)`` at
``q[iq:iq + 4]`` and its angular velocity, in its own (child) frame, in the columns
``v[iv:iv + 3]`` (Pinocchio's spherical joint). These kernels are ``pinocchio.difference``
and ``pinocchio.integrate`` for such models, compiled with the rest of the step
(:mod:`motion_graph.jit`); for a model without ball joints they are the plain vector
difference and sum.

Arrays (``nb`` ball joints):

- ``qcol`` (nv,) int64: the ``q`` index of each column of a one-coordinate joint, -1 for
  the columns of ball joints.
- ``balls`` (nb, 5) int64: per ball joint ``(iq, iv, a, b, k)``: its first ``q`` index, its
  first column, its swing axes ``a``, ``b`` and twist axis ``k`` (0, 1, 2 for x, y, z).
"""

from __future__ import annotations

import math

from motion_graph.geometry import FloatArray
from motion_graph.geometry.swing_twist import quat_between, quat_exp, quat_product
from motion_graph.ik.layout import IntArray
from motion_graph.jit import ahead, njit


@njit
def rest_pull(
    q: FloatArray,
    rest: FloatArray,
    qcol: IntArray,
    balls: IntArray,
    rest_quat: FloatArray,
    kns: float,
    z: FloatArray,
) -> None:
    """The null-space pull ``z = k_ns (q_rest ⊖ q)`` [rad/s] into ``z`` (nv,).

    Args:
        q: Posture (nq,).
        rest: The rest posture per column (one-coordinate joints; other entries unused).
        qcol: Column -> ``q`` index (module docstring).
        balls: The ball joints (module docstring).
        rest_quat: Each ball joint's rest quaternion (nb, 4).
        kns: The null-space gain [1/s].
        z: Receives the pull (nv,); for a ball joint ``k_ns log(R⁻¹ R_rest)``, its rotation
            toward the rest rotation on SO(3), in its own frame.
    """
    for j in range(z.shape[0]):
        iq = qcol[j]
        if iq >= 0:
            z[j] = (rest[j] - q[iq]) * kns
    for b in range(balls.shape[0]):
        iq, iv = balls[b, 0], balls[b, 1]
        wx, wy, wz = quat_between(
            q[iq], q[iq + 1], q[iq + 2], q[iq + 3],
            rest_quat[b, 0], rest_quat[b, 1], rest_quat[b, 2], rest_quat[b, 3],
        )  # fmt: skip
        z[iv], z[iv + 1], z[iv + 2] = wx * kns, wy * kns, wz * kns


@njit
def integrate_ball(
    q: FloatArray, iq: int, wx: float, wy: float, wz: float, out: FloatArray
) -> None:
    """``out[iq:iq + 4] = q[iq:iq + 4] exp(w)``, normalised.

    The ball joint turned by the rotation vector ``w`` [rad] in its own frame.
    """
    ex, ey, ez, ew = quat_exp(wx, wy, wz)
    x, y, z, w = quat_product(q[iq], q[iq + 1], q[iq + 2], q[iq + 3], ex, ey, ez, ew)
    n = math.sqrt(x * x + y * y + z * z + w * w)
    out[iq], out[iq + 1], out[iq + 2], out[iq + 3] = x / n, y / n, z / n, w / n


@njit
def velocity_between(
    q: FloatArray,
    q_next: FloatArray,
    qcol: IntArray,
    balls: IntArray,
    inv_dt: float,
    dq: FloatArray,
) -> None:
    """The velocity ``(q_next ⊖ q) / dt`` [rad/s] into ``dq`` (nv,)."""
    for j in range(dq.shape[0]):
        iq = qcol[j]
        if iq >= 0:
            dq[j] = (q_next[iq] - q[iq]) * inv_dt
    for b in range(balls.shape[0]):
        iq, iv = balls[b, 0], balls[b, 1]
        wx, wy, wz = quat_between(
            q[iq], q[iq + 1], q[iq + 2], q[iq + 3],
            q_next[iq], q_next[iq + 1], q_next[iq + 2], q_next[iq + 3],
        )  # fmt: skip
        dq[iv], dq[iv + 1], dq[iv + 2] = wx * inv_dt, wy * inv_dt, wz * inv_dt


@njit
def unit_balls(q: FloatArray, balls: IntArray) -> FloatArray:
    """``q`` with every ball joint's quaternion scaled to unit length (a copy)."""
    out = q.copy()
    for b in range(balls.shape[0]):
        iq = balls[b, 0]
        n = math.sqrt(q[iq] ** 2 + q[iq + 1] ** 2 + q[iq + 2] ** 2 + q[iq + 3] ** 2)
        for i in range(4):
            out[iq + i] = q[iq + i] / n
    return out


# the ahead-of-time build when it runs (motion_graph.aot)
unit_balls = ahead(unit_balls)

"""Ball joints' swing-twist limits in the IK step (compiled kernels).

A ball joint's limits (:mod:`motion_graph.geometry.swing_twist`): the swing within the
quadrant ellipse of its two swing limits, the twist within its range. The step treats them
as it treats a hinge's limits (:mod:`motion_graph.ik.limits`), in a basis of the ball
joint's three velocity columns where each limit is one coordinate:

- the basis ``B = (c0, c1, c2)`` (orthonormal, in the joint's own frame): ``c2`` the twist
  axis; when the swing is at its limit, ``c1`` the swing's outward normal (the gradient of
  the swing ratio with respect to the joint's angular velocity, which never has a twist
  component: turning about the twist axis does not move the limb) and ``c0`` the tangent
  along the limit; otherwise ``c0``, ``c1`` the two swing axes;
- the step solves for ``u = Bᵀ ω`` (the columns of ``J`` times ``B``, the rest pull
  ``Bᵀ z``; a ball joint's weight is one number, so this changes nothing else) and each
  column gets a *limit coordinate* with bounds: ``c0`` none, ``c1`` the swing angle against
  the limit's angle in the swing's direction, ``c2`` the twist against its range; so the
  freezing of :mod:`motion_graph.ik.limits` stops a ball joint from pushing further out of
  its swing cone, or its twist range, and lets it slide along the limit;
- after the step, :func:`clamp_ball` moves the integrated rotation into the limits (the
  swing scaled back onto its limit, the twist clipped), as hinges are clipped.

``ball_lim`` (nb, 6): per ball joint ``(lo_a, hi_a, lo_b, hi_b, twist_lo, twist_hi)``
[rad]; ``balls`` as in :mod:`motion_graph.ik.manifold`; ``basis`` (nb, 3, 3): ``B`` with
the columns above.
"""

from __future__ import annotations

import math

from motion_graph.geometry import FloatArray
from motion_graph.geometry.swing_twist import (
    pick,
    quat_exp,
    quat_product,
    quat_swing_twist,
    swing_ratio,
    swing_twist_quat,
)
from motion_graph.ik.layout import IntArray
from motion_graph.jit import njit

FD_STEP_RAD = 1.0e-6
"""Step of the central differences that give the swing limit's normal [rad]."""


@njit
def ball_ratio(
    x: float, y: float, z: float, w: float, a: int, b: int, k: int, lim: FloatArray
) -> tuple[float, float, float]:
    """``(swing ratio, swing angle [rad], twist [rad])`` of a ball joint's quaternion."""
    sx, sy, sz, tau = quat_swing_twist(x, y, z, w, k)
    ratio = swing_ratio(pick(sx, sy, sz, a), pick(sx, sy, sz, b), lim[0], lim[1], lim[2], lim[3])
    return ratio, math.sqrt(sx * sx + sy * sy + sz * sz), tau


@njit
def _turned_ratio(
    q: FloatArray, iq: int, axis: int, h: float, bl: IntArray, lim: FloatArray
) -> float:
    """The swing ratio after turning the ball joint by ``h`` [rad] about its own ``axis``."""
    ex, ey, ez, ew = quat_exp(h if axis == 0 else 0.0, h if axis == 1 else 0.0,
                              h if axis == 2 else 0.0)  # fmt: skip
    x, y, z, w = quat_product(q[iq], q[iq + 1], q[iq + 2], q[iq + 3], ex, ey, ez, ew)
    return ball_ratio(x, y, z, w, bl[2], bl[3], bl[4], lim)[0]


@njit
def ball_coordinates(
    q: FloatArray,
    balls: IntArray,
    ball_lim: FloatArray,
    margin: float,
    qc: FloatArray,
    lo_in: FloatArray,
    up_in: FloatArray,
    basis: FloatArray,
) -> None:
    """Each ball joint's basis and its columns' limit coordinates (module docstring).

    Args:
        q: Posture (nq,).
        balls: The ball joints.
        ball_lim: Their limits.
        margin: A coordinate within this of its bound [rad] counts as at it.
        qc: Receives the limit coordinate of each ball column.
        lo_in: Receives its lower bound minus the margin (-inf: none).
        up_in: Receives its upper bound minus the margin (+inf: none).
        basis: Receives each ball joint's ``B`` (nb, 3, 3).
    """
    inf = math.inf
    for n in range(balls.shape[0]):
        bl = balls[n]
        lim = ball_lim[n]
        iq, iv, a, b, k = bl[0], bl[1], bl[2], bl[3], bl[4]
        ratio, angle, tau = ball_ratio(q[iq], q[iq + 1], q[iq + 2], q[iq + 3], a, b, k, lim)
        bound = angle / ratio if ratio > 0.0 else inf  # the limit's angle this way
        at_limit = angle >= bound - margin
        bm = basis[n]
        bm[:, :] = 0.0
        bm[k, 2] = 1.0
        ga = gb = 0.0
        if at_limit:
            h = FD_STEP_RAD
            ga = (_turned_ratio(q, iq, a, h, bl, lim) - _turned_ratio(q, iq, a, -h, bl, lim))
            gb = (_turned_ratio(q, iq, b, h, bl, lim) - _turned_ratio(q, iq, b, -h, bl, lim))
        g = math.sqrt(ga * ga + gb * gb)
        if at_limit and g > 0.0:
            # c1 = the outward normal, c0 = c1 x c2 (both in the swing plane)
            bm[a, 1], bm[b, 1] = ga / g, gb / g
            c0x = bm[1, 1] * bm[2, 2] - bm[2, 1] * bm[1, 2]
            c0y = bm[2, 1] * bm[0, 2] - bm[0, 1] * bm[2, 2]
            c0z = bm[0, 1] * bm[1, 2] - bm[1, 1] * bm[0, 2]
            bm[0, 0], bm[1, 0], bm[2, 0] = c0x, c0y, c0z
        else:
            bm[a, 0] = 1.0
            bm[b, 1] = 1.0
        qc[iv], lo_in[iv], up_in[iv] = 0.0, -inf, inf
        qc[iv + 1], lo_in[iv + 1], up_in[iv + 1] = angle, -inf, bound - margin
        qc[iv + 2], lo_in[iv + 2], up_in[iv + 2] = tau, lim[4] + margin, lim[5] - margin


@njit
def rotate_columns(jm: FloatArray, balls: IntArray, basis: FloatArray) -> None:
    """``J[:, ball] <- J[:, ball] B`` for every ball joint, in place."""
    for n in range(balls.shape[0]):
        iv = balls[n, 1]
        bm = basis[n]
        for i in range(jm.shape[0]):
            x, y, z = jm[i, iv], jm[i, iv + 1], jm[i, iv + 2]
            for c in range(3):
                jm[i, iv + c] = x * bm[0, c] + y * bm[1, c] + z * bm[2, c]


@njit
def to_basis(v: FloatArray, balls: IntArray, basis: FloatArray) -> None:
    """``v[ball] <- Bᵀ v[ball]`` for every ball joint, in place (velocities into ``u``)."""
    for n in range(balls.shape[0]):
        iv = balls[n, 1]
        bm = basis[n]
        x, y, z = v[iv], v[iv + 1], v[iv + 2]
        for c in range(3):
            v[iv + c] = x * bm[0, c] + y * bm[1, c] + z * bm[2, c]


@njit
def from_basis(u: FloatArray, balls: IntArray, basis: FloatArray, out: FloatArray) -> None:
    """``out[ball] = B u[ball]`` for every ball joint (``u`` back into angular velocities)."""
    for n in range(balls.shape[0]):
        iv = balls[n, 1]
        bm = basis[n]
        x, y, z = u[iv], u[iv + 1], u[iv + 2]
        for r in range(3):
            out[iv + r] = bm[r, 0] * x + bm[r, 1] * y + bm[r, 2] * z


@njit
def clamp_ball(q: FloatArray, iq: int, a: int, b: int, k: int, lim: FloatArray) -> bool:
    """Move the unit quaternion ``q[iq:iq + 4]`` into the limits, in place.

    Returns:
        Whether it was outside them (swing scaled onto its limit, twist clipped).
    """
    sx, sy, sz, tau = quat_swing_twist(q[iq], q[iq + 1], q[iq + 2], q[iq + 3], k)
    sa, sb = pick(sx, sy, sz, a), pick(sx, sy, sz, b)
    ratio = swing_ratio(sa, sb, lim[0], lim[1], lim[2], lim[3])
    t = min(max(tau, lim[4]), lim[5])
    if ratio <= 1.0 and t == tau:
        return False
    f = 1.0 / ratio if ratio > 1.0 else 1.0
    x, y, z, w = swing_twist_quat(sx * f, sy * f, sz * f, t, k)
    q[iq], q[iq + 1], q[iq + 2], q[iq + 3] = x, y, z, w
    return True

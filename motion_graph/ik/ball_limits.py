"""Ball joints' swing-twist limits in the IK step (compiled kernels).

A ball joint's limits (:mod:`motion_graph.geometry.swing_twist`): the swing within the
quadrant ellipse of its two swing limits, the twist within its range. The step treats them
as it treats a hinge's limits (:mod:`motion_graph.ik.limits`), in a basis of the ball
joint's three velocity columns where each limit is one coordinate:

- the basis ``B = (c0, c1, c2)`` (orthonormal, in the joint's own frame): at the swing
  limit ``c1`` is the swing's outward normal (the gradient of the swing ratio with respect
  to the joint's angular velocity, which never has a twist component: turning about the
  twist axis does not move the limb); at a twist bound ``c2`` is the twist's gradient
  (the twist axis, tilted: turning the limb also twists it), made orthogonal to ``c1``;
  ``c0`` completes the basis: the direction along both limits. Away from a limit its
  column is the twist axis (``c2``) or the second swing axis (``c1``);
- the step solves for ``u = Bᵀ ω`` (the columns of ``J`` times ``B``, the rest pull
  ``Bᵀ z``; a ball joint's weight is one number, so this changes nothing else) and each
  column gets a *limit coordinate* with bounds: ``c0`` none, ``c1`` the swing angle against
  the limit's angle in the swing's direction, ``c2`` the twist against its range; so the
  freezing of :mod:`motion_graph.ik.limits` stops a ball joint from pushing further out of
  its swing cone, or its twist range, and lets it slide along the limit;
- after the step, :func:`clamp_ball` moves the integrated rotation into the limits (the
  swing scaled back onto its limit, the twist clipped), as hinges are clipped; a limit
  whose coordinate was frozen is held exactly (the swing scaled onto its limit also from
  inside, the twist put on its bound), as a frozen hinge stays at its limit: sliding along
  the curved limit would otherwise drift inside by more than the margin, and the next step,
  no longer at the limit, would push out again (a two-step chatter).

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
def _turned(
    q: FloatArray, iq: int, axis: int, h: float, bl: IntArray, lim: FloatArray
) -> tuple[float, float, float]:
    """:func:`ball_ratio` after turning the ball joint by ``h`` [rad] about its own ``axis``."""
    ex, ey, ez, ew = quat_exp(h if axis == 0 else 0.0, h if axis == 1 else 0.0,
                              h if axis == 2 else 0.0)  # fmt: skip
    x, y, z, w = quat_product(q[iq], q[iq + 1], q[iq + 2], q[iq + 3], ex, ey, ez, ew)
    return ball_ratio(x, y, z, w, bl[2], bl[3], bl[4], lim)


@njit
def _normalise(bm: FloatArray, c: int) -> bool:
    """Scale column ``c`` of ``bm`` to unit length; False when it is (nearly) zero."""
    n = math.sqrt(bm[0, c] ** 2 + bm[1, c] ** 2 + bm[2, c] ** 2)
    if not n > 1e-12:
        return False
    for r in range(3):
        bm[r, c] /= n
    return True


@njit
def _limit_basis(
    q: FloatArray, bl: IntArray, lim: FloatArray, at_swing: bool, at_twist: bool, bm: FloatArray
) -> None:
    """The ball joint's basis ``B`` (module docstring) into ``bm`` (3, 3)."""
    iq, a, b, k = bl[0], bl[2], bl[3], bl[4]
    bm[:, :] = 0.0
    h = FD_STEP_RAD
    if at_swing or at_twist:
        # central differences of (ratio, twist) for turns about the two swing axes; about
        # the twist axis the ratio does not change and the twist changes one for one
        pa, ma = _turned(q, iq, a, h, bl, lim), _turned(q, iq, a, -h, bl, lim)
        pb, mb = _turned(q, iq, b, h, bl, lim), _turned(q, iq, b, -h, bl, lim)
        if at_swing:
            bm[a, 1], bm[b, 1] = pa[0] - ma[0], pb[0] - mb[0]
            at_swing = _normalise(bm, 1)
        if at_twist:
            bm[a, 2], bm[b, 2], bm[k, 2] = (pa[2] - ma[2]) / (2 * h), (pb[2] - mb[2]) / (2 * h), 1.0
    if not at_swing:
        bm[:, 1] = 0.0
        bm[b, 1] = 1.0
    if not at_twist:
        bm[:, 2] = 0.0
        bm[k, 2] = 1.0
    if at_twist:  # c2: the twist's gradient without its c1 part (c1 kept: the swing's)
        if not at_swing:  # c1: the second swing axis without its c2 part
            _normalise(bm, 2)
            d = bm[0, 1] * bm[0, 2] + bm[1, 1] * bm[1, 2] + bm[2, 1] * bm[2, 2]
            for r in range(3):
                bm[r, 1] -= d * bm[r, 2]
            _normalise(bm, 1)
        else:
            d = bm[0, 1] * bm[0, 2] + bm[1, 1] * bm[1, 2] + bm[2, 1] * bm[2, 2]
            for r in range(3):
                bm[r, 2] -= d * bm[r, 1]
            _normalise(bm, 2)
    # c0 = c1 x c2
    bm[0, 0] = bm[1, 1] * bm[2, 2] - bm[2, 1] * bm[1, 2]
    bm[1, 0] = bm[2, 1] * bm[0, 2] - bm[0, 1] * bm[2, 2]
    bm[2, 0] = bm[0, 1] * bm[1, 2] - bm[1, 1] * bm[0, 2]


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
        at_swing = angle >= bound - margin
        at_twist = not lim[4] + margin < tau < lim[5] - margin
        _limit_basis(q, bl, lim, at_swing, at_twist, basis[n])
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
def clamp_ball(
    q: FloatArray,
    iq: int,
    a: int,
    b: int,
    k: int,
    lim: FloatArray,
    hold_swing: bool,
    hold_twist: bool,
) -> int:
    """Move the unit quaternion ``q[iq:iq + 4]`` into the limits, in place.

    Args:
        q: The posture.
        iq: The ball joint's first ``q`` index.
        a: First swing axis.
        b: Second swing axis.
        k: Twist axis.
        lim: Its limits (module docstring).
        hold_swing: The swing was frozen at its limit: put it exactly on the limit.
        hold_twist: The twist was frozen at a bound: put it on the nearer bound.

    Returns:
        1 when it was outside the limits (swing scaled onto its limit, twist clipped), 2
        when only a frozen limit was held (from inside), 0 when it was left alone.
    """
    sx, sy, sz, tau = quat_swing_twist(q[iq], q[iq + 1], q[iq + 2], q[iq + 3], k)
    sa, sb = pick(sx, sy, sz, a), pick(sx, sy, sz, b)
    ratio = swing_ratio(sa, sb, lim[0], lim[1], lim[2], lim[3])
    t = min(max(tau, lim[4]), lim[5])
    outside = ratio > 1.0 or t != tau
    if hold_twist:
        t = lim[4] if tau < 0.5 * (lim[4] + lim[5]) else lim[5]
    hold = hold_swing and 0.0 < ratio < 1.0
    if not (outside or hold or t != tau):
        return 0
    f = 1.0 / ratio if ratio > 1.0 or hold else 1.0
    x, y, z, w = swing_twist_quat(sx * f, sy * f, sz * f, t, k)
    q[iq], q[iq + 1], q[iq + 2], q[iq + 3] = x, y, z, w
    return 1 if outside else 2

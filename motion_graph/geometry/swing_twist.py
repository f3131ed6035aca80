"""Ball-joint rotations on Python floats: quaternion exp/log and the swing-twist split.

A ball joint's rotation ``q`` (a unit quaternion ``(x, y, z, w)``, the rotation of the child
frame in the joint frame) is split as ``q = S T``: first a *twist* ``T`` about the joint's
twist axis ``e_k`` (a coordinate axis of the joint frame, along the limb), then a *swing*
``S`` about an axis orthogonal to ``e_k``, the shortest rotation that carries ``e_k`` to the
limb's direction ``q e_k``. The swing is given by its rotation vector ``s`` (``s_k = 0``,
``|s|`` the swing angle [rad]) and the twist by its angle ``τ`` [rad]. This is how
game-engine rigs limit ball joints (a swing cone plus a twist range); the split is unique
except at a swing of exactly pi (the limb pointing back along ``-e_k``), where the twist is
undefined and taken as zero.

The swing limit is an ellipse per quadrant (:func:`swing_ratio`): the swing's components on
the two other axes ``(s_a, s_b)`` must satisfy ``(s_a / A)² + (s_b / B)² <= 1`` where ``A``
is the upper limit of ``s_a`` when ``s_a >= 0`` and minus its lower limit otherwise (and the
same for ``B``); a box ``[lo_a, hi_a] x [lo_b, hi_b]`` with rounded corners, continuous and
smooth inside each quadrant.

Every function takes and returns Python floats and only uses :mod:`math`; marked
:func:`~motion_graph.jit.jitable`, the IK's compiled kernels call the very same functions
(:mod:`motion_graph.ik.manifold`, :mod:`motion_graph.ik.ball_limits`).
"""

from __future__ import annotations

import math

from motion_graph.jit import jitable

SMALL = 1.0e-12
"""Below this, a quaternion's vector part counts as zero (exp/log use their series)."""


@jitable
def quat_product(
    ax: float, ay: float, az: float, aw: float, bx: float, by: float, bz: float, bw: float
) -> tuple[float, float, float, float]:
    """Hamilton product ``a b`` of two quaternions ``(x, y, z, w)`` (``b`` first)."""
    return (
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    )


@jitable
def quat_exp(wx: float, wy: float, wz: float) -> tuple[float, float, float, float]:
    """The unit quaternion of the rotation vector ``(wx, wy, wz)`` [rad]."""
    th2 = wx * wx + wy * wy + wz * wz
    if th2 < 1.0e-8:
        k = 0.5 - th2 / 48.0  # sin(th / 2) / th
        c = 1.0 - th2 / 8.0 + th2 * th2 / 384.0
    else:
        th = math.sqrt(th2)
        k = math.sin(0.5 * th) / th
        c = math.cos(0.5 * th)
    return wx * k, wy * k, wz * k, c


@jitable
def quat_log(x: float, y: float, z: float, w: float) -> tuple[float, float, float]:
    """The rotation vector [rad] (angle in [0, pi]) of the unit quaternion ``(x, y, z, w)``."""
    if w < 0.0:  # q and -q are the same rotation: take the short way
        x, y, z, w = -x, -y, -z, -w
    s = math.sqrt(x * x + y * y + z * z)
    # th / s with th = 2 atan2(s, w); for tiny s, 2 / w (w ~ 1 for a unit quaternion)
    k = 2.0 * math.atan2(s, w) / s if s >= 1.0e-8 else 2.0 / max(w, 1.0e-300)
    return x * k, y * k, z * k


@jitable
def quat_between(
    ax: float, ay: float, az: float, aw: float, bx: float, by: float, bz: float, bw: float
) -> tuple[float, float, float]:
    """``log(a⁻¹ b)`` [rad]: the rotation from ``a`` to ``b``, in ``a``'s frame.

    Both must be unit quaternions.
    """
    x, y, z, w = quat_product(-ax, -ay, -az, aw, bx, by, bz, bw)
    return quat_log(x, y, z, w)


@jitable
def pick(x: float, y: float, z: float, i: int) -> float:
    """Component ``i`` (0, 1, 2) of the vector ``(x, y, z)``."""
    if i == 0:
        return x
    if i == 1:
        return y
    return z


@jitable
def quat_swing_twist(
    x: float, y: float, z: float, w: float, k: int
) -> tuple[float, float, float, float]:
    """Split a unit quaternion into swing and twist about the coordinate axis ``k``.

    Args:
        x: Quaternion x.
        y: Quaternion y.
        z: Quaternion z.
        w: Quaternion w.
        k: The twist axis (0, 1, 2 for x, y, z).

    Returns:
        ``(sx, sy, sz, τ)``: the swing's rotation vector [rad] (its component ``k`` is zero)
        and the twist angle ``τ`` in ``[-pi, pi]`` [rad].
    """
    if w < 0.0:
        x, y, z, w = -x, -y, -z, -w
    vk = pick(x, y, z, k)
    n = math.sqrt(w * w + vk * vk)
    if n < SMALL:  # a half-turn swing: the twist is undefined, take none
        c, s = 1.0, 0.0
    else:
        c, s = w / n, vk / n
    tau = 2.0 * math.atan2(s, c)
    # S = q T⁻¹ with T = (s e_k, c).
    tx = s if k == 0 else 0.0
    ty = s if k == 1 else 0.0
    tz = s if k == 2 else 0.0
    qx, qy, qz, qw = quat_product(x, y, z, w, -tx, -ty, -tz, c)
    if k == 0:
        qx = 0.0
    elif k == 1:
        qy = 0.0
    else:
        qz = 0.0
    sx, sy, sz = quat_log(qx, qy, qz, qw)
    return sx, sy, sz, tau


@jitable
def swing_twist_quat(
    sx: float, sy: float, sz: float, tau: float, k: int
) -> tuple[float, float, float, float]:
    """The unit quaternion ``S T`` of a swing rotation vector and a twist angle about ``k``.

    Args:
        sx: Swing rotation vector x [rad].
        sy: Swing rotation vector y [rad].
        sz: Swing rotation vector z [rad] (component ``k`` is ignored).
        tau: Twist angle [rad].
        k: The twist axis (0, 1, 2).
    """
    if k == 0:
        sx = 0.0
    elif k == 1:
        sy = 0.0
    else:
        sz = 0.0
    ax, ay, az, aw = quat_exp(sx, sy, sz)
    h = 0.5 * tau
    s, c = math.sin(h), math.cos(h)
    return quat_product(
        ax, ay, az, aw, s if k == 0 else 0.0, s if k == 1 else 0.0, s if k == 2 else 0.0, c
    )


@jitable
def swing_ratio(sa: float, sb: float, lo_a: float, hi_a: float, lo_b: float, hi_b: float) -> float:
    """How far a swing is toward its limit: 1 on the limit, below 1 inside (see the module).

    Args:
        sa: The swing's component on the first swing axis [rad].
        sb: Its component on the second swing axis [rad].
        lo_a: Lower limit of ``sa`` [rad] (< 0).
        hi_a: Upper limit of ``sa`` [rad] (> 0).
        lo_b: Lower limit of ``sb`` [rad] (< 0).
        hi_b: Upper limit of ``sb`` [rad] (> 0).
    """
    ra = sa / (hi_a if sa >= 0.0 else -lo_a)
    rb = sb / (hi_b if sb >= 0.0 else -lo_b)
    return math.sqrt(ra * ra + rb * rb)

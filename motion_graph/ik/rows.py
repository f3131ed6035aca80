"""Task rows of the IK in Python floats: coefficients on the joint Jacobians, rates, errors.

Every task row is a combination ``c = (cv, cw)`` (6,) of the world-frame joint Jacobians
``J_O = (Jv_O; Jω)`` that Pinocchio's ``computeJointJacobians`` leaves in ``data.J``
(``Jv_O`` is the velocity of the point at the world origin): the velocity of a frame
origin ``p`` is ``Jv_O - [p]× Jω``, so a row acting on that velocity with ``cv`` and on
the angular velocity with ``cw`` is ``(cv, cw + p × cv)`` on ``J_O`` (restricted to the
frame's supporting joints). The solver stacks the coefficients (m x 6) and builds every
task row with one matrix product.

The functions here append a task's coefficients (6 per row), desired rates and residuals
to Python lists and return its squared error [m²]. For 3-vectors, Python float arithmetic
is several times cheaper than numpy calls. ``h`` is a task frame's homogeneous pose, its
first three rows flattened (12 floats from offset ``o``: ``R[0], p[0], R[1], p[1], ...``).
Nothing here raises on non-finite or huge finite values (no ``**``, no division by a value
that can be zero): they propagate as inf/NaN and the solver turns them into a zero step.
"""

from __future__ import annotations

import math

import numpy as np

from motion_graph.jit import njit

Vec3 = tuple[float, float, float]
Triad = tuple[Vec3, Vec3, Vec3]


def aim_triad(axis: Vec3 | None) -> Triad:
    """Return ``(p1, p2, a)``: a right-handed orthonormal triad in frame coordinates.

    ``p1`` and ``p2`` span the plane orthogonal to the unit aim axis ``a`` (the x axis when
    None), ``p1 × p2 = a``.
    """
    a = np.asarray(axis if axis is not None else (1.0, 0.0, 0.0), dtype=np.float64)
    helper = np.eye(3)[int(np.argmin(np.abs(a)))]
    p1 = np.cross(a, helper)
    p1 /= np.linalg.norm(p1)
    p2 = np.cross(a, p1)
    return (
        (float(p1[0]), float(p1[1]), float(p1[2])),
        (float(p2[0]), float(p2[1]), float(p2[2])),
        (float(a[0]), float(a[1]), float(a[2])),
    )


@njit
def aim_rate(
    r1: float, r2: float, c: float, gain: float, scale: float
) -> tuple[float, float, float]:
    """The desired rate of the two aim rows, and the aim angle.

    It drives the angle ``φ`` between the aim axis and the direction ``u`` to the target to
    zero, ``dφ/dt = -K φ``, also from behind. ``r = (b1·u, b2·u)`` and ``c = a·u`` are the
    residual and the cosine (see :func:`aim_rows`); compiled for the kernel
    (:mod:`motion_graph.ik.kernel`), plain Python without numba.

    Returns:
        ``(d1, d2, φ)``: the two rows' desired rates (scaled by ``scale`` [m]) and ``φ``
        [rad].
    """
    sin_phi = math.sqrt(r1 * r1 + r2 * r2)
    phi = math.atan2(sin_phi, c)
    if sin_phi > 1e-9:
        f = -gain * phi * c / sin_phi
        return f * (scale * r1), f * (scale * r2), phi
    if c < 0.0:  # exactly behind: turn in any direction
        return gain * math.pi * scale, 0.0, phi
    return 0.0, 0.0, phi


def position_rows(
    h: list[float],
    o: int,
    p_des: list[float],
    v: list[float],
    gain: float,
    coef: list[float],
    dx: list[float],
    res: list[float] | None,
) -> float:
    """Append the 3 rows of a position task: ``J = Jv`` of the frame origin.

    Desired rate ``v + K (p_des - p)``; residual ``p - p_des``.

    Returns:
        The squared error ``|p_des - p|²`` [m²].
    """
    p0, p1, p2 = h[o + 3], h[o + 7], h[o + 11]
    e0, e1, e2 = p_des[0] - p0, p_des[1] - p1, p_des[2] - p2
    # Rows e_k on the frame velocity: (e_k, p × e_k) on J_O.
    coef += (
        1.0, 0.0, 0.0, 0.0, p2, -p1,
        0.0, 1.0, 0.0, -p2, 0.0, p0,
        0.0, 0.0, 1.0, p1, -p0, 0.0,
    )  # fmt: skip
    dx += (v[0] + gain * e0, v[1] + gain * e1, v[2] + gain * e2)
    if res is not None:
        res += (-e0, -e1, -e2)
    return e0 * e0 + e1 * e1 + e2 * e2


def orientation_rows(
    err: Vec3,
    w: list[float],
    gain: float,
    scale: float,
    coef: list[float],
    dx: list[float],
    res: list[float] | None,
) -> float:
    """Append the 3 orientation rows of a pose task: ``Jω`` times ``scale`` [m].

    Args:
        err: ``log3(R_des Rᵀ)`` [rad] (world frame).
        w: Feed-forward angular velocity [rad/s].
        gain: Orientation gain [1/s].
        scale: ``orientation_scale_m`` [m].
        coef: Row coefficients, appended to.
        dx: Desired rates, appended to: ``(w + K err) scale``.
        res: Residuals (``-err scale``), appended to when not None.

    Returns:
        The squared scaled error [m²].
    """
    coef += (
        0.0, 0.0, 0.0, scale, 0.0, 0.0,
        0.0, 0.0, 0.0, 0.0, scale, 0.0,
        0.0, 0.0, 0.0, 0.0, 0.0, scale,
    )  # fmt: skip
    dx += ((w[0] + gain * err[0]) * scale, (w[1] + gain * err[1]) * scale,
           (w[2] + gain * err[2]) * scale)  # fmt: skip
    if res is not None:
        res += (err[0] * -scale, err[1] * -scale, err[2] * -scale)
    return (err[0] * err[0] + err[1] * err[1] + err[2] * err[2]) * (scale * scale)


def aim_rows(
    h: list[float],
    o: int,
    t: list[float],
    v: list[float],
    triad: Triad,
    gain: float,
    scale: float,
    min_dist: float,
    coef: list[float],
    dx: list[float],
    res: list[float] | None,
) -> float:
    """Append the 2 rows of an aim task.

    With ``(b1, b2, a) = R (p1, p2, a)`` the world-frame triad, ``u`` the unit direction to
    the target at distance ``dist``, ``r = (b1·u, b2·u)`` and ``c = a·u``:
    ``dr/dt = Cω ω + Cv (v_p - v_target)`` with ``Cω_i = b_i × u`` (``b1 × u = -c b2 +
    r2 a``, ``b2 × u = c b1 - r1 a``) and ``Cv_i = -(b_i - r_i u) / dist``: the exact
    Jacobian of the residual. Rows and residual are scaled by ``scale`` [m]. The desired
    rate drives the angle ``φ`` between ``a`` and ``u`` to zero, ``dφ/dt = -K φ`` (also
    from behind), plus the feed-forward that compensates the target's velocity ``v``.
    Targets closer than ``min_dist`` [m] give zero rows (the direction is undefined).

    Returns:
        The squared scaled angle ``(φ scale)²`` [m²].
    """
    r00, r01, r02, p0 = h[o], h[o + 1], h[o + 2], h[o + 3]
    r10, r11, r12, p1 = h[o + 4], h[o + 5], h[o + 6], h[o + 7]
    r20, r21, r22, p2 = h[o + 8], h[o + 9], h[o + 10], h[o + 11]
    w0, w1, w2 = t[0] - p0, t[1] - p1, t[2] - p2  # t - p (world)
    dist = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    if dist < min_dist:  # (a NaN distance goes on: NaN rows give a zero step)
        coef += (0.0,) * 12
        dx += (0.0, 0.0)
        if res is not None:
            res += (0.0, 0.0)
        return 0.0
    (q10, q11, q12), (q20, q21, q22), (qa0, qa1, qa2) = triad
    b10 = r00 * q10 + r01 * q11 + r02 * q12  # b1 = R p1
    b11 = r10 * q10 + r11 * q11 + r12 * q12
    b12 = r20 * q10 + r21 * q11 + r22 * q12
    b20 = r00 * q20 + r01 * q21 + r02 * q22  # b2 = R p2
    b21 = r10 * q20 + r11 * q21 + r12 * q22
    b22 = r20 * q20 + r21 * q21 + r22 * q22
    a0 = r00 * qa0 + r01 * qa1 + r02 * qa2  # a = R a_frame
    a1 = r10 * qa0 + r11 * qa1 + r12 * qa2
    a2 = r20 * qa0 + r21 * qa1 + r22 * qa2
    inv = 1.0 / dist
    u0, u1, u2 = w0 * inv, w1 * inv, w2 * inv
    r1 = b10 * u0 + b11 * u1 + b12 * u2
    r2 = b20 * u0 + b21 * u1 + b22 * u2
    c = a0 * u0 + a1 * u1 + a2 * u2
    si = -scale * inv
    # Scaled Cv_i = -(b_i - r_i u) / dist and Cω_i.
    v10, v11, v12 = si * (b10 - r1 * u0), si * (b11 - r1 * u1), si * (b12 - r1 * u2)
    v20, v21, v22 = si * (b20 - r2 * u0), si * (b21 - r2 * u1), si * (b22 - r2 * u2)
    sc, sr1, sr2 = scale * c, scale * r1, scale * r2
    o10, o11, o12 = sr2 * a0 - sc * b20, sr2 * a1 - sc * b21, sr2 * a2 - sc * b22
    o20, o21, o22 = sc * b10 - sr1 * a0, sc * b11 - sr1 * a1, sc * b12 - sr1 * a2
    # On J_O: (Cv, Cω + p × Cv).
    coef += (
        v10, v11, v12,
        o10 + p1 * v12 - p2 * v11, o11 + p2 * v10 - p0 * v12, o12 + p0 * v11 - p1 * v10,
        v20, v21, v22,
        o20 + p1 * v22 - p2 * v21, o21 + p2 * v20 - p0 * v22, o22 + p0 * v21 - p1 * v20,
    )  # fmt: skip
    d1, d2, phi = aim_rate(r1, r2, c, gain, scale)
    # The target's own motion: dr/dt gains -Cv v_target, compensated feed-forward.
    vt0, vt1, vt2 = v[0], v[1], v[2]
    dx += (
        d1 + (v10 * vt0 + v11 * vt1 + v12 * vt2),
        d2 + (v20 * vt0 + v21 * vt1 + v22 * vt2),
    )
    if res is not None:
        res += (sr1, sr2)
    ps = phi * scale
    return ps * ps

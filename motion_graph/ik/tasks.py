"""The IK's tasks: each active body part's rows of the task Jacobian, its rate and its error.

Every task row is a combination ``c = (cv, cw)`` (6,) of the world-frame joint Jacobians
``J_O = (Jv_O; Jω)`` that Pinocchio's ``computeJointJacobians`` leaves in ``data.J``
(``Jv_O`` is the velocity of the point at the world origin): the velocity of a frame
origin ``p`` is ``Jv_O - [p]× Jω``, so a row acting on that velocity with ``cv`` and on the
angular velocity with ``cw`` is ``(cv, cw + p × cv)`` on ``J_O``, restricted to the frame's
supporting joints. :func:`task_rows` writes every task's coefficients (m x 6), then builds
all rows with one product, ``J = (C J_O) ∘ mask``.

One function per task kind writes its rows ``r, r + 1, ...``: the coefficients ``coef``,
the desired rate ``dx``, the residual ``res`` (what :meth:`IkSolver.task_jacobian` returns;
``J`` is its exact derivative) and the task's error. A new kind of task is one more such
function and one more code (:mod:`motion_graph.ik.layout`).

All of them are compiled kernels (:mod:`motion_graph.jit`). Nothing here raises on
non-finite or huge finite values: they propagate as inf/NaN and the step turns them into a
zero step.
"""

from __future__ import annotations

import math

import numpy as np

from motion_graph.geometry import FloatArray
from motion_graph.ik.layout import AIM, P_KO, P_KP, P_MIN_AIM, P_SCALE, POSE, IntArray
from motion_graph.jit import ahead, njit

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
    residual and the cosine (see :func:`aim_rows`).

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


@njit
def position_rows(
    h: FloatArray,
    t: FloatArray,
    v: FloatArray,
    gain: float,
    coef: FloatArray,
    dx: FloatArray,
    res: FloatArray,
    r: int,
) -> float:
    """Rows ``r .. r + 2`` of a position task: ``J = Jv`` of the frame origin.

    Desired rate ``v + K (t - p)``; residual ``p - t``.

    Args:
        h: The frame's homogeneous world pose (4, 4).
        t: Target position [m] (3,).
        v: Its feed-forward velocity [m/s] (3,).
        gain: Position gain ``K`` [1/s].
        coef: Row coefficients on ``J_O`` (m, 6), written.
        dx: Desired rates, written.
        res: Residuals, written.
        r: First row.

    Returns:
        The squared error ``|t - p|²`` [m²].
    """
    p0, p1, p2 = h[0, 3], h[1, 3], h[2, 3]
    e0, e1, e2 = t[0] - p0, t[1] - p1, t[2] - p2
    # Rows e_k on the frame velocity: (e_k, p × e_k) on J_O.
    coef[r, 0], coef[r, 4], coef[r, 5] = 1.0, p2, -p1
    coef[r + 1, 1], coef[r + 1, 3], coef[r + 1, 5] = 1.0, -p2, p0
    coef[r + 2, 2], coef[r + 2, 3], coef[r + 2, 4] = 1.0, p1, -p0
    dx[r] = v[0] + gain * e0
    dx[r + 1] = v[1] + gain * e1
    dx[r + 2] = v[2] + gain * e2
    res[r], res[r + 1], res[r + 2] = -e0, -e1, -e2
    sq: float = e0 * e0 + e1 * e1 + e2 * e2
    return sq


@njit
def orientation_rows(
    err: FloatArray,
    w: FloatArray,
    gain: float,
    scale: float,
    coef: FloatArray,
    dx: FloatArray,
    res: FloatArray,
    r: int,
) -> float:
    """Rows ``r .. r + 2``, the orientation rows of a pose task: ``Jω`` times ``scale`` [m].

    Desired rate ``(w + K err) scale``; residual ``-err scale`` (``J`` is its derivative at
    zero error).

    Args:
        err: ``log3(R_des Rᵀ)`` [rad] (world frame) (3,).
        w: Feed-forward angular velocity [rad/s] (3,).
        gain: Orientation gain ``K`` [1/s].
        scale: ``orientation_scale_m`` [m].
        coef: Row coefficients on ``J_O`` (m, 6), written.
        dx: Desired rates, written.
        res: Residuals, written.
        r: First row.

    Returns:
        The squared scaled error [m²].
    """
    so = 0.0
    for k in range(3):
        coef[r + k, 3 + k] = scale
        e = err[k]
        dx[r + k] = (w[k] + gain * e) * scale
        res[r + k] = e * -scale
        so += e * e
    return so * (scale * scale)


@njit
def aim_rows(
    h: FloatArray,
    t: FloatArray,
    v: FloatArray,
    triad: FloatArray,
    gain: float,
    scale: float,
    min_dist: float,
    coef: FloatArray,
    dx: FloatArray,
    res: FloatArray,
    r: int,
) -> float:
    """Rows ``r, r + 1`` of an aim task: the axis ``a`` of the frame points at ``t``.

    With ``(b1, b2, a) = R (p1, p2, a)`` the world-frame triad, ``u`` the unit direction to
    the target at distance ``dist``, ``r = (b1·u, b2·u)`` and ``c = a·u``:
    ``dr/dt = Cω ω + Cv (v_p - v_target)`` with ``Cω_i = b_i × u`` (``b1 × u = -c b2 +
    r2 a``, ``b2 × u = c b1 - r1 a``) and ``Cv_i = -(b_i - r_i u) / dist``: the exact
    Jacobian of the residual. Rows and residual are scaled by ``scale`` [m]. The desired
    rate drives the angle ``φ`` between ``a`` and ``u`` to zero, ``dφ/dt = -K φ`` (also
    from behind, :func:`aim_rate`), plus the feed-forward that compensates the target's
    velocity ``v``. Targets closer than ``min_dist`` [m] give zero rows (the direction is
    undefined).

    Args:
        h: The frame's homogeneous world pose (4, 4).
        t: The point to aim at [m] (3,).
        v: Its velocity [m/s] (3,).
        triad: ``(p1, p2, a)`` in frame coordinates, rows (3, 3) (:func:`aim_triad`).
        gain: Orientation gain ``K`` [1/s].
        scale: ``orientation_scale_m`` [m].
        min_dist: ``min_aim_distance_m`` [m].
        coef: Row coefficients on ``J_O`` (m, 6), written.
        dx: Desired rates, written.
        res: Residuals, written.
        r: First row.

    Returns:
        The angle ``φ`` [rad] (0 when the target is too close).
    """
    w0, w1, w2 = t[0] - h[0, 3], t[1] - h[1, 3], t[2] - h[2, 3]
    dist = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    if dist < min_dist:  # rows stay zero (a NaN distance goes on: NaN rows give a zero step)
        dx[r] = 0.0
        dx[r + 1] = 0.0
        res[r] = 0.0
        res[r + 1] = 0.0
        return 0.0
    # World triad: b1 = R p1, b2 = R p2, a = R a_frame.
    b = np.empty((3, 3))
    for k in range(3):
        for i in range(3):
            b[k, i] = h[i, 0] * triad[k, 0] + h[i, 1] * triad[k, 1] + h[i, 2] * triad[k, 2]
    inv = 1.0 / dist
    u0, u1, u2 = w0 * inv, w1 * inv, w2 * inv
    r1 = b[0, 0] * u0 + b[0, 1] * u1 + b[0, 2] * u2
    r2 = b[1, 0] * u0 + b[1, 1] * u1 + b[1, 2] * u2
    c = b[2, 0] * u0 + b[2, 1] * u1 + b[2, 2] * u2
    si = -scale * inv
    sc, sr1, sr2 = scale * c, scale * r1, scale * r2
    u = (u0, u1, u2)
    p = (h[0, 3], h[1, 3], h[2, 3])
    cv = np.empty((2, 3))
    cw = np.empty((2, 3))
    for i in range(3):
        cv[0, i] = si * (b[0, i] - r1 * u[i])  # scaled Cv_k = -(b_k - r_k u) / dist
        cv[1, i] = si * (b[1, i] - r2 * u[i])
        cw[0, i] = sr2 * b[2, i] - sc * b[1, i]  # scaled Cω_k
        cw[1, i] = sc * b[0, i] - sr1 * b[2, i]
    for k in range(2):  # on J_O: (Cv, Cω + p × Cv)
        row = r + k
        coef[row, 0], coef[row, 1], coef[row, 2] = cv[k, 0], cv[k, 1], cv[k, 2]
        coef[row, 3] = cw[k, 0] + p[1] * cv[k, 2] - p[2] * cv[k, 1]
        coef[row, 4] = cw[k, 1] + p[2] * cv[k, 0] - p[0] * cv[k, 2]
        coef[row, 5] = cw[k, 2] + p[0] * cv[k, 1] - p[1] * cv[k, 0]
    d1, d2, phi = aim_rate(r1, r2, c, gain, scale)
    # The target's own motion: dr/dt gains -Cv v_target, compensated feed-forward.
    dx[r] = d1 + (cv[0, 0] * v[0] + cv[0, 1] * v[1] + cv[0, 2] * v[2])
    dx[r + 1] = d2 + (cv[1, 0] * v[0] + cv[1, 1] * v[1] + cv[1, 2] * v[2])
    res[r], res[r + 1] = sr1, sr2
    return phi


@njit
def task_rows(
    kin_h: FloatArray,
    jac: FloatArray,
    tp: FloatArray,
    tv: FloatArray,
    rot_err: FloatArray,
    tw: FloatArray,
    tasks: IntArray,
    mask: FloatArray,
    triads: FloatArray,
    par: FloatArray,
    jm: FloatArray,
    dx: FloatArray,
    res: FloatArray,
    sq: FloatArray,
    err: FloatArray,
) -> float:
    """Every task's rows: the task Jacobian ``jm`` (m, n), rates ``dx``, residuals ``res``.

    Args:
        kin_h: Homogeneous world poses of the parts (parts, 4, 4); the task frames' rows
            current.
        jac: World joint Jacobians ``J_O`` (6, n) at the same posture.
        tp: Target positions [m] by slot (slots, 3).
        tv: Target velocities [m/s] by slot (slots, 3).
        rot_err: Per task, ``log3(R_des Rᵀ)`` [rad] of full pose tasks (t, 3).
        tw: Target angular velocities [rad/s] by slot (slots, 3).
        tasks: Per task ``(code, slot, part row in kin_h, first row)`` (t, 4).
        mask: Per row, 1.0 for the joints that move its frame (m, n).
        triads: Per slot, the aim triad (slots, 3, 3).
        par: Scalar parameters (``P_*``).
        jm: Receives the task Jacobian (m, n).
        dx: Receives the desired rates (m,).
        res: Receives the residuals (m,).
        sq: Receives each task's squared error [m²] (orientation and aim scaled to metres).
        err: Receives each task's position error squared [m²] and angle [rad] (t, 2).

    Returns:
        The bound on the largest squared task error [m²] that the damping uses: the
        position-only tasks' errors summed, the others one by one.
    """
    m, n = jm.shape
    if tasks.shape[0] == 0:
        return 0.0
    coef = np.zeros((m, 6))
    kp, ko, scale = par[P_KP], par[P_KO], par[P_SCALE]
    for ti in range(tasks.shape[0]):
        code, slot, part, r = tasks[ti, 0], tasks[ti, 1], tasks[ti, 2], tasks[ti, 3]
        h = kin_h[part]
        if code == AIM:
            phi = aim_rows(
                h, tp[slot], tv[slot], triads[slot], ko, scale, par[P_MIN_AIM], coef, dx, res, r
            )
            ps = phi * scale
            sq[ti] = ps * ps
            err[ti, 0], err[ti, 1] = 0.0, phi
            continue
        s = position_rows(h, tp[slot], tv[slot], kp, coef, dx, res, r)
        err[ti, 0], err[ti, 1] = s, 0.0
        if code == POSE:
            e = rot_err[ti]
            s += orientation_rows(e, tw[slot], ko, scale, coef, dx, res, r + 3)
            err[ti, 1] = math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
        sq[ti] = s
    for i in range(m):  # J = (C J_O) ∘ mask
        for j in range(n):
            acc = 0.0
            for k in range(6):
                acc += coef[i, k] * jac[k, j]
            jm[i, j] = acc * mask[i, j]
    # Python's max semantics (the first of equal or unordered values wins).
    k_pos = 0
    while k_pos < tasks.shape[0] and tasks[k_pos, 0] != POSE and tasks[k_pos, 0] != AIM:
        k_pos += 1
    if k_pos:
        best = 0.0
        for ti in range(k_pos):
            best += sq[ti]
    else:
        best = sq[0]
        k_pos = 1
    for ti in range(k_pos, tasks.shape[0]):
        if sq[ti] > best:
            best = sq[ti]
    return best


# the ahead-of-time build when it runs (motion_graph.aot)
task_rows = ahead(task_rows)

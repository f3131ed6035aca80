"""The prioritised, weighted damped least squares of one IK step (a compiled kernel).

For the task Jacobian ``J`` (m x n, rows grouped by priority level, the most important
first), the inverse joint weights ``W⁻¹`` (zero at the joints held at a limit), the held
joints' velocities ``f``, the desired task rates ``dx`` and the null-space pull ``z``
[rad/s]: with ``G = J W⁻¹ Jᵀ + λ0² I = L Lᵀ`` (Cholesky, rows in priority order),

    dq = f + z + W⁻¹ Jᵀ L⁻ᵀ (y - L⁻¹ J z)

where ``y`` is solved level by level. Level ``k`` (rows ``R_k``) gets what the levels above
left of its rate, ``r_k = dx_k - (J f)_k - L_{k,<k} y_{<k}``, and

    y_k = L_kk⁻¹ r_k                          (undamped), or
    y_k = L_kkᵀ (L_kk L_kkᵀ + E_k)⁻¹ r_k      (damped, E_k the extra damping of its tasks).

Why this is the hierarchy: ``Q = L⁻¹ J W^-1/2`` has (to ``λ0²``) orthonormal rows, and a
level's rows of ``Q`` are its rows made orthogonal to every more important row (Gram-Schmidt
in priority order); ``L_kk L_kkᵀ - λ0² I = J_k P_<k W⁻¹ Jᵀ_k`` is the level's Gram matrix
projected into the null space ``P_<k`` of the levels above (the Schur complement). So a
level moves only along directions the levels above do not use, with the damped
pseudo-inverse of its projected Jacobian, and it never changes what they achieve (up to the
``λ0²`` leakage of a damped projection: about 0.1 mm of steady error for the defaults). A
direction of a lower task that a higher one already decides (a conflict) has a projected
singular value of zero: it is damped (:mod:`motion_graph.ik.damping`), so the lower task
gives it up instead of pulling. With one level, or with no damping anywhere, this is exactly
the flat weighted DLS, ``dq = f + z + W⁻¹Jᵀ[(G + E)⁻¹ (dx - J f) - G⁻¹ J z]``: equal
priorities blend by weight. The null-space pull is projected with ``λ0`` only, into the null
space of every level. Only small m x m systems are factorised (:mod:`motion_graph.ik.linalg`).
"""

from __future__ import annotations

import numpy as np

from motion_graph.geometry import FloatArray
from motion_graph.ik.damping import task_damping
from motion_graph.ik.layout import P_LAM0_2, P_PIVOT_OK, P_SQ_OK, T_LEVEL, T_ROW, IntArray
from motion_graph.ik.linalg import cholesky, llt_solve
from motion_graph.jit import njit


@njit
def level_solve(
    low: FloatArray,
    r: FloatArray,
    a: int,
    b: int,
    damped: bool,
    tasks: IntArray,
    t0: int,
    t1: int,
    m: int,
    extra: FloatArray,
    y: FloatArray,
) -> None:
    """``y[a:b]`` of one level from its residual rate ``r[a:b]`` (see the module docstring).

    Args:
        low: The Cholesky factor ``L`` of ``G`` (m, m).
        r: The level's residual rates in rows ``a .. b - 1`` (after the levels above).
        a: First row of the level.
        b: One past its last row.
        damped: Whether any of its tasks has extra damping.
        tasks: The task table.
        t0: First task of the level.
        t1: One past its last task.
        m: Number of rows.
        extra: Each task's extra damping ``λ²`` [m²].
        y: Receives the level's rows.
    """
    if not damped:  # forward substitution: L_kk y_k = r_k
        for i in range(a, b):
            s = r[i]
            for k in range(a, i):
                s -= low[i, k] * y[k]
            y[i] = s / low[i, i]
        return
    mk = b - a
    s_mat = np.empty((mk, mk))  # L_kk L_kkᵀ + E_k (lower triangle)
    for i in range(mk):
        for j in range(i + 1):
            acc = 0.0
            for k in range(j + 1):
                acc += low[a + i, a + k] * low[a + j, a + k]
            s_mat[i, j] = acc
    nt = tasks.shape[0]
    for ti in range(t0, t1):
        stop = tasks[ti + 1, T_ROW] if ti + 1 < nt else m
        for i in range(tasks[ti, T_ROW], stop):
            s_mat[i - a, i - a] += extra[ti]
    ls = np.zeros((mk, mk))
    cholesky(s_mat, ls)
    x = np.empty(mk)
    llt_solve(ls, r[a:b].copy(), x)
    for i in range(mk):  # y_k = L_kkᵀ x
        acc = 0.0
        for k in range(i, mk):
            acc += low[a + k, a + i] * x[k]
        y[a + i] = acc


@njit
def dls_solve(
    jm: FloatArray,
    winv: FloatArray,
    f: FloatArray,
    z: FloatArray,
    dx: FloatArray,
    sq: FloatArray,
    sq_max: float,
    tasks: IntArray,
    par: FloatArray,
    w: FloatArray,
    dq: FloatArray,
    extra: FloatArray,
) -> None:
    """``dq = f + z + W⁻¹Jᵀ w`` [rad/s] into ``dq`` (see the module docstring).

    Args:
        jm: The task Jacobian (m, n), rows in priority order.
        winv: The inverse joint weights, zero at the held joints.
        f: The held joints' velocities [rad/s] (zero elsewhere).
        z: The null-space pull, zero at the held joints.
        dx: The desired task rates.
        sq: Each task's squared error [m²].
        sq_max: The bound on the largest squared task error [m²].
        tasks: The task table (columns ``T_*``), tasks in row order.
        par: Scalar parameters.
        w: Receives ``w`` with ``dq = f + z + W⁻¹Jᵀ w``.
        dq: Receives the joint velocity [rad/s].
        extra: Receives each task's extra damping ``λ²`` [m²].

    With no task rows, ``dq = f + z`` (the rest pull alone).
    """
    m, n = jm.shape
    if m == 0:
        for j in range(n):
            dq[j] = f[j] + z[j]
        return
    jw = np.empty((m, n))
    for i in range(m):
        for j in range(n):
            jw[i, j] = jm[i, j] * winv[j]
    a = np.empty((m, m))
    r = np.empty(m)  # dx - J f: what the free joints must do
    jz = np.empty(m)  # J z
    for i in range(m):
        for k in range(i + 1):
            acc = 0.0
            for j in range(n):
                acc += jm[i, j] * jw[k, j]
            a[i, k] = acc
        a[i, i] += par[P_LAM0_2]
        acc_f = 0.0
        acc_z = 0.0
        for j in range(n):
            acc_f += jm[i, j] * f[j]
            acc_z += jm[i, j] * z[j]
        r[i] = dx[i] - acc_f
        jz[i] = acc_z
    low = np.zeros((m, m))
    cholesky(a, low)
    large = sq_max > par[P_SQ_OK]
    pivot_ok = par[P_PIVOT_OK]
    pivots = np.empty(m)
    for i in range(m):
        pivots[i] = low[i, i]
    y = np.empty(m)
    nt = tasks.shape[0]
    t0 = 0
    while t0 < nt:
        t1 = t0 + 1
        while t1 < nt and tasks[t1, T_LEVEL] == tasks[t0, T_LEVEL]:
            t1 += 1
        ra = tasks[t0, T_ROW]
        rb = tasks[t1, T_ROW] if t1 < nt else m
        for i in range(ra, rb):  # what the levels above left of this level's rate
            s = r[i]
            for k in range(ra):
                s -= low[i, k] * y[k]
            r[i] = s
        mn = pivots[ra]
        for i in range(ra + 1, rb):
            if pivots[i] < mn:
                mn = pivots[i]
        damped = False
        if mn > pivot_ok and not large:
            for ti in range(t0, t1):
                extra[ti] = 0.0
        else:
            damped = task_damping(pivots, large, sq, tasks, t0, t1, m, t0 == 0, par, extra)
        level_solve(low, r, ra, rb, damped, tasks, t0, t1, m, extra, y)
        t0 = t1
    # The rest pull in the null space of every level: y - L⁻¹ J z, then w = L⁻ᵀ (...).
    yz = np.empty(m)
    for i in range(m):
        s = jz[i]
        for k in range(i):
            s -= low[i, k] * yz[k]
        yz[i] = s / low[i, i]
    for i in range(m - 1, -1, -1):
        s = y[i] - yz[i]
        for k in range(i + 1, m):
            s -= low[k, i] * w[k]
        w[i] = s / low[i, i]
    for j in range(n):
        acc = 0.0
        for i in range(m):
            acc += w[i] * jw[i, j]
        dq[j] = acc + z[j] + f[j]

"""The IK step: task rows, damped least squares, joint limits, speed limits, in one call.

:func:`ik_step` is the one implementation of the step (the maths is in
:mod:`motion_graph.ik.solver`'s documentation). It runs as one numba-compiled call
(:mod:`motion_graph.jit`) instead of about forty numpy, eigenpy and Pinocchio calls with
Python between them: for the package's character (18 joints, 8 task rows) the work itself
is a few thousand multiply-adds, and the call costs a few microseconds. Without numba (or
with :attr:`IkSettings.compiled` False) the same functions run as plain Python
(:func:`motion_graph.jit.as_python`).

It is made of small kernels, one concept each: the task rows (:mod:`.tasks`), the damping
(:mod:`.damping`), the solve (:mod:`.dls`, :mod:`.linalg`) and the limits (:mod:`.limits`).

Array arguments (``nq`` posture coordinates, ``n`` velocity columns (``nv``), ``m`` task
rows, ``t`` tasks, ``nb`` ball joints; all float64 unless said):

- ``q`` (nq,): posture [rad]; ball joints' quaternions of unit length
  (:mod:`.manifold`).
- ``kin_h`` (parts, 4, 4): homogeneous world poses of the parts; the task frames' rows must
  be current at ``q``.
- ``jac`` (6, n): world joint Jacobians ``(Jv_O; Jω)`` at ``q`` (Pinocchio's ``data.J``).
- ``tp``, ``tv``, ``tw`` (slots, 3): target positions [m], velocities [m/s], angular
  velocities [rad/s], by IK slot.
- ``rot_err`` (t, 3): ``log3(R_des Rᵀ)`` [rad] of each full pose task (other rows unused).
- ``tasks`` (t, 4) int64: per task ``(code, slot, part row in kin_h, first row)``, codes
  as :data:`motion_graph.ik.layout.POS`, ``POSE``, ``AIM``; position-only tasks first.
- ``mask`` (m, n): 1.0 for the joints that move each row's frame.
- ``triads`` (slots, 3, 3): per slot the aim triad ``(p1, p2, a)`` in frame coordinates.
- ``vec`` (8, n): the rows named by the ``V_*`` constants (:mod:`.layout`), per column.
- ``par`` (14,): the scalars named by the ``P_*`` constants (:mod:`.layout`).
- ``frozen`` (n,) bool: columns frozen at a limit in the last step; updated in place.
- ``out_q`` (nq,): receives ``q_next``.
- ``out_dq`` (n,): receives ``dq``, with ``q_next = q ⊕ dq dt``.
- ``extra`` (t,): receives each task's extra damping ``λ²`` [m²] (0 when none).
- ``qcol`` (n,) int64, ``balls`` (nb, 5) int64: the joint layout (:mod:`.manifold`).
- ``ball_lim`` (nb, 6): the ball joints' swing-twist limits (:mod:`.ball_limits`).
- ``rest_quat`` (nb, 4): their rest rotations.

On the configuration manifold (:mod:`.manifold`): the rest pull is ``k_ns (q_rest ⊖ q)``, the
next posture ``q ⊕ dq dt``; a ball joint's columns are solved in its limit basis
(:mod:`.ball_limits`). For a model without ball joints (``qcol`` the identity, ``nb = 0``)
every one of these is the plain vector operation.
"""

from __future__ import annotations

import math

import numpy as np

from motion_graph import jit
from motion_graph.geometry import FloatArray
from motion_graph.geometry.swing_twist import quat_between
from motion_graph.ik.ball_limits import (
    ball_coordinates,
    clamp_ball,
    from_basis,
    rotate_columns,
    to_basis,
)
from motion_graph.ik.dls import dls_solve
from motion_graph.ik.layout import (
    N_PAR,
    P_KNS,
    P_LAM0_2,
    P_MARGIN,
    P_PASSES,
    V_INV_LIM,
    V_LOWER,
    V_LOWER_IN,
    V_NEG_W,
    V_REST,
    V_UPPER,
    V_UPPER_IN,
    V_WINV,
    BoolArray,
    IntArray,
)
from motion_graph.ik.limits import (
    freeze_pushing,
    integrate_clipped,
    limit_sides,
    speed_limit,
    still_pushing,
    stop_pushing,
    warm_start,
)
from motion_graph.ik.manifold import integrate_ball, rest_pull, velocity_between
from motion_graph.ik.tasks import task_rows
from motion_graph.jit import njit

#: Bits of the status :func:`ik_step` returns.
BAD_Q = 1
FROZEN_CHANGED = 2


@njit
def finish(
    q: FloatArray,
    dq: FloatArray,
    vec: FloatArray,
    dt: float,
    q_next: FloatArray,
    dq_out: FloatArray,
    qcol: IntArray,
    balls: IntArray,
    ball_lim: FloatArray,
    basis: FloatArray,
    fz: BoolArray,
) -> int:
    """The step's velocity with the speed limits applied, and the next posture, limited.

    Args:
        q: The posture (nq,).
        dq: The solution, in the ball joints' limit bases (n,); left unchanged.
        vec: The per-column vectors.
        dt: The step length [s].
        q_next: Receives ``q ⊕ dq_out dt``, clipped / clamped into the limits (nq,).
        dq_out: Receives the joint velocity [rad/s] (n,): ``dq`` with the ball joints'
            columns back in their own frames, scaled to the speed limits.
        qcol: Column -> ``q`` index (:mod:`.manifold`).
        balls: The ball joints.
        ball_lim: Their limits.
        basis: Their limit bases.
        fz: The columns frozen at a limit (a ball joint's frozen limit is held exactly).

    Returns:
        -1 when ``q`` is not finite, else 1 when clipping changed the posture, 0 when not.
    """
    dq_out[:] = dq
    nb = balls.shape[0]
    if nb:
        from_basis(dq, balls, basis, dq_out)
    if not speed_limit(dq_out, vec[V_INV_LIM]):
        qq = 0.0
        for j in range(q.shape[0]):
            qq += q[j] * q[j]
        if not math.isfinite(qq):
            return -1
        dq_out[:] = 0.0  # defensive: never hand out NaN
    if not nb:
        return integrate_clipped(q, dq_out, dt, vec[V_LOWER], vec[V_UPPER], q_next)
    clipped = 0
    lower, upper = vec[V_LOWER], vec[V_UPPER]
    for j in range(dq_out.shape[0]):
        iq = qcol[j]
        if iq >= 0:
            raw = dq_out[j] * dt + q[iq]
            x = min(max(raw, lower[j]), upper[j])
            q_next[iq] = x
            if x != raw:
                clipped = 1
    for n in range(nb):
        bl = balls[n]
        iq, iv = bl[0], bl[1]
        integrate_ball(q, iq, dq_out[iv] * dt, dq_out[iv + 1] * dt, dq_out[iv + 2] * dt, q_next)
        moved = clamp_ball(q_next, iq, bl[2], bl[3], bl[4], ball_lim[n], fz[iv + 1], fz[iv + 2])
        if moved == 1:
            clipped = 1
        elif moved == 2:  # held on a frozen limit: the velocity that leads there
            wx, wy, wz = quat_between(
                q[iq], q[iq + 1], q[iq + 2], q[iq + 3],
                q_next[iq], q_next[iq + 1], q_next[iq + 2], q_next[iq + 3],
            )  # fmt: skip
            dq_out[iv], dq_out[iv + 1], dq_out[iv + 2] = wx / dt, wy / dt, wz / dt
    return clipped


@njit
def ik_step(
    q: FloatArray,
    kin_h: FloatArray,
    jac: FloatArray,
    tp: FloatArray,
    tv: FloatArray,
    rot_err: FloatArray,
    tw: FloatArray,
    tasks: IntArray,
    mask: FloatArray,
    triads: FloatArray,
    vec: FloatArray,
    par: FloatArray,
    frozen: BoolArray,
    out_q: FloatArray,
    out_dq: FloatArray,
    extra: FloatArray,
    dt: float,
    qcol: IntArray,
    balls: IntArray,
    ball_lim: FloatArray,
    rest_quat: FloatArray,
) -> int:
    """One IK step (see the module documentation for the arguments).

    Returns:
        Status bits: :data:`BAD_Q` (``q`` not finite; ``frozen``, ``out_q`` and ``out_dq``
        are then unchanged or partial and must not be used), :data:`FROZEN_CHANGED`.
    """
    n = out_dq.shape[0]
    m = mask.shape[0]
    nt = tasks.shape[0]
    nb = balls.shape[0]
    kns = par[P_KNS]
    z = np.empty(n)  # the null-space pull toward the rest posture [rad/s]
    basis = np.empty((nb, 3, 3))
    if nb:
        # Each column's limit coordinate and bounds; ball joints' columns in their bases.
        qc = np.empty(n)
        for j in range(n):
            if qcol[j] >= 0:
                qc[j] = q[qcol[j]]
        lower_in, upper_in = vec[V_LOWER_IN].copy(), vec[V_UPPER_IN].copy()
        ball_coordinates(q, balls, ball_lim, par[P_MARGIN], qc, lower_in, upper_in, basis)
        rest_pull(q, vec[V_REST], qcol, balls, rest_quat, kns, z)
        to_basis(z, balls, basis)
    else:
        qc = q
        lower_in, upper_in = vec[V_LOWER_IN], vec[V_UPPER_IN]
        rest = vec[V_REST]
        for j in range(n):
            z[j] = (rest[j] - q[j]) * kns
    jm = np.empty((m, n))
    dx = np.zeros(m)
    sq = np.zeros(nt)
    zw = np.empty(n)
    sq_max = 0.0
    if m:
        res = np.empty(m)
        err = np.empty((nt, 2))
        sq_max = task_rows(
            kin_h, jac, tp, tv, rot_err, tw, tasks, mask, triads, par, jm, dx, res, sq, err
        )
        if nb:
            rotate_columns(jm, balls, basis)
        neg_w = vec[V_NEG_W]
        for j in range(n):
            zw[j] = z[j] * neg_w[j]
    else:
        extra[:] = 0.0
    y = np.zeros(m)
    dq = np.empty(n)
    q_next = out_q
    # Warm start: last step's frozen joints that are still at their limit.
    fz = np.zeros(n, dtype=np.bool_)
    warm = warm_start(frozen, qc, lower_in, upper_in, fz)
    done = False
    if warm:
        z_free = z.copy()
        for j in range(n):
            if fz[j]:
                z[j] = 0.0
        dls_solve(jm, vec, fz, zw, z, dx, sq, sq_max, tasks, par, y, dq, extra)
        clipped = finish(q, dq, vec, dt, q_next, out_dq, qcol, balls, ball_lim, basis, fz)
        if clipped < 0:
            return BAD_Q
        if not still_pushing(fz, z_free, y, jm, vec[V_WINV], qc, lower_in):
            # A frozen joint would leave its limit: solve from scratch.
            for j in range(n):
                if fz[j]:
                    z[j] = z_free[j]
                    fz[j] = False
            warm = False
        elif clipped == 0:
            done = True
    if not done and not warm:
        dls_solve(jm, vec, fz, zw, z, dx, sq, sq_max, tasks, par, y, dq, extra)
        clipped = finish(q, dq, vec, dt, q_next, out_dq, qcol, balls, ball_lim, basis, fz)
        if clipped < 0:
            return BAD_Q
        done = clipped == 0
    if not done:
        # Joints at a limit that the solution pushes further into: freeze them, re-solve.
        outside = np.empty(n)
        if limit_sides(qc, lower_in, upper_in, outside):
            grew = False
            exhausted = True
            for _ in range(int(par[P_PASSES])):
                if not freeze_pushing(outside, dq, z, fz):
                    exhausted = False
                    break
                grew = True
                dls_solve(jm, vec, fz, zw, z, dx, sq, sq_max, tasks, par, y, dq, extra)
            if exhausted:
                stop_pushing(outside, dq)
            if grew and finish(q, dq, vec, dt, q_next, out_dq, qcol, balls, ball_lim,
                               basis, fz) < 0:  # fmt: skip
                return BAD_Q
        inv_dt = 1.0 / dt
        if nb:
            velocity_between(q, q_next, qcol, balls, inv_dt, out_dq)
        else:
            for j in range(n):
                out_dq[j] = (q_next[j] - q[j]) * inv_dt
    status = 0
    for j in range(n):
        if frozen[j] != fz[j]:
            status = FROZEN_CHANGED
        frozen[j] = fz[j]
    return status


if jit.AHEAD is not None:  # the same function, compiled ahead of time (motion_graph.aot)
    ik_step = jit.AHEAD.ik_step

_warm = False


def is_warm() -> bool:
    """Whether :func:`warm_up` has run in this process (the next solver starts at once)."""
    return _warm


def warm_up() -> None:
    """Compile (or load from the disk cache) :func:`ik_step` and the task rows now, once.

    The solver calls it when it is made, so the first control tick does not pay for the
    compilation. A tiny problem with the argument types of a real step (two joints, one
    position task) selects the same compiled variants.
    """
    global _warm
    if _warm:
        return
    n = 2  # with one column, a (6, 1) array would count as row-major too
    jac = np.asfortranarray(np.zeros((6, n)))  # Pinocchio's data.J is column-major
    kin_h = np.tile(np.eye(4), (1, 1, 1))
    tasks = np.array([[0, 0, 0, 0]], dtype=np.int64)
    vec = np.zeros((8, n))
    vec[V_LOWER], vec[V_UPPER] = -1.0, 1.0
    vec[V_LOWER_IN], vec[V_UPPER_IN], vec[V_WINV] = -1.0, 1.0, 1.0
    par = np.zeros(N_PAR)
    par[P_LAM0_2], par[P_PASSES] = 1e-6, 1.0
    t3 = np.zeros((1, 3))
    mask, triads = np.ones((3, n)), np.zeros((1, 3, 3))
    ik_step(
        np.zeros(n), kin_h, jac, t3, t3, t3, t3, tasks, mask, triads, vec, par,
        np.zeros(n, dtype=np.bool_), np.empty(n), np.empty(n), np.zeros(1), 0.01,
        np.arange(n, dtype=np.int64), np.zeros((0, 5), dtype=np.int64), np.zeros((0, 6)),
        np.zeros((0, 4)),
    )  # fmt: skip
    task_rows(
        kin_h, jac, t3, t3, t3, t3, tasks, mask, triads, par, np.zeros((3, n)), np.zeros(3),
        np.zeros(3), np.zeros(1), np.zeros((1, 2)),
    )  # fmt: skip
    _warm = True

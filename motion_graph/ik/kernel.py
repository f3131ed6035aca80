"""The IK step: task rows, damped least squares, joint limits, speed limits, in one call.

:func:`ik_step` is the one implementation of the step (the maths is in
:mod:`motion_graph.ik.solver`'s documentation). It runs as one numba-compiled call
(:mod:`motion_graph.jit`) instead of about forty numpy, eigenpy and Pinocchio calls with
Python between them: for the package's character (18 joints, 8 task rows) the work itself
is a few thousand multiply-adds, and the call costs a few microseconds. Without numba (or
with :attr:`IkSettings.compiled` False) the same functions run as plain Python
(:func:`motion_graph.jit.as_python`).

It is made of small kernels, one concept each: the task rows (:mod:`.tasks`), the
self-collision pairs (:mod:`.collision`), the damping (:mod:`.damping`), the prioritised
solve (:mod:`.dls`, :mod:`.linalg`) and the joint limits (:mod:`.limits`). The step:

1. task rows, the pairs within the influence distance and their damper bounds, and every
   joint's velocity box (position, speed and acceleration limits);
2. solve the hierarchy (pairs' equalities first, then the task levels, then the rest pull);
3. hold the joints that left their box at the bound they crossed, make every violated pair
   bound an equality at the top, and solve again, at most ``P_PASSES`` more times;
4. clamp into the boxes, integrate, clip into the position limits.

Array arguments (``nq`` posture coordinates, ``n`` velocity columns (``nv``), ``m`` task
rows, ``t`` tasks, ``g`` collision bodies, ``c`` pairs, ``nb`` ball joints; all float64
unless said):

- ``q`` (nq,): posture [rad]; ball joints' quaternions of unit length (:mod:`.manifold`).
- ``kin_h`` (parts, 4, 4): homogeneous world poses of the parts, current at ``q``.
- ``jac`` (6, n): world joint Jacobians ``(Jv_O; Jω)`` at ``q`` (Pinocchio's ``data.J``).
- ``tp``, ``tv``, ``tw`` (slots, 3): target positions [m], velocities [m/s], angular
  velocities [rad/s], by IK slot.
- ``rot_err`` (t, 3): ``log3(R_des Rᵀ)`` [rad] of each full pose task (other rows unused).
- ``tasks`` (t, 5) int64: per task ``(code, slot, part row in kin_h, first row, level)``
  (columns ``T_*`` of :mod:`.layout`), codes ``POS``, ``POSE``, ``AIM``; in row order,
  levels ascending (0 the most important).
- ``mask`` (m, n): 1.0 for the joints that move each row's frame.
- ``triads`` (slots, 3, 3): per slot the aim triad ``(p1, p2, a)`` in frame coordinates.
- ``vec`` (N_VEC, n): the rows named by the ``V_*`` constants (:mod:`.layout`), per column.
- ``par`` (N_PAR,): the scalars named by the ``P_*`` constants (:mod:`.layout`).
- ``frozen`` (n,) int64: the columns the last step held at a bound of their box (-1 the
  lower, 1 the upper, 0 free), held again first; receives this step's.
- ``out_q`` (nq,): receives ``q_next``.
- ``out_dq`` (n,): receives ``dq``, with ``q_next = q ⊕ dq dt``.
- ``extra`` (t,): receives each task's extra damping ``λ²`` [m²] (0 when none).
- ``dt``: step length [s]; ``q_state`` (2, nq): the ``Q_*`` rows (the posture the last
  step returned, updated, NaN: none; the posture ``amax`` is for); ``motion`` (2, n): the
  ``M_*`` rows (the last step's velocity, updated; a new start's velocity); ``amax`` (n,):
  acceleration limits [rad/s²] (inf: none).
- ``joint_h`` (joints, 4, 4): the joints' world poses at ``q`` (:mod:`.forward`).
- ``geo_joint`` (g,) int64, ``geo`` (g, N_GEO), ``geo_sup`` (g, n), ``pairs`` (c, 3) int64:
  the collision bodies and pairs (:mod:`.collision`); ``pair_on`` (c,) int64: the pairs
  whose bound the last step held as an equality (1), active again first; receives this
  step's; ``dist`` (c,): receives each pair's distance [m]; ``info`` (N_INFO,): receives
  the ``I_*`` figures.
- ``qcol`` (n,) int64, ``balls`` (nb, 5) int64: the joint layout (:mod:`.manifold`).
- ``ball_lim`` (nb, 6): the ball joints' swing-twist limits (:mod:`.ball_limits`).
- ``rest_quat`` (nb, 4): their rest rotations.

On the configuration manifold (:mod:`.manifold`): the rest pull is ``k_ns (q_rest ⊖ q)``, the
next posture ``q ⊕ dq dt``; a ball joint's columns are solved in its limit basis
(:mod:`.ball_limits`), where its swing limit and its twist are one coordinate each, so its
box bounds them as a hinge's bounds its angle. For a model without ball joints (``qcol`` the
identity, ``nb = 0``) every one of these is the plain vector operation.
"""

from __future__ import annotations

import math

import numpy as np

from motion_graph import jit
from motion_graph.geometry import FloatArray
from motion_graph.ik import forward
from motion_graph.ik.ball_limits import (
    ball_coordinates,
    clamp_ball,
    from_basis,
    rotate_columns,
    to_basis,
)
from motion_graph.ik.collision import pair_rows
from motion_graph.ik.dls import dls_solve
from motion_graph.ik.layout import (
    N_PAR,
    N_VEC,
    P_DYN_REFRESH,
    P_KNS,
    P_LAM0_2,
    P_MARGIN,
    P_PAIR_ACCEL,
    P_PASSES,
    PAIR,
    T_LEVEL,
    T_ROW,
    V_INV_LIM,
    V_LOWER,
    V_LOWER_IN,
    V_REST,
    V_UPPER,
    V_UPPER_IN,
    V_WINV,
    BoolArray,
    IntArray,
)
from motion_graph.ik.limits import (
    clamp_box,
    hold_outside,
    integrate_clipped,
    joint_box,
    still_held,
    warm_holds,
)
from motion_graph.ik.manifold import integrate_ball, rest_pull, velocity_between
from motion_graph.ik.tasks import task_rows
from motion_graph.jit import njit

#: Bits of the status :func:`ik_step` returns: ``q`` not finite, the held joints changed,
#: the next posture is more than ``P_DYN_REFRESH`` from where the acceleration limits were
#: computed (``q_state[Q_DYN]``).
BAD_Q = 1
FROZEN_CHANGED = 2
DYN_STALE = 4
#: Entries of the step's ``info`` output: the smallest pair distance [m] (inf: no pair),
#: the pairs whose damper bound is an equality, the pairs within the influence distance,
#: and the solves made.
I_MIN_DIST, I_ACTIVE, I_NEAR, I_SOLVES = range(4)
N_INFO = 4
#: Rows of the step's ``motion`` state: the last step's velocity, and the velocity a new
#: start begins from.
M_LAST_DQ, M_START_DQ = range(2)
#: Rows of the step's ``q_state``: the posture the last step returned (NaN: none), and the
#: posture the acceleration limits are for.
Q_LAST, Q_DYN = range(2)


@njit
def amax_stale(q: FloatArray, q_dyn: FloatArray, refresh: float) -> bool:
    """Whether some coordinate of ``q`` moved more than ``refresh`` [rad] from ``q_dyn``."""
    for i in range(q.shape[0]):  # noqa: SIM110 (numba compiles loops, not any())
        if not abs(q[i] - q_dyn[i]) <= refresh:
            return True
    return False


@njit
def with_pairs(
    jm: FloatArray,
    dx: FloatArray,
    sq: FloatArray,
    tasks: IntArray,
    jc: FloatArray,
    bc: FloatArray,
    act: BoolArray,
    n_act: int,
) -> tuple[FloatArray, FloatArray, FloatArray, IntArray]:
    """The system with the active pair rows on top, as the most important level.

    Returns:
        The stacked Jacobian, rates, squared errors and task table (the tasks' levels one
        lower, their rows after the pairs').
    """
    m, n = jm.shape
    nt = tasks.shape[0]
    jm2 = np.empty((n_act + m, n))
    dx2 = np.empty(n_act + m)
    sq2 = np.zeros(n_act + nt)
    t2 = np.empty((n_act + nt, tasks.shape[1]), dtype=np.int64)
    r = 0
    for c in range(act.shape[0]):
        if act[c]:
            jm2[r] = jc[c]
            dx2[r] = bc[c]
            t2[r, 0], t2[r, 1], t2[r, 2], t2[r, T_ROW], t2[r, T_LEVEL] = PAIR, c, -1, r, 0
            r += 1
    jm2[n_act:] = jm
    dx2[n_act:] = dx
    sq2[n_act:] = sq
    for ti in range(nt):
        t2[n_act + ti] = tasks[ti]
        t2[n_act + ti, T_ROW] = tasks[ti, T_ROW] + n_act
        t2[n_act + ti, T_LEVEL] = tasks[ti, T_LEVEL] + 1
    return jm2, dx2, sq2, t2


@njit
def ball_speed(dq: FloatArray, inv_lim: FloatArray, balls: IntArray) -> None:
    """Scale each ball joint's angular velocity (its own frame) into its per-axis speeds.

    A ball joint's box (in its limit basis, which turns with the joint) holds its limits and
    acceleration; its speed limits are about the axes of its own frame, so they scale its
    whole angular velocity instead (keeping its direction, so a bound into a limit stays
    kept), as the step did for every joint before the boxes.
    """
    for b in range(balls.shape[0]):
        iv = balls[b, 1]
        worst = 1.0
        for c in range(iv, iv + 3):
            worst = max(worst, abs(dq[c]) * inv_lim[c])
        if worst > 1.0:
            for c in range(iv, iv + 3):
                dq[c] /= worst


@njit
def ball_accel(amax: FloatArray, balls: IntArray, basis: FloatArray) -> FloatArray:
    """The acceleration limits of the ball joints' columns in their limit bases [rad/s²].

    ``amax`` holds a ball joint's limits about the axes of its own frame (its PD clips the
    torque per axis, :mod:`motion_graph.bodies.ball_pd`); column ``c`` accelerates about
    ``B[:, c]``, which takes ``|B_ic|`` of the acceleration about axis ``i``, so its limit
    is ``min_i amax_i / |B_ic|`` (the other columns' limits are unchanged).
    """
    out = amax.copy()
    for b in range(balls.shape[0]):
        iv = balls[b, 1]
        for c in range(3):
            lim = math.inf
            for i in range(3):
                u = abs(basis[b, i, c])
                if u > 1e-12:
                    lim = min(lim, amax[iv + i] / u)
            out[iv + c] = lim
    return out


@njit
def pair_box(
    ia: int,
    ib: int,
    geo_sup: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    lo_pv: FloatArray,
    hi_pv: FloatArray,
    held: BoolArray,
    f: FloatArray,
    winv: FloatArray,
    winv0: FloatArray,
    z: FloatArray,
    z_free: FloatArray,
) -> None:
    """Give the joints that move bodies ``ia``, ``ib`` their boxes for an active pair.

    Collision avoidance outranks the acceleration share ``η`` (:attr:`IkSettings.
    effort_fraction`) of the pair's joints: they may use the whole free torque (their
    limits times ``P_PAIR_ACCEL``), never more. Without any acceleration limit there, the
    step asked the waist for 300 rad/s² (0.48 -> 2.0 rad/s in one 5 ms tick) when the right
    forearm came near the torso in the gaze-jump case, saturating its motor for 6 % of the
    ticks. A joint whose box changes is let go if it was held (the next solve holds it
    again if it must).
    """
    for j in range(lo.shape[0]):
        moved = geo_sup[ia, j] > 0.0 or geo_sup[ib, j] > 0.0
        if moved and (lo[j] != lo_pv[j] or hi[j] != hi_pv[j]):
            lo[j] = lo_pv[j]
            hi[j] = hi_pv[j]
            if held[j]:
                held[j] = False
                f[j] = 0.0
                winv[j] = winv0[j]
                z[j] = z_free[j]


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
    frozen: IntArray,
    out_q: FloatArray,
    out_dq: FloatArray,
    extra: FloatArray,
    dt: float,
    q_state: FloatArray,
    motion: FloatArray,
    amax: FloatArray,
    joint_h: FloatArray,
    geo_joint: IntArray,
    geo: FloatArray,
    geo_sup: FloatArray,
    pairs: IntArray,
    pair_on: IntArray,
    dist: FloatArray,
    info: FloatArray,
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
    nq = q.shape[0]
    m = mask.shape[0]
    nt = tasks.shape[0]
    nb = balls.shape[0]
    kns = par[P_KNS]
    z = np.empty(n)  # the null-space pull toward the rest posture [rad/s]
    basis = np.empty((nb, 3, 3))
    lower, upper = vec[V_LOWER], vec[V_UPPER]
    if nb:
        # Each column's limit coordinate and bounds; ball joints' columns in their bases.
        qc = np.empty(n)
        for j in range(n):
            if qcol[j] >= 0:
                qc[j] = q[qcol[j]]
        lower_in, upper_in = vec[V_LOWER_IN].copy(), vec[V_UPPER_IN].copy()
        ball_coordinates(q, balls, ball_lim, par[P_MARGIN], qc, lower_in, upper_in, basis)
        lower, upper = lower.copy(), upper.copy()
        margin = par[P_MARGIN]
        for b in range(nb):
            iv = balls[b, 1]
            for c in range(iv, iv + 3):
                lower[c] = lower_in[c] - margin
                upper[c] = upper_in[c] + margin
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
    sq_max = 0.0
    if m:
        res = np.empty(m)
        err = np.empty((nt, 2))
        sq_max = task_rows(
            kin_h, jac, tp, tv, rot_err, tw, tasks, mask, triads, par, jm, dx, res, sq, err
        )
        if nb:
            rotate_columns(jm, balls, basis)
    npairs = pairs.shape[0]
    jc = np.empty((npairs, n))
    bc = np.empty(npairs)
    cand = np.empty(npairs, dtype=np.int64)
    near = 0
    if npairs:
        near = pair_rows(joint_h, jac, geo_joint, geo, geo_sup, pairs, par, jc, bc, cand, dist)
        if nb and near:
            rotate_columns(jc[:near], balls, basis)
    # The acceleration limits start from the last step's velocity when this step continues
    # from where it ended (to round-off), else from the new start's velocity.
    cont = True
    for i in range(nq):
        if not abs(q[i] - q_state[Q_LAST, i]) <= 1e-9:
            cont = False
    dq_prev = motion[M_LAST_DQ] if cont else motion[M_START_DQ]
    if nb:
        dq_prev = dq_prev.copy()
        to_basis(dq_prev, balls, basis)
    inv_lim = vec[V_INV_LIM]
    box_inv = inv_lim
    if nb:  # a ball joint's speed limits are per axis of its own frame: see ball_speed
        box_inv = inv_lim.copy()
        for b in range(nb):
            box_inv[balls[b, 1] : balls[b, 1] + 3] = 0.0
    if nb:
        amax = ball_accel(amax, balls, basis)
    lo = np.empty(n)
    hi = np.empty(n)
    joint_box(qc, dq_prev, lower, upper, lower_in, upper_in, box_inv, amax, dt, True, lo, hi)
    lo_pv = lo
    hi_pv = hi
    if near:  # the boxes for the joints of an active pair: the whole free torque
        lo_pv = np.empty(n)
        hi_pv = np.empty(n)
        widen = par[P_PAIR_ACCEL] if par[P_PAIR_ACCEL] >= 1.0 else 1.0
        joint_box(qc, dq_prev, lower, upper, lower_in, upper_in, box_inv, amax * widen, dt,
                  True, lo_pv, hi_pv)  # fmt: skip
    winv0 = vec[V_WINV]
    z_free = z.copy()
    held = np.zeros(n, dtype=np.bool_)
    f = np.zeros(n)
    winv = winv0.copy()
    warm = warm_holds(frozen, lo, hi, held, f, winv, z)
    # The pairs active in the last step are active again from the start (warm pairs).
    act = np.zeros(near, dtype=np.bool_)
    n_act = 0
    for c in range(near):
        if pair_on[cand[c]] != 0:
            act[c] = True
            n_act += 1
            pair_box(pairs[cand[c], 0], pairs[cand[c], 1], geo_sup, lo, hi, lo_pv, hi_pv, held,
                     f, winv, winv0, z, z_free)  # fmt: skip
    warm_pairs = n_act > 0
    jm_s, dx_s, sq_s, tasks_s = jm, dx, sq, tasks
    if n_act:
        jm_s, dx_s, sq_s, tasks_s = with_pairs(jm, dx, sq, tasks, jc[:near], bc[:near], act,
                                               n_act)  # fmt: skip
    extra_s = np.zeros(n_act + nt)
    w = np.zeros(n_act + m)
    dq = np.empty(n)
    solves = 0
    bad = False
    for _ in range(int(par[P_PASSES]) + 3):
        dls_solve(jm_s, winv, f, z, dx_s, sq_s, sq_max, tasks_s, par, w, dq, extra_s)
        solves += 1
        total = 0.0
        for j in range(n):
            total += dq[j]
        if not math.isfinite(total):
            qq = 0.0
            for i in range(nq):
                qq += q[i] * q[i]
            if not math.isfinite(qq):
                return BAD_Q
            dq[:] = 0.0  # defensive: never hand out NaN (a zero step, whatever the box)
            bad = True
            break
        if warm:
            warm = False
            if not still_held(frozen, z_free, w, jm_s, winv0, lo, hi):
                # A warm-held joint would stay inside its box now: solve from scratch.
                held[:] = False
                f[:] = 0.0
                winv[:] = winv0
                z[:] = z_free
                continue
        changed = False
        if warm_pairs:
            # A warm pair whose row pulls the bodies together (w < 0: the others would move
            # them apart faster than the bound) is let go.
            warm_pairs = False
            r = 0
            for c in range(near):
                if act[c]:
                    if w[r] < 0.0:
                        act[c] = False
                        n_act -= 1
                        changed = True
                    r += 1
        if not changed:
            grew = hold_outside(dq, lo, hi, held, f, winv, z)
            for c in range(near):
                if act[c]:
                    continue
                rate = 0.0
                for j in range(n):
                    rate += jc[c, j] * dq[j]
                if rate < bc[c] - 1e-12:
                    act[c] = True
                    n_act += 1
                    changed = True
                    pair_box(pairs[cand[c], 0], pairs[cand[c], 1], geo_sup, lo, hi, lo_pv,
                             hi_pv, held, f, winv, winv0, z, z_free)  # fmt: skip
            if not (grew or changed):
                break
        if changed:
            jm_s, dx_s, sq_s, tasks_s = with_pairs(jm, dx, sq, tasks, jc[:near], bc[:near],
                                                   act, n_act)  # fmt: skip
            extra_s = np.zeros(n_act + nt)
            w = np.zeros(n_act + m)
    pair_on[:] = 0
    for c in range(near):
        if act[c]:
            pair_on[cand[c]] = 1
    for ti in range(nt):
        extra[ti] = extra_s[ti + n_act]
    if not bad:
        clamp_box(dq, lo, hi)
    inv_dt = 1.0 / dt
    if nb:
        from_basis(dq, balls, basis, out_dq)  # the ball joints' columns in their own frames
        for j in range(n):
            if qcol[j] >= 0:
                out_dq[j] = dq[j]
        speed2 = np.empty(nb)  # each ball joint's squared angular speed before its limits
        for b in range(nb):
            iv = balls[b, 1]
            speed2[b] = out_dq[iv] ** 2 + out_dq[iv + 1] ** 2 + out_dq[iv + 2] ** 2
        ball_speed(out_dq, inv_lim, balls)
        integrate_clipped(q, out_dq, dt, lower, upper, qcol, out_q)
        for b in range(nb):
            bl = balls[b]
            iq, iv = bl[0], bl[1]
            integrate_ball(q, iq, out_dq[iv] * dt, out_dq[iv + 1] * dt, out_dq[iv + 2] * dt,
                           out_q)  # fmt: skip
            # A swing or twist held at its position limit, with the step not slowed by the
            # speed limits, ends on that limit: put it there exactly (a curved limit that the
            # linear step drifts inside of would be left and pushed out again: a chatter).
            unslowed = out_dq[iv] ** 2 + out_dq[iv + 1] ** 2 + out_dq[iv + 2] ** 2 >= (
                speed2[b] * (1.0 - 1e-12))
            sw, tw_ = qc[iv + 1] + dq[iv + 1] * dt, qc[iv + 2] + dq[iv + 2] * dt
            hold_swing = unslowed and held[iv + 1] and sw >= upper[iv + 1] - 1e-9
            hold_twist = unslowed and held[iv + 2] and (
                tw_ >= upper[iv + 2] - 1e-9 or tw_ <= lower[iv + 2] + 1e-9)
            clamp_ball(out_q, iq, bl[2], bl[3], bl[4], ball_lim[b], hold_swing, hold_twist)
        velocity_between(q, out_q, qcol, balls, inv_dt, out_dq)
    else:
        integrate_clipped(q, dq, dt, lower, upper, qcol, out_q)
        for j in range(n):
            out_dq[j] = (out_q[j] - q[j]) * inv_dt
    q_state[Q_LAST] = out_q
    motion[M_LAST_DQ] = out_dq
    dmin = math.inf
    for c in range(npairs):
        if dist[c] < dmin:
            dmin = dist[c]
    info[I_MIN_DIST] = dmin
    info[I_ACTIVE] = n_act
    info[I_NEAR] = near
    info[I_SOLVES] = solves
    status = 0
    if amax_stale(out_q, q_state[Q_DYN], par[P_DYN_REFRESH]):
        status |= DYN_STALE
    for j in range(n):
        side = 0
        if held[j] and not bad:
            side = -1 if f[j] <= lo[j] else 1
        if frozen[j] != side:
            status |= FROZEN_CHANGED
        frozen[j] = side
    return status


ik_step = jit.ahead(ik_step)  # the same function, compiled ahead of time (motion_graph.aot)

_warm = False


def is_warm() -> bool:
    """Whether :func:`warm_up` has run in this process (the next solver starts at once)."""
    return _warm


def warm_up() -> None:
    """Compile (or load from the disk cache) :func:`ik_step` and the other kernels now, once.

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
    tasks = np.array([[0, 0, 0, 0, 0]], dtype=np.int64)
    vec = np.zeros((N_VEC, n))
    vec[V_LOWER], vec[V_UPPER], vec[V_WINV], vec[V_INV_LIM] = -1.0, 1.0, 1.0, 1.0
    par = np.zeros(N_PAR)
    par[P_LAM0_2], par[P_PASSES] = 1e-6, 1.0
    t3 = np.zeros((1, 3))
    mask, triads = np.ones((3, n)), np.zeros((1, 3, 3))
    geo = np.zeros((2, 22))
    geo[:, 0], geo[:, 5], geo[:, 10], geo[:, 15] = 1.0, 1.0, 1.0, 1.0
    ik_step(
        np.zeros(n), kin_h, jac, t3, t3, t3, t3, tasks, mask, triads, vec, par,
        np.zeros(n, dtype=np.int64), np.empty(n), np.empty(n), np.zeros(1), 0.01,
        np.full((2, n), np.nan), np.zeros((2, n)), np.full(n, np.inf),
        np.tile(np.eye(4), (2, 1, 1)), np.array([0, 1], dtype=np.int64), geo, np.ones((2, n)),
        np.array([[0, 1, 0]], dtype=np.int64), np.zeros(1, dtype=np.int64), np.zeros(1),
        np.zeros(N_INFO),
        np.arange(n, dtype=np.int64), np.zeros((0, 5), dtype=np.int64), np.zeros((0, 6)),
        np.zeros((0, 4)),
    )  # fmt: skip
    task_rows(
        kin_h, jac, t3, t3, t3, t3, tasks, mask, triads, par, np.zeros((3, n)), np.zeros(3),
        np.zeros(3), np.zeros(1), np.zeros((1, 2)),
    )  # fmt: skip
    # the collision model's pair pruning calls the pair rows on their own
    pair_rows(
        np.tile(np.eye(4), (2, 1, 1)), jac, np.array([0, 1], dtype=np.int64), geo,
        np.ones((2, n)), np.array([[0, 1, 0]], dtype=np.int64), par, np.empty((1, n)),
        np.empty(1), np.empty(1, dtype=np.int64), np.empty(1),
    )  # fmt: skip
    forward.warm_up()
    _warm = True

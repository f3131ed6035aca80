"""The IK's joint limits: one velocity box per joint, and the joints held at its bounds.

Each limit is a small compiled kernel that :func:`motion_graph.ik.kernel.ik_step` applies.
Every limit on a joint becomes a bound on its velocity in this step, ``lo_j <= dq_j <=
hi_j`` [rad/s] (:func:`joint_box`):

- position: ``q + dq dt`` stays inside ``[lower, upper]`` (a joint within
  :attr:`IkSettings.limit_margin_rad` of a limit counts as at it: no velocity into it);
- speed: ``|dq| <=`` the URDF velocity limit times :attr:`IkSettings.velocity_scale`, and
  :attr:`IkSettings.max_joint_step_rad` per step;
- acceleration (when the step has acceleration limits ``a``, :mod:`motion_graph.ik.dynamics`):
  ``|dq - dq_prev| <= a dt``, and the speed toward a position limit at most
  ``sqrt(2 a d)`` at a distance ``d`` from it, so the joint can still stop there. When the
  acceleration bound and the position and speed bounds exclude each other (a limit reached
  faster than the joint can brake), the position and speed bounds win.

The step first solves without bounds; a joint whose solution leaves its box is *held* at
the bound it crossed (its velocity fixed there, its column taken out of the solve: inverse
weight 0, null-space pull dropped), and the others solve again for what is left of the
tasks (:func:`hold_outside`): the saturation-in-the-null-space scheme, so a joint at its
limit does not drag the hand off its path while other joints can make up for it. A joint
at a position limit that the solution pushes further into is held at zero velocity (frozen).
The next step holds the same joints from the start (:func:`warm_holds`) and solves again
only when one of them would now stay inside its box (:func:`still_held`) or another
leaves its own. After :attr:`IkSettings.max_limit_passes` passes, what is still outside
is clamped
(:func:`clamp_box`); the next posture is clipped into the position limits for round-off
(:func:`integrate_clipped`).
"""

from __future__ import annotations

import math

from motion_graph.geometry import FloatArray
from motion_graph.ik.layout import BoolArray, IntArray
from motion_graph.jit import njit


@njit
def joint_box(
    qc: FloatArray,
    dq_prev: FloatArray,
    lower: FloatArray,
    upper: FloatArray,
    lower_in: FloatArray,
    upper_in: FloatArray,
    inv_lim: FloatArray,
    amax: FloatArray,
    dt: float,
    use_acc: bool,
    lo: FloatArray,
    hi: FloatArray,
) -> None:
    """Each column's velocity bounds for this step [rad/s] into ``lo`` and ``hi``.

    Args:
        qc: Each column's limit coordinate [rad]: a hinge's angle, a ball joint's swing
            angle or twist in its limit basis (:mod:`motion_graph.ik.ball_limits`).
        dq_prev: The last step's velocity [rad/s] (ball joints' in their limit bases).
        lower: The coordinates' lower limits (-inf: none).
        upper: Their upper limits (inf: none).
        lower_in: The lower limits plus the margin: at or below, no velocity down.
        upper_in: The upper limits minus the margin.
        inv_lim: Inverse speed limits for this step length [s/rad] (0: none).
        amax: Per column, the acceleration limit [rad/s²] (inf: none).
        dt: Step length [s].
        use_acc: Whether the acceleration limits apply this step.
        lo: Receives the lower bounds.
        hi: Receives the upper bounds.
    """
    inv_dt = 1.0 / dt
    for j in range(qc.shape[0]):
        vlim = 1.0 / inv_lim[j] if inv_lim[j] > 0.0 else math.inf
        dl = qc[j] - lower[j]
        du = upper[j] - qc[j]
        lo_j = max(-vlim, -dl * inv_dt) if qc[j] > lower_in[j] else 0.0  # at the limit: 0
        hi_j = min(vlim, du * inv_dt) if qc[j] < upper_in[j] else 0.0
        a = amax[j]
        if use_acc and a < math.inf:
            lo_j = max(lo_j, -math.sqrt(2.0 * a * max(dl, 0.0)))  # can still brake
            hi_j = min(hi_j, math.sqrt(2.0 * a * max(du, 0.0)))
            alo = dq_prev[j] - a * dt
            ahi = dq_prev[j] + a * dt
            lo_j, hi_j = min(max(alo, lo_j), hi_j), min(max(ahi, lo_j), hi_j)
        lo[j] = lo_j
        hi[j] = hi_j


@njit
def hold_outside(
    dq: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    held: BoolArray,
    f: FloatArray,
    winv: FloatArray,
    z: FloatArray,
) -> bool:
    """Hold the free joints whose ``dq`` left their box at the bound they crossed.

    A held joint gets ``f_j`` = that bound, inverse weight 0 and no null-space pull.

    Returns:
        Whether any joint was newly held.
    """
    grew = False
    for j in range(dq.shape[0]):
        if held[j]:
            continue
        v = dq[j]
        if v < lo[j] - 1e-12 * (1.0 + abs(lo[j])):
            f[j] = lo[j]
        elif v > hi[j] + 1e-12 * (1.0 + abs(hi[j])):
            f[j] = hi[j]
        else:
            continue
        held[j] = True
        winv[j] = 0.0
        z[j] = 0.0
        grew = True
    return grew


@njit
def warm_holds(
    side: IntArray,
    lo: FloatArray,
    hi: FloatArray,
    held: BoolArray,
    f: FloatArray,
    winv: FloatArray,
    z: FloatArray,
) -> bool:
    """Hold again the joints the last step held (``side`` -1: at ``lo``, 1: at ``hi``).

    Saves a solve per step while a joint stays at a limit; :func:`still_held` checks
    afterwards that each would still leave its box.

    Returns:
        Whether any joint is held.
    """
    warm = False
    for j in range(side.shape[0]):
        if side[j] != 0:
            f[j] = lo[j] if side[j] < 0 else hi[j]
            held[j] = True
            winv[j] = 0.0
            z[j] = 0.0
            warm = True
    return warm


@njit
def still_held(
    side: IntArray,
    z_free: FloatArray,
    w: FloatArray,
    jm: FloatArray,
    winv: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
) -> bool:
    """Whether every warm-held joint, given its column back, would still cross its bound.

    With the other joints' solution fixed, joint ``j`` would move at
    ``z_j + W⁻¹_j J_jᵀ w`` (the gradient of the least-squares objective at the held
    solution). When that lies inside its box, the joint must not stay held.

    Args:
        side: The warm holds (-1 at ``lo``, 1 at ``hi``, 0 none).
        z_free: The null-space pull before holding [rad/s].
        w: The solve's ``w`` (:func:`motion_graph.ik.dls.dls_solve`).
        jm: The solved Jacobian (rows of ``w``).
        winv: The inverse joint weights (unheld).
        lo: The lower bounds [rad/s].
        hi: The upper bounds [rad/s].
    """
    m = jm.shape[0]
    for j in range(side.shape[0]):
        if side[j] == 0:
            continue
        v = z_free[j]
        g = 0.0
        for i in range(m):
            g += w[i] * jm[i, j]
        v += winv[j] * g
        if (v >= lo[j]) if side[j] < 0 else (v <= hi[j]):
            return False
    return True


@njit
def clamp_box(dq: FloatArray, lo: FloatArray, hi: FloatArray) -> None:
    """Clamp ``dq`` [rad/s] into the box, in place."""
    for j in range(dq.shape[0]):
        dq[j] = min(max(dq[j], lo[j]), hi[j])


@njit
def integrate_clipped(
    q: FloatArray,
    dq: FloatArray,
    dt: float,
    lower: FloatArray,
    upper: FloatArray,
    qcol: IntArray,
    q_next: FloatArray,
) -> int:
    """The one-coordinate joints of ``q ⊕ dq dt`` [rad], clipped into ``[lower, upper]``.

    Writes ``q_next[qcol[j]]`` for every column ``j`` with ``qcol[j] >= 0`` (the ball joints'
    entries are :func:`motion_graph.ik.manifold.integrate_ball`'s).

    Returns:
        1 when clipping changed the posture, else 0.
    """
    clipped = 0
    for j in range(dq.shape[0]):
        iq = qcol[j]
        if iq < 0:
            continue
        raw = dq[j] * dt + q[iq]
        x = min(max(raw, lower[j]), upper[j])
        q_next[iq] = x
        if x != raw:
            clipped = 1
    return clipped

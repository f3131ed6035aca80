"""The damping of the IK's least squares, per task (a compiled kernel).

Every task gets ``λ0²`` (:attr:`IkSettings.damping`) and, on top, its extra damping:

- ``λmax² (1 - σ²/ε²)`` when it is near a singularity, ``σ² < ε²``, with ``σ²`` estimated
  from the smallest Cholesky pivot of its rows (``σ² ≈ L_kk² - λ0²``; a pivot is never
  smaller than the smallest eigenvalue, and goes to zero with it). Rows with ``σ`` far
  below ``λ0`` (``σ² < floor²``) are directions the task cannot move at all (e.g. the
  radial direction of a position driven by two intersecting axes); ``λ0`` alone keeps
  their gain ``σ / (σ² + λ0²) <= σ / λ0²`` negligible, so they do not count;
- ``μ |e|²`` for its squared error ``|e|²`` [m²] when the largest error is large
  (Levenberg-Marquardt): far and unreachable targets take gradient-like steps and settle
  at the closest reachable pose, while small tracking errors keep Gauss-Newton steps.
"""

from __future__ import annotations

from motion_graph.geometry import FloatArray
from motion_graph.ik.layout import P_EPS2, P_FLOOR2, P_LAM0_2, P_LM, P_LMAX2, IntArray
from motion_graph.jit import njit


@njit
def task_damping(
    pivots: FloatArray,
    large: bool,
    sq: FloatArray,
    tasks: IntArray,
    t0: int,
    t1: int,
    m: int,
    first: bool,
    par: FloatArray,
    extra: FloatArray,
) -> bool:
    """The extra damping ``λ²`` [m²] of tasks ``t0 .. t1 - 1`` (one level) into ``extra``.

    Args:
        pivots: The Cholesky pivots ``L_kk`` of ``J W⁻¹ Jᵀ + λ0² I`` (m,), rows in
            priority order.
        large: Whether the largest task error is large enough for error damping.
        sq: Each task's squared error [m²].
        tasks: The task table (first rows in column ``T_ROW``).
        t0: First task of the level.
        t1: One past its last task.
        m: Number of rows of the whole table.
        first: Whether this is the most important level (exactly uncontrollable rows do
            not count there, see the module documentation).
        par: Scalar parameters.
        extra: Receives each task's extra ``λ²`` [m²].

    Returns:
        Whether any task of the level has extra damping.
    """
    lam0_2, eps2, lm = par[P_LAM0_2], par[P_EPS2], par[P_LM]
    nt = tasks.shape[0]
    a = tasks[t0, 3]
    b = tasks[t1, 3] if t1 < nt else m
    # σ² = L_kk² - λ0² grows with the pivot: where the smallest pivot gives σ² >= ε², no
    # row is near-singular (the row loop below would find nothing).
    mn = pivots[a]
    for i in range(a + 1, b):
        if pivots[i] < mn:
            mn = pivots[i]
    if not mn * mn - lam0_2 < eps2:
        for ti in range(t0, t1):
            extra[ti] = lm * sq[ti] if large else 0.0
    else:
        lmax2 = par[P_LMAX2]
        floor2 = par[P_FLOOR2] if first else -1.0
        for ti in range(t0, t1):
            start = tasks[ti, 3]
            stop = tasks[ti + 1, 3] if ti + 1 < nt else m
            mn = pivots[start]
            for i in range(start + 1, stop):
                if pivots[i] < mn:
                    mn = pivots[i]
            sigma2 = eps2
            if mn * mn - lam0_2 < eps2:
                for i in range(start, stop):
                    s2 = pivots[i] * pivots[i] - lam0_2
                    if floor2 <= s2 < sigma2:
                        sigma2 = max(s2, 0.0)
            e = lmax2 * (1.0 - sigma2 / eps2)
            if large:
                e += lm * sq[ti]
            extra[ti] = e
    for ti in range(t0, t1):  # noqa: SIM110 (numba compiles loops, not generators in any())
        if extra[ti] > 0.0:
            return True
    return False

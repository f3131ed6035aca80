"""Jacobian IK: weighted damped least squares with joint limits and a null-space rest pull.

One :meth:`IkSolver.step` per control tick. For the stacked task Jacobian ``J`` (m x n,
m <= ~9), joint weights ``W``, task velocity ``dx = v_ff + K (x_des - x)`` and the
null-space pull ``z = k_ns (q_rest - q)`` [rad/s]::

    dq = z + W⁻¹ Jᵀ [ (J W⁻¹ Jᵀ + Λ)⁻¹ dx - (J W⁻¹ Jᵀ + λ0² I)⁻¹ J z ]
       = J⁺_Λ dx + (I - J⁺_0 J) z

with the weighted damped pseudo-inverses ``J⁺_Λ = W⁻¹ Jᵀ (J W⁻¹ Jᵀ + Λ)⁻¹``. Only small
m x m systems are factorised (Cholesky, eigenpy). ``Λ`` is diagonal and set per task:

- ``λ0²`` always (:attr:`IkSettings.damping`);
- ``+ λmax² (1 - σ²/ε²)`` when the task is near a singularity, ``σ² < ε²``, where ``σ²`` is
  estimated from the smallest Cholesky pivot of the task's rows (a pivot is never smaller
  than the smallest eigenvalue, and goes to zero with it). Rows with ``σ < 1e-3 λ0`` are
  directions the task cannot move at all; ``λ0`` already makes their gain negligible;
- ``+ μ |e|²`` for a task error ``e`` [m] (Levenberg-Marquardt, as in Sugihara's
  solvability-unconcerned IK): far and unreachable targets take gradient-like steps and
  settle at the closest reachable pose; small tracking errors keep Gauss-Newton steps.

The null-space pull is projected with ``λ0`` only, so damping one task does not let the
rest pull leak into it. Damping is per task: a task near its singularity (e.g. the
character's ``head`` position, driven by the two waist joints only, near upright) does not
slow the others.

Joint limits: a joint at a limit whose solution pushes further into it is frozen for the
step (its column removed, i.e. its inverse weight set to 0, and its null-space pull
dropped) and the system is solved again. The next step starts from that frozen set (the
joints still at a limit) and solves once, unless a free joint is then clipped at a limit
(it freezes more) or a frozen joint's gradient points away from its limit (it solves from
scratch); the step is then scaled down uniformly to respect
the URDF velocity limits and :attr:`IkSettings.max_joint_step_rad`, and clipped into the
limits. So the output is always inside the limits, and never NaN (a non-finite solve gives
a zero step). Non-finite postures raise :class:`~motion_graph.ik.targets.IkTargetError`;
non-finite targets are rejected when set (see :class:`~motion_graph.ik.targets.IkTargets`).

Task kinds (rows of ``J``):

- ``position``: ``J = Jv`` of the frame origin (LOCAL_WORLD_ALIGNED), error ``p_des - p``.
- ``pose``: position rows plus, with a rotation target, ``Jω`` rows and the error
  ``log3(R_des Rᵀ)`` [rad] (world frame), scaled by ``orientation_scale_m``.
- ``aim``: residual ``r = Pᵀ d`` (2,), where ``d = Rᵀ (t - p) / |t - p|`` is the unit
  direction to the target in frame coordinates and ``P`` (3 x 2) spans the plane
  orthogonal to the aim axis ``a``; ``r = 0`` when ``a`` points at the target. Its exact
  Jacobian is ``Pᵀ (I - d dᵀ) Rᵀ ([t - p]× Jω - Jv) / |t - p|``. The desired rate drives the
  angle ``φ`` between ``a`` and ``d`` to zero, ``dφ/dt = -K φ``, also from behind
  (``φ > π/2``). Rows are scaled by ``orientation_scale_m``.

Feed-forward: ``v`` of a position target adds ``v``; for an aim target it adds the rate at
which the target's motion turns the direction ``d``.

With no active task the posture relaxes toward the rest posture at the null-space gain.

Implementation (for speed; the maths above is unchanged): every task row is a combination
of the world-frame joint Jacobians that ``computeJointJacobians`` leaves in the work data,
with coefficients computed in Python floats (:mod:`motion_graph.ik.rows`), so all rows come
from one matrix product; the row layout and work buffers per activation state are in
:mod:`motion_graph.ik.layout`. The kinematics of the last posture are kept: a step right
after :meth:`IkSolver.part_pose_arrays` (or :meth:`IkSolver.errors`, as in
:meth:`IkSolver.solve`) at the same posture computes no kinematics.

With numba installed (and :attr:`IkSettings.compiled`, the default), :meth:`IkSolver.step`
runs everything after the kinematics as one compiled call,
:func:`motion_graph.ik.kernel.ik_step`; the numpy code in this module is then the reference
it is tested against (``test/test_ik_kernel.py``) and the fallback without numba.
:meth:`IkSolver.task_jacobian` and :meth:`IkSolver.errors` always use the numpy code.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from motion_graph import jit
from motion_graph.errors import ConfigError
from motion_graph.ik import kernel
from motion_graph.ik.layout import AIM, POS, Layout
from motion_graph.ik.rows import aim_rows, aim_triad, orientation_rows, position_rows
from motion_graph.ik.settings import IkResult, IkSettings
from motion_graph.ik.targets import IkTargetError, IkTargets
from motion_graph.robot.model import RobotModel
from motion_graph.robot.part_map import PartMap

__all__ = ["IkResult", "IkSettings", "IkSolver"]

FloatArray = NDArray[np.float64]


def _clip_fallback(x: FloatArray, lo: FloatArray, hi: FloatArray) -> FloatArray:
    out: FloatArray = np.minimum(np.maximum(x, lo), hi)
    return out


def _count_nonzero_fallback(x: NDArray[np.bool_]) -> int:
    return int(np.count_nonzero(x))


# The clip ufunc itself (one call); np.clip's Python wrapper costs ~4 µs per call.
_clip = getattr(getattr(getattr(np, "_core", None), "umath", None), "clip", _clip_fallback)
# The C count_nonzero (0.15 µs; np.count_nonzero's Python wrapper costs ~2 µs here).
_count_nonzero = getattr(
    getattr(getattr(np, "_core", None), "_multiarray_umath", None),
    "count_nonzero",
    _count_nonzero_fallback,
)


def _rot_t(h: list[float], o: int) -> FloatArray:
    """``Rᵀ`` of the pose at offset ``o`` of a :meth:`IkSolver._task_poses` list."""
    return np.array(
        [[h[o], h[o + 4], h[o + 8]], [h[o + 1], h[o + 5], h[o + 9]],
         [h[o + 2], h[o + 6], h[o + 10]]]
    )  # fmt: skip


def _support_mask(model: pin.Model, frame_id: int) -> FloatArray:
    """1.0 for the joints (velocity columns) that move frame ``frame_id``, else 0.0."""
    mask = np.zeros(model.nv)
    for jid in model.supports[model.frames[frame_id].parentJoint]:
        if jid > 0:
            joint = model.joints[jid]
            mask[joint.idx_v : joint.idx_v + joint.nv] = 1.0
    return mask


class IkSolver:
    """Weighted damped-least-squares IK for the IK parts of a part map.

    Args:
        robot: The robot model (the solver keeps its own Pinocchio work data).
        part_map: The part map (rest posture, joint weights, tasks).
        settings: Gains and limits.

    Attributes:
        targets: The solver's own target container, used when ``step`` gets no targets.
    """

    def __init__(
        self, robot: RobotModel, part_map: PartMap, settings: IkSettings | None = None
    ) -> None:
        if part_map.joint_names != robot.joint_names:
            raise ConfigError(
                part_map.file, 0, f"part map was loaded for another robot than {robot.name!r}"
            )
        self.robot = robot
        self.part_map = part_map
        self.settings = settings if settings is not None else IkSettings()
        s = self.settings
        self._model = robot.model
        self._data = robot.model.createData()
        n = robot.nq
        self._n = n
        self._lower = np.array(robot.lower)
        self._upper = np.array(robot.upper)
        self._lower_in = self._lower + s.limit_margin_rad
        self._upper_in = self._upper - s.limit_margin_rad
        self._inv_vmax = 1.0 / (np.array(robot.velocity_limit) * s.velocity_scale)
        self._inv_lim = self._inv_vmax.copy()
        self._inv_lim_dt = -1.0
        self._q_shape = (n,)
        # 0-d arrays: multiplying by them is cheaper than by Python floats.
        self._kp = np.array(s.position_gain)
        self._kns = np.array(s.nullspace_gain)
        self._dt0 = np.array(0.0)
        self._rest = np.array(part_map.rest_q)
        self._winv = 1.0 / np.array(part_map.weights)
        self._neg_w = -np.array(part_map.weights)
        self._lam0_2 = s.damping * s.damping
        self._eps2 = s.singular_threshold * s.singular_threshold
        self._lmax2 = s.max_damping * s.max_damping
        self._lm = s.error_damping
        # Below this squared task error [m²] the error damping is negligible (< λ0²).
        self._sq_ok = self._lam0_2 / s.error_damping if s.error_damping > 0.0 else math.inf
        self.targets = IkTargets(part_map)
        self._kp_f = s.position_gain
        self._ko_f = s.orientation_gain
        self._scale = s.orientation_scale_m
        self._min_aim = s.min_aim_distance_m

        model = self._model
        task_specs = [part_map.parts[name] for name in self.targets.part_names]
        self._frame_ids = tuple(spec.frame_id for spec in task_specs)
        #: Per slot, the aim triad (p1, p2, a) in frame coordinates.
        self._aim_t = tuple(aim_triad(spec.axis) for spec in task_specs)
        self._part_ids = tuple(spec.frame_id for spec in part_map.parts.values())
        self._part_names = tuple(part_map.parts)
        #: Per slot, its part's row in the part-pose buffers.
        self._slot_part = tuple(self._part_names.index(spec.name) for spec in task_specs)
        #: Per slot, the joints that move its frame (1.0) as a row mask (nq,).
        self._support = tuple(_support_mask(model, fid) for fid in self._frame_ids)
        self._lay = self._new_layout(self.targets)
        self._z = np.zeros(n)
        self._work = np.zeros(n)
        # Homogeneous part poses (k, 4, 4) handed out by part_pose_arrays (positions and
        # rotations are views), and the solver's own copy that steps read.
        self._part_h = np.zeros((len(self._part_ids), 4, 4))
        self._part_p = self._part_h[:, :3, 3]
        self._part_r = self._part_h[:, :3, :3]
        self._kin_h = np.zeros((len(self._part_ids), 4, 4))
        self._kin_flat = self._kin_h.reshape(-1)
        self._kin_rows = self._kin_h.reshape(-1, 4)
        self._joint_names = tuple(robot.joint_names)
        self._frozen_names: tuple[str, ...] = ()
        self.last_frozen: tuple[str, ...] = ()
        """Joints frozen at a limit in the last step."""
        self._pivot_ok = math.sqrt(self._eps2 + self._lam0_2)
        # Weighted singular values below 1e-3 λ0 [m] count as exactly uncontrollable.
        self._sigma_floor2 = (1e-3 * s.damping) ** 2
        #: Extra damping λ² [m²] per task of the last step (the compiled step's own array).
        self._last_extra: list[float] | FloatArray = self._lay.no_extra
        # Kinematics cache: ``self._data`` holds the joint Jacobians (and placements) of
        # the posture whose bytes are ``_kin_key`` (while ``_kin_valid``); ``_kin_h`` holds
        # every part's pose there when ``_place_all``. So a step right after
        # part_pose_arrays(q) at the same posture computes no kinematics.
        self._kin_key = b""
        self._kin_valid = False
        self._place_all = False
        #: ``_task_poses`` of layout ``_h_lay`` at the cached posture.
        self._h: list[float] = []
        self._h_lay: Layout | None = None
        # World joint Jacobians (6, nq): a view of ``data.J`` (Pinocchio keeps its storage);
        # None if this Pinocchio hands out copies (then it is fetched per step).
        dj = self._data.J
        self._dJ: FloatArray | None = None if dj.flags.owndata else dj
        self._clip_ne = np.zeros(n, dtype=bool)
        self._lower_in_l = self._lower_in.tolist()
        self._upper_in_l = self._upper_in.tolist()
        self._winv_l = self._winv.tolist()
        #: Joints frozen in the last step (indices): the next step starts from them.
        self._frozen: tuple[int, ...] = ()
        #: ``y`` of the last :meth:`_solve`: ``dq = z + W⁻¹Jᵀ y``.
        self._y = np.zeros(0)
        self._init_kernel()

    def _init_kernel(self) -> None:
        """Set up the compiled step's inputs (:mod:`.kernel`) when it is used."""
        self._use_kernel = self.settings.compiled and jit.ENABLED
        # The per-joint vectors live in one (8, n) array the kernel reads; the solver's own
        # names for them are views of its rows, so they stay the same values.
        vec = np.stack(
            [
                self._rest,
                self._winv,
                self._neg_w,
                self._lower,
                self._upper,
                self._lower_in,
                self._upper_in,
                self._inv_lim,
            ]
        )
        self._vec = vec
        self._rest, self._winv, self._neg_w = vec[kernel.V_REST], vec[kernel.V_WINV], vec[
            kernel.V_NEG_W
        ]
        self._lower, self._upper = vec[kernel.V_LOWER], vec[kernel.V_UPPER]
        self._lower_in, self._upper_in = vec[kernel.V_LOWER_IN], vec[kernel.V_UPPER_IN]
        self._inv_lim = vec[kernel.V_INV_LIM]
        s = self.settings
        par = np.zeros(kernel.N_PAR)
        par[kernel.P_KP], par[kernel.P_KO] = s.position_gain, s.orientation_gain
        par[kernel.P_SCALE], par[kernel.P_MIN_AIM] = s.orientation_scale_m, s.min_aim_distance_m
        par[kernel.P_KNS], par[kernel.P_LAM0_2] = s.nullspace_gain, self._lam0_2
        par[kernel.P_EPS2], par[kernel.P_LMAX2] = self._eps2, self._lmax2
        par[kernel.P_LM], par[kernel.P_SQ_OK] = self._lm, self._sq_ok
        par[kernel.P_PIVOT_OK], par[kernel.P_FLOOR2] = self._pivot_ok, self._sigma_floor2
        par[kernel.P_PASSES] = s.max_limit_passes
        self._par = par
        self._triads = np.array(self._aim_t, dtype=np.float64).reshape(-1, 3, 3)
        self._frozen_mask = np.zeros(self._n, dtype=np.bool_)
        #: Layout whose task frames are placed in ``_kin_h`` at the cached posture.
        self._placed: Layout | None = None
        if self._use_kernel:
            kernel.warm_up()

    @property
    def last_damping(self) -> dict[str, float]:
        """Damping ``λ`` [m] of each active task part in the last step."""
        extra = list(self._last_extra)
        names = self.targets.part_names
        return {
            names[slot]: math.sqrt(self._lam0_2 + extra[i])
            for i, slot in enumerate(self._lay.slots)
        }

    # --------------------------------------------------------------------------- targets
    def set_target(
        self,
        part: str | int,
        p: ArrayLike,
        v: ArrayLike | None = None,
        R: ArrayLike | None = None,
        w: ArrayLike | None = None,
    ) -> None:
        """Set a target in :attr:`targets`; see :meth:`IkTargets.set`."""
        self.targets.set(part, p, v, R, w)

    def deactivate(self, part: str | int) -> None:
        """Deactivate a part in :attr:`targets`; see :meth:`IkTargets.deactivate`."""
        self.targets.deactivate(part)

    # ------------------------------------------------------------------------------ step
    def _new_layout(self, targets: IkTargets) -> Layout:
        return Layout(
            targets, self._frame_ids, self._slot_part, self._support, self._winv, self._lam0_2
        )

    def _prepare(self, targets: IkTargets) -> Layout:
        lay = self._lay
        if lay.targets is not targets or lay.version != targets.version:
            lay = self._lay = self._new_layout(targets)
        return lay

    def _check_q(self, q: ArrayLike) -> FloatArray:
        qa = np.asarray(q, dtype=np.float64)
        if qa.shape != (self._n,):
            raise IkTargetError(f"q must have shape ({self._n},), got {qa.shape}")
        if not math.isfinite(qa.dot(qa)):
            raise IkTargetError("q contains non-finite values")
        return qa

    def _kinematics(self, q: FloatArray) -> None:
        """Make the work data hold the joint Jacobians (and joint placements) at ``q``.

        Nothing is computed when it already holds them (e.g. after part_pose_arrays(q)).
        """
        key = q.tobytes()
        if not self._kin_valid or key != self._kin_key:
            pin.computeJointJacobians(self._model, self._data, q)  # includes the FK
            self._kin_key = key
            self._kin_valid = True
            self._place_all = False
            self._h_lay = None
            self._placed = None

    def _placements(self) -> None:
        """Fill ``_kin_h`` with every part's pose from the work data."""
        model, data, upd = self._model, self._data, pin.updateFramePlacement
        poses = [upd(model, data, fid).homogeneous for fid in self._part_ids]
        if poses:  # one call instead of a row copy per part
            np.concatenate(poses, 0, self._kin_rows)
        self._place_all = self._kin_valid

    def _task_poses(self, q: FloatArray, lay: Layout) -> list[float]:
        """The first three rows of each task frame's pose at ``q`` (12 floats per task).

        The list is shared until the kinematics change: do not modify it.
        """
        if lay is self._h_lay and self._kin_valid and q.tobytes() == self._kin_key:
            return self._h
        self._kinematics(q)
        h: list[float]
        if self._place_all:
            h = self._kin_flat.take(lay.read_idx).tolist()
        else:
            model, data, upd = self._model, self._data, pin.updateFramePlacement
            h = []
            for fid in lay.task_frames:
                r = upd(model, data, fid).homogeneous.tolist()
                h += r[0]
                h += r[1]
                h += r[2]
        self._h, self._h_lay = h, lay
        return h

    def _build(self, lay: Layout, q: FloatArray, targets: IkTargets, want_residual: bool) -> float:
        """Fill J and dx (and the residual) of the active tasks at posture ``q``.

        Every row is a combination of the world joint Jacobians (see :mod:`.rows`): the
        coefficients are computed in Python floats, then ``J = (C J_O) ∘ mask`` in two
        numpy calls.

        Returns:
            An upper bound of the largest squared task error [m²] (aim and orientation
            errors scaled to metres; the position tasks' errors summed); per-task values
            are in ``lay.sq`` when it exceeds ``self._sq_ok``.
        """
        h = self._task_poses(q, lay)
        tp, tv = targets.p.tolist(), targets.v.tolist()
        coef: list[float] = []
        dx: list[float] = []
        res: list[float] | None = [] if want_residual else None
        sq: list[float] = []
        kp = self._kp_f
        for code, slot, o in lay.tasks:
            if code is POS:
                sq.append(position_rows(h, o, tp[slot], tv[slot], kp, coef, dx, res))
            elif code is AIM:
                triad = self._aim_t[slot]
                gain, scale, near = self._ko_f, self._scale, self._min_aim
                sq.append(
                    aim_rows(h, o, tp[slot], tv[slot], triad, gain, scale, near, coef, dx, res)
                )
            else:
                sq.append(self._pose_rows(h, o, slot, targets, coef, dx, res))
        lay.C_flat[:] = coef
        dj = self._data.J if self._dJ is None else self._dJ
        np.multiply(np.dot(lay.C, dj, lay.CJ), lay.mask, lay.J)  # J: rows of K
        lay.dx[:] = dx
        if res is not None:
            lay.res[:] = res
        # As a bound, all position tasks count together (their errors summed).
        k = lay.k_pos
        if not sq:  # no active task (task_jacobian, errors)
            return 0.0
        sq_max = max([sum(sq[:k]), *sq[k:]]) if k else max(sq)
        if sq_max > self._sq_ok:
            lay.sq = sq
        return sq_max

    def _pose_rows(
        self,
        h: list[float],
        o: int,
        slot: int,
        targets: IkTargets,
        coef: list[float],
        dx: list[float],
        res: list[float] | None,
    ) -> float:
        """Append the 6 rows of a pose task with a rotation target; return its squared error."""
        sq = position_rows(h, o, targets.p[slot].tolist(), targets.v[slot].tolist(),
                           self._kp_f, coef, dx, res)  # fmt: skip
        err = pin.log3(targets.R[slot].dot(_rot_t(h, o))).tolist()
        return sq + orientation_rows(
            err, targets.w[slot].tolist(), self._ko_f, self._scale, coef, dx, res
        )

    def _solve(self, lay: Layout, winv: FloatArray, z: FloatArray, sq_max: float) -> FloatArray:
        """Return dq = z + W⁻¹Jᵀ[(JW⁻¹Jᵀ + Λ)⁻¹ dx - (JW⁻¹Jᵀ + λ0²I)⁻¹ J z] [rad/s].

        ``Λ`` is the per-task adapted damping; the null-space pull is projected with the
        base damping only, so a damped (singular) task does not let it leak into the others.
        ``winv`` is the tiled inverse joint weight (``lay.W2`` or a frozen variant);
        ``lay.zw`` must hold ``-z∘W`` of the unfrozen ``z`` (frozen joints drop out through
        their zero weights); ``sq_max`` bounds the largest squared task error [m²] (from
        :meth:`_build`).
        """
        jw = np.multiply(lay.J, winv, lay.Jw)
        lay.K.dot(lay.JwT, lay.M)  # [J W⁻¹ Jᵀ; -(J z)ᵀ] (see Layout)
        a_mat = np.add(lay.JWJ, lay.lam0_eye, lay.A)
        llt0 = lay.llt0
        llt0.compute(a_mat)
        pivots = llt0.matrixLLT().diagonal().tolist()  # L_kk; L_kk² >= smallest eigenvalue
        large_error = sq_max > self._sq_ok
        if (min(pivots) > self._pivot_ok and not large_error) or not self._task_damping(
            lay, pivots, large_error
        ):
            self._last_extra = lay.no_extra
            y = llt0.solve(np.add(lay.dx, lay.mjz, lay.rhs))
        else:
            llt = lay.llt
            llt.compute(a_mat)
            y = llt.solve(lay.dx)
            y += llt0.solve(lay.mjz)  # minus (JW⁻¹Jᵀ + λ0²I)⁻¹ J z
        self._y = y
        dq: FloatArray = y.dot(jw)
        np.add(dq, z, dq)
        return dq

    def _task_damping(self, lay: Layout, pivots: list[float], large_error: bool) -> bool:
        """Add each task's extra damping ``λ²`` (singularity + error terms) [m²] to A.

        A row's ``σ² ≈ L_kk² - λ0²``. Rows with ``σ`` far below ``λ0`` are directions the
        task cannot move at all (e.g. the radial direction of a position driven by two
        intersecting axes); ``λ0`` alone keeps their gain ``σ / (σ² + λ0²) <= σ / λ0²``
        negligible, so they do not count as near-singular.

        Returns:
            False when no task needs extra damping (A is left unchanged).
        """
        lm, lam0_2, eps2 = self._lm, self._lam0_2, self._eps2
        # σ² = L_kk² - λ0² grows with the pivot: where the smallest pivot gives σ² >= ε²,
        # no row is near-singular (the row loop below would find nothing).
        mn = min(pivots)
        if not mn * mn - lam0_2 < eps2:
            extra = [lm * e for e in lay.sq] if large_error else list(lay.no_extra)
        else:
            lmax2, floor2 = self._lmax2, self._sigma_floor2
            sq = lay.sq if large_error else None
            extra = []
            for ti, (start, stop) in enumerate(lay.ranges):
                seg = pivots[start:stop]
                mn = min(seg)
                sigma2 = eps2
                if mn * mn - lam0_2 < eps2:
                    for piv in seg:
                        s2 = piv * piv - lam0_2
                        if floor2 <= s2 < sigma2:
                            sigma2 = s2
                e = lmax2 * (1.0 - sigma2 / eps2)
                if sq is not None:
                    e += lm * sq[ti]
                extra.append(e)
        for e in extra:
            if e > 0.0:
                break
        else:
            return False
        np.add(lay.A_diag, [extra[i] for i in lay.row_task], lay.A_diag)
        self._last_extra = extra
        return True

    def _finish(self, qa: FloatArray, dq: FloatArray, dt_s: float) -> tuple[FloatArray, bool]:
        """Scale ``dq`` (in place) to the speed limits; return the clipped next posture.

        Returns:
            ``q_next`` and whether clipping changed it.

        Raises:
            IkTargetError: ``qa`` is not finite (the only way ``dq`` can be non-finite
                given finite targets, which :class:`IkTargets` guarantees).
        """
        if dt_s != self._inv_lim_dt:
            self._set_step_length(dt_s)
        # Signed speed ratios |dq_i| / dq_max,i; the largest magnitude scales the step.
        speeds = np.multiply(dq, self._inv_lim, self._work).tolist()
        if not math.isfinite(sum(speeds)):
            if not math.isfinite(float(qa.dot(qa))):
                raise IkTargetError("q contains non-finite values")
            dq[:] = 0.0  # defensive: never hand out NaN
        else:
            ratio = max(max(speeds), -min(speeds))
            if ratio > 1.0:
                dq *= 1.0 / ratio
        q_raw = np.multiply(dq, self._dt0, self._work)
        np.add(q_raw, qa, q_raw)
        q_next = _clip(q_raw, self._lower, self._upper)
        return q_next, bool(_count_nonzero(np.not_equal(q_next, q_raw, self._clip_ne)))

    def step(
        self, q: ArrayLike, targets: IkTargets | None = None, dt_s: float = 0.01
    ) -> tuple[FloatArray, FloatArray]:
        """Advance the posture by one IK step.

        Args:
            q: Current posture [rad], shape (nq,).
            targets: Targets to track; the solver's own :attr:`targets` when None.
            dt_s: Step length [s] (the control period).

        Returns:
            ``(q_next, dq)``: next posture [rad], inside the limits, and the joint velocity
            [rad/s] with ``q + dq dt_s == q_next`` (to rounding).

        Raises:
            IkTargetError: ``q`` has the wrong shape or non-finite values, or ``dt_s <= 0``.
        """
        if not (dt_s > 0.0 and math.isfinite(dt_s)):
            raise IkTargetError(f"dt_s must be > 0, got {dt_s}")
        qa = np.asarray(q, dtype=np.float64)
        if qa.shape != self._q_shape:
            raise IkTargetError(f"q must have shape ({self._n},), got {qa.shape}")
        t = self.targets if targets is None else targets
        lay = self._prepare(t)
        if self._use_kernel:
            return self._step_compiled(qa, t, lay, dt_s)
        z = np.subtract(self._rest, qa, self._z)
        np.multiply(z, self._kns, z)
        sq_max = 0.0
        if lay.m:
            sq_max = self._build(lay, qa, t, False)
            np.multiply(z, self._neg_w, lay.zw)
        else:
            self._last_extra = lay.no_extra
            self._kinematics(qa)  # for part_poses()
        # Warm start: the joints frozen last step that are still at their limit are frozen
        # from the start; usually that is the final set, so the step solves once.
        frozen = self._warm_frozen(qa) if self._frozen else ()
        if frozen:
            z_free = [z.item(j) for j in frozen]  # their pull, for the release check
            for j in frozen:
                z[j] = 0.0
            dq = self._solve(lay, self._frozen_winv(lay, frozen), z, sq_max) if lay.m else z.copy()
            q_next, clipped = self._finish(qa, dq, dt_s)
            if not self._still_pushing(lay, frozen, z_free, qa):
                # A frozen joint would leave its limit: solve from scratch.
                for j, zj in zip(frozen, z_free, strict=True):
                    z[j] = zj
                frozen = ()
            elif not clipped:
                self._set_frozen(frozen)
                return q_next, dq
        if not frozen:
            dq = self._solve(lay, lay.W2, z, sq_max) if lay.m else z.copy()
            q_next, clipped = self._finish(qa, dq, dt_s)
            if not clipped:
                self._set_frozen(())
                return q_next, dq
        # Joints at a limit that the solution pushes further into: freeze them, re-solve.
        outside = np.maximum(qa, self._lower_in)
        np.minimum(outside, self._upper_in, out=outside)
        np.subtract(qa, outside, out=outside)  # < 0 at the lower limit, > 0 at the upper
        if _count_nonzero(outside):
            start = frozen
            for _ in range(self.settings.max_limit_passes):
                push = np.greater(np.multiply(outside, dq), 0.0).nonzero()[0].tolist()
                if not push:
                    break
                for j in push:
                    z[j] = 0.0
                frozen = tuple(sorted({*frozen, *push}))
                dq = (
                    self._solve(lay, self._frozen_winv(lay, frozen), z, sq_max)
                    if lay.m
                    else z.copy()
                )
            else:
                dq[(outside * dq) > 0.0] = 0.0
            if frozen != start:
                q_next, _ = self._finish(qa, dq, dt_s)
        self._set_frozen(frozen)
        dq_out = np.subtract(q_next, qa, out=dq)
        dq_out *= 1.0 / dt_s
        return q_next, dq_out

    def _step_compiled(
        self, qa: FloatArray, t: IkTargets, lay: Layout, dt_s: float
    ) -> tuple[FloatArray, FloatArray]:
        """:meth:`step` as one call of :func:`.kernel.ik_step` (same results)."""
        if not qa.flags.c_contiguous:  # one compiled variant: contiguous postures only
            qa = np.ascontiguousarray(qa)
        self._kinematics(qa)
        kin_h = self._kin_h
        if not self._place_all and self._placed is not lay:
            model, data, upd = self._model, self._data, pin.updateFramePlacement
            for fid, row in lay.frame_rows:
                kin_h[row] = upd(model, data, fid).homogeneous
            self._placed = lay
        for ti, slot, row in lay.pose_tasks:
            lay.rot_err[ti] = pin.log3(t.R[slot].dot(kin_h[row, :3, :3].T))
        if dt_s != self._inv_lim_dt:
            self._set_step_length(dt_s)
        out = np.empty((2, self._n))
        status = kernel.ik_step(
            qa,
            kin_h,
            self._data.J if self._dJ is None else self._dJ,
            t.p,
            t.v,
            lay.rot_err,
            t.w,
            lay.kernel_tasks,
            lay.mask,
            self._triads,
            self._vec,
            self._par,
            self._frozen_mask,
            out,
            lay.extra,
            dt_s,
        )
        if status & kernel.BAD_Q:
            raise IkTargetError("q contains non-finite values")
        if status & kernel.FROZEN_CHANGED:
            self._set_frozen(tuple(np.flatnonzero(self._frozen_mask).tolist()))
        self.last_frozen = self._frozen_names
        self._last_extra = lay.extra  # read (and copied) only by last_damping
        return out[0], out[1]

    def _set_step_length(self, dt_s: float) -> None:
        """Speed-limit factors for steps of ``dt_s`` [s] (kept until the length changes)."""
        np.maximum(self._inv_vmax, dt_s / self.settings.max_joint_step_rad, out=self._inv_lim)
        self._inv_lim_dt = dt_s
        self._dt0[()] = dt_s

    def _set_frozen(self, frozen: tuple[int, ...]) -> None:
        if frozen != self._frozen:
            self._frozen = frozen
            names = self._joint_names
            self._frozen_names = tuple(names[j] for j in frozen)
        self.last_frozen = self._frozen_names

    def _warm_frozen(self, qa: FloatArray) -> tuple[int, ...]:
        """The joints of the last step's frozen set that are still at a limit."""
        lo, hi = self._lower_in_l, self._upper_in_l
        return tuple(j for j in self._frozen if not lo[j] < qa.item(j) < hi[j])

    def _still_pushing(
        self, lay: Layout, frozen: tuple[int, ...], z_free: list[float], qa: FloatArray
    ) -> bool:
        """Whether every frozen joint, given its weight back, would push into its limit.

        With the other joints' solution fixed, joint ``j`` would move at
        ``z_j + W⁻¹_j J_jᵀ y`` (the gradient of the least-squares objective at the frozen
        solution, the sign of its multiplier). When that points away from the limit, the
        joint must not stay frozen.
        """
        g = self._y.dot(lay.J).tolist() if lay.m else None
        lo, winv = self._lower_in_l, self._winv_l
        for j, zj in zip(frozen, z_free, strict=True):
            v = zj if g is None else zj + winv[j] * g[j]
            if (v >= 0.0) if qa.item(j) <= lo[j] else (v <= 0.0):
                return False
        return True

    def _frozen_winv(self, lay: Layout, frozen: tuple[int, ...]) -> FloatArray:
        """The tiled inverse weights (m, nq) with the ``frozen`` columns zero (cached)."""
        w = lay.w2_frozen.get(frozen)
        if w is None:
            if len(lay.w2_frozen) >= 64:
                lay.w2_frozen.clear()
            w = lay.W2.copy()
            w[:, list(frozen)] = 0.0
            lay.w2_frozen[frozen] = w
        return w

    # ----------------------------------------------------------------------- diagnostics
    def task_jacobian(
        self, q: ArrayLike, targets: IkTargets | None = None
    ) -> tuple[FloatArray, FloatArray]:
        """Return the stacked task residual and its Jacobian at ``q`` (what ``step`` uses).

        Position rows: ``p - p_des`` [m]; aim rows: the aim residual times
        ``orientation_scale_m``; orientation rows: ``-log3(R_des Rᵀ)`` times
        ``orientation_scale_m`` (their rows are ``Jω``, exact at zero error only).

        Args:
            q: Posture [rad].
            targets: Targets; the solver's own when None.

        Returns:
            Residual (m,) and Jacobian (m, nq), new arrays; rows as in :meth:`task_layout`.
        """
        qa = self._check_q(q)
        t = self.targets if targets is None else targets
        lay = self._prepare(t)
        self._build(lay, qa, t, True)
        return lay.res.copy(), lay.J.copy()

    def task_layout(self, targets: IkTargets | None = None) -> tuple[tuple[str, int, int], ...]:
        """Return ``(part, first row, row count)`` of each active task, in row order."""
        t = self.targets if targets is None else targets
        lay = self._prepare(t)
        starts, counts = lay.starts.tolist(), lay.counts.tolist()
        return tuple((t.part_names[slot], starts[i], counts[i]) for i, slot in enumerate(lay.slots))

    def errors(self, q: ArrayLike, targets: IkTargets | None = None) -> tuple[float, float]:
        """Return the largest position error [m] and angular error [rad] at ``q``.

        Angular errors: the angle between aim axis and target direction, and the rotation
        angle between current and target orientation of full pose tasks.
        """
        return self._errors(self._check_q(q), self.targets if targets is None else targets)

    def _errors(self, qa: FloatArray, t: IkTargets) -> tuple[float, float]:
        """:meth:`errors` at a checked posture (its kinematics stay for the next step)."""
        lay = self._prepare(t)
        h = self._task_poses(qa, lay)
        tp = t.p.tolist()
        err_m2 = 0.0
        err_rad = 0.0
        min_dist = self._min_aim
        for code, slot, o in lay.tasks:
            d = tp[slot]
            w0, w1, w2 = d[0] - h[o + 3], d[1] - h[o + 7], d[2] - h[o + 11]
            dist2 = w0 * w0 + w1 * w1 + w2 * w2
            if code is AIM:
                dist = math.sqrt(dist2)
                if dist >= min_dist:
                    ax = self._aim_t[slot][2]  # a = R a_frame; cos = a·(t - p) / dist
                    c = (
                        (h[o] * ax[0] + h[o + 1] * ax[1] + h[o + 2] * ax[2]) * w0
                        + (h[o + 4] * ax[0] + h[o + 5] * ax[1] + h[o + 6] * ax[2]) * w1
                        + (h[o + 8] * ax[0] + h[o + 9] * ax[1] + h[o + 10] * ax[2]) * w2
                    ) / dist
                    err_rad = max(err_rad, math.acos(min(1.0, max(-1.0, c))))
                continue
            err_m2 = max(err_m2, dist2)
            if code is not POS:
                err_rad = max(err_rad, float(np.linalg.norm(pin.log3(t.R[slot] @ _rot_t(h, o)))))
        err_m = math.sqrt(err_m2)
        return err_m, err_rad

    def solve(
        self,
        q0: ArrayLike,
        targets: IkTargets | None = None,
        tol_m: float = 1e-3,
        tol_rad: float = 1e-2,
        max_iters: int = 200,
        dt_s: float | None = None,
        restarts: int = 3,
        seed: int = 0,
    ) -> IkResult:
        """Iterate :meth:`step` from ``q0`` until the targets are reached (offline use).

        Jacobian IK is local: when an attempt stalls (no error decrease by 1e-3 of the
        tolerance in 30 steps) or runs out of ``max_iters``, it restarts from the rest
        posture, then from seeded random postures within the limits, and keeps the best
        attempt. Feed-forward velocities are ignored (treated as zero) while solving.

        Args:
            q0: Start posture [rad].
            targets: Targets; the solver's own when None.
            tol_m: Position tolerance [m].
            tol_rad: Aim/orientation tolerance [rad].
            max_iters: Most steps per attempt.
            dt_s: Step length [s]; ``1 / position_gain`` (full Gauss-Newton steps) when None.
            restarts: Extra attempts after the first (0: only from ``q0``).
            seed: Seed of the random restart postures.

        Returns:
            The best posture found and its errors (``iterations`` counts all attempts);
            ``success`` is False when no attempt reached the tolerances (e.g. unreachable
            targets: ``q`` is then the closest pose found).
        """
        t = self.targets if targets is None else targets
        dt = 1.0 / self.settings.position_gain if dt_s is None else dt_s
        scale = self.settings.orientation_scale_m
        rng = np.random.default_rng(seed)
        saved_v, saved_w = t.v.copy(), t.w.copy()
        t.v[:] = 0.0
        t.w[:] = 0.0
        best: tuple[float, FloatArray, float, float] | None = None
        total = 0
        try:
            starts = [self._check_q(q0), self._rest]
            for attempt in range(1 + max(restarts, 0)):
                q = (starts[attempt] if attempt < 2 else self.robot.random_q(rng)).copy()
                err_m, err_rad = self._errors(q, t)
                cost = err_m + scale * err_rad
                best_cost, stall = cost, 0
                it = 0
                while it < max_iters and not (err_m <= tol_m and err_rad <= tol_rad):
                    q, _ = self.step(q, t, dt)
                    it += 1
                    err_m, err_rad = self._errors(q, t)  # kinematics kept for the next step
                    cost = err_m + scale * err_rad
                    if cost < best_cost - 1e-3 * tol_m:
                        best_cost, stall = cost, 0
                    else:
                        stall += 1
                        if stall >= 30:
                            break
                total += it
                if best is None or cost < best[0]:
                    best = (cost, q, err_m, err_rad)
                if err_m <= tol_m and err_rad <= tol_rad:
                    break
        finally:
            t.v[:] = saved_v
            t.w[:] = saved_w
        assert best is not None
        _, q, err_m, err_rad = best
        return IkResult(
            q=q,
            iterations=total,
            error_m=err_m,
            error_rad=err_rad,
            success=err_m <= tol_m and err_rad <= tol_rad,
        )

    # ------------------------------------------------------------------------ part poses
    def part_poses(self, q: ArrayLike | None = None) -> dict[str, tuple[FloatArray, FloatArray]]:
        """Return the world pose of every part of the part map (including ``none`` parts).

        Args:
            q: Posture [rad]; None reuses the kinematics of the last :meth:`step` (the
                posture it was given, not the one it returned; also :meth:`solve`,
                :meth:`errors` and :meth:`task_jacobian` leave their last posture there).

        Returns:
            Part name -> (position [m] (3,), rotation (3, 3)), new arrays.
        """
        positions, rotations = self.part_pose_arrays(q)
        return {
            name: (positions[i].copy(), rotations[i].copy())
            for i, name in enumerate(self._part_names)
        }

    def part_pose_arrays(self, q: ArrayLike | None = None) -> tuple[FloatArray, FloatArray]:
        """Like :meth:`part_poses`, into preallocated arrays (the per-tick variant).

        Args:
            q: Posture [rad]; None reuses the kinematics of the last :meth:`step`.

        Returns:
            Positions [m] (k, 3) and rotations (k, 3, 3) of the parts in part map order
            (:attr:`PartMap.part_names`). The arrays are reused (views of one buffer): the
            next call overwrites them.
        """
        if q is not None:
            # Joint Jacobians too (they include the forward kinematics): a following step
            # at the same posture reuses them and these placements.
            self._kinematics(self._check_q(q))
        if not self._place_all:
            self._placements()
        np.copyto(self._part_h, self._kin_h)
        return self._part_p, self._part_r

"""Jacobian IK: weighted damped least squares with joint limits and a null-space rest pull.

One :meth:`IkSolver.step` per control tick. For the stacked task Jacobian ``J`` (m x n,
m <= ~9), joint weights ``W``, task velocity ``dx = v_ff + K (x_des - x)`` and the
null-space pull ``z = k_ns (q_rest - q)`` [rad/s]::

    dq = z + W⁻¹ Jᵀ [ (J W⁻¹ Jᵀ + Λ)⁻¹ dx - (J W⁻¹ Jᵀ + λ0² I)⁻¹ J z ]
       = J⁺_Λ dx + (I - J⁺_0 J) z

with the weighted damped pseudo-inverses ``J⁺_Λ = W⁻¹ Jᵀ (J W⁻¹ Jᵀ + Λ)⁻¹``. Only small
m x m systems are factorised (Cholesky, in the kernels). ``Λ`` is diagonal and set per task:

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

Implementation: the step is one function, :func:`motion_graph.ik.kernel.ik_step`, made of
small kernels (task rows :mod:`~motion_graph.ik.tasks`, damping
:mod:`~motion_graph.ik.damping`, the solve :mod:`~motion_graph.ik.dls`, limits
:mod:`~motion_graph.ik.limits`), compiled by numba when it is enabled
(:attr:`IkSettings.compiled`, :mod:`motion_graph.jit`) and run as the same functions in
plain Python when not. Every task row is a combination of the world-frame joint Jacobians
that ``computeJointJacobians`` leaves in the work data, so all rows come from one matrix
product; :meth:`IkSolver.task_jacobian` and :meth:`IkSolver.errors` read the same rows. The
kinematics of the last posture are kept (:mod:`~motion_graph.ik.kinematics`): a step right
after :meth:`IkSolver.part_pose_arrays` (or :meth:`IkSolver.errors`, as in
:meth:`IkSolver.solve`) at the same posture computes no kinematics.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from motion_graph.errors import ConfigError
from motion_graph.geometry import FloatArray
from motion_graph.ik import kernel
from motion_graph.ik.kernel import BAD_Q, DYN_STALE, FROZEN_CHANGED
from motion_graph.ik.settings import IkResult, IkSettings
from motion_graph.ik.targets import IkTargetError, IkTargets
from motion_graph.ik.workspace import Workspace
from motion_graph.robot.model import RobotModel
from motion_graph.robot.part_map import PartMap

__all__ = ["IkResult", "IkSettings", "IkSolver"]


class IkSolver:
    """Weighted damped-least-squares IK for the IK parts of a part map.

    Args:
        robot: The robot model (the solver keeps its own Pinocchio work data).
        part_map: The part map (rest posture, joint weights, tasks).
        settings: Gains and limits.

    Attributes:
        robot: The robot model.
        part_map: The part map.
        settings: The settings.
        targets: The solver's own target container, used when ``step`` gets no targets.
        last_frozen: Joints held at a bound of their velocity box in the last step (a
            position limit, the speed or the acceleration limit).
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
        self.targets = IkTargets(part_map)
        self.last_frozen: tuple[str, ...] = ()
        self._work = Workspace(robot, part_map, self.targets, self.settings)

    @property
    def compiled(self) -> bool:
        """Whether steps run compiled (numba); else the same functions run as Python."""
        return self._work.compiled

    @property
    def last_damping(self) -> dict[str, float]:
        """Damping ``λ`` [m] of each active task part in the last step."""
        lay = self._work.stepped
        names = lay.targets.part_names
        lam0_2 = self._work.lam0_2
        extra = lay.extra.tolist()
        return {names[slot]: math.sqrt(lam0_2 + extra[i]) for i, slot in enumerate(lay.slots)}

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
    def step(
        self,
        q: ArrayLike,
        targets: IkTargets | None = None,
        dt_s: float = 0.01,
        acceleration_limits: bool = True,
    ) -> tuple[FloatArray, FloatArray]:
        """Advance the posture by one IK step.

        Args:
            q: Current posture [rad], shape (nq,) (ball joints' quaternions are normalised).
            targets: Targets to track; the solver's own :attr:`targets` when None.
            dt_s: Step length [s] (the control period).
            acceleration_limits: Limit each joint's change of velocity
                (:mod:`motion_graph.ik.dynamics`); :meth:`solve` turns them off. The change
                is from the last step's velocity when ``q`` is the posture the last step
                returned (the step continues), else from the velocity given to
                :meth:`reset_motion` (zero unless set: a new start is from rest).

        Returns:
            ``(q_next, dq)``: next posture [rad] (nq,), inside the limits, and the joint
            velocity [rad/s] (nv,) with ``q ⊕ dq dt_s == q_next`` (to rounding; ``q + dq
            dt_s`` without ball joints).

        Raises:
            IkTargetError: ``q`` has the wrong shape or non-finite values, or ``dt_s <= 0``.
        """
        if not (dt_s > 0.0 and math.isfinite(dt_s)):
            raise IkTargetError(f"dt_s must be > 0, got {dt_s}")
        w = self._work
        qa = np.asarray(q, dtype=np.float64)
        if qa.shape != (w.nq,):
            raise IkTargetError(f"q must have shape ({w.nq},), got {qa.shape}")
        if w.balls.shape[0]:  # unit quaternions (the kinematics assume them); a copy
            qa = w.unit(qa, w.balls)
        elif not qa.flags.c_contiguous:  # one compiled variant: contiguous postures only
            qa = np.ascontiguousarray(qa)
        t = self.targets if targets is None else targets
        lay = w.layout_for(t)
        w.prepare(qa, t, lay)
        if dt_s != w.step_dt:
            w.set_step_length(dt_s)
        q_next = np.empty(w.nq)
        dq = np.empty(w.n)
        kin = w.kin
        accel = w.accel
        if acceleration_limits and accel.enabled:
            if w.dyn_stale or qa.tobytes() != w.q_state[kernel.Q_LAST].tobytes():
                # the last step moved away from where they were computed, or a new start
                accel.update(qa)
                w.q_state[kernel.Q_DYN] = qa
                w.dyn_stale = False
            amax = accel.amax
        else:
            amax = accel.none
        cm = w.collision
        status = w.step(
            qa, kin.poses, kin.jacobians, t.p, t.v, lay.rot_err, t.w, lay.tasks, lay.mask,
            w.triads, w.vec, w.par, w.frozen, q_next, dq, lay.extra, dt_s, w.q_state, w.motion,
            amax, kin.joint_poses, cm.joints, cm.geo, cm.support, cm.pairs, w.pair_on, w.dist,
            w.info, w.qcol, w.balls, w.ball_lim, w.rest_quat,
        )  # fmt: skip
        if status & DYN_STALE:
            w.dyn_stale = True
        if status & BAD_Q:
            raise IkTargetError("q contains non-finite values")
        if status & FROZEN_CHANGED:
            w.set_frozen_names()
        self.last_frozen = w.frozen_names
        w.stepped = lay
        return q_next, dq

    def reset_motion(self, dq: ArrayLike | None = None) -> None:
        """Set the velocity [rad/s] a new start's acceleration limits start from (zero).

        A step from any posture but the one the last step returned is a new start (a
        restart, a re-seed from the measured posture); it starts from this velocity, e.g.
        the body's measured one.
        """
        w = self._work
        w.motion[kernel.M_START_DQ] = 0.0 if dq is None else np.asarray(dq, dtype=np.float64)
        w.q_state[kernel.Q_LAST] = np.nan

    @property
    def collision_pairs(self) -> tuple[tuple[str, str], ...]:
        """The link pairs kept apart (empty with ``collision`` off)."""
        return self._work.collision.pair_links

    @property
    def last_collision(self) -> tuple[float, int, int]:
        """``(smallest pair distance [m], pairs held at their bound, pairs near)``.

        Of the last step (inf, 0, 0 without pairs); distances of pairs far apart are lower
        bounds.
        """
        info = self._work.info
        return (float(info[kernel.I_MIN_DIST]), int(info[kernel.I_ACTIVE]),
                int(info[kernel.I_NEAR]))

    @property
    def last_pair_distances(self) -> FloatArray:
        """Each pair's distance in the last step [m].

        A copy, in the order of :attr:`collision_pairs`; pairs far apart get a lower bound.
        """
        return self._work.dist.copy()

    # ----------------------------------------------------------------------- diagnostics
    def _check_q(self, q: ArrayLike) -> FloatArray:
        qa = np.asarray(q, dtype=np.float64)
        w = self._work
        if qa.shape != (w.nq,):
            raise IkTargetError(f"q must have shape ({w.nq},), got {qa.shape}")
        if not math.isfinite(qa.dot(qa)):
            raise IkTargetError("q contains non-finite values")
        if w.balls.shape[0]:
            qa = w.unit(qa, w.balls)
        return qa

    def _rows(self, qa: FloatArray, t: IkTargets) -> tuple[int, FloatArray, FloatArray]:
        """The step's task rows at a checked posture, into the layout's buffers.

        Returns:
            The number of tasks, the residuals (m,) and the Jacobian (m, nv) (the layout's
            own arrays; the kinematics stay for the next step).
        """
        w = self._work
        lay = w.layout_for(t)
        w.prepare(qa, t, lay)
        kin = w.kin
        if lay.m:
            w.rows(
                kin.poses, kin.jacobians, t.p, t.v, lay.rot_err, t.w, lay.tasks, lay.mask,
                w.triads, w.par, lay.jm, lay.dx, lay.res, lay.sq, lay.err,
            )  # fmt: skip
        return len(lay.slots), lay.res, lay.jm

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
            Residual (m,) and Jacobian (m, nv), new arrays; rows as in :meth:`task_layout`.
            The columns are the velocity entries: a ball joint's three are its angular
            velocity in its own frame (``d res / dε`` at ``q ⊕ ε``).
        """
        _, res, jm = self._rows(self._check_q(q), self.targets if targets is None else targets)
        return res.copy(), jm.copy()

    def task_layout(self, targets: IkTargets | None = None) -> tuple[tuple[str, int, int], ...]:
        """Return ``(part, first row, row count)`` of each active task, in row order."""
        t = self.targets if targets is None else targets
        lay = self._work.layout_for(t)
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
        if not self._rows(qa, t)[0]:
            return 0.0, 0.0
        err_m2 = err_rad = 0.0
        for e_m2, e_rad in self._work.layout.err.tolist():  # NaN errors do not count
            err_m2 = max(err_m2, e_m2)
            err_rad = max(err_rad, e_rad)
        return math.sqrt(err_m2), err_rad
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
            starts = [self._check_q(q0), self.part_map.rest_q]
            for attempt in range(1 + max(restarts, 0)):
                q = (starts[attempt] if attempt < 2 else self.robot.random_q(rng)).copy()
                err_m, err_rad = self._errors(q, t)
                cost = err_m + scale * err_rad
                best_cost, stall = cost, 0
                it = 0
                while it < max_iters and not (err_m <= tol_m and err_rad <= tol_rad):
                    q, _ = self.step(q, t, dt, acceleration_limits=False)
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
            for i, name in enumerate(self.part_map.parts)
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
        kin = self._work.kin
        if q is not None:
            # Joint Jacobians too (they include the forward kinematics): a following step
            # at the same posture reuses them and these placements.
            kin.at(self._check_q(q))
        w = self._work
        np.copyto(w.part_h, kin.poses)
        return w.part_p, w.part_r

"""Everything an :class:`~motion_graph.ik.solver.IkSolver` keeps besides settings and targets.

The settings packed into the arrays the kernels read (:mod:`motion_graph.ik.layout`), the
kinematics, the task layout of the current activation state, the frozen joints, and the
step functions (compiled, or the same functions as plain Python).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pinocchio as pin

from motion_graph import jit
from motion_graph.geometry import FloatArray, log3
from motion_graph.ik import kernel, layout
from motion_graph.ik.collision_model import (
    CollisionModel,
    build_collision_model,
    empty_collision_model,
)
from motion_graph.ik.dynamics import AccelerationLimits
from motion_graph.ik.kinematics import Kinematics
from motion_graph.ik.layout import Layout
from motion_graph.ik.manifold import unit_balls
from motion_graph.ik.settings import IkSettings
from motion_graph.ik.targets import IkTargets
from motion_graph.ik.tasks import aim_triad, task_rows
from motion_graph.robot.model import RobotModel
from motion_graph.robot.part_map import PartMap


def _support_mask(model: pin.Model, frame_id: int) -> FloatArray:
    """1.0 for the joints (velocity columns) that move frame ``frame_id``, else 0.0."""
    mask = np.zeros(model.nv)
    for jid in model.supports[model.frames[frame_id].parentJoint]:
        if jid > 0:
            joint = model.joints[jid]
            mask[joint.idx_v : joint.idx_v + joint.nv] = 1.0
    return mask


def pack_settings(settings: IkSettings) -> FloatArray:
    """The scalars the kernels read, ``par`` (:data:`~motion_graph.ik.layout.N_PAR`,)."""
    s = settings
    lam0_2 = s.damping * s.damping
    eps2 = s.singular_threshold * s.singular_threshold
    par = np.zeros(layout.N_PAR)
    par[layout.P_KP], par[layout.P_KO] = s.position_gain, s.orientation_gain
    par[layout.P_SCALE], par[layout.P_MIN_AIM] = s.orientation_scale_m, s.min_aim_distance_m
    par[layout.P_KNS], par[layout.P_LAM0_2] = s.nullspace_gain, lam0_2
    par[layout.P_EPS2], par[layout.P_LMAX2] = eps2, s.max_damping * s.max_damping
    par[layout.P_LM] = s.error_damping
    # Below this squared task error [m²] the error damping is negligible (< λ0²).
    par[layout.P_SQ_OK] = lam0_2 / s.error_damping if s.error_damping > 0.0 else math.inf
    # A pivot above this means no task is near-singular (σ² = L_kk² - λ0² >= ε²).
    par[layout.P_PIVOT_OK] = math.sqrt(eps2 + lam0_2)
    # Weighted singular values below 1e-3 λ0 [m] count as exactly uncontrollable.
    par[layout.P_FLOOR2] = (1e-3 * s.damping) ** 2
    par[layout.P_PASSES] = s.max_limit_passes
    par[layout.P_MARGIN] = s.limit_margin_rad
    par[layout.P_SAFETY] = s.collision_margin_m
    par[layout.P_INFLUENCE] = s.collision_influence_m
    par[layout.P_DAMPER] = s.collision_gain
    par[layout.P_DYN_REFRESH] = s.dynamics_refresh_rad
    par[layout.P_PAIR_ACCEL] = 1.0 / s.effort_fraction if s.effort_fraction > 0.0 else 1.0
    return par


def column_names(robot: RobotModel) -> tuple[str, ...]:
    """A name for each velocity column (what :attr:`IkSolver.last_frozen` lists).

    A one-coordinate joint's column is the joint's name; a ball joint's three columns are its
    limit basis (:mod:`motion_graph.ik.ball_limits`): ``<ball>.swing_tangent``,
    ``<ball>.swing`` and ``<ball>.twist``.
    """
    names = [""] * robot.nv
    for j in robot.layout.joints:
        if j.ball is None:
            names[j.idx_v] = j.name
        else:
            for i, part in enumerate(("swing_tangent", "swing", "twist")):
                names[j.idx_v + i] = f"{j.name}.{part}"
    return tuple(names)


class Workspace:
    """The packed settings, kinematics, layout and buffers of one solver.

    Args:
        robot: The robot model.
        part_map: The part map (rest posture, joint weights, tasks).
        targets: The solver's own targets (for the first layout).
        settings: The solver's settings.

    Attributes:
        nq: Posture coordinates.
        n: Velocity columns (``nv``).
        vec: The per-column vectors (``N_VEC``, n) (``V_*`` rows).
        par: The scalar parameters (``P_*``).
        qcol: Column -> ``q`` index, -1 for ball joints' columns (n,) int64.
        balls: The ball joints ``(iq, iv, a, b, k)`` (nb, 5) int64.
        ball_lim: Their swing-twist limits (nb, 6).
        rest_quat: Their rest rotations (nb, 4).
        triads: Per IK slot, the aim triad (slots, 3, 3).
        frozen: The columns held at a bound in the last step (n,): -1 lower, 1 upper, 0 free.
        frozen_names: Their names (:func:`column_names`).
        kin: The kinematics (the part frames' and the joints' poses).
        compiled: Whether the step runs compiled.
        collision: The collision bodies and pairs.
        q_state: The posture the last step returned and the one the acceleration limits
            are for (2, nq) (``Q_*`` rows of :mod:`motion_graph.ik.kernel`; NaN: none).
        motion: The step's motion state (2, n): the last step's velocity [rad/s] and a new
            start's (``M_*`` rows of :mod:`motion_graph.ik.kernel`).
        accel: The acceleration limits.
        dist: Each pair's distance in the last step [m].
        info: The last step's ``I_*`` figures (:mod:`motion_graph.ik.kernel`).
    """

    def __init__(
        self, robot: RobotModel, part_map: PartMap, targets: IkTargets, settings: IkSettings
    ) -> None:
        n = robot.nv
        self.n = n
        self.nq = robot.nq
        self.joint_names = column_names(robot)
        s = settings
        self._max_step = s.max_joint_step_rad
        joints = robot.layout
        qcol = np.array(joints.v_to_q, dtype=np.int64)  # writable: one compiled variant
        one = qcol >= 0
        lower, upper = np.full(n, -np.inf), np.full(n, np.inf)
        lower[one], upper[one] = robot.lower[qcol[one]], robot.upper[qcol[one]]
        rest = np.zeros(n)
        rest[one] = part_map.rest_q[qcol[one]]
        self.qcol = qcol
        self.balls = np.array(
            [(joints.joints[i].idx_q, joints.joints[i].idx_v, *b.axes) for i, b in joints.balls],
            dtype=np.int64,
        ).reshape(-1, 5)
        self.ball_lim = np.array([b.limit_row() for _, b in joints.balls]).reshape(-1, 6)
        self.rest_quat = np.array(
            [part_map.rest_q[joints.joints[i].idx_q : joints.joints[i].idx_q + 4]
             for i, _ in joints.balls]
        ).reshape(-1, 4)  # fmt: skip
        weights = np.array(part_map.weights)
        self._inv_vmax = 1.0 / (np.array(robot.velocity_limit) * s.velocity_scale)
        self.vec = np.zeros((layout.N_VEC, n))
        self.vec[layout.V_REST] = rest
        self.vec[layout.V_WINV] = 1.0 / weights
        self.vec[layout.V_NEG_W] = -weights
        self.vec[layout.V_LOWER], self.vec[layout.V_UPPER] = lower, upper
        self.vec[layout.V_LOWER_IN] = lower + s.limit_margin_rad
        self.vec[layout.V_UPPER_IN] = upper - s.limit_margin_rad
        self.vec[layout.V_INV_LIM] = self._inv_vmax
        #: The step length [s] the speed-limit factors are for (-1: none yet).
        self.step_dt = -1.0
        self.par = pack_settings(s)
        self.lam0_2 = float(self.par[layout.P_LAM0_2])
        specs = [part_map.parts[name] for name in targets.part_names]
        self.triads = np.array([aim_triad(sp.axis) for sp in specs], dtype=np.float64).reshape(
            -1, 3, 3
        )
        self.frozen = np.zeros(n, dtype=np.int64)
        self.frozen_names: tuple[str, ...] = ()
        part_names = tuple(part_map.parts)
        part_frames = tuple(sp.frame_id for sp in part_map.parts.values())
        self.compiled = s.compiled and jit.ENABLED
        self.collision: CollisionModel = (
            build_collision_model(robot, s.collision_influence_m) if s.collision
            else empty_collision_model(robot.model.nv)
        )  # fmt: skip
        cm = self.collision
        self.kin = Kinematics(robot.model, part_frames, self.compiled)
        self.dist = np.full(cm.n_pairs, math.inf)
        self.info = np.zeros(kernel.N_INFO)
        self.info[kernel.I_MIN_DIST] = math.inf
        self.q_state = np.full((2, self.nq), np.nan)  # the first step: a new start, no amax
        self.motion = np.zeros((2, n))
        #: The pairs held as equalities in the last step (1), by pair.
        self.pair_on = np.zeros(cm.n_pairs, dtype=np.int64)
        self.accel = AccelerationLimits(robot, s.effort_fraction)
        #: Whether :attr:`accel` must be updated before the next step (set by the step).
        self.dyn_stale = True
        self._priorities = tuple(sp.priority for sp in specs)
        #: Part poses (parts, 4, 4) handed out by ``part_pose_arrays`` (a copy of the
        #: kinematics' own), and views of their positions and rotations.
        self.part_h = np.zeros((len(part_frames), 4, 4))
        self.part_p = self.part_h[:, :3, 3]
        self.part_r = self.part_h[:, :3, :3]
        self._frame_ids = tuple(sp.frame_id for sp in specs)
        self._slot_part = tuple(part_names.index(sp.name) for sp in specs)
        self._support = tuple(_support_mask(robot.model, fid) for fid in self._frame_ids)
        self.layout = self._new_layout(targets)
        #: The layout of the last step (its ``extra`` is the last damping).
        self.stepped = self.layout
        step: Callable[..., Any] = kernel.ik_step
        rows: Callable[..., Any] = task_rows
        unit: Callable[..., Any] = unit_balls
        self.step = step if self.compiled else jit.as_python(step)
        self.rows = rows if self.compiled else jit.as_python(rows)
        #: ``q`` with unit ball-joint quaternions, a copy (:func:`manifold.unit_balls`).
        self.unit = unit if self.compiled else jit.as_python(unit)
        if self.compiled:
            kernel.warm_up()

    def _new_layout(self, targets: IkTargets) -> Layout:
        return Layout(targets, self._frame_ids, self._slot_part, self._support, self._priorities)

    def layout_for(self, targets: IkTargets) -> Layout:
        """The layout of the targets' activation state (made again when it changed)."""
        lay = self.layout
        if lay.targets is not targets or lay.version != targets.version:
            lay = self.layout = self._new_layout(targets)
        return lay

    def prepare(self, q: FloatArray, targets: IkTargets, lay: Layout) -> None:
        """Kinematics at ``q`` and the pose tasks' rotation errors."""
        kin = self.kin
        kin.at(q)
        poses = kin.poses
        for ti, slot, row in lay.pose_tasks:
            lay.rot_err[ti] = log3(targets.R[slot].dot(poses[row, :3, :3].T))

    def set_step_length(self, dt_s: float) -> None:
        """Speed-limit factors for steps of ``dt_s`` [s] (kept until the length changes)."""
        inv_lim = self.vec[layout.V_INV_LIM]
        np.maximum(self._inv_vmax, dt_s / self._max_step, out=inv_lim)
        self.step_dt = dt_s

    def set_frozen_names(self) -> None:
        """Bring :attr:`frozen_names` up to date with :attr:`frozen`."""
        names = self.joint_names
        self.frozen_names = tuple(names[j] for j in np.flatnonzero(self.frozen).tolist())

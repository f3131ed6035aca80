"""What the IK kernels read: the packed settings, the task codes, and the task layout.

The step's compiled kernels take arrays only. The solver packs what it needs once:

- ``vec`` (:data:`N_VEC`, n): the per-joint vectors named by the ``V_*`` constants;
- ``par`` (:data:`N_PAR`,): the scalars named by the ``P_*`` constants;

and per activation state of its targets a :class:`Layout`: the task table (tasks sorted by
priority level, most important first) and row masks.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from motion_graph.geometry import FloatArray
from motion_graph.ik.targets import IkTargets
from motion_graph.robot.part_map import TaskKind

IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

#: Task codes of :attr:`Layout.tasks`: position rows only, position + orientation, aim,
#: and a collision pair's distance row (made by the step itself, :mod:`.collision`).
POS, POSE, AIM, PAIR = 0, 1, 2, 3
#: Rows of each task code.
ROWS = {POS: 3, POSE: 6, AIM: 2, PAIR: 1}
#: Columns of the task table: code, slot, part row, first row, priority level (0 = first).
T_CODE, T_SLOT, T_PART, T_ROW, T_LEVEL = range(5)

# Rows of ``vec``, per velocity column: rest posture, inverse weights, negated weights,
# position limits, the limits minus the margin, inverse speed limits. A ball joint's columns
# hold no rest posture or position limits (+-inf): those are the ``rest_quat`` and
# ``ball_lim`` arrays of the step (:mod:`motion_graph.ik.kernel`).
V_REST, V_WINV, V_NEG_W, V_LOWER, V_UPPER, V_LOWER_IN, V_UPPER_IN, V_INV_LIM = range(8)
N_VEC = 8
# Entries of ``par``: gains, orientation scale, aim distance, null-space gain, the damping
# terms (λ0², ε², λmax², μ, the squared error below which μ is negligible, the pivot above
# which no task is near-singular, the floor of σ²), the most limit passes, the joint limit
# margin [rad], the collision terms (safety margin [m], influence distance [m], damper
# gain [1/s]), how far the posture may move before the acceleration limits are
# recomputed [rad], and the factor on the acceleration limits of an active pair's joints
# (``1 / effort_fraction``: the whole free torque).
(
    P_KP, P_KO, P_SCALE, P_MIN_AIM, P_KNS, P_LAM0_2, P_EPS2, P_LMAX2, P_LM, P_SQ_OK,
    P_PIVOT_OK, P_FLOOR2, P_PASSES, P_MARGIN, P_SAFETY, P_INFLUENCE, P_DAMPER, P_DYN_REFRESH,
    P_PAIR_ACCEL,
) = range(19)  # fmt: skip
N_PAR = 19


class Layout:
    """The tasks of one activation state of an :class:`IkTargets`, and their rows.

    Rows, each task's rows contiguous, by priority level (the most important first); within
    a level: position-only tasks (3 rows each, in slot order; also ``pose`` tasks without a
    rotation target), then full pose tasks (6 rows: position, orientation), then aim tasks
    (2 rows).

    Args:
        targets: The targets whose active parts are the tasks.
        frame_ids: Pinocchio frame of each slot.
        part_index: Index of each slot's part in the solver's part-pose buffer.
        support: Per slot, 1.0 for the joints that move its frame, else 0.0, shape (n,).
        priorities: Per slot, its priority (larger = more important); None: all equal.
    """

    def __init__(
        self,
        targets: IkTargets,
        frame_ids: tuple[int, ...],
        part_index: tuple[int, ...],
        support: tuple[FloatArray, ...],
        priorities: tuple[int, ...] | None = None,
    ) -> None:
        n = support[0].shape[0] if support else 0
        prio = priorities if priorities is not None else (0,) * len(targets.kinds)
        ordered: list[tuple[int, int, int]] = []  # (-priority, code, slot)
        for slot, kind in enumerate(targets.kinds):
            if not targets.active[slot]:
                continue
            if kind is TaskKind.POSITION or (kind is TaskKind.POSE and not targets.use_R[slot]):
                code = POS
            elif kind is TaskKind.POSE:
                code = POSE
            elif kind is TaskKind.AIM:
                code = AIM
            else:
                continue
            ordered.append((-prio[slot], code, slot))
        ordered.sort()
        #: Slots of all tasks, in row order.
        self.slots = tuple(slot for _, _, slot in ordered)
        codes = [code for _, code, _ in ordered]
        level_of = {p: i for i, p in enumerate(sorted({p for p, _, _ in ordered}))}
        levels = [level_of[p] for p, _, _ in ordered]
        #: Number of priority levels among the active tasks.
        self.n_levels = len(level_of)
        counts = [ROWS[c] for c in codes]
        self.m = sum(counts)
        self.counts = np.asarray(counts, dtype=np.intp)
        self.starts = (np.cumsum(self.counts) - self.counts).astype(np.intp)
        self.targets = targets
        self.version = targets.version
        #: Per task: (code, slot, row of its part in the part-pose buffer, first row,
        #: priority level); columns ``T_*``.
        self.tasks: IntArray = np.array(
            [
                (c, slot, part_index[slot], start, lev)
                for c, slot, start, lev in zip(
                    codes, self.slots, self.starts.tolist(), levels, strict=True
                )
            ],
            dtype=np.int64,
        ).reshape(-1, 5)
        #: Per row, the columns of the joints that move its task frame (m, n).
        self.mask = np.zeros((self.m, n))
        for a, c, slot in zip(self.starts.tolist(), counts, self.slots, strict=True):
            self.mask[a : a + c] = support[slot]
        #: Per task, ``log3(R_des Rᵀ)`` [rad] of full pose tasks (filled before each step).
        self.rot_err = np.zeros((len(self.slots), 3))
        #: Per task, the extra damping ``λ²`` [m²] of the last step.
        self.extra = np.zeros(len(self.slots))
        #: ``(task index, slot, part row)`` of the full pose tasks.
        self.pose_tasks = tuple(
            (ti, slot, part_index[slot])
            for ti, (c, slot) in enumerate(zip(codes, self.slots, strict=True))
            if c == POSE
        )
        #: ``(frame id, part row)`` of each task frame, once per frame.
        self.frame_rows = tuple(dict.fromkeys((frame_ids[s], part_index[s]) for s in self.slots))
        # The rows of the last task_jacobian / errors call.
        #: Task Jacobian (m, n).
        self.jm = np.zeros((self.m, n))
        #: Desired task rates (m,).
        self.dx = np.zeros(self.m)
        #: Residuals (m,).
        self.res = np.zeros(self.m)
        #: Squared task errors [m²] (t,).
        self.sq = np.zeros(len(self.slots))
        #: Per task, the squared position error [m²] and the angle [rad] (t, 2).
        self.err = np.zeros((len(self.slots), 2))

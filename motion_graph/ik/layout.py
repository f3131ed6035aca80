"""Row layout and work buffers of the IK for one activation state of an :class:`IkTargets`."""

from __future__ import annotations

import eigenpy
import numpy as np
from numpy.typing import NDArray

from motion_graph.ik.targets import IkTargets
from motion_graph.robot.part_map import TaskKind

FloatArray = NDArray[np.float64]

#: Task codes of :attr:`Layout.tasks`: position rows only, position + orientation, aim.
POS, POSE, AIM = 0, 1, 2


class Layout:
    """Buffers and row layout of one activation state of an :class:`IkTargets`.

    Rows, each task's rows contiguous: position-only tasks (3 rows each, in slot order;
    also ``pose`` tasks without a rotation target), then full pose tasks (6 rows: position,
    orientation), then aim tasks (2 rows).

    Args:
        targets: The targets whose active parts are the tasks.
        frame_ids: Pinocchio frame of each slot.
        part_index: Index of each slot's part in the solver's part-pose buffer.
        support: Per slot, 1.0 for the joints that move its frame, else 0.0, shape (nq,).
        winv: Inverse joint weights, shape (nq,).
        lam0_2: Base damping ``λ0²`` [m²].
    """

    def __init__(
        self,
        targets: IkTargets,
        frame_ids: tuple[int, ...],
        part_index: tuple[int, ...],
        support: tuple[FloatArray, ...],
        winv: FloatArray,
        lam0_2: float,
    ) -> None:
        n = winv.shape[0]
        pos: list[int] = []
        pose: list[int] = []
        aim: list[int] = []
        for slot, kind in enumerate(targets.kinds):
            if not targets.active[slot]:
                continue
            if kind is TaskKind.POSITION or (kind is TaskKind.POSE and not targets.use_R[slot]):
                pos.append(slot)
            elif kind is TaskKind.POSE:
                pose.append(slot)
            elif kind is TaskKind.AIM:
                aim.append(slot)
        #: Slots of all tasks, in row order.
        self.slots = tuple(pos + pose + aim)
        #: Number of position-only tasks (the first ones).
        self.k_pos = len(pos)
        codes = [POS] * len(pos) + [POSE] * len(pose) + [AIM] * len(aim)
        counts = [{POS: 3, POSE: 6, AIM: 2}[c] for c in codes]
        #: Per task: (code, slot, offset of its frame's 12 pose values in the gathered list).
        self.tasks = tuple(
            (c, slot, 12 * i) for i, (c, slot) in enumerate(zip(codes, self.slots, strict=True))
        )
        #: Frame of each task, in row order.
        self.task_frames = tuple(frame_ids[s] for s in self.slots)
        #: Flat indices into the (k, 4, 4) part-pose buffer: the first 3 rows of each task
        #: frame's homogeneous pose.
        self.read_idx = np.asarray(
            [16 * part_index[s] + i for s in self.slots for i in range(12)], dtype=np.intp
        )
        m = sum(counts)
        self.m = m
        self.counts = np.asarray(counts, dtype=np.intp)
        self.starts = (np.cumsum(self.counts) - self.counts).astype(np.intp)
        self.targets = targets
        self.version = targets.version
        #: (first row, end row) of each task.
        self.ranges = tuple(
            (a, a + c) for a, c in zip(self.starts.tolist(), counts, strict=True)
        )
        #: Task index of each row.
        self.row_task = [ti for ti, c in enumerate(counts) for _ in range(c)]
        #: Row coefficients on the world joint Jacobians (m, 6), see :mod:`.rows`.
        self.C = np.zeros((m, 6))
        self.C_flat = self.C.reshape(-1)
        #: Per row, the columns of the joints that move its task frame (m, nq).
        self.mask = np.zeros((m, n))
        for (a, b), slot in zip(self.ranges, self.slots, strict=True):
            self.mask[a:b] = support[slot]
        # J and the weighted null-space pull share one buffer, K = [J; -z∘W], so that one
        # product gives both J W⁻¹ Jᵀ and -(J z)ᵀ: K (J W⁻¹)ᵀ (see IkSolver._solve).
        self.K = np.zeros((m + 1, n))
        self.J = self.K[:m]
        #: ``-z∘W`` (nq,): the null-space pull times the joint weights, negated.
        self.zw = self.K[m]
        self.dx = np.zeros(m)
        self.CJ = np.zeros((m, n))
        #: Per frozen joint set: W2 with those columns zero.
        self.w2_frozen: dict[tuple[int, ...], FloatArray] = {}
        self.Jw = np.zeros((m, n))
        self.JwT = self.Jw.T
        self.W2 = np.tile(winv, (m, 1))
        self.M = np.zeros((m + 1, m))
        self.JWJ = self.M[:m]
        #: ``-(J z)ᵀ`` (m,).
        self.mjz = self.M[m]
        self.A = np.zeros((m, m))
        self.A_diag = self.A.reshape(-1)[:: m + 1]
        self.lam0_eye = np.eye(m) * lam0_2
        self.rhs = np.zeros(m)
        self.res = np.zeros(m)
        self.no_extra = [0.0] * len(self.slots)
        #: Squared error of each task [m²] (orientation and aim scaled to metres).
        self.sq: list[float] = [0.0] * len(self.slots)
        self.llt0 = eigenpy.LLT(max(m, 1))
        self.llt = eigenpy.LLT(max(m, 1))
        # For the compiled step (motion_graph.ik.kernel).
        #: Per task: (code, slot, row of its part in the part-pose buffer, first row).
        self.kernel_tasks = np.array(
            [
                (c, slot, part_index[slot], start)
                for (c, slot, _), start in zip(self.tasks, self.starts.tolist(), strict=True)
            ],
            dtype=np.int64,
        ).reshape(-1, 4)
        #: Per task, ``log3(R_des Rᵀ)`` [rad] of full pose tasks (filled before each step).
        self.rot_err = np.zeros((len(self.slots), 3))
        #: Per task, the extra damping ``λ²`` [m²] of the last compiled step.
        self.extra = np.zeros(len(self.slots))
        #: ``(task index, slot, part row)`` of the full pose tasks.
        self.pose_tasks = tuple(
            (ti, slot, part_index[slot])
            for ti, (c, slot, _) in enumerate(self.tasks)
            if c == POSE
        )
        #: ``(frame id, part row)`` of each task frame, once per frame.
        self.frame_rows = tuple(
            dict.fromkeys((frame_ids[s], part_index[s]) for s in self.slots)
        )

"""The IK's kinematics at one posture, computed once and kept until it changes."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pinocchio as pin

from motion_graph import jit
from motion_graph.geometry import FloatArray
from motion_graph.ik.forward import frame_poses, joint_poses, joint_table


class Kinematics:
    """Joint Jacobians, joint poses and part poses of a robot at the posture last asked for.

    Everything is computed in :meth:`at` and only when the posture's bytes differ from the
    last one, so a step right after :meth:`IkSolver.part_pose_arrays` at the same posture
    computes nothing: Pinocchio's ``computeJointJacobians`` for the joint Jacobians, and the
    joints' and parts' world poses with the forward kinematics of
    :mod:`motion_graph.ik.forward` (compiled, or the same functions as plain Python).

    Args:
        model: The Pinocchio model (the work data is this object's own).
        frame_ids: Pinocchio frame of each part, in part-map order.
        compiled: Whether the forward kinematics run compiled (else as plain Python).

    Attributes:
        poses: Homogeneous world pose of each part (parts, 4, 4).
        joint_poses: Homogeneous world pose of each joint (njoints, 4, 4); 0 is the world.
        jacobians: The world joint Jacobians ``(Jv_O; Jω)`` (6, nv) (Pinocchio's ``data.J``).
    """

    def __init__(self, model: pin.Model, frame_ids: tuple[int, ...], compiled: bool) -> None:
        self._model = model
        self._data = model.createData()
        self._frame_ids = frame_ids
        self._table = joint_table(model)
        self._frame_joint = np.array(
            [model.frames[f].parentJoint for f in frame_ids], dtype=np.int64
        )
        self._frame_place = np.array(
            [model.frames[f].placement.homogeneous for f in frame_ids]
        ).reshape(-1, 4, 4)
        self.poses = np.zeros((len(frame_ids), 4, 4))
        self.joint_poses = np.tile(np.eye(4), (model.njoints, 1, 1))
        fk: Callable[..., Any] = joint_poses
        fp: Callable[..., Any] = frame_poses
        self._joint_poses = fk if compiled else jit.as_python(fk)
        self._frame_poses = fp if compiled else jit.as_python(fp)
        self._key = b""
        self._valid = False
        dj = self._data.J
        # A view of data.J (Pinocchio keeps its storage), or a copy fetched after each update.
        self._copies = bool(dj.flags.owndata)
        self.jacobians: FloatArray = dj

    def at(self, q: FloatArray) -> None:
        """Make :attr:`jacobians`, :attr:`joint_poses` and :attr:`poses` those at ``q``."""
        key = q.tobytes()
        if self._valid and key == self._key:
            return
        model, data = self._model, self._data
        pin.computeJointJacobians(model, data, q)  # includes the forward kinematics
        if self._copies:
            self.jacobians = data.J
        t = self._table
        self._joint_poses(q, t.parent, t.kind, t.axis, t.iq, t.place, self.joint_poses)
        self._frame_poses(self.joint_poses, self._frame_joint, self._frame_place, self.poses)
        self._key = key
        self._valid = True


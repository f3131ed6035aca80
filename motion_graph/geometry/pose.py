"""Poses (rigid transforms) as numpy arrays: :class:`Pose`, composing, inverting, mapping.

A pose is a position ``p`` (shape (3,), [m]) plus a rotation matrix ``R`` (shape (3, 3)).
``Pose`` values are named after the transform they are, e.g. ``T_world_from_cup``:
``transform_point(T_world_from_cup, x_cup)`` gives the point in the world frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from motion_graph.geometry.rotation import _xyz, rpy_to_matrix
from motion_graph.geometry.types import FloatArray, GeometryError, VectorLike


@dataclass(eq=False)
class Pose:
    """A rigid transform: position ``p`` [m] and rotation matrix ``R``.

    Mutable on purpose, so per-tick code can update it in place. As a transform named
    ``T_a_from_b`` it maps coordinates in frame b to frame a: ``x_a = R @ x_b + p``.

    Attributes:
        p: Position, shape (3,) [m].
        R: Rotation matrix, shape (3, 3).
    """

    p: FloatArray
    R: FloatArray

    def __post_init__(self) -> None:
        self.p = np.array(self.p, dtype=np.float64)
        self.R = np.array(self.R, dtype=np.float64)
        if self.p.shape != (3,):
            raise GeometryError(f"Pose.p must have shape (3,), got {self.p.shape}")
        if self.R.shape != (3, 3):
            raise GeometryError(f"Pose.R must have shape (3, 3), got {self.R.shape}")

    @classmethod
    def wrap(cls, p: FloatArray, R: FloatArray) -> Pose:
        """A pose holding ``p`` and ``R`` themselves: neither checked nor copied.

        For per-tick code that has just made them (float64, shapes (3,) and (3, 3)); the
        constructor's checks and copies cost more than the arithmetic there.
        """
        pose = cls.__new__(cls)
        pose.p = p
        pose.R = R
        return pose

    @classmethod
    def identity(cls) -> Pose:
        """Return the identity pose (origin, no rotation)."""
        return cls(np.zeros(3), np.eye(3))

    @classmethod
    def from_xyz_rpy(cls, xyz: VectorLike, rpy: VectorLike) -> Pose:
        """Build a pose from a position [m] and roll, pitch, yaw [rad]."""
        return cls(np.array(_xyz(xyz)), rpy_to_matrix(rpy))

    def copy(self) -> Pose:
        """Return an independent copy."""
        return Pose(self.p.copy(), self.R.copy())

    def __repr__(self) -> str:
        return f"Pose(p={self.p.tolist()}, R={self.R.tolist()})"


def transform_point(pose: Pose, x: VectorLike) -> FloatArray:
    """Map a point through a transform: ``pose.R @ x + pose.p``.

    Args:
        pose: The transform ``T_a_from_b``.
        x: The point in frame b [m].

    Returns:
        The point in frame a [m], shape (3,).
    """
    result: FloatArray = pose.R @ np.asarray(x, dtype=np.float64) + pose.p
    return result


def compose(T_a_from_b: Pose, T_b_from_c: Pose) -> Pose:
    """Chain two transforms: ``T_a_from_c = T_a_from_b * T_b_from_c``.

    Args:
        T_a_from_b: Outer transform.
        T_b_from_c: Inner transform.

    Returns:
        A new pose ``T_a_from_c``.
    """
    return Pose(
        T_a_from_b.R @ T_b_from_c.p + T_a_from_b.p,
        T_a_from_b.R @ T_b_from_c.R,
    )


def inverse(T_a_from_b: Pose) -> Pose:
    """Invert a transform: ``T_b_from_a``, with ``R' = R^T`` and ``p' = -R^T p``.

    Args:
        T_a_from_b: The transform to invert (its rotation must be orthonormal).

    Returns:
        A new pose ``T_b_from_a``.
    """
    rt = T_a_from_b.R.T
    return Pose(-(rt @ T_a_from_b.p), rt.copy())



"""The kinematic body: joints follow their commands exactly (an ideal position-controlled robot).

Used by the headless demo, the tests and the benchmarks; it is also the reference the
physics and servo bodies are compared with.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from motion_graph.bodies.base import JointReading
from motion_graph.errors import BodyError
from motion_graph.geometry import FloatArray
from motion_graph.robot.model import RobotModel


class KinematicBody:
    """A body whose measured posture is its last command, clipped to the joint limits.

    Args:
        joint_names: Driven joints, in the order of every joint vector.
        lower: Lower joint limits [rad], or None for no limit (shape (nq,)).
        upper: Upper joint limits [rad], or None for no limit.
        nq: Posture coordinates (default: one per joint).
        nv: Velocity entries (default: ``nq``); fewer with ball joints, whose postures are
            quaternions (use :meth:`for_robot`).
    """

    def __init__(
        self,
        joint_names: Sequence[str],
        lower: FloatArray | None = None,
        upper: FloatArray | None = None,
        *,
        nq: int | None = None,
        nv: int | None = None,
    ) -> None:
        self._names = tuple(joint_names)
        n = len(self._names) if nq is None else nq
        self._lower = np.full(n, -np.inf) if lower is None else np.asarray(lower, dtype=float)
        self._upper = np.full(n, np.inf) if upper is None else np.asarray(upper, dtype=float)
        if self._lower.shape != (n,) or self._upper.shape != (n,):
            raise BodyError(f"joint limits must have shape ({n},) for joints {self._names}")
        self._q = np.zeros(n)
        self._dq = np.zeros(n if nv is None else nv)
        self._t_s = 0.0

    @classmethod
    def for_robot(cls, robot: RobotModel) -> KinematicBody:
        """The ideal body of a robot model: its joints, limits and layout."""
        return cls(robot.joint_names, robot.lower, robot.upper, nq=robot.nq, nv=robot.nv)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Names of the driven joints."""
        return self._names

    def reset(self, q: FloatArray) -> None:
        """Jump to posture ``q`` [rad] at rest."""
        self._q[:] = np.clip(self._checked(q, "q"), self._lower, self._upper)
        self._dq[:] = 0.0

    def send(self, q_target: FloatArray, dq_target: FloatArray) -> None:
        """Take the command as the new posture (clipped to the limits)."""
        self._q[:] = np.clip(self._checked(q_target, "q_target"), self._lower, self._upper)
        self._dq[:] = self._checked(dq_target, "dq_target", self._dq)

    def read(self) -> JointReading:
        """Return the posture: exactly the last command."""
        return JointReading(q=self._q.copy(), dq=self._dq.copy(), t_s=self._t_s)

    def advance(self, dt_s: float) -> None:
        """Advance the body's clock by ``dt_s`` [s]."""
        self._t_s += dt_s

    def close(self) -> None:
        """Nothing to release."""

    def _checked(self, v: FloatArray, what: str, like: FloatArray | None = None) -> FloatArray:
        a = np.asarray(v, dtype=float)
        shape = (self._q if like is None else like).shape
        if a.shape != shape:
            raise BodyError(f"{what} must have shape {shape}, got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise BodyError(f"{what} contains NaN or inf; command refused")
        return a

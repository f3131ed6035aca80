"""The joints' acceleration limits, from their effort limits and the body's inertia.

A PD-driven joint (the MuJoCo character, a servo) delivers at most its effort limit
``τ_max`` [N·m]; holding the posture against gravity takes ``|g(q)|`` of it, and the rest
accelerates the joint's own inertia ``M_jj(q)`` (the diagonal of the joint-space mass
matrix, which includes every link the joint carries). A command that asks for more
saturates the motor: the joint lags and drags the part off its path. So the IK limits each
joint's acceleration to

    a_j = η (τ_max_j - |g_j(q)|) / M_jj(q)    [rad/s²]

with ``η`` (:attr:`IkSettings.effort_fraction`) keeping a share of the torque for what this
leaves out: the coupling with the other joints' accelerations, velocity terms, and the PD's
own transient. Where gravity takes nearly all of the limit, the joint still gets
``η`` times 5 % of ``τ_max`` (it must be able to move at all). The limits are
computed with Pinocchio (``crba``, ``computeGeneralizedGravity``, about 5 µs) and kept
until the posture has moved by more than :attr:`IkSettings.dynamics_refresh_rad` on some
coordinate: inertia and gravity change slowly with the posture.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from motion_graph.geometry import FloatArray
from motion_graph.robot.model import RobotModel

_FLOOR = 0.05
"""Share of ``τ_max`` a joint keeps for acceleration when gravity takes most of it."""


class AccelerationLimits:
    """Per-joint acceleration limits of a robot at a posture.

    The step says when the posture moved more than :attr:`IkSettings.dynamics_refresh_rad`
    from where they were computed (:data:`motion_graph.ik.kernel.DYN_STALE`); the solver then
    calls :meth:`update` before the next step.

    Args:
        robot: The robot (effort limits and inertias from its URDF).
        effort_fraction: ``η``, the share of the free torque used for acceleration (0, 1];
            0 turns the limits off (all inf).
        effort_limit: Effort limits [N·m] to use instead of the URDF's (e.g. a body's own
            motor limits), shape (nv,).

    Attributes:
        amax: The limits [rad/s²] (nv,), inf where a joint has no effort limit or inertia.
        none: No limits (all inf), for steps without them.
        enabled: Whether any joint has a limit.
    """

    def __init__(
        self,
        robot: RobotModel,
        effort_fraction: float,
        effort_limit: FloatArray | None = None,
    ) -> None:
        self._model = robot.model
        self._data = robot.model.createData()
        n = robot.nv
        tau = np.array(robot.effort_limit if effort_limit is None else effort_limit, dtype=float)
        self._tau = np.where(np.isfinite(tau) & (tau > 0.0), tau, np.inf)
        self._eta = float(effort_fraction)
        self.enabled = self._eta > 0.0 and bool(np.isfinite(self._tau).any())
        self.none: FloatArray = np.full(n, math.inf)
        self.amax: FloatArray = self.none.copy()

    def update(self, q: FloatArray) -> FloatArray:
        """Compute the limits at posture ``q`` [rad] into :attr:`amax` (and return it)."""
        if not self.enabled:
            return self.amax
        m, d = self._model, self._data
        inertia = np.diag(pin.crba(m, d, q)).copy()
        gravity = np.abs(pin.computeGeneralizedGravity(m, d, q))
        tau = self._tau
        free = self._eta * np.maximum(tau - gravity, _FLOOR * tau)
        with np.errstate(divide="ignore", invalid="ignore"):
            amax = np.where(inertia > 0.0, free / inertia, np.inf)
        # (a ball joint's three: about the axes of its own frame; the step turns them into
        # its limit basis, motion_graph.ik.kernel.ball_accel)
        self.amax[:] = np.where(np.isfinite(amax), amax, np.inf)
        return self.amax

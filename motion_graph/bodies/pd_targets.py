"""The MuJoCo body's hinge PD targets, set from a command in one compiled call.

:meth:`MujocoBody.send` runs every control tick (and, in ``sim_node``, every physics tick):
checking the command, clipping it into the joint limits, dropping a target velocity that
points out of a limit the target sits on, and writing the PD actuators' controls
``kp q* + kd dq*`` (:mod:`motion_graph.bodies.mujoco_model`) were a dozen numpy calls on
twenty numbers. This kernel does all of it in one pass (:mod:`motion_graph.jit`, or ahead of
time, :mod:`motion_graph.aot`); without numba it runs as the same Python.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from motion_graph import jit
from motion_graph.geometry import FloatArray
from motion_graph.jit import njit

IntpArray = NDArray[np.intp]


@njit
def hinge_targets(
    q: FloatArray,
    dq: FloatArray,
    lower: FloatArray,
    upper: FloatArray,
    kp: FloatArray,
    kd: FloatArray,
    q_target: FloatArray,
    dq_target: FloatArray,
    ctrl: FloatArray,
    actuators: IntpArray,
) -> bool:
    """Store a hinge-only command as PD targets and actuator controls.

    Args:
        q: Commanded angles [rad] (n,).
        dq: Commanded velocities [rad/s] (n,).
        lower: Lower limits [rad].
        upper: Upper limits [rad].
        kp: Position gains [N·m/rad].
        kd: Velocity gains [N·m·s/rad].
        q_target: Receives the targets, clipped into the limits.
        dq_target: Receives the target velocities, without those pointing out of a limit
            the target is at.
        ctrl: MuJoCo's ``ctrl``; each joint's actuator gets ``kp q* + kd dq*`` [N·m].
        actuators: Each joint's actuator index.

    Returns:
        False (and nothing written) when the command has a non-finite value.
    """
    n = q.shape[0]
    for j in range(n):
        if not (math.isfinite(q[j]) and math.isfinite(dq[j])):
            return False
    for j in range(n):
        x = min(max(q[j], lower[j]), upper[j])
        v = dq[j]
        if (x <= lower[j] and v < 0.0) or (x >= upper[j] and v > 0.0):
            v = 0.0
        q_target[j] = x
        dq_target[j] = v
        ctrl[actuators[j]] = kp[j] * x + kd[j] * v
    return True


# compiled ahead of time (motion_graph.aot): no numba in the process
hinge_targets = jit.ahead(hinge_targets)


def warm_up() -> None:
    """Compile (or load from the disk cache) :func:`hinge_targets` now (``./dev setup``)."""
    z = np.zeros(2)
    hinge_targets(z, z, z - 1.0, z + 1.0, z, z, np.zeros(2), np.zeros(2), np.zeros(2),
                  np.zeros(2, dtype=np.intp))  # fmt: skip

"""PD control on SO(3) for the MuJoCo body's ball joints (a compiled kernel, one per step).

A ball joint with rotation ``R`` (its child frame in its joint frame) and angular velocity
``ω`` (in its own frame, MuJoCo's ``qvel``), driven toward ``R*`` and ``ω*``::

    τ = clip(kp log(Rᵀ R*) + kd (ω* - ω) + g(q), -τ_max, τ_max)      [N·m, own frame]

``log(Rᵀ R*)`` is the rotation vector that turns ``R`` into ``R*`` (``R exp(log(Rᵀ R*)) =
R*``), in ``R``'s frame, so the torque turns the joint toward its target along the
geodesic on SO(3). (Written with the target first, ``log(R*ᵀ R) = -log(Rᵀ R*)``: the same
law with a minus sign, ``τ = -kp log(R*ᵀ R) + ...``.) Unlike a PD on three angles it has no
singular posture, and its stiffness is the same about every axis. ``g(q)`` is the gravity
torque at the measured posture (MuJoCo's ``qfrc_gravcomp``, routed through the joint's
actuators), the clip is per axis with the ball joint's effort limits (its URDF twin's
hinges' ``effort`` about each axis).

The law changes with ``R`` at every physics step, so the body runs it between
``mj_step1`` and ``mj_step2`` (:meth:`MujocoBody.advance`). The joint has three ``general``
actuators (gear = its x, y, z axis, gain 1, affine bias ``-kd ω``): the damping stays in
the actuators, where MuJoCo's ``implicitfast`` integrator treats it implicitly, as for the
hinges (:mod:`motion_graph.bodies.mujoco_model`). Each step this kernel sets their controls
to ``u = τ(ω) + kd ω - g``, so the actuators' force plus the routed gravity torque is
``u - kd ω + g = τ``: exactly the clipped law at the step's velocity.

Arrays (``nb`` ball joints): ``index`` (nb, 3) int64 ``(qpos adr, dof adr, first
actuator)``; ``target`` (nb, 4) ``R*`` as quaternions ``(x, y, z, w)``; ``omega`` (nb, 3)
``ω*`` [rad/s]; ``gains`` (nb, 2) ``(kp [N·m/rad], kd [N·m·s/rad])``; ``limit`` (nb, 3)
``τ_max`` per axis [N·m].
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from motion_graph import jit
from motion_graph.geometry import FloatArray
from motion_graph.geometry.swing_twist import quat_between
from motion_graph.jit import njit

IntArray = NDArray[np.int64]


@njit
def ball_pd(
    qpos: FloatArray,
    qvel: FloatArray,
    gravcomp: FloatArray,
    index: IntArray,
    target: FloatArray,
    omega: FloatArray,
    gains: FloatArray,
    limit: FloatArray,
    ctrl: FloatArray,
) -> None:
    """Set the ball joints' actuator controls for one physics step (module docstring).

    Args:
        qpos: MuJoCo's ``qpos`` (ball joints: ``(w, x, y, z)``).
        qvel: MuJoCo's ``qvel``.
        gravcomp: MuJoCo's ``qfrc_gravcomp`` at this step (after ``mj_step1``).
        index: Per ball joint, its qpos and dof address and first actuator.
        target: Target rotations ``(x, y, z, w)``.
        omega: Target angular velocities [rad/s], own frame.
        gains: ``(kp, kd)`` per ball joint.
        limit: Torque limits per axis [N·m].
        ctrl: MuJoCo's ``ctrl``; the ball joints' actuators' entries are written.
    """
    for b in range(index.shape[0]):
        a, d, u = index[b, 0], index[b, 1], index[b, 2]
        ex, ey, ez = quat_between(
            qpos[a + 1], qpos[a + 2], qpos[a + 3], qpos[a],
            target[b, 0], target[b, 1], target[b, 2], target[b, 3],
        )  # fmt: skip
        kp, kd = gains[b, 0], gains[b, 1]
        for i in range(3):
            e = ex if i == 0 else (ey if i == 1 else ez)
            w = qvel[d + i]
            g = gravcomp[d + i]
            tau = kp * e + kd * (omega[b, i] - w) + g
            lim = limit[b, i]
            tau = min(max(tau, -lim), lim)
            ctrl[u + i] = tau + kd * w - g


# compiled ahead of time (motion_graph.aot): no numba in the process
ball_pd = jit.ahead(ball_pd)


def warm_up() -> None:
    """Compile (or load from the disk cache) :func:`ball_pd` now (``./dev setup``)."""
    q = np.array([1.0, 0.0, 0.0, 0.0])
    ball_pd(q, np.zeros(3), np.zeros(3), np.zeros((1, 3), dtype=np.int64),
            np.array([[0.0, 0.0, 0.0, 1.0]]), np.zeros((1, 3)), np.ones((1, 2)),
            np.ones((1, 3)), np.zeros(3))  # fmt: skip

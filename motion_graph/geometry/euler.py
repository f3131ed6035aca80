"""Tait-Bryan angles about any three distinct coordinate axes: a rotation as three hinges.

A chain of three hinges through one point, about the coordinate axes ``i``, ``j``, ``k`` of
their frames (each hinge turning the frame of the next), makes the rotation
``R = R_i(a) R_j(b) R_k(c)``: intrinsic Tait-Bryan angles ``(a, b, c)`` for the axis
sequence ``(i, j, k)`` (e.g. ``(0, 1, 2)``, x-y-z). This is how a ball joint is shown by
tools that only know one-angle joints (the URDF twin of a ball joint, ``/joint_states``):
see docs/design.md, "Joint conventions".

Every rotation has such angles with ``b`` in ``[-pi/2, pi/2]``; at ``b = ±pi/2`` (the
sequence's gimbal lock) ``a`` and ``c`` turn about the same axis and only their sum or
difference is defined: :func:`matrix_to_tait_bryan` then puts all of it in ``a``.

The angles' rates and the angular velocity ``ω`` (in the rotated frame) are related by
``ω = E(a, b, c) (ȧ, ḃ, ċ)`` (:func:`tait_bryan_rate_matrix`); ``E`` is singular at the
gimbal lock, where :func:`tait_bryan_rates` returns the damped least-squares rates.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from motion_graph.geometry.types import FloatArray, GeometryError, VectorLike

Axes = tuple[int, int, int]
"""An axis sequence: three distinct coordinate axes (0 x, 1 y, 2 z)."""

RATE_DAMPING = 1.0e-6
"""Damping of :func:`tait_bryan_rates` (only matters within about 1e-6 rad of the lock)."""


def check_axes(axes: Sequence[int]) -> Axes:
    """Return ``axes`` as an :data:`Axes` triple.

    Raises:
        GeometryError: Not three distinct values among 0, 1, 2.
    """
    t = tuple(int(a) for a in axes)
    if len(t) != 3 or sorted(t) != [0, 1, 2]:
        raise GeometryError(f"axis sequence must be three distinct axes 0/1/2, got {axes!r}")
    return (t[0], t[1], t[2])


def axis_rotation(axis: int, angle: float) -> FloatArray:
    """The rotation matrix of ``angle`` [rad] about the coordinate axis ``axis``."""
    c, s = math.cos(angle), math.sin(angle)
    i, j = (axis + 1) % 3, (axis + 2) % 3
    r = np.eye(3)
    r[i, i], r[i, j], r[j, i], r[j, j] = c, -s, s, c
    return r


def _parity(axes: Axes) -> float:
    """+1 for an even (cyclic) axis sequence, -1 for an odd one."""
    i, j, _ = axes
    return 1.0 if (j - i) % 3 == 1 else -1.0


def tait_bryan_to_matrix(angles: VectorLike, axes: Axes) -> FloatArray:
    """``R = R_i(a) R_j(b) R_k(c)`` for the angles ``(a, b, c)`` [rad]."""
    a, b, c = (float(v) for v in angles)
    i, j, k = axes
    return axis_rotation(i, a) @ axis_rotation(j, b) @ axis_rotation(k, c)


def matrix_to_tait_bryan(R: FloatArray, axes: Axes) -> FloatArray:
    """The angles ``(a, b, c)`` [rad] of ``R``, ``b`` in ``[-pi/2, pi/2]`` (module docstring)."""
    i, j, k = axes
    e = _parity(axes)
    sb = max(-1.0, min(1.0, e * float(R[i, k])))
    b = math.asin(sb)
    if abs(sb) < 1.0 - 1.0e-12:
        a = math.atan2(-e * float(R[j, k]), float(R[k, k]))
        c = math.atan2(-e * float(R[i, j]), float(R[i, i]))
    else:  # gimbal lock: R_i(a) R_j(±pi/2) with c = 0
        a = math.atan2(e * float(R[k, j]), float(R[j, j]))
        c = 0.0
    return np.array([a, b, c])


def tait_bryan_rate_matrix(angles: VectorLike, axes: Axes) -> FloatArray:
    """``E`` with ``ω = E (ȧ, ḃ, ċ)``, ``ω`` the angular velocity in the rotated frame."""
    _, b, c = (float(v) for v in angles)
    i, j, k = axes
    rk_t = axis_rotation(k, -c)
    out = np.empty((3, 3))
    out[:, 0] = rk_t @ axis_rotation(j, -b)[:, i]
    out[:, 1] = rk_t[:, j]
    out[:, 2] = np.eye(3)[:, k]
    return out


def tait_bryan_rates(angles: VectorLike, axes: Axes, omega: VectorLike) -> FloatArray:
    """The angle rates [rad/s] for the angular velocity ``omega`` [rad/s] (rotated frame).

    Exact away from the gimbal lock; at it, the damped least-squares solution
    (:data:`RATE_DAMPING`), whose ``E`` times it is ``omega`` to within that damping.
    """
    e = tait_bryan_rate_matrix(angles, axes)
    w = np.asarray(omega, dtype=np.float64)
    et = e.T
    return np.asarray(
        et @ np.linalg.solve(e @ et + RATE_DAMPING**2 * np.eye(3), w), dtype=np.float64
    )

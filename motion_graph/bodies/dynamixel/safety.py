"""The command shaping every goal goes through: joint limits and a joint-speed limit.

Pure functions, no I/O, so the rules can be tested and read on their own:

* a target is clamped into ``[min_rad, max_rad]``;
* the goal moves from the last goal written toward the clamped target by at most
  ``max_velocity_rad_s * min(dt, max_step_dt_s)``, where ``dt`` is the time since that
  last goal was written; a late command after a pause therefore cannot jump.
"""

from __future__ import annotations

import numpy as np

from motion_graph.errors import BodyError
from motion_graph.geometry import FloatArray


def checked_vector(v: FloatArray, joints: tuple[str, ...], what: str) -> FloatArray:
    """``v`` as a float array, one finite value per joint.

    Raises:
        BodyError: Wrong shape, or NaN/inf (the command is refused).
    """
    a = np.asarray(v, dtype=float)
    if a.shape != (len(joints),):
        raise BodyError(
            f"{what} must have shape ({len(joints)},) for joints {joints}, got {a.shape}"
        )
    if not np.isfinite(a).all():
        raise BodyError(f"{what} contains NaN or inf; command refused")
    return a


def shape_goals(
    target: FloatArray,
    last_goal: FloatArray,
    lower: FloatArray,
    upper: FloatArray,
    max_velocity: FloatArray,
    dt_s: float | FloatArray,
    max_step_dt_s: float,
) -> FloatArray:
    """Clamp ``target`` into the limits and rate limit it from ``last_goal``.

    Args:
        target: Commanded joint angles [rad].
        last_goal: The goals written last [rad].
        lower: Lower joint limits [rad].
        upper: Upper joint limits [rad].
        max_velocity: Joint speed limits [rad/s], > 0.
        dt_s: Time since ``last_goal`` was written [s], one for all or one per joint
            (negative values count as 0).
        max_step_dt_s: Largest ``dt_s`` credited [s].

    Returns:
        The next goals [rad], inside the limits unless ``last_goal`` was outside them (the
        goal then walks back in at the speed limit).
    """
    # np.minimum / np.maximum: np.clip's Python wrapper costs more than the arithmetic here
    clamped = np.minimum(upper, np.maximum(lower, target))
    step = max_velocity * np.minimum(max_step_dt_s, np.maximum(dt_s, 0.0))
    goal: FloatArray = last_goal + np.minimum(step, np.maximum(-step, clamped - last_goal))
    return goal

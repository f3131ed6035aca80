"""Settings and results of the IK: :class:`IkSettings` (gains, limits) and :class:`IkResult`."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from motion_graph.errors import ConfigError
from motion_graph.geometry import FloatArray


@dataclass(frozen=True)
class IkSettings:
    """Gains and limits of the IK.

    Attributes:
        position_gain: Feedback gain on position errors [1/s]; ``gain * dt_s <= 1``.
        orientation_gain: Feedback gain on orientation and aim errors [1/s].
        orientation_scale_m: Length [m] that converts angular errors [rad] into task-space
            metres when tasks are stacked (larger = orientation/aim matter more).
        damping: Base damping ``λ0`` of the least squares [m].
        max_damping: Extra damping ``λmax`` at an exact singularity [m].
        singular_threshold: Weighted singular value ``ε`` [m] below which damping grows.
        error_damping: Levenberg-Marquardt factor ``μ`` (dimensionless): a task with error
            ``e`` [m] gets ``μ |e|²`` added to its ``λ²``, so far or unreachable targets
            take gradient-like steps and converge to the closest reachable pose, while
            small tracking errors keep undamped Gauss-Newton steps.
        nullspace_gain: Pull of the posture toward the rest posture [1/s].
        max_joint_step_rad: Largest joint change in one step [rad] (or [m] for prismatic
            joints), on top of the URDF velocity limits.
        velocity_scale: Fraction of the URDF velocity limits the IK may use (0, 1].
        limit_margin_rad: A joint within this distance of a limit [rad] counts as at it.
        max_limit_passes: Most re-solves per step after freezing joints at limits.
        min_aim_distance_m: Aim targets closer than this to the frame [m] are ignored for
            the step (the direction is undefined there).
        collision: Keep the links that can touch apart (self-collision avoidance in the
            step, :mod:`motion_graph.ik.collision`), from the URDF's collision geometry.
        collision_margin_m: Smallest distance kept between two such links [m] (``d_s``).
        collision_influence_m: Pairs closer than this [m] (``d_i``) are constrained.
        collision_gain: Velocity-damper gain ``k`` [1/s]: two links approach at most at
            ``k (d - d_s)``.
        effort_fraction: Share ``η`` of each joint's free torque (effort limit minus the
            gravity load) the IK may ask of it for acceleration (0 = no acceleration
            limits; :mod:`motion_graph.ik.dynamics`).
        dynamics_refresh_rad: The acceleration limits are recomputed when a joint moved
            more than this [rad].
        compiled: Run each step compiled (:mod:`motion_graph.ik.kernel`) when numba is
            available; False runs the same functions as plain Python. Both give the same
            results to round-off; the compiled step is about a hundred times faster.
    """

    position_gain: float = 20.0
    orientation_gain: float = 20.0
    orientation_scale_m: float = 0.3
    damping: float = 1e-3
    max_damping: float = 0.02
    singular_threshold: float = 0.02
    error_damping: float = 0.5
    nullspace_gain: float = 2.0
    max_joint_step_rad: float = 0.25
    velocity_scale: float = 1.0
    limit_margin_rad: float = 1e-6
    max_limit_passes: int = 4
    min_aim_distance_m: float = 0.02
    collision: bool = True
    collision_margin_m: float = 0.02
    collision_influence_m: float = 0.06
    collision_gain: float = 8.0
    effort_fraction: float = 0.5
    dynamics_refresh_rad: float = 0.05
    compiled: bool = True

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool):
                continue
            if not math.isfinite(value):
                raise ConfigError("IkSettings", 0, f"{f.name} must be finite, got {value}")
            non_negative = f.name in (
                "max_damping",
                "error_damping",
                "nullspace_gain",
                "limit_margin_rad",
                "effort_fraction",
                "dynamics_refresh_rad",
                "collision_margin_m",
            )
            if value < 0.0 or (value == 0.0 and not non_negative):
                rule = ">= 0" if non_negative else "> 0"
                raise ConfigError("IkSettings", 0, f"{f.name} must be {rule}, got {value}")
        if self.velocity_scale > 1.0:
            raise ConfigError("IkSettings", 0, "velocity_scale must be in (0, 1]")
        if self.effort_fraction > 1.0:
            raise ConfigError("IkSettings", 0, "effort_fraction must be in [0, 1]")
        if self.collision_influence_m <= self.collision_margin_m:
            raise ConfigError(
                "IkSettings", 0, "collision_influence_m must be larger than collision_margin_m"
            )


@dataclass(frozen=True)
class IkResult:
    """Outcome of :meth:`IkSolver.solve`.

    Attributes:
        q: Final posture [rad], shape (nq,).
        iterations: Steps taken.
        error_m: Largest position error over the active position/pose tasks at ``q`` [m].
        error_rad: Largest angular error over the active aim/orientation tasks at ``q``
            [rad].
        success: Both errors within their tolerances.
    """

    q: FloatArray
    iterations: int
    error_m: float
    error_rad: float
    success: bool

"""One body part's motion: a commanded minimum-jerk move that keeps following its target.

A :class:`PartMotion` is told once, on entry to a state, to move to a target in
``duration_s`` (:meth:`PartMotion.command`). Every control tick it is then given the
target's latest value (:meth:`PartMotion.update`) and returns the desired position,
velocity, orientation and angular velocity. When the target has moved, the part re-plans
from its current position, velocity and acceleration, so the desired path stays C2.

Rules (the reasoning is in the notes below):

* **Moved**: the target moved when it is more than ``target_tolerance_m`` from the end
  point of the current plan (for the orientation: more than ``orientation_tolerance_rad``
  from the plan's end orientation). A target value that triggers a re-plan is a *sample*.
* **Re-plan duration**: ``T = max(remaining time of the current plan, follow_s)``.
* **Re-plan end velocity**: the target's estimated velocity, the displacement between the
  two latest samples divided by the time between them, limited to ``max_speed_mps``.
  It is zero (the new sample is treated as a step) for the first sample after a command
  (the command's target may be arbitrarily old) and when the two samples are more than
  ``max_sample_gap_s`` apart.
* **Stop**: a plan that ends moving continues at constant velocity after its end
  (:class:`~motion_graph.trajectory.min_jerk.MinJerk`). When the next sample is overdue
  (no new sample for ``stop_factor`` times the last sample interval) the target is taken
  to have stopped, and the part re-plans from its current state to rest at the last sample.
* **New source**: after :meth:`PartMotion.expect_step` (the target's source changed: an
  agent re-bound it, or it moved to another person) the next sample is a step as after a
  command (end velocity zero), re-planned over at least the given duration: the part moves
  to the new target smoothly, in the command's time, and does not chase a made-up velocity.
* **Invalid target**: no new sample is taken; the part holds its current plan's end. A plan
  that ends moving is replaced (once) by one that ends at rest at the same point, with the
  same duration rule, so the part does not drift away at constant velocity.
* **Orientation** (only when the command gave ``R_target``): re-planned from the current
  orientation with the same duration rule, ending at rest; the angular velocity may jump at
  a re-plan (the orientation is continuous). A command without ``R_target`` leaves the
  orientation plan alone: an unfinished rotation completes, then the orientation holds.

Notes:
    *Why this duration rule.* While the commanded motion is still running (remaining time
    longer than ``follow_s``), a moved target keeps the commanded arrival time: a slow
    two-second reach does not suddenly hurry because the target shifted a centimetre.
    After that, every re-plan takes ``follow_s``, a constant, which is what makes a moving
    target followed at a constant delay: for a target moving at constant velocity ``v``,
    sampled at times ``t_k``, a plan from the state on the delayed line
    ``(x(t_k - follow_s), v, 0)`` to ``(x(t_k), v, 0)`` over ``follow_s`` has all its
    quintic coefficients beyond the linear one equal to zero, so it *is* that line, and
    the next sample finds the part on the line again (also when samples come less often
    than ``follow_s``, thanks to the constant-velocity extrapolation). The desired position
    is then exactly ``x(t - follow_s)``. A rule like ``follow_s`` alone would jerk slow
    commanded motions; ``remaining`` alone would collapse to zero once a plan ended.

    *Why the step rules.* One sample cannot tell a step from the first sample of a moving
    target; treating it as a step gives a smooth move that ends at rest, with no overshoot,
    while the next sample (if the target keeps moving) supplies the velocity. The price is
    a couple of sample intervals before a moving target is followed at the steady delay.

    *Limitation.* A follower learns that a sampled target stopped only when its next sample
    is overdue. If ``follow_s`` is shorter than ``stop_factor`` sample intervals, the part
    has passed the last sample by then (by at most ``v (stop_factor Δ - follow_s)``) and
    comes back smoothly.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from motion_graph.geometry import FloatArray
from motion_graph.trajectory.min_jerk import Floats, MinJerk, TrajectoryError
from motion_graph.trajectory.orientation import OrientationMotion


@dataclass(frozen=True)
class PartMotionSettings:
    """How a part follows a moving target.

    Attributes:
        target_tolerance_m: The target moved when it is farther than this from the
            current plan's end point [m].
        orientation_tolerance_rad: The target orientation moved when it is farther than
            this from the current plan's end orientation [rad].
        max_speed_mps: Limit on the estimated target speed used as a re-plan's end
            velocity [m/s].
        max_sample_gap_s: Two samples further apart than this give no velocity estimate
            (the newer one is treated as a step) [s].
        stop_factor: A moving target is taken to have stopped when no new sample came for
            this many times the last sample interval (> 1).

    Raises:
        TrajectoryError: A setting is out of range.
    """

    target_tolerance_m: float = 1e-4
    orientation_tolerance_rad: float = 1e-3
    max_speed_mps: float = 2.0
    max_sample_gap_s: float = 0.5
    stop_factor: float = 1.5

    def __post_init__(self) -> None:
        positive = {
            "target_tolerance_m": self.target_tolerance_m,
            "orientation_tolerance_rad": self.orientation_tolerance_rad,
            "max_speed_mps": self.max_speed_mps,
            "max_sample_gap_s": self.max_sample_gap_s,
        }
        for name, value in positive.items():
            if not (math.isfinite(value) and value > 0.0):
                raise TrajectoryError(f"PartMotionSettings.{name} must be > 0, got {value!r}")
        if not (math.isfinite(self.stop_factor) and self.stop_factor > 1.0):
            raise TrajectoryError(
                f"PartMotionSettings.stop_factor must be > 1, got {self.stop_factor!r}"
            )


class DesiredState(NamedTuple):
    """The desired state of a body part at one instant (world frame).

    Attributes:
        p: Position [m], shape (3,).
        v: Velocity [m/s], shape (3,).
        R: Orientation, rotation matrix (3, 3).
        omega: Angular velocity [rad/s], shape (3,).
    """

    p: FloatArray
    v: FloatArray
    R: FloatArray
    omega: FloatArray


def _positive(value: float, what: str) -> float:
    x = float(value)
    if not (math.isfinite(x) and x > 0.0):
        raise TrajectoryError(f"{what} must be a finite number > 0 [s], got {value!r}")
    return x


class PartMotion:
    """Owns one body part's motion: a commanded move that re-plans when its target moves.

    See the module documentation for the re-planning rules.

    Args:
        name: Body part name, for messages and logs.
        p: Initial position at rest [m], shape (3,) (default: origin).
        R: Initial orientation, rotation matrix (3, 3) (default: identity).
        settings: Following settings (default: :class:`PartMotionSettings`).
    """

    def __init__(
        self,
        name: str = "",
        p: ArrayLike | None = None,
        R: ArrayLike | None = None,
        settings: PartMotionSettings | None = None,
    ) -> None:
        self.name = name
        self._settings = settings if settings is not None else PartMotionSettings()
        self._tol2 = self._settings.target_tolerance_m**2
        self._cos_tol = math.cos(self._settings.orientation_tolerance_rad)
        self._max_gap_s = self._settings.max_sample_gap_s
        self._max_speed = self._settings.max_speed_mps
        self._stop_factor = self._settings.stop_factor
        self._traj = MinJerk.at_rest(np.zeros(3))
        self._orient = OrientationMotion.at_rest(np.eye(3))
        self._commanded = False
        self._track_orientation = False
        self._end_s = -math.inf
        self._follow_s = 0.0
        self._sample_t = -math.inf
        self._sample_followed = False
        self._moving = False
        self._stop_after_s = math.inf
        self._replans = 0
        self._step_s = 0.0
        self.reset(np.zeros(3) if p is None else p, R)

    # --- state ---

    @property
    def settings(self) -> PartMotionSettings:
        """The following settings."""
        return self._settings

    @property
    def trajectory(self) -> MinJerk:
        """The current position plan."""
        return self._traj

    @property
    def orientation(self) -> OrientationMotion:
        """The current orientation plan."""
        return self._orient

    @property
    def end_time_s(self) -> float:
        """End time of the last command [s] (-inf before the first command)."""
        return self._end_s

    @property
    def follow_s(self) -> float:
        """Duration of re-plans after the commanded motion has ended [s]."""
        return self._follow_s

    @property
    def target_velocity(self) -> FloatArray:
        """The target's estimated velocity used by the latest re-plan [m/s] (read-only).

        It is the current plan's end velocity: zero after a command, a reset or a stop.
        """
        return self._traj.v_end

    @property
    def replans(self) -> int:
        """Number of re-plans (moved target, stop) since the last command or reset."""
        return self._replans

    def reset(self, p: ArrayLike, R: ArrayLike | None = None) -> None:
        """Put the part at rest at ``p`` [m] (and ``R``), forgetting any command.

        Args:
            p: Position [m], shape (3,).
            R: Orientation (3, 3); None keeps the current orientation.
        """
        r_now = self._orient.r_end if R is None else R
        self._traj = MinJerk.at_rest(p)
        if self._traj.p_end.shape != (3,):
            raise TrajectoryError(f"p must have shape (3,), got {self._traj.p_end.shape}")
        self._orient = OrientationMotion.at_rest(r_now)
        self._commanded = False
        self._track_orientation = False
        self._end_s = -math.inf
        self._moving = False
        self._stop_after_s = math.inf
        self._replans = 0
        self._step_s = 0.0

    def command(
        self,
        t_s: float,
        p_target: ArrayLike,
        duration_s: float,
        follow_s: float | None = None,
        R_target: ArrayLike | None = None,
    ) -> None:
        """Plan a move from the current state to the target, arriving after ``duration_s``.

        The plan starts from the current plan's position, velocity and acceleration at
        ``t_s`` and ends at rest at ``p_target``.

        Args:
            t_s: Time of the command [s].
            p_target: Target position [m], shape (3,).
            duration_s: Time to reach the target [s], > 0.
            follow_s: Duration of re-plans after the target moves [s]; None: ``duration_s``.
            R_target: Target orientation (3, 3); None: position only (the orientation plan
                is left as it is and not re-planned from the target).

        Raises:
            TrajectoryError: A duration is not > 0, or a target has the wrong shape or is
                not finite.
        """
        duration = _positive(duration_s, "duration_s")
        follow = duration if follow_s is None else _positive(follow_s, "follow_s")
        p, v, a = self._traj.evaluate(t_s)
        traj = MinJerk(p, p_target, duration, t_s, v0=v, a0=a)
        if traj.p_end.shape != (3,):
            raise TrajectoryError(f"p_target must have shape (3,), got {traj.p_end.shape}")
        if R_target is not None:
            r_now, _ = self._orient.evaluate(t_s)
            self._orient = OrientationMotion(r_now, R_target, duration, t_s)
        self._traj = traj
        self._track_orientation = R_target is not None
        self._commanded = True
        self._end_s = t_s + duration
        self._follow_s = follow
        self._sample_t = t_s
        self._sample_followed = False
        self._moving = False
        self._stop_after_s = math.inf
        self._replans = 0
        self._step_s = 0.0

    def expect_step(self, duration_s: float) -> None:
        """The target's source changed: take its next sample as a step (see the module doc).

        Args:
            duration_s: The re-plan to that sample takes at least this long [s].
        """
        self._sample_followed = False
        self._step_s = max(0.0, float(duration_s))

    def update(
        self,
        t_s: float,
        p_target: ArrayLike,
        R_target: ArrayLike | None = None,
        valid: bool = True,
    ) -> DesiredState:
        """Take the target's latest value, re-plan if it moved, return the desired state.

        Before the first command (or after :meth:`reset`) the target is ignored.

        Args:
            t_s: Time [s], not earlier than the last command.
            p_target: The target's current position [m], shape (3,).
            R_target: The target's current orientation (3, 3); used only when the command
                gave one.
            valid: Whether the target value is valid; when False it is ignored and the part
                holds its current plan's end (see the module documentation).

        Returns:
            The desired state at ``t_s``.
        """
        if self._commanded:
            if valid:
                target = np.asarray(p_target, dtype=np.float64)
                if target.shape != (3,):
                    raise TrajectoryError(f"p_target must have shape (3,), got {target.shape}")
                self._take(t_s, target.tolist())
                if self._track_orientation and R_target is not None:
                    self._follow_orientation(t_s, R_target)
            elif self._moving:
                self._stop(t_s)
        return self.evaluate(t_s)

    def update_position(
        self, t_s: float, p_target: Sequence[float] | None
    ) -> tuple[Floats, Floats]:
        """:meth:`update` for the control tick: position only, plain floats in and out.

        The same rules and the same position and velocity as :meth:`update` without an
        orientation target; the orientation plan is neither re-planned nor evaluated.

        Args:
            t_s: Time [s], not earlier than the last command.
            p_target: The target's current position [m] as 3 floats, or None when the
                target is not valid.

        Returns:
            Desired position [m] and velocity [m/s] at ``t_s`` as float lists. They may be
            the plan's own lists: do not modify them.

        Raises:
            TrajectoryError: The target is not finite.
        """
        if self._commanded:
            if p_target is not None:
                self._take(t_s, list(p_target))
            elif self._moving:
                self._stop(t_s)
        p, v, _ = self._traj.state_at(t_s)
        return p, v

    def _take(self, t_s: float, target: Floats) -> None:
        """Apply the moved and stop rules to a valid target sample (3 floats)."""
        tx, ty, tz = target
        fx, fy, fz = self._traj.end_floats
        dx, dy, dz = tx - fx, ty - fy, tz - fz
        dd = dx * dx + dy * dy + dz * dz
        if dd > self._tol2:
            if not math.isfinite(dd):
                raise TrajectoryError(f"p_target must be finite, got {target}")
            self._follow(t_s, target)
        elif dd != dd:  # NaN compares false everywhere
            raise TrajectoryError(f"p_target must be finite, got {target}")
        elif self._moving and t_s - self._sample_t > self._stop_after_s:
            self._stop(t_s)

    def evaluate(self, t_s: float) -> DesiredState:
        """The desired state at ``t_s`` from the current plans, without taking a target.

        Args:
            t_s: Time [s].
        """
        p, v = self._traj.position_velocity(t_s)
        r, omega = self._orient.evaluate(t_s)
        return DesiredState(p, v, r, omega)

    def done(self, t_s: float) -> bool:
        """Whether the last command's end time has passed (re-plans do not move it).

        Args:
            t_s: Time [s].
        """
        return t_s >= self._end_s

    # --- re-planning ---

    def _follow(self, t_s: float, target: Floats) -> None:
        """Re-plan to a new target sample, ending at the target's estimated velocity.

        The internal re-plan path: ``target`` is finite, of length 3 (checked by
        :meth:`update`), so the new plan is made without validation.
        """
        traj = self._traj
        p, v, a = traj.state_at(t_s)
        gap = t_s - self._sample_t
        if self._sample_followed and 0.0 < gap <= self._max_gap_s:
            k = 1.0 / gap
            fx, fy, fz = traj.end_floats
            tx, ty, tz = target
            vx, vy, vz = (tx - fx) * k, (ty - fy) * k, (tz - fz) * k
            speed = math.sqrt(vx * vx + vy * vy + vz * vz)
            if speed > self._max_speed:
                k = self._max_speed / speed
                vx, vy, vz = vx * k, vy * k, vz * k
            v_est = [vx, vy, vz]
            self._stop_after_s = self._stop_factor * gap
            self._moving = speed > 0.0
        else:
            v_est = [0.0, 0.0, 0.0]
            self._stop_after_s = math.inf
            self._moving = False
        self._sample_t = t_s
        self._sample_followed = True
        duration = max(traj.t_end_s - t_s, self._follow_s)
        if self._step_s:
            duration = max(duration, self._step_s)
            self._step_s = 0.0
        rows = (p, v, a, target, v_est, [0.0, 0.0, 0.0])
        self._traj = MinJerk.from_floats(rows, duration, t_s, self._moving)
        self._replans += 1

    def _stop(self, t_s: float) -> None:
        """Re-plan to rest at the current plan's end point (the last sample)."""
        traj = self._traj
        p, v, a = traj.state_at(t_s)
        duration = max(traj.t_end_s - t_s, self._follow_s)
        rows = (p, v, a, traj.end_floats, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
        self._traj = MinJerk.from_floats(rows, duration, t_s, False)
        self._moving = False
        self._stop_after_s = math.inf
        self._replans += 1

    def restart_from(self, t_s: float, p: Sequence[float]) -> None:
        """Re-plan from where the part really is, ``p`` [m], at rest, to the current end.

        For a body that did not follow (held, blocked): the new plan starts at the measured
        position with zero velocity and acceleration and reaches the current plan's end
        point (and end velocity) with the usual duration rule, ``max(remaining, follow_s)``;
        a part that was never commanded is put at rest at ``p``.

        Args:
            t_s: Time [s].
            p: The part's measured position [m], three floats.
        """
        traj = self._traj
        if not self._commanded:
            self._traj = MinJerk.at_rest(np.asarray(p, dtype=np.float64))
            return
        duration = max(traj.t_end_s - t_s, self._follow_s, 1e-3)
        rows = (list(p), [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], traj.end_floats,
                traj.v_end.tolist(), [0.0, 0.0, 0.0])
        self._traj = MinJerk.from_floats(rows, duration, t_s, self._moving)
        self._replans += 1

    def _follow_orientation(self, t_s: float, R_target: ArrayLike) -> None:
        """Re-plan the orientation when the target turned away from the plan's end.

        The re-plan starts from the current orientation when the angle between the target
        and the plan's end exceeds the tolerance. That test is false for a target with NaN
        entries, which is then ignored; a target that passes it is checked by the re-plan.
        """
        r_target = np.asarray(R_target, dtype=np.float64)
        if r_target.shape != (3, 3):
            raise TrajectoryError(f"R_target must have shape (3, 3), got {r_target.shape}")
        orient = self._orient
        if orient.cos_angle_to_end(r_target.ravel().tolist()) < self._cos_tol:
            r_now, _ = orient.evaluate(t_s)
            duration = max(orient.t_end_s - t_s, self._follow_s)
            self._orient = OrientationMotion.from_current(r_now, r_target, duration, t_s)

    def __repr__(self) -> str:
        return f"PartMotion(name={self.name!r}, trajectory={self._traj!r})"

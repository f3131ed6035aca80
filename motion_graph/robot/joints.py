"""The joints of a robot model: hinges, sliders and ball joints, and where they sit in q and v.

A posture ``q`` has ``nq`` coordinates and a joint velocity ``v`` (``dq``) ``nv``: a revolute or
prismatic joint has one of each; a ball joint (Pinocchio's spherical joint) has a unit
quaternion ``(x, y, z, w)`` in ``q`` (4) and its angular velocity in its own (child) frame in
``v`` (3). :class:`JointLayout` knows where each joint is, and converts a posture to and from
the *scalar convention* that every tool knowing only one-angle joints reads
(``/joint_states``, RViz, robot_state_publisher, plots): a ball joint is shown as the three
hinges of its URDF twin, ``R = R_i(a) R_j(b) R_k(c)`` (:mod:`motion_graph.geometry.euler`),
their angles the positions and the angles' rates the velocities. The scalar vector has
``nv`` entries, in ``v`` order, named :attr:`JointLayout.scalar_names`. For a robot without
ball joints the conversion is the identity.

A ball joint's limits are swing-twist limits (:mod:`motion_graph.geometry.swing_twist`):
the twist about its twin's last hinge axis within ``[twist_lower, twist_upper]``, the swing
within the quadrant ellipse of the first two axes' limits.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum

import numpy as np

from motion_graph.errors import RobotModelError
from motion_graph.geometry import FloatArray, matrix_to_quat_xyzw, quat_xyzw_to_matrix
from motion_graph.geometry.euler import (
    Axes,
    matrix_to_tait_bryan,
    tait_bryan_rate_matrix,
    tait_bryan_rates,
    tait_bryan_to_matrix,
)
from motion_graph.geometry.swing_twist import (
    pick,
    quat_swing_twist,
    swing_ratio,
    swing_twist_quat,
)


class JointKind(str, Enum):
    """The joint kinds a robot model may have."""

    REVOLUTE = "revolute"
    PRISMATIC = "prismatic"
    BALL = "ball"


@dataclass(frozen=True)
class BallJoint:
    """A ball joint and its URDF twin: three hinges through one point (docs/design.md).

    Attributes:
        name: The ball joint's name.
        hinges: The twin's hinge names, parent to child (the scalar names of the joint).
        axes: The coordinate axis (0 x, 1 y, 2 z) of each hinge; ``axes[2]`` is the twist
            axis, ``axes[0]`` and ``axes[1]`` the swing axes.
        swing_lower: Lower limits of the swing's components on ``axes[0]``, ``axes[1]``
            [rad] (< 0).
        swing_upper: Upper limits of the swing's components [rad] (> 0).
        twist_lower: Lower twist limit [rad] (<= 0).
        twist_upper: Upper twist limit [rad] (>= 0).
        links: The twin's two links between the hinges (not part of the ball model).
    """

    name: str
    hinges: tuple[str, str, str]
    axes: Axes
    swing_lower: tuple[float, float]
    swing_upper: tuple[float, float]
    twist_lower: float
    twist_upper: float
    links: tuple[str, str]

    def limit_row(self) -> tuple[float, float, float, float, float, float]:
        """``(lo_a, hi_a, lo_b, hi_b, twist_lo, twist_hi)`` [rad]."""
        return (
            self.swing_lower[0], self.swing_upper[0], self.swing_lower[1], self.swing_upper[1],
            self.twist_lower, self.twist_upper,
        )  # fmt: skip


@dataclass(frozen=True)
class JointInfo:
    """Where one joint sits in ``q`` and ``v``.

    Attributes:
        name: Joint name.
        kind: Its kind.
        idx_q: First coordinate in ``q``.
        nq: Number of coordinates (1, or 4 for a ball joint).
        idx_v: First entry in ``v`` (and in the scalar vector).
        nv: Number of velocity entries (1, or 3 for a ball joint).
        ball: The ball joint's description, None for other joints.
    """

    name: str
    kind: JointKind
    idx_q: int
    nq: int
    idx_v: int
    nv: int
    ball: BallJoint | None = None


def ball_swing_twist(q: FloatArray, ball: BallJoint, iq: int) -> tuple[float, float, float]:
    """``(swing ratio, twist, swing angle)`` of the ball joint's quaternion at ``q[iq:iq + 4]``.

    The swing ratio is 1 on the swing limit (:func:`~motion_graph.geometry.swing_twist.
    swing_ratio`), the twist [rad] and the swing angle [rad] are its split.
    """
    a, b, k = ball.axes
    sx, sy, sz, tau = quat_swing_twist(
        float(q[iq]), float(q[iq + 1]), float(q[iq + 2]), float(q[iq + 3]), k
    )
    lo, hi = ball.swing_lower, ball.swing_upper
    ratio = swing_ratio(pick(sx, sy, sz, a), pick(sx, sy, sz, b), lo[0], hi[0], lo[1], hi[1])
    return ratio, tau, math.sqrt(sx * sx + sy * sy + sz * sz)


def limit_ball(q: FloatArray, ball: BallJoint, iq: int) -> bool:
    """Move the ball joint's quaternion (``q[iq:iq + 4]``, in place) into its limits.

    The swing is scaled toward zero onto its limit, the twist clipped; the quaternion is
    normalised.

    Returns:
        Whether it was outside its limits.
    """
    x, y, z, w = (float(v) for v in q[iq : iq + 4])
    n = math.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / n, y / n, z / n, w / n
    a, b, k = ball.axes
    sx, sy, sz, tau = quat_swing_twist(x, y, z, w, k)
    lo, hi = ball.swing_lower, ball.swing_upper
    ratio = swing_ratio(pick(sx, sy, sz, a), pick(sx, sy, sz, b), lo[0], hi[0], lo[1], hi[1])
    outside = ratio > 1.0 or not ball.twist_lower <= tau <= ball.twist_upper
    if outside:
        f = 1.0 / ratio if ratio > 1.0 else 1.0
        t = min(max(tau, ball.twist_lower), ball.twist_upper)
        x, y, z, w = swing_twist_quat(sx * f, sy * f, sz * f, t, k)
    q[iq : iq + 4] = (x, y, z, w)
    return outside


def random_ball(rng: np.random.Generator, ball: BallJoint) -> tuple[float, float, float, float]:
    """A rotation drawn within the ball joint's limits.

    The swing uniform over its limit region (the quadrant ellipse), the twist uniform in its
    range.
    """
    lo, hi = ball.swing_lower, ball.swing_upper
    while True:  # uniform in the bounding box, kept inside the region (pi/4 of draws)
        sa, sb = rng.uniform(lo[0], hi[0]), rng.uniform(lo[1], hi[1])
        if swing_ratio(sa, sb, lo[0], hi[0], lo[1], hi[1]) <= 1.0:
            break
    a, b, k = ball.axes
    s = [0.0, 0.0, 0.0]
    s[a], s[b] = sa, sb
    return swing_twist_quat(s[0], s[1], s[2], rng.uniform(ball.twist_lower, ball.twist_upper), k)


class JointLayout:
    """The joints of a model in ``q`` order, and the scalar convention (module docstring).

    Args:
        joints: Every joint, in ``q`` order.

    Attributes:
        joints: The joints.
        names: Their names.
        nq: Number of posture coordinates.
        nv: Number of velocity entries (and scalar joints).
        balls: ``(index in joints, ball joint)`` of each ball joint.
        scalar_names: Name of each scalar joint (``nv``, in ``v`` order): a one-angle joint
            is itself, a ball joint its twin's three hinges.
        v_to_q: For each ``v`` entry of a one-coordinate joint its ``q`` index, -1 for the
            entries of ball joints (``nv``,).
    """

    def __init__(self, joints: Sequence[JointInfo]) -> None:
        self.joints = tuple(joints)
        self.names = tuple(j.name for j in self.joints)
        self.nq = sum(j.nq for j in self.joints)
        self.nv = sum(j.nv for j in self.joints)
        self.balls = tuple(
            (i, j.ball) for i, j in enumerate(self.joints) if j.ball is not None
        )
        scalar: list[str] = []
        v_to_q = np.full(self.nv, -1, dtype=np.intp)
        for j in self.joints:
            if j.ball is not None:
                scalar.extend(j.ball.hinges)
            else:
                scalar.append(j.name)
                v_to_q[j.idx_v] = j.idx_q
        self.scalar_names = tuple(scalar)
        self.v_to_q = v_to_q
        self.v_to_q.flags.writeable = False
        self._scalar_q = v_to_q[v_to_q >= 0]  # q indices of the one-coordinate joints
        self._scalar_v = np.flatnonzero(v_to_q >= 0)

    @property
    def has_balls(self) -> bool:
        """Whether any joint is a ball joint (else q, v and the scalar vector agree)."""
        return bool(self.balls)

    def neutral(self, lower: FloatArray, upper: FloatArray) -> FloatArray:
        """Zero (the identity for ball joints), moved into the one-coordinate limits."""
        q = np.zeros(self.nq)
        q[self._scalar_q] = np.clip(0.0, lower[self._scalar_q], upper[self._scalar_q])
        for i, _ in self.balls:
            q[self.joints[i].idx_q + 3] = 1.0
        return q

    # ------------------------------------------------------------------ scalar convention
    def to_scalar(
        self, q: FloatArray, dq: FloatArray | None = None
    ) -> tuple[FloatArray, FloatArray | None]:
        """The scalar positions [rad] and velocities [rad/s] of a posture and its velocity.

        Args:
            q: Posture (nq,).
            dq: Joint velocity (nv,), or None.

        Returns:
            Positions (nv,) and velocities (nv,) (None without ``dq``); for a robot without
            ball joints, ``q`` and ``dq`` themselves.
        """
        if not self.balls:
            return q, dq
        pos = np.empty(self.nv)
        pos[self._scalar_v] = q[self._scalar_q]
        vel = None
        if dq is not None:
            vel = np.empty(self.nv)
            vel[self._scalar_v] = dq[self._scalar_v]
        for i, ball in self.balls:
            j = self.joints[i]
            rot = quat_xyzw_to_matrix(q[j.idx_q : j.idx_q + 4])
            angles = matrix_to_tait_bryan(rot, ball.axes)
            pos[j.idx_v : j.idx_v + 3] = angles
            if vel is not None and dq is not None:
                vel[j.idx_v : j.idx_v + 3] = tait_bryan_rates(
                    angles, ball.axes, dq[j.idx_v : j.idx_v + 3]
                )
        return pos, vel

    def from_scalar(
        self, pos: FloatArray, vel: FloatArray | None = None
    ) -> tuple[FloatArray, FloatArray | None]:
        """The posture and joint velocity of scalar positions [rad] and velocities [rad/s].

        The inverse of :meth:`to_scalar` (exactly, for the positions; for the velocities
        away from each twin's gimbal lock).
        """
        if not self.balls:
            return pos, vel
        q = np.empty(self.nq)
        q[self._scalar_q] = pos[self._scalar_v]
        dq = None
        if vel is not None:
            dq = np.empty(self.nv)
            dq[self._scalar_v] = vel[self._scalar_v]
        for i, ball in self.balls:
            j = self.joints[i]
            angles = pos[j.idx_v : j.idx_v + 3]
            q[j.idx_q : j.idx_q + 4] = matrix_to_quat_xyzw(tait_bryan_to_matrix(angles, ball.axes))
            if dq is not None and vel is not None:
                dq[j.idx_v : j.idx_v + 3] = tait_bryan_rate_matrix(angles, ball.axes) @ vel[
                    j.idx_v : j.idx_v + 3
                ]
        return q, dq

    # ------------------------------------------------------------------ limits
    def clip(self, q: FloatArray, lower: FloatArray, upper: FloatArray) -> FloatArray:
        """``q`` moved into the limits (a new array).

        One-coordinate joints are clipped, ball joints normalised and moved into their
        swing-twist limits (:func:`limit_ball`).
        """
        out = np.clip(np.asarray(q, dtype=np.float64), lower, upper)
        for i, ball in self.balls:
            iq = self.joints[i].idx_q
            out[iq : iq + 4] = q[iq : iq + 4]
            limit_ball(out, ball, iq)
        return out

    def within_limits(
        self, q: FloatArray, lower: FloatArray, upper: FloatArray, tol: float = 0.0
    ) -> bool:
        """Whether ``q`` is within the limits, give or take ``tol`` [rad]."""
        sq = self._scalar_q
        if not (np.all(q[sq] >= lower[sq] - tol) and np.all(q[sq] <= upper[sq] + tol)):
            return False
        for i, ball in self.balls:
            iq = self.joints[i].idx_q
            if abs(float(np.linalg.norm(q[iq : iq + 4])) - 1.0) > 1e-6 + tol:
                return False
            ratio, tau, angle = ball_swing_twist(q, ball, iq)
            # ratio - 1 is the relative excess of the swing angle over its limit there
            if (ratio - 1.0) * angle / max(ratio, 1e-12) > tol:
                return False
            if not ball.twist_lower - tol <= tau <= ball.twist_upper + tol:
                return False
        return True

    def random(
        self, rng: np.random.Generator, lower: FloatArray, upper: FloatArray
    ) -> FloatArray:
        """A posture drawn within the limits.

        Uniform per one-coordinate joint, and per ball joint as :func:`random_ball`.
        """
        q = rng.uniform(lower, upper) if not self.balls else np.zeros(self.nq)
        if self.balls:
            q[self._scalar_q] = rng.uniform(lower[self._scalar_q], upper[self._scalar_q])
            for i, ball in self.balls:
                iq = self.joints[i].idx_q
                q[iq : iq + 4] = random_ball(rng, ball)
        return q

    def check_unit(self, q: FloatArray, source: str) -> None:
        """Raise when a ball joint's quaternion in ``q`` is not of unit length (1e-6).

        Raises:
            RobotModelError: Naming the joint.
        """
        for i, _ in self.balls:
            j = self.joints[i]
            n = float(np.linalg.norm(q[j.idx_q : j.idx_q + 4]))
            if abs(n - 1.0) > 1e-6:
                raise RobotModelError(
                    f"{source}: ball joint {j.name!r} needs a unit quaternion (x, y, z, w) "
                    f"at q[{j.idx_q}:{j.idx_q + 4}], got length {n:.6g}"
                )

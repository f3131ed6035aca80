"""The robot's kinematic model: a Pinocchio model built from a URDF, with names and limits.

:class:`RobotModel` wraps a ``pinocchio.Model`` and one ``pinocchio.Data`` work buffer. It
knows the joint names in ``q`` order, their limits, and the frames by name. It supports
1-DoF revolute and prismatic joints and ball joints (Pinocchio's spherical joint: a unit
quaternion ``(x, y, z, w)`` in ``q``, ``nq`` 4, and its angular velocity in ``v``, ``nv``
3), which a URDF declares with the convention of :mod:`motion_graph.robot.ball_joints`; any
other joint kind (continuous, floating, planar, mimic) is rejected with a
:class:`~motion_graph.errors.RobotModelError` naming the joint. Where joints sit in ``q`` and
``v``, and the one-angle *scalar convention* a ball joint crosses tools in, is
:attr:`RobotModel.layout` (:mod:`motion_graph.robot.joints`). Without ball joints,
``nq == nv`` and every vector is one value per joint, in :attr:`RobotModel.joint_names`
order.

The model can be placed in the world: ``base_position`` / ``base_rotation`` give the pose of
the URDF root link in the world frame, and every pose the model returns is then a world
pose. For the demo character that is ``base_position=(0, 0, 0.95)`` (pelvis above the
floor).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from motion_graph.errors import FrameNotFoundError, JointNotFoundError, RobotModelError
from motion_graph.geometry import FloatArray
from motion_graph.robot.ball_joints import merge_ball_joints, read_ball_joints
from motion_graph.robot.joints import BallJoint, JointInfo, JointKind, JointLayout

#: Pinocchio joint kinds with one position coordinate and one velocity coordinate.
_SUPPORTED_JOINTS = frozenset(
    {
        "JointModelRX",
        "JointModelRY",
        "JointModelRZ",
        "JointModelRevoluteUnaligned",
        "JointModelPX",
        "JointModelPY",
        "JointModelPZ",
        "JointModelPrismaticUnaligned",
    }
)
_PRISMATIC_JOINTS = frozenset(
    {"JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"}
)


def _readonly(a: ArrayLike) -> FloatArray:
    out = np.array(a, dtype=np.float64)
    out.flags.writeable = False
    return out


class RobotModel:
    """A fixed-base kinematic chain tree from a URDF, on Pinocchio.

    Use :meth:`from_urdf` or :meth:`from_urdf_string`. Joints are in :attr:`joint_names`
    order (Pinocchio's order, which need not be the URDF's); postures ``q`` have ``nq``
    coordinates and velocities ``nv`` entries (:attr:`layout`; equal without ball joints).

    Attributes:
        name: Robot name from the URDF ``<robot name=...>``.
        source: Where the model came from (a path or ``"<string>"``), for messages.
        model: The Pinocchio model (read it, do not modify it).
        data: The Pinocchio work data that :meth:`forward_kinematics` fills.
        joint_names: Actuated joint names, in ``q`` order (a ball joint is one name).
        nq: Number of joint coordinates.
        nv: Number of joint velocity entries (``nq`` minus one per ball joint).
        layout: Where each joint sits in ``q`` and ``v``, and the scalar convention.
        lower: Lower position limits [rad] (or [m] for prismatic joints), shape (nq,); -1
            for the quaternion coordinates of ball joints (their limits are swing-twist
            limits, :attr:`layout`).
        upper: Upper position limits [rad] (or [m]), shape (nq,); +1 for quaternions.
        velocity_limit: Joint speed limits [rad/s] (or [m/s]), shape (nv,), all > 0.
        effort_limit: Joint effort limits [N·m] (or [N]), shape (nv,).
        prismatic: True for the velocity entries of prismatic joints, shape (nv,).
        neutral: Neutral posture: zero (the identity for ball joints), moved into the
            limits where zero is outside [rad].
        frame_names: Every frame name (links, joints, fixed-joint tip frames).
        base_position: World position of the root link [m].
        base_rotation: World orientation of the root link, shape (3, 3).
        urdf_xml: The URDF text the model was built from (its collision geometry is read
            from it), None for a model built otherwise.
    """

    def __init__(
        self,
        model: Any,
        *,
        source: str = "<model>",
        base_position: ArrayLike = (0.0, 0.0, 0.0),
        base_rotation: ArrayLike | None = None,
        balls: tuple[BallJoint, ...] = (),
    ) -> None:
        """Wrap a Pinocchio model (copied; the copy is placed at the given base pose).

        Args:
            model: A ``pinocchio.Model`` with a fixed base.
            source: Where it came from, used in error messages.
            base_position: World position of the root link [m], shape (3,).
            base_rotation: World orientation of the root link, shape (3, 3); identity when
                None.
            balls: The model's spherical joints, with their twins and swing-twist limits.

        Raises:
            RobotModelError: A joint is not a 1-DoF revolute/prismatic joint or a declared
                ball joint, has missing or inverted limits, or a non-positive velocity
                limit; or the base pose is invalid.
        """
        self.source = source
        self.urdf_xml: str | None = None
        self.model: Any = pin.Model(model)
        self.name: str = str(self.model.name)
        self._balls = {b.name: b for b in balls}
        self._check_joints()
        self.base_position = _readonly(np.asarray(base_position, dtype=np.float64).reshape(3))
        rot = np.eye(3) if base_rotation is None else np.asarray(base_rotation, dtype=np.float64)
        if rot.shape != (3, 3) or not np.allclose(rot @ rot.T, np.eye(3), atol=1e-6):
            raise RobotModelError(f"{source}: base_rotation must be a 3x3 rotation matrix")
        if not np.all(np.isfinite(self.base_position)) or abs(np.linalg.det(rot) - 1.0) > 1e-6:
            raise RobotModelError(f"{source}: base pose must be finite and a proper rotation")
        self.base_rotation = _readonly(rot)
        self._place_base()
        self.data: Any = self.model.createData()

        m = self.model
        self.joint_names: tuple[str, ...] = tuple(str(m.names[j]) for j in range(1, m.njoints))
        self.nq: int = int(m.nq)
        self.nv: int = int(m.nv)
        self.layout = JointLayout([self._joint_info(j) for j in range(1, m.njoints)])
        self.lower = _readonly(m.lowerPositionLimit)
        self.upper = _readonly(m.upperPositionLimit)
        self.velocity_limit = _readonly(m.velocityLimit)
        self.effort_limit = _readonly(m.effortLimit)
        prismatic = np.zeros(self.nv, dtype=bool)
        for j in range(1, m.njoints):
            if m.joints[j].shortname() in _PRISMATIC_JOINTS:
                prismatic[m.joints[j].idx_v] = True
        self.prismatic = prismatic
        self.prismatic.flags.writeable = False
        self.neutral = _readonly(self.layout.neutral(self.lower, self.upper))
        self._joint_index = {n: i for i, n in enumerate(self.joint_names)}

        # Frame lookup by name: prefer links (BODY frames) when a joint shares a link's name.
        ids: dict[str, int] = {}
        for fid in range(m.nframes):
            frame = m.frames[fid]
            fname = str(frame.name)
            if fname not in ids or frame.type == pin.FrameType.BODY:
                ids[fname] = fid
        self._frame_ids = ids
        self.frame_names: tuple[str, ...] = tuple(ids)

    # ----------------------------------------------------------------------------- loading
    @classmethod
    def from_urdf(
        cls,
        path: str | Path,
        *,
        base_position: ArrayLike = (0.0, 0.0, 0.0),
        base_rotation: ArrayLike | None = None,
        ball_joints: bool = True,
    ) -> RobotModel:
        """Load a fixed-base robot from a URDF file.

        Args:
            path: URDF file.
            base_position: World position of the root link [m].
            base_rotation: World orientation of the root link (3, 3); identity when None.
            ball_joints: Turn the URDF's declared ball joints into spherical joints; False
                loads the twin (every hinge as written, as any URDF tool sees it).

        Returns:
            The robot model.

        Raises:
            RobotModelError: The file is missing or invalid, or has an unsupported joint.
        """
        p = Path(path)
        try:
            xml = p.read_text(encoding="utf-8")
        except OSError as exc:
            raise RobotModelError(f"{p}: cannot read URDF: {exc}") from exc
        return cls.from_urdf_string(
            xml, source=str(p), base_position=base_position, base_rotation=base_rotation,
            ball_joints=ball_joints,
        )  # fmt: skip

    @classmethod
    def from_urdf_string(
        cls,
        xml: str,
        *,
        source: str = "<string>",
        base_position: ArrayLike = (0.0, 0.0, 0.0),
        base_rotation: ArrayLike | None = None,
        ball_joints: bool = True,
    ) -> RobotModel:
        """Build a fixed-base robot from URDF text.

        Args:
            xml: The URDF document.
            source: Name used in error messages.
            base_position: World position of the root link [m].
            base_rotation: World orientation of the root link (3, 3); identity when None.
            ball_joints: Turn declared ball joints into spherical joints (False: the twin).

        Returns:
            The robot model.

        Raises:
            RobotModelError: The URDF is invalid or has an unsupported joint.
        """
        balls = read_ball_joints(xml, source) if ball_joints else ()
        try:
            model = pin.buildModelFromXML(xml)
        except (RuntimeError, ValueError) as exc:
            raise RobotModelError(f"{source}: invalid URDF: {exc}") from exc
        if balls:
            model = merge_ball_joints(model, balls)
        robot = cls(
            model, source=source, base_position=base_position, base_rotation=base_rotation,
            balls=balls,
        )  # fmt: skip
        robot.urdf_xml = xml
        return robot

    def _check_joints(self) -> None:
        m = self.model
        for j in range(1, m.njoints):
            jm = m.joints[j]
            name = str(m.names[j])
            kind = jm.shortname()
            if kind == "JointModelSpherical" and name in self._balls:
                vels = np.asarray(m.velocityLimit[jm.idx_v : jm.idx_v + 3])
                if not (np.all(np.isfinite(vels)) and np.all(vels > 0.0)):
                    raise RobotModelError(
                        f"{self.source}: ball joint {name!r} needs positive velocity limits "
                        f"(its hinges' <limit velocity=...>), got {vels.tolist()}"
                    )
                continue
            if kind not in _SUPPORTED_JOINTS:
                raise RobotModelError(
                    f"{self.source}: joint {name!r} is a {kind}; only revolute and prismatic "
                    "joints with limits are supported"
                )
            i = jm.idx_q
            lo = float(m.lowerPositionLimit[i])
            hi = float(m.upperPositionLimit[i])
            if not (np.isfinite(lo) and np.isfinite(hi)) or lo > hi:
                raise RobotModelError(
                    f"{self.source}: joint {name!r} needs finite position limits with "
                    f"lower <= upper (got lower={lo}, upper={hi})"
                )
            vel = float(m.velocityLimit[jm.idx_v])
            if not (np.isfinite(vel) and vel > 0.0):
                raise RobotModelError(
                    f"{self.source}: joint {name!r} needs a positive velocity limit "
                    f"(<limit velocity=...>), got {vel}"
                )

    def _joint_info(self, j: int) -> JointInfo:
        jm = self.model.joints[j]
        name = str(self.model.names[j])
        ball = self._balls.get(name)
        if ball is not None:
            kind = JointKind.BALL
        elif jm.shortname() in _PRISMATIC_JOINTS:
            kind = JointKind.PRISMATIC
        else:
            kind = JointKind.REVOLUTE
        return JointInfo(name, kind, int(jm.idx_q), int(jm.nq), int(jm.idx_v), int(jm.nv), ball)

    def _place_base(self) -> None:
        """Move everything attached to the universe by the base pose."""
        if np.allclose(self.base_position, 0.0) and np.allclose(self.base_rotation, np.eye(3)):
            return
        m = self.model
        base = pin.SE3(np.array(self.base_rotation), np.array(self.base_position))
        for j in range(1, m.njoints):
            if m.parents[j] == 0:
                m.jointPlacements[j] = base * m.jointPlacements[j]
        for fid in range(1, m.nframes):  # frame 0 is the universe itself
            if m.frames[fid].parentJoint == 0:
                m.frames[fid].placement = base * m.frames[fid].placement

    # ----------------------------------------------------------------------------- names
    def joint_index(self, name: str) -> int:
        """Return the index of joint ``name`` in ``q``.

        Raises:
            JointNotFoundError: No such actuated joint; the message lists the joints.
        """
        try:
            return self._joint_index[name]
        except KeyError:
            raise JointNotFoundError(name, self.joint_names) from None

    def has_frame(self, name: str) -> bool:
        """Return True when the model has a frame called ``name``."""
        return name in self._frame_ids

    def frame_id(self, name: str) -> int:
        """Return the Pinocchio frame index of ``name``.

        Raises:
            FrameNotFoundError: No such frame; the message lists the valid frame names.
        """
        try:
            return self._frame_ids[name]
        except KeyError:
            raise FrameNotFoundError(name, self.frame_names) from None

    # ------------------------------------------------------------------------ kinematics
    def check_q(self, q: ArrayLike) -> FloatArray:
        """Return ``q`` as a float vector of length :attr:`nq`.

        Raises:
            RobotModelError: Wrong length, non-finite values, or a ball joint's quaternion
                not of unit length.
        """
        qa = np.asarray(q, dtype=np.float64)
        if qa.shape != (self.nq,):
            raise RobotModelError(f"q must have shape ({self.nq},), got {qa.shape}")
        if not np.all(np.isfinite(qa)):
            raise RobotModelError("q contains non-finite values")
        if self.layout.balls:
            self.layout.check_unit(qa, self.source)
        return qa

    def forward_kinematics(self, q: ArrayLike) -> None:
        """Compute all joint and frame placements for posture ``q`` into :attr:`data`.

        Args:
            q: Joint positions [rad], shape (nq,).
        """
        pin.framesForwardKinematics(self.model, self.data, self.check_q(q))

    def frame_placements(
        self,
        frame_ids: Sequence[int],
        out_p: FloatArray | None = None,
        out_rot: FloatArray | None = None,
    ) -> tuple[FloatArray, FloatArray]:
        """Read frame poses from the last :meth:`forward_kinematics`.

        Args:
            frame_ids: Frame indices (from :meth:`frame_id`), k of them.
            out_p: Optional output positions, shape (k, 3).
            out_rot: Optional output rotations, shape (k, 3, 3).

        Returns:
            Positions [m] (k, 3) and rotations (k, 3, 3) in the world frame.
        """
        k = len(frame_ids)
        p = np.empty((k, 3)) if out_p is None else out_p
        rot = np.empty((k, 3, 3)) if out_rot is None else out_rot
        placements = self.data.oMf
        for i, fid in enumerate(frame_ids):
            h = placements[fid].homogeneous
            p[i] = h[:3, 3]
            rot[i] = h[:3, :3]
        return p, rot

    def frame_pose(self, q: ArrayLike, frame: str | int) -> tuple[FloatArray, FloatArray]:
        """Return the world pose of one frame at posture ``q``.

        Args:
            q: Joint positions [rad], shape (nq,).
            frame: Frame name or index.

        Returns:
            Position [m] (3,) and rotation (3, 3), both new arrays.

        Raises:
            FrameNotFoundError: Unknown frame name.
        """
        fid = self.frame_id(frame) if isinstance(frame, str) else int(frame)
        pin.forwardKinematics(self.model, self.data, self.check_q(q))
        h = pin.updateFramePlacement(self.model, self.data, fid).homogeneous
        return np.array(h[:3, 3]), np.array(h[:3, :3])

    # ---------------------------------------------------------------------------- limits
    def clip(self, q: ArrayLike) -> FloatArray:
        """Return ``q`` moved into the joint limits [rad].

        Ball joints are normalised and moved into their swing-twist limits.
        """
        qa = np.asarray(q, dtype=np.float64)
        if self.layout.balls:
            return self.layout.clip(qa, self.lower, self.upper)
        return np.clip(qa, self.lower, self.upper)

    def within_limits(self, q: ArrayLike, tol: float = 0.0) -> bool:
        """Return True when every joint of ``q`` is within its limits, give or take ``tol``.

        Args:
            q: Joint positions [rad].
            tol: Allowed excess [rad] (ball joints: of the swing angle over its limit and
                of the twist).
        """
        qa = np.asarray(q, dtype=np.float64)
        if self.layout.balls:
            return self.layout.within_limits(qa, self.lower, self.upper, tol)
        return bool(np.all(qa >= self.lower - tol) and np.all(qa <= self.upper + tol))

    def random_q(self, rng: np.random.Generator) -> FloatArray:
        """Return a posture drawn uniformly within the joint limits [rad].

        Ball joints: see :func:`~motion_graph.robot.joints.random_ball`.
        """
        if self.layout.balls:
            return self.layout.random(rng, self.lower, self.upper)
        return rng.uniform(self.lower, self.upper)

    def integrate(self, q: ArrayLike, v: ArrayLike) -> FloatArray:
        """``q ⊕ v``: the posture after moving at velocity ``v`` (nv,) for one second.

        On the configuration manifold (``pinocchio.integrate``): a ball joint turns by
        ``exp(v)`` in its own frame.
        """
        return np.asarray(pin.integrate(self.model, self.check_q(q), np.asarray(v, float)))

    def difference(self, q0: ArrayLike, q1: ArrayLike) -> FloatArray:
        """``q1 ⊖ q0`` (nv,): the velocity that leads from ``q0`` to ``q1`` in one second.

        ``pinocchio.difference``: a ball joint's ``log(R0ᵀ R1)``, in ``q0``'s frame.
        """
        return np.asarray(pin.difference(self.model, self.check_q(q0), self.check_q(q1)))

    def joint_distances(self, q0: ArrayLike, q1: ArrayLike) -> FloatArray:
        """How far each joint is from ``q0`` to ``q1`` [rad] (one per joint, in ``q`` order).

        A one-angle joint's angle difference; a ball joint's rotation angle between its two
        orientations (the norm of its part of :meth:`difference`).
        """
        q0a, q1a = np.asarray(q0, float), np.asarray(q1, float)
        if not self.layout.balls:
            return np.asarray(np.abs(q1a - q0a), dtype=float)
        d = self.difference(q0a, q1a)
        return np.array([float(np.linalg.norm(d[j.idx_v : j.idx_v + j.nv]))
                         for j in self.layout.joints])

    def __repr__(self) -> str:
        return (
            f"RobotModel({self.name!r}, nq={self.nq}, nv={self.nv}, source={self.source!r})"
        )

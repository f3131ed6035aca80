"""The physically simulated character: MuJoCo, PD-controlled joints, lockstep or paced.

This is the paper's character body (section 3.3): an articulated rigid-body model whose
joints are driven by PD control toward a target angle and angular velocity. The model is
built from the same URDF the IK uses (see :mod:`motion_graph.bodies.mujoco_model` for the
model and the PD design); the control loop drives it through the :class:`Body` interface::

    body = MujocoBody.from_files(joint_names=robot.joint_names)
    body.reset(q0)
    body.send(q_target, dq_target)     # every control tick
    body.advance(0.005)                # 5 physics steps of 1 ms, as fast as the CPU goes
    reading = body.read()              # q [rad], dq [rad/s], simulated time [s]

``advance`` runs the physics in one native call (no Python per physics step); with ball
joints, whose PD on SO(3) (:mod:`motion_graph.bodies.ball_pd`) is set anew at every physics
step, one compiled call between MuJoCo's two halves of each step. With ``realtime=True`` it
then sleeps until the wall clock has caught up with the simulated time.

Joint vectors are in the order of ``joint_names`` and laid out as the robot model's
(:class:`~motion_graph.robot.joints.JointLayout`): a hinge is one entry of ``q`` and of
``dq``; a ball joint is a unit quaternion ``(x, y, z, w)`` in ``q`` (Pinocchio's order;
MuJoCo's ``qpos`` holds ``(w, x, y, z)``) and its angular velocity in its own frame in
``dq``.
A simulation that goes unstable (NaN or huge accelerations) raises :class:`BodyError`
instead of silently resetting, which is what MuJoCo itself would do.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from motion_graph.bodies import ball_pd as _ball_pd
from motion_graph.bodies import pd_targets as _pd_targets
from motion_graph.bodies.ball_pd import ball_pd
from motion_graph.bodies.base import JointReading
from motion_graph.bodies.mujoco_config import MujocoBodyConfig, load_mujoco_config
from motion_graph.bodies.mujoco_model import MujocoCharacter, build_mujoco_model
from motion_graph.bodies.pd_targets import hinge_targets
from motion_graph.errors import BodyError, FrameNotFoundError, JointNotFoundError
from motion_graph.geometry import FloatArray
from motion_graph.resources import (
    CHARACTERS,
    DEFAULT_CHARACTER,
    character_files,
    character_urdf,
    resource,
)
from motion_graph.robot.model import RobotModel

_BAD_STATE_WARNINGS = (
    int(mujoco.mjtWarning.mjWARN_BADQACC),
    int(mujoco.mjtWarning.mjWARN_BADQVEL),
    int(mujoco.mjtWarning.mjWARN_BADQPOS),
)

MAX_REALTIME_LAG_S = 0.25
"""With ``realtime``, a lag behind the wall clock larger than this [s] is not caught up
(the pacing restarts from now instead of running fast to make up the time)."""


def default_config_path(urdf: str | Path | None = None) -> Path:
    """The shipped config for a URDF: a shipped character's own, else ``mujoco_body.yaml``."""
    if urdf is not None:
        for name in CHARACTERS:
            files = character_files(name)
            if Path(urdf).resolve() == files.urdf.resolve():
                return files.mujoco_config
    return resource("config", "mujoco_body.yaml")


class MujocoBody:
    """A MuJoCo simulation of the character, driven by joint PD targets.

    Args:
        character: The compiled character (from :func:`build_mujoco_model`).
        joint_names: Joint order of every joint vector (e.g. ``RobotModel.joint_names``);
            default: the URDF's order. Must name every joint of the model exactly once.
        realtime: Pace :meth:`advance` to the wall clock.
        realtime_factor: With ``realtime``, simulated seconds per wall-clock second.

    Raises:
        JointNotFoundError: ``joint_names`` names a joint the model does not have.
        BodyError: ``joint_names`` misses or repeats a joint, or a bad pacing factor.
    """

    def __init__(
        self,
        character: MujocoCharacter,
        joint_names: Sequence[str] | None = None,
        *,
        realtime: bool = False,
        realtime_factor: float = 1.0,
    ) -> None:
        self.character = character
        self.model: Any = character.model
        self.data: Any = mujoco.MjData(self.model)
        own = character.joint_names
        names = tuple(own) if joint_names is None else tuple(joint_names)
        index = {n: i for i, n in enumerate(own)}
        for n in names:
            if n not in index:
                raise JointNotFoundError(n, own)
        if len(set(names)) != len(names) or len(names) != len(own):
            missing = sorted(set(own) - set(names))
            raise BodyError(
                f"joint_names must list each of the {len(own)} joints once; "
                f"missing: {missing}, given: {list(names)}"
            )
        order = [index[n] for n in names]
        self._names = names
        ch = character
        qidx: list[int] = []  # qpos index of each entry of q
        vidx: list[int] = []  # qvel index of each entry of dq
        hinge: list[tuple[int, int, int]] = []  # (joint, its q entry, its dq entry)
        ball: list[tuple[int, int, int]] = []  # (joint, its first q entry, first dq entry)
        for j in order:
            qa, da = int(ch.qpos_adr[j]), int(ch.dof_adr[j])
            if ch.ball and ch.ball[j]:
                ball.append((j, len(qidx), len(vidx)))
                qidx += [qa + 1, qa + 2, qa + 3, qa]
                vidx += [da, da + 1, da + 2]
            else:
                hinge.append((j, len(qidx), len(vidx)))
                qidx.append(qa)
                vidx.append(da)
        nq, nv = len(qidx), len(vidx)
        hj = np.array([h[0] for h in hinge], dtype=np.intp)
        self._qidx = np.array(qidx, dtype=np.intp)
        self._vidx = np.array(vidx, dtype=np.intp)
        self._hq = np.array([h[1] for h in hinge], dtype=np.intp)
        self._hv = np.array([h[2] for h in hinge], dtype=np.intp)
        self._aid = ch.actuator_ids[hj] if hinge else np.zeros(0, dtype=np.intp)
        self._hkp, self._hkd = ch.kp[hj], ch.kd[hj]
        self._ball_q = [(b[1], b[1] + 4) for b in ball]
        self.lower: FloatArray = np.full(nq, -1.0)
        """Lower joint limits [rad], in :attr:`joint_names` order (-1 for the quaternions of
        ball joints, whose limits are the IK's swing-twist limits)."""
        self.upper: FloatArray = np.full(nq, 1.0)
        """Upper joint limits [rad] (+1 for quaternions)."""
        self.lower[self._hq], self.upper[self._hq] = ch.lower[hj], ch.upper[hj]
        self.kp: FloatArray = np.zeros(nv)
        """Position gains [N·m/rad], per entry of ``dq``."""
        self.kd: FloatArray = np.zeros(nv)
        """Velocity gains [N·m·s/rad], per entry of ``dq``."""
        self.torque_limit_nm: FloatArray = np.zeros(nv)
        """Motor torque limits [N·m], per entry of ``dq`` (a ball joint's about its axes)."""
        self.kp[self._hv], self.kd[self._hv] = self._hkp, self._hkd
        self.torque_limit_nm[self._hv] = ch.torque_limit_nm[hj]
        for j, _, v in ball:
            self.kp[v : v + 3], self.kd[v : v + 3] = ch.kp[j], ch.kd[j]
            self.torque_limit_nm[v : v + 3] = ch.ball_torque_limit_nm[j]
        #: Per ball joint (qpos adr, dof adr, first actuator), targets, gains, limits.
        self._ball_index = np.array(
            [(ch.qpos_adr[j], ch.dof_adr[j], ch.actuator_ids[j]) for j, _, _ in ball],
            dtype=np.int64,
        ).reshape(-1, 3)
        self._ball_target = np.tile([0.0, 0.0, 0.0, 1.0], (len(ball), 1))
        self._ball_omega = np.zeros((len(ball), 3))
        self._ball_gains = np.array([(ch.kp[j], ch.kd[j]) for j, _, _ in ball]).reshape(-1, 2)
        self._ball_limit = np.array([ch.ball_torque_limit_nm[j] for j, _, _ in ball]).reshape(-1, 3)
        self._ball_v = [(v, v + 3) for _, _, v in ball]
        self.timestep_s: float = float(self.model.opt.timestep)
        """Physics step [s]."""
        if not (realtime_factor > 0.0 and np.isfinite(realtime_factor)):
            raise BodyError(f"realtime_factor must be a positive number, got {realtime_factor}")
        self.realtime = realtime
        self.realtime_factor = float(realtime_factor)
        self._q_target = np.zeros(nq)
        self._dq_target = np.zeros(nv)
        d = self.data
        # Live views of mjData (their memory stays while the data lives): no wrapper per call
        self._qpos, self._qvel, self._ctrl = d.qpos, d.qvel, d.ctrl
        self._warning_stats = tuple(d.warning[w] for w in _BAD_STATE_WARNINGS)
        self._warnings = self._warning_counts()
        self._warning_total = sum(self._warnings)
        self._pace_wall0: float | None = None
        self._pace_sim0 = 0.0
        neutral = np.zeros(nq)
        for a, _ in self._ball_q:
            neutral[a + 3] = 1.0
        # The kernel the steps call, compiled (or loaded from numba's cache) now, not in the
        # first physics step
        (_ball_pd if self._ball_q else _pd_targets).warm_up()
        self.reset(np.clip(neutral, self.lower, self.upper))

    @classmethod
    def from_files(
        cls,
        urdf: str | Path | None = None,
        config: str | Path | MujocoBodyConfig | None = None,
        joint_names: Sequence[str] | None = None,
        *,
        realtime: bool = False,
        realtime_factor: float = 1.0,
    ) -> MujocoBody:
        """Build the body from a URDF and a config file.

        Args:
            urdf: URDF file; default: the package's (hinge) character.
            config: Config file or object; default: :func:`default_config_path` of the URDF.
            joint_names: Joint order of every joint vector; default: the URDF's.
            realtime: Pace :meth:`advance` to the wall clock.
            realtime_factor: Simulated seconds per wall-clock second with ``realtime``.

        Raises:
            ConfigError: The config is invalid (with file and line).
            RobotModelError: The URDF cannot be used.
        """
        if config is None or isinstance(config, (str, Path)):
            cfg = load_mujoco_config(default_config_path(urdf) if config is None else config)
        else:
            cfg = config
        character = build_mujoco_model(character_urdf() if urdf is None else urdf, cfg)
        return cls(character, joint_names, realtime=realtime, realtime_factor=realtime_factor)

    @classmethod
    def for_character(
        cls,
        config: str | Path | MujocoBodyConfig | None = None,
        *,
        realtime: bool = False,
        realtime_factor: float = 1.0,
        character: str = DEFAULT_CHARACTER,
    ) -> MujocoBody:
        """One of the package's characters, with joints in the IK's order.

        Joint vectors are in ``RobotModel.from_urdf(urdf).joint_names`` order (and layout),
        which is what :class:`~motion_graph.engine.MotionEngine` sends, so the body can be
        handed to the runner as it is.

        Args:
            config: Config file or object; default: the character's
                (:func:`~motion_graph.resources.character_files`).
            realtime: Pace :meth:`advance` to the wall clock.
            realtime_factor: Simulated seconds per wall-clock second with ``realtime``.
            character: Which character (:data:`~motion_graph.resources.CHARACTERS`).
        """
        files = character_files(character)
        names = RobotModel.from_urdf(files.urdf).joint_names
        return cls.from_files(
            files.urdf, files.mujoco_config if config is None else config, names,
            realtime=realtime, realtime_factor=realtime_factor,
        )  # fmt: skip

    # ------------------------------------------------------------------ Body interface
    @property
    def joint_names(self) -> tuple[str, ...]:
        """Names of the driven joints, in the order of every joint vector."""
        return self._names

    def reset(self, q: FloatArray) -> None:
        """Jump to posture ``q`` [rad] (clipped to the limits) at rest, and hold it there.

        The simulated time keeps running (it is not set back to zero).
        """
        qc = np.clip(self._checked(q, "q"), self.lower, self.upper)
        self._unit_quaternions(qc)
        d = self.data
        d.qvel[:] = 0.0
        d.qacc[:] = 0.0
        d.qacc_warmstart[:] = 0.0
        d.qfrc_applied[:] = 0.0
        d.qpos[self._qidx] = qc
        self._q_target[:] = qc
        self._dq_target[:] = 0.0
        self._write_ctrl()
        mujoco.mj_forward(self.model, d)
        self._pace_wall0 = None

    def send(self, q_target: FloatArray, dq_target: FloatArray) -> None:
        """Set the PD targets: joint angles [rad] and angular velocities [rad/s].

        Hinge targets outside the joint limits are clipped to them; where the target is at a
        limit, a target velocity pointing further out is dropped, so the PD never pushes a
        joint into its limit. A ball joint's target quaternion is normalised (its limits
        are the IK's).
        """
        qt, dqt = self._q_target, self._dq_target
        if not self._ball_q:  # hinges only: one compiled call (pd_targets)
            q = np.asarray(q_target, dtype=np.float64)
            dq = np.asarray(dq_target, dtype=np.float64)
            if q.shape != qt.shape or dq.shape != dqt.shape or not hinge_targets(
                q, dq, self.lower, self.upper, self.kp, self.kd, qt, dqt, self._ctrl, self._aid
            ):
                self._checked(q_target, "q_target")  # raises, saying what is wrong
                self._checked(dq_target, "dq_target", velocity=True)
            return
        q = self._checked(q_target, "q_target")
        dq = self._checked(dq_target, "dq_target", velocity=True)
        np.clip(q, self.lower, self.upper, out=qt)
        dqt[:] = dq
        if self._ball_q:
            self._unit_quaternions(qt)
            hq, hv = qt[self._hq], dqt[self._hv]
            lo, hi = self.lower[self._hq], self.upper[self._hq]
            hv[(hq <= lo) & (hv < 0.0)] = 0.0
            hv[(hq >= hi) & (hv > 0.0)] = 0.0
            dqt[self._hv] = hv
        elif (qt <= self.lower).any() or (qt >= self.upper).any():
            dqt[(qt <= self.lower) & (dqt < 0.0)] = 0.0
            dqt[(qt >= self.upper) & (dqt > 0.0)] = 0.0
        self._write_ctrl()

    def read(self) -> JointReading:
        """Return the simulated posture, velocities and simulated time [s]."""
        return JointReading(q=self._qpos[self._qidx], dq=self._qvel[self._vidx],
                            t_s=float(self.data.time))

    def advance(self, dt_s: float) -> None:
        """Simulate ``dt_s`` [s]: ``round(dt_s / timestep)`` physics steps, targets held.

        Raises:
            BodyError: ``dt_s`` is negative or not finite, or the simulation went unstable.
        """
        if not (math.isfinite(dt_s) and dt_s >= 0.0):
            raise BodyError(f"advance needs a finite dt_s >= 0, got {dt_s}")
        n = round(dt_s / self.timestep_s)
        if n > 0:
            if self._ball_q:
                self._step_with_ball_pd(n)
            else:
                mujoco.mj_step(self.model, self.data, nstep=n)
            self._check_stable()
        if self.realtime:
            self._pace()

    def close(self) -> None:
        """Free the simulation (the object cannot be used afterwards)."""
        self.data = None
        self.model = None
        self._qpos = self._qvel = self._ctrl = np.zeros(0)
        self._warning_stats = ()

    # ------------------------------------------------------------------ extras
    @property
    def targets(self) -> tuple[FloatArray, FloatArray]:
        """The current PD targets: angles [rad] and velocities [rad/s] (copies)."""
        return self._q_target.copy(), self._dq_target.copy()

    def applied_torque(self) -> FloatArray:
        """Motor torque of the last physics step [N·m]: PD plus gravity compensation, clipped."""
        return np.array(self.data.qfrc_actuator[self._vidx], dtype=np.float64)

    def part_position(self, name: str) -> FloatArray:
        """World position [m] of the link frame ``name`` (a site) at the current posture.

        Raises:
            FrameNotFoundError: No site for that frame; the message lists the sites.
        """
        sid = self.character.site_ids.get(name)
        if sid is None:
            raise FrameNotFoundError(name, self.character.site_ids)
        mujoco.mj_kinematics(self.model, self.data)
        return np.array(self.data.site_xpos[sid], dtype=np.float64)

    def site_positions(self) -> dict[str, FloatArray]:
        """World positions [m] of every site at the current posture, by frame name."""
        mujoco.mj_kinematics(self.model, self.data)
        xpos = self.data.site_xpos
        return {n: np.array(xpos[i], dtype=np.float64) for n, i in self.character.site_ids.items()}

    def set_posture_kinematic(self, q: FloatArray) -> None:
        """Set the posture [rad] without clipping or physics, and update the frames.

        For tests and rendering; velocities and targets are left alone.
        """
        self.data.qpos[self._qidx] = self._checked(q, "q")
        mujoco.mj_kinematics(self.model, self.data)

    # ------------------------------------------------------------------ internals
    def _write_ctrl(self) -> None:
        # A hinge actuator's force is ctrl - kp q - kd dq, see mujoco_model.
        if not self._ball_q:
            ctrl = self.kp * self._q_target
            ctrl += self.kd * self._dq_target
            self.data.ctrl[self._aid] = ctrl
            return
        ctrl = self._hkp * self._q_target[self._hq]
        ctrl += self._hkd * self._dq_target[self._hv]
        self.data.ctrl[self._aid] = ctrl
        for b, ((q0, q1), (v0, v1)) in enumerate(zip(self._ball_q, self._ball_v, strict=True)):
            self._ball_target[b] = self._q_target[q0:q1]
            self._ball_omega[b] = self._dq_target[v0:v1]

    def _step_with_ball_pd(self, n: int) -> None:
        """``n`` physics steps, the ball joints' PD on SO(3) set at each (see ball_pd)."""
        m, d = self.model, self.data
        qpos, qvel, grav, ctrl = d.qpos, d.qvel, d.qfrc_gravcomp, d.ctrl
        args = (self._ball_index, self._ball_target, self._ball_omega, self._ball_gains,
                self._ball_limit, ctrl)  # fmt: skip
        step1, step2 = mujoco.mj_step1, mujoco.mj_step2
        for _ in range(n):
            step1(m, d)
            ball_pd(qpos, qvel, grav, *args)
            step2(m, d)

    def _unit_quaternions(self, q: FloatArray) -> None:
        for q0, q1 in self._ball_q:
            n = float(np.linalg.norm(q[q0:q1]))
            if not n > 1e-9:
                raise BodyError(f"the quaternion at q[{q0}:{q1}] is zero; command refused")
            q[q0:q1] /= n

    def _checked(self, v: FloatArray, what: str, velocity: bool = False) -> FloatArray:
        a = np.asarray(v, dtype=np.float64)
        shape = self._dq_target.shape if velocity else self._q_target.shape
        if a.shape != shape:
            raise BodyError(f"{what} must have shape {shape}, got {a.shape}")
        if not np.isfinite(a).all():
            raise BodyError(f"{what} contains NaN or inf; command refused")
        return a

    def _warning_counts(self) -> tuple[int, ...]:
        return tuple(int(w.number) for w in self._warning_stats)

    def _check_stable(self) -> None:
        """Raise when MuJoCo flagged a bad state since the last check.

        MuJoCo checks ``qpos``, ``qvel`` and ``qacc`` for NaN and huge values at every step,
        counts a warning and resets the state: the counters (live views of ``mjData``) say
        it all, three attribute reads instead of scanning the state.
        """
        stats = self._warning_stats
        total = stats[0].number + stats[1].number + stats[2].number
        if total == self._warning_total:
            return
        before, counts = self._warnings, self._warning_counts()
        self._warnings = counts
        self._warning_total = total
        d = self.data
        # MuJoCo counts each warning; on a bad acceleration it also resets the state itself.
        names = [
            mujoco.mjtWarning(w).name
            for w, now, was in zip(_BAD_STATE_WARNINGS, counts, before, strict=True)
            if now != was
        ]
        raise BodyError(
            f"the MuJoCo simulation went unstable near t = {d.time:.4f} s "
            f"({', '.join(names) or 'non-finite state'}): accelerations or velocities became "
            "NaN or huge. Lower the PD gains or the physics timestep_s in the config, or "
            "check the commands."
        )

    def _pace(self) -> None:
        now = time.perf_counter()
        sim = float(self.data.time)
        if self._pace_wall0 is None:
            self._pace_wall0, self._pace_sim0 = now, sim
            return
        due = self._pace_wall0 + (sim - self._pace_sim0) / self.realtime_factor
        lag = now - due
        if lag > MAX_REALTIME_LAG_S:
            self._pace_wall0, self._pace_sim0 = now, sim
        elif lag < 0.0:
            time.sleep(-lag)

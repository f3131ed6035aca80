"""The body-aware IK on the MuJoCo character (issue 15's Done-when cases).

- ``greet_and_match`` with a person who offers a hand, moves it across and lets it drop:
  the closest distance between two links not joined by one joint, measured with MuJoCo's
  own geometry (not the IK's capsules), stays above 1 cm through the whole run.
- The gaze-jump case (a hand appears low on the right: the character leans to look and
  reach): no joint's motor sits at its effort limit for more than 5 % of the ticks.
- Holding the right forearm still for 2 s (a stiff spring to where it was grabbed): the
  controller follows the held arm (re-seeds), the command does not jump when it is let go,
  and the hand resumes its task.

The first two are the figures of ``motion-graph bench --only body``
(:mod:`motion_graph.bench.body_aware`).
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import mujoco
import numpy as np
import pytest

from motion_graph.bench import body_aware
from motion_graph.bodies.mujoco_body import MujocoBody
from motion_graph.control import BehaviorController
from motion_graph.demo.runner import RunLog, load_character, run_behavior
from motion_graph.resources import behavior_file

HOLD_S = (9.0, 11.0)
"""When the right forearm is held (the hand is matching the person's then) [s]."""
RUN_S = 13.0



def test_greet_and_match_keeps_non_adjacent_links_a_centimetre_apart() -> None:
    assert body_aware.self_collision_min_mm(20.0) > 10.0


def test_no_joint_sits_at_its_effort_limit_in_the_gaze_jump() -> None:
    assert body_aware.effort_saturated_fraction() <= 0.05


class _Hold:
    """A stiff spring-damper (force and torque) pulling a body to its pose when grabbed.

    Applied at every physics step (MuJoCo's control callback), as a hand holding the link.
    """

    K, C, K_ROT, C_ROT = 1e4, 100.0, 50.0, 1.0  # N/m, N·s/m, N·m/rad, N·m·s/rad

    def __init__(self, model: Any, link: str, t0: float, t1: float) -> None:
        self.bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, link)
        self.t0, self.t1 = t0, t1
        self.p: np.ndarray | None = None
        self.quat = np.zeros(4)
        self.moved_m = 0.0

    def __call__(self, model: Any, data: Any) -> None:
        b = self.bid
        data.xfrc_applied[b] = 0.0
        if not self.t0 <= data.time < self.t1:
            return
        if self.p is None:
            self.p, self.quat = data.xipos[b].copy(), data.xquat[b].copy()
        self.moved_m = max(self.moved_m, float(np.linalg.norm(data.xipos[b] - self.p)))
        vel = np.zeros(6)  # (angular, linear), world axes
        mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_BODY, b, vel, 0)
        conj, turn, rot = np.zeros(4), np.zeros(4), np.zeros(3)
        mujoco.mju_negQuat(conj, data.xquat[b])
        mujoco.mju_mulQuat(turn, self.quat, conj)
        mujoco.mju_quat2Vel(rot, turn, 1.0)
        data.xfrc_applied[b, :3] = self.K * (self.p - data.xipos[b]) - self.C * vel[3:]
        data.xfrc_applied[b, 3:] = self.K_ROT * rot - self.C_ROT * vel[:3]


@pytest.fixture
def control_callback() -> Iterator[None]:
    """MuJoCo's control callback is global: unset it whatever the test does."""
    yield
    mujoco.set_mjcb_control(None)


def _greet(hold: _Hold | None, body: MujocoBody) -> tuple[RunLog, np.ndarray, np.ndarray]:
    """The greet_and_match run (the person offers a hand at 8.5 s), the forearm held or not.

    Returns:
        The log, and per tick the controller's re-seed count and whether some motor sat at
        its effort limit.
    """
    robot, pm = load_character()
    mujoco.set_mjcb_control(hold)
    controllers: list[BehaviorController] = []
    reseeds: list[int] = []
    saturated: list[bool] = []
    limit = body.torque_limit_nm

    def tick(_t: float) -> None:
        reseeds.append(controllers[0].reseeds)
        saturated.append(bool(np.any(np.abs(body.applied_torque()) >= 0.999 * limit)))

    log = run_behavior(behavior_file("greet_and_match"), person=body_aware.greet_person(),
                       duration_s=RUN_S, body=body, rate_hz=200.0, robot=robot, part_map=pm,
                       on_tick=tick, actions=[(0.0, controllers.append)])
    mujoco.set_mjcb_control(None)
    return log, np.array(reseeds), np.array(saturated)


def test_a_held_forearm_is_followed_and_the_hand_resumes_when_let_go(
    control_callback: None,
) -> None:
    """Holding the right forearm still for 2 s while the hand matches the person's: the
    controller re-seeds from the held arm instead of pushing against it; when it is let go
    the command does not jump (it stays within the re-seed threshold of the body and within
    the joints' speed limits, no motor saturates), and from a second after the release the
    hand is as close to its target as in a run without the hold."""
    robot, _ = load_character()
    free, _, _ = _greet(None, MujocoBody.for_character())
    body = MujocoBody.for_character()
    hold = _Hold(body.model, "r_forearm", *HOLD_S)
    held, reseeds, saturated = _greet(hold, body)
    t = held.t
    t0, t1 = HOLD_S
    during = (t >= t0) & (t < t1)
    after = (t >= t1) & (t < t1 + 1.0)
    assert hold.moved_m < 0.03  # the forearm was held
    assert reseeds[during][-1] > reseeds[during][0]  # the controller followed it
    assert reseeds[after][-1] == reseeds[after][0]  # and needed no re-seed after the release
    gap = np.abs(held.q_cmd - held.q_meas).max(axis=1)
    assert gap[after].max() < 0.1  # ControllerSettings.reseed_rad: the command is at the body
    dt = 1.0 / held.rate_hz
    steps = np.abs(np.diff(held.q_cmd, axis=0))
    assert np.all(steps[after[1:]] <= np.asarray(robot.velocity_limit) * dt * (1 + 1e-6))
    assert not saturated[(t >= t1) & (t < t1 + 0.3)].any()
    resumed = (t >= t1 + 1.0) & (t < RUN_S - 0.5)
    err_held = np.linalg.norm(held.measured["right_hand"] - held.target["right_hand"], axis=1)
    err_free = np.linalg.norm(free.measured["right_hand"] - free.target["right_hand"], axis=1)
    assert np.abs(err_held[resumed] - err_free[resumed]).max() < 0.01

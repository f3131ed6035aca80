"""The kernels compiled ahead of time (motion_graph/aot.py) against the just-in-time ones.

The IK step (on the hinge and on the ball character), the ball joints' quaternion
normalisation and the MuJoCo body's two kernels (PD on SO(3), hinge targets).

Both are numba's compilation of the same function; the ahead-of-time one targets a generic
CPU, so summation order and instruction choice may differ in the last bits. Every call of a
seeded tracking sequence (limits, warm starts, damping, clipping) is made with both; the
status, the frozen joints and the damping must be identical, the outputs equal to round-off.
A fresh process with the build present must run it without importing numba.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from motion_graph import aot, jit
from motion_graph.ik import IkSettings, IkSolver, kernel
from motion_graph.robot import PartMap, RobotModel

ROOT = Path(__file__).resolve().parents[1]
_REQUIRED = bool(os.environ.get("MOTION_GRAPH_REQUIRE_ALL"))

if jit.MODE != "jit" and not _REQUIRED:
    pytest.skip(f"compares with numba's just-in-time kernel; this process runs {jit.MODE!r}",
                allow_module_level=True)


@pytest.fixture(scope="module")
def built() -> Any:
    module = aot.load()
    if module is None:
        if _REQUIRED:
            pytest.fail("no ahead-of-time IK step: run python -m motion_graph.aot_build")
        pytest.skip("no ahead-of-time IK step built (python -m motion_graph.aot_build)")
    return module


@pytest.fixture(scope="module")
def ahead(built: Any) -> Any:
    return built.ik_step


def _checked_both(jit_step: Any, ahead: Any, calls: list[int]) -> Any:
    """A step that runs both kernels on copies and holds their results equal."""

    def both(*args: Any) -> int:
        copies = [a.copy(order="K") if isinstance(a, np.ndarray) else a for a in args]
        status = jit_step(*args)
        status_aot = ahead(*copies)
        assert status_aot == status
        for mine, theirs in zip(copies, args, strict=True):  # frozen, out, extra: outputs
            if isinstance(mine, np.ndarray) and mine.dtype == np.bool_:
                assert np.array_equal(mine, theirs)
            elif isinstance(mine, np.ndarray):
                np.testing.assert_allclose(mine, theirs, rtol=1e-12, atol=1e-14)
        calls[0] += 1
        return int(status)

    return both


def test_ahead_of_time_step_equals_the_just_in_time_one(
    robot: RobotModel, part_map: PartMap, ahead: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    calls = [0]
    monkeypatch.setattr(kernel, "ik_step", _checked_both(kernel.ik_step, ahead, calls))
    solver = IkSolver(robot, part_map, IkSettings(compiled=True))
    rng = np.random.default_rng(20191)
    lower, upper = np.array(robot.lower), np.array(robot.upper)
    frozen_seen = 0
    for trial in range(30):
        q = robot.random_q(rng)
        if trial % 3 == 1:  # joints exactly at their limits
            at = rng.random(robot.nq) < 0.4
            q[at] = np.where(rng.random(at.sum()) < 0.5, lower[at], upper[at])
        goal = robot.random_q(rng)
        far = 2.0 if trial % 3 == 0 else 1.0  # out of reach: error damping
        solver.targets.clear()
        solver.set_target("right_hand", robot.frame_pose(goal, "r_hand")[0] * far)
        solver.set_target("left_hand", robot.frame_pose(goal, "l_hand")[0] * far)
        solver.set_target("gaze", robot.frame_pose(goal, "head")[0] + [1.0, 0.0, 0.0])
        for _ in range(30):
            q, _ = solver.step(q, dt_s=0.01 if trial % 2 else 0.005)
            frozen_seen += bool(solver.last_frozen)
    assert calls[0] >= 900 and frozen_seen > 0


def test_every_exported_kernel_equals_the_just_in_time_one(
    robot: RobotModel, part_map: PartMap, ahead: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The forward kinematics, task rows and pair rows of the build (motion_graph.aot.EXPORTS),
    called with the solver's own arrays over a seeded tracking run, against numba's."""
    from motion_graph.ik import collision, forward, tasks

    module = aot.load()
    assert module is not None
    assert set(aot.EXPORTS) <= set(dir(module))
    calls: dict[str, int] = {}

    def both(name: str, jit_fn: Any) -> Any:
        def run(*args: Any) -> Any:
            copies = [a.copy(order="K") if isinstance(a, np.ndarray) else a for a in args]
            got = jit_fn(*args)
            theirs = getattr(module, name)(*copies)
            if got is not None:
                np.testing.assert_allclose(theirs, got, rtol=1e-12, atol=1e-14)
            for mine, ref in zip(copies, args, strict=True):
                if isinstance(mine, np.ndarray):
                    np.testing.assert_allclose(mine, ref, rtol=1e-12, atol=1e-14)
            calls[name] = calls.get(name, 0) + 1
            return got
        return run

    for mod, name in ((forward, "joint_poses"), (forward, "frame_poses"), (tasks, "task_rows")):
        monkeypatch.setattr(mod, name, both(name, getattr(mod, name)))
    from motion_graph.ik import kinematics, workspace

    monkeypatch.setattr(kinematics, "joint_poses", forward.joint_poses)
    monkeypatch.setattr(kinematics, "frame_poses", forward.frame_poses)
    monkeypatch.setattr(workspace, "task_rows", tasks.task_rows)
    solver = IkSolver(robot, part_map, IkSettings(compiled=True))
    rng = np.random.default_rng(20192)
    q = robot.random_q(rng)
    goal = robot.random_q(rng)
    solver.set_target("right_hand", robot.frame_pose(goal, "r_hand")[0])
    for _ in range(20):
        q, _ = solver.step(q, dt_s=0.01)
        solver.task_jacobian(q)
    w = solver._work
    cm = w.collision
    n = robot.nv
    jc, bc = np.empty((cm.n_pairs, n)), np.empty(cm.n_pairs)
    cand, dist = np.empty(cm.n_pairs, dtype=np.int64), np.empty(cm.n_pairs)
    both("pair_rows", collision.pair_rows)(w.kin.joint_poses, w.kin.jacobians, cm.joints, cm.geo,
                                           cm.support, cm.pairs, w.par, jc, bc, cand, dist)
    assert calls["joint_poses"] >= 20 and calls["frame_poses"] >= 20
    assert calls["task_rows"] >= 20 and calls["pair_rows"] == 1


def test_a_process_with_the_build_never_imports_numba(ahead: Any) -> None:
    code = ("import sys; from motion_graph.control import BehaviorController; "
            "c = BehaviorController.from_files('greet_and_match'); "
            "[c.engine.tick(0.01 * k, 0.01) for k in range(1, 20)]; "
            "from motion_graph import jit; "
            "print(jit.MODE, 'numba' in sys.modules, 'llvmlite' in sys.modules)")
    env = dict(os.environ, MOTION_GRAPH_KERNEL="auto")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=env, cwd=ROOT, timeout=120, check=True)
    assert out.stdout.split() == ["aot", "False", "False"], out.stdout + out.stderr


def test_ahead_of_time_step_equals_the_just_in_time_one_on_the_ball_character(
    ahead: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    robot = RobotModel.from_urdf(ROOT / "urdf" / "ball_character.urdf", base_position=(0, 0, 0.95))
    part_map = PartMap.load(ROOT / "config" / "part_maps" / "ball_character.yaml", robot)
    assert robot.layout.has_balls
    calls = [0]
    monkeypatch.setattr(kernel, "ik_step", _checked_both(kernel.ik_step, ahead, calls))
    solver = IkSolver(robot, part_map, IkSettings(compiled=True))
    rng = np.random.default_rng(20192)
    frozen_seen = 0
    for trial in range(20):
        q = robot.random_q(rng)
        goal = robot.random_q(rng)
        far = 2.0 if trial % 3 == 0 else 1.0  # out of reach: error damping, limits
        solver.targets.clear()
        solver.set_target("right_hand", robot.frame_pose(goal, "r_hand")[0] * far)
        solver.set_target("left_hand", robot.frame_pose(goal, "l_hand")[0] * far)
        p, rot = robot.frame_pose(goal, "gaze")
        solver.set_target("gaze", p + rot[:, 0])
        for _ in range(30):
            q, _ = solver.step(q, dt_s=0.01 if trial % 2 else 0.005)
            frozen_seen += bool(solver.last_frozen)
    assert calls[0] == 600 and frozen_seen > 0


def test_ahead_of_time_helpers_equal_the_just_in_time_ones(built: Any) -> None:
    from motion_graph.bodies import ball_pd, pd_targets
    from motion_graph.ik import manifold

    rng = np.random.default_rng(7)
    # the ball joints' quaternions scaled to unit length
    balls = np.array([[0, 0, 0, 1, 2], [5, 3, 0, 1, 2]], dtype=np.int64)
    q = rng.normal(size=10)
    np.testing.assert_allclose(built.unit_balls(q, balls), manifold.unit_balls(q, balls),
                               rtol=1e-15, atol=0.0)
    # PD on SO(3): two ball joints, random postures, velocities, targets, clipping
    for _ in range(50):
        qpos = rng.normal(size=9)
        qpos[1:5] /= np.linalg.norm(qpos[1:5])
        qpos[5:9] /= np.linalg.norm(qpos[5:9])
        qvel, grav = rng.normal(size=6), rng.normal(size=6)
        index = np.array([[1, 0, 0], [5, 3, 3]], dtype=np.int64)
        target = rng.normal(size=(2, 4))
        target /= np.linalg.norm(target, axis=1, keepdims=True)
        omega, gains = rng.normal(size=(2, 3)), rng.uniform(0.5, 20.0, size=(2, 2))
        limit = rng.uniform(0.5, 5.0, size=(2, 3))
        args = (qpos, qvel, grav, index, target, omega, gains, limit)
        ctrl_jit, ctrl_aot = np.zeros(6), np.zeros(6)
        ball_pd.ball_pd(*args, ctrl_jit)
        built.ball_pd(*args, ctrl_aot)
        np.testing.assert_allclose(ctrl_aot, ctrl_jit, rtol=1e-12, atol=1e-14)
    # hinge targets: clipped into the limits, velocities out of a limit dropped
    n = 6
    lower, upper = -np.ones(n), np.ones(n)
    kp, kd = rng.uniform(1, 10, n), rng.uniform(0.1, 1, n)
    aid = np.array([5, 4, 3, 2, 1, 0], dtype=np.intp)
    for bad in (False, True):
        qc, dqc = 2.0 * rng.normal(size=n), rng.normal(size=n)
        if bad:
            qc[2] = np.nan
        outs = []
        for fn in (pd_targets.hinge_targets, built.hinge_targets):
            qt, dqt, ctrl = np.zeros(n), np.zeros(n), np.zeros(n)
            ok = fn(qc, dqc, lower, upper, kp, kd, qt, dqt, ctrl, aid)
            outs.append((bool(ok), qt, dqt, ctrl))
        assert outs[0][0] == outs[1][0] == (not bad)
        for a, b in zip(outs[0][1:], outs[1][1:], strict=True):
            np.testing.assert_array_equal(a, b)


def test_the_ball_body_with_the_build_runs_its_pd_without_numba(built: Any) -> None:
    code = ("import sys; import numpy as np; "
            "from motion_graph.bodies.mujoco_body import MujocoBody; "
            "from motion_graph.bodies import ball_pd, pd_targets; "
            "b = MujocoBody.for_character(character='ball'); "
            "b.send(b.read().q, np.zeros(b.read().dq.shape)); b.advance(0.01); "
            "h = MujocoBody.for_character(character='hinge'); "
            "h.send(h.read().q, np.zeros(h.read().dq.shape)); h.advance(0.01); "
            "from motion_graph import jit; "
            "print(jit.MODE, 'numba' in sys.modules, type(ball_pd.ball_pd).__name__, "
            "type(pd_targets.hinge_targets).__name__)")
    env = dict(os.environ, MOTION_GRAPH_KERNEL="auto")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=env, cwd=ROOT, timeout=120, check=True)
    assert out.stdout.split() == ["aot", "False", "builtin_function_or_method",
                                  "builtin_function_or_method"], out.stdout + out.stderr

"""Benchmark: our IK against pink (``pin-pink``, QP-based differential IK with daqp).

Same problem for both (see :func:`motion_graph.bench.core.ik_problem`): the character's
model (with its mount), the 20 seeded reachable target sets for ``right_hand``,
``left_hand`` and ``head`` (positions only), the same start posture (the model's neutral
posture), the same convergence criterion (every position error <= 1 mm) and the same
iteration budget (:data:`MAX_ITERS` steps, one attempt: no restarts for either).

pink settings (``docs/benchmarks.md``): one :class:`pink.tasks.FrameTask` per part with
``position_cost=1``, ``orientation_cost=0``, ``gain=1`` (a full Gauss-Newton step per
iteration, like our offline solve with ``dt = 1 / position_gain``); a
:class:`pink.tasks.PostureTask` toward the part map's rest posture with cost
:data:`POSTURE_COST`; :class:`pink.limits.ConfigurationLimit` and
:class:`pink.limits.VelocityLimit` (the URDF limits, as our solver uses); QP solver daqp;
``dt = 1 / position_gain`` for both. Proxsuite is not used (wrong infeasibility verdicts on
this problem, see the project notes).

With the collision pairs on (``ik_speedup_vs_pink_collision``): pink also gets
:class:`pink.barriers.SelfCollisionBarrier` over the same link pairs our solver keeps apart
(:attr:`IkSolver.collision_pairs`), on the URDF's own collision geometry (coal distances),
``d_min`` our :attr:`IkSettings.collision_margin_m`; our solver runs as in the plain
comparison, where its collision pairs are on by default.

pink is a benchmark-only dependency (``requirements-dev.txt``); without it the benchmark
reports ``pink_available: false`` and why, instead of failing.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from motion_graph.bench import core

MAX_ITERS = 200
"""Most IK steps per solve, for both solvers [iterations]."""
TOL_M = 1e-3
"""Convergence: every position task error at most this [m]."""
POSTURE_COST = 1e-3
"""pink posture task cost (toward the rest posture); small, like our null-space pull."""
SOLVER = "daqp"

Results = dict[str, object]


def pink_missing() -> str | None:
    """Why pink cannot run here (None when ``pink`` and ``daqp`` import)."""
    try:
        import daqp  # noqa: F401
        import pink  # noqa: F401
    except ImportError as exc:
        return f"{exc}; install the benchmark extras: pip install -r requirements-dev.txt"
    return None


class _PinkIk:
    """pink set up for the benchmark problem (tasks, limits), solving from a start posture."""

    def __init__(self, collision: bool = False) -> None:
        # optional benchmark dependency (pink, daqp)
        import pink
        from pink.barriers import SelfCollisionBarrier
        from pink.limits import ConfigurationLimit, VelocityLimit
        from pink.tasks import FrameTask, PostureTask

        self._pink = pink
        solver, _, _ = core.ik_problem()
        self.solver = solver
        robot, part_map = solver.robot, solver.part_map
        self.model = robot.model
        self.data = robot.model.createData()
        self.frames = [part_map.parts[p].frame for p in core.IK_PARTS]
        self.tasks = [
            FrameTask(f, position_cost=1.0, orientation_cost=0.0, gain=1.0) for f in self.frames
        ]
        self.posture = PostureTask(cost=POSTURE_COST)
        self.posture.set_target(np.array(part_map.rest_q))
        self.limits = [ConfigurationLimit(self.model), VelocityLimit(self.model)]
        self.dt = 1.0 / solver.settings.position_gain
        pin = __import__("pinocchio")
        self._se3 = pin.SE3
        self.geometry: Any = None
        self.barriers: list[Any] = []
        if collision:
            self.geometry = _collision_geometry(robot.model, robot.urdf_xml, solver.collision_pairs)
            n_pairs = len(self.geometry.collisionPairs)
            self.barriers = [SelfCollisionBarrier(n_collision_pairs=n_pairs,
                                                  d_min=solver.settings.collision_margin_m)]

    def _configuration(self, q: np.ndarray) -> Any:
        if self.geometry is None:
            return self._pink.Configuration(self.model, self.data, q.copy())
        pin = __import__("pinocchio")
        return self._pink.Configuration(self.model, self.data, q.copy(),
                                        collision_model=self.geometry,
                                        collision_data=pin.GeometryData(self.geometry))

    def set_targets(self, pts: np.ndarray) -> None:
        """Position targets [m] (3, 3) of the three parts (orientation cost is zero)."""
        for task, p in zip(self.tasks, pts, strict=True):
            task.set_target(self._se3(np.eye(3), np.asarray(p, dtype=float)))

    def _error_m(self, configuration: Any, pts: np.ndarray) -> float:
        worst = 0.0
        for frame, p in zip(self.frames, pts, strict=True):
            x = configuration.get_transform_frame_to_world(frame).translation
            worst = max(worst, float(np.linalg.norm(x - p)))
        return worst

    def step(self, configuration: Any) -> None:
        """One pink iteration: solve the QP, integrate the velocity over ``dt``."""
        v = self._pink.solve_ik(
            configuration,
            [*self.tasks, self.posture],
            self.dt,
            solver=SOLVER,
            limits=self.limits,
            barriers=self.barriers or None,
            safety_break=False,
        )
        configuration.integrate_inplace(v, self.dt)

    def solve(self, q0: np.ndarray, pts: np.ndarray) -> tuple[float, bool]:
        """Iterate from ``q0`` until every error <= :data:`TOL_M`; (time [ms], success)."""
        self.set_targets(pts)
        c0 = time.perf_counter()
        configuration = self._configuration(q0)
        ok = self._error_m(configuration, pts) <= TOL_M
        it = 0
        while not ok and it < MAX_ITERS:
            try:
                self.step(configuration)
            except self._pink.exceptions.NoSolutionFound:  # an infeasible QP: a failure
                break
            it += 1
            ok = self._error_m(configuration, pts) <= TOL_M
        return (time.perf_counter() - c0) * 1e3, ok


def _collision_geometry(model: Any, urdf_xml: str | None,
                        link_pairs: tuple[tuple[str, str], ...]) -> Any:
    """The URDF's collision geometry with a pair for every geometry of each link pair."""
    import pinocchio as pin

    if urdf_xml is None:
        raise ValueError("the pink collision comparison needs the robot's URDF")
    gm = pin.buildGeomFromUrdfString(model, urdf_xml, pin.COLLISION)
    by_link: dict[str, list[int]] = {}
    for i, go in enumerate(gm.geometryObjects):
        by_link.setdefault(model.frames[go.parentFrame].name, []).append(i)
    for a, b in link_pairs:
        for ga in by_link.get(a, []):
            for gb in by_link.get(b, []):
                gm.addCollisionPair(pin.CollisionPair(ga, gb))
    return gm


def pink_step_us(ik: _PinkIk, repeats: int) -> np.ndarray:
    """Wall time of one pink iteration [µs] at varied seeded postures (as ``ik_step_us``)."""
    _, _, targets = core.ik_problem()
    rng = np.random.default_rng(core.SEED + 1)
    qs = [ik.solver.robot.random_q(rng) for _ in range(50)]
    out = np.empty(repeats)
    for i in range(repeats):
        ik.set_targets(targets[i % len(targets)])
        configuration = ik._configuration(qs[i % len(qs)])
        c0 = time.perf_counter()
        ik.step(configuration)
        out[i] = (time.perf_counter() - c0) * 1e6
    return out


def ours_solves() -> tuple[np.ndarray, np.ndarray]:
    """Our solves with pink's budget: one attempt of :data:`MAX_ITERS` steps; ms, success."""
    solver, q0, targets = core.ik_problem()
    ms = np.empty(len(targets))
    ok = np.zeros(len(targets), dtype=bool)
    for i, pts in enumerate(targets):
        core.set_ik_targets(solver, pts)
        c0 = time.perf_counter()
        res = solver.solve(q0, tol_m=TOL_M, max_iters=MAX_ITERS, restarts=0)
        ms[i] = (time.perf_counter() - c0) * 1e3
        ok[i] = res.success
    return ms, ok


def pink_results(quick: bool) -> Results:
    """The ``pink`` benchmark keys (see docs/benchmarks.md)."""
    why = pink_missing()
    if why is not None:
        return {"pink_available": False, "pink_unavailable_reason": why}
    ik = _PinkIk()
    _, q0, targets = core.ik_problem()
    reps = 2 if quick else 3
    steps = [float(np.median(pink_step_us(ik, 100 if quick else 400))) for _ in range(reps)]
    pink_ms, pink_ok, our_ms, our_ok, speedup = [], [], [], [], []
    for _ in range(reps):
        ms = np.empty(len(targets))
        ok = np.zeros(len(targets), dtype=bool)
        for i, pts in enumerate(targets):
            ms[i], ok[i] = ik.solve(q0, pts)
        o_ms, o_ok = ours_solves()
        pink_ms.append(float(np.median(ms)))
        pink_ok.append(float(np.mean(ok)))
        our_ms.append(float(np.median(o_ms)))
        our_ok.append(float(np.mean(o_ok)))
        both = ok & o_ok  # time to converge, on the sets both solved
        if np.any(both):
            speedup.append(float(np.median(ms[both]) / np.median(o_ms[both])))
    col = _PinkIk(collision=True)
    col_steps = [float(np.median(pink_step_us(col, 100 if quick else 400)))]
    col_ms = np.empty(len(targets))
    col_ok = np.zeros(len(targets), dtype=bool)
    for i, pts in enumerate(targets):
        col_ms[i], col_ok[i] = col.solve(q0, pts)
    o_ms, o_ok = ours_solves()
    both = col_ok & o_ok
    return {
        "pink_collision_pairs": len(col.geometry.collisionPairs),
        "pink_collision_step_us_median": float(np.median(col_steps)),
        "pink_collision_solve_ms_median": float(np.median(col_ms)),
        "pink_collision_success_rate": float(np.mean(col_ok)),
        "ik_speedup_vs_pink_collision": (float(np.median(col_ms[both]) / np.median(o_ms[both]))
                                         if np.any(both) else float("nan")),
        "pink_available": True,
        "pink_step_us_median": float(np.median(steps)),
        "pink_solve_ms_median": float(np.median(pink_ms)),
        "pink_success_rate": float(min(pink_ok)),
        "pink_ours_solve_ms_median": float(np.median(our_ms)),
        "pink_ours_success_rate": float(min(our_ok)),
        "ik_speedup_vs_pink": float(np.median(speedup)) if speedup else float("nan"),
    }

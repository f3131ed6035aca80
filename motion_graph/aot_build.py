"""Build the ahead-of-time kernels: the IK step and the MuJoCo body's (:mod:`motion_graph.aot`).

``python -m motion_graph.aot_build`` compiles them.

A module of its own above ``ik`` and ``bodies`` (scripts/layers.py), since it exports
kernels of both.

This runs numba (``numba.pycc``) with the just-in-time kernel, so run it in a process of its
own; it is what ``./dev setup`` runs after compiling the just-in-time cache. ``--force``
builds again although the current build exists.
"""

from __future__ import annotations

import os
import sys
import sysconfig
from pathlib import Path
from typing import Any

from numba.pycc.cc import CC

from motion_graph import jit
from motion_graph.aot import (
    BALL_PD_SIGNATURE,
    HINGE_TARGETS_SIGNATURE,
    MODULE,
    SIGNATURE,
    UNIT_BALLS_SIGNATURE,
    cache_dirs,
    file_name,
    find,
)
from motion_graph.bodies import ball_pd, pd_targets
from motion_graph.ik import kernel, manifold


def build(verbose: bool = False) -> Path:
    """Compile the step into the first writable cache folder; the file written.

    The result is written under a temporary name and renamed, so a reader never sees a
    half-written file; builds of older sources in that folder are removed.

    Raises:
        RuntimeError: This process does not run numba's just-in-time kernel.
        OSError: No cache folder is writable.
    """
    if jit.MODE != "jit":
        raise RuntimeError("building the ahead-of-time IK step needs numba's just-in-time "
                           f"kernel, but this process runs {jit.MODE!r}: run it with "
                           f"{jit.KERNEL_ENV}=jit")
    step: Any = kernel.ik_step
    unit: Any = manifold.unit_balls
    pd: Any = ball_pd.ball_pd
    targets: Any = pd_targets.hinge_targets

    def ik_step_entry(q: Any, kin_h: Any, jac: Any, tp: Any, tv: Any, rot_err: Any, tw: Any,
                      tasks: Any, mask: Any, triads: Any, vec: Any, par: Any, frozen: Any,
                      out_q: Any, out_dq: Any, extra: Any, dt: Any, qcol: Any, balls: Any,
                      ball_lim: Any, rest_quat: Any) -> Any:
        return step(q, kin_h, jac, tp, tv, rot_err, tw, tasks, mask, triads, vec, par,
                    frozen, out_q, out_dq, extra, dt, qcol, balls, ball_lim, rest_quat)

    def unit_balls_entry(q: Any, balls: Any) -> Any:
        return unit(q, balls)

    def ball_pd_entry(qpos: Any, qvel: Any, gravcomp: Any, index: Any, target: Any,
                      omega: Any, gains: Any, limit: Any, ctrl: Any) -> None:
        pd(qpos, qvel, gravcomp, index, target, omega, gains, limit, ctrl)

    def hinge_targets_entry(q: Any, dq: Any, lower: Any, upper: Any, kp: Any, kd: Any,
                            q_target: Any, dq_target: Any, ctrl: Any, actuators: Any) -> Any:
        return targets(q, dq, lower, upper, kp, kd, q_target, dq_target, ctrl, actuators)

    errors = []
    suffix = sysconfig.get_config_var("EXT_SUFFIX") or ".so"
    for d in cache_dirs():
        try:
            d.mkdir(parents=True, exist_ok=True)
            cc = CC(MODULE)
            cc.output_dir = str(d)
            cc.output_file = f"{MODULE}_build_{os.getpid()}{suffix}"
            cc.verbose = verbose
            cc.export("ik_step", SIGNATURE)(ik_step_entry)
            cc.export("unit_balls", UNIT_BALLS_SIGNATURE)(unit_balls_entry)
            cc.export("ball_pd", BALL_PD_SIGNATURE)(ball_pd_entry)
            cc.export("hinge_targets", HINGE_TARGETS_SIGNATURE)(hinge_targets_entry)
            cc.compile()
            target = d / file_name()
            os.replace(d / cc.output_file, target)
            for stale in d.glob(f"ik_step_aot_*{suffix}"):  # builds of older sources
                if stale != target:
                    stale.unlink(missing_ok=True)
            return target
        except OSError as exc:
            errors.append(f"{d}: {exc}")
    raise OSError("no writable cache folder for the compiled IK step: " + "; ".join(errors))


def main(argv: list[str] | None = None) -> int:
    """Build the step unless the build for the current sources exists (``--force``: anyway)."""
    args = sys.argv[1:] if argv is None else argv
    existing = find()
    if existing is not None and "--force" not in args:
        print(f"compiled IK step up to date: {existing}")
        return 0
    print("building the compiled IK step (numba.pycc, about a minute on 2 cores) ...",
          flush=True)
    print(f"compiled IK step built: {build(verbose='--verbose' in args)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

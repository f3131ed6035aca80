"""Build the ahead-of-time IK step (:mod:`motion_graph.aot`).

``python -m motion_graph.ik.aot_build`` compiles it.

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
from motion_graph.aot import MODULE, SIGNATURE, cache_dirs, file_name, find
from motion_graph.ik import kernel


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

    def ik_step_entry(q: Any, kin_h: Any, jac: Any, tp: Any, tv: Any, rot_err: Any, tw: Any,
                      tasks: Any, mask: Any, triads: Any, vec: Any, par: Any, frozen: Any,
                      out_q: Any, out_dq: Any, extra: Any, dt: Any, qcol: Any, balls: Any,
                      ball_lim: Any, rest_quat: Any) -> Any:
        return step(q, kin_h, jac, tp, tv, rot_err, tw, tasks, mask, triads, vec, par,
                    frozen, out_q, out_dq, extra, dt, qcol, balls, ball_lim, rest_quat)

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

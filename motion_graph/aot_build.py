"""Build the ahead-of-time kernels: the IK step and the MuJoCo body's (:mod:`motion_graph.aot`).

``python -m motion_graph.aot_build`` compiles them.

A module of its own above ``ik`` and ``bodies`` (scripts/layers.py), since it exports
kernels of both (named in :data:`motion_graph.aot.EXPORTS`, imported by name here).

This runs numba (``numba.pycc``) with the just-in-time kernel, so run it in a process of its
own; it is what ``./dev setup`` runs after compiling the just-in-time cache. ``--force``
builds again although the current build exists.
"""

from __future__ import annotations

import importlib
import inspect
import os
import sys
import sysconfig
from collections.abc import Callable
from pathlib import Path
from typing import Any

from numba.pycc.cc import CC

from motion_graph import jit
from motion_graph.aot import EXPORTS, MODULE, cache_dirs, file_name, find


def entry(name: str) -> Callable[..., Any]:
    """A plain function with the parameters of kernel ``name`` that calls its dispatcher.

    pycc compiles the entry; the kernel it calls keeps the dispatcher's options.
    """
    kernel: Any = getattr(importlib.import_module(EXPORTS[name][0]), name)
    params = ", ".join(inspect.signature(kernel.py_func).parameters)
    env: dict[str, Any] = {"kernel": kernel}
    exec(f"def {name}_entry({params}):\n    return kernel({params})\n", env)
    return env[f"{name}_entry"]  # type: ignore[no-any-return]


def build(verbose: bool = False) -> Path:
    """Compile the exported kernels into the first writable cache folder; the file written.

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
    errors = []
    suffix = sysconfig.get_config_var("EXT_SUFFIX") or ".so"
    for d in cache_dirs():
        try:
            d.mkdir(parents=True, exist_ok=True)
            cc = CC(MODULE)
            cc.output_dir = str(d)
            cc.output_file = f"{MODULE}_build_{os.getpid()}{suffix}"
            cc.verbose = verbose
            for name, (_, signature) in EXPORTS.items():
                cc.export(name, signature)(entry(name))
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

"""The IK step compiled ahead of time: an extension module instead of numba at run time.

Loading numba to compile (or load from its cache) :func:`motion_graph.ik.kernel.ik_step`
costs each process about 160 MB of resident memory (LLVM: ~100 MB of ``libllvmlite.so``
mapped and relocated, ~55 MB of compiler state) and about a second. The same function,
compiled once by numba's ahead-of-time compiler (``numba.pycc``) into an ordinary
extension module, loads in a millisecond and adds well under a megabyte: no numba, no
LLVM in the process.

* :mod:`motion_graph.aot_build` compiles it (``python -m motion_graph.aot_build``;
  ``./dev setup`` does it, about a minute on 2 cores). It runs numba, so it runs in a
  process of its own.
* :func:`load` (standard library only, so :mod:`motion_graph.jit` can ask before it decides
  whether to import numba) returns the built module when it was built from the current sources (the
  file name holds a hash of the kernel's source files, numba's and Python's versions), else
  None: :mod:`motion_graph.jit` then falls back to numba's just-in-time compiler.

The MuJoCo body's kernels (:mod:`motion_graph.bodies.ball_pd`, the ball joints' PD on SO(3)
at every physics step, and :mod:`motion_graph.bodies.pd_targets`) are exported by the same
module: a process that loads the build does not import numba, so without them they would
run as plain Python (the ball PD: tens of microseconds a physics step).

Each exported function (:data:`EXPORTS`: the step and the few other kernels Python calls) is
a thin wrapper that calls the numba dispatcher of its kernel, so the kernel itself is
compiled with the dispatcher's own options (numpy's error model) and computes what the
just-in-time kernel computes (``test/test_ik_aot.py``). It is compiled
for a generic x86-64 (or the machine's generic architecture), so the build can be copied
to any machine with the same Python and platform.
"""

from __future__ import annotations

import hashlib
import importlib.machinery
import importlib.util
import os
import platform
import sys
import sysconfig
from pathlib import Path
from types import ModuleType

MODULE = "motion_graph_ik_step_aot"
"""Name of the extension module (its ``PyInit_`` symbol)."""
_PACKAGE = Path(__file__).resolve().parent
_IK = _PACKAGE / "ik"


BODY_KERNELS = ("ball_pd", "pd_targets")
"""The MuJoCo body's kernel modules (:mod:`motion_graph.bodies`), built beside the step."""


def sources() -> list[Path]:
    """The files the compiled kernels may be made from (a change makes a new build necessary).

    Every module of ``motion_graph/ik``, the rotation helpers the kernels compile in
    (``geometry/swing_twist.py``), the MuJoCo body's kernels, ``jit.py``, this module and
    the builder.
    """
    return [
        *sorted(_IK.glob("*.py")),
        _PACKAGE / "geometry" / "swing_twist.py",
        *(_PACKAGE / "bodies" / f"{name}.py" for name in BODY_KERNELS),
        _PACKAGE / "jit.py",
        Path(__file__).resolve(),
        _PACKAGE / "aot_build.py",
    ]


# Contiguous (C order) arrays; Pinocchio's Jacobian is column-major (F); "A": any layout.
_F1, _F2, _F3, _I1, _I2 = "f8[::1]", "f8[:,::1]", "f8[:,:,::1]", "i8[::1]", "i8[:,::1]"
_JAC, _A1 = "f8[::1,:]", "f8[:]"


def _sig(result: str, *args: str) -> str:
    return f"{result}({', '.join(args)})"


EXPORTS: dict[str, tuple[str, str]] = {
    "ik_step": ("motion_graph.ik.kernel", _sig(
        "i8", _A1, _F3, _JAC, _F2, _F2, _F2, _F2, _I2, _F2, _F3, _F2, _F1, _I1, _F1, _F1, _F1,
        "f8", _F2, _F2, _F1, _F3, _I1, _F2, _F2, _I2, _I1, _F1, _F1, _I1, _I2, _F2, _F2)),
    "joint_poses": ("motion_graph.ik.forward", _sig("void", _A1, _I1, _I1, _F2, _I1, _F3, _F3)),
    "frame_poses": ("motion_graph.ik.forward", _sig("void", _F3, _I1, _F3, _F3)),
    "task_rows": ("motion_graph.ik.tasks", _sig(
        "f8", _F3, _JAC, _F2, _F2, _F2, _F2, _I2, _F2, _F3, _F1, _F2, _F1, _F1, _F1, _F2)),
    "unit_balls": ("motion_graph.ik.manifold", _sig("f8[::1]", _A1, "i8[:,:]")),
    "pair_rows": ("motion_graph.ik.collision", _sig(
        "i8", _F3, _JAC, _I1, _F2, _F2, _I2, _F1, _F2, _F1, _I1, _F1)),
    # the MuJoCo body's, on MuJoCo's arrays and its own: any layout
    "ball_pd": ("motion_graph.bodies.ball_pd", _sig(
        "void", _A1, _A1, _A1, "i8[:,:]", "f8[:,:]", "f8[:,:]", "f8[:,:]", "f8[:,:]", _A1)),
    "hinge_targets": ("motion_graph.bodies.pd_targets", _sig(
        "b1", _A1, _A1, _A1, _A1, _A1, _A1, _A1, _A1, _A1, "i8[:]")),
}
"""The kernels the build exports: name -> (module, argument types). The kernels Python calls
each tick (the step, the forward kinematics, the task rows for the diagnostics, the ball
joints' normalisation), at start (the collision pairs' pruning) and at every physics step
of the MuJoCo body (its PD).

The layouts are those of the just-in-time variants the solver's own arrays select (its
work arrays are C-contiguous, Pinocchio's Jacobian column-major); only the postures a
caller hands in may have any layout. An extension's argument check tests the types and
dimensions but not the layout, so code compiled for contiguous arrays would read a strided
one wrongly: the solver makes every array it passes itself (``test/test_ik_aot.py``
compares every output with the just-in-time kernel's over real solves). Any-layout code
for all of them cost the step about 5 µs of its ~30 with the collision pairs."""
SIGNATURE = EXPORTS["ik_step"][1]
"""Argument types of the exported step."""


def _numba_version() -> bytes:
    """The installed numba's version file (importing numba is what this avoids)."""
    spec = importlib.util.find_spec("numba")
    if spec is None or not spec.submodule_search_locations:
        return b"none"
    path = Path(next(iter(spec.submodule_search_locations))) / "_version.py"
    return path.read_bytes() if path.is_file() else str(path).encode()


def key() -> str:
    """A hash of what the build depends on: the sources, numba, Python, the platform."""
    h = hashlib.sha256()
    for path in sources():
        h.update(path.read_bytes())
    h.update(_numba_version())
    h.update(f"{sys.version} {platform.machine()}".encode())
    return h.hexdigest()[:16]


def cache_dirs() -> list[Path]:
    """Where builds go, in order: ``MOTION_GRAPH_CACHE_DIR``, ``ik/__pycache__``, the user's."""
    dirs = []
    if os.environ.get("MOTION_GRAPH_CACHE_DIR"):
        dirs.append(Path(os.environ["MOTION_GRAPH_CACHE_DIR"]))
    dirs.append(_IK / "__pycache__")
    xdg = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    dirs.append(Path(xdg) / "motion_graph")
    return dirs


def file_name() -> str:
    """The build's file name for the current sources."""
    suffix = sysconfig.get_config_var("EXT_SUFFIX") or importlib.machinery.EXTENSION_SUFFIXES[0]
    return f"ik_step_aot_{key()}{suffix}"


def find() -> Path | None:
    """The build for the current sources, if there is one."""
    name = file_name()
    for d in cache_dirs():
        if (d / name).is_file():
            return d / name
    return None


def load() -> ModuleType | None:
    """The built module for the current sources (its functions: :data:`EXPORTS`), or None."""
    path = find()
    if path is None:
        return None
    if MODULE in sys.modules:
        return sys.modules[MODULE]
    spec = importlib.util.spec_from_file_location(MODULE, path)
    if spec is None or spec.loader is None:  # pragma: no cover - a broken file system
        return None
    module = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(module)
    except ImportError:  # built for another machine or Python: build again
        return None
    sys.modules[MODULE] = module
    return module

"""Compiled kernels with numba: :func:`njit` compiles a function when numba is installed.

The hot loops of the control tick (the IK step, :mod:`motion_graph.ik.kernel`) are written
once, as plain Python on numpy arrays, and compiled by numba to machine code on first use.
Compiled code is cached on disk next to the module (``__pycache__``; numba falls back to
the user's cache directory where that is not writable), so a new process loads it in well
under a second instead of compiling again. ``NUMBA_CACHE_DIR`` moves the cache; where no
cache folder is writable, every process compiles again (about 20 s on a 2 vCPU VM).

Without numba (not installed, or ``MOTION_GRAPH_JIT=0`` in the environment) :data:`ENABLED`
is False and the callers use their numpy implementations instead: the same results, slower.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any, TypeVar, cast

F = TypeVar("F", bound=Callable[..., Any])

_numba: Any
try:
    if os.environ.get("MOTION_GRAPH_JIT", "1").strip() == "0":
        raise ImportError("disabled by MOTION_GRAPH_JIT=0")
    import numba as _numba
except ImportError:  # pragma: no cover - depends on the environment
    _numba = None

#: Whether kernels are compiled (numba importable and not disabled).
ENABLED: bool = _numba is not None


def njit(fn: F) -> F:
    """Compile ``fn`` with numba (nopython mode, cached, GIL released) when :data:`ENABLED`.

    Division by zero follows numpy (inf or NaN, no exception), as in the numpy code the
    kernels replace. Without numba, ``fn`` is returned unchanged.
    """
    if _numba is None:
        return fn
    return cast(F, _numba.njit(cache=True, nogil=True, error_model="numpy")(fn))

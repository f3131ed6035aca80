"""Compiled kernels with numba: :func:`njit` compiles a function when numba is installed.

The hot loops of the control tick (the IK step, :mod:`motion_graph.ik.kernel`) are written
once, as plain Python on numpy arrays, and compiled by numba to machine code on first use.
Compiled code is cached on disk next to the module (``__pycache__``; numba falls back to
the user's cache directory where that is not writable), so a new process loads it in well
under a second instead of compiling again. ``NUMBA_CACHE_DIR`` moves the cache; where no
cache folder is writable, every process compiles again (about 20 s on a 2 vCPU VM).

Without numba (not installed, or ``MOTION_GRAPH_JIT=0`` in the environment) :data:`ENABLED`
is False and :func:`njit` returns the functions unchanged: the same code runs as plain
Python, with the same results, much slower. :func:`as_python` gives that plain-Python form
of a compiled kernel in a process where numba is enabled (to test the one against the other,
or to run without compiling).
"""

from __future__ import annotations

import os
import types
from collections.abc import Callable
from typing import Any, TypeVar, cast

F = TypeVar("F", bound=Callable[..., Any])

_numba: Any
_register_jitable: Any
try:
    if os.environ.get("MOTION_GRAPH_JIT", "1").strip() == "0":
        raise ImportError("disabled by MOTION_GRAPH_JIT=0")
    import numba as _numba
    from numba.extending import register_jitable as _register_jitable
except ImportError:  # pragma: no cover - depends on the environment
    _numba = None
    _register_jitable = None

#: Whether kernels are compiled (numba importable and not disabled).
ENABLED: bool = _numba is not None


def njit(fn: F) -> F:
    """Compile ``fn`` with numba (nopython mode, cached, GIL released) when :data:`ENABLED`.

    Division by zero follows numpy (inf or NaN, no exception), as numpy scalars do when the
    same function runs as plain Python. Without numba, ``fn`` is returned unchanged.
    """
    if _numba is None:
        return fn
    return cast(F, _numba.njit(cache=True, nogil=True, error_model="numpy")(fn))


def jitable(fn: F) -> F:
    """Let kernels call ``fn`` (numba's ``register_jitable``); Python callers get ``fn`` itself.

    For small float-level helpers that belong to a lower layer (the rotation maths of
    :mod:`motion_graph.geometry.swing_twist`): plain Python functions everywhere, compiled
    into the kernels that call them. Without numba, ``fn`` is returned unchanged.
    """
    if _register_jitable is None:
        return fn
    return cast(F, _register_jitable(fn))


def is_kernel(obj: object) -> bool:
    """Whether ``obj`` is a function compiled by :func:`njit` (a numba dispatcher)."""
    return callable(obj) and hasattr(obj, "py_func") and hasattr(obj, "signatures")


_twins: dict[int, Callable[..., Any]] = {}
_twin_globals: dict[int, dict[str, Any]] = {}


def as_python(fn: F) -> F:
    """The plain-Python form of a kernel: the same function, run by the interpreter.

    For a compiled kernel, a function with its source's code (numba's ``py_func``) whose
    calls to other kernels also go to their plain-Python forms, so nothing of it runs
    compiled. Anything else (e.g. every kernel when numba is off) is returned unchanged.
    """
    if not is_kernel(fn):
        return fn
    return cast(F, _twin(fn))


def _twin(dispatcher: Any) -> Callable[..., Any]:
    twin = _twins.get(id(dispatcher))
    if twin is not None:
        return twin
    py = dispatcher.py_func
    # One copy of the module's globals per module, its kernels replaced by their twins.
    env = _twin_globals.get(id(py.__globals__))
    fresh = env is None
    if env is None:
        env = _twin_globals[id(py.__globals__)] = dict(py.__globals__)
    twin = types.FunctionType(py.__code__, env, py.__name__, py.__defaults__, py.__closure__)
    twin.__doc__, twin.__qualname__ = py.__doc__, py.__qualname__
    _twins[id(dispatcher)] = twin
    if fresh:
        for name, value in list(env.items()):
            if is_kernel(value):
                env[name] = _twin(value)
    return twin

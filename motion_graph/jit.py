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

Ahead of time: when the IK step was built for the current sources
(:mod:`motion_graph.aot`, ``./dev setup`` builds it), a process loads that extension
instead and never imports numba, which saves about 160 MB of memory and a second of
start-up per process. :data:`MODE` says which one runs: ``"aot"``, ``"jit"`` or ``"numpy"``;
``MOTION_GRAPH_KERNEL`` asks for one (``auto``, the default: ``aot`` when built, else
``jit``; ``jit``; ``numpy``, like ``MOTION_GRAPH_JIT=0``).
"""

from __future__ import annotations

import os
import types
from collections.abc import Callable
from typing import Any, TypeVar, cast

from motion_graph import aot

F = TypeVar("F", bound=Callable[..., Any])

KERNEL_ENV = "MOTION_GRAPH_KERNEL"
KERNEL_CHOICES = ("auto", "aot", "jit", "numpy")

_wanted = os.environ.get(KERNEL_ENV, "auto").strip().lower() or "auto"
if _wanted not in KERNEL_CHOICES:
    raise ImportError(f"{KERNEL_ENV}={_wanted!r}: expected one of {', '.join(KERNEL_CHOICES)}")
if os.environ.get("MOTION_GRAPH_JIT", "1").strip() == "0":
    _wanted = "numpy"

#: The ahead-of-time build of the kernels (:mod:`motion_graph.aot`), when it runs.
AHEAD: types.ModuleType | None = aot.load() if _wanted in ("auto", "aot") else None

_numba: Any = None
_register_jitable: Any = None
if AHEAD is None and _wanted != "numpy":
    try:
        import numba as _numba
        from numba.extending import register_jitable as _register_jitable
    except ImportError:  # pragma: no cover - depends on the environment
        _numba = None
        _register_jitable = None

#: Which compiled code runs: ``"aot"`` (the built extension), ``"jit"`` (numba), ``"numpy"``.
MODE: str = "aot" if AHEAD is not None else "jit" if _numba is not None else "numpy"

#: Whether kernels are compiled (ahead of time, or numba importable and not disabled).
ENABLED: bool = MODE != "numpy"


def njit(fn: F) -> F:
    """Compile ``fn`` with numba (nopython mode, cached, GIL released) when :data:`ENABLED`.

    Division by zero follows numpy (inf or NaN, no exception), as numpy scalars do when the
    same function runs as plain Python. Without numba, ``fn`` is returned unchanged; so it
    is when the kernels run ahead of time (:data:`AHEAD` then holds the compiled ones).
    """
    if _numba is None:
        return fn
    return cast(F, _numba.njit(cache=True, nogil=True, error_model="numpy")(fn))


def jitable(fn: F) -> F:
    """Let kernels call ``fn`` (numba's ``register_jitable``); Python callers get ``fn`` itself.

    For small float-level helpers that belong to a lower layer (the rotation maths of
    :mod:`motion_graph.geometry.swing_twist`): plain Python functions everywhere, compiled
    into the kernels that call them. Without numba (or when the kernels run ahead of time),
    ``fn`` is returned unchanged.
    """
    if _register_jitable is None:
        return fn
    return cast(F, _register_jitable(fn))


def ahead(fn: F) -> F:
    """The ahead-of-time build of kernel ``fn`` when it runs (:data:`AHEAD`), else ``fn``.

    For the kernels :data:`motion_graph.aot.EXPORTS` names: their modules rebind them so,
    and Python callers get the built function.
    """
    if AHEAD is None:
        return fn
    return cast(F, getattr(AHEAD, fn.__name__))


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

"""The scheduling of the threads that feed the control loop (control/loop.py)."""

from __future__ import annotations

import os
import threading
from concurrent.futures import ThreadPoolExecutor

import pytest

from motion_graph.control.loop import set_python_threads_fifo


def _policy(native_id: int) -> int:
    return os.sched_getscheduler(native_id)


def test_callback_threads_go_fifo_and_later_workers_inherit_it() -> None:
    """The main thread and an executor's workers go to SCHED_FIFO, another thread does not;
    a worker started afterwards by the main thread runs at SCHED_FIFO too."""
    main = threading.main_thread()
    assert main.native_id is not None
    before = os.sched_getscheduler(0), os.sched_getparam(0).sched_priority
    other_seen: list[int] = []
    release = threading.Event()

    def other() -> None:
        other_seen.append(threading.get_native_id())
        release.wait(5.0)

    t = threading.Thread(target=other, name="not_a_callback_thread")
    t.start()
    pool = ThreadPoolExecutor(max_workers=2)
    try:
        first = pool.submit(threading.get_native_id).result(5.0)
        try:
            n, err = set_python_threads_fifo(10, skip=set())
        except PermissionError:  # pragma: no cover - depends on the machine
            pytest.skip("no permission for SCHED_FIFO here")
        if err:
            pytest.skip(f"no SCHED_FIFO here: {err}")
        assert n >= 2
        assert _policy(main.native_id) == os.SCHED_FIFO
        assert _policy(first) == os.SCHED_FIFO
        assert _policy(other_seen[0]) == os.SCHED_OTHER
        # a second worker, started now from this (main) thread, inherits the policy
        block = threading.Event()
        busy = pool.submit(block.wait, 5.0)
        second = pool.submit(threading.get_native_id).result(5.0)
        block.set()
        busy.result(5.0)
        assert _policy(second) == os.SCHED_FIFO
    finally:
        release.set()
        t.join(5.0)
        pool.shutdown()
        os.sched_setscheduler(0, before[0], os.sched_param(before[1]))

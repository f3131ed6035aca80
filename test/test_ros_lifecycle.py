"""The motion node's lifecycle answers during every transition and exits on Ctrl-C at once.

Real processes over DDS. A slow configure is made real, not mocked: the node's ``urdf`` is a
named pipe, so configure blocks reading it until the test writes the robot description
(as a slow network file system would make it block).

* While configure blocks: ``get_state`` answers at once with ``configuring``, and a
  ``change_state`` is refused at once (success false, the reason logged); when the URDF
  comes the node configures and activates.
* While activate waits for ``/joint_states``: ``get_state`` answers ``activating``.
* SIGINT while configure blocks, and at moments spread over the whole start-up: the process
  is gone within 2 s, and says nothing about a failed transition.
* SIGINT or SIGTERM at a random moment of ``run_node`` (``rclpy.init``, the node's
  construction, the spin), 80 times in one process, with a node that has no timer: every
  one ends it within 1 s. rclpy's handler wakes the executor first and shuts the context
  down after, from another thread; an executor that looked at the context in between
  waited for ever (seen in CI as an unconfigured node that SIGKILL had to end).
"""

from __future__ import annotations

import os
import signal
import threading
import time
from pathlib import Path

import pytest

pytest.importorskip("rclpy")

from _ros_helpers import REPO, Probe, assert_clean_exit, log_text, spawn, spawn_node, stop

pytestmark = pytest.mark.ros

NODE = "motion_graph"
EXIT_WITHIN_S = 2.0
ANSWER_WITHIN_S = 1.0


def _character_urdf() -> str:
    from motion_graph.resources import character_urdf

    return Path(character_urdf()).read_text(encoding="utf-8")


class _Pipe:
    """A named pipe standing in for the URDF; :meth:`feed` writes it to every reader."""

    def __init__(self, path: Path) -> None:
        self.path = path
        os.mkfifo(path)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def feed(self) -> None:
        text = _character_urdf().encode()

        def run() -> None:
            while not self._stop.is_set():
                try:  # non-blocking open: fails while no reader has it open
                    fd = os.open(self.path, os.O_WRONLY | os.O_NONBLOCK)
                except OSError:
                    time.sleep(0.02)
                    continue
                os.set_blocking(fd, True)
                try:
                    os.write(fd, text)
                except BrokenPipeError:
                    pass
                finally:
                    os.close(fd)
                time.sleep(0.05)  # the reader sees the end, then may open it again

        self._thread = threading.Thread(target=run, daemon=True)
        self._thread.start()

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(2.0)


def _timed(fn):  # type: ignore[no-untyped-def]
    t = time.monotonic()
    out = fn()
    return out, time.monotonic() - t


def _exit_time(proc) -> float | None:  # type: ignore[no-untyped-def]
    """SIGINT the node's process group; seconds until it is gone (None: still there)."""
    t = time.monotonic()
    os.killpg(proc.pid, signal.SIGINT)
    try:
        proc.wait(EXIT_WITHIN_S + 3.0)
    except Exception:
        return None
    return time.monotonic() - t


def test_lifecycle_answers_while_configure_blocks_then_goes_active(tmp_path: Path) -> None:
    from motion_graph.ros.lifecycle_client import LifecycleClient, LifecycleError

    pipe = _Pipe(tmp_path / "robot.urdf")
    log = tmp_path / "motion_node.log"
    proc = spawn_node("motion_node", log, "-p", f"urdf:={pipe.path}", "-p", "autostart:=true",
                      "-p", "require_measured_posture:=false",
                      "-p", "measured_posture_timeout_s:=0.0")
    probe = Probe("lifecycle_probe")
    client = LifecycleClient(probe.node, NODE)
    try:
        assert client.wait_for_services(30.0), log_text(log)
        time.sleep(1.0)  # autostart has begun configuring, and blocks on the pipe
        state, took = _timed(lambda: client.get_state(5.0))
        assert state.label == "configuring", (state, log_text(log))
        assert took < ANSWER_WITHIN_S, took
        with pytest.raises(LifecycleError, match="activate failed; it is configuring"):
            _, took = _timed(lambda: client.change_state("activate", 5.0))
        assert probe.spin_until(lambda: "refused" in log_text(log), 5.0), log_text(log)
        assert "'configure' is in progress" in log_text(log)
        state, took = _timed(lambda: client.get_state(5.0))
        assert state.label == "configuring" and took < ANSWER_WITHIN_S, (state, took)
        pipe.feed()  # the robot description arrives: configure and activate go through
        end = time.monotonic() + 30.0
        while client.get_state(5.0).label != "active" and time.monotonic() < end:
            time.sleep(0.1)
        assert client.get_state(5.0).label == "active", log_text(log)
    finally:
        client.destroy()
        probe.close()
        pipe.close()
        code = stop(proc)
    assert_clean_exit(code, log)


def test_get_state_answers_while_activate_waits_for_joint_states(tmp_path: Path) -> None:
    from motion_graph.ros.lifecycle_client import LifecycleClient

    log = tmp_path / "motion_node.log"
    proc = spawn_node("motion_node", log, "-p", "measured_posture_timeout_s:=4.0")
    probe = Probe("lifecycle_probe_activate")
    client = LifecycleClient(probe.node, NODE)
    try:
        assert client.wait_for_services(30.0), log_text(log)
        assert client.change_state("configure", 30.0).label == "inactive"
        from lifecycle_msgs.srv import ChangeState

        req = ChangeState.Request()
        req.transition.id = 3  # activate: waits 4 s for /joint_states, then fails
        future = client._change.call_async(req)
        time.sleep(1.0)
        state, took = _timed(lambda: client.get_state(5.0))
        assert state.label == "activating" and took < ANSWER_WITHIN_S, (state, took)
        probe.executor.spin_until_future_complete(future, timeout_sec=10.0)
        assert future.done() and not future.result().success
        assert client.get_state(5.0).label == "inactive"
    finally:
        client.destroy()
        probe.close()
        code = stop(proc)
    assert_clean_exit(code, log)


def test_sigint_while_configure_blocks_exits_at_once(tmp_path: Path) -> None:
    pipe = _Pipe(tmp_path / "robot.urdf")
    log = tmp_path / "motion_node.log"
    proc = spawn_node("motion_node", log, "-p", f"urdf:={pipe.path}", "-p", "autostart:=true",
                      "-p", "require_measured_posture:=false")
    probe = Probe("lifecycle_probe_sigint")
    try:
        from motion_graph.ros.lifecycle_client import LifecycleClient

        client = LifecycleClient(probe.node, NODE)
        assert client.wait_for_services(30.0), log_text(log)
        time.sleep(0.5)
        assert client.get_state(5.0).label == "configuring"
        client.destroy()
        took = _exit_time(proc)
    finally:
        probe.close()
        pipe.close()
        code = stop(proc)
    text = log_text(log)
    assert took is not None and took < EXIT_WITHIN_S, (took, text)
    assert code == 0, (code, text)
    assert "Failed to complete transition" not in text and "[ERROR]" not in text, text
    assert "Traceback" not in text, text


@pytest.mark.parametrize("delay_s", [0.4, 0.8, 1.2, 1.6, 2.0, 2.6, 3.5])
def test_sigint_at_any_moment_of_the_start_exits_within_2_s(tmp_path: Path,
                                                           delay_s: float) -> None:
    log = tmp_path / "motion_node.log"
    proc = spawn_node("motion_node", log, "-p", "autostart:=true",
                      "-p", "require_measured_posture:=false")
    try:
        time.sleep(delay_s)
        took = _exit_time(proc)
    finally:
        code = stop(proc)
    text = log_text(log)
    assert took is not None and took < EXIT_WITHIN_S, (took, text)
    assert "Failed to complete transition" not in text and "[ERROR]" not in text, text
    if "KeyboardInterrupt" in text:  # still importing: Python's own interrupt, nothing held
        assert code == -signal.SIGINT and "[INFO]" not in text, (code, text)
    else:
        assert code == 0, (code, text)


def test_a_stop_signal_at_any_moment_of_run_node_ends_it(tmp_path: Path) -> None:
    iterations = 80
    log = tmp_path / "signals.log"
    proc = spawn([str(REPO / "test" / "_run_node_signals.py"), str(iterations), "20191"], log)
    try:
        proc.wait(90.0)
    except Exception:  # a hang: the output shows the iteration it hung in
        pass
    finally:
        code = stop(proc)
    text = log_text(log)
    rows = [line.split() for line in text.splitlines() if line[:1].isdigit()]
    assert "done" in text and code == 0, (code, text[-2000:])
    assert len(rows) == iterations, text[-2000:]
    assert all(r[2] == "0" for r in rows), [r for r in rows if r[2] != "0"]
    slow = [r for r in rows if float(r[3]) > 1.0]
    assert not slow, slow
    assert "Traceback" not in text, text


def test_get_state_asks_again_when_an_answer_is_lost() -> None:
    """A get_state whose first answer never comes is answered by the question asked again.

    Fast DDS drops the answer to a client that the server's reply writer has not yet
    discovered ("failed to send response (timeout)"; seen in CI as a launch's autostart that
    waited 30 s for a sim_node that was up). Here the server's first answer never comes (an
    async callback that waits for ever); the second is the real one.
    """
    import rclpy
    from lifecycle_msgs.msg import State
    from lifecycle_msgs.srv import GetState
    from rclpy.callback_groups import ReentrantCallbackGroup
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.task import Future

    from motion_graph.ros.lifecycle_client import GET_STATE_RETRY_S, LifecycleClient

    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    server = rclpy.create_node(f"lost_answer_{os.getpid()}", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(server)
    asked: list[float] = []
    never: Future[None] = Future()

    async def answer(request: GetState.Request, response: GetState.Response) -> GetState.Response:
        asked.append(time.monotonic())
        if len(asked) == 1:
            await never  # this answer is lost
        response.current_state.id = State.PRIMARY_STATE_ACTIVE
        response.current_state.label = "active"
        return response

    server.create_service(GetState, f"{server.get_name()}/get_state", answer,
                          callback_group=ReentrantCallbackGroup())  # the lost one waits
    spinning = threading.Thread(target=executor.spin, daemon=True)
    spinning.start()
    probe = Probe("lost_answer_probe")
    try:
        client = LifecycleClient(probe.node, server.get_name())
        t0 = time.monotonic()
        status = client.get_state(10.0)
        took = time.monotonic() - t0
        client.destroy()
    finally:
        probe.close()
        executor.shutdown(timeout_sec=1.0)
        server.destroy_node()
        rclpy.try_shutdown(context=context)
    assert status.label == "active"
    assert len(asked) == 2, asked
    assert GET_STATE_RETRY_S <= took < 2 * GET_STATE_RETRY_S + 1.0, took

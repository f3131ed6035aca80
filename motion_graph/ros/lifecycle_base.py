"""A lifecycle node whose cleanup, shutdown and error transitions all release everything.

Every node of the package frees its handles (and, for bodies, lets go of the hardware) the
same way whether it is cleaned up, shut down from any state, or recovers from an error; the
subclass provides ``_release`` and, if it likes, the words it logs. It also holds the
``autostart`` convention: a node started with ``autostart: true`` configures and activates
itself from a one-shot timer, and retries the activation every second while
``_activation_retry`` gives a reason it may succeed later.

Lifecycle that always answers (:meth:`ReleasingLifecycleNode._answer_during_transitions`,
for a node spun by a multi-threaded executor, see :func:`motion_graph.ros.entry.run_node`):
the lifecycle services move to a reentrant callback group, so ``get_state`` answers during
a transition (with the transition state, e.g. ``configuring``) and a ``change_state``
arriving then is refused at once with the reason. The transitions themselves still run in
the node's default callback group, one at a time and never beside its other callbacks
(parameters, timers, events), as with a single-threaded executor. A transition's slow part
runs off the executor (:meth:`ReleasingLifecycleNode._off_executor`), and a shutdown (Ctrl-C)
stops waiting for it: the process exits at once, the half-done work is dropped.
"""

from __future__ import annotations

import threading
import traceback
import weakref
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

from lifecycle_msgs.msg import State, Transition
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.guard_condition import GuardCondition
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.parameter import Parameter
from rclpy.timer import Timer

from motion_graph.errors import MotionGraphError

T = TypeVar("T")

_WAIT_POLL_S = 0.05
"""How often a wait for work off the executor checks for a shutdown [s]."""


class TransitionInterruptedError(MotionGraphError):
    """The process is shutting down: the transition's work was dropped."""


class ReleasingLifecycleNode(LifecycleNode):
    """Cleanup, shutdown and error all call :meth:`_release`, which subclasses implement."""

    cleanup_note = "cleaned up"
    """Logged after a cleanup."""
    error_note = "cleaning up"
    """Logged (as an error, after the state's label) when a transition raised."""

    _autostart_timer: Timer | None = None
    _transition_gc: GuardCondition | None = None

    def _release(self) -> None:
        raise NotImplementedError

    # ------------------------------------------------------------------ transitions
    def _answer_during_transitions(self) -> None:
        """Keep the lifecycle services answering during transitions (see the module docstring).

        Call it from the constructor of a node spun by a multi-threaded executor (with a
        single-threaded one the services still wait for the running callback).
        """
        group = ReentrantCallbackGroup()
        for srv in (self._service_change_state, self._service_get_state,
                    self._service_get_available_states,
                    self._service_get_available_transitions,
                    self._service_get_transition_graph):
            if srv.callback_group is not None:
                srv.callback_group.entities.discard(weakref.ref(srv))
            srv.callback_group = group
            group.add_entity(srv)
        self._service_change_state.callback = self._on_change_state_request
        self._busy_lock = threading.Lock()
        self._busy = ""  # the transition running or asked for, "" when none
        self._request: tuple[int, threading.Event, list[TransitionCallbackReturn]] | None = None
        self._transition_gc = self.create_guard_condition(self._run_requested)

    def _on_change_state_request(self, req: Any, resp: Any) -> Any:
        """``change_state`` (reentrant group): refuse while busy, else run it and wait."""
        tid = int(req.transition.id)
        if req.transition.label:
            try:
                tid = int(self._state_machine.get_transition_by_label(req.transition.label))
            except Exception:  # rclpy's RCLError: no such transition from here
                self.get_logger().warning(
                    f"change_state refused: no transition {req.transition.label!r} from "
                    f"{self._state_machine.current_state[1]!r}")
                resp.success = False
                return resp
        done = threading.Event()
        result: list[TransitionCallbackReturn] = []
        with self._busy_lock:
            busy = self._busy
            if not busy:
                self._busy = _transition_label(tid)
                self._request = (tid, done, result)
        if busy:
            self.get_logger().warning(
                f"change_state {_transition_label(tid)!r} refused: {busy!r} is in progress "
                f"(state {self._state_machine.current_state[1]!r}); ask again when it is done")
            resp.success = False
            return resp
        assert self._transition_gc is not None
        self._transition_gc.trigger()
        while not done.wait(_WAIT_POLL_S):
            if not self.context.ok():
                resp.success = False
                return resp
        resp.success = bool(result) and result[0] == TransitionCallbackReturn.SUCCESS
        return resp

    def _run_requested(self) -> None:
        """Run the transition a ``change_state`` asked for (in the default callback group)."""
        with self._busy_lock:
            request, self._request = self._request, None
        if request is None:
            return
        tid, done, result = request
        try:
            result.append(self._change_state(tid))
        finally:
            with self._busy_lock:
                self._busy = ""
            done.set()

    def _run_transition(self, tid: int) -> TransitionCallbackReturn:
        """Run a transition from a callback of this node, unless one is in progress."""
        if self._transition_gc is None:  # not answering during transitions: rclpy's own
            return {Transition.TRANSITION_CONFIGURE: self.trigger_configure,
                    Transition.TRANSITION_ACTIVATE: self.trigger_activate}[tid]()
        with self._busy_lock:
            if self._busy:
                self.get_logger().warning(
                    f"{_transition_label(tid)} skipped: {self._busy!r} is in progress")
                return TransitionCallbackReturn.FAILURE
            self._busy = _transition_label(tid)
        try:
            return self._change_state(tid)
        finally:
            with self._busy_lock:
                self._busy = ""

    def _change_state(self, tid: int) -> TransitionCallbackReturn:
        """Go through transition ``tid``: start it, run its callback, complete it.

        As rclpy's lifecycle node does, with two differences: a transition interrupted by a
        shutdown completes quietly (no transition event is published on a context that is
        gone, nothing is logged to ``/rosout``), and the callbacks are this class's methods.
        """
        sm = self._state_machine
        before = sm.current_state
        try:
            sm.trigger_transition_by_id(tid, True)
        except Exception:  # rclpy's RCLError: not a transition from this state
            self.get_logger().error(
                f"{_transition_label(tid)} is not a transition from {before[1]!r}")
            return TransitionCallbackReturn.ERROR
        state = LifecycleState(state_id=before[0], label=before[1])
        result = self._call_transition(sm.current_state[0], state)
        try:
            sm.trigger_transition_by_label(result.to_label(), self.context.ok())
            if result == TransitionCallbackReturn.ERROR:  # now in errorprocessing
                handled = self._call_transition(sm.current_state[0], state)
                sm.trigger_transition_by_label(handled.to_label(), self.context.ok())
        except Exception as exc:  # rclpy's RCLError
            if self.context.ok():
                self.get_logger().error(f"{_transition_label(tid)} could not complete: {exc}")
            return TransitionCallbackReturn.ERROR
        return result

    def _call_transition(self, transition_state: int,
                         state: LifecycleState) -> TransitionCallbackReturn:
        callback = {
            State.TRANSITION_STATE_CONFIGURING: self.on_configure,
            State.TRANSITION_STATE_CLEANINGUP: self.on_cleanup,
            State.TRANSITION_STATE_SHUTTINGDOWN: self.on_shutdown,
            State.TRANSITION_STATE_ACTIVATING: self.on_activate,
            State.TRANSITION_STATE_DEACTIVATING: self.on_deactivate,
            State.TRANSITION_STATE_ERRORPROCESSING: self.on_error,
        }.get(transition_state)
        if callback is None:  # pragma: no cover - every transition state is listed
            return TransitionCallbackReturn.ERROR
        try:
            return callback(state)
        except TransitionInterruptedError:
            return TransitionCallbackReturn.FAILURE
        except Exception as exc:
            if self.context.ok():
                self.get_logger().error(f"transition failed: {type(exc).__name__}: {exc}\n"
                                        f"{traceback.format_exc()}")
            return TransitionCallbackReturn.ERROR

    def _off_executor(self, work: Callable[[], T], what: str) -> T:
        """Run ``work`` on a thread of its own and wait for it; give up at a shutdown.

        For the slow part of a transition (loading files, models, compiled code): the
        executor's other threads keep answering meanwhile, and a Ctrl-C need not wait for it
        (the thread is a daemon: the process exits without it; ``work`` must hold nothing
        that outlives the process, only Python objects).

        Raises:
            TransitionInterruptedError: The context shut down first (the result is dropped).
            Exception: Whatever ``work`` raised.
        """
        done = threading.Event()
        box: list[Any] = []

        def run() -> None:
            try:
                box.append((True, work()))
            except BaseException as exc:
                box.append((False, exc))
            done.set()

        threading.Thread(target=run, name=f"{self.get_name()}_{what}", daemon=True).start()
        while not done.wait(_WAIT_POLL_S):
            if not self.context.ok():
                raise TransitionInterruptedError(f"{what} dropped: shutting down")
        ok, value = box[0]
        if not ok:
            raise value
        return value  # type: ignore[no-any-return]

    def _configure_step(
        self, step: Callable[[], None], expected: tuple[type[BaseException], ...]
    ) -> TransitionCallbackReturn | None:
        """Run a configure step; on failure log why, release, and give the transition's result.

        Args:
            step: Loads what the node needs (files, hardware).
            expected: The errors of bad input: logged as ``configure failed: <error>``
                (``FILE:LINE: ...``), the transition FAILS and a later configure can succeed.
                Any other exception is logged with its traceback (rclpy would swallow it)
                and the transition goes to ERROR.

        Returns:
            None when the step worked, else FAILURE or ERROR.
        """
        log = self.get_logger()
        try:
            step()
        except TransitionInterruptedError:  # shutting down: no one to tell
            self._release()
            raise
        except expected as exc:
            log.error(f"configure failed: {exc}")
            self._release()
            return TransitionCallbackReturn.FAILURE
        except Exception as exc:  # rclpy would swallow it: say what happened first
            log.error(f"configure failed unexpectedly: {type(exc).__name__}: {exc}\n"
                      f"{traceback.format_exc()}")
            self._release()
            return TransitionCallbackReturn.ERROR
        return None

    def _note_configure_params(self, params: Sequence[Parameter[Any]], configured: bool,
                               live: frozenset[str] = frozenset()) -> None:
        """Log that changed parameters other than ``live`` take effect at the next configure."""
        for p in params:
            if configured and p.name not in live | {"autostart", "use_sim_time"}:
                self.get_logger().info(f"{p.name} takes effect on the next configure")

    def _schedule_autostart(self) -> None:
        """Configure and activate as soon as the executor spins."""
        self._autostart_timer = self.create_timer(0.0, self._autostart)

    def _cancel_autostart(self) -> None:
        if self._autostart_timer is not None:
            self.destroy_timer(self._autostart_timer)
            self._autostart_timer = None

    def _autostart(self) -> None:
        self._cancel_autostart()
        configured = self._run_transition(Transition.TRANSITION_CONFIGURE)
        if configured != TransitionCallbackReturn.SUCCESS:
            if self.context.ok():
                self.get_logger().error("autostart: configure failed")
            return
        self._autostart_activate()

    def _autostart_activate(self) -> None:
        """Activate; when it fails for a reason that may pass, retry every second."""
        self._cancel_autostart()
        if self._run_transition(Transition.TRANSITION_ACTIVATE) == TransitionCallbackReturn.SUCCESS:
            return
        if not self.context.ok():
            return
        reason = self._activation_retry()
        if reason is None:
            self.get_logger().error("autostart: activate failed")
            return
        self.get_logger().warning(f"autostart: activate failed ({reason}); retrying every second")
        self._autostart_timer = self.create_timer(1.0, self._retry_activate)

    def _retry_activate(self) -> None:
        if self._state_machine.current_state[1] == "inactive":
            self._autostart_activate()
        else:  # configured away meanwhile (cleanup, shutdown) or activated by someone
            self._cancel_autostart()

    def _activation_retry(self) -> str | None:
        """Why a failed activation may succeed later (autostart then retries), or None."""
        return None

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Free every handle."""
        self._release()
        self.get_logger().info(self.cleanup_note)
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Free everything, from whatever state."""
        self._release()
        return TransitionCallbackReturn.SUCCESS

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Free everything and go back to unconfigured."""
        if self.context.ok():
            self.get_logger().error(f"error while {state.label}; {self.error_note}")
        self._release()
        return TransitionCallbackReturn.SUCCESS


def _transition_label(tid: int) -> str:
    """A transition's name (``configure``, ``activate``, ...) from its id."""
    return {
        Transition.TRANSITION_CONFIGURE: "configure",
        Transition.TRANSITION_CLEANUP: "cleanup",
        Transition.TRANSITION_ACTIVATE: "activate",
        Transition.TRANSITION_DEACTIVATE: "deactivate",
        Transition.TRANSITION_UNCONFIGURED_SHUTDOWN: "shutdown",
        Transition.TRANSITION_INACTIVE_SHUTDOWN: "shutdown",
        Transition.TRANSITION_ACTIVE_SHUTDOWN: "shutdown",
    }.get(tid, f"transition {tid}")

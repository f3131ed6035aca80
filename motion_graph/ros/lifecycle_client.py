"""Drive a lifecycle node through its services: ``/<node>/change_state`` and ``get_state``.

Used by the launch runner (to configure and activate nodes marked ``autostart``) and by
``motion-graph lifecycle <node> <transition>``. It is the part of ``ros2 lifecycle`` this
package needs, which is not installable without ros2cli.

Transitions are named as in ``ros2 lifecycle set``: ``configure``, ``activate``,
``deactivate``, ``cleanup``, ``shutdown`` (the shutdown transition matching the node's current
state is chosen).
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from typing import Any

import rclpy
from lifecycle_msgs.msg import State, Transition
from lifecycle_msgs.srv import ChangeState, GetState
from rclpy.client import Client
from rclpy.executors import Executor, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from motion_graph.errors import MotionGraphError

TRANSITIONS: dict[str, int] = {
    "configure": Transition.TRANSITION_CONFIGURE,
    "activate": Transition.TRANSITION_ACTIVATE,
    "deactivate": Transition.TRANSITION_DEACTIVATE,
    "cleanup": Transition.TRANSITION_CLEANUP,
}
"""Transition name -> id (``shutdown`` depends on the current state, see :data:`SHUTDOWN`)."""

SHUTDOWN: dict[int, int] = {
    State.PRIMARY_STATE_UNCONFIGURED: Transition.TRANSITION_UNCONFIGURED_SHUTDOWN,
    State.PRIMARY_STATE_INACTIVE: Transition.TRANSITION_INACTIVE_SHUTDOWN,
    State.PRIMARY_STATE_ACTIVE: Transition.TRANSITION_ACTIVE_SHUTDOWN,
}
"""Current state id -> the shutdown transition from it."""

GOALS: dict[str, int] = {
    "configure": State.PRIMARY_STATE_INACTIVE,
    "activate": State.PRIMARY_STATE_ACTIVE,
    "deactivate": State.PRIMARY_STATE_INACTIVE,
    "cleanup": State.PRIMARY_STATE_UNCONFIGURED,
    "shutdown": State.PRIMARY_STATE_FINALIZED,
}
"""Transition name -> the primary state a successful transition ends in."""

COMMANDS = (*TRANSITIONS, "shutdown", "get")
"""What ``motion-graph lifecycle`` accepts."""
GET_STATE_RETRY_S = 2.0
"""How long one ``get_state`` request waits for its answer before it is asked again [s]."""


class LifecycleError(MotionGraphError):
    """A lifecycle service is missing, did not answer in time, or refused the transition."""


@dataclass(frozen=True)
class LifecycleStatus:
    """A lifecycle state: id (``lifecycle_msgs/State`` constants) and label (``active``)."""

    id: int
    label: str


def node_fqn(name: str) -> str:
    """A node name as an absolute name: ``sim_node`` -> ``/sim_node``."""
    name = name.strip()
    if not name or name == "/":
        raise LifecycleError("empty node name")
    return name if name.startswith("/") else "/" + name


class LifecycleClient:
    """Calls the lifecycle services of one node.

    While waiting for an answer the client spins ``node``: with the executor the node was
    added to, or else with a private one. So ``node`` must not be spun by another thread at
    the same time.

    Args:
        node: A plain node to create the clients on.
        target: Name of the lifecycle node (``sim_node`` or ``/ns/sim_node``).
    """

    def __init__(self, node: Node, target: str) -> None:
        self.node = node
        self.target = node_fqn(target)
        self._change: Client[Any, Any] = node.create_client(
            ChangeState, f"{self.target}/change_state")
        self._get: Client[Any, Any] = node.create_client(GetState, f"{self.target}/get_state")
        # Spin with the node's executor; a node that has none gets a private one (adding the
        # node to a second executor would take it away from its own).
        existing = node.executor
        if existing is not None and node not in existing.get_nodes():
            existing = None  # removed from it earlier (rclpy keeps the stale reference)
        self._private = existing is None
        if existing is None:
            self._executor: Executor = SingleThreadedExecutor(context=node.context)
            self._executor.add_node(node)
        else:
            self._executor = existing

    def destroy(self) -> None:
        """Destroy the service clients (and the private executor)."""
        self.node.destroy_client(self._change)
        self.node.destroy_client(self._get)
        if self._private:
            self.node.executor = None  # type: ignore[assignment]  # removes it, clears the ref
            self._executor.shutdown(timeout_sec=0.5)

    def wait_for_services(self, timeout_s: float) -> bool:
        """Wait until both services are available; False after ``timeout_s`` [s]."""
        deadline = time.monotonic() + timeout_s
        for client in (self._change, self._get):
            left = deadline - time.monotonic()
            if left <= 0.0 or not client.wait_for_service(timeout_sec=left):
                return False
        return True

    def _call(self, client: Client[Any, Any], request: object, timeout_s: float) -> object:
        if not client.wait_for_service(timeout_sec=timeout_s):
            raise LifecycleError(
                f"no service {client.srv_name} after {timeout_s:g} s: is {self.target} "
                "running and a lifecycle node?"
            )
        future = client.call_async(request)
        self._executor.spin_until_future_complete(future, timeout_sec=timeout_s)
        if not future.done():
            client.remove_pending_request(future)
            raise LifecycleError(f"{client.srv_name} did not answer within {timeout_s:g} s")
        exc = future.exception()
        if exc is not None:
            raise LifecycleError(f"{client.srv_name} failed: {exc}")
        return future.result()

    def get_state(self, timeout_s: float = 5.0) -> LifecycleStatus:
        """The node's current state.

        The question is asked again every :data:`GET_STATE_RETRY_S` until ``timeout_s``:
        DDS may drop the answer to a client that the node's reply writer has not yet
        discovered (Fast DDS logs "failed to send response (timeout)"), and asking has no
        effect on the node.

        Raises:
            LifecycleError: Service missing or no answer in time.
        """
        deadline = time.monotonic() + timeout_s  # one deadline for the service and the answer
        if not self._get.wait_for_service(timeout_sec=timeout_s):
            raise LifecycleError(
                f"no service {self._get.srv_name} after {timeout_s:g} s: is {self.target} "
                "running and a lifecycle node?"
            )
        while True:
            left = deadline - time.monotonic()
            try:
                res = self._call(self._get, GetState.Request(), min(left, GET_STATE_RETRY_S))
                break
            except LifecycleError as exc:
                if "did not answer" not in str(exc):
                    raise
                if left <= GET_STATE_RETRY_S:
                    raise LifecycleError(
                        f"{self._get.srv_name} did not answer within {timeout_s:g} s") from None
        st = res.current_state  # type: ignore[attr-defined]
        return LifecycleStatus(int(st.id), str(st.label))

    def change_state(self, transition: str, timeout_s: float = 10.0) -> LifecycleStatus:
        """Trigger a transition by name and return the state the node ends up in.

        Raises:
            LifecycleError: Unknown transition name, service missing, no answer in time, or
                the node refused or failed the transition (the message says which state it
                is in).
        """
        if transition == "shutdown":
            current = self.get_state(timeout_s)
            tid = SHUTDOWN.get(current.id)
            if tid is None:
                raise LifecycleError(f"{self.target} is {current.label}: cannot shut down")
        elif transition in TRANSITIONS:
            tid = TRANSITIONS[transition]
        else:
            raise LifecycleError(
                f"unknown transition {transition!r}; valid: {', '.join(COMMANDS[:-1])}"
            )
        req = ChangeState.Request()
        req.transition.id = tid
        before = self.get_state(timeout_s)
        try:
            success = bool(self._call(self._change, req, timeout_s).success)  # type: ignore[attr-defined]
        except LifecycleError as exc:
            if "did not answer" not in str(exc):
                raise
            # DDS may drop the first answer of a freshly matched service (the server's reply
            # writer had not yet discovered this client). The state tells whether the
            # transition ran; if the node is where it started, the same request from the same
            # state is sent once more.
            now = self.get_state(timeout_s)
            if now.id == before.id:
                success = bool(self._call(self._change, req, timeout_s).success)  # type: ignore[attr-defined]
            else:
                success = now.id == GOALS.get(transition, -1)
        after = self.get_state(timeout_s)
        if not success:
            raise LifecycleError(f"{self.target}: {transition} failed; it is {after.label}")
        return after


def run_command(
    target: str, command: str, timeout_s: float = 10.0, node: Node | None = None
) -> LifecycleStatus:
    """Run one ``motion-graph lifecycle`` command: a transition name or ``get``.

    Args:
        target: Lifecycle node name.
        command: One of :data:`COMMANDS`.
        timeout_s: How long to wait for the service and for each answer [s].
        node: Node to use (default: a temporary one; rclpy must be initialised).

    Returns:
        The node's state after the command.

    Raises:
        LifecycleError: See :meth:`LifecycleClient.change_state`.
    """
    own = node is None
    n = node if node is not None else rclpy.create_node(f"lifecycle_client_{time.monotonic_ns()}")
    client = LifecycleClient(n, target)
    try:
        if command == "get":
            return client.get_state(timeout_s)
        return client.change_state(command, timeout_s)
    finally:
        client.destroy()
        if own:
            n.destroy_node()


def main_command(target: str, command: str, timeout_s: float = 10.0) -> int:
    """``motion-graph lifecycle NODE COMMAND`` in its own ROS context: print the state.

    rclpy is initialised without its signal handlers (Ctrl-C ends the wait as an ordinary
    ``KeyboardInterrupt``) and shut down again before returning.

    Returns:
        The exit code: 0 with the resulting state printed, 1 with the error on stderr.
    """
    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)  # argv is not ROS's
    try:
        state = run_command(target, command, timeout_s=timeout_s)
    except LifecycleError as exc:
        print(f"motion-graph lifecycle: {exc}", file=sys.stderr)
        return 1
    finally:
        rclpy.try_shutdown()
    print(state.label)
    return 0

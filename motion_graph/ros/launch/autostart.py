"""Lifecycle autostart: configure and activate a launch's lifecycle nodes, in order.

A node with the parameter ``autostart: true`` is taken to be a lifecycle node with that
self-starting option (``sim_node`` and ``motion_node`` have it, so a real ``ros2 launch``,
which cannot drive lifecycle nodes from YAML in Kilted, starts them through it). The runner
instead starts such a node with ``autostart:=false`` and configures and activates it itself
through ``/<namespace>/<name>/change_state`` once its services appear, in launch-file order,
and reports a node that does not get to ``active``.
"""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Callable, Sequence
from subprocess import Popen

import rclpy
from rclpy.signals import SignalHandlerOptions

from motion_graph.ros.launch.plan import NodeSpec
from motion_graph.ros.lifecycle_client import LifecycleClient, LifecycleError


def autostart(
    nodes: Sequence[tuple[NodeSpec, Popen[str]]],
    stop: threading.Event,
    timeout_s: float,
    say: Callable[[str], None],
    failures: list[str],
) -> None:
    """Configure and activate ``nodes``, in order (run it on a thread of its own).

    Args:
        nodes: Each node's spec and its process.
        stop: Set when the launch stops: give up.
        timeout_s: How long to wait for a node's lifecycle services and each transition [s].
        say: Prints a runner message.
        failures: Gets one entry per node that did not get to ``active``.
    """
    context = rclpy.Context()
    # No arguments: rclpy would read the launcher's command line (behavior:=wave ...) as
    # deprecated remap rules and warn about each.
    rclpy.init(args=[], context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node(f"motion_graph_launch_{os.getpid()}", context=context)
    try:
        for spec, proc in nodes:
            if stop.is_set():
                return
            client = LifecycleClient(node, spec.fqn)
            try:
                deadline = time.monotonic() + timeout_s
                while not client.wait_for_services(0.5):
                    if stop.is_set() or proc.poll() is not None:
                        return
                    if time.monotonic() > deadline:
                        raise LifecycleError(f"no lifecycle services after {timeout_s:g} s")
                for transition in ("configure", "activate"):
                    state = client.change_state(transition, timeout_s)
                say(f"{spec.label}: {state.label} (autostart)")
            except LifecycleError as exc:
                if not stop.is_set():
                    say(f"ERROR: {spec.label}: autostart failed: {exc}")
                    failures.append(f"{spec.label} autostart failed")
            finally:
                client.destroy()
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)

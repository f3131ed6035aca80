"""Watching motion nodes' ``/diagnostics`` from another process (benchmarks, tests).

:class:`DiagnosticsWatch` spins a node of its own in its own context and thread, and keeps
every ``<node>: motion engine`` status the motion nodes publish (one a second), by node name;
it can also play a still body (the character's rest posture on ``/joint_states``), so a motion
node activates from a measured posture without a simulator.
"""

from __future__ import annotations

import contextlib
import os
import threading
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState

from motion_graph.resources import character_part_map, character_urdf
from motion_graph.robot import load_robot
from motion_graph.ros import qos


class DiagnosticsWatch:
    """The motion nodes' ``/diagnostics`` windows, by node name (an observer's thread).

    Args:
        name: Node name (the pid is appended).
        joint_states: Also publish the character's rest posture on ``/joint_states`` at
            50 Hz (a body standing still).
    """

    def __init__(self, name: str, joint_states: bool = False) -> None:
        self.windows: dict[str, list[dict[str, str]]] = {}
        self._lock = threading.Lock()
        self.context = rclpy.Context()
        rclpy.init(args=[], context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node(f"{name}_{os.getpid()}", context=self.context)
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on, qos.EVENTS)
        if joint_states:
            robot, part_map = load_robot(character_urdf(), character_part_map())
            msg = JointState(name=list(robot.joint_names),
                             position=[float(v) for v in part_map.rest_q])
            pub = self.node.create_publisher(JointState, "/joint_states", qos.JOINT_STATES)

            def send() -> None:
                msg.header.stamp = self.node.get_clock().now().to_msg()
                pub.publish(msg)

            self.node.create_timer(0.02, send)
        self._executor = SingleThreadedExecutor(context=self.context)
        self._executor.add_node(self.node)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop.is_set() and self.context.ok():
            self._executor.spin_once(timeout_sec=0.1)

    def _on(self, msg: Any) -> None:
        for s in msg.status:
            if s.name.endswith(": motion engine"):
                values = {kv.key: kv.value for kv in s.values}
                with self._lock:
                    self.windows.setdefault(s.name.split(":")[0], []).append(values)

    def active(self, node: str | None = None) -> list[dict[str, str]]:
        """The windows of ``node`` (default: every node) taken while it was active."""
        with self._lock:
            lists = list(self.windows.values()) if node is None else [
                self.windows.get(node, [])]
        return [w for ws in lists for w in ws if w.get("lifecycle") == "active"]

    def close(self) -> None:
        """Stop spinning and shut the context down."""
        self._stop.set()
        self._thread.join(2.0)
        self._executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        with contextlib.suppress(Exception):
            self.context.try_shutdown()

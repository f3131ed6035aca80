"""The motion node's inputs: ``/tf``, ``/tf_static``, ``/joint_states`` and events.

The transforms go into a frame buffer, the joint states into the controller's measured
posture, the names on ``/motion_graph/event`` to a callback. The first three live on a node
of their own that no executor spins: each control tick takes every waiting message first
(:meth:`MotionInputs.drain`), so a tick that overran its period still reads the newest
transforms, not ones queued behind them, and fast streams cost no executor wake-up (and no
GIL) per message. Of ``/tf`` only the frames the behaviour reads (and the frames above them)
are stored (:meth:`~motion_graph.control.FrameInputs.reads`).
"""

from __future__ import annotations

import time
from collections.abc import Callable

import rclpy
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from motion_graph.control import BehaviorController, FrameInputs
from motion_graph.ros import qos
from motion_graph.ros.conversions import MessageError, joint_state_to_arrays
from motion_graph.ros.motion_params import EVENT_TOPIC, JOINT_STATES_TOPIC
from motion_graph.ros.tf_io import TF_STATIC_TOPIC, TF_TOPIC, TfListener


class MotionInputs:
    """Subscriptions of the motion node on its never-spun input node.

    Args:
        node: The motion node (it names the topics, remaps included, and logs).
        inputs: Whose buffer the transforms go to (those it reads).
        control: Whose measured posture ``/joint_states`` update.

    Attributes:
        tf_rejected: Transforms the buffer refused.
        joint_states_rejected: ``/joint_states`` messages that could not be used.
    """

    def __init__(self, node: Node, inputs: FrameInputs, control: BehaviorController,
                 on_event: Callable[[str], None]) -> None:
        self.node = node
        self.inputs = inputs
        self._reads_version = inputs.reads_version
        self.control = control
        self.on_event = on_event
        self.tf_rejected = 0
        self.joint_states_rejected = 0
        # That node ignores the command line (a __node remap would give it this node's name),
        # so the topics are resolved, remaps included, by the motion node.
        self._node = rclpy.create_node(
            f"{node.get_name()}_inputs", namespace=node.get_namespace(), context=node.context,
            use_global_arguments=False, start_parameter_services=False, enable_rosout=False)
        self.tf = TfListener(
            self._node, inputs.buffer, self._on_tf_rejected,
            tf_topic=node.resolve_topic_name(TF_TOPIC),
            tf_static_topic=node.resolve_topic_name(TF_STATIC_TOPIC), reads=inputs.reads)
        self._joints = self._node.create_subscription(
            JointState, node.resolve_topic_name(JOINT_STATES_TOPIC), self._on_joint_state,
            qos.JOINT_STATES)
        # Events are rare: the motion node's executor delivers them.
        self._events = node.create_subscription(
            String, node.resolve_topic_name(EVENT_TOPIC), self._on_event, qos.EVENTS)

    def destroy(self) -> None:
        """Destroy the subscriptions and the input node."""
        self.node.destroy_subscription(self._events)
        self.tf.destroy()
        self._node.destroy_subscription(self._joints)
        self._node.destroy_node()

    def drain(self) -> None:
        """Take every waiting joint state and TF message."""
        self.take_joint_states()
        if self.inputs.reads_version != self._reads_version:  # another behaviour: other frames
            self._reads_version = self.inputs.reads_version
            self.tf.reads_changed()
        self.tf.drain()

    def take_joint_states(self) -> None:
        """Read every waiting ``/joint_states`` message."""
        sub = self._joints
        with sub.handle:
            while (taken := sub.handle.take_message(JointState, False)) is not None:
                self._on_joint_state(taken[0])

    def wait_for_posture(self, start_s: float, timeout_s: float) -> None:
        """Read ``/joint_states`` until a posture fresh at ``start_s`` came, or ``timeout_s``.

        For an executor callback (activation): the subscription is read here directly
        instead of waiting for the executor to deliver it.
        """
        while True:
            self.take_joint_states()
            if (self.control.measured.fresh(start_s, timeout_s)
                    or time.monotonic() - start_s >= timeout_s or not self.node.context.ok()):
                return
            time.sleep(0.01)

    def _on_joint_state(self, msg: JointState) -> None:
        control = self.control
        q = control.measured.q.copy()
        try:
            n = joint_state_to_arrays(msg, control.joint_index, q)
        except MessageError as exc:
            self.joint_states_rejected += 1
            self.node.get_logger().warning(f"/joint_states rejected: {exc}",
                                           throttle_duration_sec=5.0)
            return
        if n > 0:
            control.measure(q, time.monotonic())

    def _on_event(self, msg: String) -> None:
        name = msg.data.strip()
        if name:
            self.on_event(name)

    def _on_tf_rejected(self, t: object, reason: str) -> None:
        self.tf_rejected += 1
        self.node.get_logger().warning(f"TF transform rejected: {reason}",
                                       throttle_duration_sec=5.0)

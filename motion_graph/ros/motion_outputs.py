"""What the motion node publishes: joint commands, state, target frames, markers, description.

:class:`MotionOutputs` creates the publishers (in the node's ``on_configure``), turns the
engine's results into messages (through :mod:`motion_graph.ros.conversions`) and destroys
the publishers again. The target frames and markers are jobs for
:class:`~motion_graph.control.jobs.StagedJobs`: generators that build and send their message
in stages of a fraction of a millisecond.

The joint commands and the target frames are sent as serialized messages built once and
patched per message (:mod:`motion_graph.ros.cdr`): building the Python message and
converting it cost ~20 µs a command, more than the rest of the publishing.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.lifecycle import LifecycleNode
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from motion_graph.engine import MotionEngine
from motion_graph.geometry import FloatArray, matrix_to_quat_xyzw
from motion_graph.ros import qos
from motion_graph.ros.cdr import JointStateWriter, MarkerArrayWriter, TfWriter
from motion_graph.ros.conversions import (
    forward_command_msg,
    joint_trajectory_msg,
    s_to_time,
)
from motion_graph.ros.motion_params import (
    COMMAND_TOPICS,
    DESCRIPTION_TOPIC,
    MARKERS_TOPIC,
    PATH_SAMPLES,
    STATE_TOPIC,
    TARGET_FRAME_PREFIX,
)
from motion_graph.ros.tf_io import TfBroadcaster

COMMAND_TYPES = {"joint_state": JointState, "forward_position": Float64MultiArray,
                 "joint_trajectory": JointTrajectory}
"""Message type of each ``command_topic_format``."""


class MotionOutputs:
    """The motion node's publishers (see the module docstring).

    Args:
        node: The motion node.
        command_format: One of :data:`COMMAND_TYPES`.
        joint_names: Joint order of the commands.
        world_frame: Frame of the targets and markers.
        publish_description: Also publish the URDF on ``robot_description``.
    """

    def __init__(self, node: LifecycleNode, command_format: str,
                 joint_names: tuple[str, ...], world_frame: str,
                 publish_description: bool = False) -> None:
        self.node = node
        ns = node.get_namespace().strip("/")
        self.target_prefix = f"{ns}/{TARGET_FRAME_PREFIX}" if ns else TARGET_FRAME_PREFIX
        """``target/`` in the root namespace, ``<namespace>/target/`` in another."""
        self.format = command_format
        self.joint_names = joint_names
        self.world_frame = world_frame
        self.period_s = 0.005
        """Control period [s]: a joint trajectory point is due two periods ahead."""
        self._command = JointStateWriter(joint_names) if command_format == "joint_state" else None
        self._target_writers: dict[tuple[str, tuple[str, ...]], TfWriter] = {}
        self._marker_writers: dict[tuple[object, ...], MarkerArrayWriter] = {}
        self.tf = TfBroadcaster(node)
        self.command = node.create_lifecycle_publisher(
            COMMAND_TYPES[command_format], COMMAND_TOPICS[command_format], qos.COMMANDS)
        self.markers = node.create_lifecycle_publisher(
            MarkerArray, MARKERS_TOPIC, qos.EVENTS)
        # Plain publishers: state, description and diagnostics are useful while inactive.
        self.state = node.create_publisher(String, STATE_TOPIC, qos.LATCHED)
        self.description = (node.create_publisher(String, DESCRIPTION_TOPIC, qos.LATCHED)
                            if publish_description else None)
        self.diagnostics = node.create_publisher(DiagnosticArray, "/diagnostics", qos.EVENTS)
        self._published_state = ""
        self._live = True

    def destroy(self) -> None:
        """Destroy every publisher (idempotent)."""
        if not self._live:
            return
        self._live = False
        self.node.destroy_lifecycle_publisher(self.command)
        self.node.destroy_lifecycle_publisher(self.markers)
        for pub in (self.state, self.description, self.diagnostics):
            if pub is not None:
                self.node.destroy_publisher(pub)
        self.tf.destroy()

    def publish_command(self, q: FloatArray, dq: FloatArray, t_s: float) -> None:
        """The joint targets ``q`` [rad], ``dq`` [rad/s] of the tick at engine time ``t_s``."""
        if not self._live:
            return
        if self._command is not None:
            self.command.publish(self._command.write(round(t_s * 1e9), q, dq))
        elif self.format == "forward_position":
            self.command.publish(forward_command_msg(q))
        else:
            self.command.publish(joint_trajectory_msg(
                self.joint_names, q, dq, 2.0 * self.period_s, s_to_time(t_s)))

    def publish_state(self, state: str, force: bool = False) -> None:
        """The behaviour state, when it changed (or ``force``: after a restart)."""
        if self._live and (force or state != self._published_state):
            self._published_state = state
            self.state.publish(String(data=state))

    def publish_description(self, urdf_xml: str) -> None:
        """The robot description (latched), when the node publishes it."""
        if self.description is not None:
            self.description.publish(String(data=urdf_xml))

    def targets_job(self, engine: MotionEngine, t_s: float | None) -> Iterator[None]:
        """Every valid graph output as TF ``target/<name>`` at engine time ``t_s``: build, send."""
        if t_s is None or not self._live:
            return
        names, values = [], []
        for name in engine.graph.outputs:
            target = engine.graph.output(name)
            if target.valid:
                names.append(self.target_prefix + name)
                x, y, z = target.p.tolist()
                values.append((x, y, z, *matrix_to_quat_xyzw(target.R).tolist()))
        yield
        if names and self._live:
            key = (self.world_frame, tuple(names))
            writer = self._target_writers.get(key)
            if writer is None:  # a new set of valid outputs (a handful per behaviour)
                if len(self._target_writers) >= 64:
                    self._target_writers.clear()
                writer = self._target_writers[key] = TfWriter(*key)
            self.tf.send_serialized(writer.write(round(t_s * 1e9), values))

    def markers_job(self, engine: MotionEngine, t_s: float | None) -> Iterator[None]:
        """The markers of the targets and planned paths at ``t_s``: sample, build, send."""
        if t_s is None or not self._live:
            return
        targets: dict[str, Sequence[float]] = {}
        valid = []
        for name in engine.graph.outputs:
            target = engine.graph.output(name)
            targets[name] = target.p.tolist()
            valid.append((name, bool(target.valid)))
        yield
        paths: dict[str, Sequence[float]] = {}
        for name, motion in engine.motions.items():
            traj = motion.trajectory
            step = (max(traj.t_end_s, t_s) - t_s) / (PATH_SAMPLES - 1)
            points: list[float] = []
            for k in range(PATH_SAMPLES):
                points.extend(traj.state_at(t_s + k * step)[0])
            paths[name] = points
        yield
        key = (self.world_frame, tuple(sorted(valid)), tuple(sorted(paths)))
        writer = self._marker_writers.get(key)
        if writer is None:  # another set of targets, paths or validities (a handful)
            if len(self._marker_writers) >= 64:
                self._marker_writers.clear()
            writer = self._marker_writers[key] = MarkerArrayWriter(
                self.world_frame, valid, list(paths), PATH_SAMPLES)
        data = writer.write(round(t_s * 1e9), targets, paths)
        yield
        if self._live:
            self.markers.publish(data)

"""``sim_node``: a lifecycle node that owns a simulated body and plays it like a robot.

It takes joint commands on ``joint_commands`` (``sensor_msgs/JointState``: ``name``,
``position``, optional ``velocity``; joints are matched by name, unknown names ignored),
steps the body (MuJoCo physics or the ideal kinematic body) at ``physics_rate``, and
publishes what the body measures on ``joint_states`` and, as the body's link frames, on
``/tf`` (movable joints) and ``/tf_static`` (fixed joints and ``world_frame -> <root link>``),
at ``publish_rate``, like ``robot_state_publisher`` would, and the URDF on
``robot_description`` (latched: the one publisher of it in the simulation). Link poses come
from :class:`~motion_graph.robot.RobotModel` forward kinematics of the URDF. Its topics are
relative names (``/joint_commands`` in the root namespace, ``/c1/joint_commands`` under
``__ns:=/c1``); ``/tf``, ``/tf_static`` and ``/clock`` are global.

When commands stop, the body holds the last commanded posture: after
``command_timeout_s`` without a command the target velocities are set to zero. Before the
first command it holds the rest posture of ``part_map`` (or the URDF's neutral posture).

Lifecycle:
    ``configure``: loads the URDF and builds the body, creates the publishers and the
    subscription. ``activate``: publishes the static frames and ``/robot_description``, starts
    stepping. ``deactivate``: stops stepping (commands are still taken and applied on the next
    activation). ``cleanup``/``shutdown``: frees everything. A body that fails while active
    (e.g. the MuJoCo simulation going unstable) is reported and the node deactivates itself.

Simulated time: the body advances ``1 / physics_rate`` per step and the steps are paced to
the node's clock (a late timer catches up by up to 10 steps, then resynchronises). With
``publish_clock`` the simulated time is also published on ``/clock`` (starting at 0) and
every stamp uses it; otherwise stamps are the node's clock.

Parameters (``*``: read at ``configure``; changing them later takes effect on the next
configure):
    ``body`` * (string, ``mujoco``): ``mujoco`` or ``kinematic``.
    ``urdf`` * (string, ``""``): URDF file; empty: the package's character.
    ``mujoco_config`` * (string, ``""``): MuJoCo body config; empty: the shipped one.
    ``part_map`` * (string, ``""``): part map whose rest posture is the start posture; empty:
    the character's when ``urdf`` is the character, else the neutral posture.
    ``base_position`` * (double[3], the character part map's ``mount``, ``[0, 0, 0.95]``):
    world position of the root link [m]
    (docs/design.md: the character's ``base_link`` is at the world origin).
    ``world_frame`` * (string, ``world``).
    ``physics_rate`` * (double, 200): body steps per second [Hz].
    ``publish_rate`` * (double, 50): ``/joint_states`` and TF rate [Hz], at most physics_rate.
    ``publish_clock`` * (bool, false): publish the simulated time on ``/clock``.
    ``publish_tf`` * (bool, true): publish the link frames.
    ``frame_prefix`` (string, ``""``): prefix of the link frames; empty: the node's namespace
    and a slash (``c2/base_link`` under ``/c2``), nothing in the root namespace.
    ``command_timeout_s`` (double, 0.5): hold (zero velocity) after this long without a
    command [s].
    ``autostart`` (bool, false): configure and activate at start-up by itself (for launchers
    without lifecycle management, e.g. ``ros2 launch`` YAML ``node`` entries or ``ros2 run``).
"""

from __future__ import annotations

import math
import sys
import time
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from geometry_msgs.msg import TransformStamped
from rclpy.lifecycle import LifecyclePublisher, LifecycleState, TransitionCallbackReturn
from rclpy.parameter import Parameter
from rclpy.subscription import Subscription
from rclpy.timer import Timer
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from motion_graph.bodies.base import Body
from motion_graph.bodies.kinematic import KinematicBody
from motion_graph.errors import MotionGraphError, RobotModelError
from motion_graph.geometry import Pose
from motion_graph.resources import character_part_map, character_urdf
from motion_graph.robot import PartMap, RobotModel
from motion_graph.robot.loading import read_part_map_header
from motion_graph.ros import qos
from motion_graph.ros.conversions import (
    clock_msg,
    joint_state_msg,
    pose_to_transform_msg,
    s_to_time,
    transform_msgs,
)
from motion_graph.ros.entry import run_node
from motion_graph.ros.joint_command_intake import JointCommandCounters, JointCommandIntake
from motion_graph.ros.lifecycle_base import ReleasingLifecycleNode
from motion_graph.ros.params import (
    ParamSpec,
    declare,
    get_bool,
    get_float,
    get_floats,
    get_str,
)
from motion_graph.ros.person_sim import check_frame
from motion_graph.ros.tf_io import StaticTfBroadcaster, TfBroadcaster

BODIES = ("mujoco", "kinematic")
MAX_CATCH_UP_STEPS = 10
"""A late timer runs at most this many body steps at once, then resynchronises."""


def _check_base(value: object) -> str | None:
    v = list(value) if isinstance(value, (list, tuple)) else []
    if len(v) == 3 and all(isinstance(x, (int, float)) and math.isfinite(x) for x in v):
        return None
    return f"base_position must be 3 finite numbers [m], got {value!r}"


PARAMETERS = (
    ParamSpec("body", "mujoco", "simulated body: mujoco (PD-driven physics) or kinematic "
              "(joints follow the commands exactly)", "string", choices=BODIES),
    ParamSpec("urdf", "", "URDF file; empty: the package's character", "string"),
    ParamSpec("mujoco_config", "", "MuJoCo body config file; empty: the shipped "
              "config/mujoco_body.yaml", "string"),
    ParamSpec("part_map", "", "part map whose rest posture is the start posture; empty: the "
              "character's for the character URDF, else the neutral posture", "string"),
    ParamSpec("base_position", [float(v) for v in read_part_map_header(character_part_map())[1]],
              "world position of the URDF root link [m]; default: the character part map's "
              "mount", "double_array", check=_check_base),
    ParamSpec("world_frame", "world", "fixed frame the robot stands in", "string",
              check=check_frame),
    ParamSpec("physics_rate", 200.0, "body steps per second [Hz]", min=1.0, max=5000.0),
    ParamSpec("publish_rate", 50.0, "/joint_states and TF rate [Hz] (at most physics_rate)",
              min=0.1, max=1000.0),
    ParamSpec("publish_clock", False, "publish the simulated time on /clock", "bool"),
    ParamSpec("publish_tf", True, "publish the link frames on /tf and /tf_static", "bool"),
    ParamSpec("frame_prefix", "", "prefix of the link frames on TF (as robot_state_publisher's "
              "frame_prefix); empty: the node's namespace and a slash (c2/base_link under "
              "/c2, so characters in namespaces share one world), nothing in the root "
              "namespace", "string"),
    ParamSpec("command_timeout_s", 0.5, "hold the last posture (zero velocity) after this "
              "long without a command [s]", min=0.001, max=3600.0),
    ParamSpec("autostart", False, "configure and activate at start-up without a lifecycle "
              "manager", "bool"),
)
"""The node's parameters."""


@dataclass(frozen=True)
class UrdfJoint:
    """A joint of the URDF tree: which link it hangs from and which it moves."""

    name: str
    kind: str
    parent: str
    child: str


def read_urdf_tree(xml: str, source: str = "<urdf>") -> tuple[str, tuple[UrdfJoint, ...]]:
    """The root link and the joints of a URDF, in file order.

    Raises:
        RobotModelError: Not XML, not a ``<robot>``, or no single root link.
    """
    try:
        root = ET.fromstring(xml)
    except ET.ParseError as exc:
        raise RobotModelError(f"{source}: invalid URDF XML: {exc}") from exc
    if root.tag != "robot":
        raise RobotModelError(f"{source}: the root element is <{root.tag}>, expected <robot>")
    joints = []
    for j in root.findall("joint"):
        parent, child = j.find("parent"), j.find("child")
        if parent is None or child is None:
            raise RobotModelError(f"{source}: joint {j.get('name')!r} lacks <parent>/<child>")
        joints.append(
            UrdfJoint(str(j.get("name")), str(j.get("type")), str(parent.get("link")),
                      str(child.get("link")))
        )
    links = [str(link.get("name")) for link in root.findall("link")]
    children = {j.child for j in joints}
    roots = [n for n in links if n not in children]
    if len(roots) != 1:
        raise RobotModelError(f"{source}: expected one root link, found {roots}")
    return roots[0], tuple(joints)


class SimNode(JointCommandCounters, ReleasingLifecycleNode):
    """The simulated-body lifecycle node (see the module docstring).

    Args:
        node_name: Node name.
        **kwargs: Passed to :class:`rclpy.lifecycle.LifecycleNode`.
    """

    def __init__(self, node_name: str = "sim_node", **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        declare(self, PARAMETERS)
        self.add_post_set_parameters_callback(self._after_set)
        self._configured = False
        # Handles: created in on_configure / on_activate, destroyed in on_cleanup.
        self._body: Body | None = None
        self._robot: RobotModel | None = None
        self._timer: Timer | None = None
        self._joint_pub: LifecyclePublisher[Any] | None = None
        self._clock_pub: LifecyclePublisher[Any] | None = None
        self._description_pub: LifecyclePublisher[Any] | None = None
        self._command_sub: Subscription[Any] | None = None
        self._tf: TfBroadcaster | None = None
        self._tf_static: StaticTfBroadcaster | None = None
        # State of a configured node.
        self._names: tuple[str, ...] = ()
        self._index: dict[str, int] = {}
        self._q_cmd = np.zeros(0)
        self._dq_cmd = np.zeros(0)
        self._last_command_mono: float | None = None
        self._holding = True
        self._urdf_xml = ""
        self._link_ids: list[int] = []
        self._moving: list[tuple[int, int, str, str]] = []  # (parent idx, child idx, names)
        self._fixed: list[tuple[int, int, str, str]] = []
        self._root_link = ""
        self._dt_s = 0.005
        self._publish_every_s = 0.02
        self._next_publish_s = 0.0
        self._mono0 = 0.0
        self._steps = 0
        self._command_timeout_s = float(get_float(self, "command_timeout_s"))
        self._intake = JointCommandIntake()
        self.overruns = 0
        if get_bool(self, "autostart"):
            self._schedule_autostart()

    # ------------------------------------------------------------------ parameters
    def _after_set(self, params: Sequence[Parameter[Any]]) -> None:
        for p in params:
            if p.name == "command_timeout_s":
                self._command_timeout_s = float(p.value)
        self._note_configure_params(params, self._configured, frozenset({"command_timeout_s"}))

    # ------------------------------------------------------------------ lifecycle
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Load the URDF, build the body, create the publishers and the subscription."""
        log = self.get_logger()
        if (failed := self._configure_step(self._load, (MotionGraphError, OSError))) is not None:
            return failed
        self._joint_pub = self.create_lifecycle_publisher(
            JointState, "joint_states", qos.JOINT_STATES
        )
        self._description_pub = self.create_lifecycle_publisher(
            String, "robot_description", qos.LATCHED
        )
        if get_bool(self, "publish_clock"):
            self._clock_pub = self.create_lifecycle_publisher(Clock, "/clock", qos.CLOCK_PUB)
        if get_bool(self, "publish_tf"):
            self._tf = TfBroadcaster(self)
            self._tf_static = StaticTfBroadcaster(self)
        self._command_sub = self.create_subscription(
            JointState, "joint_commands", self._on_command, qos.COMMANDS
        )
        self._configured = True
        assert self._body is not None
        log.info(
            f"configured: {get_str(self, 'body')} body, {len(self._names)} joints, "
            f"physics {1.0 / self._dt_s:g} Hz, publishing {1.0 / self._publish_every_s:g} Hz"
        )
        return TransitionCallbackReturn.SUCCESS

    def _load(self) -> None:
        physics = get_float(self, "physics_rate")
        publish = get_float(self, "publish_rate")
        if publish > physics:
            raise MotionGraphError(
                f"publish_rate ({publish:g} Hz) must not exceed physics_rate ({physics:g} Hz)"
            )
        self._dt_s = 1.0 / physics
        self._publish_every_s = 1.0 / publish
        urdf_param = get_str(self, "urdf")
        urdf = Path(urdf_param) if urdf_param else character_urdf()
        self._urdf_xml = urdf.read_text(encoding="utf-8")
        base = get_floats(self, "base_position")
        robot = RobotModel.from_urdf_string(self._urdf_xml, source=str(urdf), base_position=base)
        self._robot = robot
        self._root_link, joints = read_urdf_tree(self._urdf_xml, str(urdf))
        self._names = robot.joint_names
        self._index = {n: i for i, n in enumerate(self._names)}

        links = [self._root_link, *(j.child for j in joints)]
        self._link_ids = [robot.frame_id(n) for n in links]
        pos = {n: i for i, n in enumerate(links)}
        self._moving, self._fixed = [], []
        for j in joints:
            entry = (pos[j.parent], pos[j.child], j.parent, j.child)
            (self._fixed if j.kind == "fixed" else self._moving).append(entry)

        pm_param = get_str(self, "part_map")
        if pm_param:
            q0 = np.array(PartMap.load(pm_param, robot).rest_q)
        elif not urdf_param:
            q0 = np.array(PartMap.load(character_part_map(), robot).rest_q)
        else:
            q0 = np.array(robot.neutral)

        kind = get_str(self, "body")
        if kind == "mujoco":
            from motion_graph.bodies.mujoco_body import MujocoBody

            cfg = get_str(self, "mujoco_config") or None
            body: Body = MujocoBody.from_files(urdf, cfg, joint_names=self._names)
        else:
            body = KinematicBody(self._names, robot.lower, robot.upper)
        body.reset(q0)
        self._body = body
        self._q_cmd = q0.copy()
        self._dq_cmd = np.zeros_like(q0)
        self._last_command_mono = None
        self._holding = True

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Publish the static frames and the robot description; start stepping."""
        assert self._body is not None
        self._mono0 = time.monotonic()
        self._steps = 0
        self._next_publish_s = self._body.read().t_s
        if self._description_pub is not None:
            self._description_pub.on_activate(state)
            self._description_pub.publish(String(data=self._urdf_xml))
        if self._tf_static is not None:
            self._publish_static()
        self._timer = self.create_timer(self._dt_s, self._step)
        self.get_logger().info("active")
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Stop stepping."""
        if self._timer is not None:
            self.destroy_timer(self._timer)
            self._timer = None
        self.get_logger().info("inactive")
        return super().on_deactivate(state)

    def _release(self) -> None:
        if self._timer is not None:
            self.destroy_timer(self._timer)
        self._timer = None
        for pub in (self._joint_pub, self._clock_pub, self._description_pub):
            if pub is not None:
                self.destroy_lifecycle_publisher(pub)
        self._joint_pub = self._clock_pub = self._description_pub = None
        if self._command_sub is not None:
            self.destroy_subscription(self._command_sub)
        self._command_sub = None
        for b in (self._tf, self._tf_static):
            if b is not None:
                b.destroy()
        self._tf = None
        self._tf_static = None
        if self._body is not None:
            self._body.close()
        self._body = None
        self._robot = None
        self._configured = False

    # ------------------------------------------------------------------ commands
    def _on_command(self, msg: JointState) -> None:
        if not self._index:
            return
        command = self._intake.take(msg, self._names, self._index, self._q_cmd,
                                    np.zeros_like(self._dq_cmd), self.get_logger())
        if command is None:
            return
        self._q_cmd, self._dq_cmd = command
        self._last_command_mono = time.monotonic()
        if self._holding:
            self._holding = False
            self.get_logger().info("commands received; following them")

    # ------------------------------------------------------------------ stepping
    def _step(self) -> None:
        body = self._body
        if body is None:
            return
        due = int((time.monotonic() - self._mono0) / self._dt_s) - self._steps
        if due <= 0:
            return
        if due > MAX_CATCH_UP_STEPS:
            self.overruns += 1
            self._steps += due - MAX_CATCH_UP_STEPS  # drop what cannot be caught up
            due = MAX_CATCH_UP_STEPS
        last = self._last_command_mono
        stale = last is None or time.monotonic() - last > self._command_timeout_s
        if stale and not self._holding:
            self._holding = True
            self.get_logger().info("commands stopped; holding the last posture")
        dq = np.zeros_like(self._dq_cmd) if stale else self._dq_cmd
        try:
            for _ in range(due):
                body.send(self._q_cmd, dq)
                body.advance(self._dt_s)
                self._steps += 1
            reading = body.read()
        except MotionGraphError as exc:
            self.get_logger().error(f"the body failed: {exc}; deactivating")
            self.trigger_deactivate()
            return
        if self._clock_pub is not None:
            self._clock_pub.publish(clock_msg(reading.t_s))
        if reading.t_s + 1e-9 >= self._next_publish_s:
            self._next_publish_s += self._publish_every_s
            if self._next_publish_s < reading.t_s:  # fell behind: publish on the next grid
                self._next_publish_s = reading.t_s + self._publish_every_s
            self._publish(reading.q, reading.dq, reading.t_s)

    def _stamp(self, t_sim_s: float) -> object:
        if self._clock_pub is not None:
            return s_to_time(t_sim_s)
        return self.get_clock().now().to_msg()

    def _publish(self, q: np.ndarray, dq: np.ndarray, t_sim_s: float) -> None:
        stamp = self._stamp(t_sim_s)
        msg = joint_state_msg(self._names, q, dq, stamp)
        torque = getattr(self._body, "applied_torque", None)
        if callable(torque):
            msg.effort = [float(v) for v in torque()]
        if self._joint_pub is not None:
            self._joint_pub.publish(msg)
        if self._tf is not None:
            self._tf.send_transform(self._link_transforms(q, self._moving, stamp))

    def _link_transforms(
        self, q: np.ndarray, edges: list[tuple[int, int, str, str]], stamp: object
    ) -> list[TransformStamped]:
        robot = self._robot
        assert robot is not None
        if not edges:
            return []
        robot.forward_kinematics(q)
        p, rot = robot.frame_placements(self._link_ids)
        ip = np.array([e[0] for e in edges])
        ic = np.array([e[1] for e in edges])
        rp_t = np.transpose(rot[ip], (0, 2, 1))  # R_world_from_parent^T
        rel_p = np.einsum("kij,kj->ki", rp_t, p[ic] - p[ip])
        rel_r = np.einsum("kij,kjl->kil", rp_t, rot[ic])
        pre = self._frame_prefix()
        return transform_msgs([pre + e[2] for e in edges], [pre + e[3] for e in edges], rel_p,
                              rel_r, stamp)

    def _frame_prefix(self) -> str:
        """What the link frames' names start with (see ``frame_prefix``)."""
        prefix = get_str(self, "frame_prefix")
        if prefix:
            return prefix
        ns = self.get_namespace().strip("/")
        return f"{ns}/" if ns else ""

    def _publish_static(self) -> None:
        robot = self._robot
        assert robot is not None and self._tf_static is not None
        stamp = self._stamp(0.0)
        q = np.array(robot.neutral)
        statics = self._link_transforms(q, self._fixed, stamp)
        p, rot = robot.frame_pose(q, self._root_link)
        statics.append(
            pose_to_transform_msg(Pose(p, rot), get_str(self, "world_frame"),
                                  self._frame_prefix() + self._root_link, stamp)
        )
        self._tf_static.send_transform(statics)


def main(args: Sequence[str] | None = None) -> int:
    """Entry point of the ``sim_node`` executable."""
    return run_node("sim_node", SimNode, args, release=lambda n: n._release())

if __name__ == "__main__":
    sys.exit(main())

"""An observer node for demos, tests and benchmarks: watches and pokes a running simulation.

:class:`Observer` owns an rclpy node in its own context and spins it in a background
thread, so the calling code (a demo's main loop, a pytest test) never spins anything. It
keeps what it hears, behind a lock:

* the behaviour state from ``/motion_graph/state`` (latched), with the time of each change;
* the motion node's bindings (``/motion_graph/bindings``, latched JSON), the events its
  states emit (``/motion_graph/emitted``) and the newest ``/diagnostics`` of each status;
* the newest ``/joint_states`` (by joint name) and its receive time;
* every ``/tf`` and ``/tf_static`` transform, in a :class:`~motion_graph.tf.FrameBuffer`
  (person frames ``r_wrist_1``, targets ``target/<name>``, the robot's links).

and it can act: set parameters of any node (``rcl_interfaces/srv/SetParameters``), post a
named event on ``/motion_graph/event``, drag a person part through ``person_sim``'s
``~/r_wrist`` / ``~/head`` (``~/r_wrist_<id>`` for person ``<id>``) overrides.

The rest of the package reaches rclpy only through this module (the core never imports
rclpy); :mod:`motion_graph.demo.ros_demo`, :mod:`motion_graph.testing.fixtures` and
:mod:`motion_graph.bench.ros_latency` use it.
"""

from __future__ import annotations

import json
import math
import os
import threading
import time
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from motion_graph.errors import MotionGraphError
from motion_graph.geometry import Pose
from motion_graph.ros import qos
from motion_graph.ros.conversions import point_stamped_msg, pose_to_transform_msg, time_to_s
from motion_graph.ros.tf_io import TfBroadcaster, TfListener
from motion_graph.tf import FrameBuffer, TransformError

STATE_TOPIC = "/motion_graph/state"
EVENT_TOPIC = "/motion_graph/event"
BINDINGS_TOPIC = "/motion_graph/bindings"
JOINT_LOG_SIZE = 3000
"""``/joint_states`` messages :meth:`Observer.joint_history` keeps (a minute at 50 Hz)."""
EMITTED_TOPIC = "/motion_graph/emitted"


class ObserverError(MotionGraphError):
    """A request to the ROS graph failed (no such service, no answer, refused)."""


@dataclass(frozen=True)
class StateChange:
    """One message on ``/motion_graph/state``.

    Attributes:
        state: The state the behaviour entered.
        t_s: Receive time on the observer's monotonic clock (``time.monotonic()``) [s].
    """

    state: str
    t_s: float


class Observer:
    """A node in its own rclpy context, spun in a daemon thread (see the module docstring).

    Args:
        name: Node name (the pid is appended, so parallel observers do not clash).
        world_frame: Frame person and target lookups are expressed in.
        tf: Subscribe ``/tf`` and ``/tf_static``.
        joint_states: Subscribe ``/joint_states``.
        on_state: Called (from the spin thread) with each :class:`StateChange`.
        on_joint_commands: Called (from the spin thread) with each ``/joint_commands``
            message and the time the middleware received it (its reception timestamp, on
            the system clock of ``time.time_ns()``; the spin thread runs the callback
            later, by up to milliseconds on a busy machine) [ns]; None: no
            subscription.

    Raises:
        ObserverError: rclpy cannot start (e.g. no middleware installed).
    """

    def __init__(
        self,
        name: str = "motion_graph_observer",
        *,
        world_frame: str = "world",
        tf: bool = True,
        joint_states: bool = True,
        on_state: Callable[[StateChange], None] | None = None,
        on_joint_commands: Callable[[JointState, int], None] | None = None,
    ) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions

        self.world_frame = world_frame
        self._lock = threading.Lock()
        self._states: list[StateChange] = []
        self._joints: dict[str, float] = {}
        self._joints_t_s: float | None = None
        self._joint_log: deque[tuple[float, dict[str, float]]] = deque(maxlen=JOINT_LOG_SIZE)
        self._on_state = on_state
        self._bindings: dict[str, Any] = {}
        self._emitted: list[tuple[str, float]] = []
        self._diagnostics: dict[str, dict[str, str]] = {}
        self.context = rclpy.Context()
        try:
            rclpy.init(args=[], context=self.context,  # the caller's argv is not ROS's
                       signal_handler_options=SignalHandlerOptions.NO)
        except Exception as exc:  # rclpy raises its own types for a missing RMW etc.
            raise ObserverError(f"cannot start rclpy: {exc}") from exc
        self.node = rclpy.create_node(f"{name}_{os.getpid()}", context=self.context)
        self.buffer = FrameBuffer(cache_time_s=30.0)
        n = self.node
        n.create_subscription(String, STATE_TOPIC, self._on_state_msg, qos.LATCHED)
        n.create_subscription(String, BINDINGS_TOPIC, self._on_bindings, qos.LATCHED)
        n.create_subscription(String, EMITTED_TOPIC, self._on_emitted, qos.EVENTS)
        n.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, qos.EVENTS)
        if joint_states:
            n.create_subscription(JointState, "/joint_states", self._on_joints, qos.JOINT_STATES)
        if on_joint_commands is not None:
            cb = on_joint_commands
            n.create_subscription(
                JointState, "/joint_commands",
                lambda m, info: cb(m, int(info["received_timestamp"]) or time.time_ns()),
                qos.COMMANDS)
        self._tf_in = TfListener(n, self.buffer) if tf else None
        self._tf_out: TfBroadcaster | None = None
        self._event_pub = n.create_publisher(String, EVENT_TOPIC, qos.EVENTS)
        self._override_pubs: dict[str, object] = {}
        self._clients: dict[str, object] = {}
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(n)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, name=f"{name}_spin", daemon=True)
        self._thread.start()

    # ------------------------------------------------------------------ spinning
    def _spin(self) -> None:
        while not self._stop.is_set() and self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception:  # shutting down underneath us
                if self._stop.is_set() or not self.context.ok():
                    return
                raise

    def close(self) -> None:
        """Stop spinning, destroy the node, shut the context down (idempotent)."""
        import rclpy

        if self._stop.is_set():
            return
        self._stop.set()
        self._thread.join(2.0)
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)

    def __enter__(self) -> Observer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ callbacks
    def _on_state_msg(self, msg: String) -> None:
        change = StateChange(msg.data, time.monotonic())
        with self._lock:
            self._states.append(change)
        if self._on_state is not None:
            self._on_state(change)

    def _on_bindings(self, msg: String) -> None:
        try:
            data = json.loads(msg.data)
        except ValueError:
            return
        with self._lock:
            self._bindings = data if isinstance(data, dict) else {}

    def _on_emitted(self, msg: String) -> None:
        with self._lock:
            self._emitted.append((msg.data, time.monotonic()))
            del self._emitted[:-1000]

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        with self._lock:
            for st in msg.status:
                self._diagnostics[st.name] = {kv.key: kv.value for kv in st.values}

    @property
    def bindings(self) -> dict[str, Any]:
        """The newest ``/motion_graph/bindings`` (parsed JSON; empty before the first)."""
        with self._lock:
            return dict(self._bindings)

    @property
    def emitted(self) -> list[str]:
        """Every event heard on ``/motion_graph/emitted``, in order (the latest 1000)."""
        with self._lock:
            return [name for name, _ in self._emitted]

    def diagnostics(self, name_suffix: str = ": motion engine") -> dict[str, str]:
        """The newest key/values of the ``/diagnostics`` status whose name ends so."""
        with self._lock:
            for name, values in self._diagnostics.items():
                if name.endswith(name_suffix):
                    return dict(values)
        return {}

    def _on_joints(self, msg: JointState) -> None:
        if len(msg.position) != len(msg.name):
            return
        values = {n: float(p) for n, p in zip(msg.name, msg.position, strict=True)
                  if math.isfinite(p)}
        with self._lock:
            self._joints.update(values)
            self._joints_t_s = time.monotonic()
            self._joint_log.append((time_to_s(msg.header.stamp), dict(self._joints)))

    def joint_history(self, since_s: float = -math.inf) -> list[tuple[float, dict[str, float]]]:
        """The ``/joint_states`` heard, stamped after ``since_s`` [s] (the publisher's clock).

        Returns:
            (header stamp [s], joint name -> position [rad]) per message, the latest
            :data:`JOINT_LOG_SIZE` at most.
        """
        with self._lock:
            return [(t, q) for t, q in self._joint_log if t > since_s]

    # ------------------------------------------------------------------ reading
    @property
    def state(self) -> str | None:
        """The latest behaviour state, or None before the first message."""
        with self._lock:
            return self._states[-1].state if self._states else None

    @property
    def states(self) -> list[StateChange]:
        """Every state message received so far, in order."""
        with self._lock:
            return list(self._states)

    def joint_positions(self) -> dict[str, float]:
        """The newest measured joint positions [rad] by name (empty before the first)."""
        with self._lock:
            return dict(self._joints)

    def joint_states_age_s(self) -> float | None:
        """Seconds since the last ``/joint_states``, or None if none came yet."""
        with self._lock:
            t = self._joints_t_s
        return None if t is None else time.monotonic() - t

    def lookup(self, frame: str, max_age_s: float | None = None) -> Pose | None:
        """The latest pose of ``frame`` in the world frame, or None if unknown (or stale).

        Args:
            frame: TF frame, e.g. ``r_wrist_1`` or ``target/hand_goal``.
            max_age_s: When given, a dynamic frame whose newest transform is older than this
                (on the ROS clock, i.e. the system clock) counts as unknown [s].
        """
        try:
            if max_age_s is not None:
                stamp = self.buffer.latest_stamp(frame)
                if stamp is not None and self.now_s() - stamp > max_age_s:
                    return None
            t = self.buffer.lookup(self.world_frame, frame)
        except TransformError:
            return None
        return Pose(np.array(t.p, dtype=float), np.array(t.R, dtype=float))

    def now_s(self) -> float:
        """The node's ROS clock [s] (the clock message stamps use)."""
        return float(self.node.get_clock().now().nanoseconds) * 1e-9

    def wait_until(self, cond: Callable[[], bool], timeout_s: float,
                   poll_s: float = 0.02) -> bool:
        """Poll ``cond`` until it holds; False after ``timeout_s`` [s]."""
        deadline = time.monotonic() + timeout_s
        while True:
            if cond():
                return True
            if time.monotonic() >= deadline:
                return False
            time.sleep(poll_s)

    def wait_for_state(self, name: str, timeout_s: float, *, since: int = 0) -> bool:
        """Wait until the behaviour enters ``name``; True when it did within ``timeout_s``.

        Args:
            name: State name.
            timeout_s: Longest wait [s].
            since: Only state messages from this index of :attr:`states` on count (0: the
                whole history, so a state entered and left before the call counts too).
        """
        def entered() -> bool:
            with self._lock:
                return any(c.state == name for c in self._states[since:])

        return self.wait_until(entered, timeout_s)

    # ------------------------------------------------------------------ acting
    def set_parameters(
        self, node: str, values: Mapping[str, Any], timeout_s: float = 5.0
    ) -> list[tuple[bool, str]]:
        """Set parameters of another node through its ``set_parameters`` service.

        Args:
            node: Fully qualified node name, e.g. ``/motion_graph`` (a leading ``/`` is
                added when missing).
            values: Parameter name -> value (bool, int, float, str or a list of them).
            timeout_s: Wait this long for the service and for the answer [s].

        Returns:
            One ``(successful, reason)`` per parameter, in order.

        Raises:
            ObserverError: No service, or no answer in time.
        """
        fqn = node if node.startswith("/") else "/" + node
        client = self._clients.get(fqn)
        if client is None:
            client = self.node.create_client(SetParameters, f"{fqn}/set_parameters")
            self._clients[fqn] = client
        if not client.wait_for_service(timeout_sec=timeout_s):  # type: ignore[attr-defined]
            raise ObserverError(f"{fqn}/set_parameters: no such service after {timeout_s:g} s")
        req = SetParameters.Request()
        req.parameters = [Parameter(k, value=v).to_parameter_msg() for k, v in values.items()]
        future = client.call_async(req)  # type: ignore[attr-defined]
        done = threading.Event()
        future.add_done_callback(lambda _f: done.set())
        if not done.wait(timeout_s):
            raise ObserverError(f"{fqn}/set_parameters did not answer in {timeout_s:g} s")
        return [(bool(r.successful), str(r.reason)) for r in future.result().results]

    def set_parameters_or_raise(self, node: str, values: Mapping[str, object],
                                timeout_s: float = 5.0) -> None:
        """:meth:`set_parameters`, raising :class:`ObserverError` when one is refused."""
        results = self.set_parameters(node, values, timeout_s)
        refused = [f"{k}: {reason or 'refused'}"
                   for k, (ok, reason) in zip(values, results, strict=True) if not ok]
        if refused:
            raise ObserverError(f"{node} refused " + "; ".join(refused))

    def send_event(self, name: str) -> None:
        """Post a named event on ``/motion_graph/event`` (for ``event:`` transitions)."""
        self._event_pub.publish(String(data=name))

    def move_person(self, part: str, p: Sequence[float] | np.ndarray,
                    person_node: str = "person_sim") -> None:
        """Override a person part's position (``person_sim``'s ``~/<part>`` topic) once.

        ``person_sim`` holds the override for its ``override_timeout_s``; call this
        repeatedly to keep dragging.

        Args:
            part: ``r_wrist`` or ``head`` (the first person's), or ``r_wrist_<id>`` /
                ``head_<id>`` (person ``<id>``'s).
            p: Position in the world frame [m].
            person_node: Name of the ``person_sim`` node.
        """
        topic = f"/{person_node.strip('/')}/{part}"
        pub = self._override_pubs.get(topic)
        if pub is None:
            pub = self.node.create_publisher(PointStamped, topic, qos.COMMANDS)
            self._override_pubs[topic] = pub
        stamp = self.node.get_clock().now().to_msg()
        pub.publish(point_stamped_msg(p, self.world_frame, stamp))  # type: ignore[attr-defined]

    def count_subscribers(self, topic: str) -> int:
        """Subscribers the graph knows on ``topic``."""
        return int(self.node.count_subscribers(topic))

    def count_publishers(self, topic: str) -> int:
        """Publishers the graph knows on ``topic``."""
        return int(self.node.count_publishers(topic))

    def send_transform(self, parent: str, child: str, pose: Pose) -> float:
        """Publish one transform on ``/tf`` stamped now; return the stamp [s]."""
        return self.send_transforms([(parent, child, pose)])

    def send_transforms(self, transforms: Sequence[tuple[str, str, Pose]]) -> float:
        """Publish ``(parent, child, pose)`` transforms in one ``/tf`` message, stamped now.

        All share the stamp, as in a tracker's skeleton. Returns the stamp [s].
        """
        if self._tf_out is None:
            self._tf_out = TfBroadcaster(self.node)
        stamp = self.node.get_clock().now().to_msg()
        self._tf_out.send_transform([pose_to_transform_msg(pose, parent, child, stamp)
                                     for parent, child, pose in transforms])
        return time_to_s(stamp)

"""``dynamixel_node``: a lifecycle node (``dynamixel``) driving DYNAMIXEL servos as a robot.

It wraps :class:`~motion_graph.bodies.dynamixel.DynamixelBody` (see ``docs/dynamixel.md``):
it takes joint commands on ``/joint_commands`` (``sensor_msgs/JointState``, joints matched
by name, unknown names ignored), runs one bus cycle per ``1 / rate`` (group read of
positions and velocities, then, when a new command came, one Sync Write of the goals) and
publishes the measured posture on ``/joint_states`` and the bus and servo status on
``/diagnostics``.

The bus cycle runs on a thread of its own (:class:`~motion_graph.control.loop.ControlLoop`,
absolute deadlines on the monotonic clock) at ``SCHED_FIFO`` priority
``realtime_priority``, as ros2_control runs its hardware read/write; refused (no
``CAP_SYS_NICE``, no rtprio limit), it runs at normal priority, with a warning in the log
and on ``/diagnostics``. The executor thread only serves commands, services, lifecycle and
the ``/diagnostics`` timer.

Lifecycle (as ros2_control treats hardware: an inactive robot is measured, not driven):
    ``configure``: loads the servo config (``config``, the ``port`` parameter overriding its
    ``bus.port``), opens the port, checks and configures every servo with torque OFF; starts
    the cycle, which reads and publishes ``/joint_states`` and ``/diagnostics``. A bad config
    is logged as ``FILE:LINE: message``, a missing servo or port by name; the transition
    FAILS and a later configure can succeed. ``activate``: torque on, every servo holding
    its measured posture (the command starts there; commands received before are dropped).
    ``deactivate``: torque off (the robot goes limp), still measuring. ``cleanup`` /
    ``shutdown``: torque off, port closed.

Commands: only a *new* ``/joint_commands`` message is written (joints it does not name keep
their last command, or the posture measured at activation), so when commands stop the
driver's own command timeout (``safety.command_timeout_s`` of the servo config) makes every
joint hold its measured posture until commands resume. Goals are clamped to the joint limits
and rate limited by the driver to ``max_velocity_rad_s`` times one cycle (``1 / rate``).
``velocity`` is accepted and not used (position control).

Safety: torque goes off on deactivate, cleanup, shutdown, Ctrl-C (SIGINT), SIGTERM,
SIGHUP (:func:`~motion_graph.ros.entry.run_node` ends the spin on each and turns torque off
before anything else) and when the process dies of an exception (the cycle's own failure
turns it off at once; ``atexit`` covers the rest). SIGKILL cannot be caught: the servos
keep their torque and last goal until their Bus Watchdog (``safety.watchdog_ms``) stops
them. A hardware error is reported on ``/diagnostics`` (level ERROR) and handled by the
config's ``on_hardware_error``; only ``~/reboot`` clears it.

Services:
    ``~/reboot`` (``std_srvs/Trigger``): reboot every servo that reports a hardware error
    (nothing else is ever rebooted); each is re-initialised and, while active, torqued on
    again at its measured position. Blocks the node up to 2 s per servo.

Parameters (``*``: read at ``configure``):
    ``config`` * (string, ``""``): servo config file; empty: the shipped
    ``config/servos/servo_humanoid.yaml``.
    ``port`` * (string, ``""``): serial port, overriding the config's ``bus.port``; empty:
    the config's.
    ``rate`` * (double, 100): bus cycles and ``/joint_states`` per second [Hz].
    ``diagnostics_period_s`` * (double, 1.0): ``/diagnostics`` period [s].
    ``realtime_priority`` * (int, 50): ``SCHED_FIFO`` priority of the bus cycle thread;
    0: normal scheduling.
    ``autostart`` (bool, false): configure and activate at start-up by itself.
"""

from __future__ import annotations

import signal
import sys
import threading
import time
import traceback
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.lifecycle import LifecycleState, TransitionCallbackReturn
from rclpy.parameter import Parameter
from rclpy.publisher import Publisher
from rclpy.service import Service
from rclpy.subscription import Subscription
from rclpy.timer import Timer
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from motion_graph.control.loop import ControlLoop
from motion_graph.errors import MotionGraphError
from motion_graph.geometry import FloatArray
from motion_graph.ros import qos
from motion_graph.ros.conversions import bus_diagnostics_msgs, joint_state_msg
from motion_graph.ros.entry import run_node
from motion_graph.ros.joint_command_intake import JointCommandCounters, JointCommandIntake
from motion_graph.ros.lifecycle_base import ReleasingLifecycleNode
from motion_graph.ros.params import ParamSpec, declare, get_bool, get_float, get_int, get_str

if TYPE_CHECKING:  # imported at configure: it loads dynamixel_sdk
    from motion_graph.bodies.dynamixel import DynamixelBody

NODE_NAME = "dynamixel"
#: The bus thread's GIL hand-off: Python's 5 ms default would let an executor callback
#: delay a 100 Hz cycle by half a period [s].
SWITCH_INTERVAL_S = 0.001

PARAMETERS = (
    ParamSpec("config", "", "servo config file (config/servos/*.yaml); empty: the shipped "
              "servo_humanoid.yaml; read at configure", "string"),
    ParamSpec("port", "", "serial port, overriding the config's bus.port; empty: the "
              "config's; read at configure", "string"),
    ParamSpec("rate", 100.0, "bus cycles (read, write) and /joint_states per second [Hz]; "
              "read at configure", min=1.0, max=1000.0),
    ParamSpec("diagnostics_period_s", 1.0, "/diagnostics period [s]; read at configure",
              min=0.05, max=60.0),
    ParamSpec("realtime_priority", 50, "SCHED_FIFO priority of the bus cycle thread, as "
              "ros2_control's controller_manager uses (50); refused without CAP_SYS_NICE "
              "or an rtprio limit: a warning, and normal scheduling; 0: normal scheduling; "
              "read at configure", "int", min=0, max=99),
    ParamSpec("autostart", False, "configure and activate at start-up without a lifecycle "
              "manager", "bool"),
)
"""The node's parameters."""


def default_config() -> Path:
    """The shipped servo config (``config/servos/servo_humanoid.yaml``)."""
    from motion_graph.resources import resource

    return resource("config", "servos", "servo_humanoid.yaml")


class DynamixelNode(JointCommandCounters, ReleasingLifecycleNode):
    """The Dynamixel lifecycle node (see the module docstring).

    Args:
        node_name: Node name.
        **kwargs: Passed to :class:`rclpy.lifecycle.LifecycleNode`.
    """

    cleanup_note = "cleaned up: torque off, port closed"
    error_note = "torque off, cleaning up"

    def __init__(self, node_name: str = NODE_NAME, **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        self._label = self.get_name()  # for messages once the node's handle is gone
        declare(self, PARAMETERS)
        self.add_post_set_parameters_callback(self._after_set)
        self._configured = False
        # Handles: created in on_configure, destroyed in on_cleanup.
        self._body: DynamixelBody | None = None
        self._loop: ControlLoop | None = None
        self._diag_timer: Timer | None = None
        self._joint_pub: Publisher[JointState] | None = None
        self._diag_pub: Publisher[DiagnosticArray] | None = None
        self._command_sub: Subscription[JointState] | None = None
        self._reboot_srv: Service[Trigger.Request, Trigger.Response] | None = None
        self._crash_guard: Any = None  # rclpy GuardCondition: re-raises a cycle's failure
        # State of a configured node. The command is shared with the bus thread.
        self._cmd_lock = threading.Lock()
        self._active = False
        self._names: tuple[str, ...] = ()
        self._index: dict[str, int] = {}
        self._q_cmd: FloatArray = np.zeros(0)
        self._dq_cmd: FloatArray = np.zeros(0)
        self._new_command = False
        self._last_command_mono: float | None = None
        self._command_timeout_s = 0.5
        self._following = False
        self._failure: MotionGraphError | None = None
        self._crash: BaseException | None = None
        self._reported_errors: dict[str, tuple[str, ...]] = {}
        self._firings_logged = 0
        self._intake = JointCommandIntake()
        if get_bool(self, "autostart"):
            self._schedule_autostart()

    # ------------------------------------------------------------------ parameters
    def _after_set(self, params: Sequence[Parameter[Any]]) -> None:
        for p in params:
            if self._configured and p.name not in ("autostart", "use_sim_time"):
                self.get_logger().info(f"{p.name} takes effect on the next configure")

    # ------------------------------------------------------------------ lifecycle
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Load the servo config, connect (torque off), start measuring."""
        log = self.get_logger()
        try:
            body = self._connect()
        except MotionGraphError as exc:  # ConfigError carries FILE:LINE, BodyError the port
            log.error(f"configure failed: {exc}")
            self._release()
            return TransitionCallbackReturn.FAILURE
        except Exception as exc:  # rclpy would swallow it: say what happened first
            log.error(f"configure failed unexpectedly: {type(exc).__name__}: {exc}\n"
                      f"{traceback.format_exc()}")
            self._release()
            return TransitionCallbackReturn.ERROR
        # Plain publishers: the measured posture and the status matter while inactive too.
        self._joint_pub = self.create_publisher(JointState, "/joint_states", qos.JOINT_STATES)
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", qos.EVENTS)
        self._command_sub = self.create_subscription(
            JointState, "/joint_commands", self._on_command, qos.COMMANDS
        )
        self._reboot_srv = self.create_service(Trigger, "~/reboot", self._on_reboot)
        self._crash_guard = self.create_guard_condition(self._reraise)
        self._diag_timer = self.create_timer(get_float(self, "diagnostics_period_s"),
                                             self._publish_diagnostics)
        self._configured = True
        rate = get_float(self, "rate")
        self._start_loop(body, rate)
        d = body.diagnostics(report=False)  # /diagnostics shows its faults
        read = "fast sync read" if d.fast_sync_read else "sync read"
        log.info(f"configured: {len(self._names)} servos on {d.port} ({read}), torque off, "
                 f"cycle {rate:g} Hz")
        for w in d.warnings:
            log.warning(w)
        return TransitionCallbackReturn.SUCCESS

    def _connect(self) -> DynamixelBody:
        from motion_graph.bodies.dynamixel import DynamixelBody, load_servo_config

        path = get_str(self, "config") or str(default_config())
        config = load_servo_config(path)
        port = get_str(self, "port")
        if port:
            config = config.with_port(port)
        # Signals are run_node's: SIGINT, SIGTERM and SIGHUP end the spin, then close().
        body = DynamixelBody(config, cycle_s=1.0 / get_float(self, "rate"))
        self._body = body
        self._names = body.joint_names
        self._index = {n: i for i, n in enumerate(self._names)}
        self._command_timeout_s = config.safety.command_timeout_s
        reading = body.read()
        with self._cmd_lock:
            self._q_cmd = np.array(reading.q, dtype=float)
            self._dq_cmd = np.zeros(len(self._names))
            self._new_command = False
        self._reported_errors = {}
        self._failure = None
        return body

    def _start_loop(self, body: DynamixelBody, rate: float) -> None:
        sys.setswitchinterval(min(sys.getswitchinterval(), SWITCH_INTERVAL_S))
        priority = get_int(self, "realtime_priority")
        loop = ControlLoop(1.0 / rate, lambda missed: self._cycle(), priority=priority,
                           on_error=self._on_loop_error, name=f"{self._label}_bus")
        loop.start()
        self._loop = loop
        if loop.priority_error:
            text = (f"the bus loop runs at normal scheduling: SCHED_FIFO {priority} was refused "
                    f"({loop.priority_error}); on a busy computer a stall longer than "
                    "safety.watchdog_ms stops every servo. Give the process CAP_SYS_NICE or "
                    "an rtprio limit (ulimit -r, /etc/security/limits.conf), or set "
                    "realtime_priority 0")
            self.get_logger().warning(text)
            body.add_warning(text)
        elif loop.realtime:
            self.get_logger().info(f"bus loop at SCHED_FIFO {priority}")

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Torque on, every servo holding its measured posture."""
        body = self._body
        assert body is not None
        try:
            body.enable()
        except MotionGraphError as exc:
            self.get_logger().error(f"activate failed (torque stays off): {exc}")
            return TransitionCallbackReturn.FAILURE
        with self._cmd_lock:
            self._q_cmd = np.array(body.read().q, dtype=float)  # the command starts here
            self._dq_cmd = np.zeros_like(self._q_cmd)
            self._new_command = False
            self._last_command_mono = None
            self._following = False
            self._active = True
        self.get_logger().info("active: torque on, holding the measured posture")
        result: TransitionCallbackReturn = super().on_activate(state)
        return result

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Torque off; keeps measuring."""
        self._active = False
        if self._body is not None:
            self._body.disable()
            servos = self._body.diagnostics(report=False).servos  # /diagnostics shows faults
            on = [s.joint for s in servos if s.torque_enabled]
            if on:
                self.get_logger().error(f"torque off not confirmed by {', '.join(on)}")
        self.get_logger().info("inactive: torque off")
        result: TransitionCallbackReturn = super().on_deactivate(state)
        return result

    def torque_off(self) -> None:
        """Torque off and port closed at once, from any thread; the ROS handles stay."""
        body = self._body
        if body is not None:
            body.close()

    def close(self) -> None:
        """Torque off, port closed, handles freed (idempotent; for shutdown paths)."""
        had_body = self._body is not None
        self._release()
        if not had_body:
            return
        if self.context.ok():
            self.get_logger().info("shut down: torque off, port closed")
        else:  # after a signal: /rosout is gone, the console is not
            print(f"[{self._label}] shut down: torque off, port closed", file=sys.stderr)

    def _release(self) -> None:
        self._active = False
        body, loop = self._body, self._loop
        self._body = None  # the bus thread sees it and does nothing more
        if body is not None:
            body.close()  # torque off first, before anything else can fail
        self._loop = None
        if loop is not None:
            loop.stop()
        if self._diag_timer is not None:
            self.destroy_timer(self._diag_timer)
        self._diag_timer = None
        for pub in (self._joint_pub, self._diag_pub):
            if pub is not None:
                self.destroy_publisher(pub)
        self._joint_pub = self._diag_pub = None
        if self._command_sub is not None:
            self.destroy_subscription(self._command_sub)
        self._command_sub = None
        if self._reboot_srv is not None:
            self.destroy_service(self._reboot_srv)
        self._reboot_srv = None
        if self._crash_guard is not None:
            self.destroy_guard_condition(self._crash_guard)
        self._crash_guard = None
        self._configured = False

    # ------------------------------------------------------------------ commands
    def _on_command(self, msg: JointState) -> None:
        if not self._active:
            return  # a command from before activation must not move the robot
        with self._cmd_lock:
            command = self._intake.take(msg, self._names, self._index, self._q_cmd,
                                        self._dq_cmd, self.get_logger())
            if command is None:
                return
            self._q_cmd, self._dq_cmd = command
            self._new_command = True
            self._last_command_mono = time.monotonic()
            first = not self._following
            self._following = True
        if first:
            self.get_logger().info("commands received; following them")

    # ------------------------------------------------------------------ cycle (bus thread)
    def _cycle(self) -> None:
        body = self._body
        if body is None or self._failure is not None:
            return
        with self._cmd_lock:
            command = (self._q_cmd, self._dq_cmd) if self._active and self._new_command else None
            self._new_command = False
        try:
            reading = body.read()
            if command is not None:
                body.send(*command)
        except MotionGraphError as exc:
            self._failure = exc  # the executor deactivates (see _publish_diagnostics)
            body.disable()
            self.get_logger().error(f"the servo bus failed: {exc}; torque off, deactivating")
            return
        last = self._last_command_mono
        if (self._active and self._following and last is not None
                and time.monotonic() - last > self._command_timeout_s):
            self._following = False
            self.get_logger().info(
                f"no /joint_commands for {self._command_timeout_s:g} s: holding the measured "
                "posture")
        pub = self._joint_pub
        if pub is not None:
            stamp = self.get_clock().now().to_msg()
            pub.publish(joint_state_msg(self._names, reading.q, reading.dq, stamp))

    def _on_loop_error(self, exc: BaseException) -> None:
        """A cycle raised: torque off now, then end the spin with it (exit code 1)."""
        body = self._body
        if body is not None:
            body.close()
        if self._crash is None:
            self._crash = exc
            if self._crash_guard is not None:
                self._crash_guard.trigger()

    def _reraise(self) -> None:
        if self._crash is not None:
            raise self._crash

    # ------------------------------------------------------------------ diagnostics
    def _publish_diagnostics(self) -> None:
        if self._failure is not None and self._active:
            self._failure = None
            self.trigger_deactivate()
        body = self._body
        if body is None or self._diag_pub is None:
            return
        diag = body.diagnostics()
        for s in diag.servos:
            errors = s.hardware_errors
            if errors and self._reported_errors.get(s.joint) != errors:
                self.get_logger().error(
                    f"{s.joint} (id {s.id}): hardware error {', '.join(errors)}; "
                    f"call ~/reboot to clear it")
            elif not errors and s.joint in self._reported_errors:
                self.get_logger().info(f"{s.joint} (id {s.id}): hardware error cleared")
            if errors:
                self._reported_errors[s.joint] = errors
            else:
                self._reported_errors.pop(s.joint, None)
        if diag.watchdog_firings > self._firings_logged and diag.warnings:
            self._firings_logged = diag.watchdog_firings
            self.get_logger().warning(diag.warnings[0])
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status = bus_diagnostics_msgs(diag, self.get_name())
        self._diag_pub.publish(arr)

    # ------------------------------------------------------------------ reboot
    def _on_reboot(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        body = self._body
        if body is None:
            response.success = False
            response.message = "not configured"
            return response
        servos = body.diagnostics(report=False).servos  # /diagnostics shows the faults
        broken = [(s.joint, s.id) for s in servos if s.hardware_error]
        if not broken:
            response.success = True
            response.message = "no servo reports a hardware error; nothing rebooted"
            return response
        done, failed = [], []
        for joint, sid in broken:
            self.get_logger().warning(f"rebooting {joint} (id {sid}) on request")
            try:
                body.reboot(joint)
            except MotionGraphError as exc:
                failed.append(f"{joint} (id {sid}): {exc}")
            else:
                done.append(f"{joint} (id {sid})")
        parts = []
        if done:
            parts.append("rebooted " + ", ".join(done))
        if failed:
            parts.append("failed: " + "; ".join(failed))
            self.get_logger().error("reboot failed: " + "; ".join(failed))
        response.success = not failed
        response.message = "; ".join(parts)
        return response


def main(args: Sequence[str] | None = None) -> int:
    """Entry point of the ``dynamixel_node`` executable.

    :func:`~motion_graph.ros.entry.run_node` ends the spin on SIGINT, SIGTERM and SIGHUP and
    turns torque off (:meth:`DynamixelNode.torque_off`) before anything else (on SIGHUP
    from the thread that sees it), then frees the node (:meth:`DynamixelNode.close`).
    """
    return run_node("dynamixel_node", DynamixelNode, args, release=DynamixelNode.close,
                    stop=DynamixelNode.torque_off, shutdown_signals=(signal.SIGHUP,))


if __name__ == "__main__":
    sys.exit(main())

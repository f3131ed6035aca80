"""``dynamixel_node``: a lifecycle node (``dynamixel``) driving DYNAMIXEL servos as a robot.

It wraps :class:`~motion_graph.bodies.dynamixel.DynamixelBody` (see ``docs/dynamixel.md``):
it takes joint commands on ``/joint_commands`` (``sensor_msgs/JointState``, joints matched
by name, unknown names ignored), runs one bus cycle per ``1 / rate`` (group read of
positions and velocities, then, when a new command came, one Sync Write of the goals) and
publishes the measured posture on ``/joint_states`` and the bus and servo status on
``/diagnostics``.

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
and rate limited by the driver. ``velocity`` is accepted and not used (position control).

Safety: torque goes off on deactivate, cleanup, shutdown, Ctrl-C (SIGINT), SIGTERM,
SIGHUP and when the process dies of an exception (``close()`` in ``main``'s ``finally``,
plus the driver's ``atexit`` hook); the servos' Bus Watchdog stops them if this process
stops talking to them while torque is on. A hardware error is reported on ``/diagnostics``
(level ERROR) and handled by the config's ``on_hardware_error``; only ``~/reboot`` clears it.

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
    ``autostart`` (bool, false): configure and activate at start-up by itself.
"""

from __future__ import annotations

import signal
import sys
import time
import traceback
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import rclpy
import rclpy.exceptions
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.lifecycle import LifecycleState, TransitionCallbackReturn
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from motion_graph.errors import MotionGraphError
from motion_graph.ros import qos
from motion_graph.ros.conversions import (
    bus_diagnostics_msgs,
    joint_state_msg,
)
from motion_graph.ros.joint_command_intake import JointCommandCounters, JointCommandIntake
from motion_graph.ros.lifecycle_base import ReleasingLifecycleNode
from motion_graph.ros.params import ParamSpec, declare, get_bool, get_float, get_str

NODE_NAME = "dynamixel"

PARAMETERS = (
    ParamSpec("config", "", "servo config file (config/servos/*.yaml); empty: the shipped "
              "servo_humanoid.yaml; read at configure", "string"),
    ParamSpec("port", "", "serial port, overriding the config's bus.port; empty: the "
              "config's; read at configure", "string"),
    ParamSpec("rate", 100.0, "bus cycles (read, write) and /joint_states per second [Hz]; "
              "read at configure", min=1.0, max=1000.0),
    ParamSpec("diagnostics_period_s", 1.0, "/diagnostics period [s]; read at configure",
              min=0.05, max=60.0),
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

    def __init__(self, node_name: str = NODE_NAME, **kwargs: object) -> None:
        super().__init__(node_name, **kwargs)  # type: ignore[arg-type]
        self._label = self.get_name()  # for messages once the node's handle is gone
        declare(self, PARAMETERS)
        self.add_post_set_parameters_callback(self._after_set)
        self._configured = False
        # Handles: created in on_configure, destroyed in on_cleanup.
        self._body = None  # DynamixelBody (imported at configure: it loads dynamixel_sdk)
        self._cycle_timer = None
        self._diag_timer = None
        self._joint_pub = None
        self._diag_pub = None
        self._command_sub = None
        self._reboot_srv = None
        # State of a configured node.
        self._active = False
        self._names: tuple[str, ...] = ()
        self._index: dict[str, int] = {}
        self._q_cmd = np.zeros(0)
        self._dq_cmd = np.zeros(0)
        self._new_command = False
        self._last_command_mono: float | None = None
        self._command_timeout_s = 0.5
        self._following = False
        self._reported_errors: dict[str, tuple[str, ...]] = {}
        self._intake = JointCommandIntake()
        if get_bool(self, "autostart"):
            self._schedule_autostart()

    # ------------------------------------------------------------------ parameters
    def _after_set(self, params: Sequence[Parameter]) -> None:
        for p in params:
            if self._configured and p.name not in ("autostart", "use_sim_time"):
                self.get_logger().info(f"{p.name} takes effect on the next configure")

    # ------------------------------------------------------------------ lifecycle
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Load the servo config, connect (torque off), start measuring."""
        log = self.get_logger()
        try:
            self._connect()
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
        rate = get_float(self, "rate")
        self._cycle_timer = self.create_timer(1.0 / rate, self._cycle)
        self._diag_timer = self.create_timer(get_float(self, "diagnostics_period_s"),
                                             self._publish_diagnostics)
        self._configured = True
        assert self._body is not None
        d = self._body.diagnostics()
        read = "fast sync read" if d.fast_sync_read else "sync read"
        log.info(f"configured: {len(self._names)} servos on {d.port} ({read}), torque off, "
                 f"cycle {rate:g} Hz")
        for w in d.warnings:
            log.warning(w)
        return TransitionCallbackReturn.SUCCESS

    def _connect(self) -> None:
        from motion_graph.bodies.dynamixel import DynamixelBody, load_servo_config

        path = get_str(self, "config") or str(default_config())
        config = load_servo_config(path)
        port = get_str(self, "port")
        if port:
            config = config.with_port(port)
        # Signals are rclpy's (SIGINT, SIGTERM) and main()'s (SIGHUP): each ends in close().
        body = DynamixelBody(config, handle_signals=False)
        self._body = body
        self._names = body.joint_names
        self._index = {n: i for i, n in enumerate(self._names)}
        self._command_timeout_s = config.safety.command_timeout_s
        reading = body.read()
        self._q_cmd = np.array(reading.q, dtype=float)
        self._dq_cmd = np.zeros(len(self._names))
        self._new_command = False
        self._reported_errors = {}

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Torque on, every servo holding its measured posture."""
        body = self._body
        assert body is not None
        try:
            body.enable()
        except MotionGraphError as exc:
            self.get_logger().error(f"activate failed (torque stays off): {exc}")
            return TransitionCallbackReturn.FAILURE
        self._q_cmd = np.array(body.read().q, dtype=float)  # the command starts here
        self._dq_cmd = np.zeros_like(self._q_cmd)
        self._new_command = False
        self._last_command_mono = None
        self._following = False
        self._active = True
        self.get_logger().info("active: torque on, holding the measured posture")
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Torque off; keeps measuring."""
        self._active = False
        if self._body is not None:
            self._body.disable()
            on = [s.joint for s in self._body.diagnostics().servos if s.torque_enabled]
            if on:
                self.get_logger().error(f"torque off not confirmed by {', '.join(on)}")
        self.get_logger().info("inactive: torque off")
        return super().on_deactivate(state)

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
        body = self._body
        self._body = None
        if body is not None:
            body.close()  # torque off first, before anything else can fail
        for timer in (self._cycle_timer, self._diag_timer):
            if timer is not None:
                self.destroy_timer(timer)
        self._cycle_timer = self._diag_timer = None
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
        self._configured = False

    # ------------------------------------------------------------------ commands
    def _on_command(self, msg: JointState) -> None:
        if not self._active:
            return  # a command from before activation must not move the robot
        command = self._intake.take(msg, self._names, self._index, self._q_cmd, self._dq_cmd,
                                    self.get_logger())
        if command is None:
            return
        self._q_cmd, self._dq_cmd = command
        self._new_command = True
        self._last_command_mono = time.monotonic()
        if not self._following:
            self._following = True
            self.get_logger().info("commands received; following them")

    # ------------------------------------------------------------------ cycle
    def _cycle(self) -> None:
        body = self._body
        if body is None:
            return
        try:
            reading = body.read()
            if self._active and self._new_command:
                self._new_command = False
                body.send(self._q_cmd, self._dq_cmd)
        except MotionGraphError as exc:
            self.get_logger().error(f"the servo bus failed: {exc}; deactivating (torque off)")
            if self._active:
                self.trigger_deactivate()
            return
        last = self._last_command_mono
        if (self._active and self._following and last is not None
                and time.monotonic() - last > self._command_timeout_s):
            self._following = False
            self.get_logger().info(
                f"no /joint_commands for {self._command_timeout_s:g} s: holding the measured "
                "posture")
        if self._joint_pub is not None:
            stamp = self.get_clock().now().to_msg()
            self._joint_pub.publish(joint_state_msg(self._names, reading.q, reading.dq, stamp))

    # ------------------------------------------------------------------ diagnostics
    def _publish_diagnostics(self) -> None:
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
        broken = [(s.joint, s.id) for s in body.diagnostics().servos if s.hardware_error]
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


def _hangup(signum: int, frame: object) -> None:
    """SIGHUP (terminal closed): shut down like SIGTERM, through main()'s cleanup."""
    rclpy.try_shutdown()


def main(args: Sequence[str] | None = None) -> int:
    """Entry point of the ``dynamixel_node`` executable.

    rclpy's handlers take SIGINT and SIGTERM and this one SIGHUP; each ends the spin, and
    the ``finally`` block turns torque off and closes the port before anything else (so not
    :func:`motion_graph.ros.entry.run_node`, which first waits up to 1 s for the executor).
    """
    rclpy.init(args=args)
    signal.signal(signal.SIGHUP, _hangup)
    executor = SingleThreadedExecutor()
    node: DynamixelNode | None = None
    code = 0
    try:
        node = DynamixelNode()
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except rclpy.exceptions.InvalidParameterValueException as exc:
        print(f"dynamixel_node: error: {exc}", file=sys.stderr)
        code = 1
    except Exception:
        if rclpy.ok():  # a real failure; after a SIGINT, a callback may race the shutdown
            raise
    finally:
        if node is not None:
            node.close()  # torque off first
        executor.shutdown(timeout_sec=1.0)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())

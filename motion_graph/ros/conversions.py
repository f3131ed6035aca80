"""All conversions between ROS messages and the core's types, in one place.

Every function that reads a message validates it at the boundary: non-finite numbers and
zero or non-normalised quaternions are rejected with a :class:`MessageError` saying which
field is wrong, so bad data is counted and never reaches the graph or the IK.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point, PointStamped, PoseStamped, Quaternion, TransformStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import ColorRGBA, Float64MultiArray, String
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
from visualization_msgs.msg import Marker, MarkerArray

from motion_graph.errors import MotionGraphError
from motion_graph.geometry import Pose, matrix_to_quat_xyzw, quat_xyzw_to_matrix

if TYPE_CHECKING:  # only for annotations: importing it loads dynamixel_sdk
    from motion_graph.bodies.dynamixel import BusDiagnostics, ServoStatus

try:  # ROS4HRI's message, when installed (it is not on PyPI)
    from hri_msgs.msg import IdsList as _IdsList
except ImportError:  # pragma: no cover - depends on the machine
    _IdsList = None

QUAT_NORM_TOLERANCE = 1e-3
"""Quaternions whose norm differs from 1 by more than this are rejected (smaller: normalised)."""


class MessageError(MotionGraphError):
    """A message carried data the package does not accept; says which field and why."""


# ---------------------------------------------------------------------------- time
def time_to_s(stamp: Time) -> float:
    """A ROS time stamp as seconds [s]."""
    return float(stamp.sec) + 1e-9 * float(stamp.nanosec)


def s_to_time(t_s: float) -> Time:
    """Seconds [s] as a ROS time stamp (rounded to the nearest nanosecond)."""
    # Round the whole time to integer ns first: rounding only the fraction could give
    # 1e9 ns, and wrapping that to 0 without carrying would move the stamp back by 1 s.
    ns = round(t_s * 1e9)
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def clock_msg(t_s: float) -> Clock:
    """A ``/clock`` message holding time ``t_s`` [s]."""
    return Clock(clock=s_to_time(t_s))


# ---------------------------------------------------------------------------- geometry
def _finite(values: Sequence[float], what: str) -> None:
    if not all(math.isfinite(v) for v in values):
        raise MessageError(f"{what} has a NaN or inf: {list(values)}")


def quaternion_msg_to_matrix(q: Quaternion, what: str = "rotation") -> np.ndarray:
    """A quaternion message as a rotation matrix, validated.

    Raises:
        MessageError: Non-finite, zero or not normalised (beyond QUAT_NORM_TOLERANCE).
    """
    xyzw = (q.x, q.y, q.z, q.w)
    _finite(xyzw, what)
    n = math.sqrt(sum(c * c for c in xyzw))
    if abs(n - 1.0) > QUAT_NORM_TOLERANCE:
        raise MessageError(f"{what} is not a unit quaternion (norm {n:.6g}); expected norm 1")
    return quat_xyzw_to_matrix(np.array(xyzw) / n)


def transform_msg_to_pose(msg: TransformStamped) -> tuple[str, str, Pose, float]:
    """A TF transform as ``(parent, child, T_parent_from_child, stamp_s)``, validated.

    Raises:
        MessageError: Empty frame names, non-finite translation, bad quaternion.
    """
    parent = msg.header.frame_id.lstrip("/")
    child = msg.child_frame_id.lstrip("/")
    if not parent or not child:
        raise MessageError(f"transform with empty frame name (parent {parent!r}, child {child!r})")
    if parent == child:
        raise MessageError(f"transform from frame {parent!r} to itself")
    t = msg.transform.translation
    p = (t.x, t.y, t.z)
    _finite(p, f"translation of {parent}->{child}")
    R = quaternion_msg_to_matrix(msg.transform.rotation, f"rotation of {parent}->{child}")
    return parent, child, Pose(np.array(p, dtype=float), R), time_to_s(msg.header.stamp)


def pose_to_transform_msg(pose: Pose, parent: str, child: str, stamp: Time) -> TransformStamped:
    """``T_parent_from_child`` as a TF transform message."""
    msg = TransformStamped()
    msg.header.frame_id = parent
    msg.header.stamp = stamp
    msg.child_frame_id = child
    msg.transform.translation.x, msg.transform.translation.y, msg.transform.translation.z = (
        float(pose.p[0]), float(pose.p[1]), float(pose.p[2]),
    )
    x, y, z, w = matrix_to_quat_xyzw(pose.R)
    r = msg.transform.rotation
    r.x, r.y, r.z, r.w = float(x), float(y), float(z), float(w)
    return msg


def rotations_to_quats_xyzw(R: np.ndarray) -> np.ndarray:
    """Rotation matrices (k, 3, 3) as unit quaternions (k, 4) ``(x, y, z, w)``, vectorised.

    Uses the component magnitudes from the diagonal and the signs from the off-diagonal
    differences (w >= 0); accurate to ~1e-8, enough for TF output.
    """
    r = np.asarray(R, dtype=float)
    d0, d1, d2 = r[:, 0, 0], r[:, 1, 1], r[:, 2, 2]
    q = np.empty((r.shape[0], 4))
    q[:, 3] = 0.5 * np.sqrt(np.maximum(0.0, 1.0 + d0 + d1 + d2))
    q[:, 0] = 0.5 * np.sqrt(np.maximum(0.0, 1.0 + d0 - d1 - d2))
    q[:, 1] = 0.5 * np.sqrt(np.maximum(0.0, 1.0 - d0 + d1 - d2))
    q[:, 2] = 0.5 * np.sqrt(np.maximum(0.0, 1.0 - d0 - d1 + d2))
    q[:, 0] = np.copysign(q[:, 0], r[:, 2, 1] - r[:, 1, 2])
    q[:, 1] = np.copysign(q[:, 1], r[:, 0, 2] - r[:, 2, 0])
    q[:, 2] = np.copysign(q[:, 2], r[:, 1, 0] - r[:, 0, 1])
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return q


def transform_msgs(
    parents: Sequence[str], children: Sequence[str], p: np.ndarray, R: np.ndarray,
    stamp: Time,
) -> list[TransformStamped]:
    """Many ``T_parent_from_child`` at once: positions (k, 3) [m], rotations (k, 3, 3)."""
    quats = rotations_to_quats_xyzw(R).tolist()
    out = []
    for parent, child, (x, y, z), (qx, qy, qz, qw) in zip(
        parents, children, np.asarray(p, dtype=float).tolist(), quats, strict=True
    ):
        msg = TransformStamped()
        msg.header.frame_id = parent
        msg.header.stamp = stamp
        msg.child_frame_id = child
        t = msg.transform.translation
        t.x, t.y, t.z = x, y, z
        r = msg.transform.rotation
        r.x, r.y, r.z, r.w = qx, qy, qz, qw
        out.append(msg)
    return out


def pose_stamped_to_pose(msg: PoseStamped) -> tuple[str, Pose, float]:
    """A PoseStamped as ``(frame_id, pose, stamp_s)``, validated."""
    q = msg.pose.position
    p = (q.x, q.y, q.z)
    _finite(p, "pose.position")
    R = quaternion_msg_to_matrix(msg.pose.orientation, "pose.orientation")
    return msg.header.frame_id.lstrip("/"), Pose(np.array(p, dtype=float), R), time_to_s(
        msg.header.stamp
    )


def point_stamped_to_pose(msg: PointStamped) -> tuple[str, Pose, float]:
    """A PointStamped as ``(frame_id, pose with identity rotation, stamp_s)``, validated."""
    q = msg.point
    p = (q.x, q.y, q.z)
    _finite(p, "point")
    return msg.header.frame_id.lstrip("/"), Pose(np.array(p, dtype=float), np.eye(3)), time_to_s(
        msg.header.stamp
    )


def point_stamped_msg(p: Sequence[float] | np.ndarray, frame_id: str, stamp: Time) -> PointStamped:
    """A position [m] in ``frame_id`` as a PointStamped (e.g. a person-part override).

    Raises:
        MessageError: A non-finite coordinate.
    """
    x, y, z = (float(v) for v in p)
    _finite((x, y, z), "point")
    msg = PointStamped()
    msg.header.frame_id = frame_id
    msg.header.stamp = stamp
    msg.point = Point(x=x, y=y, z=z)
    return msg


# ---------------------------------------------------------------------------- people (REP-155)
TRACKED_BODIES_TOPIC = "/humans/bodies/tracked"
"""ROS4HRI (REP-155) topic listing the ids of the currently tracked bodies."""

TRACKED_IDS_TYPE: type = _IdsList if _IdsList is not None else String
"""Message type of :data:`TRACKED_BODIES_TOPIC`: ROS4HRI's ``hri_msgs/msg/IdsList`` when
``hri_msgs`` is installed, else ``std_msgs/msg/String`` holding the ids comma-separated
(``"1,2"``; ``""`` for nobody). hri_msgs is not installable from PyPI, so on machines with
ROS from PyPI wheels it is the String form."""


def person_frame(part: str, person_id: str) -> str:
    """REP-155 frame name of a body part of a tracked body: ``head_<id>``, ``r_wrist_<id>``."""
    return f"{part}_{person_id}"


def tracked_ids_msg(ids: Sequence[str], stamp: Time) -> object:
    """The tracked ids as a :data:`TRACKED_IDS_TYPE` message."""
    if _IdsList is not None:
        msg = _IdsList()
        msg.header.stamp = stamp
        msg.ids = [str(i) for i in ids]
        return msg
    return String(data=",".join(str(i) for i in ids))


def tracked_ids_from_msg(msg: object) -> tuple[str, ...]:
    """The ids in a :data:`TRACKED_IDS_TYPE` message (either form), validated.

    Raises:
        MessageError: An empty id, or an id with characters not allowed in a frame name.
    """
    if isinstance(msg, String):
        raw = [s.strip() for s in msg.data.split(",")] if msg.data.strip() else []
    else:
        raw = [str(s) for s in getattr(msg, "ids", ())]
    for i in raw:
        if not i or not all(c.isalnum() or c == "_" for c in i):
            raise MessageError(
                f"tracked id {i!r} is not a valid frame-name suffix (letters, digits, _)"
            )
    return tuple(raw)


def person_transforms(
    parts: Mapping[str, Pose], person_id: str, world_frame: str, stamp: Time
) -> list[TransformStamped]:
    """A person's body parts (world poses) as REP-155 TF transforms ``world -> <part>_<id>``."""
    return [
        pose_to_transform_msg(pose, world_frame, person_frame(part, person_id), stamp)
        for part, pose in parts.items()
    ]


# ---------------------------------------------------------------------------- joints
def joint_state_msg(
    names: Sequence[str], q: np.ndarray, dq: np.ndarray | None, stamp: Time
) -> JointState:
    """Joint positions [rad] and velocities [rad/s] as a JointState."""
    msg = JointState()
    msg.header.stamp = stamp
    msg.name = list(names)
    msg.position = [float(v) for v in q]
    if dq is not None:
        msg.velocity = [float(v) for v in dq]
    return msg


def joint_state_to_arrays(
    msg: JointState, index: Mapping[str, int], q_out: np.ndarray, dq_out: np.ndarray | None = None
) -> int:
    """Copy a JointState into ``q_out`` (and ``dq_out``) by joint name.

    Joints the message does not name keep their values; names not in ``index`` are ignored.

    Args:
        msg: The message.
        index: Joint name -> position in the output arrays.
        q_out: Joint positions [rad], written in place.
        dq_out: Joint velocities [rad/s], written in place (when the message has them).

    Returns:
        How many joints were written.

    Raises:
        MessageError: Length mismatch or non-finite values (nothing is written then).
    """
    names = list(msg.name)
    pos = list(msg.position)
    vel = list(msg.velocity)
    if len(pos) != len(names):
        raise MessageError(f"JointState has {len(names)} names but {len(pos)} positions")
    if vel and len(vel) != len(names):
        raise MessageError(f"JointState has {len(names)} names but {len(vel)} velocities")
    _finite(pos, "JointState.position")
    if vel:
        _finite(vel, "JointState.velocity")
    n = 0
    for k, name in enumerate(names):
        i = index.get(name)
        if i is None:
            continue
        q_out[i] = pos[k]
        if dq_out is not None and vel:
            dq_out[i] = vel[k]
        n += 1
    return n


def forward_command_msg(q: np.ndarray) -> Float64MultiArray:
    """Joint positions [rad] for a ros2_control forward position controller."""
    msg = Float64MultiArray()
    msg.data = [float(v) for v in q]
    return msg


def joint_trajectory_msg(
    names: Sequence[str], q: np.ndarray, dq: np.ndarray, time_from_start_s: float, stamp: Time
) -> JointTrajectory:
    """A one-point JointTrajectory for a ros2_control joint trajectory controller."""
    msg = JointTrajectory()
    msg.header.stamp = stamp
    msg.joint_names = list(names)
    pt = JointTrajectoryPoint()
    pt.positions = [float(v) for v in q]
    pt.velocities = [float(v) for v in dq]
    ns = round(time_from_start_s * 1e9)
    pt.time_from_start.sec = ns // 1_000_000_000
    pt.time_from_start.nanosec = ns % 1_000_000_000
    msg.points = [pt]
    return msg


# ---------------------------------------------------------------------------- diagnostics
def diagnostic_status(
    name: str, level: int, message: str, values: Mapping[str, object], hardware_id: str = ""
) -> DiagnosticStatus:
    """A DiagnosticStatus with key/value pairs (values are printed with ``str``)."""
    st = DiagnosticStatus()
    st.name = name
    st.level = bytes([level]) if isinstance(DiagnosticStatus().level, bytes) else level
    st.message = message
    st.hardware_id = hardware_id
    st.values = [KeyValue(key=str(k), value=str(v)) for k, v in values.items()]
    return st


DIAG_OK, DIAG_WARN, DIAG_ERROR = 0, 1, 2
"""``diagnostic_msgs/DiagnosticStatus`` levels."""


def _fmt(value: float | None, unit: str, digits: int = 1) -> str:
    return "unknown" if value is None else f"{value:.{digits}f} {unit}"


def servo_status_msg(servo: ServoStatus, node: str, port: str) -> DiagnosticStatus:
    """The status of one Dynamixel servo (``BusDiagnostics.servos[i]``) as a DiagnosticStatus.

    Level ERROR for a hardware error or a servo that does not answer, WARN for a failed last
    read or a fired bus watchdog (its message then says after what stall), else OK. Each
    hardware error bit is its own key (``error overload: True``), next to temperature
    [degC], input voltage [V], effort, position and goal [rad], and every counter of
    :class:`~motion_graph.bodies.dynamixel.ServoStatus` (timeouts, CRC errors, bad replies,
    status errors, reconnects, bad blocks, suspect reads, watchdog firings).

    Args:
        servo: The servo's status.
        node: Node name, the prefix of the status name.
        port: Serial port (part of the hardware id).
    """
    from motion_graph.bodies.dynamixel.control_table import HARDWARE_ERROR_BITS

    if servo.hardware_error:
        level, message = DIAG_ERROR, "hardware error: " + ", ".join(servo.hardware_errors)
    elif not servo.online:
        level, message = DIAG_ERROR, servo.message or "not answering"
    elif not servo.read_ok or servo.watchdog_error:
        level, message = DIAG_WARN, servo.message or "last read failed"
    else:
        level, message = DIAG_OK, "torque on" if servo.torque_enabled else "torque off"
    torque = "unknown" if servo.torque_enabled is None else str(servo.torque_enabled)
    values: dict[str, object] = {
        "joint": servo.joint,
        "id": servo.id,
        "model": servo.model,
        "firmware": "unknown" if servo.firmware is None else servo.firmware,
        "online": servo.online,
        "torque enabled": torque,
        "hardware errors": ", ".join(servo.hardware_errors) or "none",
    }
    for name, bit in HARDWARE_ERROR_BITS.items():
        values[f"error {name}"] = bool(servo.hardware_error & bit)
    effort_digits = 0 if servo.effort_unit == "mA" else 1
    values.update({
        "temperature": _fmt(servo.temperature_c, "degC", 0),
        "input voltage": _fmt(servo.input_voltage_v, "V"),
        "effort": _fmt(servo.effort, servo.effort_unit, effort_digits),
        "position [rad]": f"{servo.position_rad:.4f}",
        "velocity [rad/s]": f"{servo.velocity_rad_s:.3f}",
        "goal [rad]": "none" if servo.goal_rad is None else f"{servo.goal_rad:.4f}",
        "last read ok": servo.read_ok,
        "read age [s]": f"{servo.age_s:.3f}" if math.isfinite(servo.age_s) else "never",
        "bus watchdog fired": servo.watchdog_error,
        "timeouts": servo.timeouts,
        "crc errors": servo.crc_errors,
        "bad replies": servo.bad_replies,
        "status errors": servo.status_errors,
        "reconnects": servo.reconnects,
        "bad blocks": servo.bad_blocks,
        "suspect reads": servo.suspect_reads,
        "watchdog firings": servo.watchdog_firings,
        "last problem": servo.message or "none",
    })
    return diagnostic_status(f"{node}: {servo.joint} (id {servo.id})", level, message, values,
                             hardware_id=f"dynamixel {servo.id} on {port}")


def bus_diagnostics_msgs(diag: BusDiagnostics, node: str) -> list[DiagnosticStatus]:
    """A Dynamixel bus's status (``DynamixelBody.diagnostics()``) as DiagnosticStatus messages.

    The first is the bus: level ERROR when the port is closed or a hardware error holds the
    body; else WARN while there are warnings (recent faults such as a fired bus watchdog,
    with the servos and the stall, and set-up problems; the newest is the message), driving
    or idle; else OK (a stale command stream too: an idle robot holding its posture). Its
    keys include every counter of :class:`~motion_graph.bodies.dynamixel.BusDiagnostics`.
    Then one status per servo (:func:`servo_status_msg`), in joint order.

    Args:
        diag: The bus diagnostics.
        node: Node name, the prefix of every status name.
    """
    if not diag.port_open:
        level, message = DIAG_ERROR, f"port closed: {diag.last_error or 'reopening'}"
    elif diag.hold_reason is not None:
        level, message = DIAG_ERROR, f"holding: {diag.hold_reason}"
    elif diag.warnings:
        level, message = DIAG_WARN, diag.warnings[0]
    elif diag.stale:  # normal for an idle robot: not a warning
        level, message = DIAG_OK, "torque on, no commands: holding the measured posture"
    else:
        level, message = DIAG_OK, "torque on" if diag.enabled else "torque off"
    t = diag.timing
    values: dict[str, object] = {
        "port": diag.port,
        "port open": diag.port_open,
        "enabled (torque on)": diag.enabled,
        "read": "fast sync read" if diag.fast_sync_read else "sync read",
        "hold reason": diag.hold_reason or "none",
        "commands stale": diag.stale,
        "port losses": diag.port_losses,
        "reconnects": diag.reconnects,
        "fast read failures": diag.fast_read_failures,
        "commands ignored": diag.commands_ignored,
        "goals skipped": diag.goals_skipped,
        "stale holds": diag.stale_holds,
        "bad blocks": diag.bad_blocks,
        "suspect reads": diag.suspect_reads,
        "watchdog firings": diag.watchdog_firings,
        "longest stall [ms]": f"{diag.longest_stall_ms:.0f}",
        "latency timer [ms]": diag.latency_timer_ms,
        "usb latency timer [ms]": (
            "unknown" if diag.usb_latency_timer_ms is None else diag.usb_latency_timer_ms
        ),
        "write mean / max [ms]": f"{t.write.mean_ms:.3f} / {t.write.max_ms:.3f}",
        "read mean / max [ms]": f"{t.read.mean_ms:.3f} / {t.read.max_ms:.3f}",
        "extra mean / max [ms]": f"{t.extra.mean_ms:.3f} / {t.extra.max_ms:.3f}",
        "cycles": t.read.count,
        "warnings": "; ".join(diag.warnings) or "none",
        "last error": diag.last_error or "none",
    }
    bus = diagnostic_status(f"{node}: bus", level, message, values, hardware_id=diag.port)
    return [bus, *(servo_status_msg(s, node, diag.port) for s in diag.servos)]


# ---------------------------------------------------------------------------- markers
def _colour(r: float, g: float, b: float, a: float = 1.0) -> ColorRGBA:
    return ColorRGBA(r=r, g=g, b=b, a=a)


def target_markers(
    frame: str,
    stamp: Time,
    targets: Mapping[str, tuple[np.ndarray, bool]],
    paths: Mapping[str, np.ndarray],
) -> MarkerArray:
    """Markers for the targets (spheres, green when valid, grey when lost) and planned paths.

    Args:
        frame: Frame of every position (the world frame).
        stamp: Time stamp.
        targets: Output name -> (position [m], valid).
        paths: Part name -> planned positions [m], shape (k, 3).
    """
    arr = MarkerArray()
    for i, (name, (p, valid)) in enumerate(sorted(targets.items())):
        m = Marker()
        m.header.frame_id = frame
        m.header.stamp = stamp
        m.ns = "targets"
        m.id = i
        m.type = Marker.SPHERE
        m.action = Marker.ADD
        m.pose.position = Point(x=float(p[0]), y=float(p[1]), z=float(p[2]))
        m.pose.orientation.w = 1.0
        m.scale.x = m.scale.y = m.scale.z = 0.04
        m.color = _colour(0.2, 0.8, 0.3) if valid else _colour(0.5, 0.5, 0.5, 0.5)
        m.text = name
        arr.markers.append(m)
    for i, (name, pts) in enumerate(sorted(paths.items())):
        m = Marker()
        m.header.frame_id = frame
        m.header.stamp = stamp
        m.ns = "paths"
        m.id = i
        m.type = Marker.LINE_STRIP
        m.action = Marker.ADD
        m.pose.orientation.w = 1.0
        m.scale.x = 0.008
        m.color = _colour(0.9, 0.6, 0.1)
        m.points = [Point(x=float(a), y=float(b), z=float(c)) for a, b, c in pts]
        m.text = name
        arr.markers.append(m)
    return arr

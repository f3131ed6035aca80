"""Read a run back from an MCAP recording (the ``recorder`` node's files) for plots.

No ROS is needed: messages are decoded with ``mcap_ros2`` from the ``ros2msg`` schemas the
recorder stores. :func:`read_recording` collects the topics the ROS demo plots;
:func:`recording_to_run_log` turns them into a :class:`~motion_graph.demo.runner.RunLog`
(one row per ``/joint_states`` message), so :func:`~motion_graph.demo.plots.plot_run` draws
a ROS run exactly like a headless one:

* *measured*: the part's frame from the measured ``/joint_states`` (forward kinematics of
  the URDF placed at the part map's mount, as the motion node does);
* *desired*: the same frame from the newest ``/joint_commands`` (what was commanded);
* *target*: the TF frame ``target/<output>`` of the output the current state's motion of
  that part moves to (held while no newer sample came);
* *person*: the REP-155 frames ``<part>_<id>`` (NaN while absent for more than 0.5 s);
* *states*: from ``/motion_graph/state`` (latched: rows before the first message recorded
  show the state that message reports).

Times are on the recorder's receive clock, in seconds from ``t0_ns`` (default: the first
``/motion_graph/state`` message).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from motion_graph.behavior import BehaviorSpec
from motion_graph.demo.runner import PERSON_LOG_PARTS, RunLog
from motion_graph.errors import MotionGraphError
from motion_graph.geometry import FloatArray
from motion_graph.robot import PartMap, RobotModel

TARGET_PREFIX = "target/"
PERSON_STALE_S = 0.5
"""A person part with no transform for this long counts as absent in the plot [s]."""


class RecordingError(MotionGraphError):
    """The recording cannot be read, or lacks what is needed."""


@dataclass
class FrameTrack:
    """The transforms of one TF frame in the world frame, in receive order.

    Attributes:
        t: Receive times [s], shape (N,).
        p: Positions [m], shape (N, 3).
    """

    t: FloatArray
    p: FloatArray

    def at(self, t_s: FloatArray, stale_s: float = np.inf) -> FloatArray:
        """The newest position at or before each time (NaN before the first, or stale)."""
        out = np.full((len(t_s), 3), np.nan)
        if len(self.t) == 0:
            return out
        i = np.searchsorted(self.t, t_s, side="right") - 1
        ok = i >= 0
        ok[ok] &= (t_s[ok] - self.t[i[ok]]) <= stale_s
        out[ok] = self.p[i[ok]]
        return out


@dataclass
class Recording:
    """What the ROS demo needs from a recording.

    Attributes:
        path: The file.
        counts: Messages per topic.
        t0_ns: Time zero on the recorder's clock [ns].
        states: ``(t [s], state)`` for every ``/motion_graph/state`` message.
        joint_names: Joint order of the ``q`` arrays (from the first ``/joint_states``).
        joint_t: ``/joint_states`` receive times [s], (N,).
        joint_q: Measured positions [rad], (N, n).
        command_t: ``/joint_commands`` receive times [s], (M,).
        command_q: Commanded positions [rad], (M, n) (same joint order).
        frames: World-frame TF tracks by child frame (``target/...``, ``head_1`` ...).
        diagnostics: The key-values of the last ``/diagnostics`` status of the motion
            engine (name ending in ``motion engine``), e.g. ``missed deadlines total``.
    """

    path: Path
    counts: dict[str, int]
    t0_ns: int
    states: list[tuple[float, str]]
    joint_names: tuple[str, ...]
    joint_t: FloatArray
    joint_q: FloatArray
    command_t: FloatArray
    command_q: FloatArray
    frames: dict[str, FrameTrack] = field(default_factory=dict)
    diagnostics: dict[str, str] = field(default_factory=dict)

    def state_at(self, t_s: FloatArray) -> list[str]:
        """The behaviour state at each time ("" before the first state message)."""
        if not self.states:
            return [""] * len(t_s)
        st = np.array([t for t, _ in self.states])
        i = np.searchsorted(st, t_s, side="right") - 1
        return [self.states[k][1] if k >= 0 else "" for k in i]


def _ordered_q(names: Sequence[str], positions: Sequence[float],
               index: dict[str, int], last: FloatArray) -> FloatArray:
    q = last.copy()
    for n, v in zip(names, positions, strict=False):
        k = index.get(n)
        if k is not None:
            q[k] = float(v)
    return q


def read_recording(
    path: str | Path,
    *,
    world_frame: str = "world",
    t0_ns: int | None = None,
    joint_names: Sequence[str] | None = None,
) -> Recording:
    """Read the demo's topics from an MCAP file.

    Args:
        path: The recording.
        world_frame: Only ``/tf`` transforms whose parent is this frame are kept (people
            and targets; the robot's links hang off its own tree).
        t0_ns: Time zero on the recorder's clock [ns]; None: the first state message (or the
            first message of all when there is none).
        joint_names: Joint order of the arrays; None: the first ``/joint_states`` message's.

    Raises:
        RecordingError: The file is missing or unreadable, or has no ``/joint_states``.
    """
    try:
        # loaded only to read a recording
        from mcap.reader import make_reader
        from mcap_ros2.decoder import DecoderFactory
    except ImportError as exc:  # pragma: no cover - both are requirements
        raise RecordingError(f"reading MCAP needs mcap and mcap-ros2-support: {exc}") from exc
    p = Path(path)
    if not p.is_file():
        raise RecordingError(f"no recording at {p}")
    counts: dict[str, int] = {}
    states: list[tuple[int, str]] = []
    joints: list[tuple[int, Any]] = []
    commands: list[tuple[int, Any]] = []
    tracks: dict[str, tuple[list[int], list[tuple[float, float, float]]]] = {}
    diagnostics: dict[str, str] = {}
    first_ns: int | None = None
    topics = ("/motion_graph/state", "/joint_states", "/joint_commands", "/tf", "/diagnostics")
    try:
        with p.open("rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            for _schema, channel, message, msg in reader.iter_decoded_messages(topics=topics):
                topic = channel.topic
                t_ns = int(message.log_time)
                counts[topic] = counts.get(topic, 0) + 1
                first_ns = t_ns if first_ns is None else min(first_ns, t_ns)
                if topic == "/motion_graph/state":
                    states.append((t_ns, str(msg.data)))
                elif topic == "/joint_states":
                    joints.append((t_ns, msg))
                elif topic == "/joint_commands":
                    commands.append((t_ns, msg))
                elif topic == "/diagnostics":
                    for status in msg.status:
                        if str(status.name).endswith("motion engine"):
                            diagnostics = {str(kv.key): str(kv.value) for kv in status.values}
                else:
                    for tr in msg.transforms:
                        if tr.header.frame_id.lstrip("/") != world_frame:
                            continue
                        v = tr.transform.translation
                        ts, ps = tracks.setdefault(tr.child_frame_id, ([], []))
                        ts.append(t_ns)
                        ps.append((float(v.x), float(v.y), float(v.z)))
    except RecordingError:
        raise
    except Exception as exc:  # mcap raises assorted types for truncated or foreign files
        raise RecordingError(f"cannot read {p}: {type(exc).__name__}: {exc}") from exc
    if not joints:
        raise RecordingError(f"{p} has no /joint_states messages (topics: {counts or 'none'})")
    if t0_ns is None:
        t0_ns = min(states)[0] if states else int(first_ns or 0)
    names = tuple(joint_names) if joint_names is not None else tuple(joints[0][1].name)
    index = {n: i for i, n in enumerate(names)}

    def arrays(rows: list[tuple[int, Any]]) -> tuple[FloatArray, FloatArray]:
        rows = sorted(rows, key=lambda r: r[0])
        t = np.array([(r[0] - t0_ns) * 1e-9 for r in rows])
        q = np.zeros((len(rows), len(names)))
        last = np.zeros(len(names))
        for k, (_, m) in enumerate(rows):
            last = _ordered_q(m.name, m.position, index, last)
            q[k] = last
        return t, q

    jt, jq = arrays(joints)
    ct, cq = arrays(commands)
    frames = {}
    for name, (ts, ps) in tracks.items():
        order = np.argsort(ts, kind="stable")
        frames[name] = FrameTrack(
            (np.array(ts, dtype=float)[order] - t0_ns) * 1e-9, np.array(ps)[order])
    return Recording(
        path=p, counts=counts, t0_ns=int(t0_ns),
        states=[((t - t0_ns) * 1e-9, s) for t, s in sorted(states, key=lambda r: r[0])],
        joint_names=names, joint_t=jt, joint_q=jq, command_t=ct, command_q=cq, frames=frames,
        diagnostics=diagnostics,
    )


def part_targets(spec: BehaviorSpec, part: str) -> dict[str, str]:
    """State -> the output node its motion of ``part`` moves to (states that move it)."""
    out: dict[str, str] = {}
    for state in spec.machine.states:
        for m in state.motions:
            if m.part == part:
                out[state.name] = m.target
    return out


def _fk(robot: RobotModel, frame: str, q: FloatArray) -> FloatArray:
    """Frame positions [m] for each row of ``q`` (the robot's layout)."""
    out = np.full((len(q), 3), np.nan)
    for k in range(len(q)):
        out[k] = robot.frame_pose(q[k], frame)[0]
    return out


def _postures(robot: RobotModel, scalar: FloatArray) -> FloatArray:
    """Rows of scalar joint positions (``/joint_states``) as postures in the robot's layout."""
    layout = robot.layout
    if not layout.has_balls:
        return scalar
    return np.array([layout.from_scalar(row)[0] for row in scalar]).reshape(-1, robot.nq)


def recording_to_run_log(
    rec: Recording,
    spec: BehaviorSpec,
    robot: RobotModel,
    part_map: PartMap,
    *,
    part: str = "right_hand",
    person_id: str = "1",
    body: str = "ros",
    rate_hz: float = 0.0,
    t_from_s: float = -np.inf,
    t_to_s: float = np.inf,
) -> RunLog:
    """A :class:`RunLog` of ``part`` from a recording, one row per ``/joint_states``.

    Args:
        rec: The recording.
        spec: The behaviour that ran (its states say which target each state moves to).
        robot: The robot model placed like the motion node places it (``load_robot``).
        part_map: Its part map.
        part: The body part to log.
        person_id: Id of the person in the REP-155 frame names.
        body: Body label for the plot title.
        rate_hz: Control rate for the plot title.
        t_from_s: First time to keep [s].
        t_to_s: Last time to keep [s].

    Raises:
        RecordingError: The recording has no joint states in the time range, or a joint of
            the robot is missing from it.
    """
    names = robot.layout.scalar_names  # /joint_states name a ball joint's twin hinges
    missing = [n for n in names if n not in rec.joint_names]
    if missing:
        raise RecordingError(f"/joint_states lacks joints {missing} of {robot.name}")
    keep = (rec.joint_t >= t_from_s) & (rec.joint_t <= t_to_s)
    t = rec.joint_t[keep]
    if len(t) == 0:
        raise RecordingError("no /joint_states in the requested time range")
    n = len(t)
    frame = part_map.part(part).frame
    order = [rec.joint_names.index(j) for j in names]
    s_meas = rec.joint_q[keep][:, order]
    if len(rec.command_t):
        ci = np.clip(np.searchsorted(rec.command_t, t, side="right") - 1, 0, None)
        s_cmd = rec.command_q[ci][:, order]
        before = t < rec.command_t[0]
        s_cmd[before] = s_meas[before]
    else:
        s_cmd = s_meas.copy()
    q_meas, q_cmd = _postures(robot, s_meas), _postures(robot, s_cmd)
    measured = _fk(robot, frame, q_meas)
    desired = _fk(robot, frame, q_cmd)
    states = rec.state_at(t)
    # /motion_graph/state is latched: a recorder that subscribed late got the state current
    # at that time, so rows before the first message show that state.
    first = next((s for s in states if s), "")
    states = [s or first for s in states]
    targets = part_targets(spec, part)
    target = np.full((n, 3), np.nan)
    valid = np.zeros(n, dtype=bool)
    current = ""
    for k, st in enumerate(states):
        current = targets.get(st, current)
        track = rec.frames.get(TARGET_PREFIX + current) if current else None
        if track is not None:
            p = track.at(t[k:k + 1])[0]
            if np.isfinite(p).all():
                target[k] = p
                valid[k] = True
    person = {}
    for name in PERSON_LOG_PARTS:
        track = rec.frames.get(f"{name}_{person_id}")
        person[name] = (track.at(t, PERSON_STALE_S) if track is not None
                        else np.full((n, 3), np.nan))
    return RunLog(
        behavior=spec.name,
        body=body,
        rate_hz=rate_hz,
        t=t,
        states=states,
        parts=(part,),
        desired={part: desired},
        target={part: target},
        target_valid={part: valid},
        measured={part: measured},
        q_cmd=q_cmd,
        q_meas=q_meas,
        joint_names=tuple(robot.joint_names),
        lower=np.asarray(robot.lower, dtype=float).copy(),
        upper=np.asarray(robot.upper, dtype=float).copy(),
        person=person,
        params={},
        transitions=_transitions(rec.states, t_from_s, t_to_s),
        layout=robot.layout,
    )


def _transitions(states: Iterable[tuple[float, str]], t_from_s: float,
                 t_to_s: float) -> list[tuple[float, str, str]]:
    out: list[tuple[float, str, str]] = []
    last = ""
    for t, s in states:
        if s != last and t_from_s <= t <= t_to_s and last:
            out.append((t, last, s))
        last = s
    return out

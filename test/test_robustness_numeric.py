"""Numeric robustness: bad numbers stop at the boundary; the IK and the engine never emit NaN.

* ROS message conversions (TF, PoseStamped, PointStamped, JointState) reject NaN, infinity and
  zero or non-normalised quaternions with :class:`MessageError`; :class:`FrameBuffer` rejects
  and counts them; :class:`IkTargets` refuses non-finite targets.
* For ANY finite target (up to 1e300 m away), any posture inside the limits (singular,
  stretched, at the limits) and any ``dt`` in (1e-4, 0.1], every combination of IK parts,
  :meth:`IkSolver.step` returns finite joints inside the limits and a finite velocity.
* The engine tick, fed random finite person positions (far away, coincident with the torso,
  jumping), returns finite joints inside the limits.

Hypothesis runs derandomized with bounded examples (repeatable, a few seconds each).
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from motion_graph.behavior import load_behavior
from motion_graph.engine import MotionEngine
from motion_graph.geometry import Pose
from motion_graph.graph import StampedPose
from motion_graph.ik import IkSolver, IkTargetError
from motion_graph.robot import PartMap, RobotModel
from motion_graph.tf import FrameBuffer
from motion_graph.tf.errors import TransformError

ROOT = Path(__file__).resolve().parents[1]
PART_MAP = ROOT / "config" / "part_maps" / "character.yaml"
BEHAVIORS = sorted((ROOT / "config" / "behaviors").glob("*.yaml"))

pytestmark = pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")

NUMERIC = settings(
    max_examples=150,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)

BAD_FLOATS = st.sampled_from([math.nan, -math.nan, math.inf, -math.inf])
HUGE = st.sampled_from([1e6, -1e6, 1e12, 1e100, -1e300, 1.7e308, -1.7e308, 5e-324, 0.0])
ANY_FINITE = st.one_of(st.floats(-10.0, 10.0), HUGE,
                       st.floats(allow_nan=False, allow_infinity=False))
ANY_FLOAT = st.one_of(ANY_FINITE, BAD_FLOATS)


@pytest.fixture(scope="module")
def pose_part_map(robot: RobotModel) -> PartMap:
    """The character with a full-pose right hand, so orientation tasks are covered too."""
    text = PART_MAP.read_text(encoding="utf-8").replace(
        "right_hand: {frame: r_hand, task: position,", "right_hand: {frame: r_hand, task: pose,"
    )
    assert "task: pose" in text
    return PartMap.from_string(text, robot)


def _finite(xs: Any) -> bool:
    return all(math.isfinite(float(x)) for x in xs)


# ---------------------------------------------------------------------------------------------
# ROS message boundary

def _msgs() -> Any:
    pytest.importorskip("geometry_msgs.msg")
    pytest.importorskip("sensor_msgs.msg")
    from motion_graph.ros import conversions

    return conversions


QUATS = st.one_of(
    st.tuples(ANY_FLOAT, ANY_FLOAT, ANY_FLOAT, ANY_FLOAT),
    st.just((0.0, 0.0, 0.0, 0.0)),
    st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)),
    # unit quaternions, slightly scaled: accepted (normalised) within 1e-3, rejected beyond
    st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1), st.floats(0.1, 1),
              st.sampled_from([1.0, 1.0 + 5e-4, 1.0 - 5e-4, 1.01, 0.5, 2.0, 1e6])).map(
        lambda t: tuple(c * t[4] / math.sqrt(sum(x * x for x in t[:4])) for c in t[:4])),
)


def _quat_ok(q: tuple[float, ...]) -> bool:
    if not _finite(q):
        return False
    n = math.sqrt(sum(c * c for c in q))  # huge components: inf, rejected
    return abs(n - 1.0) <= 1e-3


def _check_rotation(R: np.ndarray) -> None:
    assert np.all(np.isfinite(R))
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-9)
    assert abs(np.linalg.det(R) - 1.0) < 1e-9


@NUMERIC
@given(p=st.tuples(ANY_FLOAT, ANY_FLOAT, ANY_FLOAT), q=QUATS)
def test_transform_messages_with_bad_numbers_are_rejected(p: tuple[float, ...],
                                                          q: tuple[float, ...]) -> None:
    conv = _msgs()
    from geometry_msgs.msg import TransformStamped

    msg = TransformStamped()
    msg.header.frame_id = "world"
    msg.child_frame_id = "head_1"
    t, r = msg.transform.translation, msg.transform.rotation
    t.x, t.y, t.z = p
    r.x, r.y, r.z, r.w = q
    ok = _finite(p) and _quat_ok(q)
    if not ok:
        with pytest.raises(conv.MessageError):
            conv.transform_msg_to_pose(msg)
        return
    parent, child, pose, _stamp = conv.transform_msg_to_pose(msg)
    assert (parent, child) == ("world", "head_1")
    assert np.all(np.isfinite(pose.p))
    _check_rotation(pose.R)


@NUMERIC
@given(p=st.tuples(ANY_FLOAT, ANY_FLOAT, ANY_FLOAT), q=QUATS)
def test_pose_and_point_stamped_with_bad_numbers_are_rejected(p: tuple[float, ...],
                                                              q: tuple[float, ...]) -> None:
    conv = _msgs()
    from geometry_msgs.msg import PointStamped, PoseStamped

    ps = PoseStamped()
    ps.header.frame_id = "world"
    ps.pose.position.x, ps.pose.position.y, ps.pose.position.z = p
    o = ps.pose.orientation
    o.x, o.y, o.z, o.w = q
    if _finite(p) and _quat_ok(q):
        _f, pose, _s = conv.pose_stamped_to_pose(ps)
        assert np.all(np.isfinite(pose.p))
        _check_rotation(pose.R)
    else:
        with pytest.raises(conv.MessageError):
            conv.pose_stamped_to_pose(ps)
    pt = PointStamped()
    pt.point.x, pt.point.y, pt.point.z = p
    if _finite(p):
        assert np.all(np.isfinite(conv.point_stamped_to_pose(pt)[1].p))
        conv.point_stamped_msg(p, "world", pt.header.stamp)
    else:
        with pytest.raises(conv.MessageError):
            conv.point_stamped_to_pose(pt)
        with pytest.raises(conv.MessageError):
            conv.point_stamped_msg(p, "world", pt.header.stamp)


@NUMERIC
@given(pos=st.lists(ANY_FLOAT, min_size=0, max_size=6),
       vel=st.lists(ANY_FLOAT, min_size=0, max_size=6), n_names=st.integers(0, 6))
def test_joint_states_with_bad_numbers_are_rejected_and_write_nothing(
    pos: list[float], vel: list[float], n_names: int
) -> None:
    conv = _msgs()
    from sensor_msgs.msg import JointState

    names = [f"j{i}" for i in range(n_names)]
    msg = JointState(name=names, position=pos, velocity=vel)
    q = np.full(6, 0.25)
    dq = np.full(6, -0.5)
    index = {f"j{i}": i for i in range(6)}
    good = (len(pos) == n_names and (not vel or len(vel) == n_names) and _finite(pos)
            and _finite(vel))
    if good:
        assert conv.joint_state_to_arrays(msg, index, q, dq) == n_names
        assert np.all(np.isfinite(q)) and np.all(np.isfinite(dq))
    else:
        with pytest.raises(conv.MessageError):
            conv.joint_state_to_arrays(msg, index, q, dq)
        assert np.all(q == 0.25) and np.all(dq == -0.5)


# ---------------------------------------------------------------------------------------------
# FrameBuffer


@NUMERIC
@given(st.lists(st.tuples(st.sampled_from(["world", "base", "head", "", "/x", "hand"]),
                          st.sampled_from(["base", "head", "hand", "head"]),
                          st.tuples(ANY_FLOAT, ANY_FLOAT, ANY_FLOAT), QUATS,
                          st.one_of(st.floats(0.0, 5.0), BAD_FLOATS), st.booleans()),
                min_size=1, max_size=25))
def test_frame_buffer_rejects_and_counts_bad_numbers(items: list[Any]) -> None:
    buf = FrameBuffer()
    expected_bad_numbers = 0
    for parent, child, p, q, stamp, static in items:
        before = buf.counters()
        stored = buf.set_transform(parent, child, p, q, stamp, static=static)
        after = buf.counters()
        parent = parent[1:] if parent.startswith("/") else parent  # one is stripped, as tf2
        frame_ok = bool(parent) and parent != child
        numbers_ok = _finite((*p, *q, stamp))
        if frame_ok and not numbers_ok:
            expected_bad_numbers += 1
            assert not stored
            assert after.rejected_non_finite == before.rejected_non_finite + 1
        elif frame_ok and not _quat_ok(q):
            assert not stored
            assert after.rejected_bad_quaternion == before.rejected_bad_quaternion + 1
    assert buf.counters().rejected_non_finite == expected_bad_numbers
    # Whatever was stored, lookups between stored frames hand out a proper rotation and, for
    # offsets that cannot overflow when chained, a finite position; or a TransformError.
    for a, b in itertools.permutations(buf.frames(), 2):
        try:
            tr = buf.lookup(a, b)
        except TransformError:  # not found, not connected, extrapolation, loop
            continue
        _check_rotation(np.asarray(tr.R))
        if np.all(np.abs(tr.p) < 1e100):
            assert np.all(np.isfinite(tr.p)), (a, b, tr)


# ---------------------------------------------------------------------------------------------
# IK: any finite target, any posture in the limits, any dt


def _postures(robot: RobotModel) -> st.SearchStrategy[np.ndarray]:
    lo, hi = np.asarray(robot.lower), np.asarray(robot.upper)
    n = robot.nq
    frac = st.lists(st.one_of(st.floats(0.0, 1.0), st.sampled_from([0.0, 1.0])),
                    min_size=n, max_size=n)
    special = st.sampled_from(["random", "zero", "lower", "upper", "stretched"])

    def build(args: tuple[str, list[float]]) -> np.ndarray:
        kind, f = args
        if kind == "zero":  # arms straight down: stretched, singular for many targets
            return np.clip(np.zeros(n), lo, hi)
        if kind == "lower":
            return lo.copy()
        if kind == "upper":
            return hi.copy()
        q = lo + np.asarray(f) * (hi - lo)
        if kind == "stretched":  # elbows straight (singular arm)
            q = q.copy()
            for name in ("r_elbow", "l_elbow"):
                q[robot.joint_names.index(name)] = 0.0
        return q

    return st.tuples(special, frac).map(build)


TARGET_COORD = st.one_of(st.floats(-2.0, 2.0), HUGE, st.floats(-1e6, 1e6),
                         st.floats(allow_nan=False, allow_infinity=False))
TARGET = st.tuples(TARGET_COORD, TARGET_COORD, TARGET_COORD)
VELOCITY = st.one_of(st.just((0.0, 0.0, 0.0)), st.tuples(TARGET_COORD, TARGET_COORD,
                                                         TARGET_COORD))
DT = st.one_of(st.floats(1e-4, 0.1, exclude_min=True), st.sampled_from([1e-4 + 1e-12, 0.1]))


def _rotation(rpy: tuple[float, float, float]) -> np.ndarray:
    from motion_graph.geometry import rpy_to_matrix

    return np.asarray(rpy_to_matrix(np.asarray(rpy)))


@NUMERIC
@given(data=st.data())
def test_ik_step_is_finite_and_inside_limits_for_any_finite_target(
    robot: RobotModel, part_map: PartMap, pose_part_map: PartMap, data: st.DataObject
) -> None:
    pm = data.draw(st.sampled_from([part_map, pose_part_map]), label="part map")
    ik = IkSolver(robot, pm)
    parts = ik.targets.part_names
    chosen = data.draw(st.lists(st.sampled_from(parts), unique=True, max_size=len(parts)),
                       label="parts")
    for part in chosen:
        p = np.array(data.draw(TARGET, label=f"{part} p"))
        v = np.array(data.draw(VELOCITY, label=f"{part} v"))
        kind = ik.targets.kinds[ik.targets.slot(part)].value
        if kind == "pose" and data.draw(st.booleans(), label="with R"):
            rpy = data.draw(st.tuples(*[st.floats(-10.0, 10.0)] * 3), label="rpy")
            w = data.draw(st.tuples(*[st.floats(-1e6, 1e6)] * 3), label="w")
            ik.set_target(part, p, v, _rotation(rpy), w)
        else:
            ik.set_target(part, p, v)
    q = data.draw(_postures(robot), label="q")
    lo, hi = robot.lower, robot.upper
    for _ in range(data.draw(st.integers(1, 4), label="steps")):
        dt = data.draw(DT, label="dt")
        q_next, dq = ik.step(q, dt_s=dt)
        assert np.all(np.isfinite(q_next)), q_next
        assert np.all(np.isfinite(dq)), dq
        assert np.all(q_next >= lo) and np.all(q_next <= hi), (q_next, lo, hi)
        q = q_next


@NUMERIC
@given(p=st.tuples(ANY_FLOAT, ANY_FLOAT, ANY_FLOAT), v=st.tuples(ANY_FLOAT, ANY_FLOAT, ANY_FLOAT))
def test_ik_targets_refuse_non_finite_and_keep_the_previous_target(
    robot: RobotModel, part_map: PartMap, p: tuple[float, ...], v: tuple[float, ...]
) -> None:
    assume(not (_finite(p) and _finite(v)))
    ik = IkSolver(robot, part_map)
    ik.set_target("right_hand", [0.3, -0.3, 1.2])
    with pytest.raises(IkTargetError):
        ik.set_target("right_hand", p, v)
    np.testing.assert_array_equal(ik.targets.p[ik.targets.slot("right_hand")], [0.3, -0.3, 1.2])
    q, dq = ik.step(part_map.rest_q, dt_s=0.01)
    assert np.all(np.isfinite(q)) and np.all(np.isfinite(dq))


# ---------------------------------------------------------------------------------------------
# Engine tick on random finite person positions

PERSON_COORD = st.one_of(st.floats(-3.0, 3.0), st.sampled_from([0.0, 1e-12, 1e6, -1e6, 1e12]),
                         st.floats(-1e6, 1e6))


@settings(max_examples=40, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_engine_tick_never_outputs_nan_or_out_of_limit_joints(
    robot: RobotModel, part_map: PartMap, data: st.DataObject
) -> None:
    path = data.draw(st.sampled_from(BEHAVIORS), label="behaviour")
    engine = MotionEngine(load_behavior(path, part_map.parts.keys()), robot, part_map)
    for name, spec in engine.behavior.parameters.items():
        engine.set_param(name, data.draw(st.floats(spec.minimum, spec.maximum), label=name))
    torso = np.asarray(robot.frame_pose(part_map.rest_q, part_map.parts["torso"].frame)[0])
    t = 0.0
    lo, hi = robot.lower, robot.upper
    for k in range(data.draw(st.integers(5, 40), label="ticks")):
        dt = data.draw(DT, label="dt")
        t += dt
        if k % 3 == 0:
            where = data.draw(st.sampled_from(["random", "torso", "far", "gone"]), label="where")
            parts = {}
            for part in ("body", "head", "r_wrist", "l_wrist"):
                if where == "torso":
                    p = torso + np.array(data.draw(st.tuples(*[st.floats(-1e-9, 1e-9)] * 3)))
                elif where == "far":
                    p = np.array(data.draw(st.tuples(*[st.sampled_from([1e6, -1e6, 1e9])] * 3)))
                else:
                    p = np.array(data.draw(st.tuples(PERSON_COORD, PERSON_COORD,
                                                     PERSON_COORD)))
                parts[part] = StampedPose(Pose(p, np.eye(3)), t)
            engine.inputs.people = {} if where == "gone" else {"1": parts}
        q, dq = engine.tick(t, dt)
        assert np.all(np.isfinite(q)) and np.all(np.isfinite(dq)), (q, dq)
        assert np.all(q >= lo) and np.all(q <= hi)


HUGE_FINITE = [1e6, 1e100, 1e154, 1e200, 1.7e308]


@pytest.mark.parametrize("far", HUGE_FINITE)
def test_ik_accepts_huge_finite_targets(robot: RobotModel, part_map: PartMap, far: float) -> None:
    """|p|² overflows beyond ~1e154 m; that is still a finite target, not an error."""
    ik = IkSolver(robot, part_map)
    for part in ik.targets.part_names:
        ik.set_target(part, [far, -far, far], [far, 0.0, -far])
    q = part_map.rest_q.copy()
    for _ in range(5):
        q, dq = ik.step(q, dt_s=0.01)
        assert np.all(np.isfinite(q)) and np.all(np.isfinite(dq))
        assert np.all(q >= robot.lower) and np.all(q <= robot.upper)


@pytest.mark.parametrize("far", HUGE_FINITE)
def test_engine_follows_a_huge_but_finite_frame_without_raising(
    robot: RobotModel, part_map: PartMap, far: float
) -> None:
    """A frame (e.g. from TF, which accepts any finite number) a huge distance away."""
    from motion_graph.behavior import load_behavior_text

    text = (ROOT / "config" / "behaviors" / "wave.yaml").read_text(encoding="utf-8").replace(
        "{name: person_head, type: person, part: head, person: nearest, timeout_s: 0.5}",
        "{name: person_head, type: frame, frame: visitor, timeout_s: 0.5}",
    )
    engine = MotionEngine(load_behavior_text(text, part_names=part_map.parts.keys()), robot,
                          part_map)
    t, states = 0.0, set()
    for _ in range(150):
        t += 0.01
        engine.inputs.frames["visitor"] = StampedPose(Pose(np.array([far, -far, far]),
                                                           np.eye(3)), t)
        q, dq = engine.tick(t, 0.01)
        states.add(engine.state)
        assert np.all(np.isfinite(q)) and np.all(np.isfinite(dq))
        assert np.all(q >= robot.lower) and np.all(q <= robot.upper)
    assert "wave_out" in states  # it got as far as aiming the gaze at the far frame

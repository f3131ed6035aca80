"""TfListener / TfBroadcaster / StaticTfBroadcaster over real DDS, in one process."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

pytest.importorskip("rclpy")
pytest.importorskip("tf2_msgs.msg")

from _ros_helpers import Probe


def test_vectorised_quaternions_match_the_rotations() -> None:
    from motion_graph.geometry import quat_xyzw_to_matrix
    from motion_graph.ros.conversions import rotations_to_quats_xyzw

    rng = np.random.default_rng(3)
    qs = rng.normal(size=(500, 4))
    qs /= np.linalg.norm(qs, axis=1, keepdims=True)
    rots = [quat_xyzw_to_matrix(q) for q in qs]
    rots += [np.eye(3), np.diag([1.0, -1, -1]), np.diag([-1.0, 1, -1]), np.diag([-1.0, -1, 1])]
    got = rotations_to_quats_xyzw(np.array(rots))
    np.testing.assert_allclose(np.linalg.norm(got, axis=1), 1.0, atol=1e-12)
    assert (got[:, 3] >= 0.0).all()
    back = np.array([quat_xyzw_to_matrix(q) for q in got])
    np.testing.assert_allclose(back, np.array(rots), atol=1e-9)


@pytest.mark.parametrize("t_s", [5.9999999999, 5.0, 0.0, -0.5, -1.9999999999, 1765650000.123456789])
def test_seconds_to_stamp_round_trips_and_carries_into_seconds(t_s: float) -> None:
    from motion_graph.ros.conversions import s_to_time, time_to_s

    msg = s_to_time(t_s)
    assert 0 <= msg.nanosec < 1_000_000_000
    # Within half a nanosecond plus the float's own resolution at t_s (one ulp).
    assert abs(time_to_s(msg) - t_s) <= 0.5e-9 + math.ulp(t_s) * 2
    # 5.9999999999 s must stay just below 6 s: not wrap to 5.0 s (a 1 s jump back).
    if t_s == 5.9999999999:
        assert (msg.sec, msg.nanosec) == (6, 0)


@pytest.fixture
def probe():
    p = Probe("tf_io_probe")
    yield p
    p.close()


def _t(parent: str, child: str, xyz=(0.0, 0.0, 0.0), q=(0.0, 0.0, 0.0, 1.0), stamp_s=1.0):
    from geometry_msgs.msg import TransformStamped

    from motion_graph.ros.conversions import s_to_time

    t = TransformStamped()
    t.header.frame_id = parent
    t.header.stamp = s_to_time(stamp_s)
    t.child_frame_id = child
    t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = xyz
    r = t.transform.rotation
    r.x, r.y, r.z, r.w = q
    return t


@pytest.mark.ros
def test_listener_stores_good_transforms_and_counts_bad_ones(probe: Probe) -> None:
    from motion_graph.ros.tf_io import StaticTfBroadcaster, TfBroadcaster, TfListener
    from motion_graph.tf import FrameBuffer

    static = StaticTfBroadcaster(probe.node)
    # Two separate sends: the latched message must hold both (tf2 semantics).
    static.send_transform(_t("world", "base_link", (0.0, 0.0, 0.95)))
    static.send_transform(_t("base_link", "camera", (0.1, 0.0, 0.5)))
    static.send_transform(_t("base_link", "camera", (0.2, 0.0, 0.5)))  # replaces, by child
    assert len(static.transforms) == 2

    buf = FrameBuffer()
    rejected: list[str] = []
    listener = TfListener(probe.node, buf, lambda t, why: rejected.append(why))  # late joiner
    dyn = TfBroadcaster(probe.node)
    s = math.sqrt(0.5)
    good = [_t("world", "head_1", (1.0, 0.0, 1.6), (0.0, 0.0, s, s), stamp_s=2.0 + 0.1 * k)
            for k in range(3)]
    bad = [
        _t("world", "nan_frame", (math.nan, 0.0, 0.0)),
        _t("world", "zero_q", q=(0.0, 0.0, 0.0, 0.0)),
        _t("", "no_parent"),
        _t("world", "world"),
    ]
    assert probe.spin_until(lambda: buf.can_transform("world", "camera", None), 10.0)
    for t in good:
        dyn.send_transform([t, *bad[:1]])
        probe.spin_for(0.05)
    dyn.send_transform(bad[1:])
    assert probe.spin_until(lambda: listener.counters.invalid == 6, 5.0), listener.counters
    c = listener.counters
    assert c.stored >= 2 + 3 and c.errors == 0
    assert set(buf.frames()) == {"world", "base_link", "camera", "head_1"}
    T = buf.lookup("world", "camera")
    np.testing.assert_allclose(T.p, (0.2, 0.0, 1.45), atol=1e-9)
    T = buf.lookup("world", "head_1", 2.2)
    np.testing.assert_allclose(T.p, (1.0, 0.0, 1.6), atol=1e-9)
    assert buf.is_static("camera") and not buf.is_static("head_1")
    assert any("NaN" in r for r in rejected)
    assert any("unit quaternion" in r for r in rejected)
    assert any("empty frame name" in r for r in rejected)
    assert any("to itself" in r for r in rejected)
    listener.destroy()
    dyn.destroy()
    static.destroy()


@pytest.mark.ros
def test_listener_survives_a_raising_callback_and_a_refusing_buffer(probe: Probe) -> None:
    from motion_graph.ros.tf_io import TfBroadcaster, TfListener
    from motion_graph.tf import FrameBuffer

    buf = FrameBuffer()

    def boom(t, why):
        raise RuntimeError("callback bug")

    listener = TfListener(probe.node, buf, boom)
    dyn = TfBroadcaster(probe.node)
    assert probe.spin_until(lambda: dyn._pub.get_subscription_count() > 0, 5.0)
    dyn.send_transform(_t("world", "a", stamp_s=5.0))
    dyn.send_transform(_t("world", "a", stamp_s=5.0))  # repeated stamp: the buffer refuses
    dyn.send_transform(_t("world", "b", (math.inf, 0.0, 0.0)))
    assert probe.spin_until(lambda: listener.counters.transforms == 3, 5.0)
    c = listener.counters
    assert (c.stored, c.refused, c.invalid) == (1, 1, 1)
    assert c.errors == 2  # the raising callback, twice, caught
    assert "repeated" in listener.last_rejection or "NaN" in listener.last_rejection


def test_scan_tf_cdr_reads_what_rclpy_serializes() -> None:
    import random

    from geometry_msgs.msg import TransformStamped
    from rclpy.serialization import serialize_message
    from tf2_msgs.msg import TFMessage

    from motion_graph.ros.tf_io import scan_tf_cdr

    rng = random.Random(7)
    for _ in range(200):
        ts = []
        for _k in range(rng.randint(0, 5)):
            t = TransformStamped()
            t.header.frame_id = "w" * rng.randint(0, 9)  # every string length mod 4
            t.child_frame_id = "é" * rng.randint(0, 3) + "c" * rng.randint(0, 7)
            t.header.stamp.sec = rng.randint(-5, 2**31 - 1)
            t.header.stamp.nanosec = rng.randint(0, 999_999_999)
            tr, rot = t.transform.translation, t.transform.rotation
            tr.x, tr.y, tr.z = (rng.uniform(-1e3, 1e3) for _ in range(3))
            rot.x, rot.y, rot.z, rot.w = (rng.uniform(-1, 1) for _ in range(4))
            ts.append(t)
        raw = serialize_message(TFMessage(transforms=ts))
        scanned = scan_tf_cdr(raw)
        assert scanned is not None
        assert [s.to_msg() for s in scanned] == ts
        assert scan_tf_cdr(raw[:-1]) is None or not ts  # truncated: refused
    assert scan_tf_cdr(b"\x01\x00\x00\x00" + raw[4:]) is None  # big endian: not scanned
    assert scan_tf_cdr(b"") is None


@pytest.mark.ros
def test_drain_stores_the_newest_of_a_backlog() -> None:
    """Messages queued on a node nobody spins are taken at once; the newest pose wins."""
    import rclpy
    from geometry_msgs.msg import TransformStamped
    from tf2_msgs.msg import TFMessage

    from motion_graph.ros import qos
    from motion_graph.ros.tf_io import TfListener
    from motion_graph.tf import FrameBuffer

    probe = Probe("tf_drain_probe")
    side = rclpy.create_node("tf_drain_side", context=probe.context)
    try:
        buf = FrameBuffer(cache_time_s=10.0)
        listener = TfListener(side, buf)
        pub = probe.node.create_publisher(TFMessage, "/tf", qos.TF)
        assert probe.spin_until(lambda: pub.get_subscription_count() > 0, 10.0)
        for i in range(50):
            t = TransformStamped()
            t.header.frame_id = "world"
            t.child_frame_id = "head_1"
            t.header.stamp.sec = 100
            t.header.stamp.nanosec = i * 1_000_000
            t.transform.translation.x = float(i)
            t.transform.rotation.w = 1.0
            pub.publish(TFMessage(transforms=[t]))
        taken = 0
        end = time.monotonic() + 5.0
        while taken < 50 and time.monotonic() < end:
            taken += listener.drain()
            time.sleep(0.05)
        assert taken == 50
        assert listener.counters.messages == 50
        assert listener.counters.superseded >= 1  # a backlog was coalesced
        assert listener.counters.stored + listener.counters.superseded == 50
        assert buf.lookup("world", "head_1").p[0] == pytest.approx(49.0)
    finally:
        side.destroy_node()
        probe.close()


def test_coalescing_a_backlog_keeps_the_newest_of_each_pair_in_order() -> None:
    """The skip-by-layout shortcut gives what reading every message would give."""
    import random

    from geometry_msgs.msg import TransformStamped
    from rclpy.serialization import serialize_message
    from tf2_msgs.msg import TFMessage

    from motion_graph.ros.cdr import newest_per_pair as _newest_per_pair
    from motion_graph.ros.cdr import scan_tf_cdr

    rng = random.Random(11)
    names = ["world", "a", "bb", "head_1", "r_wrist_1", "cam"]
    # a few fixed frame lists (a tracker's messages share one layout), and random ones
    templates = [[rng.sample(names, 2) for _ in range(rng.randint(1, 3))] for _ in range(3)]
    for _ in range(300):
        raws = []
        for _m in range(rng.randint(0, 12)):
            pairs = (rng.choice(templates) if rng.random() < 0.7 else
                     [rng.sample(names, 2) for _ in range(rng.randint(0, 3))])
            ts = []
            for parent, child in pairs:
                t = TransformStamped()
                t.header.frame_id, t.child_frame_id = parent, child
                t.header.stamp.sec = rng.randint(0, 4)  # often equal, often going back
                t.transform.translation.x = rng.uniform(-1.0, 1.0)
                t.transform.rotation.w = 1.0
                ts.append(t)
            raws.append(serialize_message(TFMessage(transforms=ts)))
        # Reference: every message read; per pair the newest stamp wins, the later one in the
        # queue on a tie; pairs come in the order of the messages holding the winners.
        best: dict[tuple[str, str], tuple[int, int, int, object]] = {}
        n_all = 0
        for i, raw in enumerate(raws):
            for k, s in enumerate(scan_tf_cdr(raw) or []):
                n_all += 1
                cand = (s.sec * 10**9 + s.nanosec, i, k, s)
                key = (s.parent, s.child)
                if key not in best or cand[:3] > best[key][:3]:
                    best[key] = cand
        kept = _newest_per_pair(raws)
        assert kept.total == n_all
        assert kept.stamps == [[((s.parent, s.child), s.sec * 10**9 + s.nanosec)
                                for s in scan_tf_cdr(raw) or []] for raw in raws]
        assert sorted(kept.transforms, key=lambda s: (s.parent, s.child)) == sorted(
            (v[3] for v in best.values()), key=lambda s: (s.parent, s.child))
        order = [best[(s.parent, s.child)][1] for s in kept.transforms]
        assert order == sorted(order)


@pytest.mark.ros
def test_drain_validates_like_the_callback() -> None:
    """The drain's float path refuses what transform_msg_to_pose refuses, and counts it."""
    import rclpy
    from geometry_msgs.msg import TransformStamped
    from tf2_msgs.msg import TFMessage

    from motion_graph.ros import qos
    from motion_graph.ros.tf_io import TfListener
    from motion_graph.tf import FrameBuffer

    def tf(parent: str, child: str, x: float, q: tuple[float, float, float, float]):
        t = TransformStamped()
        t.header.frame_id, t.child_frame_id = parent, child
        t.header.stamp.sec = 5
        t.transform.translation.x = x
        r = t.transform.rotation
        r.x, r.y, r.z, r.w = q
        return t

    probe = Probe("tf_drain_check_probe")
    side = rclpy.create_node("tf_drain_check_side", context=probe.context)
    rejected: list[str] = []
    try:
        buf = FrameBuffer()
        listener = TfListener(side, buf, lambda t, why: rejected.append(why))
        pub = probe.node.create_publisher(TFMessage, "/tf", qos.TF)
        assert probe.spin_until(lambda: pub.get_subscription_count() > 0, 10.0)
        pub.publish(TFMessage(transforms=[
            tf("world", "good", 1.0, (0.0, 0.0, 0.6, 0.8)),
            tf("world", "nan", math.nan, (0.0, 0.0, 0.0, 1.0)),
            tf("world", "zero_q", 0.0, (0.0, 0.0, 0.0, 0.0)),
            tf("world", "long_q", 0.0, (0.0, 0.0, 0.0, 1.01)),
            tf("/self", "self", 0.0, (0.0, 0.0, 0.0, 1.0)),
            tf("", "orphan", 0.0, (0.0, 0.0, 0.0, 1.0)),
        ]))
        end = time.monotonic() + 5.0
        while listener.drain() == 0 and time.monotonic() < end:
            time.sleep(0.05)
        c = listener.counters
        assert (c.messages, c.transforms, c.stored, c.invalid, c.errors) == (1, 6, 1, 5, 0)
        assert len(rejected) == 5
        assert buf.frames() == ("good", "world")
        T = buf.lookup("world", "good")
        assert T.p[0] == pytest.approx(1.0)
        assert np.allclose(T.R, [[0.28, -0.96, 0.0], [0.96, 0.28, 0.0], [0.0, 0.0, 1.0]])
    finally:
        side.destroy_node()
        probe.close()


@pytest.mark.ros
def test_drain_stores_only_the_frames_read_and_the_frames_above_them() -> None:
    """``reads``: a tracker's other parts are skipped; parents are learned, then stored."""
    import rclpy
    from geometry_msgs.msg import TransformStamped
    from tf2_msgs.msg import TFMessage

    from motion_graph.ros import qos
    from motion_graph.ros.tf_io import TfListener
    from motion_graph.tf import FrameBuffer

    def tf(parent: str, child: str, x: float, nsec: int) -> TransformStamped:
        t = TransformStamped()
        t.header.frame_id, t.child_frame_id = parent, child
        t.header.stamp.sec, t.header.stamp.nanosec = 7, nsec
        t.transform.translation.x = x
        t.transform.rotation.w = 1.0
        return t

    probe = Probe("tf_reads_probe")
    side = rclpy.create_node("tf_reads_side", context=probe.context)
    try:
        buf = FrameBuffer(cache_time_s=10.0)
        wanted = {"head_1"}
        listener = TfListener(side, buf, reads=lambda f: f in wanted)
        pub = probe.node.create_publisher(TFMessage, "/tf", qos.TF)
        assert probe.spin_until(lambda: pub.get_subscription_count() > 0, 10.0)

        def send_and_drain(k: int) -> None:
            pub.publish(TFMessage(transforms=[
                tf("world", "camera", 1.0, k), tf("camera", "head_1", 0.5, k),
                tf("world", "l_ankle_1", 0.2, k)]))
            end = time.monotonic() + 5.0
            while listener.drain() == 0 and time.monotonic() < end:
                time.sleep(0.01)

        send_and_drain(1)  # head_1 stored, its parent learned; camera not stored yet
        assert buf.frames() == ("camera", "head_1")
        assert listener.counters.skipped == 2
        send_and_drain(2)  # now world -> camera too
        assert set(buf.frames()) == {"world", "camera", "head_1"}
        assert buf.lookup("world", "head_1").p[0] == pytest.approx(1.5)
        assert listener.counters.skipped == 3  # l_ankle_1, never read
        wanted.add("l_ankle_1")
        listener.reads_changed()
        send_and_drain(3)
        assert "l_ankle_1" in buf.frames()
        assert listener.counters.skipped == 3
    finally:
        side.destroy_node()
        probe.close()

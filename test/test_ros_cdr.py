"""Serialized messages built and read without message objects (motion_graph/ros/cdr.py).

Each writer's bytes are read back with rclpy's own deserializer and must give the message
that rclpy would have serialized; the coalescing of a TF backlog with remembered layouts
and a ``keep`` predicate must give what reading every message in full gives.
"""

from __future__ import annotations

import random

import numpy as np
import pytest

pytest.importorskip("rclpy")
pytest.importorskip("tf2_msgs.msg")


def test_joint_state_writer_round_trips_through_rclpy() -> None:
    from rclpy.serialization import deserialize_message, serialize_message
    from sensor_msgs.msg import JointState

    from motion_graph.ros.cdr import JointStateWriter
    from motion_graph.ros.conversions import joint_state_msg, s_to_time

    rng = np.random.default_rng(3)
    for n in (0, 1, 2, 7, 18, 33):
        names = [f"j{k}" * (1 + k % 3) for k in range(n)]  # every string length mod 4
        writer = JointStateWriter(names)
        for _ in range(5):
            q, dq = rng.normal(size=n), rng.normal(size=n)
            t_s = float(rng.uniform(0.0, 2e9))
            raw = writer.write(round(t_s * 1e9), q, dq)
            msg = deserialize_message(raw, JointState)
            ref = joint_state_msg(names, q, dq, s_to_time(t_s))
            assert msg == ref
            assert len(raw) == len(serialize_message(ref))  # the same layout (padding aside)


def test_tf_writer_round_trips_through_rclpy() -> None:
    from geometry_msgs.msg import TransformStamped
    from rclpy.serialization import deserialize_message, serialize_message
    from tf2_msgs.msg import TFMessage

    from motion_graph.ros.cdr import TfWriter

    rng = random.Random(5)
    for n in (1, 2, 5):
        children = ["target/" + "x" * rng.randint(0, 7) + str(k) for k in range(n)]
        parent = "w" * rng.randint(1, 6)
        writer = TfWriter(parent, children)
        for _ in range(5):
            ns = rng.randint(0, (2**31 - 1) * 10**9)  # builtin_interfaces/Time: int32 s
            values = [tuple(rng.uniform(-2.0, 2.0) for _ in range(7)) for _ in children]
            msg = deserialize_message(writer.write(ns, values), TFMessage)
            ref = TFMessage()
            for child, v in zip(children, values, strict=True):
                t = TransformStamped()
                t.header.frame_id, t.child_frame_id = parent, child
                t.header.stamp.sec, t.header.stamp.nanosec = ns // 10**9, ns % 10**9
                tr, rot = t.transform.translation, t.transform.rotation
                tr.x, tr.y, tr.z, rot.x, rot.y, rot.z, rot.w = v
                ref.transforms.append(t)
            assert msg == ref
            assert len(writer.write(ns, values)) == len(serialize_message(ref))


def test_coalescing_with_remembered_layouts_and_a_filter_matches_reading_everything() -> None:
    """Layouts kept across calls, and a ``keep`` predicate that changes between calls."""
    from geometry_msgs.msg import TransformStamped
    from rclpy.serialization import serialize_message
    from tf2_msgs.msg import TFMessage

    from motion_graph.ros.cdr import TfLayouts, newest_per_pair, scan_tf_cdr

    rng = random.Random(13)
    names = ["world", "a", "bb", "head_1", "r_wrist_1", "cam", "body_1"]
    templates = [[rng.sample(names, 2) for _ in range(rng.randint(1, 4))] for _ in range(4)]
    layouts = TfLayouts(limit=3)  # fewer than the templates: layouts are evicted and re-read
    wanted = {"head_1", "bb"}
    for call in range(300):
        if call % 50 == 49:
            wanted = set(rng.sample(names, 3))
            layouts.keep_changed()
        raws = []
        for _m in range(rng.randint(0, 6)):
            pairs = (rng.choice(templates) if rng.random() < 0.8 else
                     [rng.sample(names, 2) for _ in range(rng.randint(0, 3))])
            ts = []
            for parent, child in pairs:
                t = TransformStamped()
                t.header.frame_id, t.child_frame_id = parent, child
                t.header.stamp.sec = rng.randint(0, 4)
                t.header.stamp.nanosec = rng.choice((0, 5, 999_999_999))
                t.transform.translation.x = rng.uniform(-1.0, 1.0)
                t.transform.rotation.w = 1.0
                ts.append(t)
            raws.append(serialize_message(TFMessage(transforms=ts)))

        def keep(key: tuple[str, str], wanted: set[str] = wanted) -> bool:
            return key[1] in wanted

        best: dict[tuple[str, str], tuple[int, int, int, object]] = {}
        n_all = n_skipped = 0
        for i, raw in enumerate(raws):
            for k, s in enumerate(scan_tf_cdr(raw) or []):
                n_all += 1
                key = (s.parent, s.child)
                if not keep(key):
                    n_skipped += 1
                    continue
                cand = (s.sec * 10**9 + s.nanosec, i, k, s)
                if key not in best or cand[:3] > best[key][:3]:
                    best[key] = cand
        kept = newest_per_pair(raws, layouts, keep)
        assert (kept.total, kept.skipped) == (n_all, n_skipped)
        assert kept.stamps == [[((s.parent, s.child), s.sec * 10**9 + s.nanosec)
                                for s in scan_tf_cdr(raw) or [] if keep((s.parent, s.child))]
                               for raw in raws]
        assert sorted(kept.transforms, key=lambda s: (s.parent, s.child)) == sorted(
            (v[3] for v in best.values()), key=lambda s: (s.parent, s.child))
        order = [best[(s.parent, s.child)][1] for s in kept.transforms]
        assert order == sorted(order)


def test_marker_array_writer_round_trips_through_rclpy() -> None:
    from rclpy.serialization import deserialize_message, serialize_message
    from visualization_msgs.msg import MarkerArray

    from motion_graph.ros.cdr import MarkerArrayWriter
    from motion_graph.ros.conversions import s_to_time, target_markers

    rng = np.random.default_rng(9)
    for targets, paths in ((["b", "a"], ["right_hand"]), (["x"], []), ([], ["l", "r", "g"])):
        valid = [(name, bool(k % 2)) for k, name in enumerate(targets)]
        writer = MarkerArrayWriter("world", valid, paths, 12)
        for _ in range(3):
            t_s = float(rng.uniform(0.0, 1e6))
            pos = {name: rng.normal(size=3) for name in targets}
            pts = {name: rng.normal(size=(12, 3)) for name in paths}
            msg = deserialize_message(writer.write(round(t_s * 1e9),
                                                   {k: v.tolist() for k, v in pos.items()},
                                                   {k: v.ravel().tolist() for k, v in
                                                    pts.items()}), MarkerArray)
            ref = target_markers("world", s_to_time(t_s),
                                 {name: (pos[name], ok) for name, ok in valid}, pts)
            assert msg == deserialize_message(serialize_message(ref), MarkerArray)  # float32

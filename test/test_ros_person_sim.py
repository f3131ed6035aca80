"""person_sim over real DDS: REP-155 frames on /tf, tracked ids, and the wrist override."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rclpy")
pytest.importorskip("tf2_msgs.msg")

from _ros_helpers import Probe, log_text, spawn_node, stop

pytestmark = pytest.mark.ros

PARTS = ("body", "head", "gaze", "r_shoulder", "l_shoulder", "r_elbow", "r_wrist",
         "l_elbow", "l_wrist")


@pytest.fixture(scope="module")
def probe():
    p = Probe("person_sim_probe")
    yield p
    p.close()


def _tf_recorder(probe: Probe) -> dict[str, tuple[str, np.ndarray, float]]:
    from tf2_msgs.msg import TFMessage

    from motion_graph.ros import qos

    seen: dict[str, tuple[str, np.ndarray, float]] = {}

    def on_tf(msg: TFMessage) -> None:
        for t in msg.transforms:
            tr = t.transform.translation
            r = t.transform.rotation
            norm = math.sqrt(r.x**2 + r.y**2 + r.z**2 + r.w**2)
            seen[t.child_frame_id] = (t.header.frame_id, np.array([tr.x, tr.y, tr.z]), norm)

    probe.node.create_subscription(TFMessage, "/tf", on_tf, qos.TF)
    return seen


def test_frames_have_rep155_names_and_script_positions(probe: Probe, tmp_path: Path) -> None:
    from motion_graph.ros import qos
    from motion_graph.ros.conversions import TRACKED_IDS_TYPE, tracked_ids_from_msg
    from motion_graph.sim.person import sweeping_hand

    seen = _tf_recorder(probe)
    tracked: list[str] = []
    probe.node.create_subscription(  # hri_msgs/IdsList, as a ROS4HRI tracker publishes it
        TRACKED_IDS_TYPE, "/humans/bodies/tracked",
        lambda m: tracked.append(",".join(tracked_ids_from_msg(m))), qos.EVENTS
    )
    log = tmp_path / "person_sim.log"
    proc = spawn_node("person_sim", log, "-p", "script:=sweep", "-p", "person_id:=3",
                      "-p", "world_frame:=room", "-p", "rate:=40.0")
    try:
        want = {f"{p}_3" for p in PARTS}
        assert probe.spin_until(lambda: want <= set(seen), 15.0), (
            f"frames seen: {sorted(seen)}\n{log_text(log)}"
        )
        assert probe.spin_until(lambda: bool(tracked), 5.0)
    finally:
        code = stop(proc)
    assert code == 0, log_text(log)
    assert {k for k in seen if k.endswith("_3")} == want
    for frame, (parent, _, norm) in seen.items():
        assert parent == "room", frame
        assert abs(norm - 1.0) < 1e-9
    person = sweeping_hand(person_id="3")
    parts = person.parts(0.5)  # before the sweep starts: standing still, arm hanging
    for part in ("body", "head", "l_wrist"):
        np.testing.assert_allclose(seen[f"{part}_3"][1], parts[part].p, atol=1e-9)
    assert tracked[-1] == "3"


def test_override_moves_the_wrist_then_times_out(probe: Probe, tmp_path: Path) -> None:
    from geometry_msgs.msg import PointStamped

    from motion_graph.ros import qos

    seen = _tf_recorder(probe)
    pub = probe.node.create_publisher(PointStamped, "/person_sim/r_wrist", qos.COMMANDS)
    log = tmp_path / "person_sim.log"
    proc = spawn_node("person_sim", log, "-p", "script:=sweep", "-p", "loop:=false",
                      "-p", "override_timeout_s:=0.6")
    target = np.array([0.55, 0.12, 1.31])

    def send(frame: str, p: np.ndarray) -> None:
        msg = PointStamped()
        msg.header.frame_id = frame
        msg.point.x, msg.point.y, msg.point.z = (float(v) for v in p)
        pub.publish(msg)

    def wrist() -> np.ndarray | None:
        return seen["r_wrist_1"][1] if "r_wrist_1" in seen else None

    def at(p: np.ndarray) -> bool:
        w = wrist()
        return w is not None and bool(np.linalg.norm(w - p) < 1e-6)

    try:
        assert probe.spin_until(lambda: wrist() is not None, 15.0), log_text(log)
        assert not at(target)
        # A point in another frame is rejected: the wrist stays on its script.
        for _ in range(10):
            send("map", target)
            probe.spin_for(0.05)
        assert not at(target)
        # In the world frame it moves the wrist.
        ok = False
        for _ in range(100):
            send("world", target)
            probe.spin_for(0.05)
            if at(target):
                ok = True
                break
        assert ok, f"wrist at {wrist()}, wanted {target}\n{log_text(log)}"
        # Stop sending: after the timeout the script has the wrist again.
        assert probe.spin_until(lambda: not at(target), 5.0)
        assert np.linalg.norm(wrist() - target) > 0.05
    finally:
        code = stop(proc)
    assert code == 0
    text = log_text(log)
    assert "override of r_wrist started" in text
    assert "override of r_wrist ended" in text
    assert "rejected" in text


def test_invalid_parameter_exits_with_a_message(tmp_path: Path) -> None:
    log = tmp_path / "person_sim.log"
    proc = spawn_node("person_sim", log, "-p", "script:=moonwalk")
    try:
        code = proc.wait(20.0)
    finally:
        stop(proc)
    assert code == 1
    assert "script = 'moonwalk' is not one of demo, sweep" in log_text(log)


def test_several_people_each_with_their_frames_ids_and_overrides(probe: Probe,
                                                                  tmp_path: Path) -> None:
    from geometry_msgs.msg import PointStamped

    from motion_graph.ros import qos
    from motion_graph.ros.conversions import TRACKED_IDS_TYPE, tracked_ids_from_msg
    from motion_graph.sim.person import left_visitor, right_visitor

    seen = _tf_recorder(probe)
    tracked: list[tuple[str, ...]] = []
    probe.node.create_subscription(TRACKED_IDS_TYPE, "/humans/bodies/tracked",
                                   lambda m: tracked.append(tracked_ids_from_msg(m)), qos.EVENTS)
    pub = probe.node.create_publisher(PointStamped, "/person_sim/r_wrist_b", qos.COMMANDS)
    log = tmp_path / "person_sim.log"
    # script time 6 s: both stand in front of the character, hands down
    proc = spawn_node("person_sim", log, "-p", "people:=['a:left', 'b:right']",
                      "-p", "start_s:=6.0", "-p", "loop:=false", "-p", "rate:=40.0")
    target = np.array([0.40, -0.25, 1.15])
    try:
        want = {f"{p}_{i}" for p in PARTS for i in "ab"}
        assert probe.spin_until(lambda: want <= set(seen), 15.0), (
            f"frames seen: {sorted(seen)}\n{log_text(log)}")
        assert probe.spin_until(lambda: bool(tracked) and set(tracked[-1]) == {"a", "b"}, 5.0)
        left, right = left_visitor("a").parts(6.0), right_visitor("b").parts(6.0)
        np.testing.assert_allclose(seen["body_a"][1], left["body"].p, atol=0.05)  # ~0.1 s on
        np.testing.assert_allclose(seen["body_b"][1], right["body"].p, atol=0.05)
        msg = PointStamped()
        msg.header.frame_id = "world"
        msg.point.x, msg.point.y, msg.point.z = (float(v) for v in target)

        def moved() -> bool:
            pub.publish(msg)
            return bool(np.linalg.norm(seen["r_wrist_b"][1] - target) < 1e-6)

        assert probe.spin_until(moved, 10.0), log_text(log)
        assert np.linalg.norm(seen["r_wrist_a"][1] - target) > 0.3  # only b's wrist moved
    finally:
        code = stop(proc)
    assert code == 0, log_text(log)
    assert "override of r_wrist started (person b)" in log_text(log)


def test_bad_people_entries_are_refused(tmp_path: Path) -> None:
    log = tmp_path / "person_sim.log"
    proc = spawn_node("person_sim", log, "-p", "people:=['1:left', '1:right']")
    try:
        code = proc.wait(20.0)
    finally:
        stop(proc)
    assert code != 0
    assert "id '1' is given twice" in log_text(log)

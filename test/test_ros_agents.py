"""What an agent does over ROS, with real nodes in separate processes over DDS.

The kinematic character (``sim_node``), ``person_sim`` playing two people (or this test
playing a ROS4HRI tracker) and the motion node, through :class:`SimWorld`: re-binding an
input node moves the hand to the new person within the motion's duration and without a
jump; bad bindings are refused with the valid names; ``hri_msgs/IdsList`` on
``/humans/bodies/tracked`` plus REP-155 frames drive the wave; a 100 m wrist jump is
rejected and counted on ``/diagnostics``; the freeze option holds a target through a state;
the hand-over completes with two simulated people.

"No jump": the hand's path is sampled from ``/joint_states`` (forward kinematics). A re-bind
is a fresh minimum-jerk move of d in T = 1 s, peak speed 1.875 d / T (0.5 m/s here); the
limit below is twice that, for the samples' jitter. Without the step rule the move to the
new person takes follow_s (0.3 s), about 1.6 m/s.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rclpy")
pytest.importorskip("tf2_msgs.msg")
pytest.importorskip("hri_msgs.msg")

from motion_graph.geometry import Pose
from motion_graph.testing.sim_world import SimWorld, SimWorldError

pytest_plugins = ["motion_graph.testing.fixtures"]
pytestmark = pytest.mark.ros

WRIST_1 = np.array([0.42, -0.10, 1.22])
WRIST_2 = np.array([0.40, -0.36, 1.05])
"""Two wrists in front of the character's right shoulder, within reach, 0.31 m apart [m]."""

REACH = """
version: 1
name: reach
graph:
  nodes:
    - {name: wrist, type: person, part: r_wrist, person: "1", timeout_s: 1.0}
    - {name: cup, type: frame, frame: cup}
    - {name: goal, type: output, inputs: {target: wrist}}
machine:
  initial: reach
  states:
    - name: reach
      motions: [{part: right_hand, target: goal, duration_s: 1.0, follow_s: 0.3}]
"""


def _file(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / f"{name}.yaml"
    path.write_text(text, encoding="utf-8")
    return path


def _hand_path(world: SimWorld, duration_s: float) -> tuple[np.ndarray, np.ndarray]:
    """The right hand from /joint_states over the next ``duration_s``: stamps, positions.

    The stamps [s] are sim_node's, so the samples' delivery jitter does not count.
    """
    start = world.observer.now_s()
    time.sleep(duration_s)
    ts, ps = [], []
    for t, q in world.observer.joint_history(since_s=start - 0.05):
        ts.append(t)
        ps.append(np.asarray(world.robot.frame_pose(
            np.array([q[n] for n in world.robot.joint_names]), "r_hand")[0]))
    return np.array(ts), np.array(ps)


def _two_wrists(world: SimWorld) -> None:
    world.move_person("r_wrist", WRIST_1, person="1")
    world.move_person("r_wrist", WRIST_2, person="2")


def test_a_bind_moves_the_hand_to_the_newly_bound_person_without_a_jump(
        start_sim, tmp_path: Path) -> None:
    world = start_sim(_file(tmp_path, "reach", REACH), body="kinematic",
                      people=["1:right", "2:left"], person_start_s=6.0, person_loop=False)
    _two_wrists(world)
    d = world.wait_for_distance("right_hand", WRIST_1, below_m=0.02, timeout_s=20.0, hold_s=0.3)
    assert d < 0.02, world.report()
    assert world.bindings["bindings"]["wrist"]["source"] == "1"
    t0 = world.observer.now_s()
    world.bind("wrist", "2")
    ts, ps = _hand_path(world, 2.0)
    # The speed over 0.1 s spans: a loaded sim_node stamps some postures a tick early or
    # late, which doubles a single 20 ms sample's speed; a jump of the hand to the new
    # wrist would still be its whole distance within one span.
    later = np.searchsorted(ts, ts + 0.1)
    ok = later < len(ts)
    i, j = np.flatnonzero(ok), later[ok]
    speed = np.linalg.norm(ps[j] - ps[i], axis=1) / (ts[j] - ts[i])
    dist = float(np.linalg.norm(WRIST_2 - WRIST_1))
    assert speed.max() < 2 * 1.875 * dist / 1.0, f"peak {speed.max():.2f} m/s\n{world.report()}"
    # within the motion's duration (1 s) plus the set's and the samples' latency (0.3 s)
    arrived = ts[np.linalg.norm(ps - WRIST_2, axis=1) < 0.02]
    assert arrived.size and arrived[0] - t0 < 1.3, world.report()
    b = world.bindings["bindings"]["wrist"]
    assert (b["source"], b["default"], b["current"], b["valid"]) == ("2", "1", "2", True)


def test_unknown_nodes_and_malformed_frames_are_refused_with_the_valid_names(
        start_sim, tmp_path: Path) -> None:
    world = start_sim(_file(tmp_path, "reach", REACH), body="kinematic", person="sweep")
    with pytest.raises(SimWorldError, match=r"bind\.wirst: no bindable node 'wirst'; valid: "
                                            r"'wrist', 'cup'"):
        world.bind("wirst", "2")
    with pytest.raises(SimWorldError, match=r"cannot bind 'cup' \(frame\): a frame name must "
                                            r"be non-empty, without spaces or a leading '/'"):
        world.bind("cup", "/my cup")
    with pytest.raises(SimWorldError, match=r"cannot bind 'wrist' \(person\): a person is a "
                                            r"rule \(nearest, recent, engaged, chosen\) or an id"):
        world.bind("wrist", "the tall one")
    with pytest.raises(SimWorldError, match=r"chosen_person must be empty or letters"):
        world.choose_person("a b")
    with pytest.raises(SimWorldError, match=r"bogus: the node has no such parameter"):
        world.set_node_params("/motion_graph", {"bogus": 1})
    world.bind("cup", "mug_2")  # a good one goes through
    deadline = time.monotonic() + 5.0
    while world.bindings["bindings"]["cup"]["source"] != "mug_2" and time.monotonic() < deadline:
        time.sleep(0.05)
    assert world.bindings["bindings"]["cup"]["source"] == "mug_2"
    assert world.bindings["bindings"]["wrist"]["source"] == "1"


class _Tracker:
    """This test as a ROS4HRI skeleton tracker: REP-155 frames under a camera, an IdsList."""

    def __init__(self, world: SimWorld) -> None:
        from motion_graph.ros import qos
        from motion_graph.ros.conversions import TRACKED_BODIES_TOPIC, TRACKED_IDS_TYPE

        self.world = world
        self.obs = world.observer
        self.pub = self.obs.node.create_publisher(TRACKED_IDS_TYPE, TRACKED_BODIES_TOPIC,
                                                  qos.EVENTS)

    def publish(self, ids: list[str], body: tuple[float, float], wrist: np.ndarray) -> None:
        from hri_msgs.msg import IdsList

        ident = np.eye(3)
        frames = [("world", "camera", Pose(np.array([0.0, 0.0, 1.5]), ident))]
        for bid in ("7",):  # body frame at the hips, the rest under it (REP-155)
            hips = np.array([body[0], body[1], 0.95])
            frames += [
                ("camera", f"body_{bid}", Pose(np.array([body[0], body[1], -0.55]), ident)),
                (f"body_{bid}", f"head_{bid}", Pose(np.array([0.0, 0.0, 0.65]), ident)),
                (f"body_{bid}", f"r_wrist_{bid}", Pose(wrist - hips, ident))]
        # one message, one stamp, as a skeleton tracker sends a frame's skeleton (sent one by
        # one, a slow test would put milliseconds between the camera's and the wrist's stamp)
        self.obs.send_transforms(frames)
        self.pub.publish(IdsList(ids=ids))

    def run(self, seconds: float, ids: list[str], body: tuple[float, float],
            wrist: np.ndarray, *, glitch: tuple[float, float] | None = None) -> None:
        """Publish at 30 Hz; between glitch = (start, end) [s] the wrist is 100 m away."""
        t0 = time.monotonic()
        while (t := time.monotonic() - t0) < seconds:
            w = wrist
            if glitch is not None and glitch[0] <= t < glitch[1]:
                w = wrist + np.array([100.0, 0.0, 0.0])
            self.publish(ids, body, w)
            time.sleep(1.0 / 30.0)


def test_idslist_and_rep155_frames_drive_the_wave(start_sim) -> None:
    world = start_sim("wave", body="kinematic", person_sim=False)
    tracker = _Tracker(world)
    wrist = np.array([1.0, 0.2, 0.8])
    # frames of body 7 on TF, but the tracker lists nobody: not a person
    tracker.run(2.5, [], (1.0, 0.0), wrist)
    key = "tracked bodies (/humans/bodies/tracked)"
    deadline = time.monotonic() + 5.0  # /diagnostics comes once a second
    while world.diagnostics().get(key) != "none" and time.monotonic() < deadline:
        tracker.run(0.2, [], (1.0, 0.0), wrist)
    assert world.diagnostics().get(key) == "none", world.diagnostics()
    assert world.states == ["idle"], world.report()
    tracker.run(0.5, ["7"], (1.0, 0.0), wrist)
    deadline = time.monotonic() + 20.0
    while "wave_out" not in world.states and time.monotonic() < deadline:
        tracker.publish(["7"], (1.0, 0.0), wrist)
        time.sleep(1.0 / 30.0)
    assert "wave_out" in world.states, world.report()
    assert world.states[:2] == ["idle", "greet"], world.report()
    assert world.bindings["people"] == ["7"]


def test_a_100_m_wrist_jump_is_rejected_and_counted_on_diagnostics(start_sim) -> None:
    world = start_sim("hand_match", body="kinematic", person_sim=False,
                      params={"update_interval": 0.1})
    tracker = _Tracker(world)
    wrist = np.array([0.42, -0.22, 1.18])
    tracker.run(6.0, ["7"], (0.95, 0.0), wrist)
    d = world.part_distance("right_hand", wrist)
    assert "match" in world.states and d < 0.03, f"{d}\n{world.report()}"
    # 0.2 s of a wrist 100 m away, longer than the sampling interval (0.1 s)
    t0 = time.monotonic()
    far = []
    while time.monotonic() - t0 < 2.0:
        tracker.run(0.1, ["7"], (0.95, 0.0), wrist,
                    glitch=(0.0, 0.2 - (time.monotonic() - t0)))
        far.append(world.part_distance("right_hand", wrist))
    assert max(far) < 0.03, f"the hand went {max(far):.3f} m from the wrist\n{world.report()}"
    assert world.state == "match", world.report()
    deadline = time.monotonic() + 5.0
    key = "person frames rejected: faster than 5 m/s"
    while int(world.diagnostics().get(key, "0")) == 0 and time.monotonic() < deadline:
        tracker.run(0.2, ["7"], (0.95, 0.0), wrist)
    assert int(world.diagnostics().get(key, "0")) >= 1, world.diagnostics()
    assert "r_wrist_7 moved" in world.diagnostics()["person glitch, latest"]


FREEZE = """
version: 1
name: freeze
graph:
  nodes:
    - {name: wrist, type: person, part: r_wrist, person: "1", timeout_s: 1.0}
    - {name: goal, type: output, inputs: {target: wrist}}
machine:
  initial: wait
  states:
    - name: wait
      transitions: [{to: hold, event: go, guard: {seen: wrist}}]
    - name: hold
      motions: [{part: right_hand, target: goal, duration_s: 0.8, freeze: entry}]
      transitions:
        - {to: hold, on: motion_done}
        - {to: again, event: again}
    - name: again
      transitions: [{to: hold, after_s: 0.05}]
"""


def test_the_freeze_option_holds_the_target_through_a_state(start_sim, tmp_path: Path) -> None:
    world = start_sim(_file(tmp_path, "freeze", FREEZE), body="kinematic", person="sweep")
    world.move_person("r_wrist", WRIST_1)
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline:  # the dragged wrist is what the tracker sends
        seen = world.person_position("r_wrist")
        if seen is not None and np.linalg.norm(seen - WRIST_1) < 1e-6:
            break
        time.sleep(0.05)
    # 'go' counts only while the node has the wrist (the guard): on a loaded host it may
    # not have read it yet when the first one comes, so it is sent until the state changes
    deadline = time.monotonic() + 20.0
    while not world.wait_for_state("hold", 0.5) and time.monotonic() < deadline:
        world.send_event("go")
    assert world.wait_for_state("hold", 0.1), world.report()
    d = world.wait_for_distance("right_hand", WRIST_1, below_m=0.005, timeout_s=10.0,
                                hold_s=0.3)
    assert d < 0.005, world.report()
    held = world.part_position("right_hand")
    world.move_person("r_wrist", WRIST_2)  # the live target moves 0.31 m ...
    deadline = time.monotonic() + 3.0
    while time.monotonic() < deadline:
        live = world.target_position("goal")
        if live is not None and np.linalg.norm(live - WRIST_2) < 1e-3:
            break
        time.sleep(0.05)
    time.sleep(1.5)  # ... and the state loops into itself twice meanwhile
    assert np.linalg.norm(world.target_position("goal") - WRIST_2) < 1e-3
    assert np.linalg.norm(world.part_position("right_hand") - held) < 0.01, world.report()
    loops = world.log_tail("motion_node", 200).count("state hold -> hold")
    assert loops >= 2, world.report()  # (a loop into itself is not a new /state)
    world.send_event("again")  # entering from another state takes it anew
    d = world.wait_for_distance("right_hand", WRIST_2, below_m=0.03, timeout_s=10.0)
    assert d < 0.03, world.report()


def test_the_handover_completes_with_two_simulated_people(start_sim) -> None:
    # script time 6 s: both people stand in front of the character; person 2 offers a hand
    # at 8 s, within reach of the right hand, for 10 s
    world = start_sim("handover", body="kinematic", people=["1:left", "2:right"],
                      person_start_s=6.0, person_loop=False)
    deadline = time.monotonic() + 10.0  # both people seen (a loaded host starts slowly)
    while (sorted(world.bindings.get("people", [])) != ["1", "2"]
           and time.monotonic() < deadline):
        time.sleep(0.05)
    assert sorted(world.bindings["people"]) == ["1", "2"]
    time.sleep(0.5)
    assert world.states == ["idle"], world.report()  # nobody chosen yet
    world.choose_person("2")
    assert world.wait_for_state("wave_out", 15.0), world.report()
    # the object (in the hand) is at the person's hand when it is released: the hand-wrist
    # distance as this observer saw it in its last second before the event came (a loaded
    # host delays the event's arrival while the hand already returns)
    seen: list[tuple[float, float]] = []
    deadline = time.monotonic() + 30.0
    while not world.wait_for_emitted("released", 0.02) and time.monotonic() < deadline:
        wrist = world.frame_position("r_wrist_2", max_age_s=None)
        if wrist is not None:
            seen.append((time.monotonic(), world.part_distance("right_hand", wrist)))
    assert "released" in world.emitted, world.report()
    # the event and the state come on two topics: on a loaded host /state can come later
    assert world.wait_for_state("release", 5.0), world.report()
    states = world.states
    for a, b in (("greet", "offer"), ("offer", "release")):
        assert states.index(a) < states.index(b), states
    last_s = time.monotonic() - 1.0
    recent = [d for t, d in seen if t >= last_s]
    assert recent and min(recent) < 0.15, (recent, world.report())
    assert world.wait_for_state("done", 5.0), world.report()
    world.choose_person("1")  # turn to the other
    deadline = time.monotonic() + 5.0
    while (world.bindings["bindings"]["person_head"]["current"] != "1"
           and time.monotonic() < deadline):
        time.sleep(0.05)
    assert world.bindings["chosen_person"] == "1"
    head = world.frame_position("head_1", max_age_s=None)
    assert head is not None
    gaze = world.robot.frame_pose(world.joint_positions(), "gaze")
    deadline = time.monotonic() + 5.0
    while time.monotonic() < deadline:
        gaze = world.robot.frame_pose(world.joint_positions(), "gaze")
        to_head = head - np.asarray(gaze[0])
        if math.atan2(to_head[1], to_head[0]) - math.atan2(gaze[1][1, 0], gaze[1][0, 0]) < 0.1:
            break
        time.sleep(0.05)
    to_head = head - np.asarray(gaze[0])
    yaw_err = abs(math.atan2(to_head[1], to_head[0]) - math.atan2(gaze[1][1, 0], gaze[1][0, 0]))
    assert yaw_err < 0.15, f"gaze {yaw_err:.2f} rad off person 1\n{world.report()}"


def test_ros4hri_persons_body_ids_and_engagement_choose_whom_to_wave_at(start_sim,
                                                                       tmp_path: Path) -> None:
    from hri_msgs.msg import EngagementLevel, IdsList
    from std_msgs.msg import String

    from motion_graph.ros import qos

    text = (Path(__file__).resolve().parents[1] / "config/behaviors/wave.yaml").read_text()
    engaged = text.replace("part: head, person: nearest", "part: head, person: engaged")
    assert engaged != text
    world = start_sim(_file(tmp_path, "wave_engaged", engaged), body="kinematic",
                      person_sim=False)
    tracker = _Tracker(world)
    node = world.observer.node
    persons = node.create_publisher(IdsList, "/humans/persons/tracked", qos.EVENTS)
    body_id = node.create_publisher(String, "/humans/persons/anna/body_id", qos.LATCHED)
    engagement = node.create_publisher(EngagementLevel, "/humans/persons/anna/engagement_status",
                                       qos.EVENTS)
    wrist = np.array([1.0, 0.2, 0.8])

    def publish(level: int, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            tracker.publish(["7"], (1.0, 0.0), wrist)
            persons.publish(IdsList(ids=["anna"]))
            body_id.publish(String(data="7"))
            engagement.publish(EngagementLevel(level=level))
            time.sleep(1.0 / 30.0)

    publish(EngagementLevel.ENGAGING, 3.0)  # anna (body 7) is there, but not engaged yet
    assert world.states == ["idle"], world.report()
    assert world.bindings["people"] == ["anna"], world.bindings
    assert world.bindings["engagement"] == {"anna": 2}
    assert "anna (body 7)" in world.diagnostics().get("tracked persons (/humans/persons/tracked)",
                                                      "")
    deadline = time.monotonic() + 20.0
    while "greet" not in world.states and time.monotonic() < deadline:
        publish(EngagementLevel.ENGAGED, 0.2)
    assert "greet" in world.states, world.report()
    # ~/bindings is rebuilt every 0.2 s and may reach this observer after /state
    deadline = time.monotonic() + 2.0
    while (world.bindings["bindings"]["person_head"]["current"] != "anna"
           and time.monotonic() < deadline):
        publish(EngagementLevel.ENGAGED, 0.1)
    assert world.bindings["bindings"]["person_head"]["current"] == "anna", world.bindings

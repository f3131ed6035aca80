"""Run-time bindings of input nodes, the person-selection rules and the ``object`` node.

Tolerances: positions are copied or one rotation plus one addition away from exact, so
1e-12 m is well above rounding.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
import pytest

from motion_graph.geometry import Pose, yaw_matrix
from motion_graph.graph import GraphInputs, StampedPose, TargetGraph
from motion_graph.graph.bindings import BindingError, frame_name_problem
from motion_graph.graph.people import RULES, most_recent_person, nearest_person
from motion_graph.spec.behavior import GraphSpec, NodeSpec
from motion_graph.spec.node_types import NODE_TYPES

ATOL = 1e-12


def N(name: str, type_: str, inputs: Mapping[str, str] | None = None,
      **settings: object) -> NodeSpec:
    return NodeSpec(name, type_, inputs=dict(inputs or {}), settings=settings)


def sp(p: object, stamp: float = 0.0, yaw: float = 0.0) -> StampedPose:
    return StampedPose(Pose(np.array(p, dtype=float), yaw_matrix(yaw)), stamp)


def graph(*nodes: NodeSpec, part_names: tuple[str, ...] | None = None) -> TargetGraph:
    return TargetGraph(GraphSpec(tuple(nodes)), part_names=part_names)


TWO = {"1": {"head": sp([1.0, 0.5, 1.6]), "body": sp([1.0, 0.5, 1.1])},
       "2": {"head": sp([2.0, -0.5, 1.6]), "body": sp([2.0, -0.5, 1.1])}}


# ---- the registry says what is bindable


def test_bindable_types_come_from_the_registry() -> None:
    assert {n for n, t in NODE_TYPES.items() if t.binding} == {"frame", "person", "object"}
    g = graph(N("cup", "frame", frame="cup"), N("head", "person", part="head"),
              N("box", "object", frame="box"), N("k", "constant"),
              N("out", "output", {"target": "cup"}))
    assert g.bindable == ("cup", "head", "box")
    b = g.bindings()
    assert [(x.source, x.default, x.type) for x in b.values()] == [
        ("cup", "cup", "frame"), ("nearest", "nearest", "person"), ("box", "box", "object")]


# ---- refusals name the valid choices and change nothing


def test_unknown_or_unbindable_node_is_refused_with_the_bindable_names() -> None:
    g = graph(N("cup", "frame", frame="cup"), N("head", "person", part="head"),
              N("out", "output", {"target": "cup"}))
    with pytest.raises(BindingError, match=r"'nope': no such node.*valid: 'cup', 'head'"):
        g.bind("nope", "x")
    with pytest.raises(BindingError, match=r"'out'.*'output' has no source.*valid: 'cup', 'head'"):
        g.bind("out", "x")
    assert g.binding("cup").source == "cup"


@pytest.mark.parametrize("bad", ["", "/cup", "my cup", "cup\t", 3, None])
def test_malformed_frames_are_refused(bad: object) -> None:
    g = graph(N("cup", "frame", frame="cup"), N("box", "object", frame="box"))
    for node in ("cup", "box"):
        with pytest.raises(BindingError, match="a frame name must be"):
            g.bind(node, bad)
    assert g.binding("cup").source == "cup" and g.binding("box").source == "box"


def test_person_sources_are_rules_or_ids() -> None:
    g = graph(N("head", "person", part="head"))
    for ok in (*RULES, "7", "a_b3"):
        g.bind("head", ok)
        assert g.binding("head").source == ok
    for bad in ("", "a b", "person/1", "r-1"):
        with pytest.raises(BindingError, match=r"a person is a rule \(nearest, recent, engaged, "
                           r"chosen\) or an id"):
            g.bind("head", bad)
    assert frame_name_problem("world") is None


# ---- a re-bind: lost until seen, downstream reset


def test_rebinding_a_frame_reads_the_new_frame_and_counts_as_lost_until_seen() -> None:
    g = graph(N("cup", "frame", frame="cup"),
              N("near", "offset", {"frame": "cup"}, position=[0.0, 0.0, 0.1]),
              N("hold", "sample_hold", {"source": "near"}, interval_s=10.0),
              N("goal", "output", {"target": "hold"}), N("other", "frame", frame="x"))
    inputs = GraphInputs(frames={"cup": sp([0.5, 0.0, 1.0]), "x": sp([9.0, 9.0, 9.0])})
    g.evaluate(inputs, 0.0)
    assert g.value("goal").valid
    affected = g.bind("cup", "mug")
    assert affected == {"cup", "near", "hold", "goal"}
    assert not any(g.value(n).valid for n in affected) and g.value("other").valid
    g.evaluate(inputs, 0.1)  # 'mug' not there: lost
    assert not g.value("goal").valid
    inputs.frames["mug"] = sp([0.2, 0.3, 0.9], stamp=0.2)
    g.evaluate(inputs, 0.2)  # seen: the sample_hold samples the new source at once
    assert g.value("goal").valid
    np.testing.assert_allclose(g.value("goal").p, [0.2, 0.3, 1.0], atol=ATOL)
    assert g.binding("cup").source == "mug" and g.binding("cup").default == "cup"


def test_rebinding_a_person_to_an_id_and_back_to_a_rule() -> None:
    g = graph(N("head", "person", part="head"), N("look", "output", {"target": "head"}))
    inputs = GraphInputs(people=dict(TWO))
    g.evaluate(inputs, 0.0)
    assert g.binding("head").current == "1"  # nearest: 1.12 m against 2.06 m
    g.bind("head", "2")
    g.evaluate(inputs, 0.01)
    np.testing.assert_allclose(g.value("look").p, [2.0, -0.5, 1.6], atol=ATOL)
    assert g.binding("head").current == "2" and g.binding("head").valid
    g.bind("head", "nearest")
    g.evaluate(inputs, 0.02)
    assert g.binding("head").current == "1"


# ---- the rules


def _at(t: float, *ids: str) -> GraphInputs:
    """Those of TWO stamped ``t`` [s]."""
    return GraphInputs(people={i: {k: StampedPose(v.pose, t) for k, v in TWO[i].items()}
                               for i in ids})


def test_recent_picks_the_newcomer_and_forgets_who_left() -> None:
    g = graph(N("head", "person", part="head", person="recent"))
    g.evaluate(_at(0.0, "1"), 0.0)
    assert g.binding("head").current == "1"
    g.evaluate(_at(1.0, "1", "2"), 1.0)  # 2 appeared after 1
    assert g.binding("head").current == "2"
    g.evaluate(_at(2.0, "1"), 2.0)  # 2 left
    assert g.binding("head").current == "1"
    g.evaluate(_at(3.0, "1", "2"), 3.0)  # 2 is back: a newcomer again
    assert g.binding("head").current == "2"
    # ties (appeared together) go to the smallest id; stale people are not candidates
    assert most_recent_person(TWO, {"1": 0.0, "2": 0.0}, 0.0, 0.5) == "1"
    stale = {"1": TWO["1"], "2": {"head": sp([2.0, 0.0, 1.6], stamp=-1.0)}}
    assert most_recent_person(stale, {"1": 0.0, "2": 5.0}, 0.0, 0.5) == "1"


def test_engaged_picks_the_nearest_engaged_person_or_nobody() -> None:
    g = graph(N("head", "person", part="head", person="engaged"))
    inputs = GraphInputs(people=dict(TWO))
    g.evaluate(inputs, 0.0)
    assert not g.value("head").valid  # no engagement reported: nobody
    inputs.engagement = {"1": 2, "2": 3}  # 1 engaging, 2 engaged
    g.evaluate(inputs, 0.1)
    assert g.binding("head").current == "2"
    inputs.engagement = {"1": 3, "2": 3}
    g.evaluate(inputs, 0.2)
    assert g.binding("head").current == "1"  # both engaged: the nearer


def test_chosen_follows_the_agents_choice_for_every_part() -> None:
    g = graph(N("head", "person", part="head", person="chosen"),
              N("body", "person", part="body", person="chosen"))
    inputs = GraphInputs(people=dict(TWO))
    g.evaluate(inputs, 0.0)
    assert not g.value("head").valid  # nobody chosen yet
    inputs.chosen_person = "2"
    g.evaluate(inputs, 0.1)
    np.testing.assert_allclose(g.value("head").p, [2.0, -0.5, 1.6], atol=ATOL)
    np.testing.assert_allclose(g.value("body").p, [2.0, -0.5, 1.1], atol=ATOL)
    assert g.switched == []  # from nobody to somebody is not a switch
    inputs.chosen_person = "1"
    g.evaluate(inputs, 0.2)
    assert g.switched == ["head", "body"]
    g.evaluate(inputs, 0.3)
    assert g.switched == []


def test_nearest_person_among() -> None:
    assert nearest_person(TWO, 0.0, 0.5, among={"2": 1}) == "2"
    assert nearest_person(TWO, 0.0, 0.5, among={}) is None


# ---- the object node


def test_object_from_tf_or_held_by_a_part_at_the_grasp_offset() -> None:
    g = graph(N("cup", "object", frame="cup", size=[0.08, 0.08, 0.1]),
              N("held", "object", frame="mug", held_by="right_hand", grasp=[0.1, 0.0, -0.02]),
              part_names=("right_hand", "torso"))
    hand = Pose(np.array([0.3, -0.2, 1.0]), yaw_matrix(math.pi / 2))
    inputs = GraphInputs(frames={"cup": sp([0.6, 0.1, 0.8], stamp=0.0)},
                         parts={"right_hand": hand})
    g.evaluate(inputs, 0.0)
    np.testing.assert_allclose(g.value("cup").p, [0.6, 0.1, 0.8], atol=ATOL)
    # grasp (0.1, 0, -0.02) in the hand frame, turned 90 deg about z: (0, 0.1, -0.02)
    np.testing.assert_allclose(g.value("held").p, [0.3, -0.1, 0.98], atol=ATOL)
    np.testing.assert_allclose(g.value("held").R, hand.R, atol=ATOL)
    assert g.binding("held").current == "held by right_hand"
    assert g.binding("cup").as_dict()["size"] == [0.08, 0.08, 0.1]
    assert g.binding("held").size == (0.0, 0.0, 0.0)  # not given: a point
    g.evaluate(inputs, 0.6)  # the cup's frame is stale; the held one is never stale
    assert not g.value("cup").valid and g.value("held").valid
    g.bind("held", "cup")  # let go: now read from TF
    inputs.frames["cup"] = sp([0.7, 0.0, 0.8], stamp=0.7)
    g.evaluate(inputs, 0.7)
    np.testing.assert_allclose(g.value("held").p, [0.7, 0.0, 0.8], atol=ATOL)
    assert g.binding("held").current == "cup"


def test_object_held_by_an_unknown_part_is_refused() -> None:
    from motion_graph.graph import GraphError

    with pytest.raises(GraphError, match="unknown body part 'tentacle'; valid: 'right_hand'"):
        graph(N("held", "object", frame="mug", held_by="tentacle"), part_names=("right_hand",))

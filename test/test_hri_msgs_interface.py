"""hri_msgs (ROS4HRI, REP-155): the generated IdsList and EngagementLevel are wire-compatible.

No released hri_msgs package for this ROS distribution can be installed here, so its type
hashes are checked in two steps:

1. a type hash written from REP-2011 (RIHS01: SHA-256 of the type description with the
   fields' names and types, and the referenced types sorted by name, default values left
   out) reproduces the hashes the real std_msgs and builtin_interfaces wheels ship and the
   tf2_msgs/TFMessage hash real Jazzy/Kilted systems announce;
2. that function, applied to ROS4HRI's published definitions (ros4hri/hri_msgs 2.0.0,
   ``msg/IdsList.msg``: ``std_msgs/Header header``, ``string[] ids``;
   ``msg/EngagementLevel.msg``: ``std_msgs/Header header``, ``uint8 level`` and five
   constants, which the hash leaves out), gives the hashes of the generated package.

So a ROS4HRI tracker publishing the real ``hri_msgs/msg/IdsList`` on
``/humans/bodies/tracked`` matches this package's subscribers (DDS compares type names and,
on Jazzy and later, these hashes).
"""

from __future__ import annotations

import hashlib
import json
import os
import random
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

hri_msgs = pytest.importorskip("hri_msgs")

# REP-2011 / type_description_interfaces FieldType ids
NESTED, UINT8, INT32, UINT32, STRING, STRING_SEQUENCE = 1, 3, 6, 7, 17, 161
NESTED_SEQUENCE = 145


def field(name: str, type_id: int, nested: str = "") -> dict[str, object]:
    return {"name": name, "type": {"type_id": type_id, "capacity": 0, "string_capacity": 0,
                                   "nested_type_name": nested}}


def rihs01(type_name: str, fields: list[dict[str, object]],
           referenced: list[dict[str, object]]) -> str:
    """The RIHS01 type hash of a message (REP-2011)."""
    description = {
        "type_description": {"type_name": type_name, "fields": fields},
        "referenced_type_descriptions": sorted(referenced, key=lambda d: str(d["type_name"])),
    }
    text = json.dumps(description, separators=(", ", ": "))
    return "RIHS01_" + hashlib.sha256(text.encode("ascii")).hexdigest()


def td(type_name: str, *fields: dict[str, object]) -> dict[str, object]:
    return {"type_name": type_name, "fields": list(fields)}


TIME = td("builtin_interfaces/msg/Time", field("sec", INT32), field("nanosec", UINT32))
HEADER = td("std_msgs/msg/Header", field("stamp", NESTED, "builtin_interfaces/msg/Time"),
            field("frame_id", STRING))
TFMESSAGE_HASH = "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087"
"""tf2_msgs/msg/TFMessage on real ROS 2 Jazzy/Kilted systems."""


def _shipped_hash(package: str, msg: str) -> str:
    """The hash a package's share/<package>/msg/<msg>.json holds (as built by rosidl)."""
    mod = __import__(package)
    for prefix in (Path(mod.__file__).resolve().parents[4], Path(sys.prefix)):
        f = prefix / "share" / package / "msg" / f"{msg}.json"
        if f.is_file():
            hashes = json.loads(f.read_text())["type_hashes"]
            return str(next(h["hash_string"] for h in hashes
                            if h["type_name"] == f"{package}/msg/{msg}"))
    raise AssertionError(f"no {package}/msg/{msg}.json")


def test_the_rihs01_function_reproduces_published_hashes() -> None:
    assert rihs01(TIME["type_name"], TIME["fields"], []) == _shipped_hash(  # type: ignore[arg-type]
        "builtin_interfaces", "Time")
    assert rihs01(HEADER["type_name"], HEADER["fields"], [TIME]) == _shipped_hash(  # type: ignore[arg-type]
        "std_msgs", "Header")
    # tf2_msgs/TFMessage: geometry_msgs/TransformStamped[] transforms
    vector3 = td("geometry_msgs/msg/Vector3", *(field(a, 11) for a in "xyz"))
    quaternion = td("geometry_msgs/msg/Quaternion", *(field(a, 11) for a in "xyzw"))
    transform = td("geometry_msgs/msg/Transform",
                   field("translation", NESTED, "geometry_msgs/msg/Vector3"),
                   field("rotation", NESTED, "geometry_msgs/msg/Quaternion"))
    stamped = td("geometry_msgs/msg/TransformStamped",
                 field("header", NESTED, "std_msgs/msg/Header"),
                 field("child_frame_id", STRING),
                 field("transform", NESTED, "geometry_msgs/msg/Transform"))
    assert rihs01("tf2_msgs/msg/TFMessage",
                  [field("transforms", NESTED_SEQUENCE, "geometry_msgs/msg/TransformStamped")],
                  [TIME, HEADER, vector3, quaternion, transform, stamped]) == TFMESSAGE_HASH


def test_generated_hri_msgs_have_the_hashes_of_ros4hris_definitions() -> None:
    ids = rihs01("hri_msgs/msg/IdsList", [field("header", NESTED, "std_msgs/msg/Header"),
                                          field("ids", STRING_SEQUENCE)], [HEADER, TIME])
    engagement = rihs01("hri_msgs/msg/EngagementLevel",
                        [field("header", NESTED, "std_msgs/msg/Header"),
                         field("level", UINT8)], [HEADER, TIME])
    assert _shipped_hash("hri_msgs", "IdsList") == ids
    assert _shipped_hash("hri_msgs", "EngagementLevel") == engagement
    script = (Path(__file__).resolve().parents[1] / "scripts/build_interfaces.sh").read_text()
    assert f"hri_msgs/msg/IdsList={ids}" in script  # what the build verifies
    assert f"hri_msgs/msg/EngagementLevel={engagement}" in script


def test_fields_and_constants_are_ros4hris() -> None:
    from hri_msgs.msg import EngagementLevel, IdsList

    assert IdsList.get_fields_and_field_types() == {
        "header": "std_msgs/Header", "ids": "sequence<string>"}
    assert EngagementLevel.get_fields_and_field_types() == {
        "header": "std_msgs/Header", "level": "uint8"}
    assert (EngagementLevel.UNKNOWN, EngagementLevel.DISENGAGED, EngagementLevel.ENGAGING,
            EngagementLevel.ENGAGED, EngagementLevel.DISENGAGING) == (0, 1, 2, 3, 4)


PUBLISHER = textwrap.dedent(
    """
    import sys, time
    import rclpy
    from hri_msgs.msg import IdsList

    rclpy.init()
    node = rclpy.create_node("ids_roundtrip_publisher")
    pub = node.create_publisher(IdsList, sys.argv[1], 10)
    deadline = time.monotonic() + float(sys.argv[2])
    while time.monotonic() < deadline:
        pub.publish(IdsList(ids=["b1", "b2"]))
        time.sleep(0.05)
    """
)


@pytest.mark.ros
def test_idslist_crosses_processes_with_its_hash(monkeypatch: pytest.MonkeyPatch,
                                                  tmp_path: Path) -> None:
    import rclpy
    from hri_msgs.msg import IdsList
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    monkeypatch.setenv("ROS_DOMAIN_ID", str(random.randint(101, 200)))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    topic = f"/ids_roundtrip_{os.getpid()}"
    err = tmp_path / "publisher.stderr"
    with err.open("w") as fh:
        pub = subprocess.Popen([sys.executable, "-c", PUBLISHER, topic, "30"],
                               stdout=subprocess.DEVNULL, stderr=fh)
    context = Context()
    rclpy.init(context=context)
    try:
        node = rclpy.create_node("ids_roundtrip_subscriber", context=context)
        got: list[IdsList] = []
        node.create_subscription(IdsList, topic, got.append, 10)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        deadline = time.monotonic() + 20.0
        while not got and time.monotonic() < deadline and pub.poll() is None:
            executor.spin_once(timeout_sec=0.1)
        assert got, err.read_text()[-2000:]
        assert list(got[0].ids) == ["b1", "b2"]
        info = node.get_publishers_info_by_topic(topic)[0]
        assert info.topic_type == "hri_msgs/msg/IdsList"
        assert "RIHS01_" + bytes(info.topic_type_hash.value).hex() == _shipped_hash(
            "hri_msgs", "IdsList")
        executor.shutdown()
        node.destroy_node()
    finally:
        pub.kill()
        pub.wait(timeout=10)
        context.try_shutdown()

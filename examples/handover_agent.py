#!/usr/bin/env python3
"""An agent that drives the character through a hand-over between two people.

Two people walk up; the agent picks one; the character waves and hands over its object,
then turns to the other person and waves at them.

Run the simulation with the hand-over behaviour and two scripted people, then this script:

    motion-graph launch sim.launch.yaml behavior:=handover "people:=['1:left', '2:right']"
    python examples/handover_agent.py

It uses only what any ROS 2 agent has (rclpy and standard messages; docs/agents.md):

* ``/humans/bodies/tracked`` (``hri_msgs/IdsList``): who is there;
* the motion node's parameter ``chosen_person`` (``rcl_interfaces/srv/SetParameters``):
  whom the character attends to (the behaviour's person nodes follow ``chosen``);
* ``/motion_graph/state`` and ``/motion_graph/bindings`` (latched): what it does, whom it
  sees;
* ``/motion_graph/emitted``: ``released`` when the object left the hand;
* ``/motion_graph/event``: ``greet``, to wave again.

Exit code 0 when the whole scenario ran, 1 on a timeout (the reason is printed).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable
from typing import Any

import rclpy
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from std_msgs.msg import String

try:
    from hri_msgs.msg import IdsList as TrackedIds  # ROS4HRI, as a real tracker publishes
except ImportError:  # where hri_msgs is missing, person_sim sends the ids as "1,2"
    TrackedIds = String

LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)


class HandoverAgent(Node):
    """Watches the people and the character; tells the character whom to attend to."""

    def __init__(self) -> None:
        super().__init__("handover_agent")
        self.tracked: list[str] = []
        self.first_seen: dict[str, float] = {}
        self.state = ""
        self.bindings: dict[str, Any] = {}
        self.emitted: list[str] = []
        self.create_subscription(TrackedIds, "/humans/bodies/tracked", self.on_tracked, 10)
        self.create_subscription(String, "/motion_graph/state",
                                 lambda m: setattr(self, "state", m.data), LATCHED)
        self.create_subscription(String, "/motion_graph/bindings",
                                 lambda m: setattr(self, "bindings", json.loads(m.data)), LATCHED)
        self.create_subscription(String, "/motion_graph/emitted",
                                 lambda m: self.emitted.append(m.data), 10)
        self.events = self.create_publisher(String, "/motion_graph/event", 10)
        self.params = self.create_client(SetParameters, "/motion_graph/set_parameters")

    def on_tracked(self, msg: Any) -> None:
        """Who is tracked now (``hri_msgs/IdsList``, or person_sim's ``"1,2"`` String)."""
        ids = list(msg.ids) if hasattr(msg, "ids") else [i for i in msg.data.split(",") if i]
        now = time.monotonic()
        for i in ids:
            self.first_seen.setdefault(i, now)
        self.tracked = ids

    def choose(self, person: str) -> None:
        """Set the motion node's ``chosen_person``; raise with the node's reason if refused."""
        value = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=person)
        request = SetParameters.Request(parameters=[Parameter(name="chosen_person", value=value)])
        if not self.params.wait_for_service(timeout_sec=10.0):
            raise RuntimeError("no /motion_graph/set_parameters: is the motion node running?")
        future = self.params.call_async(request)
        rclpy.spin_until_future_complete(self, future, timeout_sec=5.0)
        result = future.result()
        if result is None or not result.results[0].successful:
            raise RuntimeError(f"chosen_person refused: {result and result.results[0].reason}")
        self.get_logger().info(f"chose person {person}")

    def wait(self, what: str, cond: Callable[[], bool], timeout_s: float) -> None:
        """Spin until ``cond()``; raise after ``timeout_s``."""
        end = time.monotonic() + timeout_s
        while not cond():
            if time.monotonic() > end:
                raise TimeoutError(f"waited {timeout_s:g} s for {what} (state {self.state!r})")
            rclpy.spin_once(self, timeout_sec=0.05)
        self.get_logger().info(f"{what} (state {self.state!r})")

    def sees(self, person: str) -> bool:
        """Whether the character's person nodes read ``person`` now."""
        b = self.bindings.get("bindings", {}).get("person_head", {})
        return b.get("current") == person and bool(b.get("valid"))


def main() -> int:
    """Play the scenario; 0 when it ran to the end."""
    parser = argparse.ArgumentParser(description=(__doc__ or "").split("\n\n")[0])
    parser.add_argument("--timeout", type=float, default=60.0, help="for each step [s]")
    args = parser.parse_args()
    rclpy.init()
    agent = HandoverAgent()
    try:
        agent.wait("two people tracked", lambda: len(agent.tracked) >= 2, args.timeout)
        # pick one: here the one who arrived last (an agent could ask who wants the cup)
        first, second = sorted(agent.tracked[:2], key=lambda i: agent.first_seen[i])
        agent.choose(second)
        agent.wait(f"waving at {second}", lambda: agent.state in ("wave_out", "wave_in"),
                   args.timeout)
        agent.wait("the object released", lambda: "released" in agent.emitted, args.timeout)
        agent.wait("the hand back", lambda: agent.state == "done", args.timeout)
        agent.choose(first)  # turn to the other person ...
        agent.wait(f"looking at {first}", lambda: agent.sees(first), args.timeout)
        agent.events.publish(String(data="greet"))  # ... and wave at them
        agent.wait(f"waving at {first}", lambda: agent.state in ("wave_out", "wave_in"),
                   args.timeout)
    except (TimeoutError, RuntimeError) as exc:
        print(f"handover_agent: {exc}", file=sys.stderr)
        return 1
    finally:
        agent.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())

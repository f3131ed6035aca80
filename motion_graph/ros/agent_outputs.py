"""What the motion node tells an agent: its bindings (``~/bindings``) and emitted events.

* ``~/bindings`` (``std_msgs/String``, latched): a JSON object, republished when it changes
  (checked every :data:`~motion_graph.ros.motion_params.BINDINGS_PERIOD_S`, and at once after
  a binding or the chosen person changed)::

      {"behavior": "handover",
       "bindings": {"person_head": {"node": "person_head", "type": "person",
                                    "source": "chosen", "default": "chosen",
                                    "current": "2", "valid": true}, ...},
       "chosen_person": "2",
       "people": ["1", "2"],
       "engagement": {"2": 3}}

  ``current`` is the person a person node reads now ("" when nobody), ``valid`` false while
  the node is lost; ``people`` the ids the graph sees (tracked and fresh enough).
* ``/motion_graph/emitted`` (``std_msgs/String``): one message per event a state sends out
  when a transition enters it (the state's ``emit:``), e.g. ``released`` for a gripper.
"""

from __future__ import annotations

import json

from rclpy.node import Node
from std_msgs.msg import String

from motion_graph.engine import MotionEngine
from motion_graph.ros import qos
from motion_graph.ros.motion_params import BINDINGS_TOPIC, EMITTED_TOPIC


def bindings_json(engine: MotionEngine) -> str:
    """The ``~/bindings`` text of ``engine`` (keys in a fixed order)."""
    inputs = engine.inputs
    return json.dumps({
        "behavior": engine.behavior.name,
        "bindings": {name: b.as_dict() for name, b in engine.graph.bindings().items()},
        "chosen_person": inputs.chosen_person,
        "people": sorted(inputs.people),
        "engagement": dict(sorted(inputs.engagement.items())),
    })


class AgentOutputs:
    """The ``~/bindings`` and ``/motion_graph/emitted`` publishers (see the module docstring).

    Args:
        node: The motion node (publishers created in its ``on_configure``).
    """

    def __init__(self, node: Node) -> None:
        self.node = node
        self.bindings = node.create_publisher(String, BINDINGS_TOPIC, qos.LATCHED)
        self.emitted = node.create_publisher(String, EMITTED_TOPIC, qos.EVENTS)
        self._published = ""

    def destroy(self) -> None:
        """Destroy the publishers."""
        self.node.destroy_publisher(self.bindings)
        self.node.destroy_publisher(self.emitted)

    def publish_bindings(self, engine: MotionEngine) -> None:
        """Publish ``~/bindings`` when it differs from what was published last."""
        text = bindings_json(engine)
        if text != self._published:
            self._published = text
            self.bindings.publish(String(data=text))

    def publish_emitted(self, engine: MotionEngine, state: str) -> None:
        """Send the events ``state`` emits (a transition has just entered it)."""
        for name in engine.behavior.machine.state(state).emit:
            self.emitted.publish(String(data=name))
            self.node.get_logger().info(f"emitted {name!r} (state {state})")

"""The motion node's name, topics, rates, parameter table and the settings read from it.

The node, its inputs, outputs and lifecycle are documented in
:mod:`motion_graph.ros.motion_node`; this module holds the constants it is built from, so
that other nodes (the behaviour editor) can use them without importing the node.
"""

from __future__ import annotations

from rclpy.node import Node

from motion_graph.control.controller import ControllerSettings
from motion_graph.control.frame_inputs import FrameInputs
from motion_graph.control.humans import TrackedHumans
from motion_graph.control.loop import LoopScheduling
from motion_graph.control.person_glitches import GlitchSettings
from motion_graph.graph.bindings import frame_name_problem, is_person_id
from motion_graph.resources import CHARACTERS, DEFAULT_CHARACTER
from motion_graph.ros.params import ParamSpec, get_bool, get_float, get_int, get_str
from motion_graph.tf import FrameBuffer

NODE_NAME = "motion_graph"
PARAM_PREFIX = "params."
"""Behaviour parameters are ROS parameters ``params.<name>``."""
BIND_PREFIX = "bind."
"""Bindings of the behaviour's input nodes are ROS parameters ``bind.<node>``."""
BINDINGS_TOPIC = "~/bindings"
"""Latched JSON: what each input node is bound to, the chosen person, the people seen."""
EMITTED_TOPIC = "/motion_graph/emitted"
"""The events states send out (``emit:``), one name per message."""
BINDINGS_PERIOD_S = 0.2
"""How often ``~/bindings`` is rebuilt to see whether it changed [s]."""
COMMAND_FORMATS = ("joint_state", "forward_position", "joint_trajectory")
COMMAND_TOPICS = {
    "joint_state": "joint_commands",
    "forward_position": "forward_position_controller/commands",
    "joint_trajectory": "joint_trajectory_controller/joint_trajectory",
}
"""Topic of each ``command_topic_format``. The node's topics are relative names: in the root
namespace ``/joint_commands`` and so on, under ``__ns:=/c1`` ``/c1/joint_commands``, so
characters in namespaces of their own do not mix (``/tf``, ``/tf_static`` and
``/diagnostics`` stay global: people are in one world, diagnostics go to one aggregator)."""
TARGET_TF_RATE_HZ = 50.0
"""Most ``target/<name>`` TF messages per second."""
MARKER_RATE_HZ = 10.0
DIAGNOSTICS_PERIOD_S = 1.0
JOINT_STATES_TOPIC = "joint_states"
EVENT_TOPIC = "motion_graph/event"
STATE_TOPIC = "motion_graph/state"
MARKERS_TOPIC = "motion_graph/markers"
DESCRIPTION_TOPIC = "robot_description"
AUX_MAX_DELAY_S = 0.05
"""Longest wait of a stage of the optional outputs (markers, target frames, diagnostics) for a
tick with time to spare; then it runs anyway [s]."""
MIDDLEWARE_THREAD_PREFIX = "dds."
"""Name prefix of Fast DDS's threads (receive, events, discovery)."""
PATH_SAMPLES = 12
"""Points of a planned path in the markers."""
TARGET_FRAME_PREFIX = "target/"
"""Target frames are ``target/<output>`` (``<namespace>/target/<output>`` in a namespace)."""

def _person_or_empty(value: object) -> str | None:
    v = str(value)
    if v == "" or is_person_id(v):
        return None
    return f"chosen_person must be empty or letters, digits and _, got {value!r}"


PARAMETERS = (
    ParamSpec("behavior", "wave", "behaviour file (.yaml), or the name of a shipped one "
              "(config/behaviors/<name>.yaml); read at configure; a change while configured "
              "loads the new file (refused with the reason when it is invalid)", "string"),
    ParamSpec("character", DEFAULT_CHARACTER, "which of the package's characters the empty "
              "urdf and part_map mean: hinge or ball (ball-jointed); read at configure",
              "string", choices=CHARACTERS),
    ParamSpec("urdf", "", "robot URDF file; empty: the character's; read at configure",
              "string"),
    ParamSpec("part_map", "", "part map binding body parts to robot frames; empty: the "
              "character's; read at configure", "string"),
    ParamSpec("control_rate", 200.0, "engine ticks per second [Hz]; read at activate",
              min=1.0, max=1000.0),
    ParamSpec("world_frame", "world", "fixed frame people, frames and targets are expressed "
              "in", "string", check=frame_name_problem),
    ParamSpec("person_timeout_s", 2.0, "a person frame whose newest transform is older than "
              "this is dropped from the inputs [s] (nodes' own timeout_s apply first)",
              min=0.01, max=3600.0),
    ParamSpec("chosen_person", "", "the person an agent chose: person nodes bound to "
              "'chosen' follow this id (a REP-155 body id, or a person id when a person manager "
              "runs); empty: nobody", "string", check=_person_or_empty, any_scalar=True),
    ParamSpec("person_max_speed_mps", 5.0, "a person frame that moves faster than this is a "
              "glitch: rejected (its last good pose is used) and counted on /diagnostics; 0: "
              "accept everything [m/s]", min=0.0, max=1000.0),
    ParamSpec("person_glitch_reset_s", 1.0, "a person frame whose last good pose is older than "
              "this is taken anew, wherever it is (a track that really moved) [s]",
              min=0.0, max=3600.0),
    ParamSpec("publish_tf_targets", True, "publish every valid graph output as TF frame "
              "target/<name> in world_frame", "bool"),
    ParamSpec("command_topic_format", "joint_state", "joint_state: sensor_msgs/JointState on "
              "/joint_commands; forward_position: std_msgs/Float64MultiArray on "
              "/forward_position_controller/commands; joint_trajectory: "
              "trajectory_msgs/JointTrajectory on /joint_trajectory_controller/joint_trajectory"
              "; read at configure", "string", choices=COMMAND_FORMATS),
    ParamSpec("require_measured_posture", True, "activate only from a measured posture: "
              "activate fails (with the reason logged) when no /joint_states came within "
              "measured_posture_timeout_s, so a real body is never commanded to jump from the "
              "rest posture; false: start from the last command or the rest posture then "
              "(bodies without /joint_states only)", "bool"),
    ParamSpec("measured_posture_timeout_s", 2.0, "how long activate waits for /joint_states; "
              "a posture measured up to this long before activate is used as it is [s]",
              min=0.0, max=60.0),
    ParamSpec("joint_states_timeout_s", 1.0, "with require_measured_posture: while active, "
              "when /joint_states stop for this long (the driver died) the node holds (sends "
              "no commands) and, when they come back, restarts the behaviour from the newly "
              "measured posture; 0: never [s]", min=0.0, max=3600.0),
    ParamSpec("autostart", False, "configure and activate at start-up without a lifecycle "
              "manager (activation is retried every second while no posture was measured)",
              "bool"),
    ParamSpec("publish_robot_description", False, "also publish the URDF it loaded on "
              "robot_description (latched); off by default: the robot's driver or "
              "robot_state_publisher (sim_node in the simulation) publishes it, and two "
              "publishers of different URDFs would conflict; read at configure", "bool"),
    ParamSpec("realtime_priority", 50, "SCHED_FIFO priority of the control thread, as "
              "ros2_control's controller_manager uses (50, its default); refused without "
              "CAP_SYS_NICE or an rtprio limit: a warning, and normal scheduling; 0: normal "
              "scheduling; read at activate", "int", min=0, max=99),
    ParamSpec("other_threads_nice", -10, "nice value given at activate to the process's "
              "other threads (the executor and the middleware's receive threads, which "
              "deliver /tf and /joint_states): about 9 times the CPU share of a normal "
              "process, so a busy machine does not hold the inputs back, yet no real-time "
              "thread that a message flood could keep busy; refused: a warning; 0: leave",
              "int", min=-20, max=19),
    ParamSpec("middleware_priority", 40, "SCHED_FIFO priority given at activate to the "
              "middleware's threads (Fast DDS names them dds.*; they receive /tf and "
              "/joint_states): below the control thread, so they never delay a tick, above "
              "normal processes, so the inputs are not held back on a busy machine; their load "
              "grows with the message rate; refused: a warning; 0: leave them to "
              "other_threads_nice; read at activate", "int", min=0, max=99),
    ParamSpec("python_switch_interval_s", 0.0005, "sys.setswitchinterval for the process: "
              "how long another Python thread may keep the GIL while the woken control "
              "thread waits (Python's default 0.005 is a whole period at 200 Hz); 0: leave "
              "Python's; read at activate [s]", min=0.0, max=0.1),
)
"""The node's own parameters (the behaviour's are declared at configure)."""


def glitch_settings(node: Node) -> GlitchSettings:
    """What counts as a person-frame glitch, from the node's parameters."""
    return GlitchSettings(max_speed_mps=get_float(node, "person_max_speed_mps"),
                          reset_after_s=get_float(node, "person_glitch_reset_s"))


def controller_settings(node: Node) -> ControllerSettings:
    """The controller's settings from the node's parameters."""
    require = get_bool(node, "require_measured_posture")
    return ControllerSettings(
        period_s=1.0 / get_float(node, "control_rate"),
        fresh_s=get_float(node, "measured_posture_timeout_s"),
        require_measured=require,
        # without require_measured_posture a body may have no /joint_states: never hold
        hold_after_s=get_float(node, "joint_states_timeout_s") if require else 0.0,
        measurement=node.resolve_topic_name(JOINT_STATES_TOPIC))


def loop_scheduling(node: Node) -> LoopScheduling:
    """How the control thread and the middleware's threads run, from the node's parameters."""
    return LoopScheduling(
        priority=get_int(node, "realtime_priority"),
        other_threads_nice=get_int(node, "other_threads_nice"),
        middleware_priority=get_int(node, "middleware_priority"),
        middleware_prefix=MIDDLEWARE_THREAD_PREFIX,
        switch_interval_s=get_float(node, "python_switch_interval_s"))


def frame_inputs(node: Node) -> FrameInputs:
    """The graph inputs a configure builds: a 10 s TF buffer, ROS4HRI people, glitch filter."""
    inputs = FrameInputs(FrameBuffer(cache_time_s=10.0), get_str(node, "world_frame"),
                         get_float(node, "person_timeout_s"))
    inputs.humans = TrackedHumans()
    if inputs.glitches is not None:
        inputs.glitches.settings = glitch_settings(node)
    return inputs


def no_posture_text(fresh_s: float) -> str:
    """Why an activate failed for want of ``/joint_states``, and what to do."""
    return ("activate failed: no /joint_states with this robot's joints within "
            f"measured_posture_timeout_s = {fresh_s:g} s, and require_measured_posture is true "
            "(starting from a guessed posture could make the body jump); start the driver "
            "first, or set require_measured_posture false for a body without /joint_states")

# The motion node alone: runs a behaviour on a robot, reading people from TF and the robot's
# joint states, commanding its joints. Use it with a real robot (or with sim.launch.yaml).
#
#   motion-graph launch motion.launch.yaml behavior:=hand_match
#   ros2 launch motion_graph motion.launch.yaml behavior:=hand_match
#
# The node is a lifecycle node; `autostart: true` makes it configure and activate itself
# (ros2 launch), or lets `motion-graph launch` drive its lifecycle services.
launch:
- arg:
    name: behavior
    default: wave
    description: "behaviour file, or the name of a shipped one (config/behaviors/<name>.yaml)"
- arg:
    name: character
    default: hinge
    description: "the package's character an empty urdf and part_map mean: hinge or ball"
- arg:
    name: urdf
    default: ""
    description: "robot description (URDF file); empty: the character's"
- arg:
    name: part_map
    default: ""
    description: "part map binding the behaviour's body parts to the robot's frames; empty: the character's"
- arg:
    name: world_frame
    default: world
    description: "fixed frame people and targets are expressed in"
- arg:
    name: rate
    default: "100.0"
    description: "control rate [Hz]"
- arg:
    name: require_measured_posture
    default: "true"
    description: "activate only once /joint_states gave the measured posture (false: for a body without /joint_states)"
- arg:
    name: publish_robot_description
    default: "false"
    description: "also publish the URDF on /robot_description (true: for a robot whose driver does not, as dynamixel_node does not; false: sim_node or robot_state_publisher does)"
- node:
    pkg: motion_graph
    exec: motion_node
    name: motion_graph
    output: screen
    param:
    - {name: behavior, value: $(var behavior)}
    - {name: character, value: $(var character)}
    - {name: urdf, value: $(var urdf)}
    - {name: part_map, value: $(var part_map)}
    - {name: world_frame, value: $(var world_frame)}
    - {name: control_rate, value: $(var rate)}
    - {name: require_measured_posture, value: $(var require_measured_posture)}
    - {name: publish_robot_description, value: $(var publish_robot_description)}
    - {name: autostart, value: true}

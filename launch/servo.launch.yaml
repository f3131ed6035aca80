# The servo humanoid (urdf/servo_humanoid.urdf) on its DYNAMIXEL bus: the servo driver
# (dynamixel_node), a scripted person (person_sim) and the motion node running a behaviour
# on the robot (motion.launch.yaml).
#
#   motion-graph launch servo.launch.yaml port:=/dev/ttyUSB0
#   ros2 launch motion_graph servo.launch.yaml port:=/dev/serial/by-id/usb-FTDI_...
#
# Without servos, run the bus emulator first and give its port:
#   python -m motion_graph.testing.dxl_emulator --config config/servos/servo_humanoid.yaml \
#       --link /tmp/ttyDXL
#   motion-graph launch servo.launch.yaml port:=/tmp/ttyDXL
#
# The driver comes first: it is active (torque on, holding the measured posture, publishing
# /joint_states) before the motion node starts from that posture. Lifecycle nodes carry
# `autostart: true` (see sim.launch.yaml). Set the USB adapter's latency timer to 1 ms
# (docs/dynamixel.md) or the 100 Hz cycle cannot keep up.
launch:
- arg:
    name: port
    default: /dev/ttyUSB0
    description: "serial port of the servo bus (overrides the servo config's bus.port)"
- arg:
    name: behavior
    default: wave
    description: "behaviour file, or the name of a shipped one (config/behaviors/<name>.yaml)"
- arg:
    name: servo_config
    default: $(find-pkg-share motion_graph)/config/servos/servo_humanoid.yaml
    description: "servo config: IDs, models, calibration, limits, safety"
- arg:
    name: rate
    default: "100.0"
    description: "control rate of the motion node and bus cycle rate of the driver [Hz]"
- arg:
    name: person
    default: demo
    description: "scripted person: demo (walks up, offers a hand) or sweep (hand sweeping)"
- arg:
    name: people
    default: "['1:$(var person)']"
    description: "scripted people: a list of '<id>:<script>', e.g. \"['1:left', '2:right']\" (the two-person scenario); default: person 1 playing the person arg"
- arg:
    name: world_frame
    default: world
    description: "fixed frame of the robot, the person and the targets"
- node:
    pkg: motion_graph
    exec: dynamixel_node
    name: dynamixel
    output: screen
    param:
    - {name: config, value: $(var servo_config)}
    - {name: port, value: $(var port)}
    - {name: rate, value: $(var rate)}
    - {name: autostart, value: true}
- node:
    pkg: motion_graph
    exec: person_sim
    name: person_sim
    output: screen
    param:
    - {name: script, value: $(var person)}
    - {name: people, value: $(var people)}
    - {name: world_frame, value: $(var world_frame)}
- include:
    file: $(find-pkg-share motion_graph)/launch/motion.launch.yaml
    arg:
    - {name: behavior, value: $(var behavior)}
    - {name: urdf, value: $(find-pkg-share motion_graph)/urdf/servo_humanoid.urdf}
    - {name: part_map, value: $(find-pkg-share motion_graph)/config/part_maps/servo_humanoid.yaml}
    - {name: rate, value: $(var rate)}
    - {name: world_frame, value: $(var world_frame)}

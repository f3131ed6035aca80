# The whole simulation: the simulated character (sim_node), a scripted person (person_sim)
# and the motion node driving the character (motion.launch.yaml), optionally recorded.
#
#   motion-graph launch sim.launch.yaml behavior:=hand_match record:=out/run.mcap
#   ros2 launch motion_graph sim.launch.yaml behavior:=hand_match
#
# More characters, each in a namespace of its own (its topics /c2/joint_commands, ...; its
# links on TF as c2/base_link, ...), sharing the first one's person (docs/nodes.md):
#
#   motion-graph launch sim.launch.yaml namespace:=c2 person:=none
#
# Lifecycle nodes carry `autostart: true`: with ros2 launch they configure and activate
# themselves; `motion-graph launch` drives their lifecycle services instead, in this order.
launch:
- arg:
    name: behavior
    default: wave
    description: "behaviour file, or the name of a shipped one (config/behaviors/<name>.yaml)"
- arg:
    name: rate
    default: "100.0"
    description: "control rate of the motion node [Hz]"
- arg:
    name: body
    default: mujoco
    description: "simulated body: mujoco (physics) or kinematic (ideal joints)"
- arg:
    name: person
    default: demo
    description: "scripted person: demo (walks up, offers a hand), sweep (hand sweeping) or none (no scripted person: a real tracker's, or another launch's)"
- arg:
    name: namespace
    default: ""
    description: "namespace of this character's sim_node and motion node (no slashes, e.g. c2): one more character beside others; empty: the root namespace"
- arg:
    name: person_start_s
    default: "0.0"
    description: "script time the person starts at [s] (past the script's end with person_loop false: absent until restarted)"
- arg:
    name: person_loop
    default: "true"
    description: "restart the person's script after its end"
- arg:
    name: people
    default: "['1:$(var person)']"
    description: "scripted people: a list of '<id>:<script>', e.g. \"['1:left', '2:right']\" (the two-person scenario); default: person 1 playing the person arg"
- arg:
    name: world_frame
    default: world
    description: "fixed frame of the robot, the person and the targets"
- arg:
    name: record
    default: ""
    description: "MCAP file to record the run into; empty: no recording"
- arg:
    name: editor
    default: "false"
    description: "also start the behaviour editor (executable 'editor')"
- arg:
    name: behaviors_dir
    default: ""
    description: "folder of behaviour files the editor edits; empty: the package's config/behaviors"
- group:
    scoped: true
    children:
    - push-ros-namespace:
        namespace: $(var namespace)
    - node:
        pkg: motion_graph
        exec: sim_node
        name: sim_node
        output: screen
        param:
        - {name: body, value: $(var body)}
        - {name: world_frame, value: $(var world_frame)}
        # The character's pelvis above the floor: the mount of config/part_maps/character.yaml,
        # where the motion node places the robot, so the TF links match its targets.
        - {name: base_position, value: [0.0, 0.0, 0.95]}
        - {name: autostart, value: true}
- node:
    if: "$(eval \"'$(var person)' != 'none'\")"
    pkg: motion_graph
    exec: person_sim
    name: person_sim
    output: screen
    param:
    - {name: script, value: $(var person)}
    - {name: people, value: $(var people)}
    - {name: start_s, value: $(var person_start_s)}
    - {name: loop, value: $(var person_loop)}
    - {name: world_frame, value: $(var world_frame)}
- group:
    scoped: true
    children:
    - push-ros-namespace:
        namespace: $(var namespace)
    - include:
        file: $(find-pkg-share motion_graph)/launch/motion.launch.yaml
        arg:
        - {name: behavior, value: $(var behavior)}
        - {name: rate, value: $(var rate)}
        - {name: world_frame, value: $(var world_frame)}
- node:
    if: "$(eval \"'$(var record)' != ''\")"
    pkg: motion_graph
    exec: recorder
    name: recorder
    output: screen
    param:
    - {name: path, value: $(var record)}
- node:
    if: $(var editor)
    pkg: motion_graph
    exec: editor
    name: editor
    output: screen
    args: "--behaviors-dir '$(var behaviors_dir)'"

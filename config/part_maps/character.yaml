# Part map of the demo character (urdf/character.urdf): binds abstract body parts to frames.
#
#   version: 1                      format version (must be 1)
#   robot: <name>                   must equal the URDF's <robot name=...>
#   mount: {position: [x, y, z], rpy: [r, p, y]}   optional: the root link's pose in the world
#                                   (T_world_from_base) [m, rad]; default: at the world origin
#   parts:                          body part -> {frame: <frame>, task: <kind>[, axis: [x, y, z]]
#                                   [, priority: <int>]}
#     task kinds: position  the frame origin follows a target point (3D)
#                 pose      position + orientation (6D; orientation when the motion asks)
#                 aim       the frame's unit `axis` (frame coordinates) points at the target (2D)
#                 none      not an IK task; the frame is only read (e.g. a graph input)
#     priority: larger = more important (default 0); a task is solved in the null space of
#               every higher one, equal ones blend by the joint weights; the rest pull is last
#   rest_posture: {joint: rad}      null-space attractor; unlisted joints 0; inside the limits
#   joint_weights: {joint: w}       IK cost per joint (> 0, higher = moves less); default 1
version: 1
robot: character
mount: {position: [0.0, 0.0, 0.95], rpy: [0.0, 0.0, 0.0]}   # pelvis 0.95 m above the floor
parts:
  right_hand: {frame: r_hand, task: position, priority: 2}
  left_hand: {frame: l_hand, task: position, priority: 2}
  head: {frame: head, task: position, priority: 1}
  gaze: {frame: gaze, task: aim, axis: [1, 0, 0], priority: 1}
  torso: {frame: torso, task: none}
rest_posture:
  r_shoulder_pitch: -0.2
  l_shoulder_pitch: -0.2
  r_shoulder_roll: -0.15
  l_shoulder_roll: 0.15
  r_elbow: 0.4
  l_elbow: 0.4
joint_weights:
  waist_yaw: 4.0
  waist_pitch: 6.0
  neck_yaw: 1.5
  neck_pitch: 1.5
  r_wrist_yaw: 2.0
  l_wrist_yaw: 2.0
  r_wrist_pitch: 2.0
  l_wrist_pitch: 2.0
  r_wrist_roll: 2.0
  l_wrist_roll: 2.0

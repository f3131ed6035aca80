# Part map of the servo humanoid (urdf/servo_humanoid.urdf, servos in
# config/servos/servo_humanoid.yaml): binds abstract body parts to frames.
#
#   version: 1                      format version (must be 1)
#   robot: <name>                   must equal the URDF's <robot name=...>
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
#
# Three joints per arm only reach positions (no hand orientation), hence task: position.
version: 1
robot: servo_humanoid
parts:
  right_hand: {frame: r_hand, task: position, priority: 2}
  left_hand: {frame: l_hand, task: position, priority: 2}
  head: {frame: head, task: none}
  gaze: {frame: gaze, task: aim, axis: [1, 0, 0], priority: 1}
  torso: {frame: torso, task: none}
rest_posture:
  r_sho_pitch: -0.2
  l_sho_pitch: -0.2
  r_sho_roll: -0.15
  l_sho_roll: 0.15
  r_el: 0.4
  l_el: 0.4
joint_weights:
  head_pan: 1.0
  head_tilt: 1.0
  r_sho_pitch: 1.0
  l_sho_pitch: 1.0
  r_sho_roll: 1.5
  l_sho_roll: 1.5

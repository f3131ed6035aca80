# Part map of the ball-jointed character (urdf/ball_character.urdf): the same body parts as
# the hinge character's (config/part_maps/character.yaml), so every behaviour runs on both.
#
#   rest_posture: {joint: rad}      null-space attractor; a ball joint takes its URDF twin's
#                                   three angles [a, b, c] [rad] in the twin's hinge order
#                                   (shoulders and wrists: pitch, roll, yaw; waist and neck:
#                                   roll, pitch, yaw); unlisted joints at zero; inside the
#                                   limits (ball joints: their swing-twist limits)
#   joint_weights: {joint: w}       IK cost per joint (> 0, higher = moves less); one weight
#                                   per ball joint; default 1
version: 1
robot: ball_character
mount: {position: [0.0, 0.0, 0.95], rpy: [0.0, 0.0, 0.0]}   # pelvis 0.95 m above the floor
parts:
  right_hand: {frame: r_hand, task: position}
  left_hand: {frame: l_hand, task: position}
  head: {frame: head, task: position}
  gaze: {frame: gaze, task: aim, axis: [1, 0, 0]}
  torso: {frame: torso, task: none}
rest_posture:
  r_shoulder: [-0.2, -0.15, 0.0]
  l_shoulder: [-0.2, 0.15, 0.0]
  r_elbow: 0.4
  l_elbow: 0.4
joint_weights:
  waist: 5.0          # the hinge character's waist_yaw 4, waist_pitch 6
  neck: 1.5
  r_wrist: 2.0
  l_wrist: 2.0

# Hand matching (paper, section 5.2): the character's right hand follows the person's
# right hand. The person's wrist is sampled and held every `update_interval` seconds
# (`sample_hold`), and the hand re-plans toward each new sample in that time: a longer
# interval makes the character "notice late" and follow with a larger delay.
# Frames: world (x forward from the character, z up), metres, radians.
version: 1
name: hand_match
description: Bring the right hand to the person's hand and keep following it; rest when it goes away.
parameters:
  update_interval:
    default: 0.3
    min: 0.05
    max: 3.0
    unit: s
    description: "Time between samples of the person's hand: the reaction delay"
graph:
  nodes:
    - {name: person_wrist, type: person, part: r_wrist, person: nearest, timeout_s: 0.5}
    - {name: torso, type: body_part, part: torso}
    # Approximate right shoulder, the centre of the reachable workspace.
    - {name: shoulder, type: offset, inputs: {frame: torso}, position: [0.0, -0.2, 0.38]}
    # The paper's delayed following: sample the wrist every update_interval.
    - name: held_wrist
      type: sample_hold
      inputs: {source: person_wrist}
      interval_s: {param: update_interval}
    - name: reachable
      type: clamp_workspace
      inputs: {target: held_wrist, center: shoulder}
      min_radius_m: 0.15
      max_radius_m: 0.54
    - {name: rest_point, type: offset, inputs: {frame: torso}, position: [0.08, -0.26, -0.15]}
    - {name: ahead_point, type: offset, inputs: {frame: torso}, position: [1.0, 0.0, 0.55]}
    - {name: hand_goal, type: output, inputs: {target: reachable}}
    - {name: look_at_hand, type: output, inputs: {target: person_wrist}}
    - {name: hand_rest, type: output, inputs: {target: rest_point}}
    - {name: look_ahead, type: output, inputs: {target: ahead_point}}
machine:
  initial: idle
  states:
    - name: idle
      description: Hand at rest, looking ahead, until a hand is offered within reach.
      motions:
        - {part: right_hand, target: hand_rest, duration_s: 1.2}
        - {part: gaze, target: look_ahead, duration_s: 0.8}
      transitions:
        - to: match
          when:
            all:
              - {seen: person_wrist}
              - {distance: [person_wrist, torso], below_m: 0.75}
    - name: match
      description: Reach the offered hand, then follow it, re-planning at every new sample.
      motions:
        - part: right_hand
          target: hand_goal
          duration_s: 0.8
          follow_s: {param: update_interval}
        - {part: gaze, target: look_at_hand, duration_s: 0.5}
      transitions:
        - {to: release, when: {lost: person_wrist}}
        - {to: release, when: {distance: [person_wrist, torso], above_m: 0.8}}
    - name: release
      description: The hand went away; return to rest.
      motions:
        - {part: right_hand, target: hand_rest, duration_s: 1.0}
        - {part: gaze, target: look_ahead, duration_s: 0.8}
      transitions:
        - to: match
          when:
            all:
              - {seen: person_wrist}
              - {distance: [person_wrist, torso], below_m: 0.75}
        - {to: idle, on: motion_done}

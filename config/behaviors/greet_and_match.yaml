# Greet, then match hands (the main demo): wave at the person while they come up (paper,
# section 5.1), and when they offer a hand within reach, bring the right hand to it and
# follow it (section 5.2). The offer preempts the wave: every waiting or waving state checks
# it first. When the hand goes away the character rests its hand, keeps looking at the
# person and waves again after a while; when the person leaves it lowers its hand.
# Frames: world (x forward from the character, z up), metres, radians.
version: 1
name: greet_and_match
description: Wave at the person as they approach; match hands when they offer one.
parameters:
  mood:
    default: 0.6
    min: 0.0
    max: 1.0
    description: "0 = a low, reserved wave at chest height; 1 = a high, cheerful wave"
  update_interval:
    default: 0.3
    min: 0.05
    max: 3.0
    unit: s
    description: "Time between samples of the person's hand while matching: the reaction delay"
graph:
  nodes:
    # timeout_s 1 s (wave.yaml: 0.5 s): the person counts as lost only after 1 s without
    # news, so a motion node that reads TF late on a busy machine does not drop them.
    - {name: person_head, type: person, part: head, person: nearest, timeout_s: 1.0}
    - {name: person_wrist, type: person, part: r_wrist, person: nearest, timeout_s: 1.0}
    - {name: torso, type: body_part, part: torso}
    - {name: mood, type: parameter, parameter: mood}
    # Waving (as in wave.yaml): targets in a torso frame facing the person.
    - {name: facing, type: aim, inputs: {origin: torso, target: person_head}, horizontal: true}
    - {name: wave_low, type: offset, inputs: {frame: facing}, position: [0.28, -0.30, 0.28]}
    - {name: wave_high, type: offset, inputs: {frame: facing}, position: [0.16, -0.32, 0.72]}
    - {name: wave_center, type: lerp, inputs: {a: wave_low, b: wave_high, t: mood}}
    - {name: swing_out, type: offset, inputs: {frame: wave_center}, position: [0.0, -0.11, 0.02]}
    - {name: swing_in, type: offset, inputs: {frame: wave_center}, position: [0.0, 0.07, 0.0]}
    # Hand matching (as in hand_match.yaml): the sampled wrist, clamped into reach.
    - {name: shoulder, type: offset, inputs: {frame: torso}, position: [0.0, -0.2, 0.38]}
    - name: held_wrist
      type: sample_hold
      inputs: {source: person_wrist}
      interval_s: {param: update_interval}
    - name: reachable
      type: clamp_workspace
      inputs: {target: held_wrist, center: shoulder}
      min_radius_m: 0.15
      max_radius_m: 0.54
    # Rest and idle gaze, relative to the torso.
    - {name: rest_point, type: offset, inputs: {frame: torso}, position: [0.08, -0.26, -0.15]}
    - {name: ahead_point, type: offset, inputs: {frame: torso}, position: [1.0, 0.0, 0.55]}
    # Outputs: the targets states refer to.
    - {name: hand_raise, type: output, inputs: {target: wave_center}}
    - {name: hand_wave_out, type: output, inputs: {target: swing_out}}
    - {name: hand_wave_in, type: output, inputs: {target: swing_in}}
    - {name: hand_goal, type: output, inputs: {target: reachable}}
    - {name: hand_rest, type: output, inputs: {target: rest_point}}
    - {name: look_at_person, type: output, inputs: {target: person_head}}
    - {name: look_at_hand, type: output, inputs: {target: person_wrist}}
    - {name: look_ahead, type: output, inputs: {target: ahead_point}}
machine:
  initial: idle
  states:
    - name: idle
      description: Nobody there; hand at rest, looking ahead.
      motions:
        - {part: right_hand, target: hand_rest, duration_s: 1.2}
        - {part: gaze, target: look_ahead, duration_s: 0.8}
      transitions:
        - &offered
          to: match
          when:
            all:
              - {seen: person_wrist}
              - {distance: [person_wrist, torso], below_m: 0.75}
        - {to: greet, when: {seen: person_head}}
    - name: greet
      description: Look at the person and raise the hand to the wave's centre.
      motions:
        - {part: gaze, target: look_at_person, duration_s: 0.5}
        - {part: right_hand, target: hand_raise, duration_s: 0.9}
      transitions:
        - *offered
        - {to: lower, when: {lost: person_head}}
        - {to: wave_out, on: motion_done}
    - name: wave_out
      motions:
        - {part: right_hand, target: hand_wave_out, duration_s: 0.35}
      transitions:
        - *offered
        - {to: lower, when: {lost: person_head}}
        - {to: wave_in, on: motion_done}
    - name: wave_in
      description: The loop wave_out <-> wave_in runs until the hand has swung in 4 times.
      motions:
        - {part: right_hand, target: hand_wave_in, duration_s: 0.35}
      transitions:
        - *offered
        - {to: lower, when: {lost: person_head}}
        - {to: wait, on: motion_done, guard: {visits: wave_in, at_least: 4, since: greet}}
        - {to: wave_out, on: motion_done}
    - name: wait
      description: Hand down, keep looking at the person; wave again after a while.
      motions:
        - {part: right_hand, target: hand_rest, duration_s: 1.0}
        - {part: gaze, target: look_at_person, duration_s: 0.5}
      transitions:
        - *offered
        - {to: lower, when: {lost: person_head}}
        - {to: greet, after_s: 5.0}
        - {to: greet, event: wave}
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
      description: The hand went away; rest the hand and look at the person again.
      motions:
        - {part: right_hand, target: hand_rest, duration_s: 1.0}
        - {part: gaze, target: look_at_person, duration_s: 0.5}
      transitions:
        - *offered
        - {to: wait, on: motion_done, guard: {seen: person_head}}
        - {to: lower, on: motion_done}
    - name: lower
      description: The person left; lower the hand and look ahead.
      motions:
        - {part: right_hand, target: hand_rest, duration_s: 1.0}
        - {part: gaze, target: look_ahead, duration_s: 0.8}
      transitions:
        - *offered
        - {to: greet, when: {seen: person_head}}
        - {to: idle, on: motion_done}

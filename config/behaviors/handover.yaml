# Hand-over: the character holds an object in its right hand and gives it to the person an
# agent chose. It greets them with a left-hand wave, waits until they offer a hand within
# reach, brings the object to that hand, waits until the hand is at the object, lets go
# (emits `released`, for the agent or a gripper) and returns its hand. The agent picks the
# person with the motion node's `chosen_person` (every person node here follows `chosen`),
# or re-binds a node (`bind.person_head: "2"`, `bind.person_wrist: nearest`); see
# docs/agents.md. After the hand-over the character keeps looking at the chosen person, so
# choosing someone else turns it to them; the event `greet` waves again (without offering:
# the hand is empty), `new_object` starts over with a new object in the hand.
# Frames: world (x forward from the character, z up), metres, radians.
version: 1
name: handover
description: Give the held object to the chosen person's offered hand; emit `released`, return.
parameters:
  mood:
    default: 0.4
    min: 0.0
    max: 1.0
    description: "0 = a low, reserved wave at chest height; 1 = a high, cheerful wave"
graph:
  nodes:
    # The person the agent chose (all three follow the same choice).
    - {name: person_head, type: person, part: head, person: chosen, timeout_s: 1.0}
    - {name: person_wrist, type: person, part: r_wrist, person: chosen, timeout_s: 1.0}
    - {name: torso, type: body_part, part: torso}
    - {name: mood, type: parameter, parameter: mood}
    # The object, held in the right hand (its centre 4 cm in front of the palm).
    - name: cup
      type: object
      frame: cup
      size: [0.07, 0.07, 0.10]
      held_by: right_hand
      grasp: [0.04, 0.0, 0.0]
    # Greeting: a left-hand wave in a torso frame that faces the person.
    - {name: facing, type: aim, inputs: {origin: torso, target: person_head}, horizontal: true}
    - {name: wave_low, type: offset, inputs: {frame: facing}, position: [0.28, 0.30, 0.28]}
    - {name: wave_high, type: offset, inputs: {frame: facing}, position: [0.16, 0.32, 0.72]}
    - {name: wave_center, type: lerp, inputs: {a: wave_low, b: wave_high, t: mood}}
    - {name: swing_out, type: offset, inputs: {frame: wave_center}, position: [0.0, 0.11, 0.02]}
    - {name: swing_in, type: offset, inputs: {frame: wave_center}, position: [0.0, -0.07, 0.0]}
    # The offer: the hand goes 5 cm short of the person's wrist (as seen from the torso),
    # clamped into the right arm's reach around the shoulder.
    - {name: shoulder, type: offset, inputs: {frame: torso}, position: [0.0, -0.2, 0.38]}
    - name: before_hand
      type: in_front_of
      inputs: {object: person_wrist, viewer: torso}
      distance_m: 0.05
      horizontal: true
    - name: reachable
      type: clamp_workspace
      inputs: {target: before_hand, center: shoulder}
      min_radius_m: 0.15
      max_radius_m: 0.54
    # Rest and idle gaze, relative to the torso.
    - {name: rest_right, type: offset, inputs: {frame: torso}, position: [0.18, -0.20, -0.05]}
    - {name: rest_left, type: offset, inputs: {frame: torso}, position: [0.08, 0.22, -0.15]}
    - {name: ahead_point, type: offset, inputs: {frame: torso}, position: [1.0, 0.0, 0.55]}
    # Outputs: the targets states refer to.
    - {name: hand_offer, type: output, inputs: {target: reachable}}
    - {name: hand_hold, type: output, inputs: {target: rest_right}}
    - {name: left_raise, type: output, inputs: {target: wave_center}}
    - {name: left_wave_out, type: output, inputs: {target: swing_out}}
    - {name: left_wave_in, type: output, inputs: {target: swing_in}}
    - {name: left_rest, type: output, inputs: {target: rest_left}}
    - {name: held_object, type: output, inputs: {target: cup}}
    - {name: look_at_person, type: output, inputs: {target: person_head}}
    - {name: look_at_hand, type: output, inputs: {target: person_wrist}}
    - {name: look_ahead, type: output, inputs: {target: ahead_point}}
machine:
  initial: idle
  states:
    - name: idle
      description: Nobody chosen (or not seen); object held in front, looking ahead.
      motions:
        - {part: right_hand, target: hand_hold, duration_s: 1.2}
        - {part: left_hand, target: left_rest, duration_s: 1.2}
        - {part: gaze, target: look_ahead, duration_s: 0.8}
      transitions:
        - {to: greet, when: {seen: person_head}}
    - name: greet
      description: Look at the chosen person and raise the left hand to the wave's centre.
      motions:
        - {part: gaze, target: look_at_person, duration_s: 0.6}
        - {part: left_hand, target: left_raise, duration_s: 0.9}
      transitions:
        - {to: idle, when: {lost: person_head}}
        - {to: wave_out, on: motion_done}
    - name: wave_out
      motions:
        - {part: left_hand, target: left_wave_out, duration_s: 0.35}
      transitions:
        - {to: idle, when: {lost: person_head}}
        - {to: wave_in, on: motion_done}
    - name: wave_in
      description: The loop wave_out <-> wave_in runs until the hand has swung in 3 times.
      motions:
        - {part: left_hand, target: left_wave_in, duration_s: 0.35}
      transitions:
        - {to: idle, when: {lost: person_head}}
        # after a hand-over the hand is empty: a greeting ends looking at the person
        - to: done
          on: motion_done
          guard:
            all:
              - {visits: wave_in, at_least: 3, since: greet}
              - {visits: release, at_least: 1, since: idle}
        - {to: ready, on: motion_done, guard: {visits: wave_in, at_least: 3, since: greet}}
        - {to: wave_out, on: motion_done}
    - name: ready
      description: Left hand down, looking at the person, until they offer a hand within reach.
      motions:
        - {part: left_hand, target: left_rest, duration_s: 1.0}
        - {part: gaze, target: look_at_person, duration_s: 0.6}
      transitions:
        - to: offer
          when:
            all:
              - {seen: person_wrist}
              - {distance: [person_wrist, torso], below_m: 0.75}
        - {to: idle, when: {lost: person_head}}
        - {to: greet, event: greet}
    - name: offer
      description: Bring the object to the offered hand and follow it while it moves.
      motions:
        - {part: right_hand, target: hand_offer, duration_s: 1.2, follow_s: 0.4}
        - {part: gaze, target: look_at_hand, duration_s: 0.5}
      transitions:
        - {to: release, when: {distance: [person_wrist, cup], below_m: 0.10}}
        - {to: back, when: {lost: person_wrist}}
        - {to: back, when: {distance: [person_wrist, torso], above_m: 0.85}}
    - name: release
      description: The hand is at the object; let go (emit `released`) and hold still a moment.
      emit: released
      transitions:
        - {to: done, after_s: 0.6}
    - name: back
      description: The hand went away before it took the object; bring the object back.
      motions:
        - {part: right_hand, target: hand_hold, duration_s: 1.0}
        - {part: gaze, target: look_at_person, duration_s: 0.6}
      transitions:
        - {to: ready, on: motion_done, guard: {seen: person_head}}
        - {to: idle, on: motion_done}
    - name: done
      description: Hand back at rest; keep looking at the chosen person (a new choice turns to them).
      motions:
        - {part: right_hand, target: hand_hold, duration_s: 1.0}
        - {part: gaze, target: look_at_person, duration_s: 0.6}
      transitions:
        - {to: greet, event: greet}
        - {to: idle, event: new_object}   # the hand holds a new object (a gripper reloaded)

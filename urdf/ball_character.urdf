<?xml version="1.0"?>
<!--
  ball_character.urdf: the motion_graph ball-jointed character (the paper's body, section 3.3),
  the same adult-sized humanoid upper body as character.urdf with ball joints.

  Conventions (REP-103): x forward, y left, z up; metres, radians, kilograms.
  Fixed base: the root link base_link is the pelvis, 0.95 m above the floor (place the base at
  (0, 0, 0.95) in the world). Zero posture: upright, arms hanging, palms facing backward.
  Six ball joints (waist, neck, r_/l_shoulder, r_/l_wrist) and two hinges (r_/l_elbow).

  Ball joints (docs/design.md, "Joint conventions"; motion_graph/robot/ball_joints.py): URDF
  has no ball joint, so each is written as its twin, three hinges through one point about the
  coordinate axes with massless links between them, and declared by a <ball_joint> line.
  Tools that do not know the line (RViz, robot_state_publisher, urdf-loader) show the twin,
  whose hinge angles are the ball joint's Tait-Bryan angles in that order; motion_graph's
  loaders (Pinocchio and MuJoCo) turn each twin into one ball joint. The last hinge's axis is
  the twist axis (z, along the limb); the hinges' limits are the ball joint's swing-twist
  limits: swing components on the first two axes within the quadrant ellipse of their limits,
  twist within the third's.
  Shoulders and wrists: y (pitch), x (roll), z (twist), as character.urdf's shoulder hinges;
  waist and neck: x (roll), y (pitch), z (yaw).
  Sign conventions as character.urdf: positive pitch leans / looks down and forward; negative
  shoulder pitch raises the arm forward; positive elbow flexes it.
  Masses as character.urdf (total ~66 kg); the hinge character's small links between its
  shoulder, waist, neck and wrist hinges are folded into their neighbours (same geometry).
  Tip frames (massless links on fixed joints): r_hand, l_hand (palm centre), gaze (between
  the eyes, x forward). Legs are fixed links, for looks and collisions only.
-->
<robot name="ball_character">
  <material name="skin"><color rgba="0.93 0.76 0.62 1"/></material>
  <material name="shirt"><color rgba="0.20 0.45 0.75 1"/></material>
  <material name="trousers"><color rgba="0.20 0.22 0.30 1"/></material>
  <material name="joint"><color rgba="0.35 0.35 0.38 1"/></material>
  <material name="shoe"><color rgba="0.10 0.10 0.10 1"/></material>
  <material name="eye"><color rgba="0.05 0.05 0.05 1"/></material>
  <material name="hair"><color rgba="0.30 0.18 0.08 1"/></material>

  <ball_joint name="waist" hinges="waist_roll waist_pitch waist_yaw"/>
  <ball_joint name="neck" hinges="neck_roll neck_pitch neck_yaw"/>
  <ball_joint name="r_shoulder" hinges="r_shoulder_pitch r_shoulder_roll r_shoulder_yaw"/>
  <ball_joint name="l_shoulder" hinges="l_shoulder_pitch l_shoulder_roll l_shoulder_yaw"/>
  <ball_joint name="r_wrist" hinges="r_wrist_pitch r_wrist_roll r_wrist_yaw"/>
  <ball_joint name="l_wrist" hinges="l_wrist_pitch l_wrist_roll l_wrist_yaw"/>

  <!-- pelvis; the root link, 0.95 m above the floor (with the waist ring) -->
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="9"/>
      <inertia ixx="0.0742667" ixy="0" ixz="0" iyy="0.0486667" iyz="0" izz="0.0821333"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.01" rpy="0 0 0"/>
      <geometry><box size="0.2 0.28 0.14"/></geometry>
      <material name="trousers"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.08" rpy="0 0 0"/>
      <geometry><cylinder radius="0.08" length="0.04"/></geometry>
      <material name="shirt"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.01" rpy="0 0 0"/>
      <geometry><box size="0.2 0.28 0.14"/></geometry>
    </collision>
  </link>
  <!-- waist: a ball joint 0.1 m above the pelvis -->
  <joint name="waist_roll" type="revolute">
    <parent link="base_link"/>
    <child link="waist_roll_link"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.3" upper="0.3" effort="80" velocity="2"/>
  </joint>
  <link name="waist_roll_link"/>
  <joint name="waist_pitch" type="revolute">
    <parent link="waist_roll_link"/>
    <child link="waist_pitch_link"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.3" upper="0.6" effort="80" velocity="2"/>
  </joint>
  <link name="waist_pitch_link"/>
  <joint name="waist_yaw" type="revolute">
    <parent link="waist_pitch_link"/>
    <child link="torso"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.8" upper="0.8" effort="80" velocity="2"/>
  </joint>
  <!-- torso: origin at the waist, 1.05 m above the floor (with the neck) -->
  <link name="torso">
    <inertial>
      <origin xyz="0 0 0.232885" rpy="0 0 0"/>
      <mass value="20.8"/>
      <inertia ixx="0.358825" ixy="0" ixz="0" iyy="0.303992" iyz="0" izz="0.188977"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.225" rpy="0 0 0"/>
      <geometry><box size="0.2 0.27 0.35"/></geometry>
      <material name="shirt"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.43" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.08"/></geometry>
      <material name="skin"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.225" rpy="0 0 0"/>
      <geometry><box size="0.2 0.27 0.35"/></geometry>
    </collision>
  </link>
  <!-- neck: a ball joint at the top of the neck -->
  <joint name="neck_roll" type="revolute">
    <parent link="torso"/>
    <child link="neck_roll_link"/>
    <origin xyz="0 0 0.48" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.4" upper="0.4" effort="10" velocity="3"/>
  </joint>
  <link name="neck_roll_link"/>
  <joint name="neck_pitch" type="revolute">
    <parent link="neck_roll_link"/>
    <child link="neck_pitch_link"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.6" upper="0.8" effort="10" velocity="3"/>
  </joint>
  <link name="neck_pitch_link"/>
  <joint name="neck_yaw" type="revolute">
    <parent link="neck_pitch_link"/>
    <child link="head"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.3" upper="1.3" effort="10" velocity="3"/>
  </joint>
  <!-- head: origin at the top of the neck, 1.53 m above the floor -->
  <link name="head">
    <inertial>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="4.5"/>
      <inertia ixx="0.018" ixy="0" ixz="0" iyy="0.018" iyz="0" izz="0.018"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><sphere radius="0.1"/></geometry>
      <material name="skin"/>
    </visual>
    <visual>
      <origin xyz="0.088 0.033 0.11" rpy="0 0 0"/>
      <geometry><sphere radius="0.015"/></geometry>
      <material name="eye"/>
    </visual>
    <visual>
      <origin xyz="0.088 -0.033 0.11" rpy="0 0 0"/>
      <geometry><sphere radius="0.015"/></geometry>
      <material name="eye"/>
    </visual>
    <visual>
      <origin xyz="0.1 0 0.08" rpy="0 0 0"/>
      <geometry><box size="0.03 0.02 0.035"/></geometry>
      <material name="skin"/>
    </visual>
    <visual>
      <origin xyz="-0.01 0 0.18" rpy="0 0 0"/>
      <geometry><box size="0.16 0.17 0.04"/></geometry>
      <material name="hair"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><sphere radius="0.09"/></geometry>
    </collision>
  </link>
  <joint name="gaze_joint" type="fixed">
    <parent link="head"/>
    <child link="gaze"/>
    <origin xyz="0.09 0 0.11" rpy="0 0 0"/>
  </joint>
  <!-- gaze: between the eyes, x forward -->
  <link name="gaze">
  </link>
  <!-- right shoulder: a ball joint -->
  <joint name="r_shoulder_pitch" type="revolute">
    <parent link="torso"/>
    <child link="r_shoulder_pitch_link"/>
    <origin xyz="0 -0.2 0.38" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.9" upper="0.8" effort="40" velocity="4"/>
  </joint>
  <link name="r_shoulder_pitch_link"/>
  <joint name="r_shoulder_roll" type="revolute">
    <parent link="r_shoulder_pitch_link"/>
    <child link="r_shoulder_roll_link"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.8" upper="0.8" effort="40" velocity="4"/>
  </joint>
  <link name="r_shoulder_roll_link"/>
  <joint name="r_shoulder_yaw" type="revolute">
    <parent link="r_shoulder_roll_link"/>
    <child link="r_upper_arm"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.6" upper="1.6" effort="40" velocity="4"/>
  </joint>
  <link name="r_upper_arm">
    <inertial>
      <origin xyz="0 0 -0.116667" rpy="0 0 0"/>
      <mass value="2.4"/>
      <inertia ixx="0.02069" ixy="0" ixz="0" iyy="0.02069" iyz="0" izz="0.00189"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.045"/></geometry>
      <material name="shirt"/>
    </visual>
    <visual>
      <origin xyz="0 0 -0.14" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.28"/></geometry>
      <material name="shirt"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.14" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.22"/></geometry>
    </collision>
  </link>
  <joint name="r_elbow" type="revolute">
    <parent link="r_upper_arm"/>
    <child link="r_forearm"/>
    <origin xyz="0 0 -0.28" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="2.5" effort="30" velocity="4"/>
  </joint>
  <link name="r_forearm">
    <inertial>
      <origin xyz="0 0 -0.115385" rpy="0 0 0"/>
      <mass value="1.3"/>
      <inertia ixx="0.00811757" ixy="0" ixz="0" iyy="0.00811757" iyz="0" izz="0.00079276"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.038"/></geometry>
      <material name="skin"/>
    </visual>
    <visual>
      <origin xyz="0 0 -0.125" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.25"/></geometry>
      <material name="skin"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.135" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.19"/></geometry>
    </collision>
  </link>
  <!-- right wrist: a ball joint (its twist is the forearm's rotation) -->
  <joint name="r_wrist_pitch" type="revolute">
    <parent link="r_forearm"/>
    <child link="r_wrist_pitch_link"/>
    <origin xyz="0 0 -0.25" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.2" upper="1.2" effort="10" velocity="5"/>
  </joint>
  <link name="r_wrist_pitch_link"/>
  <joint name="r_wrist_roll" type="revolute">
    <parent link="r_wrist_pitch_link"/>
    <child link="r_wrist_roll_link"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.5" upper="0.5" effort="10" velocity="5"/>
  </joint>
  <link name="r_wrist_roll_link"/>
  <joint name="r_wrist_yaw" type="revolute">
    <parent link="r_wrist_roll_link"/>
    <child link="r_hand_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5" upper="1.5" effort="10" velocity="5"/>
  </joint>
  <link name="r_hand_link">
    <inertial>
      <origin xyz="0 0 -0.04" rpy="0 0 0"/>
      <mass value="0.45"/>
      <inertia ixx="0.000529167" ixy="0" ixz="0" iyy="0.000345833" iyz="0" izz="0.000255833"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.025"/></geometry>
      <material name="skin"/>
    </visual>
    <visual>
      <origin xyz="0 0 -0.045" rpy="0 0 0"/>
      <geometry><box size="0.03 0.08 0.08"/></geometry>
      <material name="skin"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.05" rpy="0 0 0"/>
      <geometry><box size="0.03 0.08 0.07"/></geometry>
    </collision>
  </link>
  <joint name="r_hand_joint" type="fixed">
    <parent link="r_hand_link"/>
    <child link="r_hand"/>
    <origin xyz="0 0 -0.045" rpy="0 0 0"/>
  </joint>
  <!-- palm centre -->
  <link name="r_hand">
  </link>
  <!-- left shoulder: a ball joint -->
  <joint name="l_shoulder_pitch" type="revolute">
    <parent link="torso"/>
    <child link="l_shoulder_pitch_link"/>
    <origin xyz="0 0.2 0.38" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.9" upper="0.8" effort="40" velocity="4"/>
  </joint>
  <link name="l_shoulder_pitch_link"/>
  <joint name="l_shoulder_roll" type="revolute">
    <parent link="l_shoulder_pitch_link"/>
    <child link="l_shoulder_roll_link"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.8" upper="2.8" effort="40" velocity="4"/>
  </joint>
  <link name="l_shoulder_roll_link"/>
  <joint name="l_shoulder_yaw" type="revolute">
    <parent link="l_shoulder_roll_link"/>
    <child link="l_upper_arm"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.6" upper="1.6" effort="40" velocity="4"/>
  </joint>
  <link name="l_upper_arm">
    <inertial>
      <origin xyz="0 0 -0.116667" rpy="0 0 0"/>
      <mass value="2.4"/>
      <inertia ixx="0.02069" ixy="0" ixz="0" iyy="0.02069" iyz="0" izz="0.00189"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.045"/></geometry>
      <material name="shirt"/>
    </visual>
    <visual>
      <origin xyz="0 0 -0.14" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.28"/></geometry>
      <material name="shirt"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.14" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.22"/></geometry>
    </collision>
  </link>
  <joint name="l_elbow" type="revolute">
    <parent link="l_upper_arm"/>
    <child link="l_forearm"/>
    <origin xyz="0 0 -0.28" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="2.5" effort="30" velocity="4"/>
  </joint>
  <link name="l_forearm">
    <inertial>
      <origin xyz="0 0 -0.115385" rpy="0 0 0"/>
      <mass value="1.3"/>
      <inertia ixx="0.00811757" ixy="0" ixz="0" iyy="0.00811757" iyz="0" izz="0.00079276"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.038"/></geometry>
      <material name="skin"/>
    </visual>
    <visual>
      <origin xyz="0 0 -0.125" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.25"/></geometry>
      <material name="skin"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.135" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.19"/></geometry>
    </collision>
  </link>
  <!-- left wrist: a ball joint (its twist is the forearm's rotation) -->
  <joint name="l_wrist_pitch" type="revolute">
    <parent link="l_forearm"/>
    <child link="l_wrist_pitch_link"/>
    <origin xyz="0 0 -0.25" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.2" upper="1.2" effort="10" velocity="5"/>
  </joint>
  <link name="l_wrist_pitch_link"/>
  <joint name="l_wrist_roll" type="revolute">
    <parent link="l_wrist_pitch_link"/>
    <child link="l_wrist_roll_link"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.5" upper="0.5" effort="10" velocity="5"/>
  </joint>
  <link name="l_wrist_roll_link"/>
  <joint name="l_wrist_yaw" type="revolute">
    <parent link="l_wrist_roll_link"/>
    <child link="l_hand_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5" upper="1.5" effort="10" velocity="5"/>
  </joint>
  <link name="l_hand_link">
    <inertial>
      <origin xyz="0 0 -0.04" rpy="0 0 0"/>
      <mass value="0.45"/>
      <inertia ixx="0.000529167" ixy="0" ixz="0" iyy="0.000345833" iyz="0" izz="0.000255833"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.025"/></geometry>
      <material name="skin"/>
    </visual>
    <visual>
      <origin xyz="0 0 -0.045" rpy="0 0 0"/>
      <geometry><box size="0.03 0.08 0.08"/></geometry>
      <material name="skin"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.05" rpy="0 0 0"/>
      <geometry><box size="0.03 0.08 0.07"/></geometry>
    </collision>
  </link>
  <joint name="l_hand_joint" type="fixed">
    <parent link="l_hand_link"/>
    <child link="l_hand"/>
    <origin xyz="0 0 -0.045" rpy="0 0 0"/>
  </joint>
  <!-- palm centre -->
  <link name="l_hand">
  </link>
  <!-- right leg: fixed links, for looks -->
  <joint name="r_hip_fixed" type="fixed">
    <parent link="base_link"/>
    <child link="r_thigh"/>
    <origin xyz="0 -0.085 -0.05" rpy="0 0 0"/>
  </joint>
  <link name="r_thigh">
    <inertial>
      <origin xyz="0 0 -0.21" rpy="0 0 0"/>
      <mass value="7"/>
      <inertia ixx="0.110294" ixy="0" ixz="0" iyy="0.110294" iyz="0" izz="0.0147875"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.21" rpy="0 0 0"/>
      <geometry><cylinder radius="0.065" length="0.42"/></geometry>
      <material name="trousers"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.23" rpy="0 0 0"/>
      <geometry><cylinder radius="0.065" length="0.38"/></geometry>
    </collision>
  </link>
  <joint name="r_knee_fixed" type="fixed">
    <parent link="r_thigh"/>
    <child link="r_shin"/>
    <origin xyz="0 0 -0.42" rpy="0 0 0"/>
  </joint>
  <link name="r_shin">
    <inertial>
      <origin xyz="0 0 -0.21" rpy="0 0 0"/>
      <mass value="3.5"/>
      <inertia ixx="0.0536375" ixy="0" ixz="0" iyy="0.0536375" iyz="0" izz="0.004375"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.21" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.42"/></geometry>
      <material name="trousers"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.21" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.38"/></geometry>
    </collision>
  </link>
  <joint name="r_ankle_fixed" type="fixed">
    <parent link="r_shin"/>
    <child link="r_foot"/>
    <origin xyz="0 0 -0.42" rpy="0 0 0"/>
  </joint>
  <link name="r_foot">
    <inertial>
      <origin xyz="0.05 0 -0.03" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0.00113333" ixy="0" ixz="0" iyy="0.00550833" iyz="0" izz="0.00604167"/>
    </inertial>
    <visual>
      <origin xyz="0.05 0 -0.03" rpy="0 0 0"/>
      <geometry><box size="0.25 0.1 0.06"/></geometry>
      <material name="shoe"/>
    </visual>
    <collision>
      <origin xyz="0.05 0 -0.03" rpy="0 0 0"/>
      <geometry><box size="0.25 0.1 0.06"/></geometry>
    </collision>
  </link>
  <!-- left leg: fixed links, for looks -->
  <joint name="l_hip_fixed" type="fixed">
    <parent link="base_link"/>
    <child link="l_thigh"/>
    <origin xyz="0 0.085 -0.05" rpy="0 0 0"/>
  </joint>
  <link name="l_thigh">
    <inertial>
      <origin xyz="0 0 -0.21" rpy="0 0 0"/>
      <mass value="7"/>
      <inertia ixx="0.110294" ixy="0" ixz="0" iyy="0.110294" iyz="0" izz="0.0147875"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.21" rpy="0 0 0"/>
      <geometry><cylinder radius="0.065" length="0.42"/></geometry>
      <material name="trousers"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.23" rpy="0 0 0"/>
      <geometry><cylinder radius="0.065" length="0.38"/></geometry>
    </collision>
  </link>
  <joint name="l_knee_fixed" type="fixed">
    <parent link="l_thigh"/>
    <child link="l_shin"/>
    <origin xyz="0 0 -0.42" rpy="0 0 0"/>
  </joint>
  <link name="l_shin">
    <inertial>
      <origin xyz="0 0 -0.21" rpy="0 0 0"/>
      <mass value="3.5"/>
      <inertia ixx="0.0536375" ixy="0" ixz="0" iyy="0.0536375" iyz="0" izz="0.004375"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.21" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.42"/></geometry>
      <material name="trousers"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.21" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.38"/></geometry>
    </collision>
  </link>
  <joint name="l_ankle_fixed" type="fixed">
    <parent link="l_shin"/>
    <child link="l_foot"/>
    <origin xyz="0 0 -0.42" rpy="0 0 0"/>
  </joint>
  <link name="l_foot">
    <inertial>
      <origin xyz="0.05 0 -0.03" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0.00113333" ixy="0" ixz="0" iyy="0.00550833" iyz="0" izz="0.00604167"/>
    </inertial>
    <visual>
      <origin xyz="0.05 0 -0.03" rpy="0 0 0"/>
      <geometry><box size="0.25 0.1 0.06"/></geometry>
      <material name="shoe"/>
    </visual>
    <collision>
      <origin xyz="0.05 0 -0.03" rpy="0 0 0"/>
      <geometry><box size="0.25 0.1 0.06"/></geometry>
    </collision>
  </link>
</robot>

# The ball-jointed character's MuJoCo body (urdf/ball_character.urdf; the hinge character's
# is mujoco_body.yaml, whose comments explain every physics key).
#
# Per hinge joint (the elbows) the motor applies
#   tau = clip(kp (q* - q) + kd (dq* - dq) + g(q), -torque_limit_nm, +torque_limit_nm)   [N·m]
# and per ball joint, PD on SO(3) (motion_graph/bodies/ball_pd.py), about its own axes:
#   tau = clip(kp log(R^T R*) + kd (w* - w) + g(q), -torque_limit_nm, +torque_limit_nm)  [N·m]
# with R* / w* the commanded rotation / angular velocity [rad/s]; log(R^T R*) is the rotation
# [rad] that turns R into R*, so the torque turns the joint toward its target (the same law as
# -kp log(R*^T R)). A ball joint has one kp and one kd (the same stiffness about every axis);
# its torque limits default to its URDF twin's hinges' efforts, one per axis.
#
# Gains chosen as for the hinge character (mujoco_body.yaml), from 2000 random postures within
# the limits: I_max [kg·m²] is the largest eigenvalue of the joint's block of the mass matrix,
# G_max [N·m] its largest gravity torque about one axis;
#   kp = max(omega² I_max, G_max / 0.05 rad) with omega = 30 rad/s,  kd = 2 sqrt(kp I_max).
# Stability: omega·timestep far below 2 (the smallest inertia, the hand's twist 2.6e-4 kg·m²
# at the wrist: sqrt(3.5 / 2.6e-4) · 1 ms = 0.12); the damping is integrated implicitly.
version: 1
physics:
  timestep_s: 0.001              # [s]
  integrator: implicitfast
  gravity_m_s2: [0.0, 0.0, -9.81]
  base_position_m: [0.0, 0.0, 0.95]
  floor: true
  contacts: true
  limit_timeconst_s: 0.002       # the elbows' stops (ball joints: the IK's swing-twist limits)
  joint_neighbour_filter: true   # torso - upper arm, forearm - hand, torso - head: one joint
  contact_exclude: []
control:
  gravity_compensation: true
sites: [torso, head, gaze, r_hand, l_hand]
gains:
  default: {kp: 50.0, kd: 2.0}
  joints:
    # name:       {kp [N·m/rad], kd [N·m·s/rad]}   I_max [kg·m²], G_max [N·m], set by
    waist:        {kp: 6300.0, kd: 420.0}     # 6.98    71.9   bandwidth
    neck:         {kp: 81.0,   kd: 4.5}       # 0.0630  4.03   stiffness
    "*_shoulder": {kp: 370.0,  kd: 25.0}      # 0.411   10.3   bandwidth
    "*_elbow":    {kp: 57.0,   kd: 3.8}       # 0.0638  2.73   bandwidth
    "*_wrist":    {kp: 3.5,    kd: 0.13}      # 0.00125 0.177  stiffness

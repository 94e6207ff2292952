kind: robot
name: fr3
description: Franka Research 3 (7-DOF; the Panda's kinematics, its own joint limits)
source: >-
  Franka Robotics' ROS description: frankaemika/franka_description, robots/fr3/kinematics.yaml
  (joint origins, m / rad) and robots/fr3/joint_limits.yaml (commit b299b39, 2025-03-21). The
  kinematics are the Panda's modified-DH table (Franka documentation, "derived following
  Craig's convention"; d1 = 0.333, d3 = 0.316, a3 = a4 = 0.0825, d5 = 0.384, a6 = 0.088 m,
  flange d = 0.107 m), which those origins reproduce exactly; the joint limits are FR3's.
convention: mdh
length_unit: m
angle_unit: rad
joints:
  - {name: joint1, a: 0,       alpha: 0,     d: 0.333, theta_offset: 0, limits: [-2.7437, 2.7437]}
  - {name: joint2, a: 0,       alpha: -pi/2, d: 0,     theta_offset: 0, limits: [-1.7837, 1.7837]}
  - {name: joint3, a: 0,       alpha: pi/2,  d: 0.316, theta_offset: 0, limits: [-2.9007, 2.9007]}
  - {name: joint4, a: 0.0825,  alpha: pi/2,  d: 0,     theta_offset: 0, limits: [-3.0421, -0.1518]}
  - {name: joint5, a: -0.0825, alpha: -pi/2, d: 0.384, theta_offset: 0, limits: [-2.8065, 2.8065]}
  - {name: joint6, a: 0,       alpha: pi/2,  d: 0,     theta_offset: 0, limits: [0.5445, 4.5169]}
  - {name: joint7, a: 0.088,   alpha: pi/2,  d: 0,     theta_offset: 0, limits: [-3.0159, 3.0159]}
flange: {a: 0, alpha: 0, d: 0.107, theta: 0}
# The Franka Hand's TCP (frame "tool"): franka_description end_effectors/common/franka_hand.xacro
# and franka_hand_arguments.xacro — the hand turned by rpy_ee = (0, 0, -pi/4) at the flange
# (link8), the TCP tcp_xyz = (0, 0, 0.1034) m beyond it. Without the hand, ignore "tool".
tool: {translation: [0, 0, 0.1034], rpy: [0, 0, -pi/4]}

kind: robot
name: panda
description: Franka Emika Panda (same kinematics as the Franka Research 3)
source: >-
  Franka Emika documentation, "Robot and interface specifications / control parameters"
  (frankaemika/docs source/control_parameters.rst, table "derived following Craig's
  convention"), m / rad; flange d = 0.107 m. Joint limits from the same page
  (q_min / q_max), which match franka_description's panda.urdf.
convention: mdh
length_unit: m
angle_unit: rad
joints:
  - {name: joint1, a: 0,       alpha: 0,     d: 0.333, theta_offset: 0, limits: [-2.8973, 2.8973]}
  - {name: joint2, a: 0,       alpha: -pi/2, d: 0,     theta_offset: 0, limits: [-1.7628, 1.7628]}
  - {name: joint3, a: 0,       alpha: pi/2,  d: 0.316, theta_offset: 0, limits: [-2.8973, 2.8973]}
  - {name: joint4, a: 0.0825,  alpha: pi/2,  d: 0,     theta_offset: 0, limits: [-3.0718, -0.0698]}
  - {name: joint5, a: -0.0825, alpha: -pi/2, d: 0.384, theta_offset: 0, limits: [-2.8973, 2.8973]}
  - {name: joint6, a: 0,       alpha: pi/2,  d: 0,     theta_offset: 0, limits: [-0.0175, 3.7525]}
  - {name: joint7, a: 0.088,   alpha: pi/2,  d: 0,     theta_offset: 0, limits: [-2.8973, 2.8973]}
flange: {a: 0, alpha: 0, d: 0.107, theta: 0}
# The Franka Hand's TCP (frame "tool"): franka_description end_effectors/common/franka_hand.xacro
# and franka_hand_arguments.xacro — the hand turned by rpy_ee = (0, 0, -pi/4) at the flange
# (link8), the TCP tcp_xyz = (0, 0, 0.1034) m beyond it. Without the hand, ignore "tool".
tool: {translation: [0, 0, 0.1034], rpy: [0, 0, -pi/4]}

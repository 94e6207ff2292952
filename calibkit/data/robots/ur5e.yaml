kind: robot
name: ur5e
description: Universal Robots UR5e (e-Series)
source: >-
  Universal Robots, "DH parameters for calculations of kinematics and dynamics" (UR5e),
  standard DH, m / rad. Working range +-360 deg on every joint (UR5e technical
  specifications). Matches Universal_Robots_ROS2_Description config/ur5e/default_kinematics.yaml.
convention: dh
length_unit: m
angle_unit: rad
joints:
  - {name: shoulder_pan,  a: 0,       alpha: pi/2,  d: 0.1625, theta_offset: 0, limits: [-2pi, 2pi]}
  - {name: shoulder_lift, a: -0.425,  alpha: 0,     d: 0,      theta_offset: 0, limits: [-2pi, 2pi]}
  - {name: elbow,         a: -0.3922, alpha: 0,     d: 0,      theta_offset: 0, limits: [-2pi, 2pi]}
  - {name: wrist_1,       a: 0,       alpha: pi/2,  d: 0.1333, theta_offset: 0, limits: [-2pi, 2pi]}
  - {name: wrist_2,       a: 0,       alpha: -pi/2, d: 0.0997, theta_offset: 0, limits: [-2pi, 2pi]}
  - {name: wrist_3,       a: 0,       alpha: 0,     d: 0.0996, theta_offset: 0, limits: [-2pi, 2pi]}

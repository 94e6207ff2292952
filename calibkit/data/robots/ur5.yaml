kind: robot
name: ur5
description: Universal Robots UR5 (CB3)
source: >-
  Universal Robots, "DH parameters for calculations of kinematics and dynamics" (UR5, CB3),
  standard DH, m / rad; the same values are in ros-industrial universal_robot
  ur_description/config/ur5/physical_parameters.yaml. Working range +-360 deg on every
  joint (UR5 technical specifications). The URDF base_link is rotated 180 deg about z
  from this DH base frame; tool0 is the DH flange.
convention: dh
length_unit: m
angle_unit: rad
joints:
  - {name: shoulder_pan,  a: 0,        alpha: pi/2,  d: 0.089159, theta_offset: 0, limits: [-2pi, 2pi]}
  - {name: shoulder_lift, a: -0.425,   alpha: 0,     d: 0,        theta_offset: 0, limits: [-2pi, 2pi]}
  - {name: elbow,         a: -0.39225, alpha: 0,     d: 0,        theta_offset: 0, limits: [-2pi, 2pi]}
  - {name: wrist_1,       a: 0,        alpha: pi/2,  d: 0.10915,  theta_offset: 0, limits: [-2pi, 2pi]}
  - {name: wrist_2,       a: 0,        alpha: -pi/2, d: 0.09465,  theta_offset: 0, limits: [-2pi, 2pi]}
  - {name: wrist_3,       a: 0,        alpha: 0,     d: 0.0823,   theta_offset: 0, limits: [-2pi, 2pi]}

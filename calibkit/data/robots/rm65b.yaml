kind: robot
name: rm65b
description: Realman RM65-B, 6-axis lightweight arm
source: >-
  Realman Robotics RM65-B kinematic parameters (modified DH, Craig convention, mm / deg),
  as published by Realman in the RM65 user documentation. A published copy of this table
  prints theta_offset of joint 2 as "99"; at zero joint angles the arm stands straight up
  with the flange 240.5 + 256 + 210 + 144 = 850.5 mm above the base, which only 90 gives.
  Joint limits are not included: no manufacturer source was available here.
convention: mdh
length_unit: mm
angle_unit: deg
joints:
  # a = a_{i-1}, alpha = alpha_{i-1} (Craig); d = d_i; theta_offset added to q_i
  - {name: joint1, a: 0,   alpha: 0,   d: 240.5, theta_offset: 0}
  - {name: joint2, a: 0,   alpha: 90,  d: 0,     theta_offset: 90}
  - {name: joint3, a: 256, alpha: 0,   d: 0,     theta_offset: 90}
  - {name: joint4, a: 0,   alpha: 90,  d: 210,   theta_offset: 0}
  - {name: joint5, a: 0,   alpha: -90, d: 0,     theta_offset: 0}
  - {name: joint6, a: 0,   alpha: 90,  d: 144,   theta_offset: 0}

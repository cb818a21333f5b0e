# Franka Emika Panda, 7-axis redundant arm.
# Source: Franka Control Interface documentation, "Robot and interface specifications"
# (frankaemika.github.io/docs/control_parameters.html): the Denavit-Hartenberg table in
# Craig's convention (a_{i-1}, d_i, alpha_{i-1}, theta_i), the flange at d = 0.107 m
# along the last axis, and the joint-space limits, given there in radians:
#   q_max   [ 2.8973,  1.7628,  2.8973, -0.0698,  2.8973,  3.7525,  2.8973] rad
#   q_min   [-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973] rad
#   dq_max  [ 2.1750,  2.1750,  2.1750,  2.1750,  2.6100,  2.6100,  2.6100] rad/s
#   ddq_max [ 15,      7.5,     10,      12.5,    15,      20,      20    ] rad/s^2
# converted to degrees below (4 decimals). The TCP is the flange (no hand mounted).
# J1, J2 and J3 meet in one point (the shoulder); no other three consecutive axes do.
name: Panda
kind: arm
convention: mdh
joints:
  - {name: panda_joint1, a_m: 0.0,     alpha_deg: 0,   d_m: 0.333, limits_deg: [-166.0031, 166.0031], max_speed_deg_s: 124.6183, max_accel_deg_s2: 859.4367}
  - {name: panda_joint2, a_m: 0.0,     alpha_deg: -90, d_m: 0.0,   limits_deg: [-101.0010, 101.0010], max_speed_deg_s: 124.6183, max_accel_deg_s2: 429.7183}
  - {name: panda_joint3, a_m: 0.0,     alpha_deg: 90,  d_m: 0.316, limits_deg: [-166.0031, 166.0031], max_speed_deg_s: 124.6183, max_accel_deg_s2: 572.9578}
  - {name: panda_joint4, a_m: 0.0825,  alpha_deg: 90,  d_m: 0.0,   limits_deg: [-176.0012, -3.9992],  max_speed_deg_s: 124.6183, max_accel_deg_s2: 716.1972}
  - {name: panda_joint5, a_m: -0.0825, alpha_deg: -90, d_m: 0.384, limits_deg: [-166.0031, 166.0031], max_speed_deg_s: 149.5420, max_accel_deg_s2: 859.4367}
  - {name: panda_joint6, a_m: 0.0,     alpha_deg: 90,  d_m: 0.0,   limits_deg: [-1.0027, 215.0024],   max_speed_deg_s: 149.5420, max_accel_deg_s2: 1145.9156}
  - {name: panda_joint7, a_m: 0.088,   alpha_deg: 90,  d_m: 0.0,   limits_deg: [-166.0031, 166.0031], max_speed_deg_s: 149.5420, max_accel_deg_s2: 1145.9156}
base: {xyz_m: [0, 0, 0], rpy_deg: [0, 0, 0]}
tool: {xyz_m: [0, 0, 0.107], rpy_deg: [0, 0, 0]}
# Franka's "ready" pose: [0, -pi/4, 0, -3pi/4, 0, pi/2, pi/4].
home_deg: [0, -45, 0, -135, 0, 90, 45]

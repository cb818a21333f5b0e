# A 3-DOF robot leg: hip roll about X, hip pitch about Y, knee pitch about Y.
# World frame at the hip: x forward, y left, z up. At q = 0 the leg hangs
# straight down and the foot is at (0, 0, -0.4) m.
#
# Modelled in modified DH: the base frame turns the first joint axis onto world
# X (rpy 0, 90, 0 maps base z to world x and base x to world -z, down the leg);
# alpha -90 deg turns the pitch axes onto world Y; the thigh (0.2 m) is the
# knee's a_m and the shank (0.2 m) is the tool offset to the foot.
# Positive pitch swings the foot backwards (right-hand rule about +Y); the knee
# bends with negative angles, as on common quadruped legs.
#
# ASSUMPTION: speeds and accelerations are typical of quadruped leg actuators,
# not measured on this leg.
name: leg
kind: leg
convention: mdh
joints:
  - {name: hip_roll,   a_m: 0.0, alpha_deg: 0,   d_m: 0.0, limits_deg: [-90, 90],               max_speed_deg_s: 600, max_accel_deg_s2: 6000}
  - {name: hip_pitch,  a_m: 0.0, alpha_deg: -90, d_m: 0.0, limits_deg: [-28.64788975654116, 85.94366926962348], max_speed_deg_s: 600, max_accel_deg_s2: 6000}
  - {name: knee_pitch, a_m: 0.2, alpha_deg: 0,   d_m: 0.0, limits_deg: [-114.59155902616465, 0],        max_speed_deg_s: 600, max_accel_deg_s2: 6000}
base: {xyz_m: [0, 0, 0], rpy_deg: [0, 90, 0]}
tool: {xyz_m: [0.2, 0, 0], rpy_deg: [0, 0, 0]}
# Hip pitch -0.5..1.5 rad and knee -2.0..0 rad, written in degrees above.
home_deg: [0, 34.37746770784939, -68.75493541569878]

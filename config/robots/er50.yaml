# Efort ER50-C20, 6-axis industrial arm, 50 kg payload class.
# Geometry: modified DH (Craig); a_m and alpha_deg are a_{i-1} and alpha_{i-1}.
# At q = 0 the upper arm points forward, the forearm up; q = 0 is outside J3's range.
#
# ASSUMPTION: the joint speeds and accelerations below are typical of the 50 kg
# class (ABB IRB 4600-60, KUKA KR 50 R2100, Fanuc M-20iB/35S), not Efort's figures.
# Replace them with the ER50-C20 datasheet's before trusting cycle times.
name: ER50-C20
kind: arm
convention: mdh
joints:
  - {name: joint_1, a_m: 0.0,    alpha_deg: 0,   d_m: 0.603,  limits_deg: [-170, 170], max_speed_deg_s: 170, max_accel_deg_s2: 340}
  - {name: joint_2, a_m: 0.220,  alpha_deg: -90, d_m: 0.0,    limits_deg: [-90, 90],   max_speed_deg_s: 150, max_accel_deg_s2: 300}
  - {name: joint_3, a_m: 0.900,  alpha_deg: 0,   d_m: 0.0,    limits_deg: [85, 250],   max_speed_deg_s: 170, max_accel_deg_s2: 340}
  - {name: joint_4, a_m: -0.160, alpha_deg: 90,  d_m: 1.004,  limits_deg: [-180, 180], max_speed_deg_s: 250, max_accel_deg_s2: 500}
  - {name: joint_5, a_m: 0.0,    alpha_deg: -90, d_m: 0.0,    limits_deg: [-115, 115], max_speed_deg_s: 250, max_accel_deg_s2: 500}
  - {name: joint_6, a_m: 0.0,    alpha_deg: 90,  d_m: 0.2195, limits_deg: [-180, 180], max_speed_deg_s: 360, max_accel_deg_s2: 720}
base: {xyz_m: [0, 0, 0], rpy_deg: [0, 0, 0]}
tool: {xyz_m: [0, 0, 0], rpy_deg: [0, 0, 0]}
# Upper arm tilted back 30 deg, forearm 10 deg below horizontal, flange pointing down.
home_deg: [0, -60, 170, 0, 60, 0]

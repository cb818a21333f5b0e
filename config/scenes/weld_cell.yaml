# A weld cell around the ER50-C20 (operator units: mm, degrees).
# Positions are shape centres in the robot's base_link frame (z up, floor at 0).
# The seam of config/paths/er50_weld_seam.csv (x 1250..1400, z 600 mm) lies on a
# workpiece clamped above the table: the table top is at 500 mm.
floor_z_mm: 0
obstacles:
  - {name: welding_table, shape: box, size_mm: [800, 1400, 500], xyz_mm: [1600, 0, 250]}
  # A fence post behind the robot, and the wire feeder's drum to its left.
  - {name: fence_post, shape: cylinder, radius_mm: 60, length_mm: 2200, xyz_mm: [-1400, 1400, 1100]}
  - {name: wire_drum, shape: cylinder, radius_mm: 300, length_mm: 800, xyz_mm: [-300, -1300, 400]}

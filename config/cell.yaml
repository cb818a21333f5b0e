# The welding cell: tools (flange -> TCP) and work objects (world -> fixture), mm and degrees.
# RPY as everywhere: R = Rz(yaw) Ry(pitch) Rx(roll). Used by the weld programs (config/programs).
tools:
  # Straight torch, 250 mm along the flange's z axis.
  torch: {xyz_mm: [0, 0, 250], rpy_deg: [0, 0, 0]}
wobjs:
  # The welding table's corner: 1300 mm in front of the base, top at 300 mm.
  table: {xyz_mm: [1300, -300, 300], rpy_deg: [0, 0, 0]}

# DLR-HIT-Hand II geometry for the grasp planner, the hand driver and the simulation backend.
# Frame H (hand base, origin = CMC): x_H palm normal (palmar side +), y_H across the palm
# (index/thumb side +), z_H along the extended fingers. Lengths in metres, angles in degrees.
# Sources: DLR-HIT-Hand II DH sheet and the paper; see shared design note grasp-optimization.md.
# Another hand is another file with the same keys (grasp_common.hand_model.load_hand validates it).
name: DLR-HIT-Hand II
links:                      # a1 proximal (MCP-PIP), a2 middle (PIP-DIP), a3 distal (DIP-TIP)
  a1: 0.055
  a2: 0.025
  a3: 0.025
thickness:                  # not published: calibrated to Table I's angle pattern (design note)
  t0: 0.0325                # MCP axis to palm surface
  t1: 0.0169                # proximal link axis to its palmar surface
  t2: 0.0136                # middle link axis to its palmar surface
  t3: 0.0136                # distal link axis to its palmar surface
reference_finger: middle    # perpendicular to the object axis, closes at half the object height
# MCP position in H (x offset, y, z) and flexion-plane inclination rho (deg, rotation about z_H;
# the flexion plane is spanned by z_H and (cos rho, sin rho, 0)). x offsets are 0 (all MCP axes in
# the palm plane, as the paper's eq. 2 assumes; the DH sheet has -2.5, -3.7, -2.5, +1.0 mm).
# rho per the paper's text (-5/0/+9/+9): every finger converges toward the middle one as it flexes.
fingers:
  index:  {mcp: [0.0, 0.0368, 0.108744], rho_deg: -5.0}
  middle: {mcp: [0.0, 0.0100, 0.119044], rho_deg: 0.0}
  ring:   {mcp: [0.0, -0.0168, 0.114044], rho_deg: 9.0}
  little: {mcp: [0.0, -0.043396, 0.095044], rho_deg: 9.0}
thumb:                      # fixed opposition posture, not part of the objective
  opposition_deg: 23.57     # in the xy-plane
  inclination_deg: 27.91    # to z_H
  posture_deg: {abd: 0.0, mcp: 20.0, pip: 20.0, dip: 20.0}   # joint angles commanded for the thumb
joint_limits_deg:           # DH sheet; the DIP is coupled 1:1 to the PIP
  abd: [-15.0, 15.0]
  mcp: [5.0, 85.0]
  pip: [5.0, 65.0]
  dip: [5.0, 65.0]
# Orientation of H in the world (MIT-Manus base) frame W, as a row-major matrix: rows are W's
# x, y, z; columns are x_H, y_H, z_H expressed in W. x_H = +x_W (palm faces +x_W), y_H = +z_W
# (index up), z_H = -y_W (fingers along -y_W). p_W = CMC_W + R_WH @ p_H.
# (The design note prints this matrix transposed; its text and reference numbers fix this form.)
R_WH:
  - [1.0, 0.0, 0.0]
  - [0.0, 0.0, -1.0]
  - [0.0, 1.0, 0.0]

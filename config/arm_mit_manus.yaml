# MIT-Manus modelled as an equivalent two-link planar arm (shoulder, elbow) in the world frame W
# (the MIT-Manus base frame: x_W, y_W horizontal, z_W up). The real robot is a five-bar linkage;
# the paper gives no link lengths, masses or inertias, so every value here is an ASSUMPTION,
# chosen so that the 0.40 x 0.40 m workspace, the start (-0.1, 0.1) m and the reach points lie
# well inside the arm's reach and away from its singularities. Units: SI.
name: MIT-Manus (equivalent two-link planar arm)
base: [0.0, 0.45]            # shoulder axis position in W (x, y), m
links: [0.40, 0.40]          # l1 (shoulder-elbow), l2 (elbow-end effector), m
elbow: 1                     # IK branch: +1 or -1 (sign of the elbow angle)
joint_names: [shoulder, elbow]
workspace:                   # end-effector workspace in W, m (0.40 x 0.40)
  x: [-0.20, 0.20]
  y: [-0.20, 0.20]
min_singularity_distance: 0.02   # m; goals whose straight line passes closer to the reach boundaries are rejected
# CMC minus end effector in W (x, y), m. The paper reaches (-0.1, -0.1) for a CMC it prints as (-0.055, -0.1602);
# its x is measured from the object's axis (-(r + t0) = -0.0549, design note), so in W the CMC is
# (-0.051 - 0.055, -0.1602) = (-0.106, -0.1602) and the offset (-0.006, -0.060). (Reading -0.055 as a world x
# gives (0.045, -0.060): then the straight reach from x = -0.1 drives the open fingers through the object.)
# With this offset the four-finger plan of case A is reached at x = -0.100, as in the paper: a pure -y approach
# whose open fingers pass beside the cylinder.
flange_offset: [-0.006, -0.060]
cmc_height: -0.010           # z_W of the CMC fixed by the hand's mount on the planar arm, m
height_tolerance: 0.005      # |planned CMC z - cmc_height| allowed for a reachable plan, m
start_point: [-0.1, 0.1]     # the paper's initial end-effector position, m
dynamics:                    # ASSUMPTIONS (links as uniform rods; link 2 carries the hand, ~1.6 kg)
  masses: [2.5, 2.2]         # kg
  com: [0.20, 0.26]          # centre of mass distance from the joint, m
  inertias: [0.040, 0.045]   # about the centre of mass, kg m^2
  damping: [0.40, 0.30]      # viscous joint damping, N m s / rad
  coulomb: [0.05, 0.04]      # Coulomb joint friction, N m
  torque_limits: [30.0, 20.0]    # actuator limits, N m

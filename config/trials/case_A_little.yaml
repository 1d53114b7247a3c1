# Paper case A (Cordella et al., Sections III-IV): a cylinder of radius 0.0224 m at (-0.051, -0.257) m.
# Copy this file to make a trial of your own: reach-and-grasp --trial my_trial.yaml
name: A-little
description: Paper case A with only the little finger in the objective (reproduces Table I, design note erratum 11)
object:
  position: [-0.051, -0.257, 0.0]   # world frame (MIT-Manus base), m: the axis point at the middle finger's closing height
  axis: [0.0, 0.0, 1.0]             # upright cylinder (alpha = 0 on the planar arm)
  radius: 0.0224                      # m
  height: 0.20                      # m
planner:
  fingers: [little]                 # the set that reproduces Table I (design note, erratum 11)
  alpha_mode: fixed                 # the MIT-Manus cannot rotate the hand
  formulation: ""                   # paper (the paper's chain), coupled (DIP = PIP, no link inside the object), "" = the planner's default; --formulation overrides
arm:
  start: [-0.1, 0.1]                # end-effector start point, m (the paper's)
  reach_duration: 2.0               # s, quintic straight line
  settle_time: 1.0                  # s
hand:
  grasp_duration: 1.2               # s, cubic joint trajectories
  # Planned angles past the hand's joint limits (the planner reports them, never clips; for
  # case C the PIPs want up to 70 deg against a 65 deg limit): true = the hand clamps those
  # targets to its limits and the report lists them; false = the grasp goal is refused.
  clamp_to_limits: true
paper_reference:                    # Table I of the paper, degrees, index middle ring little: the algorithm's
                                    # optimal angles (predicted) and the effective ones reached by the robot (measured)
  mcp_deg: [61.4, 74.6, 67.4, 44.1]
  pip_deg: [49.8, 38.9, 45.5, 55.1]
  measured_mcp_deg: [55, 65, 65, 30]
  measured_pip_deg: [55, 48, 50, 60]

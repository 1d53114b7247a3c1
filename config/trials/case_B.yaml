# Paper case B (Cordella et al., Sections III-IV): a cylinder of radius 0.0236 m at (-0.051, -0.257) m.
# Copy this file to make a trial of your own: reach-and-grasp --trial my_trial.yaml
name: B
description: Paper case B, cylinder radius 23.6 mm
object:
  position: [-0.051, -0.257, 0.0]   # world frame (MIT-Manus base), m: the axis point at the middle finger's closing height
  axis: [0.0, 0.0, 1.0]             # upright cylinder (alpha = 0 on the planar arm)
  radius: 0.0236                    # m
  height: 0.20                      # m
planner:
  fingers: []                       # fingers in the objective; [] = the planner's default (index, middle, ring, little)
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
  # (the predicted MCP row of case B is a copy of its measured PIP row: design note erratum 9; left out)
  pip_deg: [47.8, 37.4, 43.6, 52.9]
  measured_mcp_deg: [45, 57, 48, 30]
  measured_pip_deg: [45, 47, 44, 45]

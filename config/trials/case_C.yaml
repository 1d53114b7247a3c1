# Paper case C (Cordella et al., Sections III-IV): a cylinder of radius 0.0158 m at (-0.051, -0.257) m.
# Copy this file to make a trial of your own: reach-and-grasp --trial my_trial.yaml
name: C
description: Paper case C, cylinder radius 15.8 mm
object:
  position: [-0.051, -0.257, 0.0]   # world frame (MIT-Manus base), m: the axis point at the middle finger's closing height
  axis: [0.0, 0.0, 1.0]             # upright cylinder (alpha = 0 on the planar arm)
  radius: 0.0158                      # m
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
  mcp_deg: [66.7, 81.2, 73.4, 47.2]
  pip_deg: [63.4, 49.9, 58.1, 69.8]
  measured_mcp_deg: [60, 84, 70, 36]
  measured_pip_deg: [60, 60, 60, 70]

# Grasp planner (Cordella et al.; shared design note grasp-optimization.md): the library's settings,
# a ROS parameter file of the grasp_planner node (its own node/CLI keys are in planner_node.yaml).
# grasp_planner.settings.load_planner_config reads it, so the library's defaults are these values.
# Units: SI, angles in degrees here.
grasp_planner:
  ros__parameters:
    hand_file: hand_dlr_hit_ii.yaml      # hand model (config/ folder unless a path)
    arm_file: arm_mit_manus.yaml         # arm model, for reachability of the planned CMC
    world_frame: world                   # frame of object poses and the returned CMC (MIT-Manus base)
    # Fingers whose joint distances enter the objective's sum. Default: the paper's stated
    # objective (all four long fingers). [little] reproduces Table I (design note, erratum 11).
    fingers: [index, middle, ring, little]
    alpha_mode: fixed                    # fixed: alpha from the object's axis (the MIT-Manus cannot
                                         # rotate the hand); free: optimized within alpha_bounds_deg
    alpha_bounds_deg: [-30.0, 30.0]      # allowed axis inclination in the palm plane (about x_H)
    axis_plane_tolerance_deg: 1.0        # max angle of the object's axis out of the palm plane
    enforce_limits: false                # true: constrain the optimization to the joint limits
    limit_tolerance_deg: 1.0e-6          # slack before a planned angle counts as a limit violation
    solver:
      method: newton                     # newton (vectorized grid + safeguarded Newton) or nelder-mead
      grid_d: 41                         # coarse grid points over d (the MCP z-range +- one finger length)
      grid_alpha: 7                      # coarse grid points over alpha (alpha free; f is flat in alpha)
      n_starts: 2                        # best grid local minima refined
      fd_step_d: 1.0e-4                  # finite-difference step in d, m
      fd_step_alpha: 1.0e-3              # finite-difference step in alpha, rad
      xtol_d: 1.0e-9                     # convergence tolerance on d, m
      xtol_alpha: 1.0e-8                 # convergence tolerance on alpha, rad
      max_iter: 80                       # refinement iterations per start
      nm_xatol: 1.0e-9                   # Nelder-Mead (method nelder-mead) tolerances
      nm_fatol: 1.0e-12
      chunk_points: 8192                 # batches run in chunks of ~this many grid points (speed only)

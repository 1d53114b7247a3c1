# Grasp planner (Cordella et al.; shared design note grasp-optimization.md): the ROS parameter file of
# the grasp_planner node and of the grasp-plan command. The library's settings come first
# (grasp_planner.settings.load_planner_config reads them, so the library's defaults are these values),
# then the node's own keys, then the grasp_plan client's. --ros-args -p NAME:=VALUE / --params-file
# override any of them. Units: SI, angles in degrees here.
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
    # paper: the paper's chain (proximal and middle links tangent, DIP = PIP commanded afterwards: the
    # fingertips overlap the object); coupled: DIP = PIP and no link penetrating the object inside
    # the optimization, joints inside their limits (design note, "The coupled formulation").
    formulation: paper
    contact_tolerance: 1.0e-4            # m: a link this close to the surface touches it; a plan is feasible
                                         # when no link overlaps the object by more (and its joints are in limits)
    quality:                             # Ferrari-Canny grasp quality of the plan's contacts (grasp_planner.quality)
      mu: 0.5                            # Coulomb friction coefficient (a request may give its own)
      friction_edges: 8                  # friction cone edges, the first along the object's axis: part of the
                                         # definition (the phase changes epsilon by up to 50 %)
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
      # The coupled formulation (same d grid and n_starts): per finger the MCP and PIP on the boundary
      # of the feasible set, found by root searches to coupled_xtol_angle; an optimum inside the limits
      # by k-section search to coupled_xtol_interior; d (alpha) by zooming coupled_zoom_points
      # points between a grid minimum's neighbours until the spacing is below coupled_xtol_d
      # (coupled_xtol_alpha): f is very flat in d near its optimum, so the search converges on d.
      coupled_xtol_angle: 1.0e-12        # rad
      coupled_xtol_interior: 1.0e-7      # rad
      coupled_xtol_d: 1.0e-4             # m
      coupled_xtol_alpha: 1.0e-3         # rad
      coupled_zoom_points: 15
      coupled_max_iter: 100
    # -- the node (service, markers, request checks) ----------------------------------------------
    service_name: ~/plan_grasp           # grasp_interfaces/srv/PlanGrasp (read-only at run time)
    marker_topic: ~/plan_markers         # visualization_msgs/MarkerArray of the last plan, transient local (read-only)
    # History depth of the service's request reader and response writer (reliable, read-only).
    # A depth N drops requests when more than N are outstanding at once (the ROS default, 10; 100 lost
    # 1,475 of 1,600 requests sent at once by 8 clients); 2000 loses none of them. 0 = keep all (not
    # advised: its response writer lets one slow client reader throttle every client).
    service_qos_depth: 2000
    # Other names of world_frame accepted in requests (the same frame: the MIT-Manus base).
    # Requests in any other frame are refused; an empty frame_id means world_frame.
    frame_aliases: [manus_base]
    quaternion_tolerance: 1.0e-6         # largest | |q| - 1 | accepted for the object's orientation
    # A plan whose CMC the arm (arm_file) cannot reach: true = answered with success false (the plan
    # still filled in, reachable false, reach_margin < 0); false = success true with a warning. With
    # alpha free the hand is rotated, which moves the CMC off the planar arm's fixed height.
    refuse_unreachable: true
    # The planar MIT-Manus carries the hand at one orientation (the hand model's R_WH): a plan whose
    # hand is rotated from it by more than this (alpha free: about x_H) is out of reach, whatever its
    # CMC. Round-off slack only, in [0, 1) deg.
    hand_rotation_tolerance_deg: 1.0e-6
    markers:
      default_object_height: 0.12        # m, cylinder marker height when the request's height is 0 (unknown)
      link_width: 0.012                  # m, finger link lines
      joint_diameter: 0.016              # m, spheres at the MCP, PIP, DIP joints and the fingertip
      cmc_diameter: 0.02                 # m, sphere at the CMC
      object_color: [0.2, 0.5, 0.9, 0.45]    # RGBA in [0, 1]
      link_color: [0.95, 0.75, 0.35, 1.0]
      joint_color: [0.8, 0.25, 0.2, 1.0]
      cmc_color: [0.15, 0.75, 0.25, 1.0]
      contact_diameter: 0.006            # m, spheres at the planned contacts (on the object's surface)
      normal_length: 0.02                # m, arrows of the contact normals (out of the object)
      contact_color: [0.1, 0.1, 0.1, 1.0]
# The grasp-plan command-line client (it is a ROS node named grasp_plan_<pid> when it calls the service).
grasp_plan:
  ros__parameters:
    service: /grasp_planner/plan_grasp   # service called without --local (the node's default name)
    timeout: 5.0                         # s to wait for the service and its answer (--timeout)
    resend_after: 1.0                    # s: an unanswered request is sent again (a response is lost when the
                                         # server has not yet discovered the client, e.g. on a loaded machine)
    # History depth of the client's request writer and response reader (as the service's). With Fast DDS
    # every client of a service receives every client's responses (the rmw keeps its own): with many
    # clients at once, a reader of the default depth 10 can lose its own answer before it takes it.
    qos_depth: 2000

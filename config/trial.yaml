# The reach-and-grasp trial executive (node trial_executive, command reach-and-grasp).
# The trial itself (object, durations) is a file in config/trials/; these are the executive's own settings.
trial_executive:
  ros__parameters:
    # Where the other nodes are (default node names of the suite)
    planner_service: /grasp_planner/plan_grasp
    set_object_service: /sim_backend/set_object
    sim_parameters_service: /sim_backend/set_parameters   # lockstep: the trial resumes the paused backend
    reach_action: /manus_driver/reach
    grasp_action: /dlr_hand_driver/grasp
    world_frame: world

    # Topics recorded into the trial's MCAP file, as topic:type
    record_topics:
      - /clock:rosgraph_msgs/msg/Clock
      - /manus/joint_states:sensor_msgs/msg/JointState
      - /manus/joint_commands:sensor_msgs/msg/JointState
      - /dlr_hand/joint_states:sensor_msgs/msg/JointState
      - /dlr_hand/joint_commands:sensor_msgs/msg/JointState
      - /sim_backend/contacts:grasp_interfaces/msg/ContactArray
      - /sim_backend/scene_markers:visualization_msgs/msg/MarkerArray
      - /grasp_planner/plan_markers:visualization_msgs/msg/MarkerArray
      - /diagnostics:diagnostic_msgs/msg/DiagnosticArray
    # History depth of each recorded topic's reader (reliable): the backlog the recorder may fall
    # behind by without losing a message (5000 = 10 s of a 500 Hz stream; with one process per node
    # the executive lagged by over 80 messages)
    record_depth: 5000
    events_topic: /trial/events      # JSON events (std_msgs/String) written into the recording

    # Timing
    start_lead: 0.2                  # s (sim/node time) between reading the clock and the reach's start
    start_grid: 0.1                  # s: the reach starts on a multiple of this (sim time), so every periodic
                                     # stream (control 500 Hz, contacts, markers) samples the trial at the same instants
    ready_timeout: 20.0              # wall s for every node, service and action server to come up
    plan_timeout: 10.0               # wall s for the plan
    drain_timeout: 2.0               # wall s, at most, for the recording to catch up with the grasp's result
    lockstep_clock_every: 5          # lockstep: the backend's /clock with every 5th state cycle (100 Hz of sim time):
                                     # the drivers take their time from the states; 13 % less wall time than 1
    phase_timeout_factor: 10.0       # a motion phase fails after factor x its sim duration in wall time
    phase_timeout_min: 20.0          # ... but never sooner than this, wall s
    command_gap_warning: 0.010       # s: a longer pause in a driver's commands during the motion is a report warning
    # A feasible plan (the coupled formulation: links on the object's surface, none inside) is commanded
    # this far past its MCP, PIP and DIP angles (within the limits): the links then press on the object
    # where the plan puts them (commanded exactly, the fingers stop in the PD's friction dead band, about
    # 0.2 deg and 0.3-0.4 mm short, without force). More than the hand driver's stall.error (2 deg), so
    # that the driver ends the goal as stopped on contact. A plan with links inside the object (paper)
    # is commanded as planned.
    grasp_squeeze_deg: 3.0
    # The MCPs' squeeze when the object can move (MuJoCo, hardware; the builtin engine's fixed object
    # takes grasp_squeeze_deg): a squeezed MCP presses the proximal link, whose normal force pushes the
    # object along the palm toward the wrist and off it, which the palm's friction does not hold: with
    # 3 deg the object rolls about 1.2 mm toward the wrist in case A and the MCPs follow it 1.2-1.6 deg
    # past their plan; with 1 deg it rolls about 0.8 mm (the PIPs' squeeze) and every finger joint ends
    # within 1 deg of its plan, the MCPs within 0.5 deg (grasp_trial.grasp_judge.mcp_squeeze_key).
    grasp_squeeze_mcp_deg: 1.0
    grasp_contact_window: 0.1        # s: the report's reached contacts are the links touching in any contact sample of
                                     # the last 0.1 s before the grasp's result (the stream runs at the backend's contact_rate)
    grasp_tolerance_deg: 1.0         # deg: the report's grasp is "reached as planned" when every |planned - reached|
                                     # finger joint angle is within this, else "stopped short of the plan" (a warning)
    progress_period: 0.25            # s of trial time between progress lines
    home_tolerance: 0.002            # m: farther than this from the trial's start point, the arm is first moved there
    home_duration: 2.0               # s for that preliminary move

    # Physics engine of the simulation backend (sim_backend engine): mujoco | builtin. A trial file's
    # engine: and reach-and-grasp --engine take precedence.
    engine: mujoco
    # The hold phase after the grasp (sim_backend.hold; reach-and-grasp --no-hold skips it). The builtin
    # engine, whose object is fixed, reports it as not available.
    hold:
      enabled: true
      hold_time: 1.0                 # s of sim time under gravity alone (the table removed)
      pull_rate: 80.0                # N/s, the ramp of the pull on the object's centre
      pull_max: 40.0                 # N: a pull ends here without a slip
      slip_threshold: 0.002          # m of displacement relative to the palm that counts as a slip
      service: /sim_backend/hold_test
      result_topic: /sim_backend/hold_result
      wall_timeout: 60.0             # wall s for the whole phase (a failure of the backend ends it sooner)

# ROS parameters of sim_backend_node (the simulation backend standing in for the MIT-Manus and the
# DLR-HIT-Hand II on the hardware topics). Units: SI, radians unless a name ends in _deg.
# The arm's geometry and dynamics come from arm_file, the hand's geometry, limits and thumb
# posture from hand_file. Parameters marked (run time) can be changed while the node runs
# (ros2 param set / rclpy set_parameters); the others are read-only.
sim_backend:
  ros__parameters:
    arm_file: arm_mit_manus.yaml      # model files, resolved in config/
    hand_file: hand_dlr_hit_ii.yaml
    frame_id: world                   # world frame of contacts and markers
    engine: builtin                   # physics engine (read-only): builtin (the reference: object fixed, frictionless
                                      # finger contact); the node never branches on the engine

    # --- time ---------------------------------------------------------------------------------
    physics_rate: 1000                # Hz, fixed integration step (must divide 1e9 ns exactly)
    clock_mode: lockstep              # lockstep | realtime
    state_rate: 500                   # Hz, lockstep: states + /clock published every physics_rate/state_rate steps
    lockstep_clock_every: 1           # lockstep: /clock with every Nth state cycle only. The trial uses 5 (100 Hz of
                                      # sim time): its drivers take their time from the states' stamps, and each
                                      # /clock costs every sim-time node a callback. A timer-triggered driver needs 1.
    arm_state_rate: 500               # Hz, realtime: /manus/joint_states rate (a divisor of physics_rate)
    hand_state_rate: 500              # Hz, realtime: /dlr_hand/joint_states rate (a divisor of physics_rate)
    realtime_max_catchup_steps: 200   # realtime: when further behind the wall clock (steps), drop the backlog and warn
    lockstep_wait_for: [arm, hand]    # lockstep participants: streams (arm, hand) whose commands are awaited
    lockstep_resend_timeout: 0.5      # wall s: republish the same states when a participant has not answered (run time)
    lockstep_startup_resend_period: 0.05  # wall s: until the first answers (sim time 0), republish this often, quietly
    command_timeout: 0.05             # sim s: a command older than this means zero torque (run time)
    paused: false                     # lockstep (run time): hold sim time; the current states are re-sent every
                                      # lockstep_startup_resend_period and answered, time does not advance until
                                      # false. A trial starts paused and resumes once its goals are placed, so its
                                      # motions start at the same sim time whatever the wall timing. Not in realtime.

    # --- topics -------------------------------------------------------------------------------
    topics:
      arm_state: /manus/joint_states
      arm_command: /manus/joint_commands
      hand_state: /dlr_hand/joint_states
      hand_command: /dlr_hand/joint_commands
      clock: /clock
      diagnostics: /diagnostics
    contact_rate: 50.0                # Hz of sim time: ~/contacts (grasp_interfaces/ContactArray)
    marker_rate: 10.0                 # Hz of sim time: ~/scene_markers (MarkerArray, transient local)
    diagnostics_rate: 1.0             # Hz of wall time: /diagnostics

    # --- arm ----------------------------------------------------------------------------------
    # Masses, inertias, damping, friction and torque limits are in arm_file (dynamics:). The arm
    # starts at rest at ik(start_point of arm_file).
    arm_friction_velocity: 0.001      # rad/s, scale of the tanh-regularized Coulomb friction

    # --- hand: ASSUMPTIONS (the DLR-HIT-Hand II's dynamics are not published) -------------------
    # Per joint kind, ordered [abd, mcp, pip, dip]. Effective inertias include the reflected motor
    # inertia behind each joint's gear train, which dominates the links' own (a 50 g proximal link
    # of 55 mm has about 5e-5 kg m^2 about the MCP); the DIP is driven 1:1 by the PIP, so the
    # PIP-DIP pair moves with inertia, damping and friction pip + dip. Torque limits: about 10 N
    # at the fingertip. The thumb is held in its posture of hand_file (not integrated).
    hand_inertia: [5.0e-4, 5.0e-4, 3.0e-4, 1.0e-4]   # kg m^2
    hand_damping: [0.02, 0.02, 0.012, 0.008]          # N m s / rad
    hand_friction: [0.01, 0.01, 0.006, 0.004]         # N m, Coulomb (implicit: exact sticking)
    hand_torque_limit: [1.0, 1.2, 0.8, 0.8]           # N m, actuator saturation
    hand_initial_deg: [0.0, 5.0, 5.0]                 # open posture of every long finger [abd, mcp, pip] (DIP = PIP)

    # --- scene: the cylinder (run time; also settable through the ~/set_object service) --------
    object:
      present: true
      position: [-0.051, -0.257, 0.0]     # world, m: on the axis at the middle finger's closing height (design note)
      orientation: [0.0, 0.0, 0.0, 1.0]   # quaternion x, y, z, w; the cylinder's axis is its local z (upright)
      radius: 0.0224                      # m (the paper's case A)
      height: 0.15                        # m, centred on position

    # --- contact model ------------------------------------------------------------------------
    contact:
      margin: 0.002             # m, links closer than this get a (speculative) non-penetration constraint
      erp: 0.2                  # fraction of an existing penetration removed per physics step
      report_distance: 0.0002   # m, a link this close is reported as touching even without force
      geometry_every: 2         # full contact geometry every 2nd physics step (the last of each 500 Hz
                                # cycle), first-order prediction of the gaps in between; 1 = every step

    # --- fault injection (run time), for the drivers' watchdog tests --------------------------
    fault_drop_arm_state: false       # publish no arm states (lockstep then stops waiting for the arm)
    fault_drop_hand_state: false
    fault_freeze_arm_state: false     # repeat the last arm state message unchanged (same stamp, same values)
    fault_freeze_hand_state: false
    fault_delay_arm_state: 0.0        # sim s: deliver arm states this late, keeping their stamps
    fault_delay_hand_state: 0.0
    fault_noise_position_std: 0.0     # rad, Gaussian noise on published positions (both streams)
    fault_noise_velocity_std: 0.0     # rad/s, Gaussian noise on published velocities (both streams)
    fault_noise_seed: 0               # seed of the noise generator (reproducible in lockstep)

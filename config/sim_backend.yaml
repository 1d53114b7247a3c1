# ROS parameters of sim_backend_node (the simulation backend standing in for the MIT-Manus and the
# DLR-HIT-Hand II on the hardware topics). Units: SI, radians unless a name ends in _deg.
# The arm's geometry and dynamics come from arm_file, the hand's geometry, limits and thumb
# posture from hand_file. Parameters marked (run time) can be changed while the node runs
# (ros2 param set / rclpy set_parameters); the others, and use_sim_time, are refused at run time
# with the reason. A command topic drives its device only while exactly one publisher is matched on
# it: with two or more the device gets zero torque and /diagnostics an ERROR naming their nodes.
sim_backend:
  ros__parameters:
    arm_file: arm_mit_manus.yaml      # model files, resolved in config/
    hand_file: hand_dlr_hit_ii.yaml
    robot_description_file: robot_description.yaml   # the URDF's display sizes; published on topics.robot_description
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
    command_timeout: 0.05             # sim s, in (0, 1]: a command older than this means zero torque (run time)
    command_liveliness_lease: 1.0     # wall s: command arbitration counts live publishers only; a publisher offering
                                      # a liveliness lease up to this (the drivers: 0.5 s) is not counted once its
                                      # lease ran out (its process died; DDS keeps it matched ~20 s). docs/hardware.md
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
      robot_description: /robot_description   # the URDF of arm_file + hand_file (std_msgs/String, transient local)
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
      mass: 0.2                           # kg (mujoco engine; the builtin engine's object is fixed)
      friction: 0.8                       # sliding friction coefficient of the object with hand and table (mujoco)

    # --- the mujoco engine (engine: mujoco; read-only unless marked) -----------------------------
    mujoco:
      gravity: [0.0, 0.0, -9.81]          # m/s^2, world; acts on the object (compensated on the torque-controlled robot)
      noslip_iterations: 20               # MuJoCo's no-slip solver: without it a held object creeps out of the grasp
      impratio: 1.0                       # frictional-to-normal constraint impedance ratio
      contact_solref: [0.002, 1.0]        # contact time constant (s, >= 2 physics steps) and damping ratio: stiff
                                          # contacts (about 1 mm of penetration at 10 N; MuJoCo's default 0.02 s gives 5 mm)
      object_fixed: false                 # weld the object to the world (as the builtin engine's; the cross-check)
      palm_thumb_contact: true            # the palm box and the thumb collide with the object (false: fingers only)
      table: true                         # a table under the object (run time: the hold test removes it)
      table_size: [0.08, 0.08, 0.01]      # m, half sizes of the table box; its top touches the object's bottom
      hand_link_mass: 0.001               # kg per finger link body (the joints' inertia is hand_inertia, as armature)
      # MuJoCo's island sleeping for the object: resting untouched on its table it is not computed (nor its
      # contacts with the table) until the robot touches it, a force acts or the scene changes (the robot never sleeps)
      object_sleep: true
      sleep_tolerance: 0.001              # the object sleeps once its velocities (m/s, rad/s weighted) stay below this
      # ASSUMPTION (the thumb's base is not in the hand file): the held thumb's base in H and its link lengths,
      # chosen so that the thumb lies below the object (toward the wrist) and clear of it on the approach
      thumb_base: [0.0, 0.03, 0.0]        # m, in H
      thumb_links: [0.035, 0.025, 0.02]   # m

    # --- contact model ------------------------------------------------------------------------
    contact:
      margin: 0.002             # m, links closer than this get a (speculative) non-penetration constraint
      erp: 0.2                  # fraction of an existing penetration removed per physics step
      report_distance: 0.0002   # m, a link this close is reported as touching even without force
      geometry_every: 2         # full contact geometry every 2nd physics step (the last of each 500 Hz
                                # cycle), first-order prediction of the gaps in between; 1 = every step

    # --- the hold test (run time; ~/hold_test starts it, ~/hold_result gives it; sim_backend.hold) -------
    # The trial sets these from its own hold_time, pull_rate, pull_max, slip_threshold (trial.yaml).
    hold:
      hold_time: 1.0            # s of sim time under gravity alone (the table removed)
      pull_rate: 80.0           # N/s, the ramp of the pull force on the object's centre
      pull_max: 40.0            # N, a pull ends here without a slip
      slip_threshold: 0.002     # m of displacement relative to the palm that counts as a slip
      sample_every: 1           # record every Nth control cycle's (force, displacement)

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

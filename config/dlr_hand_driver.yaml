# DLR-HIT-Hand II driver (node dlr_hand_driver, executable dlr_hand_driver_node).
# Every tunable number of the driver lives here; --ros-args -p NAME:=VALUE / --params-file override.
# SI units: rad, rad/s, N m, s. Degrees in comments only.
dlr_hand_driver:
  ros__parameters:
    hand_file: hand_dlr_hit_ii.yaml       # joint names, limits, thumb posture (the planner's hand YAML)

    # Control loop. trigger: timer = control_rate Hz on the node clock (hardware; honours use_sim_time);
    # state = one cycle per received joint state, time = its header.stamp (the backend's lockstep mode).
    trigger: timer
    control_rate: 500.0                   # Hz (timer mode)
    state_topic: /dlr_hand/joint_states
    command_topic: /dlr_hand/joint_commands
    diagnostics_topic: /diagnostics
    # No new joint state for this long, or a stamp that stops advancing (a frozen stream), or with
    # use_sim_time a stamp lagging /clock by more (a delayed stream), or a state that is NaN / lacks
    # joints: zero torque, the active goal aborted, an error on /diagnostics; the next valid state
    # recovers (the hand then holds the position measured at that moment). Measured on the node clock:
    # sim time with use_sim_time (so a slow lockstep run is never "stale"), wall time on hardware.
    state_timeout: 0.2                    # s (also the wall-clock watchdog's timeout, timer trigger: below)
    # --- safety supervisor (grasp_common.safety; the README's "Safety" section) -------------------
    # Watchdog on WALL time in every clock mode: no joint state message at all for the timeout (at two
    # checks in a row, every timeout / watchdog_checks) -> the same safe stop, repeated at every check;
    # the next valid state recovers. Reaction time between the timeout and timeout x (1 + 2 /
    # watchdog_checks): 0.2-0.28 s. Why 0.2 s: a bridge at >= 250 Hz with gaps up to 50 ms must never
    # trip it, and on a loaded 2-core machine the driver's own process stalls too (a healthy 260-410 Hz
    # bridge tripped 0.1 s); 0.2 s is 4x the largest tolerated gap. Range 0.01-2 s.
    # Lockstep (trigger state): the backend waits for its slowest participant and re-sends its states
    # after lockstep_resend_timeout (0.5 s; paused: every 0.05 s): 1.5 s of wall time. Range 0.1-10 s.
    lockstep_state_timeout: 1.5           # s of wall time
    watchdog_checks: 5                    # watchdog checks per timeout
    # Stamps (malformed -> zero torque, abort, ERROR; the state is never used): going backwards; ahead
    # of the system clock by more than max_stamp_lead (not on sim time: /clock and the states come on
    # two topics, in an arbitrary order after a stall of the driver); or advancing faster than wall
    # time, against the least-delayed state of the last stamp_window, by more than max_stamp_jump in
    # lockstep (10 control periods: a healthy lockstep stream gains at most one state period per
    # state) or max_stamp_lead on a timer (the end of a delay raises a stamp's offset by the delay:
    # 55 ms was seen on a loaded machine; on a timer no stamp sets a trajectory's time). With no state
    # in the last stamp_window the last accepted one is the reference (in lockstep its stamp: a pause,
    # the backend's or this process's own, continues the stream by one state period); a stream that
    # jumped becomes a new time base at once after a watchdog trip, else after agreeing with itself
    # for stamp_window.
    max_stamp_lead: 0.25                  # s (range 0.001-10)
    max_stamp_jump: 0.02                  # s (range 0.001-1)
    stamp_window: 1.0                     # s of wall time (range 0.01-10)
    shutdown_ack_timeout: 1.0             # s: on exit, wait this long at most for the zero-torque command's acknowledgement
    command_liveliness_lease: 0.5       # s: the command publisher asserts its liveliness within this (DDS
                                        # AUTOMATIC): a bridge tells a dead driver from a live one (docs/hardware.md)

    # Joint-space PD per joint kind: tau = sat(kp (q_d - q) + kd (qd_d - qd), tau_max).
    # The DIP is not driven (coupled 1:1 to the PIP by the mechanism): its command effort is always 0.
    # Chosen against config/sim_backend.yaml's finger dynamics (inertia 5e-4 / 4e-4 kg m^2 for the
    # MCP / PIP-DIP pair, damping 0.02 N m s, Coulomb friction 0.01 N m) and for delay: the loop runs
    # over DDS, and a state that reaches the PD late costs phase. kp = 3 gives a natural frequency
    # sqrt(kp / I) = 77 rad/s, damping ratio (0.02 + kd) / (2 sqrt(kp I)) = 0.84 (MCP) / 0.94 (PIP)
    # with kd = 0.045, and stays stable up to about 13 ms of loop delay at 500 Hz (kp = 10 lost
    # stability at 6 ms, which a loaded machine reaches across processes). Friction dead band
    # 0.01 / 3 rad = 0.19 deg, inside the 0.5 deg tolerance; tracking lag on the 1.2 s cubic about
    # 0.6 deg (case A). Limits below the actuators' (1.0 / 1.2 / 0.8 N m).
    # Actuator limits (N m, read-only): tau_max can be set (at start or run time) up to these.
    actuator_torque_limits: {abd: 1.0, mcp: 1.2, pip: 0.8}
    gains:
      abd: {kp: 3.0, kd: 0.045, tau_max: 0.8}
      mcp: {kp: 3.0, kd: 0.045, tau_max: 1.0}
      pip: {kp: 3.0, kd: 0.045, tau_max: 0.7}

    # Goals (grasp_interfaces/action/Grasp on ~/grasp, trajectory_msgs/JointTrajectory on ~/joint_trajectory)
    default_duration: 1.2                 # s, cubic time law q0 + (qf - q0)(3 tau^2 - 2 tau^3)
    goal_tolerance: 0.008727              # rad (0.5 deg): |target - q| per actuated joint for success
    settle_velocity: 0.02                 # rad/s: joints slower than this count as settled
    settle_timeout: 0.5                   # s after the trajectory's end to settle; then the goal is aborted
    coupling_tolerance: 0.001745          # rad (0.1 deg): a DIP target further from its PIP target is unreachable
    fixed_tolerance: 0.001745             # rad (0.1 deg): named thumb targets must match its fixed posture
    limit_tolerance: 1.0e-6               # rad: targets this far past a limit still count as inside

    # Tracking supervision, as ros2_control's joint_trajectory_controller: during a goal's motion, an
    # actuated joint the goal moves that runs more than path_tolerance AHEAD of its trajectory (or back
    # past its start), or saturates ahead of it for longer than max_saturation_time, aborts the goal; so
    # does missing goal_tolerance settle_timeout after the trajectory's end. A lag of any size is no
    # fault: the hand stops on the object by design (contact stop, below). Safe state: the hand holds
    # the measured position, ERROR on /diagnostics until the next goal begins. 20 deg: a 500 Hz loop
    # delayed by a loaded machine (real time, load 16 on 2 cores) overshot by 11.5 deg and recovered.
    path_tolerance: 0.35                  # rad (20 deg)
    max_saturation_time: 0.25             # s

    # Contact (stall) detection, per finger: every joint slower than velocity while an actuated joint is
    # more than error short of both the desired angle and the target, for time seconds.
    stall:
      velocity: 0.05                      # rad/s
      error: 0.0349                       # rad (2 deg)
      time: 0.1                           # s
      release_error: 0.008727             # rad: a stalled finger this close to its target counts as arrived
      max_cycle_gap: 0.05                 # s: a longer gap between control cycles restarts the stretch (the
                                          # actuator may have had zero torque: <= the hardware's command timeout)

    feedback_rate: 20.0                   # Hz: Grasp feedback while a goal runs
    diagnostics_rate: 1.0                 # Hz: /diagnostics (and at once on a safe stop or recovery)
    hardware_id: dlr_hit_hand_ii
    timing_window: 5000                   # most control cycles kept between two diagnostics for the loop figures
    period_error_threshold: 0.001         # s: periods this far off nominal are counted (diagnostics' totals)

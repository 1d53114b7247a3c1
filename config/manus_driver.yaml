# Parameters of the MIT-Manus driver node (manus_driver_node, node name manus_driver).
# Every key is declared as a ROS parameter with this value as its default.
manus_driver:
  ros__parameters:
    arm_file: arm_mit_manus.yaml        # arm model (kinematics, workspace, flange offset, torque limits)
    world_frame: world                  # frame of Reach targets (an empty frame_id means this one)
    # Cartesian PD tau = J^T (kp e + kd e_dot), tuned against the backend's arm dynamics
    # (config/arm_mit_manus.yaml): the paper's 0.2 m / 2 s reach tracks within about 1.8 mm and
    # ends within 0.05 mm. Stiffer gains track better (kp 2000, kd 100: 0.7 mm) but go unstable
    # when the loop is delayed by 20 ms or more (a stalled process in real time); these stay
    # stable up to about 30 ms of delay.
    kp: 800.0                           # N/m
    kd: 40.0                            # N s/m
    time_law: quintic                   # s = 10 tau^3 - 15 tau^4 + 6 tau^5 (the paper's)
    trigger: timer                      # timer: cycles at control_rate on the node clock; state: one per state (lockstep)
    control_rate: 500.0                 # Hz (trigger timer)
    state_topic: /manus/joint_states
    command_topic: /manus/joint_commands
    diagnostics_topic: /diagnostics
    # --- safety supervisor (grasp_common.safety; the README's "Safety" section) ----------------
    # Watchdog on WALL time in every clock mode: no joint state message at all for the timeout, at
    # two checks in a row (checks every timeout / watchdog_checks), -> zero torque (repeated at every
    # check), the goal aborted with the reason, ERROR on /diagnostics; the next valid state recovers
    # (the arm then holds where it is). Reaction time: between the timeout and timeout x (1 + 2 /
    # watchdog_checks), i.e. 0.2-0.28 s with these values. Why 0.2 s: a bridge at >= 250 Hz with
    # gaps up to 50 ms must never trip it, and on a loaded 2-core machine the driver's own process
    # also stalls (a healthy 260-410 Hz bridge tripped 0.1 s): 0.2 s is 4x the largest tolerated gap
    # and 50 periods at 250 Hz, yet short against the arm's motion (at the reach's peak 0.19 m/s, the
    # arm moves 38 mm in 0.2 s). Range 0.01-2 s. The same timeout on the node clock (sim time when
    # use_sim_time) also catches a stream whose stamps stop advancing (a frozen bridge).
    state_timeout: 0.2                  # s (timer trigger: hardware, --realtime)
    # Lockstep (trigger: state): the backend waits for its slowest participant and re-sends the
    # states after lockstep_resend_timeout (0.5 s wall; paused: every 0.05 s), so a healthy lockstep
    # stream can pause about 0.5 s; 1.5 s leaves 1 s for a loaded machine. Range 0.1-10 s.
    lockstep_state_timeout: 1.5         # s of wall time (trigger state)
    watchdog_checks: 5                  # watchdog checks per timeout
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
    max_stamp_lead: 0.25                # s (range 0.001-10)
    max_stamp_jump: 0.02                # s (range 0.001-1)
    stamp_window: 1.0                   # s of wall time (range 0.01-10)
    shutdown_ack_timeout: 1.0           # s: on exit, wait this long at most for the zero-torque command to be acknowledged
    command_liveliness_lease: 0.5       # s: the command publisher asserts its liveliness within this (DDS
                                        # AUTOMATIC): a bridge tells a dead driver from a live one (docs/hardware.md)
    default_duration: 2.0               # s, used when a goal's duration is 0
    default_settle: 1.0                 # s, used when a goal's settle_time is negative
    success_tolerance: 0.001            # m, largest final CMC error of a successful reach (the goal tolerance)
    # Tracking supervision, as ros2_control's joint_trajectory_controller: while a goal runs, a CMC
    # tracking error over path_tolerance, or torque saturated without a break for longer than
    # max_saturation_time, aborts the goal; so does a final error over success_tolerance. Safe state:
    # the arm holds where it is (PD on the measured position: it damps the motion), ERROR on
    # /diagnostics until the next goal is accepted. The paper's reach tracks within 1.8 mm and never
    # saturates; 50 mm leaves room for a loop delayed by a loaded machine in real time.
    path_tolerance: 0.05                # m
    max_saturation_time: 0.25           # s
    cancel_stop_time: 0.3               # s, smooth stop on the line after a cancel
    feedback_rate: 50.0                 # Hz of action feedback (0 = every control cycle)
    diagnostics_rate: 2.0               # Hz
    timing_window: 5000                 # most timer cycles kept between two diagnostics for the loop figures
    period_error_threshold: 0.001       # s: timer periods this far off nominal are counted (diagnostics' totals)

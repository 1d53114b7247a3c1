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
    state_timeout: 0.1                  # s without a new joint state (at two checks in a row) -> zero torque, goal aborted
    default_duration: 2.0               # s, used when a goal's duration is 0
    default_settle: 1.0                 # s, used when a goal's settle_time is negative
    success_tolerance: 0.001            # m, largest final CMC error of a successful reach
    cancel_stop_time: 0.3               # s, smooth stop on the line after a cancel
    feedback_rate: 50.0                 # Hz of action feedback (0 = every control cycle)
    diagnostics_rate: 2.0               # Hz
    timing_window: 5000                 # most timer cycles kept between two diagnostics for the loop figures
    period_error_threshold: 0.001       # s: timer periods this far off nominal are counted (diagnostics' totals)

"""DLR-HIT-Hand II driver: cubic joint trajectories under joint-space PD torque control.

Pure modules (numpy only, no rclpy):

- :mod:`~dlr_hand_driver.structure`: the hand's joints, actuation, DIP-PIP coupling, fixed thumb, limits;
- :mod:`~dlr_hand_driver.trajectory`: the cubic time law through points (shared ``PolynomialTrajectory``);
- :mod:`~dlr_hand_driver.control`: saturated joint-space PD with per-joint gains;
- :mod:`~dlr_hand_driver.goal`: goal validation (limits, clamping, coupling, thumb);
- :mod:`~dlr_hand_driver.stall`: contact (stall) detection per finger;
- :mod:`~dlr_hand_driver.state`: joint-state reading, stream freshness, loop timing;
- :mod:`~dlr_hand_driver.controller`: the per-cycle state machine;
- :mod:`~dlr_hand_driver.settings`: building those from ``config/dlr_hand_driver.yaml``.

The ROS node is :mod:`~dlr_hand_driver.node` (console script ``dlr_hand_driver_node``).
"""

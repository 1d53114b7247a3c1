"""The reach-and-grasp trial executive: bringup, the paper's experiment, report, plots and MCAP recording."""

"""MIT-Manus arm driver: quintic straight-line reach under Cartesian PD torque control."""

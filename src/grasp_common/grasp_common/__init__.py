"""Shared pure building blocks of the reach-and-grasp suite (no rclpy here, except in ``ros``)."""

"""What a PlanGrasp client needs, and nothing more: the parameter file's name and the service's QoS.

Kept apart from the planner library so that a service call from the shell (``grasp-plan``)
imports neither numpy's optimizers nor the planner: rclpy is imported only when a QoS is made.
"""

from __future__ import annotations

from typing import Any

PARAMS_FILE = "planner.yaml"
"""The ROS parameter file of the node (the library's settings and the node's own) and of the CLI."""


def service_qos(depth: int) -> Any:
    """QoS of the PlanGrasp service and its clients: reliable, volatile, keep last ``depth``."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    if isinstance(depth, bool) or not isinstance(depth, int) or depth < 1:
        raise ValueError(f"the service QoS depth must be an integer >= 1, got {depth!r}")
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)

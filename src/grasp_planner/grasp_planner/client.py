"""What a PlanGrasp client needs, and nothing more: the parameter file's name and the service's QoS.

Kept apart from the planner library so that a service call from the shell (``grasp-plan``)
imports neither numpy's optimizers nor the planner: rclpy is imported only when a QoS is made.
"""

from __future__ import annotations

from typing import Any

PARAMS_FILE = "planner.yaml"
"""The ROS parameter file of the node (the library's settings and the node's own) and of the CLI."""


def service_qos(depth: int | None = None) -> Any:
    """QoS of the PlanGrasp service and its clients: reliable, volatile, keep last ``depth``
    (default: the documented ``service_qos_depth`` of config/planner.yaml, 2000), or keep all (0)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    if depth is None:
        from grasp_planner.service import default_parameters

        depth = int(default_parameters()["service_qos_depth"])
    if isinstance(depth, bool) or not isinstance(depth, int) or depth < 0:
        raise ValueError(f"the service QoS depth must be an integer >= 0 (0 = keep all), got {depth!r}")
    if depth == 0:
        return QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.VOLATILE)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)

"""ROS node of the grasp planner: the PlanGrasp service and RViz markers of the last plan.

Service ``~/plan_grasp`` (``grasp_interfaces/srv/PlanGrasp``; ``/grasp_planner/plan_grasp`` with
the default node name). Every option is a parameter declared from ``config/planner.yaml``: the
library's settings (hand and arm files, world frame, default finger set, alpha mode and bounds,
limit handling, solver) and the node's own (service and marker names, frame aliases, quaternion
tolerance, marker style). Parameters changed at run time are validated as a whole (the
hand and arm files are loaded): a bad value is refused with the reason and the old one kept.

Bad requests (non-finite numbers, radius <= 0 or too large, zero or non-unit quaternion, unknown
frame, empty or unknown finger, axis out of the palm plane, a CMC the arm cannot reach) are
answered with ``success`` false and a message; the node keeps serving. After each plan the
markers (:mod:`grasp_planner.markers`) are published on ``~/plan_markers`` (transient local),
right after the response has gone out (an executor task: no guard condition, which rclpy's
EventsExecutor does not support). Works on the Single- and MultiThreadedExecutor and the
EventsExecutor. All the logic lives in :mod:`grasp_planner.service`.

QoS: the service uses :func:`service_qos` (reliable, ``service_qos_depth``). Clients should too
(``grasp-plan`` does): with Fast DDS every client's response reader receives the responses to
every client of the service and the rmw drops the others', so among many concurrent clients one
that is slow to take its answers loses them when its history (the default depth 10) overflows.
"""

from __future__ import annotations

import sys
import traceback
from typing import Any

from grasp_common.config import ConfigError
from grasp_common.ros import LATCHED_QOS, declare_from_yaml, run_node
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from visualization_msgs.msg import MarkerArray

from grasp_interfaces.srv import PlanGrasp
from grasp_planner.client import service_qos
from grasp_planner.conversions import failure_response
from grasp_planner.markers import plan_markers
from grasp_planner.service import PARAMS_FILE, Handled, PlannerService, ServiceSettings
from grasp_planner.settings import NODE_NAME

READ_ONLY = ("service_name", "marker_topic", "service_qos_depth")


def _plain(value: Any) -> Any:
    """Parameter values as YAML gives them: arrays (``array.array``, tuples) become lists."""
    if isinstance(value, (str, bytes, bool, int, float)) or value is None:
        return value
    try:
        return list(value)
    except TypeError:
        return value


class GraspPlannerNode(Node):
    """The grasp planner node; see the module docstring. Keyword arguments go to ``Node``."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        params = {k: _plain(v) for k, v in declare_from_yaml(self, PARAMS_FILE, node_name=NODE_NAME,
                                                             read_only=READ_ONLY).items()}
        self._params = params
        self._service = PlannerService(ServiceSettings.from_parameters(params))
        self._pending: Handled | None = None
        self._marker_pub = self.create_publisher(MarkerArray, str(params["marker_topic"]), LATCHED_QOS)
        self._srv = self.create_service(PlanGrasp, str(params["service_name"]), self._on_plan,
                                        qos_profile=service_qos(params["service_qos_depth"]))
        self.add_on_set_parameters_callback(self._on_set_parameters)
        s = self._service.settings
        self.get_logger().info(
            f"grasp planner: serving {self.resolve_service_name(self._srv.srv_name)}, markers on "
            f"{self._marker_pub.topic_name}; frames "
            f"{', '.join(s.known_frames)}; default fingers {'+'.join(s.config.fingers)}, alpha {s.config.alpha_mode}")

    @property
    def service(self) -> PlannerService:
        """The planner currently serving (replaced when parameters change)."""
        return self._service

    def _on_plan(self, request: Any, response: Any) -> Any:
        try:
            handled = self._service.handle(request)
        except Exception as exc:  # a bug must not take the service down: answer and log it
            self.get_logger().error(f"internal error while planning: {traceback.format_exc()}")
            return failure_response(f"internal error in the planner: {type(exc).__name__}: {exc}")
        if handled.plan is not None:
            self._pending = handled
            executor = self.executor
            if executor is None:
                self._publish_markers()
            else:  # published once this response has gone out (a task runs at the next spin)
                executor.create_task(self._publish_markers)
        else:
            self.get_logger().debug(f"request refused: {handled.response.message}")
        return handled.response

    def _publish_markers(self) -> None:
        handled, self._pending = self._pending, None
        if handled is None or handled.plan is None or handled.request is None:
            return
        req = handled.request
        self._marker_pub.publish(plan_markers(
            handled.plan, req.frame_id, req.stamp, self._service.settings.markers,
            object_orientation_xyzw=req.orientation_xyzw, object_height=req.height,
            contacts=[((c.point.x, c.point.y, c.point.z), (c.normal.x, c.normal.y, c.normal.z))
                      for c in handled.response.contacts]))

    def _on_set_parameters(self, changes: list[Parameter]) -> SetParametersResult:
        merged = dict(self._params)
        for p in changes:
            if p.name in merged:
                merged[p.name] = _plain(p.value)
        if merged == self._params:
            return SetParametersResult(successful=True)
        try:
            service = PlannerService(ServiceSettings.from_parameters(merged))
        except (ConfigError, ValueError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self._params = merged
        self._service = service
        names = ", ".join(p.name for p in changes)
        self.get_logger().info(f"parameters changed ({names}): the next requests use them")
        return SetParametersResult(successful=True)


def main(args: list[str] | None = None) -> int:
    """Console script ``grasp_planner_node``."""
    return run_node(GraspPlannerNode, args, description=__doc__.splitlines()[0], params_file=PARAMS_FILE,
                    node_name=NODE_NAME)


if __name__ == "__main__":
    sys.exit(main())

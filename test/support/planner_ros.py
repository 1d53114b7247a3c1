"""Test helpers for the grasp planner node: a PlanGrasp client and a node run as a subprocess.

- :class:`PlanClient`: a client node with its own executor, driven by ``spin_once`` in the calling
  thread (so several clients can run in several threads while the server spins elsewhere).
- :class:`PlannerProcess`: ``grasp_planner_node`` started as a subprocess with this test process's
  ROS environment (conftest sets it in ``os.environ``), usable from module-scoped fixtures.
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from support.processes import NodeProcess, ros_environment

SERVICE = "/grasp_planner/plan_grasp"
MARKERS = "/grasp_planner/plan_markers"
ROOT = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent

CASE_A_CENTER = (-0.051, -0.257, 0.0)  # design note: the object centre of the reference cases
CASE_A_RADIUS = 0.0224


class PlanClient:
    """Calls ``PlanGrasp`` on ``service``; ``call`` spins this client's own executor until the answer."""

    def __init__(self, context: Any, service: str = SERVICE, name: str = "plan_client", depth: int = 0) -> None:
        from grasp_planner.node import service_qos
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node

        from grasp_interfaces.srv import PlanGrasp

        self.node = Node(name, context=context)
        # As grasp-plan: the documented QoS (keep all), or concurrent clients lose answers (node docstring).
        self.client = self.node.create_client(PlanGrasp, service, qos_profile=service_qos(depth))
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)

    def wait(self, timeout: float = 20.0) -> None:
        deadline = time.monotonic() + timeout
        while not self.client.service_is_ready():
            if time.monotonic() > deadline:
                raise TimeoutError(f"service {self.client.srv_name} not available after {timeout} s")
            time.sleep(0.02)

    def call(self, request: Any, timeout: float = 20.0, resend_after: float = 2.0) -> Any:
        from grasp_common.ros import call_with_resend

        response = call_with_resend(self.client, self.executor, request, timeout, resend_after)
        if response is None:
            raise TimeoutError(f"no answer from {self.client.srv_name} after {timeout} s")
        return response

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=2.0)
        self.node.destroy_node()


def run_cli(*args: str, timeout: float = 60.0) -> subprocess.CompletedProcess[str]:
    """Run ``grasp-plan`` with ``args`` in a subprocess with this process's ROS environment."""
    return subprocess.run([str(BIN / "grasp-plan"), *args], env=ros_environment(), cwd=str(ROOT),
                          capture_output=True, text=True, timeout=timeout)


class PlannerProcess(NodeProcess):
    """``grasp_planner_node`` in a subprocess (its output in ``log``); :meth:`stop` ends it (SIGINT first)."""

    def __init__(self, log: Path, *args: str) -> None:
        super().__init__([str(BIN / "grasp_planner_node"), *args], ros_environment(), log)

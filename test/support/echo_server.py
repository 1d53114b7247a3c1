"""A test server for every grasp_interfaces type: answers are derived from what it received.

Services answer ``fill(Response, seed_of(request))``; actions publish one feedback
``fill(Feedback, seed_of(goal))`` and succeed with ``fill(Result, seed_of(goal) + 1)``; messages on
``<prefix>/in/<Type>`` are republished unchanged on ``<prefix>/out/<Type>``. A client that computes
the same fills from what it sent proves that every field crossed both ways unchanged.
Run as a script for the cross-process tests: ``python test/support/echo_server.py [--ros-args ...]``.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from rclpy.action import ActionServer
from rclpy.node import Node

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from support.fill import fill, seed_of  # noqa: E402

SERVICES = ("PlanGrasp", "SetObject")
ACTIONS = ("Reach", "Grasp")
MESSAGES = ("FingerGrasp", "Contact", "ContactArray")


def types() -> tuple[dict[str, Any], dict[str, Any], dict[str, Any]]:
    import grasp_interfaces.action as a
    import grasp_interfaces.msg as m
    import grasp_interfaces.srv as s

    return ({n: getattr(s, n) for n in SERVICES}, {n: getattr(a, n) for n in ACTIONS},
            {n: getattr(m, n) for n in MESSAGES})


class EchoServer(Node):
    """Serves every interface of grasp_interfaces under ``/echo``."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("echo_server", **kwargs)
        srvs, acts, msgs = types()
        self._keep: list[Any] = []
        for name, t in srvs.items():
            self._keep.append(self.create_service(t, f"/echo/{name}", self._service(t)))
        for name, t in acts.items():
            self._keep.append(ActionServer(self, t, f"/echo/{name}", self._action(t)))
        for name, t in msgs.items():
            pub = self.create_publisher(t, f"/echo/out/{name}", 10)
            self._keep.append(pub)
            self._keep.append(self.create_subscription(t, f"/echo/in/{name}", pub.publish, 10))

    @staticmethod
    def _service(t: Any) -> Any:
        def handle(request: Any, response: Any) -> Any:
            return fill(t.Response, seed_of(request))
        return handle

    @staticmethod
    def _action(t: Any) -> Any:
        def execute(goal_handle: Any) -> Any:
            seed = seed_of(goal_handle.request)
            goal_handle.publish_feedback(fill(t.Feedback, seed))
            goal_handle.succeed()
            return fill(t.Result, seed + 1)
        return execute


def main(args: list[str] | None = None) -> int:
    from grasp_common.ros import run_node

    return run_node(EchoServer, args, description="Echo server for the interface round-trip tests.")


if __name__ == "__main__":
    sys.exit(main())

"""Pytest fixtures for a lab's own tests: the suite's nodes running in the test's process.

Load the plugin in the ``conftest.py`` at the top of your tests (or run ``pytest -p grasp_trial.testing``)::

    pytest_plugins = ["grasp_trial.testing"]

and use its fixtures::

    def test_case_a(sim_graph):
        plan = sim_graph.plan(radius=0.0224, position=(-0.051, -0.257, 0.0))
        assert plan.success
        assert sim_graph.reach(plan.cmc_pose.pose.position).success
        assert sim_graph.grasp(plan.joint_state).success

Fixtures:

- ``ros_domain`` (session): the ROS domain id of this test process. Loading the plugin keeps DDS on
  loopback and reserves a domain of the process's own (``grasp_common.isolation``), so that tests
  neither see nor disturb other graphs, and concurrent sessions do not share a domain.
- ``ros_context``: a fresh, initialized ``rclpy.Context`` on that domain, shut down afterwards.
- ``planner``: a :class:`Planner`: the ``grasp_planner`` node running in this process, and
  ``planner.plan(...)`` calling its ``PlanGrasp`` service.
- ``sim_graph``: a :class:`SimGraph`: the simulation backend, the planner and both drivers in this
  process (:class:`grasp_trial.bringup.Bringup`, lockstep, **not paused**: goals run at once),
  ready to take goals (every service and action server up, both drivers commanding); with
  ``plan``, ``reach`` and ``grasp`` helpers, and the action clients ``reach_client`` and
  ``grasp_client``.

Every call blocks the test's thread with a bounded wait and raises ``TimeoutError`` naming what
it waited for. The action clients are :class:`grasp_common.ros.ThreadSafeActionClient`: the test's
thread sends goals while the nodes spin in another (rclpy's own client can lose the response then).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator, Sequence
from typing import Any

import pytest

DEFAULT_TIMEOUT = 60.0
"""s: the longest any fixture or helper waits (generous: loaded machines)."""

_domain: dict[str, int] = {}


def pytest_configure(config: pytest.Config) -> None:
    """Loopback discovery and a reserved ROS domain for this process, before any node exists."""
    if "id" not in _domain:
        from grasp_common.isolation import isolate

        _domain["id"] = isolate()


@pytest.fixture(scope="session")
def ros_domain() -> int:
    """The ROS domain id of this test process (loopback discovery)."""
    return _domain["id"]


def context_on(domain: int) -> Iterator[Any]:
    """A fresh, initialized ``rclpy.Context`` on ``domain``, shut down afterwards (``ros_context``'s body,
    for fixtures of other scopes)."""
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    try:
        yield ctx
    finally:
        rclpy.try_shutdown(context=ctx)


@pytest.fixture
def ros_context(ros_domain: int) -> Iterator[Any]:
    """A fresh, initialized ``rclpy.Context`` on this process's domain, shut down afterwards."""
    yield from context_on(ros_domain)


def _wait(done: Any, what: str, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while not done():
        if time.monotonic() > deadline:
            raise TimeoutError(f"{what}: nothing after {timeout:.0f} s")
        time.sleep(0.01)


def _result(future: Any, what: str, timeout: float) -> Any:
    _wait(future.done, what, timeout)
    return future.result()


class _PlanCalls:
    """``plan(...)`` through a PlanGrasp client of ``node`` (spun elsewhere)."""

    def __init__(self, node: Any, service: str = "/grasp_planner/plan_grasp") -> None:
        from grasp_planner.node import service_qos

        from grasp_interfaces.srv import PlanGrasp

        self.node = node
        self.plan_client = node.create_client(PlanGrasp, service, qos_profile=service_qos(100))

    def plan(self, radius: float, position: Sequence[float], axis: Sequence[float] = (0.0, 0.0, 1.0), *,
             fingers: Sequence[str] = (), alpha_mode: str = "", height: float = 0.0,
             timeout: float = DEFAULT_TIMEOUT) -> Any:
        """Plan a grasp of a cylinder (world frame, m): the ``PlanGrasp`` response."""
        from grasp_planner.conversions import make_request

        _wait(self.plan_client.service_is_ready, f"service {self.plan_client.srv_name}", timeout)
        req = make_request(tuple(position), radius, axis=tuple(axis), alpha_mode=alpha_mode, fingers=list(fingers),
                           height=height)
        return _result(self.plan_client.call_async(req), f"an answer of {self.plan_client.srv_name}", timeout)


class Planner(_PlanCalls):
    """The ``grasp_planner`` node in this process (``node``), spun in a thread, and its client."""

    def __init__(self, context: Any) -> None:
        from grasp_common.ros import make_executor
        from grasp_planner.node import GraspPlannerNode
        from rclpy.node import Node

        self.server = GraspPlannerNode(context=context)
        super().__init__(Node("lab_test_planner_client", context=context))
        self._executor = make_executor("single", context)
        self._executor.add_node(self.server)
        self._executor.add_node(self.node)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop.is_set():
            self._executor.spin_once(timeout_sec=0.05)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=10.0)
        self._executor.shutdown(timeout_sec=2.0)
        self.node.destroy_node()
        self.server.destroy_node()


class SimGraph(_PlanCalls):
    """The simulated graph (``bringup``) and a client node (``node``) in its context; see the module docstring."""

    def __init__(self, bringup: Any, node: Any) -> None:
        from grasp_common.ros import ThreadSafeActionClient
        from sensor_msgs.msg import JointState

        from grasp_interfaces.action import Grasp, Reach

        super().__init__(node)
        self.bringup = bringup
        self.reach_client = ThreadSafeActionClient(node, Reach, "/manus_driver/reach")
        self.grasp_client = ThreadSafeActionClient(node, Grasp, "/dlr_hand_driver/grasp")
        self.seen: set[str] = set()
        self._subs = [node.create_subscription(JointState, t, lambda _m, t=t: self.seen.add(t), 10)
                      for t in ("/manus/joint_commands", "/dlr_hand/joint_commands")]

    def wait_ready(self, timeout: float = DEFAULT_TIMEOUT) -> None:
        """Until the planner's service and both action servers answer and both drivers command."""
        _wait(self.plan_client.service_is_ready, "the planner service", timeout)
        _wait(self.reach_client.server_is_ready, "the reach action server", timeout)
        _wait(self.grasp_client.server_is_ready, "the grasp action server", timeout)
        _wait(lambda: len(self.seen) == 2, "both drivers' joint commands", timeout)

    def run_goal(self, client: Any, goal: Any, timeout: float = DEFAULT_TIMEOUT) -> Any:
        """Send an action goal, wait for its result; the Result message (``success``, ``message``, ...)."""
        handle = _result(client.send_goal_async(goal), "the goal's acceptance", timeout)
        if not handle.accepted:
            raise RuntimeError("the goal was rejected")
        return _result(handle.get_result_async(), "the goal's result", timeout).result

    def reach(self, target: Any, duration: float = 0.0, settle_time: float = -1.0,
              timeout: float = DEFAULT_TIMEOUT) -> Any:
        """Move the hand's CMC to ``target`` (a Point or (x, y, z), world frame, m); the Reach result."""
        from grasp_interfaces.action import Reach

        x, y, z = (target.x, target.y, target.z) if hasattr(target, "x") else tuple(target)
        goal = Reach.Goal(duration=float(duration), settle_time=float(settle_time))
        goal.target.header.frame_id = "world"
        goal.target.point.x, goal.target.point.y, goal.target.point.z = float(x), float(y), float(z)
        return self.run_goal(self.reach_client, goal, timeout)

    def grasp(self, target: Any, duration: float = 0.0, clamp_to_limits: bool = False,
              timeout: float = DEFAULT_TIMEOUT) -> Any:
        """Close the hand to ``target`` (a JointState, e.g. a plan's ``joint_state``, or name -> rad); the Grasp result."""
        from grasp_interfaces.action import Grasp

        goal = Grasp.Goal(duration=float(duration), clamp_to_limits=bool(clamp_to_limits))
        if isinstance(target, dict):
            goal.target.name = list(target)
            goal.target.position = [float(v) for v in target.values()]
        else:
            goal.target.name = list(target.name)
            goal.target.position = [float(v) for v in target.position]
        return self.run_goal(self.grasp_client, goal, timeout)


@pytest.fixture
def planner(ros_context: Any) -> Iterator[Planner]:
    """The ``grasp_planner`` node running in this process, with ``plan(...)``."""
    p = Planner(ros_context)
    try:
        yield p
    finally:
        p.close()


@pytest.fixture
def sim_graph(ros_domain: int) -> Iterator[SimGraph]:
    """Backend, planner and both drivers in this process, lockstep, not paused, ready to take goals."""
    from rclpy.node import Node

    from grasp_trial.bringup import Bringup

    bringup = Bringup(mode="lockstep", paused=False)
    made: dict[str, SimGraph] = {}

    def client(ctx: Any) -> Any:  # its clients exist before the executor takes the node
        made["graph"] = SimGraph(bringup, Node("lab_test_client", context=ctx))
        return made["graph"].node

    try:
        bringup.start([client])
        made["graph"].wait_ready()
        yield made["graph"]
    finally:
        bringup.stop()

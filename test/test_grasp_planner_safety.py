"""The planner never loses a request, never calls a rotated hand reachable on the planar arm, and
never echoes more than 100 characters of any input.

The flood goes across processes: the node in a subprocess, 8 clients x 200 requests sent at once
with the documented QoS (:func:`grasp_planner.node.service_qos`), and ``grasp-plan`` calls in
between; every request is answered.
"""

from __future__ import annotations

import math
import subprocess
from typing import Any

import numpy as np
import pytest
from grasp_common.hand_model import load_hand
from grasp_common.ros import call_with_resend
from grasp_common.text import QUOTE_LIMIT
from grasp_planner.conversions import make_request
from grasp_planner.node import service_qos
from grasp_planner.reachability import hand_rotation
from grasp_planner.service import PlannerService
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from support.planner_ros import BIN, CASE_A_CENTER, CASE_A_RADIUS, ROOT, SERVICE, PlannerProcess
from support.processes import ros_environment
from support.waiting import wait_for

from grasp_interfaces.srv import PlanGrasp

HAND = load_hand()
SERVICE_LOCAL = PlannerService.from_defaults()


def orientation_matrix(q: Any) -> np.ndarray:
    x, y, z, w = q.x, q.y, q.z, q.w
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def test_the_issues_rotated_hand_is_out_of_reach() -> None:
    # grasp-plan --radius 0.0347 --position -0.051 -0.257 -0.03 --alpha free --fingers index,ring:
    # the rotation brings the CMC back to the arm's height, yet the planar arm cannot rotate the hand.
    resp = SERVICE_LOCAL.handle(make_request([-0.051, -0.257, -0.03], 0.0347, alpha_mode="free",
                                             fingers=["index", "ring"])).response
    assert abs(math.degrees(resp.alpha)) > 10.0
    assert not resp.reachable and not resp.success and resp.reach_margin < 0
    assert "rotated" in resp.message and "cannot rotate the hand" in resp.message
    # The same object with alpha fixed (the hand as the arm holds it) stays a plan the arm can reach
    # when its CMC is in reach: the rule is about the orientation, not the object.
    fixed = SERVICE_LOCAL.handle(make_request(CASE_A_CENTER, CASE_A_RADIUS, alpha_mode="fixed")).response
    assert fixed.success and fixed.reachable and hand_rotation(HAND.R_WH, orientation_matrix(
        fixed.cmc_pose.pose.orientation)) == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("radius", [0.016, 0.0224, 0.0347, 0.05])
def test_no_plan_with_a_rotated_hand_is_reachable(radius: float) -> None:
    tol = SERVICE_LOCAL.settings.hand_rotation_tolerance
    rotated_in_height = 0
    for z in np.linspace(-0.06, 0.03, 10):
        for fingers in (["index", "ring"], ["index", "middle", "ring", "little"], ["little"]):
            resp = SERVICE_LOCAL.handle(make_request([-0.051, -0.257, float(z)], radius, alpha_mode="free",
                                                     fingers=fingers)).response
            if not resp.joint_state.name:
                continue
            angle = hand_rotation(HAND.R_WH, orientation_matrix(resp.cmc_pose.pose.orientation))
            if resp.reachable:
                assert angle <= tol, f"reachable with the hand rotated {math.degrees(angle):.3f} deg"
            elif angle > tol and "CMC height" not in resp.message:
                rotated_in_height += 1                      # only the orientation keeps it out of reach
    assert rotated_in_height > 0, "no case where the CMC was in reach but the hand rotated: the test is blind"


LONG = "z" * 10_000


@pytest.mark.parametrize("fields", [
    {"frame_id": LONG},
    {"fingers": [LONG]},
    {"fingers": [LONG, LONG]},
    {"fingers": ["index"] * 3000},
    {"fingers": [f"finger{i}" for i in range(3000)]},
    {"fingers": ["index"] * 3000 + [""]},
    {"alpha_mode": LONG},
])
def test_refusals_quote_at_most_100_characters_of_any_input(fields: dict[str, Any]) -> None:
    resp = SERVICE_LOCAL.handle(make_request(CASE_A_CENTER, CASE_A_RADIUS, **fields)).response
    assert not resp.success
    assert "z" * (QUOTE_LIMIT + 1) not in resp.message
    assert "index', " * 20 not in resp.message              # a long list is cut too
    assert len(resp.message) < 4 * QUOTE_LIMIT, resp.message
    assert "more characters" in resp.message               # and says that it was cut


def test_radius_of_1e300_is_refused_in_a_short_message() -> None:
    resp = SERVICE_LOCAL.handle(make_request(CASE_A_CENTER, 1e300)).response
    assert not resp.success and "1e+300" in resp.message and len(resp.message) < 300


def test_eight_clients_of_200_requests_at_once_and_grasp_plan_lose_none(ros_context: Any, tmp_path: Any) -> None:
    server = PlannerProcess(tmp_path / "planner.log")
    executor = SingleThreadedExecutor(context=ros_context)
    nodes = [Node(f"flood_{i}", context=ros_context) for i in range(8)]
    try:
        clients = [n.create_client(PlanGrasp, SERVICE, qos_profile=service_qos()) for n in nodes]
        for n in nodes:
            executor.add_node(n)

        def ready() -> bool:
            executor.spin_once(timeout_sec=0.01)
            return all(c.service_is_ready() for c in clients)
        assert wait_for(ready, 60.0), "planner not discovered:\n" + server.output()
        # One answered call per client first, re-sent as the documented client does: until the server has
        # discovered a new client's response reader it drops the response (Fast DDS waits 100 ms; one of
        # 1,600 was lost so beside two CPU burners). The flood below tests the queues, not discovery.
        for c in clients:
            assert call_with_resend(c, executor, make_request(CASE_A_CENTER, 1.0), 120.0, 1.0) is not None, \
                server.output()
        cli = [subprocess.Popen([str(BIN / "grasp-plan"), "--radius", str(CASE_A_RADIUS), "--position",
                                 *map(str, CASE_A_CENTER), "--json", "--timeout", "240"], env=ros_environment(),
                                cwd=str(ROOT), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
               for _ in range(3)]
        # Requests refused at once (a radius too large to wrap): the transport's queueing is under test,
        # not the planner's speed (a plan with the quality analysis takes ~40 ms).
        futures = [c.call_async(make_request(CASE_A_CENTER, 1.0)) for c in clients for _ in range(200)]

        def all_answered() -> bool:
            executor.spin_once(timeout_sec=0.05)
            return all(f.done() for f in futures)
        answered = wait_for(all_answered, 240.0, interval=0.0)
        lost = sum(not f.done() for f in futures)
        assert answered, f"{lost} of {len(futures)} requests never answered"
        assert all("too large" in f.result().message for f in futures)
        for p in cli:
            out, _ = p.communicate(timeout=240)
            assert p.returncode == 0, out
            assert '"success": true' in out
        assert server.alive()
    finally:
        executor.shutdown(timeout_sec=2.0)
        for n in nodes:
            n.destroy_node()
        server.stop()

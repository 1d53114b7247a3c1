"""The grasp planner node in-process: service results, bad requests, parameters, markers, robustness."""

from __future__ import annotations

import math
import time
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
from grasp_common.arm_model import load_arm
from grasp_common.hand_model import JOINT_NAMES, LONG_FINGERS, load_hand
from grasp_common.ros import LATCHED_QOS
from grasp_planner.conversions import axis_of_quaternion, make_request, quaternion_from_axis
from grasp_planner.planner import max_radius, plan_grasp
from grasp_planner.settings import load_planner_config
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from support.planner_ros import CASE_A_CENTER, CASE_A_RADIUS, MARKERS, PlanClient

HAND = load_hand()
ARM = load_arm()
CFG = load_planner_config()


@pytest.fixture
def planner(ros_context: Any, spin: Any) -> Iterator[tuple[Any, PlanClient, Any]]:
    """The node spinning in a background thread and a client driven from the test's thread."""
    from grasp_planner.node import GraspPlannerNode

    node = GraspPlannerNode(context=ros_context)
    spinner = spin(node)
    client = PlanClient(ros_context)
    client.wait()
    try:
        yield node, client, spinner
    finally:
        client.close()


def request(position: Any = CASE_A_CENTER, radius: float = CASE_A_RADIUS, **kw: Any) -> Any:
    return make_request(position, radius, **kw)


def assert_matches_library(resp: Any, center: Any, axis: Any, radius: float, reachable: bool = True,
                           **kw: Any) -> None:
    """Every field of the response is the library's plan of the same object (to the last bit).

    ``axis`` goes through the request's quaternion as the service sees it (z axis of the quaternion).
    """
    ref = plan_grasp(HAND, center, axis_of_quaternion(quaternion_from_axis(axis)), radius, config=CFG, **kw)
    assert resp.success == reachable, resp.message
    p = resp.cmc_pose.pose.position
    assert [p.x, p.y, p.z] == ref.cmc_world.tolist()
    o = resp.cmc_pose.pose.orientation
    assert [o.x, o.y, o.z, o.w] == ref.orientation_xyzw.tolist()
    assert list(resp.joint_state.name) == list(JOINT_NAMES)
    assert list(resp.joint_state.position) == ref.joint_positions()
    assert (resp.alpha, resp.objective, resp.axis_distance, resp.palm_offset) == (
        ref.alpha, ref.objective, ref.d, ref.palm_offset)
    assert [f.finger for f in resp.fingers] == list(LONG_FINGERS)
    for f in resp.fingers:
        rf = ref.fingers[f.finger]
        assert (f.mcp, f.pip, f.dip, f.dip_geometric, f.tip_clearance, f.dist_mcp, f.dist_pip, f.dist_dip,
                f.in_objective) == (rf.mcp, rf.pip, rf.dip, rf.dip_geometric, rf.tip_clearance, rf.dist_mcp,
                                    rf.dist_pip, rf.dist_dip, rf.in_objective)
    assert list(resp.limit_violations) == ref.limit_violations
    assert list(resp.warnings)[:len(ref.warnings)] == ref.warnings
    assert (resp.iterations, resp.evaluations) == (ref.iterations, ref.evaluations)
    assert resp.limits_enforced == ref.limits_enforced
    assert resp.reachable == reachable and (resp.reach_margin >= 0) == reachable and resp.solve_time > 0
    if reachable:
        assert list(resp.warnings) == ref.warnings


def test_case_a_through_the_service_equals_the_library(planner: Any) -> None:
    node, client, _ = planner
    resp = client.call(request())
    assert_matches_library(resp, CASE_A_CENTER, (0.0, 0.0, 1.0), CASE_A_RADIUS)
    # The design note's reference numbers for case A (all four fingers, alpha fixed at 0).
    assert resp.axis_distance * 1000 == pytest.approx(108.70, abs=0.01)
    p = resp.cmc_pose.pose.position
    assert [p.x, p.y, p.z] == pytest.approx([-0.1059, -0.1483, -0.0100], abs=5e-5)
    assert resp.objective == pytest.approx(0.26710, abs=5e-6)
    deg = dict(zip(resp.joint_state.name, np.degrees(resp.joint_state.position), strict=True))
    assert [deg[f"{f}_mcp"] for f in LONG_FINGERS] == pytest.approx([44.4, 56.0, 50.5, 32.4], abs=0.051)
    assert [deg[f"{f}_pip"] for f in LONG_FINGERS] == pytest.approx([55.1, 52.7, 53.4, 50.0], abs=0.051)
    assert resp.cmc_pose.header.frame_id == "world" and "planned" in resp.message


def test_options_of_the_request(planner: Any) -> None:
    _, client, _ = planner
    # A tilted axis in the palm plane, Table I's finger set, an alias of the world frame.
    tilt = HAND.R_WH @ np.array([0.0, math.cos(0.2), math.sin(0.2)])
    resp = client.call(request(axis=tilt, fingers=["little"], frame_id="manus_base"))
    assert_matches_library(resp, CASE_A_CENTER, tilt, CASE_A_RADIUS, fingers=["little"])
    assert resp.cmc_pose.header.frame_id == "manus_base" and resp.alpha == pytest.approx(0.2, abs=1e-12)
    assert [f.in_objective for f in resp.fingers] == [False, False, False, True]
    # Alpha free rotates the hand about x_H: the planar arm cannot hold the CMC at its fixed height.
    free = client.call(request(axis=tilt, alpha_mode="free"))
    assert_matches_library(free, CASE_A_CENTER, tilt, CASE_A_RADIUS, reachable=False, alpha_mode="free")
    assert "height" in free.message and "out of reach by" in free.message and free.alpha != pytest.approx(0.2)
    stamped = request()
    stamped.object_pose.header.stamp.sec, stamped.object_pose.header.stamp.nanosec = 42, 7
    r = client.call(stamped)
    assert (r.cmc_pose.header.stamp.sec, r.cmc_pose.header.stamp.nanosec) == (42, 7)


def _req_with(**fields: Any) -> Any:
    req = request()
    pose = req.object_pose.pose
    for key, value in fields.items():
        if key == "position":
            pose.position.x, pose.position.y, pose.position.z = value
        elif key == "quaternion":
            pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w = value
        elif key == "frame":
            req.object_pose.header.frame_id = value
        else:
            setattr(req, key, value)
    return req


BAD_REQUESTS: list[tuple[str, dict[str, Any], list[str]]] = [
    ("position NaN", dict(position=(math.nan, -0.257, 0.0)), ["position", "finite"]),
    ("position inf", dict(position=(-0.051, math.inf, 0.0)), ["position", "finite"]),
    ("radius NaN", dict(radius=math.nan), ["radius", "finite"]),
    ("radius inf", dict(radius=math.inf), ["radius", "finite"]),
    ("radius zero", dict(radius=0.0), ["radius", "> 0"]),
    ("radius negative", dict(radius=-0.02), ["radius", "> 0"]),
    ("radius too large", dict(radius=0.2), ["radius", "too large"]),
    ("quaternion zero", dict(quaternion=(0.0, 0.0, 0.0, 0.0)), ["quaternion", "zero"]),
    ("quaternion not unit", dict(quaternion=(0.0, 0.0, 0.0, 2.0)), ["not a unit quaternion"]),
    ("quaternion NaN", dict(quaternion=(0.0, math.nan, 0.0, 1.0)), ["quaternion", "finite"]),
    ("unknown frame", dict(frame="base_link"), ["unknown frame 'base_link'", "'world'", "'manus_base'"]),
    ("empty finger", dict(fingers=[""]), ["empty finger name"]),
    ("empty finger in a list", dict(fingers=["index", "", "ring"]), ["empty finger name"]),
    ("unknown finger", dict(fingers=["thumb"]), ["unknown finger", "'thumb'"]),
    ("repeated finger", dict(fingers=["ring", "ring"]), ["repeated finger"]),
    ("unknown alpha mode", dict(alpha_mode="sideways"), ["alpha_mode", "'sideways'"]),
    ("axis out of the palm plane", dict(quaternion=(0.0, math.sqrt(0.5), 0.0, math.sqrt(0.5))), ["palm plane"]),
    ("height NaN", dict(height=math.nan), ["height"]),
    ("height negative", dict(height=-0.1), ["height"]),
]


def test_bad_requests_get_success_false_and_a_message(planner: Any) -> None:
    node, client, spinner = planner
    for what, fields, phrases in BAD_REQUESTS:
        resp = client.call(_req_with(**fields))
        assert not resp.success, what
        for phrase in phrases:
            assert phrase in resp.message, (what, resp.message)
        assert len(resp.joint_state.name) == 0 and not resp.reachable, what
    assert_matches_library(client.call(request()), CASE_A_CENTER, (0.0, 0.0, 1.0), CASE_A_RADIUS)
    assert spinner.error is None


def test_too_large_radius_names_the_largest(planner: Any) -> None:
    _, client, _ = planner
    rmax = max_radius(HAND)
    assert client.call(request(position=(0.0, -0.257, 0.0), radius=rmax * 0.999)).success
    resp = client.call(request(position=(0.0, -0.257, 0.0), radius=rmax * 1.001))
    assert not resp.success and f"{rmax:.4f}" in resp.message


def test_unreachable_objects_say_by_how_much(planner: Any) -> None:
    _, client, _ = planner
    far = (-0.6, -0.257, 0.0)
    resp = client.call(request(position=far))
    ref = plan_grasp(HAND, far, (0.0, 0.0, 1.0), CASE_A_RADIUS, config=CFG)
    out = -float(ARM.workspace_margin(ARM.cmc_to_ee(ref.cmc_world)))
    assert out > 0.3
    assert not resp.success and not resp.reachable
    assert resp.reach_margin == pytest.approx(-out, abs=1e-12)
    assert f"out of reach by {out * 1000:.1f} mm" in resp.message
    # The plan itself is still given (where the hand would have to be).
    p = resp.cmc_pose.pose.position
    assert [p.x, p.y, p.z] == ref.cmc_world.tolist() and len(resp.joint_state.position) == 20
    # The planar arm holds the CMC at a fixed height: an object 20 mm too high is 15 mm out of reach.
    high = client.call(request(position=(CASE_A_CENTER[0], CASE_A_CENTER[1], 0.02)))
    assert not high.success and not high.reachable
    assert high.reach_margin == pytest.approx(-(0.02 - ARM.height_tolerance), abs=1e-12)
    assert "out of reach by 15.0 mm" in high.message and "height" in high.message


def test_parameters_are_validated_at_run_time(planner: Any) -> None:
    from rclpy.parameter import Parameter

    node, client, _ = planner
    bad = [
        Parameter("alpha_mode", Parameter.Type.STRING, "sideways"),
        Parameter("fingers", Parameter.Type.STRING_ARRAY, ["thumb"]),
        Parameter("alpha_bounds_deg", Parameter.Type.DOUBLE_ARRAY, [10.0, -10.0]),
        Parameter("hand_file", Parameter.Type.STRING, "no_such_hand.yaml"),
        Parameter("world_frame", Parameter.Type.STRING, ""),
        Parameter("quaternion_tolerance", Parameter.Type.DOUBLE, -1.0),
        Parameter("markers.object_color", Parameter.Type.DOUBLE_ARRAY, [1.0, 0.0, 0.0]),
        Parameter("alpha_mode", Parameter.Type.DOUBLE, 1.0),  # wrong type
        Parameter("service_name", Parameter.Type.STRING, "/elsewhere"),  # read-only
    ]
    for param in bad:
        old = node.get_parameter(param.name).value
        result = node.set_parameters([param])[0]
        assert not result.successful and result.reason, param.name
        assert node.get_parameter(param.name).value == old, param.name
    reasons = [node.set_parameters([p])[0].reason for p in bad[:4]]
    assert "alpha_mode" in reasons[0] and "fingers" in reasons[1] and "alpha_bounds_deg" in reasons[2]
    assert "no_such_hand.yaml" in reasons[3]
    assert_matches_library(client.call(request()), CASE_A_CENTER, (0.0, 0.0, 1.0), CASE_A_RADIUS)

    # Good values take effect for the next request: Table I's finger set (design note: d = 94.59 mm).
    assert node.set_parameters([Parameter("fingers", Parameter.Type.STRING_ARRAY, ["little"])])[0].successful
    resp = client.call(request())
    assert resp.axis_distance * 1000 == pytest.approx(94.59, abs=0.01)
    assert node.set_parameters([Parameter("refuse_unreachable", Parameter.Type.BOOL, False)])[0].successful
    free = client.call(request(alpha_mode="free"))
    assert free.success and not free.reachable and free.reach_margin < 0
    assert any("cannot reach" in w for w in free.warnings)
    assert node.set_parameters([Parameter("world_frame", Parameter.Type.STRING, "manus")])[0].successful
    assert client.call(request(frame_id="manus")).success
    assert "'manus'" in client.call(request(frame_id="world")).message


def test_markers_show_the_plan(planner: Any) -> None:
    from visualization_msgs.msg import Marker

    node, client, _ = planner
    tilt = HAND.R_WH @ np.array([0.0, math.cos(0.15), math.sin(0.15)])
    req = request(position=(-0.04, -0.25, 0.001), radius=0.02, axis=tilt, height=0.1)
    resp = client.call(req)
    assert resp.success, resp.message
    received = _latched_markers(node.context)
    assert received, "no markers on ~/plan_markers"
    markers = received[-1].markers
    assert markers[0].action == Marker.DELETEALL
    by_ns: dict[str, list[Any]] = {}
    for m in markers[1:]:
        by_ns.setdefault(m.ns, []).append(m)
        assert m.header.frame_id == "world"
    (cyl,) = by_ns["object"]
    assert cyl.type == Marker.CYLINDER
    pq = req.object_pose.pose
    assert (cyl.pose.position.x, cyl.pose.position.y, cyl.pose.position.z) == (
        pq.position.x, pq.position.y, pq.position.z)
    assert [cyl.pose.orientation.x, cyl.pose.orientation.y, cyl.pose.orientation.z, cyl.pose.orientation.w] == \
        pytest.approx([pq.orientation.x, pq.orientation.y, pq.orientation.z, pq.orientation.w], abs=1e-15)
    assert (cyl.scale.x, cyl.scale.y, cyl.scale.z) == pytest.approx((0.04, 0.04, 0.1))
    (cmc,) = by_ns["cmc"]
    p = resp.cmc_pose.pose.position
    assert (cmc.pose.position.x, cmc.pose.position.y, cmc.pose.position.z) == (p.x, p.y, p.z)
    assert len(by_ns["links"]) == 4 and len(by_ns["joints"]) == 4
    ref = plan_grasp(HAND, (-0.04, -0.25, 0.001), axis_of_quaternion(quaternion_from_axis(tilt)), 0.02, config=CFG)
    for m in by_ns["joints"]:
        pts = np.array([[q.x, q.y, q.z] for q in m.points])
        assert pts == pytest.approx(ref.fingers[LONG_FINGERS[m.id]].points_world, abs=1e-15)
    assert all(len(m.points) == 6 for m in by_ns["links"])


def _latched_markers(context: Any, timeout: float = 10.0) -> list[Any]:
    """Subscribe to the markers topic (joining late: transient local) and return what arrived."""
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from visualization_msgs.msg import MarkerArray

    received: list[Any] = []
    listener = Node("marker_listener", context=context)
    listener.create_subscription(MarkerArray, MARKERS, received.append, LATCHED_QOS)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(listener)
    try:
        deadline = time.monotonic() + timeout
        while not received and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
    finally:
        executor.shutdown()
        listener.destroy_node()
    return received


@pytest.mark.parametrize("executor", ["multi", "events"])
def test_node_on_other_executors(ros_context: Any, spin: Any, executor: str) -> None:
    from grasp_planner.node import GraspPlannerNode
    from rclpy.executors import MultiThreadedExecutor
    from rclpy.experimental import EventsExecutor

    cls = MultiThreadedExecutor if executor == "multi" else EventsExecutor
    spin(GraspPlannerNode(context=ros_context), executor_cls=cls)
    client = PlanClient(ros_context)
    try:
        client.wait()
        assert_matches_library(client.call(request()), CASE_A_CENTER, (0.0, 0.0, 1.0), CASE_A_RADIUS)
        assert not client.call(request(radius=-1.0)).success
    finally:
        client.close()
    markers = _latched_markers(ros_context)
    assert markers and markers[-1].markers[1].ns == "object"


# -- robustness: 1,000 random requests -----------------------------------------------------------
floats = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.floats(-0.4, 0.4),
                   st.sampled_from([0.0, -0.0, math.nan, math.inf, -math.inf]))
unit_quaternions = st.tuples(*[st.floats(-1, 1)] * 4).filter(lambda q: sum(v * v for v in q) > 1e-6).map(
    lambda q: tuple(v / math.sqrt(sum(c * c for c in q)) for v in q))
names = st.text(alphabet=st.characters(min_codepoint=32, max_codepoint=126), max_size=12)
garbage_requests = st.fixed_dictionaries({
    "position": st.tuples(floats, floats, floats),
    "quaternion": st.one_of(st.tuples(floats, floats, floats, floats), unit_quaternions),
    "radius": floats,
    "height": floats,
    "frame": st.one_of(st.sampled_from(["", "world", "manus_base"]), names),
    "alpha_mode": st.one_of(st.sampled_from(["", "fixed", "free"]), names),
    "fingers": st.lists(st.one_of(st.sampled_from(LONG_FINGERS + ("thumb", "")), names), max_size=5),
})
# Mostly plannable: inside the arm's reach, upright or tilted in the palm plane, valid options.
in_palm_plane = st.floats(-0.5, 0.5).map(lambda a: (math.sin(a / 2), 0.0, 0.0, math.cos(a / 2)))
plausible_requests = st.fixed_dictionaries({
    "position": st.tuples(st.floats(-0.08, 0.15), st.floats(-0.35, -0.1), st.floats(-0.004, 0.004)),
    "quaternion": st.one_of(st.just((0.0, 0.0, 0.0, 1.0)), in_palm_plane),
    "radius": st.floats(0.008, 0.05),
    "height": st.floats(0.0, 0.3),
    "frame": st.sampled_from(["", "world", "manus_base"]),
    "alpha_mode": st.sampled_from(["", "fixed", "fixed", "free"]),
    "fingers": st.lists(st.sampled_from(LONG_FINGERS), max_size=4, unique=True),
})
random_requests = st.one_of(garbage_requests, plausible_requests)


def test_random_requests_never_break_the_node(planner: Any) -> None:
    node, client, spinner = planner
    outcomes = {"ok": 0, "refused": 0}

    @settings(max_examples=400, deadline=None, database=None, derandomize=True,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
    @given(random_requests)
    def one(fields: dict[str, Any]) -> None:
        req = _req_with(**fields)
        resp = client.call(req, timeout=20.0)
        if resp.success:
            outcomes["ok"] += 1
            assert resp.reachable and resp.reach_margin >= 0.0
        else:
            outcomes["refused"] += 1
            assert resp.message
        if len(resp.joint_state.name):  # a plan (also when out of reach): the library's for this object
            q = req.object_pose.pose.orientation
            ref = plan_grasp(HAND, fields["position"], axis_of_quaternion([q.x, q.y, q.z, q.w]), req.radius,
                             config=CFG, alpha_mode=req.alpha_mode or None, fingers=list(req.fingers) or None)
            p = resp.cmc_pose.pose.position
            assert [p.x, p.y, p.z] == ref.cmc_world.tolist() and resp.objective == ref.objective
            assert list(resp.joint_state.position) == ref.joint_positions()

    one()
    assert sum(outcomes.values()) >= 400 and outcomes["ok"] > 50 and outcomes["refused"] > 100, outcomes
    assert_matches_library(client.call(request()), CASE_A_CENTER, (0.0, 0.0, 1.0), CASE_A_RADIUS)
    assert spinner.error is None and spinner.thread.is_alive()

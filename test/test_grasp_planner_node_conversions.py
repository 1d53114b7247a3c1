"""The node's pure parts without ROS: message conversions, reachability, markers, service logic."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from typing import Any

import numpy as np
import pytest
from grasp_common.arm_model import load_arm
from grasp_common.config import ConfigError
from grasp_common.geometry import matrix_from_quat
from grasp_common.hand_model import JOINT_NAMES, LONG_FINGERS, load_hand
from grasp_planner.conversions import (
    RequestError,
    axis_of_quaternion,
    failure_response,
    make_request,
    parse_request,
    quaternion_from_axis,
    reach_of,
    response_to_dict,
)
from grasp_planner.markers import MarkerStyle, plan_markers
from grasp_planner.planner import plan_grasp
from grasp_planner.service import PlannerService, ServiceSettings, default_parameters
from grasp_planner.settings import load_planner_config
from hypothesis import given, settings
from hypothesis import strategies as st

from grasp_interfaces.srv import PlanGrasp

HAND = load_hand()
ARM = load_arm()
CFG = load_planner_config()
CENTER = (-0.051, -0.257, 0.0)
FRAMES = ("world", "manus_base")


def test_pure_modules_do_not_import_rclpy() -> None:
    code = ("import sys, grasp_planner.conversions, grasp_planner.markers, grasp_planner.service, "
            "grasp_planner.cli; print('rclpy' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


axes = st.tuples(*[st.floats(-1, 1)] * 3).filter(lambda v: math.sqrt(sum(c * c for c in v)) > 1e-3)


@settings(max_examples=300, deadline=None)
@given(axes)
def test_quaternion_from_axis_turns_z_onto_the_axis(axis: tuple[float, float, float]) -> None:
    q = quaternion_from_axis(axis)
    u = np.array(axis) / np.linalg.norm(axis)
    assert np.linalg.norm(q) == pytest.approx(1.0, abs=1e-15)
    assert axis_of_quaternion(q) == pytest.approx(u, abs=1e-12)
    assert matrix_from_quat(q) @ np.array([0.0, 0.0, 1.0]) == pytest.approx(u, abs=1e-12)


def test_quaternion_from_axis_edge_cases() -> None:
    assert quaternion_from_axis((0, 0, 5)).tolist() == [0.0, 0.0, 0.0, 1.0]
    assert axis_of_quaternion(quaternion_from_axis((0, 0, -1))) == pytest.approx([0, 0, -1])
    for bad in ((0, 0, 0), (math.nan, 0, 1), (math.inf, 0, 0)):
        with pytest.raises(ValueError, match="axis"):
            quaternion_from_axis(bad)


def test_parse_request() -> None:
    req = make_request(CENTER, 0.02, axis=(0, 0, 2), alpha_mode="free", fingers=["ring", "index"], height=0.1)
    req.object_pose.header.stamp.sec = 3
    p = parse_request(req, "world", FRAMES, 1e-6)
    assert p.center.tolist() == list(CENTER) and p.axis == pytest.approx([0, 0, 1])
    assert (p.radius, p.height, p.alpha_mode, p.fingers, p.frame_id, p.stamp.sec) == (
        0.02, 0.1, "free", ("ring", "index"), "world", 3)
    defaults = parse_request(make_request(CENTER, 0.02), "world", FRAMES, 1e-6)
    assert defaults.alpha_mode is None and defaults.fingers is None and defaults.frame_id == "world"
    assert parse_request(make_request(CENTER, 0.02, frame_id="manus_base"), "world", FRAMES, 1e-6).frame_id == \
        "manus_base"
    # Slightly off unit (within the tolerance) is accepted and normalized.
    req = make_request(CENTER, 0.02)
    req.object_pose.pose.orientation.w = 1.0 + 5e-7
    assert np.linalg.norm(parse_request(req, "world", FRAMES, 1e-6).orientation_xyzw) == pytest.approx(1.0)
    req.object_pose.pose.orientation.w = 1.0 + 5e-6
    with pytest.raises(RequestError, match="not a unit quaternion"):
        parse_request(req, "world", FRAMES, 1e-6)
    with pytest.raises(RequestError, match="knows 'world', 'manus_base'"):
        parse_request(make_request(CENTER, 0.02, frame_id="map"), "world", FRAMES, 1e-6)


def test_reach_margin_sign_matches_the_arm_model() -> None:
    inside = ARM.start_cmc
    r = reach_of(ARM, inside)
    assert r.reachable and r.problem is None
    assert r.margin == pytest.approx(float(ARM.workspace_margin(ARM.start_point)))
    out = inside + np.array([0.0, 0.5, 0.0])
    r = reach_of(ARM, out)
    assert not r.reachable and r.problem is not None
    assert r.margin == pytest.approx(float(ARM.workspace_margin(ARM.cmc_to_ee(out))))
    high = inside + np.array([0.0, 0.0, ARM.height_tolerance + 0.003])
    r = reach_of(ARM, high)
    assert not r.reachable and r.margin == pytest.approx(-0.003) and "height" in str(r.problem)
    for dz in np.linspace(-0.02, 0.02, 41):
        for dy in np.linspace(-0.6, 0.6, 13):
            cmc = inside + np.array([0.0, dy, dz])
            r = reach_of(ARM, cmc)
            assert r.reachable == (r.margin >= 0) == (ARM.cmc_problem(cmc) is None)
            assert r.problem == ARM.cmc_problem(cmc)


def test_response_dict_has_every_documented_key() -> None:
    plan = plan_grasp(HAND, CENTER, (0, 0, 1), 0.0224, config=CFG)
    resp = PlannerService.from_defaults().handle(make_request(CENTER, 0.0224)).response
    d = response_to_dict(resp)
    for key in ("success", "message", "cmc_m", "hand_orientation_xyzw", "alpha_rad", "objective_m", "joints",
                "fingers", "limit_violations", "reachable", "iterations", "evaluations", "solve_time_s"):
        assert key in d
    assert d["success"] and d["reachable"] and d["cmc_m"] == plan.cmc_world.tolist()
    assert list(d["joints"]) == list(JOINT_NAMES) and list(d["fingers"]) == list(LONG_FINGERS)
    assert d["fingers"]["ring"]["tip_clearance_m"] == plan.fingers["ring"].tip_clearance
    assert d["fingers"]["ring"]["dip_geometric_rad"] == plan.fingers["ring"].dip_geometric
    assert d["objective_m"] == plan.objective and d["alpha_rad"] == 0.0
    assert json.loads(json.dumps(d)) == d
    empty = response_to_dict(failure_response("nope"))
    assert empty["success"] is False and empty["message"] == "nope"
    assert empty["cmc_m"] is None and empty["joints"] == {} and empty["solve_time_s"] is None
    nan = PlanGrasp.Response(success=True)
    nan.joint_state.name = ["x"]
    nan.joint_state.position = [math.nan]
    assert "NaN" not in json.dumps(response_to_dict(nan))


def test_service_settings_validate() -> None:
    params = default_parameters()
    s = ServiceSettings.from_parameters(params)
    assert s.known_frames == ("world", "manus_base") and s.refuse_unreachable is True
    for key, value, phrase in [
        ("frame_aliases", "manus_base", "frame_aliases"),
        ("frame_aliases", ["world2", "world2"], "repeats"),
        ("quaternion_tolerance", 0.0, "quaternion_tolerance"),
        ("refuse_unreachable", "yes", "refuse_unreachable"),
        ("world_frame", " world", "world_frame"),
        ("arm_file", "no_such_arm.yaml", "no_such_arm.yaml"),
        ("markers.link_width", 0.0, "markers.link_width"),
        ("markers.cmc_color", [1.0, 0.0, 0.0, 2.0], "markers.cmc_color"),
    ]:
        with pytest.raises(ConfigError, match=phrase):
            ServiceSettings.from_parameters({**params, key: value})


def test_markers_of_a_plan() -> None:
    from visualization_msgs.msg import Marker

    style = MarkerStyle.from_parameters(default_parameters())
    plan = plan_grasp(HAND, CENTER, (0, 0, 1), 0.03, config=CFG)
    req = make_request(CENTER, 0.03)
    arr: Any = plan_markers(plan, "world", req.object_pose.header.stamp, style)
    kinds = [(m.ns, m.id, m.type) for m in arr.markers[1:]]
    assert arr.markers[0].action == Marker.DELETEALL
    assert kinds == [("object", 0, Marker.CYLINDER)] + [
        (ns, k, t) for k in range(4) for ns, t in (("links", Marker.LINE_LIST), ("joints", Marker.SPHERE_LIST))
    ] + [("cmc", 0, Marker.SPHERE)]
    cyl = arr.markers[1]
    assert cyl.scale.z == style.default_object_height and cyl.scale.x == pytest.approx(0.06)
    assert [cyl.pose.orientation.x, cyl.pose.orientation.y, cyl.pose.orientation.z, cyl.pose.orientation.w] == \
        [0.0, 0.0, 0.0, 1.0]
    links = arr.markers[2]
    pts = plan.fingers["index"].points_world
    assert [[p.x, p.y, p.z] for p in links.points] == [pts[i].tolist() for i in (0, 1, 1, 2, 2, 3)]
    assert arr.markers[-1].pose.position.x == plan.cmc_world[0]
    tall: Any = plan_markers(plan, "world", req.object_pose.header.stamp, style, object_height=0.2)
    assert tall.markers[1].scale.z == 0.2

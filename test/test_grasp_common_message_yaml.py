"""Messages <-> YAML as ros2cli reads and prints them (``grasp_common.message_yaml``, no ROS graph)."""

from __future__ import annotations

import math

import pytest
import yaml
from grasp_common.message_yaml import (
    MessageValueError,
    field_of,
    import_type,
    message_from_yaml,
    parse_values,
    to_dict,
    to_yaml,
    type_name,
)
from support.fill import canonical, fill

README_REQUEST = ("{object_pose: {header: {frame_id: world}, pose: {position: {x: -0.051, y: -0.257, z: 0.0}, "
                  "orientation: {x: 0.0, y: 0.0, z: 0.0, w: 1.0}}}, radius: 0.0224, alpha_mode: fixed, "
                  "fingers: [index, middle, ring, little]}")


def test_types_by_name() -> None:
    from sensor_msgs.msg import JointState

    from grasp_interfaces.action import Reach
    from grasp_interfaces.srv import PlanGrasp

    assert import_type("grasp_interfaces/srv/PlanGrasp") is PlanGrasp
    assert import_type("grasp_interfaces/action/Reach", "action") is Reach
    assert import_type("sensor_msgs/msg/JointState") is JointState
    assert import_type("sensor_msgs/JointState") is JointState  # ros2cli's short form
    assert type_name(PlanGrasp.Request) == "grasp_interfaces/srv/PlanGrasp_Request"
    assert type_name(JointState()) == "sensor_msgs/msg/JointState"
    for bad, words in (("nope_msgs/msg/X", "no package 'nope_msgs'"), ("std_msgs/msg/Nope", "has no msg 'Nope'"),
                       ("std_msgs", "not a type name"), ("std_msgs/foo/String", "not a type name"),
                       ("a/b/c/d", "not a type name")):
        with pytest.raises(MessageValueError, match=words):
            import_type(bad)
    with pytest.raises(MessageValueError, match="is a srv type, expected a msg type"):
        import_type("grasp_interfaces/srv/PlanGrasp", "msg")


def test_the_readme_request() -> None:
    from grasp_interfaces.srv import PlanGrasp

    req = message_from_yaml(PlanGrasp.Request, README_REQUEST)
    assert req.object_pose.header.frame_id == "world"
    p, q = req.object_pose.pose.position, req.object_pose.pose.orientation
    assert (p.x, p.y, p.z, q.x, q.y, q.z, q.w) == (-0.051, -0.257, 0.0, 0.0, 0.0, 0.0, 1.0)
    assert req.radius == 0.0224 and req.height == 0.0 and req.alpha_mode == "fixed"
    assert list(req.fingers) == ["index", "middle", "ring", "little"]
    assert message_from_yaml(PlanGrasp.Request, "{radius: 1}").radius == 1.0  # an integer for a float, as ros2
    assert message_from_yaml(PlanGrasp.Request, "") == PlanGrasp.Request()


@pytest.mark.parametrize("text, words", [
    ("{radiu: 1.0}", "has no field 'radiu'"),
    ("{object_pose: {pose: {positon: {x: 1}}}}", "has no field 'object_pose.pose.positon'"),
    ("{radius: abc}", "field 'radius': expected a number"),
    ("{radius: true}", "field 'radius': expected a number"),
    ("{alpha_mode: 3}", "field 'alpha_mode': expected a string"),
    ("{fingers: index}", "field 'fingers': expected a list"),
    ("{fingers: [index, 2]}", r"field 'fingers\[1\]': expected a string"),
    ("{object_pose: 5}", "field 'object_pose': expected a mapping"),
    ("{object_pose: {header: {stamp: {sec: 1.5}}}}", "field 'object_pose.header.stamp.sec': expected an integer"),
    ("{object_pose: {header: {stamp: {sec: 99999999999}}}}", "field 'object_pose.header.stamp.sec'"),
    ("[1, 2]", "expected a YAML mapping"),
    ("{radius: [", "not valid YAML"),
])
def test_yaml_that_does_not_fit_is_one_line_naming_the_field(text: str, words: str) -> None:
    from grasp_interfaces.srv import PlanGrasp

    with pytest.raises(MessageValueError, match=words) as info:
        message_from_yaml(PlanGrasp.Request, text)
    assert "\n" not in str(info.value)


def test_sequences_of_messages_and_fixed_arrays() -> None:
    from geometry_msgs.msg import PoseWithCovariance
    from visualization_msgs.msg import MarkerArray

    ma = message_from_yaml(MarkerArray, "{markers: [{ns: a, id: 1, points: [{x: 1.0}, {y: 2}]}, {ns: b}]}")
    assert [m.ns for m in ma.markers] == ["a", "b"] and ma.markers[0].points[1].y == 2.0
    with pytest.raises(MessageValueError, match=r"field 'markers\[0\]': expected a mapping"):
        message_from_yaml(MarkerArray, "{markers: [1]}")
    cov = message_from_yaml(PoseWithCovariance, "{covariance: [" + ", ".join(["0.5"] * 36) + "]}")
    assert list(cov.covariance) == [0.5] * 36
    with pytest.raises(MessageValueError, match="field 'covariance'"):
        message_from_yaml(PoseWithCovariance, "{covariance: [1.0, 2.0]}")  # a fixed array of 36


@pytest.mark.parametrize("type_", ["grasp_interfaces/srv/PlanGrasp", "grasp_interfaces/action/Reach",
                                   "grasp_interfaces/msg/ContactArray", "sensor_msgs/msg/JointState",
                                   "visualization_msgs/msg/MarkerArray"])
def test_printed_yaml_reads_back_to_the_same_message(type_: str) -> None:
    cls = import_type(type_)
    parts = [cls.Request, cls.Response] if hasattr(cls, "Request") else (
        [cls.Goal, cls.Result, cls.Feedback] if hasattr(cls, "Goal") else [cls])
    for part in parts:
        msg = fill(part, 7)
        text = to_yaml(msg)
        assert yaml.safe_load(text) == to_dict(msg)
        assert canonical(message_from_yaml(part, text)) == canonical(msg)


def test_block_layout_and_fields() -> None:
    from sensor_msgs.msg import JointState

    msg = JointState(name=["a", "b"], position=[0.5, math.inf])
    msg.header.frame_id = "world"
    text = to_yaml(msg)
    assert text.startswith("header:\n  stamp:\n    sec: 0\n    nanosec: 0\n  frame_id: world\nname:\n- a\n- b\n")
    assert "position:\n- 0.5\n- .inf\n" in text
    assert field_of(msg, "header.frame_id") == "world" and list(field_of(msg, "position")) == [0.5, math.inf]
    with pytest.raises(MessageValueError, match="has no field 'header.nope'"):
        field_of(msg, "header.nope")
    assert parse_values(None) == {} and parse_values("  ") == {}

"""``ros2w``, verb by verb, against real nodes in other processes on loopback.

The graph: ``grasp_planner_node`` (a service, latched markers, parameters), the echo server of the
interface tests (actions with feedback) and, in this process, a JointState stream at 50 Hz.
"""

from __future__ import annotations

import math
import re
import shlex
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import yaml
from grasp_common.message_yaml import message_from_yaml, to_dict
from grasp_common.ros2w import main as ros2w_main
from grasp_planner.conversions import make_request
from support.fill import fill, seed_of
from support.planner_ros import CASE_A_CENTER, CASE_A_RADIUS, PlanClient, PlannerProcess
from support.processes import NodeProcess, ros_environment, run_main
from support.waiting import wait_for

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
STREAM = "/ros2w_test/joints"
LONG = 60.0  # s: generous bounds for every wait on a loaded machine


def ros2w(*args: str, timeout: float = 120.0) -> subprocess.CompletedProcess[str]:
    """The console script in a subprocess, as a user runs it."""
    return subprocess.run([str(BIN / "ros2w"), *args], env=ros_environment(), cwd=str(ROOT), capture_output=True,
                          text=True, timeout=timeout)


def run(*args: str) -> subprocess.CompletedProcess[str]:
    """``ros2w.main`` in this process (no interpreter start-up: the same code, a faster test)."""
    return run_main(ros2w_main, "ros2w", args)


def ok(*args: str) -> str:
    res = run(*args)
    assert res.returncode == 0, f"ros2w {' '.join(args)} -> {res.returncode}\n{res.stdout}\n{res.stderr}"
    return res.stdout


def failed(*args: str, code: int = 1) -> str:
    """Run a failing command; return its one-line error."""
    res = run(*args)
    assert res.returncode == code, f"ros2w {' '.join(args)} -> {res.returncode}\n{res.stdout}\n{res.stderr}"
    assert "Traceback" not in res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    return lines[0]


def until(args: tuple[str, ...], expected: str) -> str:
    """Repeat a listing verb until its output shows ``expected`` (discovery takes its time under load)."""
    out = ""

    def seen() -> bool:
        nonlocal out
        out = ok(*args)
        return expected in out

    assert wait_for(seen, LONG, interval=0.5), f"{expected!r} never listed by ros2w {' '.join(args)}:\n{out}"
    return out


@pytest.fixture(scope="module")
def module_domain() -> Iterator[int]:
    """A ROS domain reserved for this module alone (set in os.environ while it runs): the listings and
    the calls see only this module's nodes, never a node another test of this process left running."""
    import os

    from grasp_common.isolation import isolate

    before = os.environ["ROS_DOMAIN_ID"]
    env: dict[str, str] = {}
    domain = isolate(env)
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    try:
        yield domain
    finally:
        os.environ["ROS_DOMAIN_ID"] = before


@pytest.fixture(scope="module")
def graph(module_domain: int, tmp_path_factory: pytest.TempPathFactory) -> Iterator[None]:
    """The planner and echo server in subprocesses (answering), a 50 Hz stream from this process."""
    from grasp_trial.testing import context_on

    contexts = context_on(module_domain)
    context = next(contexts)
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from sensor_msgs.msg import JointState

    logs = tmp_path_factory.mktemp("ros2w")
    planner = PlannerProcess(logs / "planner.log")
    echo = NodeProcess([sys.executable, str(ROOT / "test" / "support" / "echo_server.py")], ros_environment(),
                       logs / "echo.log")
    node = Node("ros2w_stream", context=context)
    pub = node.create_publisher(JointState, STREAM, 10)
    node.create_timer(0.02, lambda: pub.publish(JointState(name=["shoulder", "elbow"], position=[0.1, 0.2])))
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    import threading

    stop = threading.Event()
    thread = threading.Thread(target=lambda: [executor.spin_once(timeout_sec=0.05) for _ in iter(stop.is_set, True)],
                              daemon=True)
    thread.start()
    client = PlanClient(context, name="ros2w_probe")
    try:
        client.wait(timeout=LONG)
        assert client.call(make_request(CASE_A_CENTER, CASE_A_RADIUS)).success  # also latches the markers
        yield None
    finally:
        client.close()
        stop.set()
        thread.join(timeout=10.0)
        executor.shutdown(timeout_sec=2.0)
        node.destroy_node()
        assert planner.stop() == 0, planner.output()
        echo.stop()
        contexts.close()  # shuts the context down


def _readme_call() -> list[str]:
    """The README's ``ros2 service call`` command line, split as a shell would."""
    lines = (ROOT / "README.md").read_text().splitlines()
    line = next(ln for ln in lines if ln.startswith("ros2 service call /grasp_planner/plan_grasp"))
    assert "ros2w" + line[len("ros2"):] in lines, "the README shows the same call with ros2w"
    return shlex.split(line)


def _response(out: str) -> dict[str, Any]:
    assert out.startswith("requester: making request: grasp_interfaces.srv.PlanGrasp_Request(")
    data = yaml.safe_load(out.split("\nresponse:\n", 1)[1])
    assert isinstance(data, dict)
    return data


def test_service_call_takes_the_readme_request_and_prints_yaml(graph: None) -> None:
    argv = _readme_call()
    assert argv[:2] == ["ros2", "service"]
    res = ros2w(*argv[1:])
    assert res.returncode == 0, res.stderr
    resp = _response(res.stdout)
    # the same request through the library's own conversion, answered by the same node
    from grasp_planner.service import PlannerService

    from grasp_interfaces.srv import PlanGrasp

    expected = PlannerService.from_defaults().handle(message_from_yaml(PlanGrasp.Request, argv[-1])).response
    exp = to_dict(expected)
    assert resp["success"] is True and resp["message"] == exp["message"]
    for axis in "xyz":
        assert resp["cmc_pose"]["pose"]["position"][axis] == pytest.approx(exp["cmc_pose"]["pose"]["position"][axis],
                                                                          abs=1e-12)
    assert resp["joint_state"]["name"] == exp["joint_state"]["name"]
    assert resp["joint_state"]["position"] == pytest.approx(exp["joint_state"]["position"], abs=1e-12)
    assert [f["finger"] for f in resp["fingers"]] == [f["finger"] for f in exp["fingers"]]


def test_node_list_and_info(graph: None) -> None:
    until(("node", "list"), "/grasp_planner\n")
    info = ok("node", "info", "/grasp_planner", "--timeout", str(LONG), "--spin-time", "2")
    assert info.startswith("/grasp_planner\n  Subscribers:\n")
    assert "    /grasp_planner/plan_grasp: grasp_interfaces/srv/PlanGrasp" in info
    assert "    /grasp_planner/plan_markers: visualization_msgs/msg/MarkerArray" in info
    echo = ok("node", "info", "/echo_server", "--timeout", str(LONG), "--spin-time", "2")
    assert "  Action Servers:\n" in echo and "    /echo/Reach: grasp_interfaces/action/Reach" in echo


def test_topic_list_info_echo_hz(graph: None) -> None:
    until(("topic", "list", "-t"), f"{STREAM} [sensor_msgs/msg/JointState]")
    assert "/grasp_planner/plan_markers\n" in until(("topic", "list"), "/grasp_planner/plan_markers")
    info = ok("topic", "info", STREAM, "--timeout", str(LONG))
    assert info.startswith("Type: sensor_msgs/msg/JointState\nPublisher count: 1\n")
    # latched markers, published before this subscriber existed: transient local is matched
    doc = ok("topic", "echo", "/grasp_planner/plan_markers", "--once", "--timeout", str(LONG))
    assert doc.endswith("---\n")
    markers = yaml.safe_load(doc[: -len("---\n")])
    assert markers["markers"] and markers["markers"][0]["header"]["frame_id"] == "world"
    names = ok("topic", "echo", STREAM, "--once", "--field", "name", "--timeout", str(LONG))
    assert yaml.safe_load(names.split("---")[0]) == ["shoulder", "elbow"]
    pos = ok("topic", "echo", STREAM, "sensor_msgs/msg/JointState", "--once", "--field", "position",
             "--timeout", str(LONG))
    assert yaml.safe_load(pos.split("---")[0]) == [0.1, 0.2]
    res = ros2w("topic", "hz", STREAM, "--duration", "3", "--timeout", str(LONG))
    assert res.returncode == 0, res.stderr
    hz = res.stdout
    rates = [float(m) for m in re.findall(r"^average rate: ([0-9.]+)$", hz, re.M)]
    assert rates and all(math.isfinite(r) and r > 0 for r in rates), hz
    assert re.search(r"\tmin: [0-9.]+s max: [0-9.]+s std dev: [0-9.]+s window: \d+", hz)


def test_service_list(graph: None) -> None:
    out = until(("service", "list", "-t"), "/grasp_planner/plan_grasp [grasp_interfaces/srv/PlanGrasp]")
    assert "/echo/SetObject [grasp_interfaces/srv/SetObject]" in out or "/echo/SetObject" in until(
        ("service", "list"), "/echo/SetObject")


def test_param_list_get_set_dump(graph: None) -> None:
    names = ok("param", "list", "/grasp_planner", "--timeout", str(LONG))
    assert names.startswith("/grasp_planner:\n") and "\n  alpha_mode\n" in names and "\n  fingers\n" in names
    assert ok("param", "get", "/grasp_planner", "alpha_mode", "--timeout", str(LONG)) == "String value is: fixed\n"
    assert ok("param", "set", "/grasp_planner", "alpha_mode", "free", "--timeout", str(LONG)) == \
        "Set parameter successful\n"
    assert ok("param", "get", "/grasp_planner", "alpha_mode", "--hide-type") == "free\n"
    assert ok("param", "set", "/grasp_planner", "fingers", "[little]") == "Set parameter successful\n"
    assert ok("param", "get", "/grasp_planner", "fingers") == "String values are: ['little']\n"
    # the node refuses a value of the wrong type; the old one stays
    res = run("param", "set", "/grasp_planner", "alpha_mode", "3")
    assert res.returncode == 1 and res.stderr.startswith("Set parameter failed"), res.stderr
    dump = yaml.safe_load(ok("param", "dump", "/grasp_planner"))
    params = dump["/grasp_planner"]["ros__parameters"]
    assert params["alpha_mode"] == "free" and params["fingers"] == ["little"]
    assert params["solver"] and isinstance(params["solver"], dict)  # dotted names nest, as ros2 param dump
    ok("param", "set", "/grasp_planner", "alpha_mode", "fixed")
    ok("param", "set", "/grasp_planner", "fingers", "[index, middle, ring, little]")
    assert ok("param", "get", "/grasp_planner", "alpha_mode", "--hide-type") == "fixed\n"


def test_action_list_and_send_goal_with_feedback(graph: None) -> None:
    from grasp_interfaces.action import Reach

    until(("action", "list", "-t"), "/echo/Reach [grasp_interfaces/action/Reach]")
    goal_yaml = "{target: {header: {frame_id: world}, point: {x: -0.1, y: -0.15}}, duration: 2.0}"
    out = ok("action", "send_goal", "/echo/Reach", "grasp_interfaces/action/Reach", goal_yaml, "--feedback",
             "--timeout", str(LONG))
    assert "Goal accepted with ID: " in out and out.rstrip().endswith("Goal finished with status: SUCCEEDED")
    seed = seed_of(message_from_yaml(Reach.Goal, goal_yaml))  # the echo server derives its answers from the goal
    feedback = yaml.safe_load(_block(out, "Feedback:"))
    result = yaml.safe_load(_block(out, "Result:"))
    assert feedback == to_dict(fill(Reach.Feedback, seed))
    assert result == to_dict(fill(Reach.Result, seed + 1))


def _block(out: str, title: str) -> str:
    body = out.split(f"\n{title}\n", 1)[1].split("\n\n", 1)[0]
    return "\n".join(line[4:] for line in body.splitlines())


def test_bad_input_one_line_and_non_zero(graph: None) -> None:
    svc = ("service", "call", "/grasp_planner/plan_grasp")
    assert "unknown type 'grasp_interfaces/srv/Nope'" in failed(*svc, "grasp_interfaces/srv/Nope", "{}")
    assert "no package 'nope_msgs'" in failed(*svc, "nope_msgs/srv/PlanGrasp", "{}")
    assert "not a type name" in failed(*svc, "PlanGrasp", "{}")
    assert "has no field 'radiu'" in failed(*svc, "grasp_interfaces/srv/PlanGrasp", "{radiu: 0.02}")
    assert "field 'radius': expected a number" in failed(*svc, "grasp_interfaces/srv/PlanGrasp", "{radius: big}")
    assert "field 'object_pose.pose.position.x'" in failed(
        *svc, "grasp_interfaces/srv/PlanGrasp", "{object_pose: {pose: {position: {x: [1]}}}}")
    assert "not valid YAML" in failed(*svc, "grasp_interfaces/srv/PlanGrasp", "{radius: [")
    assert "service /nope not available within 0.3 s" in failed("service", "call", "/nope",
                                                               "grasp_interfaces/srv/PlanGrasp", "--timeout", "0.3")
    assert "topic /nope not found within 0.3 s" in failed("topic", "echo", "/nope", "--timeout", "0.3")
    assert "no message on /nope2 within 0.3 s" in failed("topic", "echo", "/nope2", "std_msgs/msg/String",
                                                       "--timeout", "0.3")
    assert "node /nope did not answer" in failed("param", "get", "/nope", "x", "--timeout", "0.3")
    assert "node /nope not found" in failed("node", "info", "/nope", "--timeout", "0.3")
    assert "parameter 'no_such' is not set" in failed("param", "get", "/grasp_planner", "no_such",
                                                      "--timeout", str(LONG))
    assert "action server /nope not available" in failed("action", "send_goal", "/nope",
                                                          "grasp_interfaces/action/Reach", "{}", "--timeout", "0.3")
    assert "is a srv type" in failed("action", "send_goal", "/echo/Reach", "grasp_interfaces/srv/PlanGrasp", "{}")
    assert "has no field 'nope'" in failed("topic", "echo", STREAM, "--field", "nope", "--timeout", str(LONG))
    assert "must be a number of seconds" in failed("topic", "echo", STREAM, "--timeout", "-1", code=2)
    usage = ros2w("topic", "nope")
    assert usage.returncode == 2 and "Traceback" not in usage.stderr

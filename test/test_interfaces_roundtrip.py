"""Every grasp_interfaces type round-trips every field unchanged, in-process and across processes."""

from __future__ import annotations

import random
import sys
from pathlib import Path
from typing import Any

import pytest
from grasp_common.ros import ThreadSafeActionClient
from rclpy.node import Node
from support.echo_server import ACTIONS, MESSAGES, SERVICES, EchoServer, types
from support.fill import fill, seed_of
from support.waiting import call_answered, wait_for, wait_future

ECHO_SCRIPT = str(Path(__file__).parent / "support" / "echo_server.py")
SEEDS = (1, 2, 3)


def test_interfaces_import_as_documented() -> None:
    from grasp_interfaces.action import Grasp, Reach
    from grasp_interfaces.msg import Contact, ContactArray, FingerGrasp
    from grasp_interfaces.srv import PlanGrasp, SetObject

    assert PlanGrasp.Request().height == 0.0
    assert Reach.Goal().settle_time == -1.0  # "< 0 = the node's default"
    assert Grasp.Goal().clamp_to_limits is False
    assert SetObject.Request().present is True
    for cls in (Contact, ContactArray, FingerGrasp):
        assert cls.get_fields_and_field_types()


def test_fill_changes_with_seed_and_every_field_is_set() -> None:
    from grasp_interfaces.srv import PlanGrasp

    a, b = fill(PlanGrasp.Response, 1), fill(PlanGrasp.Response, 2)
    assert a != b
    assert fill(PlanGrasp.Response, 1) == a
    assert seed_of(a) != seed_of(b)
    default = PlanGrasp.Response()
    same = [f for f in default.get_fields_and_field_types() if getattr(default, f) == getattr(a, f)]
    # Only fields whose random value happened to equal the default may agree (booleans: half the time).
    assert all(isinstance(getattr(a, f), bool) for f in same), same


def _graph_of(node: Node) -> str:
    """What ``node``'s graph shows under ``/echo``: for a failure message (which endpoint is missing)."""
    services = sorted(n for n, _ in node.get_service_names_and_types() if n.startswith("/echo"))
    topics = sorted(f"{n} (pub {node.count_publishers(n)}, sub {node.count_subscribers(n)})"
                    for n, _ in node.get_topic_names_and_types() if n.startswith("/echo"))
    return f"graph: services {services}; topics {topics}"


def _answered(request: Any, attempts: int = 3, each: float = 20.0) -> Any:
    """The answer to an action's goal or result request (``request()`` sends one and returns its future),
    sent again while unanswered: as with a service (``call_answered``), a server that matched this
    client's request writer may not have matched its response reader yet, and that response is lost
    (gate s3f and a loaded run here: a result not done after 60 s). A goal sent again is a new goal."""
    future = request()
    for _ in range(attempts - 1):
        if wait_for(future.done, each):
            break
        future = request()
    return wait_future(future, each)


def _roundtrip_all(client_node: Node, run: Any) -> None:
    """Exercise every type through the echo server; ``run`` makes the executor progress."""
    srvs, acts, msgs = types()
    for name, t in srvs.items():
        cli = client_node.create_client(t, f"/echo/{name}")
        assert wait_for(lambda c=cli: c.service_is_ready(), 15.0), f"service /echo/{name} never came up"
        for seed in SEEDS:
            req = fill(t.Request, random.Random(seed))
            resp = call_answered(cli, req)
            assert resp == fill(t.Response, seed_of(req)), f"{name}: response differs from the expected echo"
    for name, t in acts.items():
        ac = ThreadSafeActionClient(client_node, t, f"/echo/{name}")
        assert ac.wait_for_server(timeout_sec=120.0), f"action /echo/{name} never came up; {_graph_of(client_node)}"
        for seed in SEEDS:
            goal = fill(t.Goal, random.Random(seed))
            expected_seed = seed_of(goal)
            # Feedback is a topic: right after start-up, the server's feedback writer may not have
            # discovered this client's reader yet (DDS discovery is not symmetric), and the first
            # goal's feedback is lost. The same goal is sent again then, at most 3 times in all.
            feedback: list[Any] = []
            for _attempt in range(3):
                handle = _answered(lambda a=ac, g=goal, fb=feedback: a.send_goal_async(g, feedback_callback=fb.append))
                assert handle.accepted
                result = _answered(handle.get_result_async).result
                assert result == fill(t.Result, expected_seed + 1), f"{name}: result differs"
                if wait_for(lambda fb=feedback: len(fb) >= 1, 5.0):
                    break
            assert feedback, f"{name}: no feedback in 3 goals"
            assert feedback[0].feedback == fill(t.Feedback, expected_seed), f"{name}: feedback differs"
    for name, t in msgs.items():
        received: list[Any] = []
        sub = client_node.create_subscription(t, f"/echo/out/{name}", received.append, 10)
        pub = client_node.create_publisher(t, f"/echo/in/{name}", 10)
        assert wait_for(lambda p=pub, s=sub: p.get_subscription_count() > 0 and s.get_publisher_count() > 0, 15.0)
        sent = [fill(t, random.Random(seed)) for seed in SEEDS]
        for m in sent:
            pub.publish(m)
        count = len(sent)
        assert wait_for(lambda r=received, n=count: len(r) >= n, 60.0), f"{name}: lost messages"
        assert received == sent, f"{name}: a message changed on the way"


def test_roundtrip_in_process(ros_context: Any, spin: Any) -> None:
    server = EchoServer(context=ros_context)
    client = Node("roundtrip_client", context=ros_context)
    spin(server, client)
    _roundtrip_all(client, None)


def test_roundtrip_in_process_multithreaded(ros_context: Any, spin: Any) -> None:
    from rclpy.executors import MultiThreadedExecutor

    server = EchoServer(context=ros_context)
    client = Node("roundtrip_client_mt", context=ros_context)
    spin(server, client, executor_cls=MultiThreadedExecutor)
    _roundtrip_all(client, None)


def test_roundtrip_across_processes(ros_context: Any, spin: Any, node_process: Any) -> None:
    proc = node_process(sys.executable, ECHO_SCRIPT)
    client = Node("roundtrip_client_xp", context=ros_context)
    spin(client)
    try:
        _roundtrip_all(client, None)
    except AssertionError as exc:
        raise AssertionError(f"{exc}\nserver output:\n{proc.output()[-4000:]}") from None
    finally:
        assert proc.alive(), proc.output()
    assert proc.stop() == 0, proc.output()


def test_echo_server_help_exits_cleanly() -> None:
    import subprocess

    out = subprocess.run([sys.executable, ECHO_SCRIPT, "--help"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0
    assert "usage:" in out.stdout


@pytest.mark.parametrize("name", SERVICES + ACTIONS + MESSAGES)
def test_every_field_documented_with_unit_or_meaning(name: str) -> None:
    """Each field line of the interface files carries a comment (unit and frame, or meaning)."""
    root = Path(__file__).resolve().parents[1] / "src" / "grasp_interfaces"
    path = next(p for p in root.glob(f"*/{name}.*") if p.suffix in (".msg", ".srv", ".action"))
    for line in path.read_text().splitlines():
        stripped = line.strip()
        if not stripped or stripped.startswith("#") or stripped == "---":
            continue
        assert "#" in stripped, f"{path.name}: field without a comment: {stripped!r}"

"""grasp_common.ros: the node entry points' command line and executors, run as real processes."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from grasp_common.ros import EXECUTORS, make_executor

BIN = Path(sys.executable).parent


def test_help_lists_the_executor_flag_and_the_parameters() -> None:
    out = subprocess.run([str(BIN / "manus_driver_node"), "--help"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0
    assert "--executor" in out.stdout and "events" in out.stdout and "kp" in out.stdout


@pytest.mark.parametrize("args", [["--executor", "bogus"], ["--executor"], ["--frobnicate"]])
def test_bad_command_lines_exit_2_with_a_message(args: list[str], ros_env: dict[str, str]) -> None:
    out = subprocess.run([str(BIN / "sim_backend_node"), *args], capture_output=True, text=True, timeout=60,
                         env=ros_env)
    assert out.returncode == 2
    assert "error" in out.stderr and ("executor" in out.stderr or "unknown arguments" in out.stderr)


@pytest.mark.parametrize("kind", EXECUTORS)
def test_a_node_serves_on_every_executor_and_stops_on_sigint(kind: str, node_process: object, ros_context: object) -> None:
    from rclpy.node import Node

    from grasp_interfaces.srv import SetObject

    proc = node_process("sim_backend_node", "--executor", kind, "--ros-args", "-p", "clock_mode:=realtime")  # type: ignore[operator]
    client_node = Node("probe", context=ros_context)
    client = client_node.create_client(SetObject, "/sim_backend/set_object")
    try:
        assert client.wait_for_service(timeout_sec=30.0), proc.output()
        os.killpg(proc.proc.pid, signal.SIGINT)   # SIGINT alone (no SIGTERM follows) ends it, cleanly
        code = proc.proc.wait(timeout=120.0)
        assert code == 0, proc.output()
    finally:
        client_node.destroy_node()


_STUCK_NODE = """
import sys, time
import grasp_common.ros as ros
from rclpy.node import Node

class Stuck(Node):
    def __init__(self, context):
        super().__init__("stuck_at_exit", context=context)
        self.said = False
        self.create_timer(0.01, self.say)

    def say(self):
        if not self.said:
            print("spinning", flush=True)
            self.said = True

    def on_shutdown(self):
        print("on_shutdown entered", flush=True)
        while True:   # a teardown that never ends (busy, holding the GIL between bytecodes)
            pass

ros.EXIT_DEADLINE_S = float(sys.argv[1])
sys.exit(ros.run_node(Stuck, ["stuck"]))
"""


def test_a_stuck_shutdown_ends_the_process_with_its_stacks_not_a_hang(ros_env: dict[str, str]) -> None:
    """A node whose teardown never returns still exits, status 1, EXIT_DEADLINE_S after its spin
    loop ended, with the stack of the stuck call in its output (the log says where it hung)."""
    proc = subprocess.Popen([sys.executable, "-c", _STUCK_NODE, "0.5"], env=ros_env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        assert proc.stdout is not None
        assert proc.stdout.readline().strip() == "spinning"
        os.killpg(proc.pid, signal.SIGTERM)
        out, _ = proc.communicate(timeout=60.0)   # not a hang: bounded by the deadline (0.5 s here)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 1, out
    assert "on_shutdown entered" in out
    assert "Timeout (0:00:00.500000)!" in out and "in on_shutdown" in out, out


def test_make_executor_refuses_unknown_kinds(ros_context: object) -> None:
    with pytest.raises(ValueError, match="unknown executor"):
        make_executor("fast", ros_context)  # type: ignore[arg-type]


class _SlowRegistration:
    """Stands in for an action client's handle: after sending a request it stalls the sending
    thread, so that the response is back before rclpy registers the request's future."""

    def __init__(self, handle: object, stall: float) -> None:
        self._handle, self._stall = handle, stall

    def __getattr__(self, name: str) -> object:
        return getattr(self._handle, name)

    def __enter__(self) -> object:
        return self._handle.__enter__()  # type: ignore[attr-defined]

    def __exit__(self, *exc: object) -> object:
        return self._handle.__exit__(*exc)  # type: ignore[attr-defined]

    def send_goal_request(self, request: object) -> object:
        seq = self._handle.send_goal_request(request)  # type: ignore[attr-defined]
        time.sleep(self._stall)
        return seq


@pytest.mark.parametrize("safe", [True, False])
def test_goals_sent_from_another_thread_get_their_response(safe: bool, ros_context: object, spin: object) -> None:
    """Jazzy's ActionClient loses a goal response that arrives before the sending thread registered
    the request (seen in the cross-process tests under load); ThreadSafeActionClient does not."""
    from grasp_common.ros import ThreadSafeActionClient
    from rclpy.action import ActionClient, ActionServer
    from rclpy.node import Node
    from support.waiting import wait_for

    from grasp_interfaces.action import Grasp

    def execute(handle: object) -> object:
        handle.succeed()  # type: ignore[attr-defined]
        return Grasp.Result(success=True, message="done")

    server_node = Node("race_server", context=ros_context)
    ActionServer(server_node, Grasp, "race", execute_callback=execute)
    client_node = Node("race_client", context=ros_context)
    client = (ThreadSafeActionClient if safe else ActionClient)(client_node, Grasp, "race")
    spin(server_node, client_node)  # type: ignore[operator]
    assert client.wait_for_server(timeout_sec=120.0)
    client._client_handle = _SlowRegistration(client._client_handle, 0.3)
    future = client.send_goal_async(Grasp.Goal())  # from this thread, not the executor's
    if safe:
        assert wait_for(future.done, 10.0) and future.result().accepted
        result = future.result().get_result_async()
        assert wait_for(result.done, 10.0) and result.result().result.message == "done"
    else:  # the response came back first and was dropped: the future never completes
        assert not wait_for(future.done, 2.0)


def test_call_with_resend_sends_an_unanswered_request_again() -> None:
    """A lost response (the server had not discovered the client yet) costs one resend, not the call."""
    from grasp_common.ros import call_with_resend
    from rclpy.task import Future

    class LossyClient:
        def __init__(self) -> None:
            self.sent: list[Future] = []
            self.removed: list[Future] = []

        def service_is_ready(self) -> bool:
            return True

        def call_async(self, request: object) -> Future:
            self.sent.append(Future())
            return self.sent[-1]

        def remove_pending_request(self, future: Future) -> None:
            self.removed.append(future)

    class Spinner:
        def __init__(self, client: LossyClient) -> None:
            self.client = client

        def spin_once(self, timeout_sec: float) -> None:
            time.sleep(min(timeout_sec, 0.01))
            if len(self.client.sent) >= 2:  # the first request's answer is lost, the second's comes
                self.client.sent[-1].set_result(("answer to", len(self.client.sent)))

    client = LossyClient()
    assert call_with_resend(client, Spinner(client), "req", timeout=5.0, resend_after=0.1) == ("answer to", 2)
    assert client.removed == [client.sent[0]]
    silent = LossyClient()
    assert call_with_resend(silent, type("Idle", (), {"spin_once": lambda self, timeout_sec: time.sleep(
        min(timeout_sec, 0.01))})(), "req", timeout=0.35, resend_after=0.1) is None
    assert len(silent.sent) >= 3 and set(silent.removed) == set(silent.sent)  # nothing left pending
    with pytest.raises(ValueError, match="resend_after"):
        call_with_resend(client, Spinner(client), "req", timeout=1.0, resend_after=0.0)


def test_liveliness_watch_exists_only_while_asked_and_counts_a_silent_tracked_publisher_after_its_lease(
        ros_context: object, ros_domain: int) -> None:
    """LivelinessWatch: no reader until asked (a liveliness reader costs every sample a DDS wake-up);
    for its lease after it began every matched publisher counts (nothing is known yet); then a
    publisher that offers a lease but never asserts it (alone in its participant, as a dead driver's) is
    not alive, a live one is, and one that offers none is not tracked at all; release() removes the
    reader."""
    import rclpy
    from grasp_common.ros import COMMAND_QOS, LivelinessWatch, command_writer_qos
    from rclpy.context import Context
    from rclpy.duration import Duration
    from rclpy.node import Node
    from rclpy.qos import LivelinessPolicy
    from sensor_msgs.msg import JointState

    lease = 0.6
    other, mute = Context(), Context()   # participants of their own, as drivers' processes
    rclpy.init(context=other, domain_id=ros_domain)
    rclpy.init(context=mute, domain_id=ros_domain)
    watcher = Node("watcher", context=ros_context, start_parameter_services=False)
    pubs = Node("publishers", context=other, start_parameter_services=False)
    # Fast DDS tracks a reader's matched writers per participant: any sample or automatic assertion of
    # a participant keeps all its writers alive, so the silent one needs a participant of its own
    dead = Node("silent", context=mute, start_parameter_services=False)
    topic = f"/liveliness_probe_{os.getpid()}"
    try:
        watch = LivelinessWatch(watcher, JointState, topic, lease)
        assert not watch.active and list(watcher.subscriptions) == []
        live = pubs.create_publisher(JointState, topic, command_writer_qos(0.3))
        silent_qos = command_writer_qos(0.3)
        silent_qos.liveliness = LivelinessPolicy.MANUAL_BY_TOPIC   # asserted by its samples alone: it sends none
        silent_qos.liveliness_lease_duration = Duration(seconds=0.3)
        dead.create_publisher(JointState, topic, silent_qos)
        pubs.create_publisher(JointState, topic, COMMAND_QOS)      # offers no lease: never tracked
        t0 = time.monotonic()
        assert watch.not_alive() == 0 and watch.active             # within its first lease: all count
        counts = []
        deadline = t0 + 60.0
        while time.monotonic() < deadline:
            live.publish(JointState())
            n = watch.not_alive()
            if time.monotonic() - t0 < lease * 0.9:
                assert n == 0
            else:
                counts.append(n)
                if counts[-20:] == [1] * 20:
                    break
            time.sleep(0.01)
        assert counts[-20:] == [1] * 20, counts[-40:]
        watch.release()
        assert not watch.active and list(watcher.subscriptions) == []
        watch.release()                                            # idempotent
        assert watch.not_alive() == 0 and watch.active             # a new reader: a new first lease
        watch.release()
    finally:
        for node in (watcher, pubs, dead):
            node.destroy_node()
        rclpy.shutdown(context=other)
        rclpy.shutdown(context=mute)

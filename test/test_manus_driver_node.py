"""ManusDriverNode in process against a small lockstep plant node defined here.

The plant (the same rigid-body model as test_manus_driver_reach) publishes ``/clock`` and the
arm's states, waits for the command answering each state (stamp >= the state's stamp), then
integrates 2 ms. It can inject what the simulation backend cannot: NaN states and silence.
The real backend is used by test_manus_driver_sim.py.
"""

from __future__ import annotations

import math
import threading

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from grasp_common.ros import COMMAND_QOS, STATE_QOS, ThreadSafeActionClient, ns_to_stamp, stamp_to_ns
from manus_driver.node import ManusDriverNode
from rclpy.executors import MultiThreadedExecutor
from rclpy.logging import LoggingSeverity
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from support.waiting import wait_for, wait_future
from test_manus_driver_reach import ARM, MS, PAPER_TARGET_CMC, Plant

from grasp_interfaces.action import Reach


class LockstepPlant(Node):
    """Mini lockstep backend: state at t -> wait for the answer -> integrate -> state at t + 2 ms."""

    def __init__(self, context, q0):
        super().__init__("fake_manus_plant", context=context)
        self.plant = Plant(q0)
        self.t_ns = 0
        self.mode = "ok"          # "ok", "nan" (positions NaN), "silent" (publish nothing, only /clock)
        self.pause_at_ns: int | None = None   # stop advancing at this time (until set to None and kicked)
        self.commands: list[tuple[int, list[float]]] = []
        self.lock = threading.Lock()
        self.state_pub = self.create_publisher(JointState, "/manus/joint_states", STATE_QOS)
        self.clock_pub = self.create_publisher(Clock, "/clock", 10)
        self.create_subscription(JointState, "/manus/joint_commands", self.on_command, COMMAND_QOS)
        self.timer = self.create_timer(0.05, self.kick)    # (re)send the current state if unanswered

    def publish_state(self):
        self.clock_pub.publish(Clock(clock=ns_to_stamp(self.t_ns)))
        if self.mode == "silent":
            return
        msg = JointState()
        msg.header.stamp = ns_to_stamp(self.t_ns)
        msg.name = ["elbow", "shoulder", "extra"]          # any order, extra joints ignored
        q = [math.nan, math.nan] if self.mode == "nan" else self.plant.q.tolist()
        msg.position = [q[1], q[0], 0.0]
        msg.velocity = [self.plant.qd[1], self.plant.qd[0], 0.0]
        msg.effort = [0.0, 0.0, 0.0]
        self.state_pub.publish(msg)

    def advance(self, tau):
        for _ in range(2):
            self.plant.step(tau)
        self.t_ns += 2 * MS
        self.publish_state()

    def kick(self):
        with self.lock:
            if self.mode == "silent":      # time goes on without states
                self.t_ns += 2 * MS
            self.publish_state()

    def on_command(self, msg):
        stamp = stamp_to_ns(msg.header.stamp)
        with self.lock:
            tau = dict(zip(msg.name, msg.effort, strict=True))
            self.commands.append((stamp, [tau["shoulder"], tau["elbow"]]))
            paused = self.pause_at_ns is not None and self.t_ns >= self.pause_at_ns
            if stamp >= self.t_ns and self.mode != "silent" and not paused:
                self.advance(np.array([tau["shoulder"], tau["elbow"]]))


class Client(Node):
    def __init__(self, context):
        super().__init__("reach_test_client", context=context)
        self.client = ThreadSafeActionClient(self, Reach, "/manus_driver/reach")
        self.feedback: list = []
        self.diagnostics: list[DiagnosticStatus] = []
        self.create_subscription(DiagnosticArray, "/diagnostics",
                                 lambda m: self.diagnostics.extend(s for s in m.status if "manus_driver" in s.name), 50)

    def send(self, cmc, duration=0.0, settle=-1.0, frame="world"):
        goal = Reach.Goal()
        goal.target.header.frame_id = frame
        goal.target.point.x, goal.target.point.y, goal.target.point.z = (float(c) for c in cmc)
        goal.duration, goal.settle_time = duration, settle
        handle = wait_future(self.client.send_goal_async(goal, feedback_callback=lambda f: self.feedback.append(
            f.feedback)), 10.0)
        assert handle.accepted
        return handle


def start(ros_context, spin, executor_cls=None, **params):
    """Driver (on ``executor_cls``), plant and client (on a single-threaded executor)."""
    overrides = {"trigger": "state", "use_sim_time": True, **params}
    driver = ManusDriverNode(context=ros_context,
                             parameter_overrides=[Parameter(k, value=v) for k, v in overrides.items()])
    plant = LockstepPlant(ros_context, ARM.ik(ARM.start_point))
    client = Client(ros_context)
    if executor_cls is None:
        spin(driver, plant, client)
    else:
        spin(driver, executor_cls=executor_cls)
        spin(plant, client)
    assert client.client.wait_for_server(timeout_sec=120.0)
    assert wait_for(lambda: len(plant.commands) > 5, 30.0), "the driver does not answer the plant's states"
    return driver, plant, client


def result_of(handle, timeout=60.0):
    return wait_future(handle.get_result_async(), timeout)


def test_paper_reach_through_the_action(ros_context, spin):
    driver, plant, client = start(ros_context, spin)
    handle = client.send(PAPER_TARGET_CMC)
    res = result_of(handle)
    assert res.status == 4, res.result.message          # STATUS_SUCCEEDED
    r = res.result
    assert r.success and r.final_error < 0.001 and r.max_error < 0.005, r.message
    assert r.elapsed == pytest.approx(3.0)
    assert r.final_position.y == pytest.approx(PAPER_TARGET_CMC[1], abs=0.001)
    assert r.start_position.y == pytest.approx(ARM.ee_to_cmc(ARM.start_point)[1], abs=1e-6)
    assert {f.phase for f in client.feedback} == {"moving", "settling"}
    assert all(f.error <= r.max_error + 1e-12 for f in client.feedback)
    # commands answer the states they were computed from, one per state
    stamps = [s for s, _ in plant.commands]
    assert stamps == sorted(stamps)


def test_works_on_a_multithreaded_executor(ros_context, spin):
    """A short reach and a refusal with the driver on a MultiThreadedExecutor.

    (Short, because this rclpy's MultiThreadedExecutor is slow to wake up for ping-pong traffic
    when a node has timers: tens of cycles per second here; upstream rclpy issue #1452.)
    """
    driver, plant, client = start(ros_context, spin, MultiThreadedExecutor)
    target = ARM.ee_to_cmc(np.array(ARM.start_point) + [0.0, -0.005])
    handle = client.send(target, duration=0.1, settle=0.1)
    refused = result_of(client.send(target))
    assert refused.status == 6 and "already running" in refused.result.message
    res = result_of(handle)
    assert res.status == 4 and res.result.success, res.result.message
    assert res.result.final_error < 0.001


def test_refusals_carry_the_reason_and_do_not_disturb_the_running_goal(ros_context, spin):
    driver, plant, client = start(ros_context, spin)
    far = ARM.ee_to_cmc([0.25, 0.0])
    res = result_of(client.send(far))
    assert res.status == 6 and not res.result.success                         # STATUS_ABORTED
    assert "0.0500 m outside the workspace" in res.result.message
    res = result_of(client.send(PAPER_TARGET_CMC, frame="base_link"))
    assert res.status == 6 and "frame" in res.result.message
    first = client.send(PAPER_TARGET_CMC, duration=1.0, settle=0.5)
    assert wait_for(lambda: len(client.feedback) > 0, 10.0)
    second = result_of(client.send(ARM.ee_to_cmc([0.0, 0.0])))
    assert second.status == 6 and "already running" in second.result.message
    res = result_of(first)
    assert res.status == 4 and res.result.success, res.result.message


def test_cancel_stops_smoothly_and_holds(ros_context, spin):
    driver, plant, client = start(ros_context, spin)
    plant.pause_at_ns = 800 * MS
    handle = client.send(PAPER_TARGET_CMC)
    assert wait_for(lambda: plant.t_ns >= plant.pause_at_ns, 20.0)
    wait_future(handle.cancel_goal_async(), 10.0)
    with plant.lock:
        plant.pause_at_ns = None
    res = result_of(handle)
    assert res.status == 5, res.result.message                                # STATUS_CANCELED
    assert "stopped smoothly" in res.result.message
    y_stop = res.result.final_position.y
    assert PAPER_TARGET_CMC[1] + 0.01 < y_stop < ARM.ee_to_cmc(ARM.start_point)[1] - 0.01
    # it holds there: let some more cycles run, the arm stays put
    n = len(plant.commands)
    assert wait_for(lambda: len(plant.commands) > n + 300, 20.0)
    hold = driver.controller.hold_target
    assert ARM.ee_to_cmc(hold)[1] == pytest.approx(y_stop, abs=0.005)      # within the tracking lag
    np.testing.assert_allclose(ARM.fk(plant.plant.q), hold, atol=0.001)
    # and a new goal can start from there
    res = result_of(client.send(PAPER_TARGET_CMC, duration=0.5, settle=0.5))
    assert res.status == 4, res.result.message


def test_nan_state_zero_torque_abort_diagnostics_and_recovery(ros_context, spin):
    driver, plant, client = start(ros_context, spin)
    handle = client.send(PAPER_TARGET_CMC)
    assert wait_for(lambda: any(f.elapsed > 0.5 for f in client.feedback), 20.0)
    with plant.lock:
        plant.mode = "nan"
        n_before = len(plant.commands)
        t_good = plant.t_ns      # the last state sent with finite positions; every later one is NaN
    res = result_of(handle)
    assert res.status == 6 and "not finite" in res.result.message, res.result.message

    def answers_to_nan() -> list[list[float]]:
        """The commands answering states stamped after the last good one (late answers to good states,
        seen in gate s8f, may come after the switch too)."""
        with plant.lock:
            return [t for s, t in plant.commands[n_before:] if s > t_good]
    assert wait_for(lambda: len(answers_to_nan()) > 20, 10.0)
    assert all(t == [0.0, 0.0] for t in answers_to_nan()), answers_to_nan()[:5]   # zero torque while NaN
    assert wait_for(lambda: any(d.level == DiagnosticStatus.ERROR and "not finite" in d.message
                                for d in client.diagnostics), 10.0)
    # goals are refused while the state is invalid
    res = result_of(client.send(PAPER_TARGET_CMC))
    assert res.status == 6 and "no valid arm state" in res.result.message
    with plant.lock:
        plant.mode = "ok"
    assert wait_for(lambda: driver.controller.fault is None, 10.0)
    assert wait_for(lambda: client.diagnostics[-1].level != DiagnosticStatus.ERROR, 10.0)
    res = result_of(client.send(ARM.ee_to_cmc([0.0, 0.0]), duration=1.0, settle=1.0))
    assert res.status == 4, res.result.message


def test_silent_state_stream_is_stale(ros_context, spin):
    driver, plant, client = start(ros_context, spin)
    handle = client.send(PAPER_TARGET_CMC)
    assert wait_for(lambda: any(f.elapsed > 0.5 for f in client.feedback), 20.0)
    with plant.lock:
        plant.mode = "silent"
    res = result_of(handle)
    assert res.status == 6 and "stale" in res.result.message, res.result.message
    assert plant.commands[-1][1] == [0.0, 0.0]
    assert wait_for(lambda: any(d.level == DiagnosticStatus.ERROR and "stale" in d.message
                                for d in client.diagnostics), 10.0)
    with plant.lock:
        plant.mode = "ok"
        plant.publish_state()
    assert wait_for(lambda: driver.controller.fault is None, 10.0)


def test_timer_trigger_holds_at_rest_with_zero_torque(ros_context, spin):
    """trigger: timer on the node clock; the plant does not move (torque exactly zero at rest)."""
    driver, plant, client = start(ros_context, spin, trigger="timer", use_sim_time=False, state_timeout=1.0)
    # the plant advances on each command with a new-enough stamp: here commands carry the last
    # state's stamp, so it steps once per state; at rest the hold torque is exactly zero
    assert wait_for(lambda: len(plant.commands) > 50, 10.0)
    assert all(t == [0.0, 0.0] for _, t in plant.commands[5:])
    np.testing.assert_allclose(ARM.fk(plant.plant.q), ARM.start_point, atol=1e-12)
    # the timer loop's figures on /diagnostics (the keys both drivers publish, grasp_common.loop_timing)
    assert wait_for(lambda: any(int(_values(d).get("loop_periods_total", "0")) > 50 for d in client.diagnostics), 10.0)
    values = _values(client.diagnostics[-1])
    assert math.isfinite(float(values["loop_rate_hz"])) and values["period_error_threshold_ms"] == "1.000"
    assert 0 <= int(values["period_errors_over_threshold_total"]) <= int(values["loop_periods_total"])


def _values(status: DiagnosticStatus) -> dict[str, str]:
    return {kv.key: kv.value for kv in status.values}


def test_waiting_for_the_first_state_is_a_warning_not_an_error(ros_context, spin, capfd):
    """No joint state yet is a normal start (on sim time /clock comes first): zero torque, WARN on
    /diagnostics naming the topic, one INFO line, and no ERROR (the stream is watched from its first state)."""
    driver = ManusDriverNode(context=ros_context, parameter_overrides=[
        Parameter("trigger", value="timer"), Parameter("diagnostics_rate", value=20.0)])
    # INFO on: an in-process trial run with --quiet earlier in this process set the default level to WARN
    driver.get_logger().set_level(LoggingSeverity.INFO)
    client = Client(ros_context)
    commands: list[JointState] = []
    client.create_subscription(JointState, "/manus/joint_commands", commands.append, COMMAND_QOS)
    spin(driver, client)
    assert wait_for(lambda: len(client.diagnostics) >= 3 and len(commands) >= 20, 30.0)
    assert {d.level for d in client.diagnostics} == {DiagnosticStatus.WARN}
    assert all(d.message == "waiting for joint states on /manus/joint_states (zero torque)" for d in client.diagnostics)
    assert all(list(c.effort) == [0.0, 0.0] for c in commands)
    err = capfd.readouterr().err
    assert "ERROR" not in err and err.count("waiting for the first joint state on /manus/joint_states") == 1, err

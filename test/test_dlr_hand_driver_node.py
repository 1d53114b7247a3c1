"""DlrHandDriverNode's interfaces against the simulation backend (in process, lockstep): refusals with
messages, one goal at a time, cancel, the JointTrajectory topic, and the safe stop on stale or NaN
joint states with its /diagnostics entry and the recovery."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from grasp_common.hand_model import JOINT_NAMES
from grasp_common.ros import STATE_QOS, ns_to_stamp, stamp_to_ns
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from support.waiting import wait_for, wait_future
from test_dlr_hand_driver_sim import ACTUATED, CASE_A, HALF_DEG, plan, result_of, start
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from grasp_interfaces.action import Grasp

SUCCEEDED, CANCELED, ABORTED = 4, 5, 6
D = math.radians


def test_out_of_limit_goal_is_refused_with_joint_and_limit(ros_context: Any, spin: Any) -> None:
    sim, driver, client = start(ros_context, spin)
    q_before = sim.sim.hand_arrays()[0].copy()
    res = result_of(client.send(["index_mcp", "ring_abd"], [D(95.0), D(20.0)]))
    assert res.status == ABORTED and not res.result.success
    msg = res.result.message
    assert "index_mcp" in msg and "95.00 deg" in msg and "85.00 deg" in msg
    assert "ring_abd" in msg and "15.00 deg" in msg
    # nothing moved
    np.testing.assert_allclose(sim.sim.hand_arrays()[0], q_before, atol=1e-9)
    # clamping mode: the result says which joints were clamped and reaches the limits
    res = result_of(client.send(["index_mcp", "ring_abd"], [D(95.0), D(20.0)], clamp=True))
    r = res.result
    assert res.status == SUCCEEDED and r.success, r.message
    assert sorted(r.clamped_joints) == ["index_mcp", "ring_abd"]
    assert r.target[JOINT_NAMES.index("index_mcp")] == D(85.0)
    assert r.target[JOINT_NAMES.index("ring_abd")] == D(15.0)
    assert abs(r.final_error[JOINT_NAMES.index("index_mcp")]) < HALF_DEG


def test_dip_unlike_pip_is_unreachable_by_the_coupling_and_malformed_goals(ros_context: Any, spin: Any) -> None:
    sim, driver, client = start(ros_context, spin)
    res = result_of(client.send(["middle_pip", "middle_dip"], [D(40.0), D(20.0)]))
    assert res.status == ABORTED
    assert "middle_dip" in res.result.message and "unreachable by the coupling" in res.result.message
    for names, pos, text in ((["index_mcp", "wrist"], [0.3, 0.1], "unknown joints: wrist"),
                             (["index_mcp"], [math.nan], "not a finite number"),
                             (["index_mcp"], [0.3, 0.4], "1 joint names but 2 positions")):
        res = result_of(client.send(names, pos))
        assert res.status == ABORTED and text in res.result.message
    res = result_of(client.send(["index_mcp"], [0.5], duration=-1.0))
    assert res.status == ABORTED and "duration" in res.result.message
    assert driver.controller.mode == "holding"


def test_one_goal_at_a_time_and_cancel_holds_the_position(ros_context: Any, spin: Any) -> None:
    sim, driver, client = start(ros_context, spin)
    p = plan(CASE_A)
    first = client.send(list(JOINT_NAMES), p.joint_positions(), duration=6.0)
    assert wait_for(lambda: driver.controller.busy, 10.0)
    second = result_of(client.send(["index_mcp"], [D(30.0)]))
    assert second.status == ABORTED and "another goal is active" in second.result.message
    assert wait_for(lambda: client.feedback and client.feedback[-1].elapsed > 1.0, 30.0)
    cancel = wait_future(first.cancel_goal_async(), 10.0)
    assert len(cancel.goals_canceling) == 1
    res = result_of(first)
    assert res.status == CANCELED and not res.result.success
    q_cancel = np.asarray(res.result.final_position)
    assert 1.0 < res.result.elapsed < 6.0                 # canceled before the 6 s motion ended
    # the hand holds where it was (it was moving at about 0.2 rad/s: it stops within a degree or two)
    t_cancel = sim.sim.time_ns
    assert wait_for(lambda: sim.sim.time_ns > t_cancel + 500_000_000, 20.0)
    q_now = sim.sim.hand_arrays()[0]
    assert np.max(np.abs(q_now - q_cancel)[ACTUATED]) < D(2.0)
    assert np.max(np.abs(q_now - np.asarray(p.joint_positions()))[ACTUATED]) > D(5.0)  # not at the target
    # and takes the next goal
    res = result_of(client.send(list(JOINT_NAMES), p.joint_positions()))
    assert res.status == SUCCEEDED


def test_joint_trajectory_topic(ros_context: Any, spin: Any) -> None:
    sim, driver, client = start(ros_context, spin)
    pub = client.create_publisher(JointTrajectory, "/dlr_hand_driver/joint_trajectory", 10)
    assert wait_for(lambda: pub.get_subscription_count() > 0, 10.0)
    traj = JointTrajectory()
    traj.joint_names = ["index_mcp", "index_pip", "little_mcp"]
    for t, vals in ((0.6, (40.0, 30.0, 20.0)), (1.2, (60.0, 45.0, 10.0))):
        pt = JointTrajectoryPoint(positions=[D(v) for v in vals])
        pt.time_from_start.sec, pt.time_from_start.nanosec = int(t), int(round((t % 1) * 1e9))
        traj.points.append(pt)
    pub.publish(traj)
    q0 = sim.sim.hand_arrays()[0].copy()
    assert wait_for(lambda: driver.controller.busy, 10.0)
    assert wait_for(lambda: not driver.controller.busy, 30.0)
    q = sim.sim.hand_arrays()[0]
    for name, v in (("index_mcp", 60.0), ("index_pip", 45.0), ("index_dip", 45.0), ("little_mcp", 10.0)):
        assert abs(q[JOINT_NAMES.index(name)] - D(v)) < HALF_DEG, name
    assert abs(q[JOINT_NAMES.index("ring_mcp")] - q0[JOINT_NAMES.index("ring_mcp")]) < 1e-6  # not named: kept
    # an out-of-limit trajectory is refused (nothing moves)
    bad = JointTrajectory(joint_names=["ring_mcp"],
                          points=[JointTrajectoryPoint(positions=[D(100.0)])])
    bad.points[0].time_from_start.sec = 1
    pub.publish(bad)
    goal_ring = D(30.0)
    ok = JointTrajectory(joint_names=["ring_mcp"], points=[JointTrajectoryPoint(positions=[goal_ring])])
    ok.points[0].time_from_start.sec = 1
    pub.publish(ok)
    assert wait_for(lambda: abs(sim.sim.hand_arrays()[0][JOINT_NAMES.index("ring_mcp")] - goal_ring) < HALF_DEG
                    and not driver.controller.busy, 30.0)


def _driver_diag(client: Any, level: bytes) -> list[DiagnosticStatus]:
    with client.lock:
        return [s for s in client.diagnostics if s.level == level]


def test_stale_state_stops_the_hand_safely_and_fresh_state_recovers(ros_context: Any, spin: Any) -> None:
    sim, driver, client = start(ros_context, spin)
    p = plan(CASE_A)
    handle = client.send(list(JOINT_NAMES), p.joint_positions(), duration=2.0)
    assert wait_for(lambda: client.feedback and client.feedback[-1].elapsed > 0.5, 30.0)
    # the backend stops publishing hand states (its lockstep then stops waiting for the hand)
    assert sim.set_parameters([Parameter("fault_drop_hand_state", value=True)])[0].successful
    res = result_of(handle)
    assert res.status == ABORTED and not res.result.success
    assert "safe stop" in res.result.message and "no joint state" in res.result.message
    assert "/dlr_hand/joint_states" in res.result.message
    assert driver.controller.mode == "faulted"
    # zero torque: the last command is all zeros, and the backend applies none
    assert wait_for(lambda: client.commands and all(e == 0.0 for e in client.commands[-1].effort), 10.0)
    assert wait_for(lambda: np.all(sim.sim.hand_tau20 == 0.0), 10.0)
    # an error on /diagnostics, naming the cause
    assert wait_for(lambda: _driver_diag(client, DiagnosticStatus.ERROR), 10.0)
    err = _driver_diag(client, DiagnosticStatus.ERROR)[-1]
    assert "no joint state" in err.message and err.hardware_id == "dlr_hit_hand_ii"
    # goals are refused while stopped
    refused = result_of(client.send(["index_mcp"], [D(30.0)]))
    assert refused.status == ABORTED and "safe stop" in refused.result.message
    # fresh states: the driver recovers, holds where the hand is, and reports OK again
    n_ok = len(_driver_diag(client, DiagnosticStatus.OK))
    assert sim.set_parameters([Parameter("fault_drop_hand_state", value=False)])[0].successful
    assert wait_for(lambda: driver.controller.mode == "holding", 10.0)
    assert wait_for(lambda: len(_driver_diag(client, DiagnosticStatus.OK)) > n_ok, 10.0)
    res = result_of(client.send(list(JOINT_NAMES), p.joint_positions()))
    assert res.status == SUCCEEDED, res.result.message
    assert np.max(np.abs(np.asarray(res.result.final_error)[ACTUATED])) < HALF_DEG


def test_nan_state_stops_the_hand_safely(ros_context: Any, spin: Any) -> None:
    sim, driver, client = start(ros_context, spin)
    p = plan(CASE_A)
    handle = client.send(list(JOINT_NAMES), p.joint_positions(), duration=2.0)
    assert wait_for(lambda: client.feedback and client.feedback[-1].elapsed > 0.3, 30.0)
    bad_pub = client.create_publisher(JointState, "/dlr_hand/joint_states", STATE_QOS)
    msg = JointState(name=list(JOINT_NAMES), position=[0.3] * 20, velocity=[0.0] * 20)
    msg.position[JOINT_NAMES.index("ring_pip")] = math.nan
    msg.header.stamp = ns_to_stamp(sim.sim.time_ns)
    assert wait_for(lambda: bad_pub.get_subscription_count() > 0, 10.0)
    bad_pub.publish(msg)
    res = result_of(handle)
    assert res.status == ABORTED
    assert "not finite" in res.result.message and "ring_pip" in res.result.message
    assert wait_for(lambda: _driver_diag(client, DiagnosticStatus.ERROR), 10.0)
    # the backend's next (valid) state recovers the driver
    assert wait_for(lambda: driver.controller.mode == "holding", 10.0)
    assert driver.controller.fault is None


def test_feedback_and_goal_start_time(ros_context: Any, spin: Any) -> None:
    sim, driver, client = start(ros_context, spin)
    i = JOINT_NAMES.index("middle_mcp")
    goal = Grasp.Goal()
    goal.target.name = ["middle_mcp", "middle_pip", "middle_dip"]
    goal.target.position = [D(30.0), D(20.0), D(20.0)]
    goal.duration = 0.5
    start_ns = sim.sim.time_ns + 400_000_000
    goal.start_time = ns_to_stamp(start_ns)
    handle = wait_future(client.grasp.send_goal_async(goal, feedback_callback=lambda f: client.feedback.append(
        f.feedback)), 10.0)
    r = result_of(handle).result
    assert r.success, r.message
    assert 0.5 <= r.elapsed < 1.0
    assert abs(r.final_error[i]) < HALF_DEG
    fb = client.feedback
    assert fb and fb[0].elapsed < 0.06 and all(len(f.error) == 20 and list(f.joint_names) == list(JOINT_NAMES)
                                               for f in fb)
    # the motion began at the first cycle at or after start_time (elapsed 0, desired = start, zero
    # torque): the first torque comes one cycle later; before start_time the hand held at rest
    with client.lock:
        cmds = [(stamp_to_ns(m.header.stamp), m.effort[i]) for m in client.commands]
    pushed = [t for t, e in cmds if e != 0.0]
    assert pushed and start_ns < pushed[0] <= start_ns + 4_000_000
    assert any(t < start_ns for t, _ in cmds)

"""ManusDriverNode against the real simulation backend (SimBackendNode), in process, lockstep.

The backend integrates the arm's rigid-body dynamics at 1 kHz with the driver's torques; the
driver runs one control cycle per state (trigger: state) on sim time.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from grasp_common.arm_model import load_arm
from grasp_common.ros import COMMAND_QOS, stamp_to_ns
from manus_driver.node import ManusDriverNode
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from sim_backend.node import SimBackendNode
from support.waiting import wait_for
from test_manus_driver_node import Client, result_of

ARM = load_arm()
PAPER_TARGET_CMC = ARM.ee_to_cmc([-0.1, -0.1])      # the paper's reach point (-0.1, -0.1) m


def start(ros_context, spin, **driver_params):
    backend = SimBackendNode(context=ros_context, parameter_overrides=[
        Parameter("clock_mode", value="lockstep"), Parameter("lockstep_wait_for", value=["arm"]),
        Parameter("object.present", value=False)])
    driver = ManusDriverNode(context=ros_context, parameter_overrides=[
        Parameter(k, value=v) for k, v in {"trigger": "state", "use_sim_time": True, **driver_params}.items()])
    client = Client(ros_context)
    commands: list[tuple[int, list[float]]] = []
    client.create_subscription(JointState, "/manus/joint_commands",
                               lambda m: commands.append((stamp_to_ns(m.header.stamp), list(m.effort))), COMMAND_QOS)
    start.spinner = spin(backend, driver, client)
    assert client.client.wait_for_server(timeout_sec=120.0)
    assert wait_for(lambda: backend.sim.time_ns > 20_000_000, 20.0), "lockstep does not advance"
    return backend, driver, client, commands


def arm_speed(backend):
    _, _, v1, v2 = backend.sim.arm_state
    return float(np.linalg.norm(ARM.jacobian(backend.sim.arm_state[:2]) @ [v1, v2]))


def test_paper_reach_ends_within_1mm_with_tracking_under_5mm(ros_context, spin):
    backend, driver, client, _ = start(ros_context, spin)
    np.testing.assert_allclose(ARM.fk(backend.sim.arm_state[:2]), [-0.1, 0.1], atol=1e-6)   # the paper's start
    res = result_of(client.send(PAPER_TARGET_CMC, duration=2.0, settle=1.0), 120.0)
    r = res.result
    assert res.status == 4 and r.success, r.message
    print(f"paper reach against the backend: final error {r.final_error * 1e3:.4f} mm, "
          f"max tracking error {r.max_error * 1e3:.4f} mm")
    assert r.final_error < 0.001
    assert r.max_error < 0.005
    assert not r.saturated
    assert r.elapsed == pytest.approx(3.0)
    # the backend's own arm agrees
    ee = ARM.fk(backend.sim.arm_state[:2])
    assert np.linalg.norm(ee - [-0.1, -0.1]) < 0.001
    # feedback: x stays on the line, peak desired speed ~ 0.1875 m/s at 1 s
    fb = [f for f in client.feedback if f.phase == "moving"]
    assert max(abs(f.desired.x - PAPER_TARGET_CMC[0]) for f in fb) < 1e-12
    assert max(abs(f.position.x - PAPER_TARGET_CMC[0]) for f in fb) < 0.005


def test_out_of_workspace_and_second_goal_are_refused(ros_context, spin):
    backend, driver, client, _ = start(ros_context, spin)
    res = result_of(client.send(ARM.ee_to_cmc([-0.1, -0.26])))
    assert res.status == 6 and not res.result.success
    assert "0.0600 m outside the workspace" in res.result.message
    first = client.send(PAPER_TARGET_CMC, duration=1.0, settle=0.5)
    assert wait_for(lambda: len(client.feedback) > 0, 20.0)
    second = result_of(client.send(ARM.ee_to_cmc([0.0, 0.0])))
    assert second.status == 6 and "already running" in second.result.message
    res = result_of(first, 120.0)
    assert res.status == 4 and res.result.success, res.result.message


def test_frozen_state_stream_stops_the_arm_and_aborts_then_recovers(ros_context, spin):
    backend, driver, client, commands = start(ros_context, spin)
    handle = client.send(PAPER_TARGET_CMC)
    assert wait_for(lambda: any(f.elapsed > 0.8 for f in client.feedback), 60.0)
    backend.set_parameters([Parameter("fault_freeze_arm_state", value=True)])
    res = result_of(handle, 60.0)
    assert res.status == 6 and not res.result.success
    assert "stale" in res.result.message and "zero torque" in res.result.message, res.result.message
    # zero torque from then on; the arm coasts to rest under its joint friction
    t_abort = backend.sim.time_ns
    assert wait_for(lambda: backend.sim.time_ns > t_abort + 1_500_000_000, 60.0)
    late = [tau for stamp, tau in commands[-50:]]
    assert all(t == [0.0, 0.0] for t in late)
    assert backend.sim.arm_tau == (0.0, 0.0)
    assert arm_speed(backend) < 0.02
    assert wait_for(lambda: any(d.level == DiagnosticStatus.ERROR and "stale" in d.message for d in client.diagnostics), 20.0), \
        [(d.level, d.message) for d in client.diagnostics]
    # goals are refused while stale; fresh states bring the driver back, holding where the arm is
    res = result_of(client.send(PAPER_TARGET_CMC))
    assert res.status == 6 and "no valid arm state" in res.result.message
    backend.set_parameters([Parameter("fault_freeze_arm_state", value=False)])
    assert wait_for(lambda: driver.controller.fault is None, 20.0)
    assert wait_for(lambda: client.diagnostics and client.diagnostics[-1].level == DiagnosticStatus.OK, 20.0)
    res = result_of(client.send(PAPER_TARGET_CMC, duration=1.0, settle=1.0), 120.0)
    assert res.status == 4 and res.result.success, res.result.message


def test_lockstep_runs_are_bit_identical(ros_context, spin):
    runs = []
    for _ in range(2):
        backend, driver, client, commands = start(ros_context, spin)
        res = result_of(client.send(PAPER_TARGET_CMC, duration=0.5, settle=0.5), 60.0)
        r = res.result
        runs.append((res.status, r.final_error, r.max_error, r.final_position.x, r.final_position.y, r.elapsed))
        start.spinner.close()      # stops the executor thread and destroys the three nodes
    assert runs[0] == runs[1]
    assert math.isfinite(runs[0][1]) and runs[0][2] > 0.0

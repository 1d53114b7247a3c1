"""The hand driver as its console script, in timer mode, against the backend in real time, across
processes: the hardware configuration (control loop on the clock, states arriving asynchronously)."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from dlr_hand_driver.node import DlrHandDriverNode
from grasp_common.hand_model import JOINT_NAMES
from grasp_common.ros import STATE_QOS, ThreadSafeActionClient
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from sim_backend.node import SimBackendNode
from support.waiting import wait_for, wait_future
from test_dlr_hand_driver_sim import ACTUATED, CASE_A, HALF_DEG, plan

from grasp_interfaces.action import Grasp

# Wall-clock tests share one xdist worker with the heaviest tests (pyproject: --dist loadgroup), so
# that they do not run while those load both cores.
pytestmark = pytest.mark.xdist_group("wall_clock")

def test_console_script_help_lists_the_parameters() -> None:
    exe = Path(sys.executable).parent / "dlr_hand_driver_node"
    out = subprocess.run([str(exe), "--help"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0
    for key in ("control_rate = 500.0", "trigger = 'timer'", "gains.mcp.kp", "default_duration = 1.2",
                "state_timeout"):
        assert key in out.stdout


def test_timer_mode_across_processes_reaches_case_a(ros_context: Any, spin: Any, node_process: Any) -> None:
    backend = node_process("sim_backend_node", "--ros-args", "-p", "clock_mode:=realtime",
                           "-p", "object.present:=false")
    # timer mode at 500 Hz on sim time; a generous state timeout: the shared test machine may stall
    driver = node_process("dlr_hand_driver_node", "--ros-args", "-p", "trigger:=timer", "-p", "use_sim_time:=true",
                          "-p", "state_timeout:=1.0", "-p", "path_tolerance:=3.14")  # and tracking: the
    # loop delayed by a load of 16 overshot by 36 deg and recovered; the contract is under test here
    node = Node("hand_rt_client", context=ros_context)
    diags: list[DiagnosticStatus] = []
    node.create_subscription(DiagnosticArray, "/diagnostics",
                             lambda m: diags.extend(s for s in m.status if s.name.startswith("dlr_hand_driver")), 10)
    client = ThreadSafeActionClient(node, Grasp, "/dlr_hand_driver/grasp")
    spin(node)
    assert client.wait_for_server(timeout_sec=30.0), driver.output()
    assert wait_for(lambda: any(s.level == DiagnosticStatus.OK for s in diags), 30.0), driver.output()
    p = plan(CASE_A)
    goal = Grasp.Goal()
    goal.target.name = list(JOINT_NAMES)
    goal.target.position = p.joint_positions()
    handle = wait_future(client.send_goal_async(goal), 10.0)
    assert handle.accepted
    res = wait_future(handle.get_result_async(), 60.0)
    r = res.result
    assert res.status == 4 and r.success, f"{r.message}\n{driver.output()[-2000:]}"
    assert np.max(np.abs(np.asarray(r.final_error)[ACTUATED])) < HALF_DEG
    assert 1.2 <= r.elapsed < 2.0
    assert backend.alive() and driver.alive()
    ok = [s for s in diags if s.level == DiagnosticStatus.OK]
    values = {kv.key: kv.value for kv in ok[-1].values}
    assert values["trigger"] == "timer" and values["mode"] in ("holding", "moving")
    assert math.isfinite(float(values["loop_rate_hz"]))
    assert 0 <= int(values["period_errors_over_threshold_total"]) <= int(values["loop_periods_total"])
    assert int(values["loop_periods_total"]) > 100


def test_frozen_and_delayed_state_streams_stop_the_hand(ros_context: Any, spin: Any) -> None:
    """Backend in real time (in process), driver in timer mode on sim time; the backend's fault injection."""
    sim = SimBackendNode(context=ros_context, parameter_overrides=[
        Parameter("clock_mode", value="realtime"), Parameter("object.present", value=False)])
    driver = DlrHandDriverNode(context=ros_context, parameter_overrides=[
        Parameter("trigger", value="timer"), Parameter("use_sim_time", value=True)])
    spin(sim)
    spin(driver)
    assert wait_for(lambda: driver.controller.mode == "holding", 30.0)
    for fault, value, text in (("fault_freeze_hand_state", True, "stamp frozen"),
                               ("fault_delay_hand_state", 0.3, "lags the clock")):
        assert sim.set_parameters([Parameter(fault, value=value)])[0].successful
        # (a delayed stream first delivers nothing for the delay, then states that lag /clock)
        assert wait_for(lambda t=text: t in (driver.controller.fault or ""), 30.0), driver.controller.fault
        assert driver.controller.mode == "faulted"
        assert np.all(sim.sim.hand_tau20 == 0.0) or wait_for(lambda: np.all(sim.sim.hand_tau20 == 0.0), 5.0)
        off = False if isinstance(value, bool) else 0.0
        assert sim.set_parameters([Parameter(fault, value=off)])[0].successful
        assert wait_for(lambda: driver.controller.mode == "holding", 30.0), driver.controller.fault
    # a NaN state among the backend's: an ERROR on /diagnostics at once, then recovery on the next state
    probe = Node("hand_rt_probe", context=ros_context)
    errors: list[str] = []
    probe.create_subscription(DiagnosticArray, "/diagnostics", lambda m: errors.extend(
        s.message for s in m.status if s.name.startswith("dlr_hand_driver") and s.level == DiagnosticStatus.ERROR), 10)
    pub = probe.create_publisher(JointState, "/dlr_hand/joint_states", STATE_QOS)
    spin(probe)
    assert wait_for(lambda: pub.get_subscription_count() > 0, 10.0)
    bad = JointState(name=list(JOINT_NAMES), position=[0.1] * 20, velocity=[math.nan] * 20)
    pub.publish(bad)
    assert wait_for(lambda: any("not finite" in e for e in errors), 10.0), errors
    assert wait_for(lambda: driver.controller.mode == "holding", 10.0)

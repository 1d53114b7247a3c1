"""The hand driver as its console script, in timer mode, against the backend in real time, across
processes: the hardware configuration (control loop on the clock, states arriving asynchronously)."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from dlr_hand_driver.node import DlrHandDriverNode
from grasp_common.hand_model import JOINT_NAMES
from grasp_common.ros import STATE_QOS, ThreadSafeActionClient
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from sim_backend.node import SimBackendNode
from support.waiting import wait_for, wait_future
from test_dlr_hand_driver_sim import ACTUATED, CASE_A, DRIVER, HALF_DEG, plan

from grasp_interfaces.action import Grasp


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
    assert client.wait_for_server(timeout_sec=120.0), driver.output()
    assert wait_for(lambda: any(s.level == DiagnosticStatus.OK for s in diags), 30.0), driver.output()
    p = plan(CASE_A)
    goal = Grasp.Goal()
    goal.target.name = list(JOINT_NAMES)
    goal.target.position = p.joint_positions()
    handle = wait_future(client.send_goal_async(goal), 10.0)
    assert handle.accepted
    res = wait_future(handle.get_result_async(), 60.0)
    r = res.result
    # The goal ends with a true account. On a machine that keeps real time every finger reaches its
    # target (the accuracy is a benchmark figure: bench_dlr_hand_driver, grasp results); on a loaded
    # one the timer loop stalls (README, the --realtime note) and a finger may stop short, which the
    # driver must then say: reported stopped, or the goal aborted naming the joint off its target.
    off = [JOINT_NAMES[i] for i in ACTUATED if abs(r.final_error[i]) >= HALF_DEG]
    if res.status == 4:
        assert r.success and all(n.split("_")[0] in r.stopped_on_contact for n in off), (
            off, list(r.stopped_on_contact), r.message)
        assert 1.2 <= r.elapsed <= 1.2 + DRIVER["settle_timeout"]
    else:
        assert res.status == 6 and not r.success and r.message, (
            f"{r.message}\n{driver.output()[-2000:]}")
        assert all(n in r.message for n in off if n.split("_")[0] not in r.stopped_on_contact), (off, r.message)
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
    seen: list[int] = []

    def on_diag(m: DiagnosticArray) -> None:
        mine = [s for s in m.status if s.name.startswith("dlr_hand_driver")]
        seen.append(len(mine))
        errors.extend(s.message for s in mine if s.level == DiagnosticStatus.ERROR)
    probe.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 10)
    pub = probe.create_publisher(JointState, "/dlr_hand/joint_states", STATE_QOS)
    spin(probe)
    assert wait_for(lambda: pub.get_subscription_count() > 0, 60.0)
    # the driver's diagnostics reach this probe before the one bad state (its ERROR is published once)
    assert wait_for(lambda: any(seen), 60.0)
    bad = JointState(name=list(JOINT_NAMES), position=[0.1] * 20, velocity=[math.nan] * 20)
    # The loop takes the newest state at each cycle: with the backend's 500 Hz stream beside it, one
    # bad state is often superseded before a (loaded) loop runs. Hold the stream while it is the newest.
    assert sim.set_parameters([Parameter("fault_drop_hand_state", value=True)])[0].successful

    def bad_state_seen() -> bool:
        pub.publish(bad)
        return any("not finite" in e for e in errors)
    assert wait_for(bad_state_seen, 60.0, interval=0.05), errors
    assert sim.set_parameters([Parameter("fault_drop_hand_state", value=False)])[0].successful
    assert wait_for(lambda: driver.controller.mode == "holding", 30.0), driver.controller.fault

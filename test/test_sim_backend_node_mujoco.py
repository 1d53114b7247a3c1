"""The backend node on the MuJoCo engine, end to end on loopback: same topics, lockstep bit-identical,
contacts on the surface, scene changes, fault injection, the hold test service, refusals."""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from grasp_common.hand_model import JOINT_NAMES
from grasp_common.ros import LATCHED_QOS, stamp_to_ns
from rclpy.parameter import Parameter
from sim_backend.node import SimBackendNode
from std_msgs.msg import String
from std_srvs.srv import Trigger
from support.waiting import wait_for, wait_future
from test_sim_backend_node import MS, Probe, arm_pd, backend, hand_pd, hand_target, object_at_start_pose

from grasp_interfaces.srv import SetObject


def mujoco_backend(ctx: Any, **params: Any) -> SimBackendNode:
    return backend(ctx, engine="mujoco", **params)


def closing_run(ctx: Any, spin: Any, end_ns: int) -> tuple[Any, ...]:
    """MuJoCo backend + two PD responders; the hand closes on the object placed in it; halts at ``end_ns``."""
    sim = mujoco_backend(ctx, **{"object.position": object_at_start_pose(), "mujoco.object_fixed": True})
    arm = arm_pd(ctx, stop_after_ns=end_ns - 2 * MS, record=True)
    hand = hand_pd(ctx, target=hand_target, stop_after_ns=end_ns - 2 * MS, record=True)
    probe = Probe(ctx)
    spinner = spin(sim, arm, hand, probe)
    assert wait_for(lambda: sim.sim.time_ns >= end_ns, 60.0)
    assert wait_for(lambda: bool(probe.contacts) and stamp_to_ns(probe.contacts[-1].header.stamp) >= end_ns - 20 * MS,
                    10.0)
    result = (sim.sim.time_ns, sim.sim.data.qpos.tobytes(), sim.sim.data.qvel.tobytes(),
              dict(arm.history), dict(hand.history))
    contacts = list(probe.contacts)
    states = list(probe.hand)
    spinner.close()
    return result, contacts, states


def test_lockstep_on_mujoco_is_bit_identical_on_the_same_topics_with_contacts(ros_context: Any, spin: Any) -> None:
    end = 400 * MS
    first, contacts, states = closing_run(ros_context, spin, end)
    second, _, _ = closing_run(ros_context, spin, end)
    assert first[0] == end and first == second          # every state of both runs, bit for bit
    msg = states[-1]
    assert list(msg.name) == list(JOINT_NAMES) and len(msg.position) == len(msg.effort) == 20
    last = [arr for arr in contacts if arr.contacts][-1]
    assert last.header.frame_id == "world"
    fingers = {c.finger for c in last.contacts}
    assert len(fingers & {"index", "middle", "ring", "little"}) >= 3, fingers
    axis = np.array(object_at_start_pose()[:2])
    for c in last.contacts:
        assert c.normal_force >= 0.0 and c.penetration < 2e-3
        if c.finger != "palm":                            # points on the cylinder's side (world)
            assert math.hypot(c.point.x - axis[0], c.point.y - axis[1]) == pytest.approx(0.0224, abs=1e-3)


def test_set_object_and_scene_parameters_on_mujoco(ros_context: Any, spin: Any) -> None:
    sim = mujoco_backend(ros_context)
    probe = Probe(ros_context)
    spin(sim, arm_pd(ros_context), hand_pd(ros_context), probe)
    assert probe.client.wait_for_service(timeout_sec=30.0)
    req = SetObject.Request()
    req.pose.header.frame_id = "world"
    req.pose.pose.position.x, req.pose.pose.position.y = -0.06, -0.25
    req.pose.pose.orientation.w = 1.0
    req.radius, req.height, req.present = 0.03, 0.1, True
    res = wait_future(probe.client.call_async(req))
    assert res.success, res.message
    assert sim.sim.cylinder.radius == 0.03
    pos, _ = sim.sim.object_world_pose()
    assert pos[0] == pytest.approx(-0.06) and pos[1] == pytest.approx(-0.25)
    req.radius = 0.0
    res = wait_future(probe.client.call_async(req))
    assert not res.success and "radius" in res.message and sim.sim.cylinder.radius == 0.03
    for name, value, why in (("object.mass", -0.1, "object.mass must be > 0"),
                             ("object.friction", math.nan, "object.friction"),
                             ("hold.pull_rate", math.inf, "hold.pull_rate must be a finite number > 0")):
        r = sim.set_parameters([Parameter(name, value=value)])[0]
        assert not r.successful and why in r.reason, r.reason
    assert sim.set_parameters([Parameter("object.mass", value=0.5)])[0].successful
    assert sim.sim.model.body_mass[sim.sim._object_body] == pytest.approx(0.5)
    t0 = sim.sim.time_ns
    assert wait_for(lambda: sim.sim.time_ns > t0 + 100 * MS, 20.0)      # lockstep goes on after the rebuild


def test_fault_injection_on_mujoco(ros_context: Any, spin: Any) -> None:
    sim = mujoco_backend(ros_context)
    probe = Probe(ros_context)
    spin(sim, arm_pd(ros_context), hand_pd(ros_context), probe)
    assert wait_for(lambda: sim.sim.time_ns >= 50 * MS, 20.0)
    sim.set_parameters([Parameter("fault_freeze_arm_state", value=True)])
    t1 = sim.sim.time_ns
    n_arm = len(probe.arm)
    assert wait_for(lambda: sim.sim.time_ns > t1 + 100 * MS and len(probe.arm) > n_arm + 20, 20.0)
    with probe.lock:
        frozen = {stamp_to_ns(m.header.stamp) for m in probe.arm[n_arm + 2:]}
    assert len(frozen) == 1 and frozen.pop() <= t1


def test_hold_test_service_on_both_engines(ros_context: Any, spin: Any) -> None:
    builtin = backend(ros_context)
    probe = Probe(ros_context)
    results: list[dict[str, Any]] = []
    probe.create_subscription(String, "/sim_backend/hold_result", lambda m: results.append(json.loads(m.data)),
                              LATCHED_QOS)
    client = probe.create_client(Trigger, "/sim_backend/hold_test")
    spinner = spin(builtin, probe)
    assert client.wait_for_service(timeout_sec=30.0)
    res = wait_future(client.call_async(Trigger.Request()))
    assert not res.success and "not available" in res.message and "builtin" in res.message
    spinner.close()
    # MuJoCo: the object standing on the table, out of the hand: it falls at once when the table goes.
    sim = mujoco_backend(ros_context, **{"hold.hold_time": 0.1, "hold.pull_max": 5.0, "hold.pull_rate": 100.0})
    probe = Probe(ros_context)
    probe.create_subscription(String, "/sim_backend/hold_result", lambda m: results.append(json.loads(m.data)),
                              LATCHED_QOS)
    client = probe.create_client(Trigger, "/sim_backend/hold_test")
    spin(sim, arm_pd(ros_context), hand_pd(ros_context), probe)
    assert client.wait_for_service(timeout_sec=30.0)
    res = wait_future(client.call_async(Trigger.Request()))
    assert res.success, res.message
    assert wait_for(lambda: bool(results), 60.0)
    out = results[-1]
    assert out["id"] == int(res.message) and out["available"] and out["engine"] == "mujoco"
    assert not out["held"] and out["gravity"]["drift_m"] > 0.002
    assert [p["direction"] for p in out["pulls"]] == ["+x", "-x", "+y", "-y", "+z", "-z"]
    assert all(p["slipped"] for p in out["pulls"])
    t0 = sim.sim.time_ns
    assert wait_for(lambda: sim.sim.time_ns > t0 + 50 * MS, 20.0)


def test_unknown_engine_is_refused_with_the_reason(ros_context: Any) -> None:
    with pytest.raises(ValueError, match="engine must be one of builtin, mujoco, got 'bullet'"):
        backend(ros_context, engine="bullet")
    sim = backend(ros_context)
    try:
        r = sim.set_parameters([Parameter("engine", value="mujoco")])[0]
        assert not r.successful and "run time" in r.reason
    finally:
        sim.destroy_node()


def test_an_unstable_model_stops_with_zero_torque_and_an_error_on_diagnostics(ros_context: Any, spin: Any) -> None:
    sim = mujoco_backend(ros_context, diagnostics_rate=0.2)
    probe = Probe(ros_context)
    errors: list[str] = []
    probe.create_subscription(DiagnosticArray, "/diagnostics", lambda m: errors.extend(
        s.message for s in m.status if s.level == DiagnosticStatus.ERROR), 10)
    spin(sim, arm_pd(ros_context), hand_pd(ros_context), probe)
    assert wait_for(lambda: sim.sim.time_ns >= 20 * MS, 20.0)
    sim.sim.set_object_force([0.0, 0.0, 1e300])           # finite, but no model survives it
    assert wait_for(lambda: bool(errors), 20.0)           # published at once, not at the next 0.2 Hz tick
    assert "unstable" in errors[0] and sim.sim.arm_tau == (0.0, 0.0) and not np.any(sim.sim.hand_tau20)
    held = sim.sim.time_ns
    n = len(probe.arm)
    assert wait_for(lambda: len(probe.arm) > n, 5.0) or True   # (states may stop: lockstep cannot advance)
    assert sim.sim.time_ns == held


def test_realtime_on_mujoco_publishes_both_streams_on_their_grids(ros_context: Any, spin: Any) -> None:
    sim = mujoco_backend(ros_context, clock_mode="realtime")
    probe = Probe(ros_context)
    spin(sim, arm_pd(ros_context), hand_pd(ros_context), probe)
    assert wait_for(lambda: len(probe.arm) > 50 and len(probe.hand) > 50, 30.0)
    with probe.lock:
        stamps = [stamp_to_ns(m.header.stamp) for m in probe.hand]
    assert stamps == sorted(stamps) and all(s % (2 * MS) == 0 for s in stamps)
    assert sim.sim.time_ns > 0 and sim.sim.failure is None

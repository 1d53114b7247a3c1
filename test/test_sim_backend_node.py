"""The simulation backend node end to end on loopback: lockstep, commands, scene, faults."""

from __future__ import annotations

import math
import threading
from typing import Any

import numpy as np
import pytest
from grasp_common.arm_model import load_arm
from grasp_common.hand_model import JOINT_NAMES, load_hand
from grasp_common.ros import COMMAND_QOS, LATCHED_QOS, STATE_QOS, ns_to_stamp, stamp_to_ns
from rcl_interfaces.srv import SetParameters
from rclpy.executors import MultiThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from sim_backend.node import SimBackendNode
from sim_backend.responder import PdResponder
from support.waiting import wait_for, wait_future
from visualization_msgs.msg import Marker, MarkerArray

from grasp_interfaces.msg import ContactArray
from grasp_interfaces.srv import SetObject

MS = 1_000_000
ARM_STATE, ARM_CMD = "/manus/joint_states", "/manus/joint_commands"
HAND_STATE, HAND_CMD = "/dlr_hand/joint_states", "/dlr_hand/joint_commands"
ARM = load_arm()
HAND = load_hand()


def backend(ctx: Any, **params: Any) -> SimBackendNode:
    overrides = [Parameter(k, value=v) for k, v in params.items()]
    return SimBackendNode(context=ctx, parameter_overrides=overrides)


def arm_pd(ctx: Any, **kw: Any) -> PdResponder:
    return PdResponder("arm_pd", ARM_STATE, ARM_CMD, kp=20.0, kd=2.0, context=ctx, **kw)


def hand_pd(ctx: Any, **kw: Any) -> PdResponder:
    return PdResponder("hand_pd", HAND_STATE, HAND_CMD, kp=2.0, kd=0.05, context=ctx, **kw)


class Probe(Node):
    """Records states and /clock; publishes commands."""

    def __init__(self, ctx: Any) -> None:
        super().__init__("probe", context=ctx)
        self.lock = threading.Lock()
        self.arm: list[JointState] = []
        self.hand: list[JointState] = []
        self.clock: list[int] = []
        self.contacts: list[ContactArray] = []
        self.markers: list[MarkerArray] = []
        self.create_subscription(JointState, ARM_STATE, self._keep(self.arm), STATE_QOS)
        self.create_subscription(JointState, HAND_STATE, self._keep(self.hand), STATE_QOS)
        self.create_subscription(Clock, "/clock", lambda m: self._add(self.clock, stamp_to_ns(m.clock)), STATE_QOS)
        self.create_subscription(ContactArray, "/sim_backend/contacts", self._keep(self.contacts), 10)
        self.create_subscription(MarkerArray, "/sim_backend/scene_markers", self._keep(self.markers), LATCHED_QOS)
        self.arm_cmd = self.create_publisher(JointState, ARM_CMD, COMMAND_QOS)
        self.client = self.create_client(SetObject, "/sim_backend/set_object")

    def _add(self, store: list[Any], item: Any) -> None:
        with self.lock:
            store.append(item)

    def _keep(self, store: list[Any]) -> Any:
        return lambda msg: self._add(store, msg)

    def command_arm(self, names: list[str], effort: list[float], stamp_ns: int) -> None:
        msg = JointState()
        msg.header.stamp = ns_to_stamp(stamp_ns)
        msg.name = names
        msg.effort = effort
        self.arm_cmd.publish(msg)


def object_at_start_pose(radius: float = 0.0224) -> list[float]:
    """World position of the paper's object placement relative to the hand at the arm's start point."""
    cmc = ARM.start_cmc
    o_h = np.array([radius + HAND.t[0], HAND.y_ref, 0.1087])
    return [float(v) for v in cmc + HAND.R_WH @ o_h]


def test_lockstep_waits_for_every_participant_and_stamps_states_with_sim_time(ros_context: Any, spin: Any) -> None:
    sim = backend(ros_context, lockstep_resend_timeout=0.2)
    arm = arm_pd(ros_context)
    probe = Probe(ros_context)
    spin(sim, arm, probe)
    # Only the arm answers: sim time does not move, the backend republishes the same states.
    assert wait_for(lambda: sim.resends >= 2, 10.0)
    assert sim.sim.time_ns == 0 and arm.answers >= 2
    assert all(stamp_to_ns(m.header.stamp) == 0 for m in list(probe.arm))
    hand = hand_pd(ros_context)
    spin(hand)
    assert wait_for(lambda: sim.sim.time_ns >= 200 * MS, 20.0)
    with probe.lock:
        stamps = [stamp_to_ns(m.header.stamp) for m in probe.hand]
        clock = list(probe.clock)
    assert all(s % (2 * MS) == 0 for s in stamps)
    assert stamps == sorted(stamps) and len(set(stamps)) > 50
    assert set(stamps) <= set(clock)                     # /clock published with every state
    msg = probe.hand[-1]
    assert list(msg.name) == list(JOINT_NAMES)
    assert len(msg.position) == len(msg.velocity) == len(msg.effort) == 20
    assert list(probe.arm[-1].name) == ["shoulder", "elbow"]


def test_paused_lockstep_holds_sim_time_and_resumes(ros_context: Any, spin: Any) -> None:
    sim = backend(ros_context, paused=True)
    arm, hand = arm_pd(ros_context), hand_pd(ros_context)
    probe = Probe(ros_context)
    spin(sim, arm, hand, probe)
    # Paused: both participants answer (and keep answering the re-sent states), time stays at 0.
    assert wait_for(lambda: arm.answers >= 3 and hand.answers >= 3 and len(probe.hand) >= 3, 20.0)
    assert sim.sim.time_ns == 0 and sim.resends == 0  # quiet: no "no answer" warnings
    with probe.lock:
        assert {stamp_to_ns(m.header.stamp) for m in probe.hand} == {0}
    # through the parameter service, as the trial does (in the backend's executor thread)
    params = probe.create_client(SetParameters, "/sim_backend/set_parameters")
    assert params.wait_for_service(timeout_sec=30.0)

    def set_paused(value: bool) -> None:
        req = SetParameters.Request(parameters=[Parameter("paused", value=value).to_parameter_msg()])
        assert wait_future(params.call_async(req), 10.0).results[0].successful

    set_paused(False)
    assert wait_for(lambda: sim.sim.time_ns >= 100 * MS, 20.0)
    set_paused(True)
    held = sim.sim.time_ns
    answers = arm.answers
    assert wait_for(lambda: arm.answers > answers + 2, 20.0)
    assert sim.sim.time_ns == held


def test_lockstep_clock_every_nth_cycle(ros_context: Any, spin: Any) -> None:
    sim = backend(ros_context, lockstep_clock_every=5)
    probe = Probe(ros_context)
    spin(sim, arm_pd(ros_context), hand_pd(ros_context), probe)
    assert wait_for(lambda: sim.sim.time_ns >= 200 * MS, 20.0)
    with probe.lock:
        clock = sorted(set(probe.clock))
        stamps = sorted({stamp_to_ns(m.header.stamp) for m in probe.hand})
    assert all(t % (10 * MS) == 0 for t in clock) and len(clock) > 10   # 100 Hz of sim time
    assert any(t % (10 * MS) for t in stamps)                            # states at 500 Hz
    with pytest.raises(ValueError, match="lockstep_clock_every"):
        backend(ros_context, lockstep_clock_every=0)


def test_realtime_backend_cannot_be_paused(ros_context: Any) -> None:
    sim = backend(ros_context, clock_mode="realtime")
    try:
        res = sim.set_parameters([Parameter("paused", value=True)])[0]
        assert not res.successful and "lockstep" in res.reason
    finally:
        sim.destroy_node()
    with pytest.raises(ValueError, match="lockstep"):
        backend(ros_context, clock_mode="realtime", paused=True)


def test_stale_command_goes_to_zero_torque(ros_context: Any, spin: Any) -> None:
    sim = backend(ros_context, lockstep_wait_for=["hand"], command_timeout=0.05)
    hand = hand_pd(ros_context)
    probe = Probe(ros_context)
    spin(sim, hand, probe)
    assert wait_for(lambda: len(probe.arm) > 10, 10.0)
    t_cmd = sim.sim.time_ns
    probe.command_arm(["shoulder", "elbow"], [1.0, 0.5], t_cmd)
    assert wait_for(lambda: sim.sim.time_ns > t_cmd + 300 * MS, 20.0)
    with probe.lock:
        states = [(stamp_to_ns(m.header.stamp), tuple(m.effort)) for m in probe.arm]
    applied = [s for s, e in states if e == (1.0, 0.5)]
    assert applied, "the command was never applied"
    assert all(s >= t_cmd for s in applied)
    # Zero torque once the command is older than command_timeout (effort shows the torque applied
    # over the step that ended at the state's stamp: one 2 ms cycle).
    late = [e for s, e in states if s > t_cmd + 50 * MS + 2 * MS]
    assert late and all(e == (0.0, 0.0) for e in late)
    assert not sim.commands["arm"].is_fresh(sim.sim.time_ns)


def test_malformed_commands_are_ignored_and_never_applied(ros_context: Any, spin: Any) -> None:
    sim = backend(ros_context, lockstep_wait_for=["hand"], command_timeout=10.0)
    hand = hand_pd(ros_context)
    probe = Probe(ros_context)
    spin(sim, hand, probe)
    assert wait_for(lambda: len(probe.arm) > 10, 10.0)
    t = sim.sim.time_ns
    probe.command_arm(["shoulder", "elbow"], [0.2, 0.1], t)
    assert wait_for(lambda: sim.commands["arm"].accepted == 1, 10.0)
    for names, effort in ((["shoulder", "wrist"], [5.0, 5.0]), (["shoulder", "elbow"], [math.nan, 1.0]),
                          (["shoulder", "elbow"], [5.0]), (["shoulder", "shoulder"], [5.0, 5.0])):
        probe.command_arm(names, effort, sim.sim.time_ns)
    assert wait_for(lambda: sim.commands["arm"].rejected == 4, 10.0)
    n = len(probe.arm)
    assert wait_for(lambda: len(probe.arm) > n + 20, 10.0)
    with probe.lock:
        efforts = {tuple(m.effort) for m in probe.arm[n:]}
    assert efforts == {(0.2, 0.1)}                      # only the valid command's torque, ever
    assert sim.commands["arm"].accepted == 1


class NanResponder(PdResponder):
    """Answers every state with a NaN effort (a broken driver)."""

    def _on_state(self, msg: JointState) -> None:
        cmd = JointState()
        cmd.header.stamp = msg.header.stamp
        cmd.name = msg.name
        cmd.effort = [math.nan] * len(msg.name)
        self._pub.publish(cmd)
        self.answers += 1


def test_a_malformed_answer_still_answers_lockstep_but_is_not_applied(ros_context: Any, spin: Any) -> None:
    sim = backend(ros_context)
    spin(sim, arm_pd(ros_context), NanResponder("hand_nan", HAND_STATE, HAND_CMD, context=ros_context))
    assert wait_for(lambda: sim.sim.time_ns >= 100 * MS, 20.0)
    assert sim.commands["hand"].accepted == 0 and sim.commands["hand"].rejected >= 50
    assert np.all(sim.sim.hand_tau20 == 0.0)


def hand_target(t_ns: int) -> list[float]:
    """The hand closing in 0.5 s (cubic) from the open posture toward MCP 80, PIP = DIP 60 deg."""
    lo = math.radians(5.0)
    closed = np.array([0.0, math.radians(80.0), math.radians(60.0), math.radians(60.0)])
    s = min(t_ns / 0.5e9, 1.0)
    s = 3 * s * s - 2 * s ** 3
    q = np.tile(np.array([0.0, lo, lo, lo]) + s * (closed - np.array([0.0, lo, lo, lo])), 5)
    q[:4] = [HAND.thumb_posture[k] for k in ("abd", "mcp", "pip", "dip")]
    return [float(v) for v in q]


def run_closing_trial(ctx: Any, spin: Any, end_ns: int, executor_cls: Any = None) -> tuple[Any, ...]:
    """Backend + two PD responders; the hand closes on the object; runs to ``end_ns`` and halts there."""
    sim = backend(ctx, **{"object.position": object_at_start_pose()})
    arm = arm_pd(ctx, stop_after_ns=end_ns - 2 * MS, record=True)     # the state at end_ns goes unanswered
    hand = hand_pd(ctx, target=hand_target, stop_after_ns=end_ns - 2 * MS, record=True)
    probe = Probe(ctx)
    spinner = spin(sim, arm, hand, probe, executor_cls=executor_cls)
    assert wait_for(lambda: sim.sim.time_ns >= end_ns, 60.0)
    assert wait_for(lambda: bool(probe.contacts) and stamp_to_ns(probe.contacts[-1].header.stamp) >= end_ns - 20 * MS,
                    5.0)
    result = (sim.sim.time_ns, sim.sim.arm_state, sim.sim.hand_q.tobytes(), sim.sim.hand_v.tobytes(),
              dict(arm.history), dict(hand.history), [c.finger + c.link for c in sim.sim.contacts])
    contacts = list(probe.contacts)
    spinner.close()
    return result, contacts


def test_lockstep_runs_are_bit_identical_and_report_contacts(ros_context: Any, spin: Any) -> None:
    end = 600 * MS
    first, contacts = run_closing_trial(ros_context, spin, end)
    second, _ = run_closing_trial(ros_context, spin, end)
    assert first[0] == end and second[0] == end
    assert first == second                                # every state of both runs, bit for bit
    # The same on the EventsExecutor; and on a MultiThreadedExecutor, over a shorter run: with
    # timers in the graph it is ~10x slower (rclpy #1452), and on a loaded machine a 0.6 s run on it
    # can take minutes.
    third, _ = run_closing_trial(ros_context, spin, end, EventsExecutor)
    assert third == first
    short = 100 * MS
    single_short, _ = run_closing_trial(ros_context, spin, short)
    multi_short, _ = run_closing_trial(ros_context, spin, short, MultiThreadedExecutor)
    assert single_short[0] == short and multi_short == single_short
    assert sorted(first[5]) == list(range(0, end, 2 * MS))   # every cycle's state answered
    fingers = {c.finger for arr in contacts for c in arr.contacts}
    assert {"index", "middle", "ring", "little"} <= fingers
    last = [arr for arr in contacts if arr.contacts][-1]
    assert last.header.frame_id == "world"
    assert all(c.normal_force >= 0.0 and c.penetration < 1e-4 for c in last.contacts)
    axis = np.array(object_at_start_pose()[:2])
    for c in last.contacts:                               # points on the cylinder's surface (world)
        assert math.hypot(c.point.x - axis[0], c.point.y - axis[1]) == pytest.approx(0.0224, abs=1e-6)


def test_set_object_service_parameters_and_markers(ros_context: Any, spin: Any) -> None:
    sim = backend(ros_context)
    probe = Probe(ros_context)
    spin(sim, probe)
    assert probe.client.wait_for_service(timeout_sec=30.0)
    req = SetObject.Request()
    req.pose.header.frame_id = "world"
    req.pose.pose.position.x, req.pose.pose.position.y = -0.06, -0.25
    req.pose.pose.orientation.w = 1.0
    req.radius, req.height, req.present = 0.03, 0.1, True
    res = wait_future(probe.client.call_async(req))
    assert res.success, res.message
    assert sim.sim.cylinder.radius == 0.03 and sim.sim.cylinder.position == (-0.06, -0.25, 0.0)
    assert sim.get_parameter("object.radius").value == 0.03

    def last_object_marker() -> Marker | None:
        with probe.lock:
            for arr in reversed(probe.markers):
                for m in arr.markers:
                    if m.ns == "object":
                        return m
        return None

    assert wait_for(lambda: (m := last_object_marker()) is not None and m.scale.x == pytest.approx(0.06), 10.0)
    m = last_object_marker()
    assert m is not None and m.type == Marker.CYLINDER and m.scale.z == pytest.approx(0.1)
    for bad, why in (({"radius": -1.0}, "radius"), ({"frame": "map"}, "frame")):
        r = SetObject.Request()
        r.pose.header.frame_id = str(bad.get("frame", "world"))
        r.pose.pose.orientation.w = 1.0
        r.radius = float(bad.get("radius", 0.02))
        r.height, r.present = 0.1, True
        res = wait_future(probe.client.call_async(r))
        assert not res.success and why in res.message
    assert sim.sim.cylinder.radius == 0.03                # unchanged by the refused requests
    r = SetObject.Request()
    r.present = False
    assert wait_future(probe.client.call_async(r)).success
    assert not sim.sim.cylinder.present
    assert wait_for(lambda: (m := last_object_marker()) is not None and m.action == Marker.DELETE, 10.0)


def test_read_only_parameters_and_bad_values_are_refused(ros_context: Any) -> None:
    sim = backend(ros_context)
    try:
        res = sim.set_parameters([Parameter("physics_rate", value=2000)])[0]
        assert not res.successful and "run time" in res.reason
        res = sim.set_parameters([Parameter("fault_delay_arm_state", value=-1.0)])[0]
        assert not res.successful and "fault_delay_arm_state" in res.reason
        res = sim.set_parameters([Parameter("object.radius", value=0.0)])[0]
        assert not res.successful and "radius" in res.reason
        assert sim.set_parameters([Parameter("command_timeout", value=0.1)])[0].successful
        assert sim.commands["arm"].timeout_ns == 100 * MS
    finally:
        sim.destroy_node()


def test_fault_injection_drop_freeze_delay_noise_at_run_time(ros_context: Any, spin: Any) -> None:
    sim = backend(ros_context)
    probe = Probe(ros_context)
    spin(sim, arm_pd(ros_context), hand_pd(ros_context), probe)
    assert wait_for(lambda: sim.sim.time_ns >= 50 * MS, 20.0)

    def after(t0: int, store: list[JointState]) -> list[JointState]:
        with probe.lock:
            return [m for m in store if stamp_to_ns(m.header.stamp) > t0]

    # Drop the hand stream: no hand states, the arm and sim time go on (the hand is not awaited).
    assert sim.set_parameters([Parameter("fault_drop_hand_state", value=True)])[0].successful
    t0 = sim.sim.time_ns
    n_hand = len(probe.hand)
    assert wait_for(lambda: sim.sim.time_ns > t0 + 100 * MS and len(after(t0 + 100 * MS, probe.arm)) > 5, 20.0)
    assert all(stamp_to_ns(m.header.stamp) <= t0 + 2 * MS for m in probe.hand[n_hand:])
    # Stale hand commands: zero torque.
    assert not sim.commands["hand"].is_fresh(sim.sim.time_ns)
    sim.set_parameters([Parameter("fault_drop_hand_state", value=False)])
    # Freeze the arm stream: the same message again and again, sim time still advancing.
    sim.set_parameters([Parameter("fault_freeze_arm_state", value=True)])
    t1 = sim.sim.time_ns
    n_arm = len(probe.arm)
    assert wait_for(lambda: sim.sim.time_ns > t1 + 100 * MS and len(probe.arm) > n_arm + 20, 20.0)
    with probe.lock:
        frozen = {stamp_to_ns(m.header.stamp) for m in probe.arm[n_arm + 2:]}
    assert len(frozen) == 1 and frozen.pop() <= t1
    sim.set_parameters([Parameter("fault_freeze_arm_state", value=False)])
    # Delay the arm stream by 20 ms: its stamps lag /clock by 20 ms.
    sim.set_parameters([Parameter("fault_delay_arm_state", value=0.02), Parameter("fault_noise_position_std",
                                                                                 value=0.001)])
    t2 = sim.sim.time_ns
    assert wait_for(lambda: len(after(t2 + 100 * MS, probe.arm)) > 10, 20.0)
    with probe.lock:
        clock = list(probe.clock)
        arm_stamps = [stamp_to_ns(m.header.stamp) for m in probe.arm]
        hand_pos = [m.position[5] for m in probe.hand[-20:]]
    late = [s for s in arm_stamps if s > t2 + 100 * MS]
    assert all(s + 20 * MS in set(clock) for s in late)
    assert max(clock) >= max(late) + 20 * MS
    assert len(set(hand_pos)) > 1                       # noisy positions (the fingers are at rest)
    sim.set_parameters([Parameter("fault_delay_arm_state", value=0.0),
                        Parameter("fault_noise_position_std", value=0.0)])
    assert not any(f.active for f in sim.faults.values())


def test_console_script_runs_in_its_own_process_and_stops_cleanly(ros_context: Any, spin: Any,
                                                                  node_process: Any) -> None:
    proc = node_process("sim_backend_node", "--ros-args", "-p", "clock_mode:=realtime", "-p",
                        "object.radius:=0.03")
    probe = Probe(ros_context)
    spin(probe)
    assert wait_for(lambda: len(probe.clock) > 50 and len(probe.hand) > 10, 20.0), proc.output()
    with probe.lock:
        assert probe.clock == sorted(probe.clock)
    assert wait_for(lambda: any(m.ns == "object" and m.scale.x == pytest.approx(0.06)
                                for arr in list(probe.markers) for m in arr.markers), 10.0)
    assert proc.stop() == 0, proc.output()
    assert "Traceback" not in proc.output()

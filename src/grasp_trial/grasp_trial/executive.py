"""The trial executive node: plan, reach, settle, grasp, while recording every topic of the trial.

The trial runs as one coroutine on the executor (``run_trial``): it awaits the planner's service
and the drivers' actions, so it works on any executor, with the other nodes in the same process or
in their own. The reach is scheduled at a start time on the control grid of the trial's clock (sim
time, or on the hardware the node clock the drivers share); in simulation the grasp at exactly
``reach start + duration + settle``, so that a lockstep trial is deterministic, on the hardware a
start lead after the reach's success. Every event and recorded message is on that one clock.
"""

from __future__ import annotations

import json
import math
import struct
import sys
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from grasp_common.arm_model import ArmModel
from grasp_common.hand_model import load_hand
from grasp_common.ros import LATCHED_QOS, ThreadSafeActionClient, declare_from_yaml, ns_to_stamp
from grasp_planner.conversions import make_request, quaternion_from_axis, response_to_dict
from rcl_interfaces.srv import SetParameters
from rclpy.action import ActionClient
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.task import Future
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger

from grasp_interfaces.action import Grasp, Reach
from grasp_interfaces.srv import PlanGrasp, SetObject
from grasp_trial.grasp_judge import grasp_targets, mcp_squeeze_key
from grasp_trial.hold import parse_result, run_hold, sim_duration
from grasp_trial.recording import Recorder, message_class, offered_qos
from grasp_trial.trial_config import TrialConfig

NS = 1_000_000_000
COMMAND_TOPICS = ("/manus/joint_commands", "/dlr_hand/joint_commands")
"""The drivers' command topics of the hardware contract (README, "Hardware topics")."""
READY_STAMPS = 1000
"""State stamps kept per joint stream for the readiness check (2 s of a 500 Hz stream): a driver is
ready once one of its commands carries the stamp of a state it got (before its first state a driver
on a timer commands zero torque stamped with its clock, which proves nothing)."""
# Types whose serialized form starts with a builtin_interfaces/Time (a header stamp, or the clock).
_STAMPED_TYPES = {"rosgraph_msgs/msg/Clock", "sensor_msgs/msg/JointState", "grasp_interfaces/msg/ContactArray",
                  "diagnostic_msgs/msg/DiagnosticArray"}


class TrialFailure(Exception):
    """A phase of the trial failed; ``phase`` names it."""

    def __init__(self, phase: str, message: str) -> None:
        super().__init__(f"{phase}: {message}")
        self.phase = phase
        self.message = message


@dataclass
class PhaseState:
    """What the main thread watches: the current phase and its wall-clock deadline."""

    name: str = "ready"
    deadline: float = math.inf
    started_wall: float = field(default_factory=time.monotonic)


def _stamp_of(data: bytes) -> int | None:
    """The leading ``builtin_interfaces/Time`` of a little-endian CDR message, in ns."""
    if len(data) < 12 or data[1] != 1:
        return None
    sec, nsec = struct.unpack_from("<iI", data, 4)
    return sec * NS + nsec


def _result_dict(result: Any) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for name in result.get_fields_and_field_types():
        v = getattr(result, name)
        if hasattr(v, "x") and hasattr(v, "y") and hasattr(v, "z"):
            v = [v.x, v.y, v.z]
        elif not isinstance(v, (bool, int, float, str)):
            v = list(v)
        out[name] = v
    return out


class TrialExecutive(Node):
    """Runs one reach-and-grasp trial against the planner and the drivers (and the backend, in simulation).

    Parameters
    ----------
    trial : TrialConfig
        The trial to run.
    arm : ArmModel
        The arm model (start point, CMC from joint states).
    recorder : Recorder, optional
        Where every recorded topic and the trial's events go.
    simulation : bool
        True with the simulation backend: the scene is set and start times are scheduled in sim time.
    run_info : dict
        Describes the run (mode, executor, ...) in the report.
    paused_start : bool
        The backend starts paused (lockstep): scene, plan and goals are placed at a sim time no
        wall-clock timing changes, then the executive resumes it (so runs are bit-identical).
    """

    def __init__(self, trial: TrialConfig, arm: ArmModel, recorder: Recorder | None = None, *,
                 simulation: bool = True, run_info: dict[str, Any] | None = None, quiet: bool = False,
                 paused_start: bool = False, hold: bool = True, **kwargs: Any) -> None:
        super().__init__("trial_executive", **kwargs)
        self.p = declare_from_yaml(self, "trial.yaml", node_name="trial_executive")
        self.hand = load_hand()
        self.trial = trial
        self.arm = arm
        self.recorder = recorder
        self.simulation = simulation
        self.paused = paused_start
        self.quiet = quiet
        self.run_info = run_info or {}
        self.phase = PhaseState()
        self.events: dict[str, dict[str, Any]] = {}
        self.sim_now_ns: int | None = None
        self.arm_state: JointState | None = None
        self.hand_state: JointState | None = None
        self._last_progress = -math.inf
        group = ReentrantCallbackGroup()
        self.plan_client = self.create_client(PlanGrasp, self.p["planner_service"], callback_group=group)
        self.scene_client = self.create_client(SetObject, self.p["set_object_service"], callback_group=group)
        self.sim_params_client = self.create_client(SetParameters, self.p["sim_parameters_service"],
                                                    callback_group=group)
        self.reach_client = ThreadSafeActionClient(self, Reach, self.p["reach_action"], callback_group=group)
        self.grasp_client = ThreadSafeActionClient(self, Grasp, self.p["grasp_action"], callback_group=group)
        self.events_pub = self.create_publisher(String, self.p["events_topic"], 10)
        self._qos_known: set[str] = set()
        if recorder is not None:
            recorder.set_offered_qos(self.p["events_topic"], [offered_qos(self.events_pub.qos_profile)])
        # The hold phase (grasp_trial.hold) and the backend's failure watch (an ERROR on /diagnostics).
        self.hold_enabled = hold and bool(self.p["hold.enabled"]) and simulation
        self.hold_client = self.create_client(Trigger, self.p["hold.service"], callback_group=group)
        self._hold_results: dict[int, Any] = {}
        self.create_subscription(String, self.p["hold.result_topic"], self._on_hold_result, LATCHED_QOS,
                                 callback_group=group)
        self.sim_failure: str | None = None
        self.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, 10, callback_group=group)
        self._arm_topic = next((e.partition(":")[0] for e in self.p["record_topics"] if "/manus/joint_states" in e),
                               "/manus/joint_states")
        self._hand_topic = next((e.partition(":")[0] for e in self.p["record_topics"]
                                 if "/dlr_hand/joint_states" in e), "/dlr_hand/joint_states")
        # Latest stamp recorded per joint stream (states and commands): readiness (each driver's first
        # command: it has joint states of its own) and the recording's catching up with the trial's end.
        self._stream_stamps: dict[str, int] = {}
        recorded = {e.partition(":")[0] for e in self.p["record_topics"]}
        self._commands_awaited = recorded & set(COMMAND_TOPICS)
        self._state_of_command = dict(zip(COMMAND_TOPICS, (self._arm_topic, self._hand_topic), strict=True))
        self._state_stamps: dict[str, deque[int]] = {t: deque(maxlen=READY_STAMPS)
                                                     for t in (self._arm_topic, self._hand_topic)}
        self._answered: set[str] = set()   # command topics with a command stamped as a state of its device
        self._streams_awaited = self._commands_awaited | (recorded & {self._arm_topic, self._hand_topic})
        if simulation:   # the backend's contact samples too (the report counts them up to the trial's end)
            self._streams_awaited |= {e.partition(":")[0] for e in self.p["record_topics"]
                                      if e.partition(":")[2] == "grasp_interfaces/msg/ContactArray"}
        self._subs = []
        for entry in self.p["record_topics"]:
            topic, _, type_name = entry.partition(":")
            cls = message_class(type_name)
            qos = QoSProfile(depth=int(self.p["record_depth"]), reliability=ReliabilityPolicy.RELIABLE)
            self._subs.append(self.create_subscription(cls, topic, self._recorder_cb(topic, type_name), qos,
                                                       raw=True, callback_group=group))
        self.end_ns: int | None = None  # the trial's end (trial time), once known
        # Wall-clock measure of the motion phases (reach start to grasp result), for the benchmark.
        self.motion_start_ns: int | None = None
        self.motion_start_wall: float | None = None
        self.motion_end_wall: float | None = None

    # ------------------------------------------------------------------ hold phase, backend failure
    def _on_hold_result(self, msg: String) -> None:
        result = parse_result(msg.data)
        if result is None:
            return
        waiting = self._hold_results.get(int(result["id"]))
        if isinstance(waiting, Future) and not waiting.done():
            waiting.set_result(result)
        else:
            self._hold_results[int(result["id"])] = result

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.hardware_id == "sim_backend" and status.level == DiagnosticStatus.ERROR and status.message:
                self.sim_failure = self.sim_failure or status.message

    async def _hold_phase(self) -> None:
        """The ``hold`` phase (grasp_trial.hold): the backend's hold test, recorded as the ``hold`` event."""
        self._enter("hold", sim_duration(self.p), wall_timeout=float(self.p["hold.wall_timeout"]))

        async def set_parameters(params: list[Any]) -> tuple[bool, str]:
            resp = await self.sim_params_client.call_async(SetParameters.Request(parameters=params))
            bad = [r.reason for r in resp.results if not r.successful]
            return (not bad, "; ".join(bad))

        async def trigger() -> tuple[bool, str]:
            resp = await self.hold_client.call_async(Trigger.Request())
            return bool(resp.success), str(resp.message)

        async def result_of(test_id: int) -> dict[str, Any]:
            known = self._hold_results.get(test_id)
            if isinstance(known, dict):
                return known
            future: Future = Future()
            self._hold_results[test_id] = future
            return await future  # type: ignore[no-any-return]

        result = await run_hold(self.p, set_parameters, trigger, result_of)
        self.event("hold", **result)
        if result.get("error"):
            raise TrialFailure("hold", str(result["error"]))
        if not result.get("available"):
            self.say(f"[hold] {result.get('reason')}")
            return
        forces = ", ".join(f"{d['direction']} " + ("none" if d["slip_force_n"] is None else f"{d['slip_force_n']:.1f}")
                           for d in result.get("pulls", []))
        self.say(f"[hold] {'held' if result.get('held') else 'NOT held'} under gravity (drift "
                 f"{1e3 * result['gravity']['drift_m']:.3f} mm); slip forces (N): {forces}")

    # ------------------------------------------------------------------ recording and clocks
    def _recorder_cb(self, topic: str, type_name: str) -> Any:
        stamped = type_name in _STAMPED_TYPES
        is_clock = type_name == "rosgraph_msgs/msg/Clock"
        is_arm = topic == self._arm_topic
        is_stream = topic in self._streams_awaited
        qos_known = self._qos_known

        def cb(data: bytes) -> None:
            stamp = _stamp_of(data) if stamped else None
            if is_clock and stamp is not None:
                self.sim_now_ns = stamp
                if self.motion_start_wall is None and self.motion_start_ns is not None and stamp >= self.motion_start_ns:
                    self.motion_start_wall = time.monotonic()
            if is_arm:
                self._arm_raw = data
            if is_stream and stamp is not None:
                self._stream_stamps[topic] = stamp
                if not self._commands_awaited <= self._answered:   # until every driver answered a state
                    if topic in self._state_stamps:
                        self._state_stamps[topic].append(stamp)
                    elif topic in self._state_of_command and stamp in self._state_stamps[self._state_of_command[topic]]:
                        self._answered.add(topic)
            if self.recorder is not None:
                if topic not in qos_known:  # before its first message: the QoS its publishers offer
                    qos_known.add(topic)
                    self.recorder.set_offered_qos(topic, [offered_qos(i.qos_profile)
                                                          for i in self.get_publishers_info_by_topic(topic)])
                # a stamp of 0 is sim time 0, not a missing stamp: one time base for the whole recording
                t = stamp if stamp is not None else self.now_ns()
                self.recorder.write(topic, type_name, data, t)
        return cb

    def now_ns(self) -> int:
        """Trial time: simulation time (from /clock; 0 before the first) in simulation, the node clock otherwise."""
        if self.simulation:
            return self.sim_now_ns if self.sim_now_ns is not None else 0
        return self.get_clock().now().nanoseconds

    def have_states(self) -> bool:
        """Whether both joint-state streams have been seen."""
        return {self._arm_topic, self._hand_topic} <= self._stream_stamps.keys()

    def drivers_commanding(self) -> bool:
        """Whether both drivers have answered a joint state with a command (so both have joint states
        of their own: with one process per node, or on hardware, a driver may discover the state
        publisher after the executive does; see :data:`READY_STAMPS`)."""
        return self._commands_awaited <= self._answered

    def recorded_through(self, t_ns: int) -> bool:
        """Whether every recorded joint stream (states, commands; in simulation the contact samples)
        has a message stamped ``t_ns`` or later: the recording holds the trial up to then (a result
        can overtake the last states)."""
        return all(self._stream_stamps.get(t, -1) >= t_ns for t in self._streams_awaited)

    def latest_arm_state(self) -> JointState | None:
        from rclpy.serialization import deserialize_message

        raw = getattr(self, "_arm_raw", None)
        return deserialize_message(raw, JointState) if raw is not None else None

    def event(self, name: str, publish: bool = True, **data: Any) -> None:
        """Record a trial event (JSON on the events topic, unless ``publish`` is false, and in the recording)."""
        data = {"event": name, "t_s": self.now_ns() / NS, **data}
        self.events[name] = data
        msg = String(data=json.dumps(data))
        if publish:
            self.events_pub.publish(msg)
        if self.recorder is not None:
            self.recorder.write_message(self.p["events_topic"], msg, self.now_ns())

    def say(self, text: str) -> None:
        if not self.quiet:
            print(text, file=sys.stderr, flush=True)

    def _enter(self, phase: str, sim_duration: float | None = None, wall_timeout: float | None = None) -> None:
        if wall_timeout is None:
            wall_timeout = max(self.p["phase_timeout_min"], self.p["phase_timeout_factor"] * (sim_duration or 0.0))
        self.phase = PhaseState(phase, time.monotonic() + wall_timeout)
        what = {"scene": "placing the object in the simulation", "plan": "planning the grasp",
                "home": "moving the arm to the trial's start point", "reach": "reaching (quintic, Cartesian PD)",
                "grasp": "closing the hand (cubic, joint PD)",
                "hold": "testing the grasp (table removed: gravity along the axis; then pulls along +-x, +-y, +-z)"}.get(phase, "")
        self.say(f"[{phase}] {what}".rstrip())

    # ------------------------------------------------------------------ the trial
    def _aligned(self, t_ns: int) -> int:
        grid = int(round(self.p["start_grid"] * NS))
        return -(-t_ns // grid) * grid

    def _start_time(self) -> int:
        """A goal's start time: ``start_lead`` from now on the trial's clock, on the ``start_grid``."""
        return self._aligned(self.now_ns() + int(self.p["start_lead"] * NS))

    def _cmc_now(self) -> np.ndarray | None:
        st = self.latest_arm_state()
        if st is None:
            return None
        q = [st.position[list(st.name).index(n)] for n in self.arm.joint_names]
        return np.asarray(self.arm.ee_to_cmc(self.arm.fk(np.asarray(q))))

    def _progress(self, phase: str, elapsed: float, text: str) -> None:
        if elapsed - self._last_progress >= self.p["progress_period"] or elapsed < self._last_progress:
            self._last_progress = elapsed
            self.say(f"[{phase}] t = {elapsed:5.2f} s  {text}")

    async def _resume(self, phase: str) -> None:
        """Let the paused (lockstep) simulation run: the goals placed so far start at sim times that
        no wall-clock timing changed."""
        if not self.paused:
            return
        req = SetParameters.Request(parameters=[Parameter("paused", value=False).to_parameter_msg()])
        resp = await self.sim_params_client.call_async(req)
        result = resp.results[0] if resp.results else None
        if result is None or not result.successful:
            raise TrialFailure(phase, "the simulation backend did not resume: "
                               + (result.reason if result is not None else "no answer"))
        self.paused = False

    async def _goal(self, client: ActionClient, goal: Any, phase: str, feedback: Any) -> Any:
        handle = await client.send_goal_async(goal, feedback_callback=feedback)
        if not handle.accepted:
            raise TrialFailure(phase, f"the {phase} goal was rejected by {client._action_name} (see its log)")
        return handle

    async def run_trial_task(self) -> dict[str, Any] | BaseException:
        """:meth:`run_trial` as an executor task: its exception is returned, not raised.

        An exception raised out of a task crashes rclpy's EventsExecutor (Jazzy) in some set-ups
        (seen with the executive alone in its process: a segmentation fault).
        """
        try:
            return await self.run_trial()
        except BaseException as exc:  # handed to the caller, which raises it
            return exc

    async def run_trial(self) -> dict[str, Any]:
        """The whole trial; raises :class:`TrialFailure` naming the phase that failed."""
        tr = self.trial
        self.event("trial", config=tr.to_dict(), run=self.run_info)
        # -- scene
        if self.simulation:
            self._enter("scene", wall_timeout=self.p["plan_timeout"])
            req = SetObject.Request(radius=tr.radius, height=tr.height, present=True)
            req.pose.header.frame_id = self.p["world_frame"]
            req.pose.pose.position.x, req.pose.pose.position.y, req.pose.pose.position.z = tr.object_position
            q = quaternion_from_axis(tr.object_axis)
            o = req.pose.pose.orientation
            o.x, o.y, o.z, o.w = (float(v) for v in q)
            resp = await self.scene_client.call_async(req)
            if not resp.success:
                raise TrialFailure("scene", resp.message)
        # -- plan
        self._enter("plan", wall_timeout=self.p["plan_timeout"])
        req = make_request(tr.object_position, tr.radius, axis=tr.object_axis, frame_id=self.p["world_frame"],
                           alpha_mode=tr.alpha_mode, fingers=list(tr.fingers), height=tr.height,
                           formulation=tr.formulation)
        plan_resp = await self.plan_client.call_async(req)
        plan = response_to_dict(plan_resp)
        self.event("plan", **plan)
        if not plan_resp.success:
            raise TrialFailure("plan", plan_resp.message)
        if not plan_resp.reachable:
            raise TrialFailure("plan", f"the planned CMC is out of the arm's reach by {-plan_resp.reach_margin * 1e3:.1f} mm")
        cmc = np.asarray(plan["cmc_m"], dtype=float)
        self.say(f"[plan] CMC ({', '.join(f'{1e3 * v:.1f}' for v in cmc)}) mm, f = {1e3 * plan['objective_m']:.2f} mm, "
                 f"solved in {1e3 * plan['solve_time_s']:.2f} ms")
        # -- home (only when the arm is not at the trial's start point)
        start_cmc = np.asarray(self.arm.ee_to_cmc(np.asarray(tr.start, dtype=float)))
        now_cmc = self._cmc_now()
        if now_cmc is not None and float(np.linalg.norm(now_cmc[:2] - start_cmc[:2])) > self.p["home_tolerance"]:
            self._enter("home", self.p["home_duration"] + tr.settle_time)
            await self._resume("home")  # (a trial that needs this move starts at a wall-timing-dependent time)
            home = Reach.Goal(duration=float(self.p["home_duration"]), settle_time=float(tr.settle_time))
            home.target.header.frame_id = self.p["world_frame"]
            home.target.point.x, home.target.point.y, home.target.point.z = (float(v) for v in start_cmc)
            handle = await self._goal(self.reach_client, home, "home", None)
            res = (await handle.get_result_async()).result
            if not res.success:
                raise TrialFailure("home", res.message)
        # -- reach (+ settle), and the grasp scheduled right after it in simulation
        # Every goal starts at a time given on the trial's clock (sim time, or the node clock that the
        # drivers share on the hardware), so that the report knows when each motion began.
        start_ns = self._start_time()
        reach_goal = Reach.Goal(duration=tr.reach_duration, settle_time=tr.settle_time, start_time=ns_to_stamp(start_ns))
        self.motion_start_ns = start_ns if self.simulation else None
        if not self.simulation:
            self.motion_start_wall = time.monotonic() + (start_ns - self.now_ns()) / NS
        reach_goal.target.header.frame_id = self.p["world_frame"]
        reach_goal.target.point.x, reach_goal.target.point.y, reach_goal.target.point.z = (float(v) for v in cmc)
        start_cmc_now = self._cmc_now()
        self._enter("reach", tr.reach_duration + tr.settle_time)
        self._last_progress = -math.inf

        reach_feedback: dict[str, list[float]] = {"elapsed_s": [], "error_m": []}

        def reach_fb(msg: Any) -> None:
            fb = msg.feedback
            reach_feedback["elapsed_s"].append(float(fb.elapsed))   # the driver's own tracking error, for the plot
            reach_feedback["error_m"].append(float(fb.error))
            self._progress(fb.phase or "reach", fb.elapsed, f"tracking error {1e3 * fb.error:6.2f} mm")

        reach_handle = await self._goal(self.reach_client, reach_goal, "reach", reach_fb)
        self.event("reach_goal", start_ns=start_ns, start_s=start_ns / NS, duration_s=tr.reach_duration, settle_s=tr.settle_time,
                   target=cmc.tolist(), start_cmc=(start_cmc_now if start_cmc_now is not None else start_cmc).tolist())
        grasp_goal = Grasp.Goal(duration=tr.grasp_duration, clamp_to_limits=tr.clamp_to_limits)
        targets = grasp_targets(plan["joints"], bool(plan.get("feasible")), math.radians(self.p["grasp_squeeze_deg"]),
                                {n: self.hand.limits_of(n) for n in plan["joints"]},
                                math.radians(self.p[mcp_squeeze_key(self.run_info.get("engine"))]))
        grasp_goal.target.name = list(targets.keys())
        grasp_goal.target.position = [float(v) for v in targets.values()]
        grasp_handle = None
        grasp_start_ns = 0
        last_fb: dict[str, Any] = {}

        def grasp_fb(msg: Any) -> None:
            fb = msg.feedback
            last_fb["fb"] = fb
            worst = max((abs(e) for e in fb.error), default=0.0)
            self._progress("grasp", fb.elapsed, f"largest joint error {math.degrees(worst):6.2f} deg")

        if self.simulation:
            grasp_start_ns = start_ns + int(round((tr.reach_duration + tr.settle_time) * NS))
            grasp_goal.start_time = ns_to_stamp(grasp_start_ns)
            grasp_handle = await self._goal(self.grasp_client, grasp_goal, "grasp", grasp_fb)
        await self._resume("reach")
        reach_res = (await reach_handle.get_result_async()).result
        end_ns = start_ns + int(round(reach_res.elapsed * NS))
        self.event("reach_result", end_ns=end_ns, end_s=end_ns / NS, feedback=reach_feedback, **_result_dict(reach_res))
        if not reach_res.success:
            if grasp_handle is not None:
                await grasp_handle.cancel_goal_async()
            raise TrialFailure("reach", reach_res.message)
        self.say(f"[reach] done: final error {1e3 * reach_res.final_error:.3f} mm, max {1e3 * reach_res.max_error:.2f} mm")
        # -- grasp
        self._enter("grasp", tr.grasp_duration)
        self._last_progress = -math.inf
        if grasp_handle is None:   # hardware: the hand closes once the reach has succeeded
            grasp_start_ns = self._start_time()
            grasp_goal.start_time = ns_to_stamp(grasp_start_ns)
            grasp_handle = await self._goal(self.grasp_client, grasp_goal, "grasp", grasp_fb)
        self.event("grasp_goal", start_ns=grasp_start_ns, start_s=grasp_start_ns / NS, duration_s=tr.grasp_duration,
                   target=dict(zip(grasp_goal.target.name, grasp_goal.target.position, strict=True)))
        grasp_res = (await grasp_handle.get_result_async()).result
        self.motion_end_wall = time.monotonic()
        grasp_end_ns = grasp_start_ns + int(round(grasp_res.elapsed * NS))
        self.event("grasp_result", end_ns=grasp_end_ns, end_s=grasp_end_ns / NS, **_result_dict(grasp_res))
        self.end_ns = grasp_end_ns
        if self.motion_start_wall is not None:
            self.run_info["motion_sim_s"] = round((grasp_end_ns - start_ns) / NS, 3)   # trial clock (sim or node)
            self.run_info["motion_wall_s"] = round(self.motion_end_wall - self.motion_start_wall, 3)
        if not grasp_res.success:
            raise TrialFailure("grasp", grasp_res.message)
        stopped = ", ".join(grasp_res.stopped_on_contact) or "none"
        self.say(f"[grasp] done: fingers stopped on contact: {stopped}")
        if self.hold_enabled:
            await self._hold_phase()
        self.phase = PhaseState("done")
        return self.events

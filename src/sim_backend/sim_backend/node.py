"""ROS 2 node of the simulation backend: it stands in for the MIT-Manus and the DLR-HIT-Hand II.

Interfaces (names are parameters, see ``config/sim_backend.yaml``):

- publishes ``/manus/joint_states`` and ``/dlr_hand/joint_states`` (sensor_msgs/JointState:
  position, velocity, effort = applied torque; ``header.stamp`` = simulated time of the content)
  and ``/clock`` (rosgraph_msgs/Clock) with every state publication;
- subscribes ``/manus/joint_commands`` and ``/dlr_hand/joint_commands`` (sensor_msgs/JointState,
  ``effort`` in N m by name; ``header.stamp`` = the stamp of the state the command answers);
  malformed commands are ignored with a throttled warning, stale ones mean zero torque
  (:mod:`sim_backend.commands`); while more than one publisher is matched on a command topic its
  device gets zero torque and ``/diagnostics`` an ERROR naming them (:mod:`sim_backend.arbitration`);
- serves ``~/set_object`` (grasp_interfaces/srv/SetObject): place or remove the cylinder (the same
  as setting the ``object.*`` parameters, which it updates);
- publishes ``~/contacts`` (grasp_interfaces/msg/ContactArray) at ``contact_rate`` (sim time),
  ``~/scene_markers`` (visualization_msgs/MarkerArray, transient local: the cylinder and the
  contacts) at ``marker_rate`` and on every scene change, and ``/diagnostics`` at
  ``diagnostics_rate`` (wall time).

Clock modes (``clock_mode``): ``lockstep`` (the protocol of :mod:`sim_backend.timing`: after
publishing the states of time t the node waits for every participant's command stamped >= t,
then integrates ``physics_rate / state_rate`` steps; bit-identical runs) and ``realtime`` (physics
on a steady wall timer, states at ``arm_state_rate`` / ``hand_state_rate``). The node's own timers
always run on the steady clock, whatever ``use_sim_time`` says: it is the source of sim time.

Physics (``engine``, read-only): any :class:`sim_backend.engine.Engine`; the node never branches
on which one runs.

Fault injection (``fault_*`` parameters, settable at run time): :mod:`sim_backend.faults`.
"""

from __future__ import annotations

import json
import math
from array import array
from collections.abc import Callable
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point
from grasp_common.ros import (
    COMMAND_QOS,
    LATCHED_QOS,
    STREAM_WRITER_QOS,
    LivelinessWatch,
    declare_from_yaml,
    ns_to_stamp,
    run_node,
    stamp_to_ns,
)
from grasp_common.text import quote
from grasp_common.urdf import load_description
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger
from visualization_msgs.msg import Marker, MarkerArray

from grasp_interfaces.msg import Contact as ContactMsg
from grasp_interfaces.msg import ContactArray
from grasp_interfaces.srv import SetObject
from sim_backend.arbitration import CommandArbiter
from sim_backend.commands import CommandBuffer, command_timeout_ns, timeout_to_ns
from sim_backend.engine import Engine, build_engine
from sim_backend.faults import FaultInjector, FaultSettings
from sim_backend.hold import HoldSettings, HoldTest, unavailable
from sim_backend.simulator import NS_PER_S, JointSnapshot, step_period_ns
from sim_backend.timing import LockstepGate, RealtimePacer

PARAMS_FILE = "sim_backend.yaml"
NODE_NAME = "sim_backend"
STREAMS = ("arm", "hand")

RUNTIME_PARAMS = frozenset({
    "lockstep_resend_timeout", "command_timeout", "paused",
    "object.present", "object.position", "object.orientation", "object.radius", "object.height",
    "object.mass", "object.friction", "mujoco.table",
    "hold.hold_time", "hold.pull_rate", "hold.pull_max", "hold.slip_threshold", "hold.sample_every",
    "fault_drop_arm_state", "fault_drop_hand_state", "fault_freeze_arm_state", "fault_freeze_hand_state",
    "fault_delay_arm_state", "fault_delay_hand_state", "fault_noise_position_std", "fault_noise_velocity_std",
    "fault_noise_seed",
})
_SCENE_PARAMS = frozenset(n for n in RUNTIME_PARAMS if n.startswith(("object.", "mujoco.")))
_THROTTLE = 2.0  # s between repeated warnings of one kind


def _check_paused(paused: bool, clock_mode: str) -> None:
    """ValueError unless ``paused`` fits ``clock_mode`` (only lockstep time can be held)."""
    if paused and clock_mode != "lockstep":
        raise ValueError("paused: true needs clock_mode lockstep (real time cannot be held)")


def _fault_settings(p: dict[str, Any], stream: str) -> FaultSettings:
    delay = float(p[f"fault_delay_{stream}_state"])
    if not (math.isfinite(delay) and 0.0 <= delay <= 10.0):
        raise ValueError(f"fault_delay_{stream}_state must be in [0, 10] s, got {delay}")
    return FaultSettings(
        drop=bool(p[f"fault_drop_{stream}_state"]),
        freeze=bool(p[f"fault_freeze_{stream}_state"]),
        delay_ns=int(round(delay * NS_PER_S)),
        noise_position_std=float(p["fault_noise_position_std"]),
        noise_velocity_std=float(p["fault_noise_velocity_std"]),
    )


class SimBackendNode(Node):
    """The simulated MIT-Manus + DLR-HIT-Hand II on the hardware topics (see the module docstring)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        p = declare_from_yaml(self, PARAMS_FILE)
        self._params = p
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)

        # -- the physics engine (parameter engine; models from arm_file and hand_file) ----------
        self.sim: Engine = build_engine(p)
        self.frame_id = str(p["frame_id"])

        # -- time -----------------------------------------------------------------------------
        self.clock_mode = str(p["clock_mode"])
        if self.clock_mode not in ("lockstep", "realtime"):
            raise ValueError(f"clock_mode must be 'lockstep' or 'realtime', got {self.clock_mode!r}")
        self._paused = bool(p["paused"])
        _check_paused(self._paused, self.clock_mode)
        step_ns = self.sim.step_ns
        self._cycle_steps = self._steps_per(float(p["state_rate"]), "state_rate")
        self._clock_every = int(p["lockstep_clock_every"])
        if self._clock_every < 1:
            raise ValueError(f"lockstep_clock_every must be an integer >= 1, got {self._clock_every}")
        self._pub_steps = {"arm": self._steps_per(float(p["arm_state_rate"]), "arm_state_rate"),
                           "hand": self._steps_per(float(p["hand_state_rate"]), "hand_state_rate")}
        wait_for = [str(s) for s in p["lockstep_wait_for"] if str(s)]
        unknown = [s for s in wait_for if s not in STREAMS]
        if unknown:
            raise ValueError(f"lockstep_wait_for: unknown stream(s) {unknown}; expected a subset of {list(STREAMS)}")
        self.gate = LockstepGate(wait_for)
        self._resend_ns = timeout_to_ns(float(p["lockstep_resend_timeout"]), "lockstep_resend_timeout")
        self._startup_resend_ns = timeout_to_ns(float(p["lockstep_startup_resend_period"]),
                                                "lockstep_startup_resend_period")
        cmd_timeout = command_timeout_ns(float(p["command_timeout"]))
        self.pacer = RealtimePacer(step_ns, int(p["realtime_max_catchup_steps"]))

        # -- commands, faults -------------------------------------------------------------------
        self.commands = {"arm": CommandBuffer(self.sim.arm_joint_names, cmd_timeout),
                         "hand": CommandBuffer(self.sim.hand_joint_names, cmd_timeout)}
        seed = int(p["fault_noise_seed"])
        self.faults = {s: FaultInjector(_fault_settings(p, s), seed + k) for k, s in enumerate(STREAMS)}

        # -- ROS interfaces ---------------------------------------------------------------------
        topics = {k: str(p[f"topics.{k}"]) for k in ("arm_state", "arm_command", "hand_state", "hand_command",
                                                    "clock", "diagnostics", "robot_description")}
        # A new subscriber of a state topic, or a new publisher of a command topic, gets the current
        # lockstep state again at once (the first publication is often lost before discovery).
        self._state_pub = {s: self.create_publisher(JointState, topics[f"{s}_state"], STREAM_WRITER_QOS,
                                                    event_callbacks=PublisherEventCallbacks(matched=self._on_matched))
                           for s in STREAMS}
        self._clock_pub = self.create_publisher(ClockMsg, topics["clock"], STREAM_WRITER_QOS)
        self._contacts_pub = self.create_publisher(ContactArray, "~/contacts", STREAM_WRITER_QOS)
        self._markers_pub = self.create_publisher(MarkerArray, "~/scene_markers", LATCHED_QOS)
        self._diag_pub = self.create_publisher(DiagnosticArray, topics["diagnostics"], 10)
        self._command_topics = {"arm": topics["arm_command"], "hand": topics["hand_command"]}
        self.arbiters = {s: CommandArbiter(self._command_topics[s], s, drain=COMMAND_QOS.depth) for s in STREAMS}
        # the liveliness of the command publishers (arbitration counts live ones), on a node no executor spins
        self._liveliness_node = Node(f"{self.get_name()}_liveliness", context=self.context,
                                     start_parameter_services=False)
        self._liveliness = {s: LivelinessWatch(self._liveliness_node, JointState, self._command_topics[s],
                                               float(p["command_liveliness_lease"])) for s in STREAMS}
        self._msgs = {s: JointState() for s in STREAMS}
        self._msgs["arm"].name = list(self.sim.arm_joint_names)
        self._msgs["hand"].name = list(self.sim.hand_joint_names)
        self._clock_msg = ClockMsg()
        self._subs = {
            s: self.create_subscription(JointState, topics[f"{s}_command"], self._command_cb(s), COMMAND_QOS,
                                        event_callbacks=SubscriptionEventCallbacks(matched=self._matched_cb(s)))
            for s in STREAMS}
        self._srv = self.create_service(SetObject, "~/set_object", self._on_set_object)
        self._hold_srv = self.create_service(Trigger, "~/hold_test", self._on_hold_test)
        self._hold_pub = self.create_publisher(String, "~/hold_result", LATCHED_QOS)
        # the robot description (URDF) of the simulated arm and hand, latched, as robot_state_publisher offers it
        self._description_pub = self.create_publisher(String, topics["robot_description"], LATCHED_QOS)
        self._description_pub.publish(String(data=load_description(
            str(p["robot_description_file"]), arm_file=str(p["arm_file"]), hand_file=str(p["hand_file"]))))
        self._hold: HoldTest | None = None
        self._hold_requests = 0
        self._failure_reported = False
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)

        # -- bookkeeping --------------------------------------------------------------------------
        self._contact_steps = self._rate_steps(float(p["contact_rate"]), "contact_rate")
        self._marker_steps = self._rate_steps(float(p["marker_rate"]), "marker_rate")
        self._next_pub = {"arm": 0, "hand": 0}
        self._next_contact = 0
        self._next_marker = 0
        self._cycle_wall_ns = 0
        self._warn_wall_ns = 0
        self._last_published: dict[str, JointState | None] = {"arm": None, "hand": None}
        self.resends = 0
        self.cycles = 0
        self._diag_wall_ns = self._steady.now().nanoseconds
        self._diag_sim_ns = 0
        self._warned: dict[str, int] = {}

        rate = float(p["diagnostics_rate"])
        if rate > 0.0:
            self._diag_timer = self.create_timer(1.0 / rate, self.publish_diagnostics, clock=self._steady)
        self._publish_markers()
        if self.clock_mode == "lockstep":
            self._idle_timer = self.create_timer(self._cycle_steps * step_ns / NS_PER_S, self._on_idle,
                                                 clock=self._steady, autostart=False)
            period = min(self._resend_ns / 4.0, float(self._startup_resend_ns)) / NS_PER_S
            self._resend_timer = self.create_timer(max(period, 0.001), self._on_resend_check, clock=self._steady)
            self._publish_cycle()
        else:
            period = min(self._pub_steps.values()) * step_ns / NS_PER_S
            self._rt_timer = self.create_timer(period, self._on_realtime_tick, clock=self._steady)
            # The pacer anchors sim time to the wall clock at the first tick (when spinning begins).
            self._publish_due(force=True)
        rate = self.sim.step_ns
        self.get_logger().info(
            f"sim backend: engine {self.sim.name}, clock_mode {self.clock_mode}, physics {NS_PER_S // rate} Hz, "
            + (f"states every {self._cycle_steps} steps, waiting for {list(self.gate.wait_for)}"
               if self.clock_mode == "lockstep" else
               f"arm states every {self._pub_steps['arm']} steps, hand states every {self._pub_steps['hand']}")
            + f", object {'present' if self.sim.cylinder.present else 'absent'}")

    # ------------------------------------------------------------------ helpers
    def _steps_per(self, rate: float, name: str) -> int:
        period = step_period_ns(rate, name)
        if period % self.sim.step_ns:
            raise ValueError(f"{name} = {rate} Hz must divide physics_rate = {NS_PER_S // self.sim.step_ns} Hz")
        return period // self.sim.step_ns

    def _rate_steps(self, rate: float, name: str) -> int:
        if not (math.isfinite(rate) and rate > 0.0):
            raise ValueError(f"{name} must be > 0 Hz, got {rate}")
        return max(1, int(round(NS_PER_S / rate / self.sim.step_ns)))

    def _warn(self, key: str, text: str) -> None:
        """A warning throttled per ``key`` (rclpy's throttling is per call site, and this is one site)."""
        now = self._steady.now().nanoseconds
        if now - self._warned.get(key, -(1 << 62)) >= _THROTTLE * NS_PER_S:
            self._warned[key] = now
            self.get_logger().warning(text)

    # ------------------------------------------------------------------ publishing
    def _fill(self, stream: str, snap: JointSnapshot | None) -> JointState | None:
        """The message to publish for ``stream`` now (fault injection applied), or None."""
        injector = self.faults[stream]
        if snap is None:
            if stream == "arm":
                snap = self.sim.arm_snapshot()
            else:
                snap = self.sim.hand_snapshot()
        snap = injector.process(snap)
        if snap is None:
            return None
        msg = self._msgs[stream]
        msg.header.stamp = ns_to_stamp(snap.stamp_ns)
        # array('d'): the message's setters take it as is (a list is checked value by value, every cycle)
        msg.position = array("d", snap.position)
        msg.velocity = array("d", snap.velocity)
        msg.effort = array("d", snap.effort)
        return msg

    def _publish_states(self, streams: tuple[str, ...]) -> dict[str, int | None]:
        published: dict[str, int | None] = {}
        now = self.sim.time_ns
        for s in streams:
            snap: JointSnapshot | None = None
            if s == "hand":
                pos, vel, eff = self.sim.hand_arrays()
                snap = JointSnapshot(now, pos.tolist(), vel.tolist(), eff.tolist())  # type: ignore[arg-type]
            msg = self._fill(s, snap)
            if msg is None:
                published[s] = None
                self._last_published[s] = None
                continue
            self._state_pub[s].publish(msg)
            self._last_published[s] = msg
            published[s] = stamp_to_ns(msg.header.stamp)
        if self.clock_mode != "lockstep" or self.cycles % self._clock_every == 0:
            self._clock_msg.clock = ns_to_stamp(now)
            self._clock_pub.publish(self._clock_msg)
        self._publish_side_outputs()
        return published

    def _publish_side_outputs(self) -> None:
        steps = self.sim.steps
        if steps >= self._next_contact:
            self._next_contact = steps + self._contact_steps
            self._publish_contacts()
        if steps >= self._next_marker:
            self._next_marker = steps + self._marker_steps
            self._publish_markers()

    def _publish_contacts(self) -> None:
        msg = ContactArray()
        msg.header.stamp = ns_to_stamp(self.sim.time_ns)
        msg.header.frame_id = self.frame_id
        for c in self.sim.world_contacts():
            p = c.point
            msg.contacts.append(ContactMsg(finger=c.finger, link=c.link, joint=c.joint,
                                           point=Point(x=p[0], y=p[1], z=p[2]),
                                           normal_force=float(c.normal_force), penetration=float(c.penetration)))
        self._contacts_pub.publish(msg)

    def _publish_markers(self) -> None:
        stamp = ns_to_stamp(self.sim.time_ns)
        arr = MarkerArray()
        cyl = self.sim.cylinder
        m = Marker()
        m.header.stamp = stamp
        m.header.frame_id = self.frame_id
        m.ns = "object"
        m.id = 0
        pose = self.sim.object_world_pose()
        if pose is not None:
            m.type = Marker.CYLINDER
            m.action = Marker.ADD
            m.pose.position.x, m.pose.position.y, m.pose.position.z = (float(v) for v in pose[0])
            q = np.asarray(pose[1], dtype=float)
            q = q / np.linalg.norm(q)
            m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z, m.pose.orientation.w = (
                float(v) for v in q)
            m.scale.x = m.scale.y = 2.0 * float(cyl.radius)
            m.scale.z = float(cyl.height)
            m.color.r, m.color.g, m.color.b, m.color.a = 0.2, 0.5, 0.9, 0.6
        # Clear first (RViz versions differ on whether DELETEALL honours ns), then add everything.
        clear = Marker()
        clear.header = m.header
        clear.ns = "contacts"
        clear.action = Marker.DELETEALL
        arr.markers.append(clear)
        if pose is None:
            m.action = Marker.DELETE
        arr.markers.append(m)
        for i, c in enumerate(self.sim.world_contacts()):
            p = c.point
            cm = Marker()
            cm.header = m.header
            cm.ns = "contacts"
            cm.id = i
            cm.type = Marker.SPHERE
            cm.action = Marker.ADD
            cm.pose.position.x, cm.pose.position.y, cm.pose.position.z = p
            cm.pose.orientation.w = 1.0
            size = 0.004 + 0.002 * min(float(c.normal_force), 5.0)
            cm.scale.x = cm.scale.y = cm.scale.z = size
            cm.color.r, cm.color.g, cm.color.b, cm.color.a = 1.0, 0.2, 0.1, 0.9
            arr.markers.append(cm)
        self._markers_pub.publish(arr)

    # ------------------------------------------------------------------ lockstep
    def _publish_cycle(self) -> None:
        """Publish the states of the current time and start waiting for the participants' answers."""
        published = self._publish_states(STREAMS)
        self.gate.begin(published)
        self._cycle_wall_ns = self._warn_wall_ns = self._steady.now().nanoseconds
        self.cycles += 1
        if self.gate.awaited:
            if not self._idle_timer.is_canceled():
                self._idle_timer.cancel()
        elif self._idle_timer.is_canceled():
            self._idle_timer.reset()

    def _advance(self) -> None:
        """Integrate one lockstep cycle and publish its states; nothing while paused."""
        if self._paused or self.sim.failure is not None:
            return
        self._integrate(self._cycle_steps)
        self._publish_cycle()

    def _integrate(self, n: int) -> None:
        """``n`` physics steps with the current commands' torques (and the hold test's forces, when on)."""
        hold = self._hold
        if hold is not None:
            hold.before_cycle(self.sim)
        now = self.sim.time_ns
        self.sim.step(n, self.commands["arm"].torque(now), self.commands["hand"].torque(now))
        if hold is not None:
            hold.after_cycle(self.sim)
            if hold.done:
                self._hold = None
                self._hold_pub.publish(String(data=json.dumps(hold.result)))
                self.get_logger().info(f"hold test {hold.request_id} done at sim time {self.sim.time_ns / NS_PER_S:.3f} s")
        if self.sim.failure is not None and not self._failure_reported:
            self._failure_reported = True
            self.get_logger().error(self.sim.failure)
            self.publish_diagnostics()

    def _on_idle(self) -> None:
        """Lockstep with nobody to wait for: advance at the wall clock's pace."""
        if not self.gate.awaited:
            self._advance()

    def _republish(self) -> None:
        """Send the current cycle's states (same stamps) and /clock again."""
        for s in STREAMS:
            msg = self._last_published[s]
            if msg is not None:
                self._state_pub[s].publish(msg)
        self._clock_pub.publish(self._clock_msg)
        self._cycle_wall_ns = self._steady.now().nanoseconds

    def _on_matched(self, info: Any) -> None:
        if self.clock_mode == "lockstep" and info.current_count_change > 0 and not self.gate.ready:
            self._republish()

    def _matched_cb(self, stream: str) -> Callable[[Any], None]:
        def callback(info: Any) -> None:
            self._arbitrate(stream)
            self._on_matched(info)
        return callback

    def _arbitrate(self, stream: str, publish: bool = True) -> bool:
        """Update the command arbitration of ``stream`` (log a change, and publish the diagnostics
        at once if ``publish``); True while its commands must be refused."""
        arbiter = self.arbiters[stream]
        matched = self._subs[stream].get_publisher_count()
        watch = self._liveliness[stream]
        if matched > 1:
            not_alive = watch.not_alive()
        else:   # one publisher cannot conflict: no liveliness reader (it costs every command a DDS wake-up)
            watch.release()
            not_alive = 0
        change = arbiter.update(matched, not_alive)
        renamed = False
        # graph queries: not at every command, but until every publisher of a conflict is named
        if change is not None or arbiter.unnamed or (arbiter.conflict and not publish):
            renamed = arbiter.set_nodes([f"{i.node_namespace.rstrip('/')}/{i.node_name}"
                                         for i in self.get_publishers_info_by_topic(arbiter.topic)])
        if change is None and renamed and arbiter.conflict and publish:
            self.get_logger().error(arbiter.problem() or "")
            self.publish_diagnostics()   # the ERROR naming the publishers, as soon as the graph has them
        if change is not None:
            if change.conflict:
                self.commands[stream].clear()
                self.get_logger().error(arbiter.problem() or change.text)
            else:
                self.get_logger().info(change.text)
            if publish:
                self.publish_diagnostics()
        return arbiter.conflict

    def _on_resend_check(self) -> None:
        now = self._steady.now().nanoseconds
        if self._paused:  # time held: keep the current states coming for late joiners, quietly
            if now - self._cycle_wall_ns >= self._startup_resend_ns:
                self._republish()
            return
        if not self.gate.awaited or self.gate.ready:
            return
        if self.sim.steps == 0:
            # Start-up: the first states are often lost before discovery completes; repeat them
            # often until every participant has answered once, and warn at the usual timeout.
            if now - self._cycle_wall_ns >= self._startup_resend_ns:
                self._republish()
            if now - self._warn_wall_ns < self._resend_ns:
                return
        elif now - self._cycle_wall_ns < self._resend_ns:
            return
        else:
            self._republish()
        self._warn_wall_ns = now
        self.resends += 1
        self._warn("lockstep", f"lockstep: no answer at sim time {self.sim.time_ns / NS_PER_S:.3f} s from "
                   f"{', '.join(self._command_topics[s] for s in self.gate.pending)} within "
                   f"{self._resend_ns / NS_PER_S:g} s; republished the same states")

    # ------------------------------------------------------------------ realtime
    def _on_realtime_tick(self) -> None:
        n, slipped = self.pacer.due(self._steady.now().nanoseconds, self.sim.steps)
        if slipped:
            self._warn("realtime", f"realtime: the machine cannot keep up; sim time slipped {self.pacer.slipped_ns / 1e6:.1f} ms "
                       "behind wall time so far")
        # Integrate up to each publication instant in turn, so that every state lies on its stream's
        # grid (several per tick when catching up), each with the torques fresh at its start.
        while n > 0:
            k = min(n, min(self._next_pub.values()) - self.sim.steps)
            if k > 0:
                if self.sim.failure is not None:
                    return
                self._integrate(k)
                n -= k
            self._publish_due()

    def _publish_due(self, force: bool = False) -> None:
        steps = self.sim.steps
        due = tuple(s for s in STREAMS if force or steps >= self._next_pub[s])
        if not due:
            return
        for s in due:
            k = self._pub_steps[s]
            self._next_pub[s] = (steps // k + 1) * k
        self._publish_states(due)

    # ------------------------------------------------------------------ commands
    def _command_cb(self, stream: str) -> Callable[[JointState], None]:
        buffer = self.commands[stream]
        topic = self._command_topics[stream]
        lockstep = self.clock_mode == "lockstep"
        gate = self.gate

        def callback(msg: JointState) -> None:
            stamp = stamp_to_ns(msg.header.stamp)
            if lockstep:
                req = gate.required_stamp(stream)
                if req is not None and stamp < req:
                    return  # an answer to an earlier state (e.g. after a resend): superseded
            self._arbitrate(stream)
            if not self.arbiters[stream].admit():
                buffer.clear()  # more than one commander: zero torque (the answer still counts for lockstep)
                self.arbiters[stream].ignored += 1
            elif (error := buffer.offer(msg.name, msg.effort, stamp, self.sim.time_ns)) is not None:
                self._warn(f"malformed {stream}", f"ignored a malformed command on {topic}: {error}")
            if lockstep and gate.answer(stream, stamp) and gate.ready:
                self._advance()

        return callback

    # ------------------------------------------------------------------ scene
    def _on_set_object(self, request: SetObject.Request, response: SetObject.Response) -> SetObject.Response:
        frame = request.pose.header.frame_id
        if frame not in ("", self.frame_id):
            response.success = False
            response.message = f"object pose must be in frame '{self.frame_id}' (or empty), got {quote(frame)}"
            return response
        pos = request.pose.pose.position
        ori = request.pose.pose.orientation
        params = [
            Parameter("object.present", value=bool(request.present)),
            Parameter("object.position", value=[float(pos.x), float(pos.y), float(pos.z)]),
            Parameter("object.orientation", value=[float(ori.x), float(ori.y), float(ori.z), float(ori.w)]),
            Parameter("object.radius", value=float(request.radius)),
            Parameter("object.height", value=float(request.height)),
        ]
        result = self.set_parameters_atomically(params)
        response.success = bool(result.successful)
        response.message = ("object removed" if not request.present else
                            f"cylinder r = {request.radius:g} m, h = {request.height:g} m at "
                            f"({pos.x:g}, {pos.y:g}, {pos.z:g})") if result.successful else result.reason
        return response

    def _on_hold_test(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        """Start the hold test (:mod:`sim_backend.hold`) with the ``hold.*`` parameters; its result goes
        to ``~/hold_result`` (JSON, transient local). The response's message is the test's id, or why not."""
        reason = unavailable(self.sim)
        if reason is None and self._hold is not None:
            reason = f"a hold test ({self._hold.request_id}) is running"
        if reason is not None:
            response.success, response.message = False, reason
            return response
        try:
            self._hold_requests += 1
            self._hold = HoldTest(self.sim, HoldSettings.from_parameters(self._params), self._hold_requests)
        except ValueError as exc:
            response.success, response.message = False, str(exc)
            return response
        response.success, response.message = True, str(self._hold_requests)
        self.get_logger().info(f"hold test {self._hold_requests} started at sim time {self.sim.time_ns / NS_PER_S:.3f} s")
        return response

    # ------------------------------------------------------------------ parameters
    def _merged(self, params: list[Parameter]) -> dict[str, Any]:
        merged = dict(self._params)
        for prm in params:
            merged[prm.name] = prm.value
        return merged

    def _validate_parameters(self, params: list[Parameter]) -> SetParametersResult:
        if not hasattr(self, "sim"):
            return SetParametersResult(successful=True)  # declarations during construction
        fixed = [prm.name for prm in params
                 if (prm.name in self._params and prm.name not in RUNTIME_PARAMS) or prm.name == "use_sim_time"]
        if fixed:
            return SetParametersResult(successful=False,
                                       reason=f"cannot change {', '.join(fixed)} at run time (restart the node)")
        merged = self._merged(params)
        names = {prm.name for prm in params}
        try:
            if names & _SCENE_PARAMS:
                self.sim.check_scene(merged)
            HoldSettings.from_parameters(merged)
            for s in STREAMS:
                _fault_settings(merged, s)
            command_timeout_ns(float(merged["command_timeout"]))
            timeout_to_ns(float(merged["lockstep_resend_timeout"]), "lockstep_resend_timeout")
            if int(merged["fault_noise_seed"]) < 0:
                raise ValueError(f"fault_noise_seed must be an integer >= 0, got {merged['fault_noise_seed']}")
            _check_paused(bool(merged["paused"]), self.clock_mode)
        except (ValueError, TypeError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _apply_parameters(self, params: list[Parameter]) -> None:
        if not hasattr(self, "sim"):
            return
        names = {prm.name for prm in params if prm.name in self._params}
        self._params = self._merged(params)
        p = self._params
        if names & _SCENE_PARAMS:
            self.sim.apply_scene(p)
            self._publish_markers()
            self.get_logger().info(f"scene: {self.sim.cylinder}")
        if "fault_noise_seed" in names:
            self.faults = {s: FaultInjector(self.faults[s].settings, int(p["fault_noise_seed"]) + k)
                           for k, s in enumerate(STREAMS)}
        if any(n.startswith("fault_") for n in names):
            for s in STREAMS:
                self.faults[s].configure(_fault_settings(p, s))
            active = {s: self.faults[s].settings for s in STREAMS if self.faults[s].active}
            self.get_logger().warning(f"fault injection: {active or 'off'}")
        if "command_timeout" in names:
            ns = command_timeout_ns(float(p["command_timeout"]))
            for b in self.commands.values():
                b.timeout_ns = ns
        if "lockstep_resend_timeout" in names:
            self._resend_ns = timeout_to_ns(float(p["lockstep_resend_timeout"]))
        if "paused" in names and bool(p["paused"]) != self._paused:
            self._paused = bool(p["paused"])
            self.get_logger().info(f"{'paused' if self._paused else 'resumed'} at sim time "
                                   f"{self.sim.time_ns / NS_PER_S:.3f} s")
            if not self._paused and self.gate.ready and self.gate.awaited:
                self._advance()  # every answer is in already (without participants the idle timer runs)

    def destroy_node(self) -> None:
        for watch in self._liveliness.values():
            watch.release()
        self._liveliness_node.destroy_node()
        super().destroy_node()

    # ------------------------------------------------------------------ diagnostics
    def publish_diagnostics(self) -> None:
        """Publish one DiagnosticArray with the backend's status."""
        wall = self._steady.now().nanoseconds
        sim_ns = self.sim.time_ns
        dw = wall - self._diag_wall_ns
        rtf = (sim_ns - self._diag_sim_ns) / dw if dw > 0 else 0.0
        self._diag_wall_ns, self._diag_sim_ns = wall, sim_ns
        status = DiagnosticStatus(name="sim_backend: simulation", hardware_id="sim_backend")
        stale = [s for s in STREAMS if not self.commands[s].is_fresh(sim_ns)]
        faults = [s for s in STREAMS if self.faults[s].active]
        waiting = self.gate.pending if self.clock_mode == "lockstep" else []
        conflicts = [self.arbiters[s].problem() or "" for s in STREAMS if self._arbitrate(s, publish=False)]
        status.level = DiagnosticStatus.WARN if (faults or stale) else DiagnosticStatus.OK
        status.message = ("fault injection on " + ", ".join(faults) if faults else
                          ("no fresh command on " + ", ".join(self._command_topics[s] for s in stale) if stale
                           else "running"))
        errors = ([self.sim.failure] if self.sim.failure is not None else []) + conflicts
        if errors:
            status.level, status.message = DiagnosticStatus.ERROR, "; ".join(errors)
        values = {
            "clock_mode": self.clock_mode, "paused": str(self._paused), "sim_time": f"{sim_ns / NS_PER_S:.6f}",
            "real_time_factor": f"{rtf:.3f}", "physics_steps": str(self.sim.steps),
            "waiting_for": ", ".join(waiting), "lockstep_resends": str(self.resends),
            "contacts": str(len(self.sim.world_contacts())), "object_present": str(self.sim.cylinder.present),
            "engine": self.sim.name, "hold_test": "running" if self._hold is not None else "",
        }
        for s in STREAMS:
            b = self.commands[s]
            values[f"{s}_commands_accepted"] = str(b.accepted)
            values[f"{s}_commands_malformed"] = str(b.rejected)
            values[f"{s}_last_malformed"] = b.last_error
            values[f"{s}_command_publishers"] = str(self.arbiters[s].matched)
            values[f"{s}_command_publishers_not_alive"] = str(self.arbiters[s].not_alive)
            values[f"{s}_commands_ignored_conflict"] = str(self.arbiters[s].ignored)
        status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = ns_to_stamp(sim_ns)  # sim time, as every other message of the backend
        self._diag_pub.publish(msg)


def main(args: list[str] | None = None) -> int:
    """Console script ``sim_backend_node``."""
    return run_node(SimBackendNode, args, description=__doc__.splitlines()[0] if __doc__ else "",
                    params_file=PARAMS_FILE, node_name=NODE_NAME)


if __name__ == "__main__":
    raise SystemExit(main())


"""ROS 2 node of the DLR-HIT-Hand II driver: joint states in, joint torques out, a Grasp action.

Topics and interfaces (names are parameters, see ``config/dlr_hand_driver.yaml``):

- subscribes ``/dlr_hand/joint_states`` (sensor_msgs/JointState: position, velocity by name);
- publishes ``/dlr_hand/joint_commands`` (sensor_msgs/JointState: the 20 joint names, ``effort`` =
  torque in N m; the DIP entries are always 0, the DIP being driven 1:1 by the PIP's mechanism;
  ``header.stamp`` = the stamp of the state the command was computed from);
- serves ``~/grasp`` (grasp_interfaces/action/Grasp), one goal at a time; an invalid goal is
  aborted at once with a message saying why (limits, coupling, thumb, busy, safe stop);
- subscribes ``~/joint_trajectory`` (trajectory_msgs/JointTrajectory), as ros2_control's
  joint_trajectory_controller: each point is reached along the cubic time law at its
  ``time_from_start`` (at rest at every point; velocities and accelerations of the points are
  ignored); ``header.stamp`` zero = start now; a new trajectory replaces a running one; an empty one
  holds the current position; ignored (with a warning) while a Grasp goal runs;
- publishes ``/diagnostics`` (diagnostic_msgs/DiagnosticArray) at ``diagnostics_rate`` and at once
  on a safe stop or a recovery.

Control: ``trigger: timer`` runs :class:`~dlr_hand_driver.controller.GraspController` at
``control_rate`` on the node clock (sim time with ``use_sim_time``); ``trigger: state`` runs one
cycle per received state with the state's stamp as time (deterministic in the backend's lockstep
mode). The node holds no algorithm: it translates messages and calls the pure modules.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from grasp_common.config import node_parameters
from grasp_common.hand_model import load_hand
from grasp_common.loop_timing import LoopTiming
from grasp_common.ros import (
    STATE_QOS,
    DeferredGoals,
    command_writer_qos,
    declare_from_yaml,
    ns_to_stamp,
    stamp_to_ns,
)
from grasp_common.runtime_params import check_changes
from grasp_common.safety import SafetyLimits, SafetySupervisor
from rcl_interfaces.msg import SetParametersResult
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.action.server import ServerGoalHandle
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from dlr_hand_driver.controller import Cycle, GoalRefused, Outcome
from dlr_hand_driver.goal import GoalError, JointGoal, make_goal, resolve_target
from dlr_hand_driver.runtime import actuator_limits, runtime_validators
from dlr_hand_driver.settings import (
    NODE_NAME,
    PARAMS_FILE,
    build_controller,
    build_controller_params,
    build_gains,
    build_tolerances,
)
from dlr_hand_driver.state import Freshness, StateError, StateReader
from dlr_hand_driver.structure import HandStructure
from grasp_interfaces.action import Grasp


@dataclass
class _Latest:
    """The last joint state received (timer mode)."""

    q: Any
    qd: Any
    stamp_ns: int
    effort: Any = None


@dataclass
class _ActionGoal:
    handle: ServerGoalHandle
    last_feedback_ns: int | None = None


class DlrHandDriverNode(Node):
    """The hand driver node (see the module docstring)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        defaults = node_parameters(PARAMS_FILE, NODE_NAME)
        limits = actuator_limits(defaults)   # the actuators' (read-only)
        self._runtime = runtime_validators(limits)
        p = declare_from_yaml(self, PARAMS_FILE, read_only=[k for k in defaults if k not in self._runtime])
        self._actuator_limits = actuator_limits(p)
        self._runtime = runtime_validators(self._actuator_limits)
        for key, check in self._runtime.items():   # the start-up values within the same bounds as at run time
            try:
                check(p[key])
            except ValueError as exc:
                raise ValueError(f"parameter {key} {exc}") from None
        self._p = dict(p)
        self._trigger = str(p["trigger"])
        if self._trigger not in ("timer", "state"):
            raise ValueError(f"parameter trigger must be 'timer' or 'state', got {self._trigger!r}")
        rate = float(p["control_rate"])
        if not (math.isfinite(rate) and rate > 0.0):
            raise ValueError(f"parameter control_rate must be > 0 Hz, got {rate}")
        self._state_timeout_ns = round(float(p["state_timeout"]) * 1e9)
        if not self._state_timeout_ns > 0:
            raise ValueError(f"parameter state_timeout must be > 0 s, got {p['state_timeout']}")
        self.structure = HandStructure.from_model(load_hand(str(p["hand_file"])))
        self._tolerances = build_tolerances(p)
        self._default_duration = float(p["default_duration"])
        if not (math.isfinite(self._default_duration) and self._default_duration > 0.0):
            raise ValueError(f"parameter default_duration must be > 0 s, got {self._default_duration}")
        self.controller = build_controller(self.structure, p)
        self._reader = StateReader(self.structure.joint_names)
        self._names = list(self.structure.joint_names)
        self.timing = LoopTiming(1.0 / rate, int(p["timing_window"]), float(p["period_error_threshold"]))
        fb_rate = float(p["feedback_rate"])
        self._feedback_period_ns = round(1e9 / fb_rate) if fb_rate > 0 else None
        self._state_topic = str(p["state_topic"])
        self.safety = SafetySupervisor(SafetyLimits.from_params(p), lockstep=self._trigger == "state")
        for key in ("watchdog_checks", "shutdown_ack_timeout"):
            if not (math.isfinite(float(p[key])) and float(p[key]) > 0.0):
                raise ValueError(f"parameter {key} must be > 0, got {p[key]!r}")
        self._closing = False
        self._use_sim_time = bool(self.get_parameter("use_sim_time").value)   # read-only (refused at run time)

        self._lock = threading.RLock()
        self._latest: _Latest | None = None
        self._fresh = Freshness(self._state_timeout_ns)
        self._goals: dict[Any, _ActionGoal] = {}
        self._deferred = DeferredGoals()
        self._traj_count = 0
        self._saturated_cycles = 0
        self._cycles = 0
        self._last_outcome: Outcome | None = None
        self._reported_mode = self.controller.mode

        # One mutually exclusive group per periodic source: states are handled in order, ticks never
        # overlap, and no timer shares a group with the state subscription (on a MultiThreadedExecutor,
        # a timer in the subscription's group delays it). The controller is guarded by self._lock.
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._cmd_pub = self.create_publisher(JointState, str(p["command_topic"]),
                                             command_writer_qos(float(p["command_liveliness_lease"])))
        self._command_msg = JointState(name=list(self._names))
        self._diag_pub = self.create_publisher(DiagnosticArray, str(p["diagnostics_topic"]), 10)
        # Timer mode: the callback stores the state for the next tick; state mode: it runs a cycle.
        self._state_sub = self.create_subscription(JointState, self._state_topic, self._on_state, STATE_QOS,
                                                   callback_group=MutuallyExclusiveCallbackGroup())
        self.create_subscription(JointTrajectory, "~/joint_trajectory", self._on_trajectory, 10,
                                 callback_group=MutuallyExclusiveCallbackGroup())
        if self._trigger == "timer":
            self.create_timer(1.0 / rate, self._on_tick, callback_group=MutuallyExclusiveCallbackGroup())
        self.create_timer(max(self._state_timeout_ns / 4e9, 1e-3), self._on_watchdog,
                          callback_group=MutuallyExclusiveCallbackGroup())
        # Wall-clock timers: they run when sim time stops (a killed or frozen backend).
        self._steady = steady
        self._watchdog_group = MutuallyExclusiveCallbackGroup()
        self._wall_watchdog = self.create_timer(self.safety.timeout_ns / 1e9 / float(p["watchdog_checks"]),
                                                self._on_wall_watchdog, clock=steady,
                                                callback_group=self._watchdog_group)
        diag_rate = float(p["diagnostics_rate"])
        if not (math.isfinite(diag_rate) and diag_rate >= 1.0):
            raise ValueError(f"parameter diagnostics_rate must be >= 1 Hz, got {diag_rate}")
        self.create_timer(1.0 / diag_rate, self._publish_diagnostics, clock=steady,
                          callback_group=MutuallyExclusiveCallbackGroup())
        # A goal runs in the control cycles; its execute callback runs once its outcome is known.
        self._action = ActionServer(self, Grasp, "~/grasp", execute_callback=self._deferred.finish,
                                    goal_callback=self._on_goal, handle_accepted_callback=self._on_accepted,
                                    cancel_callback=self._on_cancel, callback_group=ReentrantCallbackGroup())
        self.add_on_set_parameters_callback(self._on_set_parameters)   # after every declaration
        self.get_logger().info(
            f"DLR-HIT-Hand II driver: {self._state_topic} -> {p['command_topic']}, trigger {self._trigger}"
            + (f" at {rate:g} Hz" if self._trigger == "timer" else "") + f", action {self._action_name()}")

    # ------------------------------------------------------------------ parameters
    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """Run-time changes: validated and applied (dlr_hand_driver.runtime), or refused with the reason."""
        accepted, reason = check_changes({q.name: q.value for q in params}, self._runtime)
        if reason is None:
            try:
                merged = {**self._p, **accepted}
                gains, cparams = build_gains(self.structure, merged), build_controller_params(merged)
                limits = SafetyLimits.from_params(merged)
            except ValueError as exc:
                reason = str(exc)
        if reason is not None:
            self.get_logger().warning(f"parameter change refused: {reason}")
            return SetParametersResult(successful=False, reason=reason)
        with self._lock:
            self._p = merged
            self.controller.gains, self.controller.params = gains, cparams
            self._default_duration = float(merged["default_duration"])
            self.safety.limits = limits
            self._fresh.timeout_ns = round(float(merged["state_timeout"]) * 1e9)
            self.destroy_timer(self._wall_watchdog)
            self._wall_watchdog = self.create_timer(
                self.safety.timeout_ns / 1e9 / float(merged["watchdog_checks"]), self._on_wall_watchdog,
                clock=self._steady, callback_group=self._watchdog_group)
        self.get_logger().info(f"parameters changed: {accepted}")
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------ control loop
    def _action_name(self) -> str:
        ns = self.get_namespace().rstrip("/")
        return f"{ns}/{self.get_name()}/grasp"

    def _on_state(self, msg: JointState) -> None:
        with self._lock:
            if not self._closing:
                self._handle_state(msg)

    def _now_ns(self) -> int:
        """The node clock (sim time with use_sim_time): arrival times and staleness are measured on it."""
        return int(self.get_clock().now().nanoseconds)

    def _handle_state(self, msg: JointState) -> None:
        now = self._now_ns()
        stamp = stamp_to_ns(msg.header.stamp)
        malformed = self.safety.state(stamp, time.monotonic_ns(), None if self._sim_time() else now)
        try:
            q, qd = self._reader.read(msg.name, msg.position, msg.velocity)
            effort = self._reader.efforts(msg.name, msg.effort)
        except StateError as exc:
            malformed = str(exc)
        if malformed is not None:   # never used: zero torque, the goal aborted, at once
            self._latest = None
            self._stop(f"{malformed} (on {self._state_topic})", stamp)
            return
        self._fresh.received(stamp, now)
        if self._trigger == "state":
            problem = self._fresh.problem(now)
            if problem is not None:
                self._stop(f"{problem} on {self._state_topic}", stamp)
            else:
                self._cycle(stamp, stamp, q, qd, effort)
        else:
            self._latest = _Latest(q, qd, stamp, effort)

    def _on_tick(self) -> None:
        with self._lock:
            if not self._closing:
                self._tick()

    def _tick(self) -> None:
        latest = self._latest
        if latest is None:  # nothing valid to control on: keep the safe state going, if any
            if self.controller.mode == "faulted" and self._fresh.stamp_ns is not None:
                self._stop(self.controller.fault or "no valid joint state", self._fresh.stamp_ns)
            return
        clock_ns = self._now_ns()
        problem = self.safety.silence or self._fresh.problem(clock_ns, clock_ns if self._sim_time() else None)
        if problem is not None:
            self._stop(f"{problem} on {self._state_topic}", latest.stamp_ns)
            return
        self._cycle(clock_ns, latest.stamp_ns, latest.q, latest.qd, latest.effort)

    def _on_wall_watchdog(self) -> None:
        """The supervisor's wall-clock watchdog: zero torque (again at every check) while states are silent."""
        with self._lock:
            if self._closing:
                return
            problem = self.safety.check(time.monotonic_ns())
            if problem is not None:
                self._latest = None
                self._stop(f"{problem} on {self._state_topic}",
                           self._fresh.stamp_ns if self._fresh.stamp_ns is not None else self._now_ns())

    def _on_watchdog(self) -> None:
        """Node-clock check, for when no state comes (state trigger: no cycle runs then)."""
        with self._lock:
            if self._closing:
                return
            if self.controller.mode not in ("holding", "moving") or self._fresh.stamp_ns is None:
                return
            problem = self._fresh.problem(self._now_ns())
            if problem is not None:
                self._latest = None
                self._stop(f"{problem} on {self._state_topic}", self._fresh.stamp_ns)

    def _sim_time(self) -> bool:
        return self._use_sim_time

    def _stop(self, reason: str, stamp_ns: int) -> None:
        """Safe stop: zero torque, abort the active goal, report on /diagnostics."""
        was = self.controller.mode
        cycle = self.controller.safe_stop(reason)
        if was != "faulted" or cycle.outcome is not None:
            self.get_logger().error(f"safe stop (zero torque): {reason}", throttle_duration_sec=1.0)
        self._emit(cycle, stamp_ns)

    def _cycle(self, t_ns: int, stamp_ns: int, q: Any, qd: Any, effort: Any = None) -> None:
        cycle = self.controller.step(t_ns, q, qd, stamp_ns, effort)
        self._emit(cycle, stamp_ns, t_ns)

    def _emit(self, cycle: Cycle, stamp_ns: int, t_ns: int | None = None) -> None:
        """Publish a cycle's command and pass on its outcome, feedback and mode changes."""
        self.timing.tick(time.monotonic_ns())
        self._cycles += 1
        if bool(np.any(cycle.saturated)):
            self._saturated_cycles += 1
        mode = self.controller.mode
        if mode != self._reported_mode:   # announced before the cycle's command
            previous, self._reported_mode = self._reported_mode, mode
            if previous == "faulted":
                self.get_logger().info("joint state valid again: recovered, holding the measured position")
            if mode == "faulted" or previous == "faulted":
                self._diagnostics()
        cmd = self._command_msg  # reused: names set once
        cmd.header.stamp = ns_to_stamp(stamp_ns)
        cmd.effort = cycle.effort.tolist()
        self._cmd_pub.publish(cmd)
        if cycle.outcome is not None:
            self._deliver(cycle.outcome)
        if cycle.feedback is not None and self._feedback_period_ns is not None and t_ns is not None:
            entry = self._goals.get(cycle.feedback.token)
            if entry is not None and (entry.last_feedback_ns is None
                                      or t_ns - entry.last_feedback_ns >= self._feedback_period_ns):
                entry.last_feedback_ns = t_ns
                fb = Grasp.Feedback(elapsed=float(cycle.feedback.elapsed), joint_names=self._names,
                                    error=cycle.feedback.error.tolist())
                entry.handle.publish_feedback(fb)

    def _deliver(self, outcome: Outcome) -> None:
        self._last_outcome = outcome
        if self.controller.tracking_fault is not None and not outcome.success:
            self._diagnostics()   # the ERROR at once
        entry = self._goals.pop(outcome.token, None)
        if entry is not None:
            self._log_outcome("grasp goal", outcome)
            self._deferred.conclude(entry.handle, outcome.status, self._result(outcome))
            return
        self._log_outcome("joint trajectory", outcome)

    def _log_outcome(self, what: str, outcome: Outcome) -> None:
        # (an rclpy log call site must keep one severity: two calls, not one with a chosen method)
        text = f"{what} {outcome.status} after {outcome.elapsed:.3f} s: {outcome.message}"
        if outcome.success:
            self.get_logger().info(text)
        else:
            self.get_logger().warning(text)

    # ------------------------------------------------------------------ Grasp action
    def _on_goal(self, goal_request: Grasp.Goal) -> GoalResponse:
        return GoalResponse.ACCEPT  # validated in _execute, so that a refusal carries its reason

    def _on_cancel(self, goal_handle: ServerGoalHandle) -> CancelResponse:
        with self._lock:
            ok = self.controller.cancel(bytes(goal_handle.goal_id.uuid))
        return CancelResponse.ACCEPT if ok else CancelResponse.REJECT

    def _on_accepted(self, goal_handle: ServerGoalHandle) -> None:
        """Start an accepted goal in the controller, or refuse it (aborted, with the reason)."""
        req = goal_handle.request
        token = bytes(goal_handle.goal_id.uuid)
        with self._lock:
            try:
                current = self.controller.target
                if current is None:
                    raise GoalRefused(self.controller.fault and f"the driver is in a safe stop: {self.controller.fault}"
                                      or f"no joint state received yet on {self._state_topic}")
                goal = make_goal(self.structure, list(req.target.name), list(req.target.position), current,
                                 duration=req.duration, default_duration=self._default_duration,
                                 clamp=bool(req.clamp_to_limits), tolerances=self._tolerances)
                self.controller.begin(token, goal, stamp_to_ns(req.start_time))
                self._goals[token] = _ActionGoal(goal_handle)
            except (GoalError, GoalRefused) as exc:
                refused = str(exc)
            else:
                refused = ""
        if refused:
            self.get_logger().warning(f"grasp goal refused: {refused}", throttle_duration_sec=0.5)
            self._deferred.conclude(goal_handle, "aborted", Grasp.Result(success=False, message=f"refused: {refused}"))

    @staticmethod
    def _result(o: Outcome) -> Grasp.Result:
        return Grasp.Result(success=o.success, message=o.message, joint_names=list(o.joint_names),
                            target=o.target.tolist(), final_position=o.final_position.tolist(),
                            final_error=o.final_error.tolist(), stopped_on_contact=list(o.stopped_on_contact),
                            clamped_joints=list(o.clamped_joints), elapsed=float(o.elapsed))

    # ------------------------------------------------------------------ JointTrajectory topic
    def _on_trajectory(self, msg: JointTrajectory) -> None:
        log = self.get_logger()
        with self._lock:
            active = self.controller.active_token
            if active is not None and not (isinstance(active, tuple) and active[0] == "trajectory"):
                log.warning("joint trajectory ignored: a Grasp goal is active (one goal at a time)",
                            throttle_duration_sec=1.0)
                return
            current = self.controller.target
            if current is None:
                log.warning(f"joint trajectory ignored: no valid joint state on {self._state_topic}",
                            throttle_duration_sec=1.0)
                return
            if not msg.points:  # as joint_trajectory_controller: an empty trajectory stops and holds
                if active is not None:
                    self._last_outcome = self.controller.preempt("stopped by an empty joint trajectory")
                else:
                    self.controller.hold_position()
                return
            try:
                goal, points = self._trajectory_goal(msg, current)
            except GoalError as exc:
                log.error(f"joint trajectory refused: {exc}", throttle_duration_sec=0.5)
                return
            if active is not None:
                self._last_outcome = self.controller.preempt("replaced by a new joint trajectory")
            self._traj_count += 1
            try:
                self.controller.begin(("trajectory", self._traj_count), goal, stamp_to_ns(msg.header.stamp), points)
            except GoalRefused as exc:
                log.error(f"joint trajectory refused: {exc}", throttle_duration_sec=0.5)

    def _trajectory_goal(self, msg: JointTrajectory, current: Any) -> tuple[JointGoal, list[Any]]:
        names = list(msg.joint_names)
        points: list[tuple[float, Any]] = []
        prev = current
        clamped: tuple[str, ...] = ()
        for k, pt in enumerate(msg.points):
            t = pt.time_from_start.sec + pt.time_from_start.nanosec * 1e-9
            if not t > (points[-1][0] if points else 0.0):
                raise GoalError(f"point {k}: time_from_start {t:g} s must be > 0 and increasing")
            if len(pt.positions) != len(names):
                raise GoalError(f"point {k}: {len(pt.positions)} positions for {len(names)} joint names")
            target, clamped = resolve_target(self.structure, names, list(pt.positions), prev, clamp=False,
                                             tolerances=self._tolerances)
            points.append((t, target))
            prev = target
        return JointGoal(target=points[-1][1], duration=points[-1][0], named=tuple(names), clamped=clamped), points

    # ------------------------------------------------------------------ diagnostics
    def _publish_diagnostics(self) -> None:
        with self._lock:
            self._diagnostics()

    def _diagnostics(self) -> None:
        mode = self.controller.mode
        st = DiagnosticStatus(name=f"{self.get_name()}: control loop", hardware_id=str(self._p["hardware_id"]))
        if mode == "faulted":
            st.level = DiagnosticStatus.ERROR
            st.message = f"safe stop (zero torque): {self.controller.fault}"
        elif self.controller.tracking_fault is not None:   # until the next goal begins
            st.level = DiagnosticStatus.ERROR
            st.message = f"goal aborted by tracking supervision: {self.controller.tracking_fault}"
        elif mode == "waiting":
            st.level = DiagnosticStatus.WARN
            st.message = f"waiting for joint states on {self._state_topic}"
        else:
            st.level = DiagnosticStatus.OK
            st.message = "moving" if mode == "moving" else "holding"
        age = self._fresh.age_s(self._now_ns())
        last = self._last_outcome
        values = {
            "mode": mode,
            "trigger": self._trigger,
            "state_age_s": f"{age:.4f}",
            "state_age_wall_s": f"{self.safety.age_s(time.monotonic_ns()):.4f}",
            "watchdog_timeout_s": f"{self.safety.timeout_ns / 1e9:g} ({self.safety.timeout_name})",
            "watchdog_trips_total": str(self.safety.trips),
            "malformed_stamps_total": str(self.safety.malformed),
            **self.timing.diagnostic_values(),  # the control cycles since the previous diagnostics
            "cycles": str(self._cycles),
            "gains": "; ".join(f"{k} kp {self._p[f'gains.{k}.kp']:g} kd {self._p[f'gains.{k}.kd']:g} "
                               f"tau_max {self._p[f'gains.{k}.tau_max']:g}" for k in ("abd", "mcp", "pip")),
            "saturated_cycles": str(self._saturated_cycles),
            "stopped_on_contact_now": ",".join(self.controller.stopped_on_contact),
            "last_goal": "" if last is None else f"{last.status}: {last.message}",
            "last_goal_stopped_on_contact": "" if last is None else ",".join(last.stopped_on_contact),
        }
        st.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        arr = DiagnosticArray(status=[st])
        arr.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(arr)

    def on_shutdown(self) -> None:
        """Last words (SIGINT, SIGTERM, an exception; called by ``run_node``): abort the goal and send
        a zero-effort command for every joint, the last message on the command topic."""
        with self._lock:
            self._closing = True
            outcome = self.controller.safe_stop("the driver is shutting down").outcome
            if outcome is not None:
                self._deliver(outcome)
            cmd = JointState(name=list(self._names), effort=[0.0] * len(self._names))
            cmd.header.stamp = ns_to_stamp(self._fresh.stamp_ns if self._fresh.stamp_ns is not None else self._now_ns())
            self._cmd_pub.publish(cmd)
            self._diagnostics()   # ERROR: the hand is no longer controlled
        self._cmd_pub.wait_for_all_acked(Duration(nanoseconds=round(float(self._p["shutdown_ack_timeout"]) * 1e9)))

    def destroy_node(self) -> None:
        """Abort goals still waiting, then destroy the node."""
        for token, entry in list(self._goals.items()):
            with self._lock:
                outcome = self.controller.preempt("the driver is shutting down")
            self._goals.pop(token, None)
            if outcome is not None:
                try:  # answered if an executor still spins this node
                    self._deferred.conclude(entry.handle, outcome.status, self._result(outcome))
                except Exception:  # noqa: S110 - best effort at shutdown
                    pass
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Run the driver node until SIGINT/SIGTERM."""
    from grasp_common.ros import run_node

    return run_node(DlrHandDriverNode, args, description="DLR-HIT-Hand II driver: cubic joint trajectories "
                    "under joint-space PD torque control, Grasp action on ~/grasp.",
                    params_file=PARAMS_FILE, node_name=NODE_NAME)


if __name__ == "__main__":
    import sys

    sys.exit(main())

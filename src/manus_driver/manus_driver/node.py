"""ROS node of the MIT-Manus driver: joint states in, joint torques out, a Reach action server.

Topics (names are parameters): subscribes ``/manus/joint_states`` (``shoulder``, ``elbow``:
position, velocity), publishes ``/manus/joint_commands`` (effort = torque, N m) and
``/diagnostics``. Action ``~/reach`` (grasp_interfaces/action/Reach): the target is the hand's
CMC in the world frame.

Control cycles (``trigger``): ``timer`` runs one cycle every ``1 / control_rate`` s of the node
clock (sim time when ``use_sim_time`` is set) with the latest state; ``state`` runs one cycle per
received state with time = its ``header.stamp`` (the simulation backend's lockstep mode; a state
with the stamp already answered gets the same command again). Either way the command's stamp is
the stamp of the state it was computed from.

Goals that cannot be run (another goal running, target outside the workspace, line through a
singularity, invalid numbers, no valid state) are accepted and aborted at once with
``success = false`` and ``result.message`` saying why: a ROS 2 goal response cannot carry a
message. The running goal is not affected. A cancel stops the motion smoothly on the line and
holds there. A stale (``state_timeout``) or invalid state stream commands zero torque, aborts
the goal and is reported on ``/diagnostics`` until fresh valid states return; the driver then
holds where the arm is. All the control logic lives in :mod:`manus_driver.reach`.
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point
from grasp_common.arm_model import load_arm
from grasp_common.config import node_parameters
from grasp_common.loop_timing import LoopTiming
from grasp_common.ros import (
    STATE_QOS,
    DeferredGoals,
    command_writer_qos,
    declare_from_yaml,
    ns_to_stamp,
    run_node,
    stamp_to_ns,
)
from grasp_common.runtime_params import check_changes
from grasp_common.safety import SafetyLimits, SafetySupervisor
from rcl_interfaces.msg import SetParametersResult
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.action.server import ServerGoalHandle
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from grasp_interfaces.action import Reach
from manus_driver.params import RUNTIME, settings_changes
from manus_driver.reach import NO_STATE_YET, Cycle, Outcome, ReachController, ReachSettings, state_problem

PARAMS_FILE = "manus_driver.yaml"
NODE_NAME = "manus_driver"


def _point(v: Any) -> Point:
    return Point(x=float(v[0]), y=float(v[1]), z=float(v[2]) if len(v) > 2 else 0.0)


class ManusDriverNode(Node):
    """The MIT-Manus driver node; see the module docstring. Keyword arguments go to ``Node``."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        read_only = [k for k in node_parameters(PARAMS_FILE, NODE_NAME) if k not in RUNTIME]
        p = declare_from_yaml(self, PARAMS_FILE, node_name=NODE_NAME, read_only=read_only)
        for key, check in RUNTIME.items():   # the start-up values within the same bounds as at run time
            try:
                check(p[key])
            except ValueError as exc:
                raise ValueError(f"parameter '{key}' {exc}") from None
        self._p = dict(p)
        self.arm = load_arm(p["arm_file"])
        self.trigger = str(p["trigger"])
        if self.trigger not in ("timer", "state"):
            raise ValueError(f"parameter 'trigger' must be 'timer' or 'state', got {self.trigger!r}")
        for key in ("control_rate", "state_timeout", "diagnostics_rate", "watchdog_checks", "shutdown_ack_timeout"):
            if not (isinstance(p[key], (int, float)) and math.isfinite(p[key]) and p[key] > 0):
                raise ValueError(f"parameter '{key}' must be a positive number, got {p[key]!r}")
        if not (isinstance(p["feedback_rate"], (int, float)) and p["feedback_rate"] >= 0):
            raise ValueError(f"parameter 'feedback_rate' must be >= 0 (0 = every cycle), got {p['feedback_rate']!r}")
        self.settings = ReachSettings(
            kp=float(p["kp"]), kd=float(p["kd"]), torque_limits=self.arm.dynamics.torque_limits,
            default_duration=float(p["default_duration"]), default_settle=float(p["default_settle"]),
            success_tolerance=float(p["success_tolerance"]), stop_time=float(p["cancel_stop_time"]),
            law=str(p["time_law"]),  # type: ignore[arg-type]
            path_tolerance=float(p["path_tolerance"]), max_saturation_time=float(p["max_saturation_time"]),
        )
        self.controller = ReachController(self.arm, self.settings)
        self.world_frame = str(p["world_frame"])
        self._timeout_ns = round(float(p["state_timeout"]) * 1e9)
        self.safety = SafetySupervisor(SafetyLimits.from_params(p), lockstep=self.trigger == "state")
        self._shutdown_ack = float(p["shutdown_ack_timeout"])
        self._closing = False
        self._sim_time = bool(self.get_parameter("use_sim_time").value)   # read-only (refused at run time)
        self._feedback_period_ns = round(1e9 / p["feedback_rate"]) if p["feedback_rate"] > 0 else 0
        self._names = list(self.arm.joint_names)
        self._lock = threading.RLock()

        # Latest state (as arrays) and its bookkeeping.
        self._q = np.zeros(2)
        self._qd = np.zeros(2)
        self._state_problem: str | None = NO_STATE_YET
        self._state_stamp_ns: int | None = None       # stamp of the latest state
        self._fresh_ns: int | None = None             # node-clock time a new state last arrived
        self._answered_ns: int | None = None          # state stamp of the last command (state trigger)
        self._last_command: JointState | None = None
        self._command_msg = JointState()
        self._command_msg.name = list(self._names)
        self._index_cache: tuple[tuple[str, ...], list[int] | None, str | None] = ((), None, "no names")
        self._fault_reported = False
        self._stale_checks = 0

        # Goal bookkeeping (the controller holds the goal itself).
        self._goal_handle: ServerGoalHandle | None = None
        self._deferred = DeferredGoals()
        self._last_feedback_ns = 0
        self._last_rejection = ""
        self._cycles_at_diag = 0
        self._saturated_at_diag = 0
        self._diag_ns: int | None = None
        # wall times of the timer's control cycles (the loop figures on /diagnostics)
        self.timing = LoopTiming(1.0 / float(p["control_rate"]), int(p["timing_window"]),
                                 float(p["period_error_threshold"]))

        self._cmd_pub = self.create_publisher(JointState, str(p["command_topic"]),
                                             command_writer_qos(float(p["command_liveliness_lease"])))
        self._diag_pub = self.create_publisher(DiagnosticArray, str(p["diagnostics_topic"]), 10)
        self._state_topic = str(p["state_topic"])
        self._waiting_reported = False
        self.create_subscription(JointState, self._state_topic, self._on_state, STATE_QOS)
        # A goal runs in the control cycles; its execute callback runs once its outcome is known.
        self._action = ActionServer(self, Reach, "~/reach", execute_callback=self._deferred.finish,
                                    goal_callback=lambda _goal: GoalResponse.ACCEPT,
                                    handle_accepted_callback=self._on_accepted,
                                    cancel_callback=self._on_cancel)
        if self.trigger == "timer":
            self._timer = self.create_timer(1.0 / float(p["control_rate"]), self._on_timer)
        else:   # watchdog only: cycles come with the states
            self._timer = self.create_timer(float(p["state_timeout"]) / 4.0, self._on_watchdog)
        # Wall-clock timers: they run when sim time stops (a killed or frozen backend).
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._steady = steady
        self._wall_watchdog = self.create_timer(self.safety.timeout_ns / 1e9 / float(p["watchdog_checks"]),
                                                self._on_wall_watchdog, clock=steady)
        self._diag_timer = self.create_timer(1.0 / float(p["diagnostics_rate"]), self._publish_diagnostics,
                                             clock=steady)
        self.add_on_set_parameters_callback(self._on_set_parameters)   # after every declaration
        self.get_logger().info(
            f"manus driver: trigger {self.trigger}, control_rate {p['control_rate']} Hz, kp {self.settings.kp} N/m, "
            f"kd {self.settings.kd} N s/m, state {p['state_topic']}, commands {p['command_topic']}")

    # ------------------------------------------------------------------ parameters
    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """Run-time changes: validated and applied (manus_driver.params.RUNTIME), or refused with the reason."""
        accepted, reason = check_changes({q.name: q.value for q in params}, RUNTIME)
        if reason is not None:
            self.get_logger().warn(f"parameter change refused: {reason}")
            return SetParametersResult(successful=False, reason=reason)
        with self._lock:
            merged = {**self._p, **accepted}
            limits = SafetyLimits.from_params(merged)
            settings = dataclasses.replace(self.settings, **settings_changes(accepted))
            self._p, self.settings, self.controller.settings = merged, settings, settings
            self.safety.limits = limits
            self._timeout_ns = round(float(merged["state_timeout"]) * 1e9)
            self.destroy_timer(self._wall_watchdog)
            self._wall_watchdog = self.create_timer(
                self.safety.timeout_ns / 1e9 / float(merged["watchdog_checks"]), self._on_wall_watchdog,
                clock=self._steady)
        self.get_logger().info(f"parameters changed: {accepted}")
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------ states
    def _now_ns(self) -> int:
        return int(self.get_clock().now().nanoseconds)

    def _indices(self, names: list[str]) -> tuple[list[int] | None, str | None]:
        key = tuple(names)
        if key != self._index_cache[0]:
            missing = [n for n in self._names if n not in key]
            if missing:
                self._index_cache = (key, None, f"joint state lacks joint(s) {missing} (has {list(key)})")
            else:
                self._index_cache = (key, [key.index(n) for n in self._names], None)
        return self._index_cache[1], self._index_cache[2]

    def _parse(self, msg: JointState, stamp_problem: str | None) -> str | None:
        """The state's problem (its content's first, then ``stamp_problem``), or None: then its
        shoulder/elbow position and velocity are stored (a malformed state is never used)."""
        idx, problem = self._indices(list(msg.name))
        if idx is None:
            return problem
        n = len(msg.name)
        if len(msg.position) != n or len(msg.velocity) != n:
            return (f"joint state needs a position and a velocity per name: {n} names, {len(msg.position)} "
                    f"positions, {len(msg.velocity)} velocities")
        q = np.array([msg.position[i] for i in idx])
        qd = np.array([msg.velocity[i] for i in idx])
        problem = state_problem(q, qd) or stamp_problem
        if problem is None:
            self._q, self._qd = q, qd
        return problem

    def _clock_for_stamps(self) -> int | None:
        """The system clock for the stamp lead check; None on sim time (see grasp_common.safety)."""
        return None if self._sim_time else self._now_ns()

    def _on_state(self, msg: JointState) -> None:
        stamp = stamp_to_ns(msg.header.stamp)
        with self._lock:
            if self._closing:
                return
            malformed = self.safety.state(stamp, time.monotonic_ns(), self._clock_for_stamps())
            repeated = malformed is None and stamp != 0 and stamp == self._state_stamp_ns
            if not repeated:    # a bad content is reported before a bad stamp, as in the hand driver
                malformed = self._parse(msg, malformed)
            if malformed is not None:   # never used: zero torque, the goal aborted, at once
                self._state_problem = malformed
                self._fresh_ns = self._now_ns()
                self._state_stamp_ns = None
                self._answered_ns = None
                cycle = self.controller.set_fault(malformed, stamp)
                self._warn_fault(malformed)
                self._publish(cycle, stamp, self._now_ns())
                return
            if not repeated:
                self._fresh_ns = self._now_ns()
                self._stale_checks = 0
                self._state_stamp_ns = stamp
                self._state_problem = None
            if self.trigger != "state":
                return
            if repeated and self._answered_ns == stamp and self._last_command is not None:
                self._cmd_pub.publish(self._last_command)   # the backend resent: answer the same
                return
            if self._state_problem is not None:
                cycle = self.controller.set_fault(self._state_problem, stamp)
                self._warn_fault(self._state_problem)
            else:
                cycle = self.controller.step(stamp, self._q, self._qd)
            self._answered_ns = stamp
            self._publish(cycle, stamp, stamp)

    def _on_timer(self) -> None:
        now = self._now_ns()
        with self._lock:
            if self._closing:
                return
            self.timing.tick(time.monotonic_ns())
            problem = self.safety.silence or self._freshness_problem(now)
            if problem is not None:
                cycle = self.controller.set_fault(problem, now)
                self._warn_fault(problem)
                self._publish(cycle, now, now)
                return
            assert self._state_stamp_ns is not None
            cycle = self.controller.step(now, self._q, self._qd)
            self._publish(cycle, self._state_stamp_ns, now)

    def _on_wall_watchdog(self) -> None:
        """The supervisor's wall-clock watchdog: zero torque (again at every check) while states are silent."""
        with self._lock:
            if self._closing:
                return
            problem = self.safety.check(time.monotonic_ns())
            if problem is None:
                return
            now = self._now_ns()
            cycle = self.controller.set_fault(problem, now)
            self._warn_fault(problem)
            self._publish(cycle, self._state_stamp_ns if self._state_stamp_ns is not None else now, now)

    def _on_watchdog(self) -> None:
        now = self._now_ns()
        with self._lock:
            if self._closing:
                return
            problem = self._freshness_problem(now)
            if problem is None or self._state_stamp_ns is None:
                return
            if self.controller.fault is None or self._goal_handle is not None:
                cycle = self.controller.set_fault(problem, now)
                self._warn_fault(problem)
                self._publish(cycle, self._state_stamp_ns, now)

    def _freshness_problem(self, now: int, check: bool = True) -> str | None:
        """Why the latest state cannot be used now, or None.

        Stale means no new state for ``state_timeout`` at two checks in a row: after a stall of
        this process its first cycle runs before the queued states are taken, and that alone
        must not count as a stale stream.
        """
        if self._fresh_ns is None:
            return NO_STATE_YET
        age = now - self._fresh_ns
        if age > self._timeout_ns:
            if check:
                self._stale_checks += 1
            if self._stale_checks >= 2 or not check:
                return (f"joint states stale: none new for {age / 1e9:.3f} s "
                        f"(state_timeout {self._timeout_ns / 1e9:.3f} s)")
        return self._state_problem

    def _warn_fault(self, problem: str) -> None:
        if problem == NO_STATE_YET:   # a normal start (on sim time, /clock comes first): waiting, not a fault
            if not self._waiting_reported:   # (rclpy's once=True is per call site, not per node)
                self._waiting_reported = True
                self.get_logger().info(f"waiting for the first joint state on {self._state_topic}: zero torque until then")
            return
        self.get_logger().error(f"commanding zero torque: {problem}", throttle_duration_sec=1.0)
        if not self._fault_reported:
            self._fault_reported = True
            self._publish_diagnostics()

    # ------------------------------------------------------------------ output
    def _publish(self, cycle: Cycle, stamp_ns: int, now: int) -> None:
        if self._fault_reported and self.controller.fault is None:   # announced before the first new command
            self._fault_reported = False
            self.get_logger().info("fault cleared: valid joint states again, holding the arm where it is")
            self._publish_diagnostics()
        cmd = self._command_msg          # reused: building a JointState costs more than the control law
        cmd.header.stamp = ns_to_stamp(stamp_ns)
        cmd.effort = [float(cycle.tau[0]), float(cycle.tau[1])]
        self._cmd_pub.publish(cmd)
        self._last_command = cmd
        if bool(cycle.saturated.any()):
            self.get_logger().warn(f"torque saturated on {[n for n, s in zip(self._names, cycle.saturated, strict=True) if s]} "
                                   f"(limits {list(self.settings.torque_limits)} N m)", throttle_duration_sec=1.0)
        handle = self._goal_handle
        if cycle.feedback is not None and handle is not None and \
                (now - self._last_feedback_ns >= self._feedback_period_ns or now < self._last_feedback_ns):
            self._last_feedback_ns = now
            fb = Reach.Feedback()
            fb.elapsed = float(cycle.feedback.elapsed)
            fb.phase = cycle.feedback.phase
            fb.error = float(cycle.feedback.error)
            fb.desired = _point(cycle.feedback.desired)
            fb.position = _point(cycle.feedback.position)
            handle.publish_feedback(fb)
        if cycle.outcome is not None and handle is not None:
            self._goal_handle = None
            self._conclude(handle, cycle.outcome)

    # ------------------------------------------------------------------ action
    def _on_cancel(self, _handle: ServerGoalHandle) -> CancelResponse:
        with self._lock:
            self.controller.cancel()
        return CancelResponse.ACCEPT

    def _on_accepted(self, handle: ServerGoalHandle) -> None:
        """Start an accepted goal in the controller, or refuse it (aborted, with the reason)."""
        goal = handle.request
        target = (goal.target.point.x, goal.target.point.y, goal.target.point.z)
        frame = goal.target.header.frame_id
        with self._lock:
            if frame not in ("", self.world_frame):
                problem: str | None = (f"target frame '{frame}' is not supported: give the CMC in "
                                       f"'{self.world_frame}'")
            else:
                problem = self.controller.submit(target, goal.duration, goal.settle_time,
                                                 stamp_to_ns(goal.start_time))
            if problem is None:
                self._goal_handle = handle
                self._last_feedback_ns = 0
        if problem is not None:
            self._last_rejection = problem
            self.get_logger().warn(f"reach goal refused: {problem}")
            self._deferred.conclude(handle, "aborted", Reach.Result(
                success=False, message=f"refused: {problem}", final_error=math.nan, max_error=math.nan))
            return
        self.get_logger().info(f"reach goal accepted: CMC target ({target[0]:.4f}, {target[1]:.4f}) m")

    def _conclude(self, handle: ServerGoalHandle, outcome: Outcome) -> None:
        """A goal's outcome from the control cycle: its result, and its execute callback."""
        self.get_logger().info(f"reach goal {outcome.status}: {outcome.message}")
        if self.controller.tracking_fault is not None:
            self._publish_diagnostics()   # the ERROR at once
        self._deferred.conclude(handle, outcome.status, Reach.Result(
            success=outcome.success, message=outcome.message, final_error=outcome.final_error,
            max_error=outcome.max_error, start_position=_point(outcome.start_position),
            final_position=_point(outcome.final_position), saturated=outcome.saturated, elapsed=outcome.elapsed))

    # ------------------------------------------------------------------ diagnostics
    def _publish_diagnostics(self) -> None:
        now = self._now_ns()
        with self._lock:
            ctl = self.controller
            fault = ctl.fault
            if fault is None and self._fresh_ns is not None and now - self._fresh_ns > self._timeout_ns:
                fault = self._freshness_problem(now, check=False)
            fault = fault or self.safety.silence
            cycles = ctl.cycles - self._cycles_at_diag
            saturated = ctl.saturated_cycles - self._saturated_at_diag
            period = (now - self._diag_ns) / 1e9 if self._diag_ns is not None and now > self._diag_ns else 0.0
            self._cycles_at_diag, self._saturated_at_diag, self._diag_ns = ctl.cycles, ctl.saturated_cycles, now
            status = DiagnosticStatus(name=f"{self.get_name()}: control", hardware_id="mit_manus")
            if fault == NO_STATE_YET:   # worded as the hand driver's waiting status, with what it commands
                status.level = DiagnosticStatus.WARN
                status.message = f"waiting for joint states on {self._state_topic} (zero torque)"
            elif fault is not None:
                status.level = DiagnosticStatus.ERROR
                status.message = f"zero torque: {fault}"
            elif ctl.tracking_fault is not None:   # until the next goal is accepted
                status.level = DiagnosticStatus.ERROR
                status.message = f"goal aborted by tracking supervision: {ctl.tracking_fault}"
            elif saturated:
                status.level = DiagnosticStatus.WARN
                status.message = f"torque saturated in {saturated} cycles"
            else:
                status.level = DiagnosticStatus.OK
                status.message = ctl.phase
            pos = ctl.position
            values = {
                "phase": ctl.phase,
                "trigger": self.trigger,
                "cycle_rate_hz": f"{cycles / period:.1f}" if period > 0 else "nan",
                "saturated_cycles": str(saturated),
                **self.timing.diagnostic_values(),  # the timer's cycles since the previous diagnostics
                "saturated_cycles_total": str(ctl.saturated_cycles),
                "faults_total": str(ctl.faults),
                "tracking_error_m": f"{ctl.last_error:.6f}",
                "torque_nm": str([round(float(t), 4) for t in ctl.last_tau]),
                "gains": f"kp {self.settings.kp:g} N/m, kd {self.settings.kd:g} N s/m",
                "state_age_s": f"{(now - self._fresh_ns) / 1e9:.3f}" if self._fresh_ns is not None else "inf",
                "state_age_wall_s": f"{self.safety.age_s(time.monotonic_ns()):.3f}",
                "watchdog_timeout_s": f"{self.safety.timeout_ns / 1e9:g} ({self.safety.timeout_name})",
                "watchdog_trips_total": str(self.safety.trips),
                "malformed_stamps_total": str(self.safety.malformed),
                "cmc_m": str([round(float(v), 5) for v in self.arm.ee_to_cmc(pos)]) if pos is not None else "[]",
                "last_refusal": self._last_rejection,
            }
            status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
            msg = DiagnosticArray(status=[status])
            msg.header.stamp = ns_to_stamp(now)
        self._diag_pub.publish(msg)

    # ------------------------------------------------------------------ shutdown
    def on_shutdown(self) -> None:
        """Last words (SIGINT, SIGTERM, an exception; called by ``run_node``): abort the goal and send
        a zero-effort command for every joint, the last message on the command topic."""
        with self._lock:
            self._closing = True
            cycle = self.controller.set_fault("the driver is shutting down")
            handle, self._goal_handle = self._goal_handle, None
            if cycle.outcome is not None and handle is not None:
                self._conclude(handle, cycle.outcome)
            cmd = JointState(name=list(self._names), effort=[0.0] * len(self._names))
            cmd.header.stamp = ns_to_stamp(self._state_stamp_ns if self._state_stamp_ns is not None else self._now_ns())
            self._cmd_pub.publish(cmd)
            self._last_command = cmd
        self._publish_diagnostics()   # ERROR: the arm is no longer controlled
        self._cmd_pub.wait_for_all_acked(Duration(nanoseconds=round(self._shutdown_ack * 1e9)))


def main(args: list[str] | None = None) -> int:
    """Console entry point ``manus_driver_node``."""
    return run_node(ManusDriverNode, args, description="MIT-Manus arm driver (Reach action, Cartesian PD).",
                    params_file=PARAMS_FILE, node_name=NODE_NAME)


if __name__ == "__main__":
    raise SystemExit(main())

"""The reach state machine the node calls once per control cycle. Pure module: numpy only.

A :class:`ReachController` holds the target, the current goal's straight line and its error
statistics. Each cycle the node passes the time (integer nanoseconds) and the measured joint
state to :meth:`ReachController.step` and publishes the torques it returns; a goal's feedback
and, when it ends, its :class:`Outcome` come back in the same :class:`Cycle`.

Phases of a goal: ``waiting`` (for its start time) -> ``moving`` (the quintic line) ->
``settling`` (holding the target) -> done. A cancel during ``moving`` slows the line's clock
smoothly to rest (``stopping``, see :func:`manus_driver.trajectory.stop_warp`) and holds there.
A fault (stale or invalid state) commands zero torque and aborts the goal; the first valid
state afterwards makes the controller hold where the arm then is.

Positions are end-effector positions in W internally; goals, feedback and results use the
hand's CMC (``arm.ee_to_cmc``), which differs by the constant flange offset.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from grasp_common.arm_model import ArmModel
from grasp_common.safety import saturation_run
from grasp_common.timelaw import Law
from numpy.typing import ArrayLike, NDArray

from manus_driver.control import cartesian_pd
from manus_driver.trajectory import CartesianLine, check_line, stop_warp

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
Phase = Literal["waiting", "moving", "stopping", "settling"]
Status = Literal["succeeded", "aborted", "canceled"]

NS = 1_000_000_000
BUSY_MESSAGE = "a reach goal is already running: one goal at a time (cancel it, or wait for its result)"


#: The fault of a controller that has had no joint state yet: it waits at zero torque (a normal start).
NO_STATE_YET = "no joint state received yet"


@dataclass(frozen=True)
class ReachSettings:
    """Gains, limits and defaults of the reach controller (all from the node's parameters).

    Attributes
    ----------
    kp, kd : float
        Cartesian stiffness (N/m) and damping (N s/m), > 0 and >= 0.
    torque_limits : tuple of float
        Per-joint torque saturation (N m), > 0.
    default_duration : float
        Trajectory duration used when a goal gives 0 (s), > 0.
    default_settle : float
        Settle time used when a goal gives a negative one (s), >= 0.
    success_tolerance : float
        Largest final CMC error of a successful goal (m), > 0.
    stop_time : float
        Length of the smooth stop after a cancel (s), >= 0.
    law : {"quintic", "cubic"}
        Time law of the straight line.
    path_tolerance : float
        Largest CMC tracking error while a goal runs (m), > 0; more aborts the goal.
    max_saturation_time : float
        Longest uninterrupted torque saturation while a goal runs (s), > 0; longer aborts it.
    """

    kp: float
    kd: float
    torque_limits: tuple[float, float]
    default_duration: float = 2.0
    default_settle: float = 1.0
    success_tolerance: float = 0.001
    stop_time: float = 0.3
    law: Law = "quintic"
    path_tolerance: float = 0.05
    max_saturation_time: float = 0.25

    def __post_init__(self) -> None:
        def bad(name: str, value: object, want: str) -> ValueError:
            return ValueError(f"parameter '{name}' must be {want}, got {value!r}")

        for name, lo_ok in (("kp", False), ("kd", True), ("default_duration", False), ("default_settle", True),
                            ("success_tolerance", False), ("stop_time", True), ("path_tolerance", False),
                            ("max_saturation_time", False)):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0 or (v == 0 and not lo_ok):
                raise bad(name, v, "a finite number " + (">= 0" if lo_ok else "> 0"))
        lim = np.asarray(self.torque_limits, dtype=float)
        if lim.shape != (2,) or not np.all(np.isfinite(lim)) or not np.all(lim > 0):
            raise bad("torque_limits", self.torque_limits, "two positive numbers")
        if self.law not in ("quintic", "cubic"):
            raise bad("law", self.law, "'quintic' or 'cubic'")


@dataclass(frozen=True)
class Feedback:
    """Progress of the running goal (CMC positions in W, m)."""

    elapsed: float
    phase: str
    error: float
    desired: FloatArray
    position: FloatArray


@dataclass(frozen=True)
class Outcome:
    """How a goal ended. ``success`` is true only for ``succeeded`` (final error within tolerance)."""

    status: Status
    success: bool
    message: str
    final_error: float
    max_error: float
    start_position: FloatArray
    final_position: FloatArray
    saturated: bool
    elapsed: float


@dataclass(frozen=True)
class Cycle:
    """What one control cycle produced."""

    tau: FloatArray
    saturated: BoolArray
    feedback: Feedback | None = None
    outcome: Outcome | None = None


@dataclass
class _Goal:
    target: FloatArray          # end effector, W
    duration: float
    settle: float
    start_ns: int
    phase: Phase = "waiting"
    line: CartesianLine | None = None
    t0_ns: int = 0
    end_ns: int = 0
    stop_ns: int = 0
    stop_base: float = 0.0
    cancel: bool = False
    max_error: float = 0.0
    saturated: bool = False
    saturated_since_ns: int | None = None
    start_position: FloatArray = field(default_factory=lambda: np.full(2, np.nan))


def state_problem(q: ArrayLike, qd: ArrayLike) -> str | None:
    """Why a joint state (positions, velocities of shoulder and elbow) is unusable, or None."""
    qa, qda = np.asarray(q, dtype=float), np.asarray(qd, dtype=float)
    if qa.shape != (2,) or qda.shape != (2,):
        return f"joint state needs 2 positions and 2 velocities, got {qa.size} and {qda.size}"
    if not all(math.isfinite(v) for v in (qa[0], qa[1], qda[0], qda[1])):
        return f"joint state is not finite (position {qa.tolist()}, velocity {qda.tolist()})"
    return None


class ReachController:
    """Straight-line reach under Cartesian PD, one goal at a time; see the module docstring.

    Parameters
    ----------
    arm : ArmModel
        Kinematics, workspace and flange offset.
    settings : ReachSettings
        Gains, limits, defaults.
    """

    def __init__(self, arm: ArmModel, settings: ReachSettings) -> None:
        self.arm = arm
        self.settings = settings
        self._limits = np.asarray(settings.torque_limits, dtype=float)
        self._hold: FloatArray | None = None
        self._position: FloatArray | None = None
        self._goal: _Goal | None = None
        self._fault: str | None = NO_STATE_YET
        self.cycles = 0
        self.saturated_cycles = 0
        self.faults = 0
        self.last_tau = np.zeros(2)
        self.last_saturated = np.zeros(2, dtype=bool)
        self.last_error = 0.0
        self.tracking_fault: str | None = None
        """Why the last goal was aborted by tracking supervision (path or goal tolerance,
        saturation), until the next goal is accepted; None otherwise."""

    # ------------------------------------------------------------------ status
    @property
    def busy(self) -> bool:
        """Whether a goal is accepted and not finished."""
        return self._goal is not None

    @property
    def phase(self) -> str:
        """``fault``, ``idle``, or the running goal's phase."""
        if self._fault is not None:
            return "fault"
        return "idle" if self._goal is None else self._goal.phase

    @property
    def fault(self) -> str | None:
        """The current fault's message, or None."""
        return self._fault

    @property
    def hold_target(self) -> FloatArray | None:
        """End-effector point held when idle (W, m), or None before the first valid state."""
        return None if self._hold is None else self._hold.copy()

    @property
    def position(self) -> FloatArray | None:
        """Last measured end-effector position (W, m)."""
        return None if self._position is None else self._position.copy()

    # ------------------------------------------------------------------ goals
    def resolve_times(self, duration: float, settle: float) -> tuple[float, float]:
        """Apply the defaults (``duration`` 0, ``settle`` < 0); raise ValueError for invalid values."""
        if not math.isfinite(duration) or duration < 0:
            raise ValueError(f"duration must be >= 0 s (0 = default {self.settings.default_duration} s), "
                             f"got {duration}")
        if not math.isfinite(settle):
            raise ValueError(f"settle_time must be a number of seconds (< 0 = default), got {settle}")
        return (duration if duration > 0 else self.settings.default_duration,
                settle if settle >= 0 else self.settings.default_settle)

    def check_goal(self, target_cmc: ArrayLike, duration: float = 0.0, settle: float = -1.0) -> str | None:
        """Why a goal would be rejected now (busy, fault, bad numbers, workspace, singularity), or None."""
        if self._goal is not None:
            return BUSY_MESSAGE
        try:
            self.resolve_times(duration, settle)
        except ValueError as exc:
            return str(exc)
        c = np.asarray(target_cmc, dtype=float).reshape(-1)
        if c.size not in (2, 3) or not np.all(np.isfinite(c[:2])):
            return f"target must be a finite CMC point (x, y[, z]) in the world frame, got {c.tolist()}"
        if self._fault is not None or self._position is None:
            return f"no valid arm state: {self._fault}"
        ee = self.arm.cmc_to_ee(c)
        problem = check_line(self.arm, self._position, ee)
        if problem is not None:
            return f"target CMC ({c[0]:.4f}, {c[1]:.4f}) m refused: {problem}"
        return None

    def submit(self, target_cmc: ArrayLike, duration: float = 0.0, settle: float = -1.0,
               start_ns: int = 0) -> str | None:
        """Accept a goal (returns None) or say why not (a message; nothing changes).

        Parameters
        ----------
        target_cmc : array_like
            Target CMC (x, y[, z]) in W (m); z is ignored (the arm is planar).
        duration, settle : float
            Trajectory and settle times (s); 0 / negative mean the defaults.
        start_ns : int
            Start at the first cycle whose time >= this (ns); 0 = the next cycle.
        """
        problem = self.check_goal(target_cmc, duration, settle)
        if problem is not None:
            return problem
        t, s = self.resolve_times(duration, settle)
        self.tracking_fault = None
        ee = self.arm.cmc_to_ee(np.asarray(target_cmc, dtype=float).reshape(-1))
        self._goal = _Goal(target=ee, duration=t, settle=s, start_ns=int(start_ns))
        return None

    def cancel(self) -> None:
        """Ask the running goal to stop: smoothly when moving, at once otherwise (takes effect next cycle)."""
        if self._goal is not None:
            self._goal.cancel = True

    # ------------------------------------------------------------------ cycles
    def set_fault(self, reason: str, t_ns: int | None = None) -> Cycle:
        """Zero torque; abort the running goal (its outcome is in the returned cycle).

        The first valid state given to :meth:`step` afterwards clears the fault.
        """
        outcome = None
        if self._fault is None:
            self.faults += 1
        self._fault = reason
        self._hold = None
        if self._goal is not None:
            outcome = self._finish(self._goal, "aborted", f"aborted: {reason}; the arm was stopped (zero torque)",
                                   self._position, None, t_ns)
        self.last_tau = np.zeros(2)
        self.last_saturated = np.zeros(2, dtype=bool)
        return Cycle(np.zeros(2), np.zeros(2, dtype=bool), None, outcome)

    def step(self, t_ns: int, q: ArrayLike, qd: ArrayLike) -> Cycle:
        """One control cycle at time ``t_ns`` with measured angles ``q`` and rates ``qd``.

        An unusable state (wrong size, NaN) is a fault: see :meth:`set_fault`.
        """
        problem = state_problem(q, qd)
        if problem is not None:
            return self.set_fault(problem, t_ns)
        qa, qda = np.asarray(q, dtype=float), np.asarray(qd, dtype=float)
        jac = self.arm.jacobian(qa)
        p = self.arm.fk(qa)
        v = jac @ qda
        self._position = p
        if self._fault is not None or self._hold is None:
            self._fault = None
            self._hold = p.copy()   # recover (or start) by holding where the arm is: zero torque at rest
        self.cycles += 1
        goal = self._goal
        outcome: Outcome | None = None
        feedback: Feedback | None = None
        pd, vd = self._hold, np.zeros(2)
        finished: Status | None = None
        message = ""
        if goal is not None:
            if goal.phase == "waiting":
                if goal.cancel:
                    outcome = self._finish(goal, "canceled", "canceled before it started", p, None, t_ns)
                    goal = None
                elif t_ns >= goal.start_ns:
                    problem = check_line(self.arm, p, goal.target)
                    if problem is not None:
                        outcome = self._finish(goal, "aborted", f"aborted at start: {problem}", p, None, t_ns)
                        goal = None
                    else:
                        goal.line = CartesianLine(p.copy(), goal.target, goal.duration, self.settings.law)
                        goal.t0_ns = t_ns
                        goal.end_ns = t_ns + round((goal.duration + goal.settle) * NS)
                        goal.start_position = p.copy()
                        goal.phase = "moving"
        if goal is not None and goal.line is not None:
            elapsed = (t_ns - goal.t0_ns) / NS
            if goal.cancel and goal.phase == "moving":
                goal.phase = "stopping"
                goal.stop_ns = t_ns
                goal.stop_base = elapsed
            if goal.phase == "moving" and elapsed >= goal.duration:
                goal.phase = "settling"
            if goal.phase == "moving":
                pd, vd, _ = goal.line.sample(elapsed)
            elif goal.phase == "stopping":
                advance, rate = stop_warp((t_ns - goal.stop_ns) / NS, self.settings.stop_time)
                pd, vd, _ = goal.line.sample(goal.stop_base + advance)
                vd = vd * rate
                if rate <= 0.0:
                    finished, message = "canceled", "canceled: stopped smoothly on the line and holding there"
            else:   # settling
                pd, vd = goal.target, np.zeros(2)
                if goal.cancel:
                    finished, message = "canceled", "canceled while settling: holding the target"
                elif t_ns >= goal.end_ns:
                    finished = "succeeded"
        e = pd - p
        tau, sat = cartesian_pd(jac, e, vd - v, self.settings.kp, self.settings.kd, self._limits)
        err = float(np.hypot(e[0], e[1]))
        if goal is not None and goal.line is not None and finished is None:
            message = self._tracking(goal, err, bool(sat.any()), t_ns)
            if message:   # abort; the safe state: hold where the arm is (damping its motion)
                finished, pd = "aborted", p.copy()
                self.tracking_fault = message
                tau, sat = cartesian_pd(jac, np.zeros(2), -v, self.settings.kp, self.settings.kd, self._limits)
        self.last_tau, self.last_saturated, self.last_error = tau, sat, err
        if bool(sat.any()):
            self.saturated_cycles += 1
        if goal is not None and goal.line is not None:
            goal.max_error = max(goal.max_error, err)
            goal.saturated = goal.saturated or bool(sat.any())
            elapsed = (t_ns - goal.t0_ns) / NS
            if finished is not None:
                self._hold = np.array(pd, dtype=float)
                outcome = self._finish(goal, finished, message, p, err, t_ns)
            else:
                feedback = Feedback(elapsed, goal.phase, err, self.arm.ee_to_cmc(pd), self.arm.ee_to_cmc(p))
        return Cycle(tau, sat, feedback, outcome)

    def _tracking(self, goal: _Goal, err: float, saturated: bool, t_ns: int) -> str:
        """Tracking supervision of a running goal: why to abort it now, or ''."""
        s = self.settings
        if err > s.path_tolerance:
            return (f"path tolerance exceeded: tracking error {err * 1e3:.1f} mm > path_tolerance "
                    f"{s.path_tolerance * 1e3:.1f} mm; holding the arm where it is")
        goal.saturated_since_ns, run = saturation_run(goal.saturated_since_ns, saturated, t_ns, s.max_saturation_time)
        if run is not None:
            return (f"torque saturated for {run:.3f} s > max_saturation_time "
                    f"{s.max_saturation_time:g} s; holding the arm where it is")
        return ""

    def _finish(self, goal: _Goal, status: Status, message: str, p: FloatArray | None, final_error: float | None,
                t_ns: int | None = None) -> Outcome:
        """End the goal and describe it; success (and status ``succeeded``) needs the tolerance met."""
        self._goal = None
        tol = self.settings.success_tolerance
        if final_error is None:
            final_error = math.nan if p is None else float(np.linalg.norm(goal.target - p))
        if status == "succeeded":
            if final_error <= tol:
                message = (f"reached: final error {final_error * 1e3:.3f} mm (tolerance {tol * 1e3:.3f} mm), "
                           f"max tracking error {goal.max_error * 1e3:.3f} mm")
            else:
                status = "aborted"
                message = (f"final error {final_error * 1e3:.3f} mm exceeds the tolerance {tol * 1e3:.3f} mm "
                           f"(max tracking error {goal.max_error * 1e3:.3f} mm): goal tolerance, holding the target")
                self.tracking_fault = message
        if goal.saturated:
            message += "; torque saturated during the goal"
        nan3 = np.full(3, np.nan)
        start = self.arm.ee_to_cmc(goal.start_position) if goal.line is not None else nan3
        final = self.arm.ee_to_cmc(p) if p is not None else nan3
        elapsed = (t_ns - goal.t0_ns) / NS if (t_ns is not None and goal.line is not None) else 0.0
        return Outcome(status, status == "succeeded", message, float(final_error), goal.max_error, start, final,
                       goal.saturated, elapsed)

"""The hand driver's control state machine, called once per control cycle by the node.

States:

- ``waiting``: no valid joint state yet; zero torque.
- ``holding``: PD on a constant target (at the first valid state, the measured position, so the
  torque at rest is exactly zero; after a goal, its target; after a cancel, where the hand was).
- ``moving``: a goal is active: waiting for its start time, then following its cubic trajectory
  from the measured position to the target, then settling.
- ``faulted``: the joint state is stale or invalid: zero torque, any goal aborted. The next valid
  state recovers to ``holding`` at the position measured then.

A goal ends when its trajectory has run its duration and every finger is either within
``goal_tolerance`` of the target on every actuated joint (and slower than ``settle_velocity``) or
has stopped on contact (:mod:`dlr_hand_driver.stall`): success. If that has not happened
``settle_timeout`` seconds after the trajectory's end, the goal is aborted naming the joints out of
tolerance. Fingers stopped on contact keep being driven toward the target (the PD saturates at the
torque limit: that is the grasp force). All times are integer nanoseconds. Pure module: numpy only.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from grasp_common.safety import saturation_run
from numpy.typing import ArrayLike, NDArray

from dlr_hand_driver.control import JointGains, pd_torque
from dlr_hand_driver.goal import JointGoal
from dlr_hand_driver.stall import StallDetector, StallParams
from dlr_hand_driver.structure import HandStructure
from dlr_hand_driver.trajectory import JointMotion

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
Status = Literal["succeeded", "aborted", "canceled"]
NS = 1_000_000_000


class GoalRefused(RuntimeError):
    """The controller cannot take a goal now (busy, faulted, or no joint state yet)."""


@dataclass(frozen=True)
class ControllerParams:
    """Completion criteria of a goal.

    Attributes
    ----------
    goal_tolerance : float
        Largest final error of an actuated joint for its finger to count as arrived (rad).
    settle_velocity : float
        Largest joint speed for a finger to count as arrived (rad/s).
    settle_timeout : float
        Time allowed after the trajectory's end to arrive (s).
    stall : StallParams
        Contact detection thresholds.
    path_tolerance : float
        Largest lead of an actuated joint over its trajectory while a goal's motion runs (rad), > 0
        (see :meth:`GraspController._tracking`: a lag is an object in the way, no tracking fault).
    max_saturation_time : float
        Longest uninterrupted torque saturation of such a finger's joint during the motion (s), > 0.
    """

    goal_tolerance: float
    settle_velocity: float
    settle_timeout: float
    stall: StallParams
    path_tolerance: float = 0.35
    max_saturation_time: float = 0.25

    def __post_init__(self) -> None:
        for name in ("goal_tolerance", "settle_velocity", "settle_timeout", "path_tolerance", "max_saturation_time"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name} must be a finite number >= 0, got {v}")
        if not (self.path_tolerance > 0.0 and self.max_saturation_time > 0.0):
            raise ValueError("path_tolerance and max_saturation_time must be > 0")


@dataclass(frozen=True)
class Outcome:
    """How a goal ended (maps onto ``grasp_interfaces/action/Grasp`` Result).

    ``final_error`` is ``target - final_position`` per joint; ``elapsed`` is the time from the motion's
    start (0 when it never started).
    """

    token: Any
    status: Status
    success: bool
    message: str
    joint_names: tuple[str, ...]
    target: FloatArray
    final_position: FloatArray
    final_error: FloatArray
    stopped_on_contact: tuple[str, ...]
    clamped_joints: tuple[str, ...]
    elapsed: float


@dataclass(frozen=True)
class Feedback:
    """Progress of the active goal: seconds since its start, ``desired - measured`` per joint."""

    token: Any
    elapsed: float
    error: FloatArray


@dataclass(frozen=True)
class Cycle:
    """What one control cycle produced.

    Attributes
    ----------
    effort : ndarray
        Torque per joint (N m); 0 on coupled joints and whenever the controller is not driving.
    desired : ndarray
        Desired position per joint (rad); NaN while not driving.
    saturated : ndarray of bool
        Joints whose PD torque was saturated.
    outcome : Outcome or None
        Set in the cycle a goal ended.
    feedback : Feedback or None
        Set while a goal's motion runs.
    """

    effort: FloatArray
    desired: FloatArray
    saturated: BoolArray
    outcome: Outcome | None = None
    feedback: Feedback | None = None


@dataclass
class _Active:
    token: Any
    goal: JointGoal
    start_ns: int
    points: Sequence[tuple[float, FloatArray]] | None = None
    t0_ns: int | None = None
    motion: JointMotion | None = None
    cancel: bool = False
    stall: StallDetector | None = field(default=None, repr=False)
    saturated_since_ns: int | None = None
    q0: FloatArray | None = None


class GraspController:
    """Per-cycle logic of the hand driver (see the module docstring).

    Parameters
    ----------
    structure : HandStructure
        The hand.
    gains : JointGains
        Per-joint PD gains; coupled joints must have zero gains and limits.
    params : ControllerParams
        Goal completion criteria.
    """

    def __init__(self, structure: HandStructure, gains: JointGains, params: ControllerParams) -> None:
        if gains.size != structure.size:
            raise ValueError(f"gains for {gains.size} joints, the hand has {structure.size}")
        coupled = ~structure.actuated
        if np.any(gains.kp[coupled] != 0) or np.any(gains.kd[coupled] != 0) or np.any(gains.tau_max[coupled] != 0):
            raise ValueError("coupled joints (DIP) are not actuated: their gains and torque limits must be 0")
        self.structure = structure
        self.gains = gains
        self.params = params
        self._act = np.flatnonzero(structure.actuated)
        self._fingers = {f: (structure.finger_indices(f), structure.finger_indices(f, actuated_only=True))
                         for f in structure.fingers}
        self._target: FloatArray | None = None
        self._active: _Active | None = None
        self._fault: str | None = None
        self._last_q: FloatArray | None = None
        self._last_t: int | None = None
        self._zero = np.zeros(structure.size)
        self.tracking_fault: str | None = None
        """Why the last goal was aborted by tracking supervision (path or goal tolerance,
        saturation), until the next goal begins; None otherwise."""

    # ------------------------------------------------------------------ queries
    @property
    def mode(self) -> str:
        """``waiting``, ``holding``, ``moving`` or ``faulted``."""
        if self._fault is not None:
            return "faulted"
        if self._target is None:
            return "waiting"
        return "moving" if self._active is not None else "holding"

    @property
    def fault(self) -> str | None:
        """Why the controller is faulted, or None."""
        return self._fault

    @property
    def target(self) -> FloatArray | None:
        """Current hold target per joint (rad), None before the first valid state or while faulted."""
        return None if self._target is None else self._target.copy()

    @property
    def active_token(self) -> Any:
        """Token of the active goal, or None."""
        return None if self._active is None else self._active.token

    @property
    def stopped_on_contact(self) -> tuple[str, ...]:
        """Fingers of the active goal currently detected as stopped on contact."""
        a = self._active
        return () if a is None or a.stall is None or a.motion is None else a.stall.stalled

    @property
    def busy(self) -> bool:
        """Whether a goal is active."""
        return self._active is not None

    # ------------------------------------------------------------------ commands
    def begin(self, token: Any, goal: JointGoal, start_ns: int = 0,
              points: Sequence[tuple[float, ArrayLike]] | None = None) -> None:
        """Make ``goal`` the active goal.

        Parameters
        ----------
        token : object
            Identifies the goal in :class:`Outcome` and :class:`Feedback`.
        goal : JointGoal
            Validated goal (target = its final point).
        start_ns : int
            Start at the first cycle whose time is >= this (0 = the next cycle).
        points : sequence of (time, point), optional
            Intermediate points (s since start, rad), the last one being ``goal.target`` at
            ``goal.duration``; default: one cubic segment over ``goal.duration``.

        Raises
        ------
        GoalRefused
            When a goal is active, the controller is faulted, or no joint state came yet.
        """
        if self._fault is not None:
            raise GoalRefused(f"the driver is in a safe stop: {self._fault}")
        if self._target is None:
            raise GoalRefused("no joint state received yet")
        if self._active is not None:
            raise GoalRefused("another goal is active (one goal at a time: cancel it first)")
        pts = None if points is None else [(float(t), np.asarray(p, dtype=float)) for t, p in points]
        self._active = _Active(token=token, goal=goal, start_ns=int(start_ns), points=pts,
                               stall=StallDetector(self._fingers, self.params.stall))
        self.tracking_fault = None

    def cancel(self, token: Any) -> bool:
        """Ask to cancel the goal ``token``: at the next cycle the hand holds where it is.

        Returns whether ``token`` is the active goal.
        """
        if self._active is None or self._active.token != token:
            return False
        self._active.cancel = True
        return True

    def preempt(self, message: str) -> Outcome | None:
        """End the active goal now (aborted with ``message``), holding the last measured position.

        Returns its outcome (None when no goal is active).
        """
        if self._active is None or self._last_q is None:
            return None
        return self._finish("aborted", False, message, self._last_q, self._last_t,
                            hold=self.structure.couple(self._last_q))

    def hold_position(self) -> None:
        """Without a goal: hold the last measured position from now on (no effect otherwise)."""
        if self._active is None and self._target is not None and self._last_q is not None:
            self._target = self.structure.couple(self._last_q)

    def safe_stop(self, reason: str) -> Cycle:
        """Enter the safe state (zero torque) because the joint state is unusable.

        Any active goal is aborted with ``reason``; the returned cycle carries its outcome.
        """
        outcome = None
        if self._active is not None:
            q = self._last_q if self._last_q is not None else np.full(self.structure.size, np.nan)
            outcome = self._finish("aborted", False, f"safe stop: {reason}", q, self._last_t)
        self._fault = reason
        self._target = None
        return Cycle(self._zero.copy(), np.full(self.structure.size, np.nan),
                     np.zeros(self.structure.size, dtype=bool), outcome=outcome)

    # ------------------------------------------------------------------ the cycle
    def step(self, t_ns: int, q: ArrayLike, qd: ArrayLike, stamp_ns: int | None = None,
             applied: ArrayLike | None = None) -> Cycle:
        """Run one control cycle at time ``t_ns`` on a measured state.

        Parameters
        ----------
        t_ns : int
            Cycle time (ns): the state's stamp, or the node clock.
        stamp_ns : int, optional
            When the state was measured (ns, its stamp; default ``t_ns``). Contact detection times
            blocked fingers on it, so a state repeated between two measurements is no evidence.
        q, qd : array_like
            Measured positions (rad) and velocities (rad/s) of every joint, structure order.
        applied : array_like, optional
            The torques the state reports applied (its efforts, structure order), or None: contact
            detection takes a finger whose torque is not applied for not held back
            (:class:`~dlr_hand_driver.stall.StallDetector`).

        Returns
        -------
        Cycle
            Torques, and the goal's outcome or feedback when there is one.
        """
        q = np.asarray(q, dtype=float).reshape(-1)
        qd = np.asarray(qd, dtype=float).reshape(-1)
        if q.size != self.structure.size or qd.size != self.structure.size:
            return self.safe_stop(f"joint state has {q.size}/{qd.size} values, expected {self.structure.size}")
        bad = ~(np.isfinite(q) & np.isfinite(qd))
        if np.any(bad):
            names = [self.structure.joint_names[i] for i in np.flatnonzero(bad)]
            return self.safe_stop(f"joint state not finite for {', '.join(names)}")
        t_ns = int(t_ns)
        self._last_q, self._last_t = q, t_ns
        if self._fault is not None or self._target is None:
            self._fault = None
            self._target = self.structure.couple(q)  # hold where the hand is (exactly zero torque at rest)
        outcome: Outcome | None = None
        feedback: Feedback | None = None
        desired = self._target
        qd_des = self._zero
        a = self._active
        if a is not None:
            if a.cancel:
                outcome = self._finish("canceled", False, "canceled: holding the current position", q, t_ns,
                                       hold=self.structure.couple(q))
                desired = self._target
            elif a.motion is None and t_ns >= a.start_ns:
                a.t0_ns = t_ns
                changes = a.goal.target != self._target
                q0 = np.where(changes, self.structure.couple(q), self._target)
                pts = a.points if a.points is not None else [(a.goal.duration, a.goal.target)]
                a.motion = JointMotion(q0, pts, law="cubic")
                a.q0 = q0
            if a.motion is not None and outcome is None:
                assert a.t0_ns is not None and a.stall is not None
                elapsed = (t_ns - a.t0_ns) / NS
                desired, qd_des, _ = a.motion.sample(elapsed)
                a.stall.update(t_ns if stamp_ns is None else int(stamp_ns), q, qd, desired, a.goal.target, applied)
                feedback = Feedback(a.token, elapsed, desired - q)
                outcome = self._check_done(a, q, qd, t_ns, elapsed)
                if outcome is not None:
                    desired, qd_des = self._target, self._zero
        tau, sat = pd_torque(self.gains, desired, qd_des, q, qd)
        if a is not None and outcome is None and a.motion is not None:
            message = self._tracking(a, desired, q, sat, t_ns)
            if message:   # abort; the safe state: hold the measured position
                self.tracking_fault = message
                outcome = self._finish("aborted", False, message, q, t_ns, hold=self.structure.couple(q))
                desired, qd_des = self._target, self._zero
                tau, sat = pd_torque(self.gains, desired, qd_des, q, qd)
        return Cycle(tau, desired.copy(), sat, outcome=outcome, feedback=feedback)

    # ------------------------------------------------------------------ internals
    def _tracking(self, a: _Active, desired: FloatArray, q: FloatArray, sat: BoolArray, t_ns: int) -> str:
        """Tracking supervision of the running motion: why to abort it now, or ''.

        The hand may lag its trajectory: an object in the way holds a finger back, by any amount (the
        contact stop). It must not lead it: an actuated joint the goal moves, further than
        ``path_tolerance`` past its desired angle in the direction of its motion or back past its
        start, is a fault; so is saturation ahead of the trajectory longer than ``max_saturation_time``.
        """
        assert a.q0 is not None
        p = self.params
        act = self._act
        direction = np.sign(a.goal.target[act] - a.q0[act])
        dev = q[act] - desired[act]
        lead = direction * dev    # 0 on joints this goal does not move (a finger held on the object)
        back = np.where(direction != 0.0, -direction * (q[act] - a.q0[act]), 0.0)
        off = np.maximum(lead, back)
        worst = int(np.argmax(off))
        if off[worst] > p.path_tolerance:
            name = self.structure.joint_names[act[worst]]
            return (f"path tolerance exceeded: {name} {math.degrees(off[worst]):.1f} deg ahead of its trajectory "
                    f"or back past its start > path_tolerance {math.degrees(p.path_tolerance):.1f} deg; holding the "
                    "measured position")
        a.saturated_since_ns, run = saturation_run(a.saturated_since_ns, bool(np.any(sat[act] & (lead > 0.0))), t_ns,
                                                   p.max_saturation_time)
        if run is not None:
            return (f"torque saturated ahead of the trajectory for {run:.3f} s > "
                    f"max_saturation_time {p.max_saturation_time:g} s; holding the measured position")
        return ""

    def _check_done(self, a: _Active, q: FloatArray, qd: FloatArray, t_ns: int, elapsed: float) -> Outcome | None:
        assert a.motion is not None and a.stall is not None
        if elapsed < a.motion.duration:
            return None
        p = self.params
        err = np.abs(a.goal.target - q)
        arrived = {f: bool(np.all(err[act] <= p.goal_tolerance) and np.all(np.abs(qd[idx]) <= p.settle_velocity))
                   for f, (idx, act) in self._fingers.items()}
        stalled = set(a.stall.stalled)
        if all(arrived[f] or f in stalled for f in self._fingers):
            stopped = [f for f in self._fingers if f in stalled and not arrived[f]]
            msg = "target reached" + (f"; stopped on contact: {', '.join(stopped)}" if stopped else "")
            return self._finish("succeeded", True, msg, q, t_ns)
        if elapsed >= a.motion.duration + p.settle_timeout:
            names = self.structure.joint_names
            late = [f"{names[i]} ({math.degrees(a.goal.target[i] - q[i]):+.2f} deg)"
                    for f in self._fingers if not (arrived[f] or f in stalled)
                    for i in self._fingers[f][1] if err[i] > p.goal_tolerance or abs(qd[i]) > p.settle_velocity]
            msg = (f"not within {math.degrees(p.goal_tolerance):.2f} deg of the target "
                   f"{p.settle_timeout:.3g} s after the trajectory's end: " + ", ".join(late))
            self.tracking_fault = f"goal tolerance: {msg}"
            return self._finish("aborted", False, msg, q, t_ns)
        return None

    def _finish(self, status: Status, success: bool, message: str, q: FloatArray, t_ns: int | None,
                hold: FloatArray | None = None) -> Outcome:
        a = self._active
        assert a is not None
        stopped = a.stall.stalled if (a.stall is not None and a.motion is not None) else ()
        elapsed = 0.0
        if a.t0_ns is not None and t_ns is not None:
            elapsed = (t_ns - a.t0_ns) / NS
        target = a.goal.target.copy()
        out = Outcome(token=a.token, status=status, success=success, message=message,
                      joint_names=self.structure.joint_names, target=target, final_position=q.copy(),
                      final_error=target - q, stopped_on_contact=tuple(stopped), clamped_joints=a.goal.clamped, elapsed=elapsed)
        self._active = None
        if hold is not None:
            self._target = hold
        elif a.motion is not None or status == "succeeded":
            self._target = target
        return out

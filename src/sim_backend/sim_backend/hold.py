"""The hold test: would the grasp hold the object? Run in simulated time on any engine (no rclpy).

After the grasp, with the drivers still in the loop and holding:

1. **gravity**: the table is removed (gravity then acts along an upright cylinder's axis) and the
   object's displacement relative to the palm (its centre in the hand frame H, from where it was
   right after the grasp) is recorded for ``hold_time``; ``held`` means it stays within
   ``slip_threshold``;
2. **pulls**: for each of the six world directions +-x, +-y, +-z in turn, the state right after the
   grasp is restored (an engine snapshot) and a force on the object's centre ramps at
   ``pull_rate`` (N/s, held per control cycle) until the object has slipped more than
   ``slip_threshold`` relative to the palm (the slip force is the force applied then) or the force
   reaches ``pull_max`` (no slip up to it).

In the end the state right after the grasp is restored and the table put back. Every transition
happens at a control-cycle boundary of simulated time, so in lockstep the result is bit-identical.
An engine whose object is fixed in the world (the builtin engine) cannot run it: :func:`unavailable`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from sim_backend.engine import Engine

NS_PER_S = 1_000_000_000

DIRECTIONS: tuple[tuple[str, tuple[float, float, float]], ...] = (
    ("+x", (1.0, 0.0, 0.0)), ("-x", (-1.0, 0.0, 0.0)), ("+y", (0.0, 1.0, 0.0)),
    ("-y", (0.0, -1.0, 0.0)), ("+z", (0.0, 0.0, 1.0)), ("-z", (0.0, 0.0, -1.0)))
"""The pull directions (world frame), in the order they are tested."""


@dataclass(frozen=True)
class HoldSettings:
    """The hold test's parameters (``hold.*`` of the backend; the trial sets them from trial.yaml).

    Attributes
    ----------
    hold_time : s of simulated time under gravity alone, > 0
    pull_rate : N/s, > 0
    pull_max : N, > 0
    slip_threshold : m of displacement relative to the palm that counts as a slip, > 0
    sample_every : record a sample every this many control cycles (>= 1)
    """

    hold_time: float
    pull_rate: float
    pull_max: float
    slip_threshold: float
    sample_every: int = 1

    def __post_init__(self) -> None:
        for name in ("hold_time", "pull_rate", "pull_max", "slip_threshold"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0.0):
                raise ValueError(f"hold.{name} must be a finite number > 0, got {v!r}")
        if not (isinstance(self.sample_every, int) and self.sample_every >= 1):
            raise ValueError(f"hold.sample_every must be an integer >= 1, got {self.sample_every!r}")

    @classmethod
    def from_parameters(cls, p: dict[str, Any]) -> HoldSettings:
        """Build from the backend's flat parameters (``hold.*``)."""
        return cls(float(p["hold.hold_time"]), float(p["hold.pull_rate"]), float(p["hold.pull_max"]),
                   float(p["hold.slip_threshold"]), int(p["hold.sample_every"]))


def unavailable(engine: Engine) -> str | None:
    """Why ``engine`` cannot run the hold test now, or None when it can."""
    if not engine.movable_object:
        return f"not available: the {engine.name} engine's object is fixed in the world"
    if engine.object_in_hand() is None:
        return "not available: there is no object in the scene"
    if engine.failure is not None:
        return f"not available: {engine.failure}"
    return None


class HoldTest:
    """One run of the hold test on an engine (see the module docstring).

    Call :meth:`before_cycle` before each control cycle's integration and :meth:`after_cycle`
    after it (before the cycle's states are published); :attr:`done` tells when it is over and
    :attr:`result` holds the report.

    Parameters
    ----------
    engine : an engine with a movable object (:func:`unavailable` is None)
    settings : HoldSettings
    request_id : echoed in the result
    """

    def __init__(self, engine: Engine, settings: HoldSettings, request_id: int = 0) -> None:
        reason = unavailable(engine)
        if reason is not None:
            raise ValueError(reason)
        self.settings = settings
        self.request_id = request_id
        self.started_ns = engine.time_ns
        engine.set_table(False)
        self._snapshot = engine.save_state()
        self._ref = np.asarray(engine.object_in_hand(), dtype=float)
        pose = engine.object_world_pose()
        self.grasp_state = {"arm": list(engine.arm_snapshot().position),
                            "hand": dict(zip(engine.hand_joint_names, engine.hand_arrays()[0].tolist(), strict=True)),
                            "object": None if pose is None else [pose[0].tolist(), pose[1].tolist()]}
        self._phase = -1                   # -1: gravity; 0..5: pull direction k
        self._t0 = engine.time_ns
        self._cycles = 0
        self._force = 0.0
        self._samples: list[list[float]] = []
        self.gravity: dict[str, Any] = {}
        self.pulls: list[dict[str, Any]] = []
        self.done = False
        self.result: dict[str, Any] = {}

    def _displacement(self, engine: Engine) -> float:
        p = engine.object_in_hand()
        return math.inf if p is None else float(np.linalg.norm(np.asarray(p) - self._ref))

    def before_cycle(self, engine: Engine) -> None:
        """Set the pull force for the coming cycle (zero-order hold of the ramp)."""
        if self.done or self._phase < 0:
            return
        s = self.settings
        self._force = min(s.pull_rate * (engine.time_ns - self._t0) / NS_PER_S, s.pull_max)
        engine.set_object_force(self._force * np.asarray(DIRECTIONS[self._phase][1]))

    def after_cycle(self, engine: Engine) -> None:
        """Record the cycle's displacement; move on to the next phase when this one is over."""
        if self.done:
            return
        s = self.settings
        t = (engine.time_ns - self._t0) / NS_PER_S
        disp = self._displacement(engine)
        if engine.failure is not None:
            self._finish(engine, engine.failure)
            return
        self._cycles += 1
        if self._cycles % s.sample_every == 0:
            self._samples.append([round(t, 6), round(self._force, 6), round(disp, 9)])
        if self._phase < 0:
            if t + 1e-12 >= s.hold_time:
                self.gravity = {"drift_m": disp, "max_drift_m": max([disp] + [x[2] for x in self._samples]),
                                "held": bool(max([disp] + [x[2] for x in self._samples]) <= s.slip_threshold),
                                "samples": self._samples}
                self._next(engine)
            return
        slipped = disp > s.slip_threshold
        if slipped or self._force >= s.pull_max:
            name, direction = DIRECTIONS[self._phase]
            self.pulls.append({"direction": name, "vector": list(direction), "slipped": bool(slipped),
                               "slip_force_n": self._force if slipped else None, "max_force_n": self._force,
                               "displacement_m": disp, "samples": self._samples})
            self._next(engine)

    def _next(self, engine: Engine) -> None:
        self._phase += 1
        self._samples = []
        self._cycles = 0
        self._force = 0.0
        engine.restore_state(self._snapshot)
        engine.set_object_force((0.0, 0.0, 0.0))
        self._t0 = engine.time_ns
        if self._phase >= len(DIRECTIONS):
            self._finish(engine, None)

    def _finish(self, engine: Engine, error: str | None) -> None:
        if error is None:
            engine.restore_state(self._snapshot)
        engine.set_object_force((0.0, 0.0, 0.0))
        engine.set_table(True)
        s = self.settings
        self.done = True
        self.result = {
            "id": self.request_id, "available": error is None, "error": error, "engine": engine.name,
            "started_s": self.started_ns / NS_PER_S, "ended_s": engine.time_ns / NS_PER_S,
            "hold_time_s": s.hold_time, "pull_rate_n_per_s": s.pull_rate, "pull_max_n": s.pull_max,
            "slip_threshold_m": s.slip_threshold, "held": bool(self.gravity.get("held", False)),
            "gravity": self.gravity, "pulls": self.pulls, "grasp_state": self.grasp_state,
        }

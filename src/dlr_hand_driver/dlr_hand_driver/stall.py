"""Contact (stall) detection per finger, as gripper controllers detect stalls.

A finger is *blocked* in a control cycle when every one of its joints moves slower than
``velocity`` while at least one of its actuated joints is more than ``error`` short of both the
trajectory's desired angle and the final target (so a finger merely resting at the start or the end
of a motion is not blocked). A finger blocked without interruption for ``time`` seconds has
*stopped on contact*; that is latched for the rest of the goal, unless the finger later comes
within ``release_error`` of its target (it was only slowed down). A blocked stretch counts only
while the driver's control cycles follow one another within ``max_cycle_gap``: across a longer gap
(the driver's own loop stalled) the hardware may have applied zero torque (its command timeout),
so a finger that did not move proves no contact, and the stretch starts again (seen without it: a
starved loop reported a finger "stopped on contact" 0.71 rad short, with no object). Likewise a
finger counts as blocked only while the state says its torque is applied: when the state carries
the applied efforts, a finger whose actuated joints all report exactly zero is not driven (the
hardware zeroed its torque: a second commander on the command topic, the command watchdog), so
its standing still proves no contact (seen without it: a grasp with no object "succeeded, stopped
on contact" while the backend held the hand at zero torque). Times are integer nanoseconds. Pure
module: numpy only.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

IntArray = NDArray[np.intp]


@dataclass(frozen=True)
class StallParams:
    """Stall thresholds.

    Attributes
    ----------
    velocity : float
        Joint speed below which a joint counts as not moving (rad/s), > 0.
    error : float
        Shortfall from the desired angle and from the target above which a joint counts as held
        back (rad), > 0.
    time : float
        How long a finger must stay blocked to count as stopped on contact (s), >= 0.
    release_error : float
        A stalled finger whose actuated joints all come within this of the target is no longer
        reported as stopped (rad), >= 0.
    max_cycle_gap : float
        Longest interval between two control cycles within one blocked stretch (s), > 0: at most the
        command timeout of the hardware (the simulation's ``command_timeout``, 0.05 s).
    """

    velocity: float
    error: float
    time: float
    release_error: float
    max_cycle_gap: float = 0.05

    def __post_init__(self) -> None:
        for name in ("velocity", "error", "time", "release_error", "max_cycle_gap"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"stall {name} must be a finite number >= 0, got {v}")
        if self.velocity <= 0.0 or self.error <= 0.0 or self.max_cycle_gap <= 0.0:
            raise ValueError("stall velocity, error and max_cycle_gap must be > 0")


class StallDetector:
    """Tracks which fingers stopped on contact during one goal.

    Parameters
    ----------
    fingers : mapping
        Finger name -> (indices of all its joints, indices of its actuated joints).
    params : StallParams
        Thresholds.
    """

    def __init__(self, fingers: Mapping[str, tuple[ArrayLike, ArrayLike]], params: StallParams) -> None:
        self.params = params
        self._groups = {f: (np.asarray(a, dtype=np.intp), np.asarray(b, dtype=np.intp))
                        for f, (a, b) in fingers.items()}
        size = 1 + max((int(np.max(np.concatenate([a, b]))) for a, b in self._groups.values() if a.size + b.size),
                       default=-1)
        # finger x joint membership matrices: one vectorized test per cycle for all fingers
        self._all = np.zeros((len(self._groups), size), dtype=bool)
        self._act = np.zeros((len(self._groups), size), dtype=bool)
        for k, (a, b) in enumerate(self._groups.values()):
            self._all[k, a] = True
            self._act[k, b] = True
        self._names = tuple(self._groups)
        self._time_ns = round(params.time * 1e9)
        self._gap_ns = round(params.max_cycle_gap * 1e9)
        self._last_t: int | None = None
        self._blocked_since: dict[str, int | None] = {}
        self._stalled: dict[str, bool] = {}
        self.reset()

    def reset(self) -> None:
        """Forget everything (a new goal begins)."""
        self._blocked_since = {f: None for f in self._groups}
        self._stalled = {f: False for f in self._groups}
        self._last_t = None

    @property
    def stalled(self) -> tuple[str, ...]:
        """Fingers currently reported as stopped on contact, in the order given."""
        return tuple(f for f in self._groups if self._stalled[f])

    def is_stalled(self, finger: str) -> bool:
        """Whether ``finger`` is reported as stopped on contact."""
        return self._stalled[finger]

    def update(self, t_ns: int, q: ArrayLike, qd: ArrayLike, q_des: ArrayLike, q_target: ArrayLike,
               applied: ArrayLike | None = None) -> tuple[str, ...]:
        """Account for one control cycle and return the fingers stopped on contact.

        Parameters
        ----------
        t_ns : int
            Cycle time (ns).
        q, qd : array_like
            Measured positions (rad) and velocities (rad/s) of every joint.
        q_des : array_like
            Desired positions of the trajectory at ``t_ns`` (rad).
        q_target : array_like
            Final targets (rad).
        applied : array_like, optional
            The torques the hardware reports applied to every joint (the state's efforts, N m), or
            None when the state carries none.
        """
        q = np.asarray(q, dtype=float)
        qd = np.asarray(qd, dtype=float)
        p = self.params
        moving = np.abs(qd) >= p.velocity
        short_tgt = np.abs(np.asarray(q_target, dtype=float) - q)
        held_back = (np.abs(np.asarray(q_des, dtype=float) - q) > p.error) & (short_tgt > p.error)
        still = ~np.any(self._all & moving, axis=1)
        held = np.any(self._act & held_back, axis=1)
        if applied is not None:   # a finger whose torque is not applied is not held back by anything
            held &= np.any(self._act & (np.asarray(applied, dtype=float) != 0.0), axis=1)
        arrived = ~np.any(self._act & (short_tgt > p.release_error), axis=1)
        t = int(t_ns)
        if self._last_t is not None and t - self._last_t > self._gap_ns:   # the loop stalled: no evidence
            self._blocked_since = dict.fromkeys(self._names)
        self._last_t = t
        for k, f in enumerate(self._names):
            if still[k] and held[k]:
                since = self._blocked_since[f]
                if since is None:
                    self._blocked_since[f] = since = t
                if t - since >= self._time_ns:
                    self._stalled[f] = True
            else:
                self._blocked_since[f] = None
            if self._stalled[f] and arrived[k]:
                self._stalled[f] = False
        return self.stalled

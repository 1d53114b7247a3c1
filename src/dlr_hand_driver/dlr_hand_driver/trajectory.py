"""Joint trajectories of the hand: the cubic time law through one or more points.

A goal is one segment ``q = q0 + (qf - q0)(3 tau^2 - 2 tau^3)`` (position, velocity and
acceleration from :class:`grasp_common.timelaw.PolynomialTrajectory` with ``law="cubic"``, the same
code as the arm's quintic). A ``trajectory_msgs/JointTrajectory`` with several points is a chain of
such segments, each starting and ending at rest at its points. Times are seconds since the motion's
start. Pure module: numpy only.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from grasp_common.timelaw import Law, PolynomialTrajectory
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


class JointMotion:
    """Piecewise time-law motion through points, at rest at each point.

    Parameters
    ----------
    q0 : array_like
        Start point (rad).
    points : sequence of (time, point)
        Times since the start (s, strictly increasing, > 0) and the points reached then (rad).
    law : {"cubic", "quintic"}
        Time law of every segment.
    """

    def __init__(self, q0: ArrayLike, points: Sequence[tuple[float, ArrayLike]], law: Law = "cubic") -> None:
        if not points:
            raise ValueError("a joint motion needs at least one point")
        start = np.asarray(q0, dtype=float).reshape(-1)
        segments: list[PolynomialTrajectory] = []
        t_prev = 0.0
        q_prev = start
        for t, q in points:
            t = float(t)
            if not (math.isfinite(t) and t > t_prev):
                raise ValueError(f"point times must be finite and strictly increasing from 0, got {t} after {t_prev}")
            qf = np.asarray(q, dtype=float).reshape(-1)
            segments.append(PolynomialTrajectory(q_prev, qf, t - t_prev, law=law, t0=t_prev))
            t_prev, q_prev = t, qf
        self._segments = segments
        self._ends = np.array([s.t_end for s in segments])

    @property
    def duration(self) -> float:
        """Time of the last point (s)."""
        return float(self._ends[-1])

    @property
    def start(self) -> FloatArray:
        """The start point."""
        return self._segments[0].q0

    @property
    def final(self) -> FloatArray:
        """The last point."""
        return self._segments[-1].qf

    @property
    def segments(self) -> tuple[PolynomialTrajectory, ...]:
        """The segments, in time order."""
        return tuple(self._segments)

    def sample(self, t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Position, velocity and acceleration at ``t`` s after the start (held outside [0, duration])."""
        k = int(np.searchsorted(self._ends, t, side="left"))
        return self._segments[min(k, len(self._segments) - 1)].sample(t)

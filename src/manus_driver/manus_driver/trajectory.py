"""Straight-line Cartesian trajectories for the planar arm, and the checks a line must pass.

The time law is the shared :class:`grasp_common.timelaw.PolynomialTrajectory` (quintic by
default: ``s = 10 tau^3 - 15 tau^4 + 6 tau^5``). Pure module: numpy only.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from grasp_common.arm_model import ArmModel
from grasp_common.timelaw import Law, PolynomialTrajectory, time_law_at
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class CartesianLine:
    """Point-to-point straight line ``p(t) = p0 + (p1 - p0) s(t / T)``, t from the motion's start.

    Parameters
    ----------
    start, end : array_like, shape (2,)
        End-effector positions in W (m).
    duration : float
        ``T`` (s), > 0.
    law : {"quintic", "cubic"}
        Time law (the paper uses the quintic).
    """

    start: FloatArray
    end: FloatArray
    duration: float
    law: Law = "quintic"
    _traj: PolynomialTrajectory = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        traj = PolynomialTrajectory(np.asarray(self.start, dtype=float), np.asarray(self.end, dtype=float),
                                    float(self.duration), self.law, 0.0)
        object.__setattr__(self, "_traj", traj)
        object.__setattr__(self, "start", traj.q0)
        object.__setattr__(self, "end", traj.qf)

    def sample(self, t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Position, velocity and acceleration at ``t`` seconds after the start (held outside [0, T])."""
        return self._traj.sample(t)

    def sample_many(self, t: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Vectorized :meth:`sample`; rows are times."""
        return self._traj.sample_many(t)

    @property
    def length(self) -> float:
        """Path length (m)."""
        return float(np.linalg.norm(self.end - self.start))

    @property
    def peak_speed(self) -> float:
        """Largest speed along the line (m/s), reached at mid-time for the symmetric laws."""
        return time_law_at(self.law, 0.5)[1] * self.length / self.duration


def stop_warp(t: float, stop_time: float) -> tuple[float, float]:
    """Smooth stop by time scaling: the trajectory's clock slows from rate 1 to 0 over ``stop_time``.

    The rate is ``1 - sigma(t / stop_time)`` with the cubic time law ``sigma``, so the desired
    position and velocity stay continuous and the motion stops on the path, never beyond where
    it was heading (the warped clock advances by at most ``stop_time / 2``).

    Parameters
    ----------
    t : float
        Seconds since the stop began (>= 0).
    stop_time : float
        Length of the stop (s); <= 0 stops at once.

    Returns
    -------
    advance, rate : float
        How far the trajectory's clock advanced since the stop began (s), and its current rate.
    """
    if stop_time <= 0.0:
        return 0.0, 0.0
    tau = min(max(t / stop_time, 0.0), 1.0)
    sigma = time_law_at("cubic", tau)[0]
    # integral of (1 - 3 u^2 + 2 u^3) du from 0 to tau
    return stop_time * (tau - tau**3 + 0.5 * tau**4), 1.0 - sigma


def line_singularity_distance(arm: ArmModel, p0: ArrayLike, p1: ArrayLike) -> float:
    """Smallest distance to the arm's singular circles along the segment ``p0 -> p1`` (exact).

    The distance from the base is convex along a segment, so its range is
    ``[distance of the segment from the base, farther end's distance]``; the singularity
    distance ``min(|r - (l1 + l2)|, |r - |l1 - l2||)`` is zero if that range holds a singular
    radius and is otherwise smallest at an end of the range.
    """
    return _line_singularity(arm, p0, p1)[0]


def _line_singularity(arm: ArmModel, p0: ArrayLike, p1: ArrayLike) -> tuple[float, float]:
    """(distance, the nearest singular radius) for :func:`line_singularity_distance`."""
    a = np.asarray(p0, dtype=float) - np.asarray(arm.base)
    b = np.asarray(p1, dtype=float) - np.asarray(arm.base)
    d = b - a
    dd = float(d @ d)
    s = 0.0 if dd == 0.0 else min(max(-float(a @ d) / dd, 0.0), 1.0)
    r_lo = float(np.linalg.norm(a + s * d))
    r_hi = max(float(np.linalg.norm(a)), float(np.linalg.norm(b)))
    l1, l2 = arm.links
    radii = (l1 + l2, abs(l1 - l2))
    for rs in radii:
        if r_lo <= rs <= r_hi:
            return 0.0, rs
    return min((abs(r - rs), rs) for r in (r_lo, r_hi) for rs in radii)


def check_line(arm: ArmModel, p0: ArrayLike, p1: ArrayLike) -> str | None:
    """Why the straight end-effector line ``p0 -> p1`` must not be executed, or None if it may.

    Refused: a non-finite point; an end point outside the workspace (by how much); a line that
    comes closer than ``arm.min_singularity_distance`` to a singular circle, unless it starts
    that close and only moves away (so the arm can always leave a singular region).
    """
    a = np.asarray(p0, dtype=float).reshape(-1)
    b = np.asarray(p1, dtype=float).reshape(-1)
    if a.shape != (2,) or b.shape != (2,) or not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        return f"line end points must be finite (x, y) pairs, got {p0!r} and {p1!r}"
    margin = float(arm.workspace_margin(b))
    if margin < 0.0:
        return (f"end-effector target ({b[0]:.4f}, {b[1]:.4f}) m is {-margin:.4f} m outside the workspace "
                f"x {list(arm.workspace_x)}, y {list(arm.workspace_y)} m")
    limit = arm.min_singularity_distance
    d_line, radius = _line_singularity(arm, a, b)
    d_start = float(arm.singularity_distance(a))
    if d_line < limit and d_line < d_start - 1e-12:
        which = "outer" if radius == sum(arm.links) else "inner"
        what = f"the arm's {which} reach boundary r = {radius:.4f} m from the shoulder (a singularity)"
        if d_line < 1e-9:
            return (f"straight line from ({a[0]:.4f}, {a[1]:.4f}) to ({b[0]:.4f}, {b[1]:.4f}) m crosses {what}; "
                    f"at least {limit:.4f} m clearance is required")
        return (f"straight line from ({a[0]:.4f}, {a[1]:.4f}) to ({b[0]:.4f}, {b[1]:.4f}) m passes {d_line:.4f} m "
                f"from {what}: {limit - d_line:.4f} m closer than the allowed {limit:.4f} m")
    return None

"""Polynomial time laws shared by the arm (quintic) and hand (cubic) drivers.

A time law maps normalized time ``tau = t / T`` in [0, 1] to a path parameter ``s`` in [0, 1]
with ``s(0) = 0`` and ``s(1) = 1``. Both drivers use the same :class:`PolynomialTrajectory`, so a
trajectory ``q(t) = q0 + (qf - q0) s(t / T)`` is one piece of code whatever the polynomial;
:func:`time_law` evaluates a law on arrays, :func:`time_law_at` at one ``tau`` (a control cycle).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

Law = Literal["cubic", "quintic"]

# Coefficients of s(tau) in increasing powers of tau.
_COEFFS: dict[str, tuple[float, ...]] = {
    # s = 3 tau^2 - 2 tau^3 (zero velocity at both ends)
    "cubic": (0.0, 0.0, 3.0, -2.0),
    # s = 10 tau^3 - 15 tau^4 + 6 tau^5 (zero velocity and acceleration at both ends)
    "quintic": (0.0, 0.0, 0.0, 10.0, -15.0, 6.0),
}


def _coefficients(law: str) -> tuple[float, ...]:
    try:
        return _COEFFS[law]
    except KeyError:
        raise ValueError(f"unknown time law {law!r}; expected one of {sorted(_COEFFS)}") from None


def _horner(c: tuple[float, ...], tc: Any) -> tuple[Any, Any, Any]:
    """``s``, ``ds/dtau``, ``d2s/dtau2`` at ``tc`` (a float or an array: the same operations, the same
    rounding) by Horner's rule for the three at once."""
    s = ds = dds = 0.0 * tc
    for k in range(len(c) - 1, -1, -1):
        dds = dds * tc + 2.0 * ds
        ds = ds * tc + s
        s = s * tc + c[k]
    return s, ds, dds


def time_law(law: Law, tau: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Evaluate a time law and its first two derivatives with respect to ``tau``.

    Parameters
    ----------
    law : {"cubic", "quintic"}
        Which polynomial.
    tau : array_like
        Normalized time; values outside [0, 1] are clamped (the motion holds its end points).

    Returns
    -------
    s, ds, dds : ndarray
        ``s(tau)``, ``ds/dtau`` and ``d2s/dtau2``, shaped like ``tau``. Outside [0, 1] the
        derivatives are zero.
    """
    c = _coefficients(law)
    t = np.asarray(tau, dtype=float)
    inside = (t > 0.0) & (t < 1.0)
    s, ds, dds = _horner(c, np.clip(t, 0.0, 1.0))
    # Both laws rise monotonically from 0 to 1; rounding near tau = 1 can give 1 + 2e-16, which
    # would put a motion (ever so slightly) past its target.
    return np.clip(s, 0.0, 1.0), np.where(inside, ds, 0.0), np.where(inside, dds, 0.0)


def time_law_at(law: Law, tau: float) -> tuple[float, float, float]:
    """:func:`time_law` at one ``tau``, in floats: the same values to the last bit, without numpy's
    cost per call on a scalar (the drivers evaluate it every control cycle)."""
    c = _coefficients(law)
    t = float(tau)
    s, ds, dds = _horner(c, min(max(t, 0.0), 1.0))
    if not 0.0 < t < 1.0:
        ds = dds = 0.0
    return min(max(s, 0.0), 1.0), ds, dds


@dataclass(frozen=True)
class PolynomialTrajectory:
    """Point-to-point trajectory ``q(t) = q0 + (qf - q0) s((t - t0) / T)`` in any dimension.

    Parameters
    ----------
    q0, qf : ndarray
        Start and end points (joint angles, Cartesian positions, ...), same shape.
    duration : float
        ``T`` in seconds, > 0.
    law : {"cubic", "quintic"}
        The time law.
    t0 : float
        Start time in seconds (any clock).
    """

    q0: NDArray[np.float64]
    qf: NDArray[np.float64]
    duration: float
    law: Law = "quintic"
    t0: float = 0.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.duration) and self.duration > 0.0):
            raise ValueError(f"trajectory duration must be a positive number of seconds, got {self.duration}")
        q0 = np.asarray(self.q0, dtype=float)
        qf = np.asarray(self.qf, dtype=float)
        if q0.shape != qf.shape:
            raise ValueError(f"start and end points differ in shape: {q0.shape} vs {qf.shape}")
        if not (np.all(np.isfinite(q0)) and np.all(np.isfinite(qf))):
            raise ValueError("trajectory end points must be finite")
        object.__setattr__(self, "q0", q0)
        object.__setattr__(self, "qf", qf)
        _coefficients(self.law)  # validates the law's name

    def sample(self, t: float) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Position, velocity and acceleration at time ``t`` (held at the ends outside the motion)."""
        s, ds, dds = time_law_at(self.law, (t - self.t0) / self.duration)
        delta = self.qf - self.q0
        return (self.q0 + delta * s,
                delta * ds / self.duration,
                delta * dds / self.duration**2)

    def sample_many(self, t: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Vectorized :meth:`sample`: rows are times, columns the trajectory's dimensions."""
        tau = (np.asarray(t, dtype=float).reshape(-1) - self.t0) / self.duration
        s, ds, dds = time_law(self.law, tau)
        q0 = self.q0.reshape(1, -1)
        delta = self.qf.reshape(1, -1) - q0
        return (q0 + delta * s[:, None],
                delta * ds[:, None] / self.duration,
                delta * dds[:, None] / self.duration**2)

    @property
    def t_end(self) -> float:
        """Time at which the motion ends."""
        return self.t0 + self.duration

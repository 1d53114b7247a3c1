"""Timing of a periodic control loop, as both drivers report it on ``/diagnostics``.

:class:`LoopTiming` keeps a window of cycle wall times (rate and period percentiles between two
diagnostics) and, since its creation, the number of periods and of periods whose error
``|period - nominal|`` exceeded a threshold: their ratio over a whole run says exactly whether the
run's p99 period error is under that threshold (it is when fewer than 1 % of the periods exceed
it), which per-window percentiles cannot. Pure module: numpy only.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


class LoopTiming:
    """Timing of a periodic loop from the wall times of its cycles.

    Parameters
    ----------
    period : float
        Nominal period (s).
    window : int
        Number of most recent cycles kept for the window figures.
    error_threshold : float
        Period error (s) above which a period is counted in :attr:`over_total`.
    """

    def __init__(self, period: float, window: int = 5000, error_threshold: float = 0.001) -> None:
        if not (math.isfinite(period) and period > 0.0):
            raise ValueError(f"loop period must be > 0, got {period}")
        if not (math.isfinite(error_threshold) and error_threshold > 0.0):
            raise ValueError(f"period error threshold must be > 0 s, got {error_threshold}")
        self.period = float(period)
        self.error_threshold = float(error_threshold)
        self._period_ns = round(self.period * 1e9)
        self._threshold_ns = round(self.error_threshold * 1e9)
        self._t: deque[int] = deque(maxlen=max(2, int(window)))
        self._last: int | None = None
        self.periods_total = 0
        """Periods measured since creation."""
        self.over_total = 0
        """Of those, periods whose error exceeded ``error_threshold``."""

    def tick(self, wall_ns: int) -> None:
        """Record one cycle at wall time ``wall_ns`` (ns, monotonic)."""
        t = int(wall_ns)
        if self._last is not None:
            self.periods_total += 1
            if abs(t - self._last - self._period_ns) > self._threshold_ns:
                self.over_total += 1
        self._last = t
        self._t.append(t)

    def reset(self) -> None:
        """Start a new window (the next period is still measured from the last cycle); the totals stay."""
        self._t.clear()
        if self._last is not None:
            self._t.append(self._last)

    @property
    def count(self) -> int:
        """Cycles recorded in the window."""
        return len(self._t)

    def periods(self) -> FloatArray:
        """Periods between the window's cycles (s)."""
        t = np.fromiter(self._t, dtype=np.int64, count=len(self._t))
        return np.diff(t).astype(float) / 1e9

    def summary(self) -> dict[str, float]:
        """Figures of the window (NaN with fewer than 2 cycles).

        Keys: ``rate`` (Hz, periods over their summed span), ``rate_fraction`` (of nominal),
        ``period_median``, ``period_p99``, ``period_max`` (s), ``error_median``, ``error_p99``,
        ``error_max`` (s, of ``|period - nominal|``) and ``periods`` (count).
        """
        p = self.periods()
        keys = ("rate", "rate_fraction", "period_median", "period_p99", "period_max", "error_median",
                "error_p99", "error_max")
        if p.size == 0:
            out = dict.fromkeys(keys, float("nan"))
            out["periods"] = 0.0
            return out
        span = float(np.sum(p))
        rate = p.size / span if span > 0 else float("inf")
        err = np.abs(p - self.period)
        return {"rate": rate, "rate_fraction": rate * self.period, "period_median": float(np.median(p)),
                "period_p99": float(np.percentile(p, 99)), "period_max": float(np.max(p)),
                "error_median": float(np.median(err)), "error_p99": float(np.percentile(err, 99)),
                "error_max": float(np.max(err)), "periods": float(p.size)}

    def diagnostic_values(self) -> dict[str, str]:
        """The window's and the totals' figures as ``/diagnostics`` key-values; starts a new window.

        ``loop_rate_hz``; ``loop_period_ms_p50_p99_max`` and ``period_error_ms_p50_p99_max`` (the
        window); ``loop_periods`` (window); ``loop_periods_total``, ``period_errors_over_threshold_total``
        and ``period_error_threshold_ms`` (since start: a run's exact share of late periods is the
        difference of two diagnostics' totals).
        """
        s = self.summary()
        self.reset()
        return {
            "loop_rate_hz": f"{s['rate']:.2f}",
            "loop_period_ms_p50_p99_max": " ".join(f"{s[k] * 1e3:.3f}" for k in
                                                   ("period_median", "period_p99", "period_max")),
            "period_error_ms_p50_p99_max": " ".join(f"{s[k] * 1e3:.3f}" for k in
                                                    ("error_median", "error_p99", "error_max")),
            "loop_periods": str(int(s["periods"])),
            "loop_periods_total": str(self.periods_total),
            "period_errors_over_threshold_total": str(self.over_total),
            "period_error_threshold_ms": f"{self.error_threshold * 1e3:.3f}",
        }

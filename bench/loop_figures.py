"""The drivers' own-clock loop figures, from their ``/diagnostics`` (both driver benchmarks).

Both drivers publish :meth:`grasp_common.loop_timing.LoopTiming.diagnostic_values`: per
diagnostics window, the period and period-error percentiles; since start, the periods and those
off nominal by more than the threshold (1 ms). The totals' difference across the measurement
window gives its exact share of late periods: under 1 % means a p99 period error under 1 ms for
the window as a whole. The per-window p99 is shown too (median and worst window).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def _triples(diags: list[dict[str, str]], key: str) -> np.ndarray:
    rows = [list(map(float, d[key].split())) for d in diags if "nan" not in d.get(key, "nan")]
    return np.asarray(rows) if rows else np.full((1, 3), math.nan)


def own_clock_rows(diags: list[dict[str, Any]], rate_hz: float) -> list[tuple[str, str, str, str]]:
    """Table rows (metric, value, target, met) from a benchmark's diagnostics.

    ``diags``: every diagnostics status of the driver as key-value dicts in arrival order, each
    with ``recording`` "True" during the measurement window. The window is covered by its
    diagnostics and the first one after it; its totals start at the last one before it.
    """
    inside = [i for i, d in enumerate(diags) if d.get("recording") == "True"]
    if not inside:
        return [("driver loop figures (own clock)", "n/a (no diagnostics during the window)", "", "")]
    last = min(inside[-1] + 1, len(diags) - 1)
    window = [diags[i] for i in inside] + ([diags[last]] if last != inside[-1] else [])
    timed = [d for d in window if d.get("loop_periods", "0") != "0"]
    if not timed:
        return [("driver loop figures (own clock)", "n/a (no timer cycles: trigger state)", "", "")]
    periods = _triples(timed, "loop_period_ms_p50_p99_max")
    errors = _triples(timed, "period_error_ms_p50_p99_max")
    rates = [float(d["loop_rate_hz"]) for d in timed if d.get("loop_rate_hz", "nan") != "nan"]
    first = diags[inside[0] - 1] if inside[0] > 0 else {}
    n = int(diags[last]["loop_periods_total"]) - int(first.get("loop_periods_total", 0))
    over = int(diags[last]["period_errors_over_threshold_total"]) - int(first.get("period_errors_over_threshold_total", 0))
    threshold = float(diags[last]["period_error_threshold_ms"])
    share = over / n if n > 0 else math.nan
    return [
        ("driver loop rate, slowest diagnostics window (own clock; the run's rate is the observer's)",
         f"{min(rates, default=math.nan):.1f} Hz", "", ""),
        ("driver loop period p50 / p99 / max (own clock; medians of the windows, max overall)",
         f"{np.nanmedian(periods[:, 0]):.3f} / {np.nanmedian(periods[:, 1]):.3f} / {np.nanmax(periods[:, 2]):.3f} ms",
         "", ""),
        ("driver period error p99 (own clock), median / worst window",
         f"{np.nanmedian(errors[:, 1]):.3f} / {np.nanmax(errors[:, 1]):.3f} ms", "", ""),
        (f"driver periods off nominal by more than {threshold:g} ms (own clock, whole window)",
         f"{100 * share:.2f} % ({over} of {n})", f"< 1 % (p99 < {threshold:g} ms)",
         "yes" if share < 0.01 else "NO"),
    ]

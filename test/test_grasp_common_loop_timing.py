"""grasp_common.loop_timing: the drivers' loop figures (window percentiles, whole-run totals)."""

from __future__ import annotations

import math

import pytest
from grasp_common.loop_timing import LoopTiming


def test_loop_timing_figures() -> None:
    lt = LoopTiming(0.002, window=1000)
    assert math.isnan(lt.summary()["rate"])
    t = 0
    for k in range(501):
        lt.tick(t)
        t += 2_000_000 if k % 100 else 3_000_000  # every 100th period 1 ms late
    s = lt.summary()
    assert s["error_median"] == 0.0
    assert s["error_max"] == pytest.approx(0.001)
    assert s["rate"] == pytest.approx(500 / (500 * 0.002 + 5 * 0.001), rel=1e-9)
    assert 0.99 < s["rate_fraction"] < 1.0


def test_totals_count_late_periods_across_windows_exactly() -> None:
    lt = LoopTiming(0.002, window=100, error_threshold=0.001)
    t, late = 0, 0
    for k in range(1, 1001):
        lt.tick(t)
        # every 50th period 1.5 ms late (counted), every 7th 0.9 ms early (within the threshold)
        step = 3_500_000 if k % 50 == 0 else (1_100_000 if k % 7 == 0 else 2_000_000)
        late += k % 50 == 0 and k < 1000
        t += step
        if k % 250 == 0:
            values = lt.diagnostic_values()  # a new window; the totals go on
            assert values["loop_periods_total"] == str(k - 1)
            assert int(values["loop_periods"]) <= 99  # the window holds its last 100 cycles only
    assert lt.periods_total == 999 and lt.over_total == late == 19
    values = lt.diagnostic_values()
    assert values["period_errors_over_threshold_total"] == "19" and values["period_error_threshold_ms"] == "1.000"
    assert set(values) >= {"loop_rate_hz", "loop_period_ms_p50_p99_max", "period_error_ms_p50_p99_max"}
    # the threshold is strict: a period exactly 1 ms off is not counted
    edge = LoopTiming(0.002, error_threshold=0.001)
    for t in (0, 3_000_000, 4_000_000):
        edge.tick(t)
    assert edge.periods_total == 2 and edge.over_total == 0


@pytest.mark.parametrize("period, threshold", [(0.0, 0.001), (math.nan, 0.001), (0.002, 0.0), (0.002, -1.0)])
def test_bad_settings_are_refused(period: float, threshold: float) -> None:
    with pytest.raises(ValueError):
        LoopTiming(period, error_threshold=threshold)

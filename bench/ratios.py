"""A verdict on a target for a median ratio measured in paired rounds (the engine benchmarks).

The rounds of a benchmark on a shared machine scatter (others' load comes and goes); the target is
about the typical run, the median. Its distribution-free confidence bounds are order statistics:
with ``n`` rounds, the median lies above the ``u``-th smallest ratio with probability
``P(Binomial(n, 1/2) < u)``, whatever the rounds' distribution (they need only be independent and
identically distributed). The verdict is "met" when the one-sided bound on the right side of the
target holds at the given confidence, "NOT met" when the bound on the other side does, and "not
shown" when the rounds cannot tell (too few of them, or a median too close to the target).
"""

from __future__ import annotations

import math
from collections.abc import Sequence


def median_bounds(values: Sequence[float], confidence: float = 0.95) -> tuple[float, float] | None:
    """One-sided lower and upper confidence bounds of the median of ``values``, or None when
    there are too few values for the confidence (fewer than 5 for 95 %)."""
    x = sorted(float(v) for v in values)
    n = len(x)
    # the smallest u with P(Binomial(n, 1/2) >= u) <= 1 - confidence: the upper bound is x(u)
    tail = 0.0
    u = n + 1
    while u > 1 and tail + math.comb(n, u - 1) / 2.0 ** n <= 1.0 - confidence:
        u -= 1
        tail += math.comb(n, u) / 2.0 ** n
    if u > n:
        return None
    return x[n - u], x[u - 1]


def verdict(ratios: Sequence[float], target: float, at_most: bool, confidence: float = 0.95) -> str:
    """"met", "NOT met" or "not shown" for the target ``median <= target`` (``at_most``) or
    ``median >= target``, at ``confidence`` (one-sided, distribution-free: module docstring)."""
    bounds = median_bounds(ratios, confidence)
    if bounds is None:
        return "not shown: too few rounds"
    lower, upper = bounds
    good, bad = (upper <= target, lower > target) if at_most else (lower >= target, upper < target)
    if good:
        return "met"
    return "NOT met" if bad else "not shown: within the rounds' spread"


def bounds_text(values: Sequence[float], confidence: float = 0.95) -> str:
    """The median's one-sided bounds as text, e.g. ``"95% bounds 0.98-1.06"`` (or why there are none)."""
    bounds = median_bounds(values, confidence)
    if bounds is None:
        return f"no {confidence:.0%} bounds from {len(values)} rounds"
    return f"{confidence:.0%} bounds {bounds[0]:.2f}-{bounds[1]:.2f}"

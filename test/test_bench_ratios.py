"""The engine benchmarks' verdict on a median ratio (bench/ratios.py): distribution-free bounds."""

from __future__ import annotations

import itertools
import math
import random
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
from ratios import median_bounds, verdict  # noqa: E402


def test_bounds_are_the_order_statistics_of_the_binomial_tail() -> None:
    assert median_bounds([1.0, 2.0, 3.0, 4.0]) is None                  # 1/16 > 5 %: no 95 % bound
    assert median_bounds([5.0, 1.0, 3.0, 2.0, 4.0]) == (1.0, 5.0)      # 1/32 <= 5 %: the extremes
    assert median_bounds(range(1, 11)) == (2.0, 9.0)                    # 11/1024 <= 5 % < 56/1024
    assert median_bounds(range(1, 13)) == (3.0, 10.0)                   # 79/4096 <= 5 % < 299/4096
    assert median_bounds(range(1, 11), confidence=0.99) == (1.0, 10.0)  # 11/1024 > 1 %


@pytest.mark.parametrize("n", [5, 8, 10, 15])
def test_the_upper_bound_covers_the_median_as_often_as_claimed(n: int) -> None:
    # exact: every one of the 2^n above/below patterns of n samples about the median is equally likely
    lower, upper = median_bounds(range(n))
    misses = sum(1 for below in itertools.product((0, 1), repeat=n) if sum(below) > upper)
    assert misses / 2 ** n <= 0.05 and lower == n - 1 - upper
    rng = random.Random(n)
    samples = [[rng.lognormvariate(0.0, 0.3) for _ in range(n)] for _ in range(2000)]
    covered = sum(1 for s in samples if median_bounds(s)[1] >= 1.0)   # the lognormal's median is 1
    assert covered / len(samples) >= 0.93


def test_verdicts() -> None:
    assert verdict([1.0, 1.02, 0.98, 1.05, 1.01, 0.99, 1.03, 1.04, 0.97, 1.2], 1.10, at_most=True) == "met"
    assert verdict([1.0, 1.02, 0.98, 1.05, 1.01, 0.99, 1.03, 1.04, 1.15, 1.2], 1.10, at_most=True) \
        == "not shown: within the rounds' spread"
    assert verdict([1.2] * 6, 1.10, at_most=True) == "NOT met"
    assert verdict([0.9, 0.85, 0.92, 0.88, 0.74, 0.91], 1.0, at_most=False) == "NOT met"
    assert verdict([1.05, 1.1, 1.02, 1.2, 1.01], 1.0, at_most=False) == "met"
    assert verdict([1.05, 1.1], 1.0, at_most=False) == "not shown: too few rounds"
    assert math.isclose(median_bounds([2.0] * 7)[0], 2.0)

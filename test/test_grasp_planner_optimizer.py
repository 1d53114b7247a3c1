"""The batched minimizers on functions whose minima are known."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest
from grasp_planner.optimizer import (
    SolverOptions,
    minimize_1d,
    minimize_2d,
    minimize_nelder_mead,
)

KW1: dict = {"n_grid": 21, "n_starts": 2, "step": 1e-4, "xtol": 1e-10, "max_iter": 100}
KW2: dict = {"n_d": 21, "n_a": 11, "n_starts": 2, "step_d": 1e-4, "step_a": 1e-4, "xtol_d": 1e-10, "xtol_a": 1e-10,
       "max_iter": 100}


def test_1d_batch_of_smooth_functions() -> None:
    m0 = np.array([0.13, -0.41, 0.77, 0.0])
    scale = np.array([1.0, 5.0, 0.2, 3.0])

    def fun(X: np.ndarray) -> np.ndarray:
        # Non-quadratic, asymmetric: the grid parabola is only a first guess.
        z = (X - m0[:, None]) * scale[:, None]
        return np.exp(z) - z + 0.3 * z**4

    m = minimize_1d(fun, np.full(4, -1.0), np.full(4, 1.0), **KW1)
    assert np.allclose(m.x, m0, atol=1e-8)
    assert np.allclose(m.f, 1.0, atol=1e-12)
    assert np.all(m.evaluations > 21) and np.all(m.iterations >= 1)


KW1_ONE: dict = {"n_starts": 2, "step": 1e-4, "xtol": 1e-10, "max_iter": 100}


def _points(f: Callable[[float], float]) -> Callable[[list[float]], list[float]]:
    """A function of one float as minimize_1d_one takes it (a list of points)."""
    return lambda xs: [f(x) for x in xs]


def test_1d_picks_the_global_of_two_basins() -> None:
    def fun(X: np.ndarray) -> np.ndarray:
        return -np.exp(-((X + 0.5) ** 2) / 0.01) - 1.2 * np.exp(-((X - 0.45) ** 2) / 0.01)

    m = minimize_1d(fun, np.array([-1.0]), np.array([1.0]), **KW1)
    assert m.x[0] == pytest.approx(0.45, abs=1e-6)


def test_1d_stops_on_an_infeasible_boundary() -> None:
    # The unconstrained minimum at 1 lies beyond the feasible set x <= 0.5 (+inf beyond).
    def fun(X: np.ndarray) -> np.ndarray:
        return np.where(X <= 0.5, (X - 1.0) ** 2, np.inf)

    m = minimize_1d(fun, np.array([-2.0]), np.array([2.0]), **KW1)
    assert 0.5 - 1e-9 <= m.x[0] <= 0.5
    assert np.isfinite(m.f[0])


def test_1d_minimum_on_the_interval_edge_and_no_feasible_point() -> None:
    m = minimize_1d(lambda X: X, np.array([0.2, -1.0]), np.array([1.0, 1.0]), **KW1)
    assert np.allclose(m.x, [0.2, -1.0])
    m = minimize_1d(lambda X: np.full_like(X, np.inf), np.array([0.0]), np.array([1.0]), **KW1)
    assert m.f[0] == np.inf


def test_2d_bowl_inside_and_on_a_bound() -> None:
    c = np.array([[0.3, 0.1], [-0.2, 0.45]])  # the second minimum lies beyond a_hi = 0.3

    def fun(D: np.ndarray, A: np.ndarray) -> np.ndarray:
        dd = D - c[:, :1]
        aa = A - c[:, 1:]
        return np.cosh(dd) + 0.05 * aa**2 + 0.1 * dd * aa  # coupled, flat in alpha

    m = minimize_2d(fun, np.full(2, -1.0), np.full(2, 1.0), np.full(2, -0.3), np.full(2, 0.3), **KW2)
    assert m.x[0] == pytest.approx(0.3, abs=1e-6) and m.alpha[0] == pytest.approx(0.1, abs=1e-5)
    # On the bound alpha = 0.3: the minimum over d of cosh(dd) + 0.1 dd (0.3 - 0.45).
    assert m.alpha[1] == 0.3
    assert np.sinh(m.x[1] + 0.2) == pytest.approx(0.1 * 0.15, abs=1e-7)


def test_2d_with_fixed_alpha_reduces_to_1d() -> None:
    def fun(D: np.ndarray, A: np.ndarray) -> np.ndarray:
        return (D - 0.2) ** 2 + (A - 1.0) ** 2

    m = minimize_2d(fun, np.array([-1.0]), np.array([1.0]), np.array([0.1]), np.array([0.1]), **{**KW2, "n_a": 1})
    assert m.x[0] == pytest.approx(0.2, abs=1e-8) and m.alpha[0] == 0.1


OPTS: dict = {"grid_d": 21, "grid_alpha": 11, "n_starts": 2, "fd_step_d": 1e-4, "fd_step_alpha": 1e-4,
              "xtol_d": 1e-10, "xtol_alpha": 1e-10, "max_iter": 100, "method": "nelder-mead", "nm_xatol": 1e-10,
              "nm_fatol": 1e-14, "chunk_points": 4096}


def test_nelder_mead_agrees() -> None:
    opts = SolverOptions(**OPTS)

    def fun(D: np.ndarray, A: np.ndarray) -> np.ndarray:
        return np.cosh(D - 0.3) + 0.05 * (A - 0.1) ** 2

    m = minimize_nelder_mead(fun, -1.0, 1.0, -0.3, 0.3, opts)
    assert m.x[0] == pytest.approx(0.3, abs=1e-5) and m.alpha[0] == pytest.approx(0.1, abs=1e-4)
    m = minimize_nelder_mead(fun, -1.0, 1.0, 0.2, 0.2, opts)
    assert m.x[0] == pytest.approx(0.3, abs=1e-5) and m.alpha[0] == 0.2


def test_solver_options_are_validated() -> None:
    for key, bad in (("method", "simplex"), ("fd_step_d", 0.0), ("xtol_d", math.nan)):
        with pytest.raises(ValueError, match=key):
            SolverOptions(**{**OPTS, key: bad})
    with pytest.raises(ValueError, match="grid_d"):
        SolverOptions(**{**OPTS, "grid_d": 2})

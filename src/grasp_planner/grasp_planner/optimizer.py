"""Batched, bracketed minimizers for the grasp objective.

The objective is cheap per point but costs a fixed numpy overhead per call, so every method here
evaluates many points per call: all problems of a batch, all starts and a whole finite-difference
stencil at once. Infeasible points are ``+inf`` (an extreme barrier): the methods never accept one.

- :func:`minimize_1d` (alpha fixed, or the nested profile when the joint limits are enforced with
  alpha free): a coarse vectorized grid, the best ``n_starts`` local minima of the grid, then a
  safeguarded Newton iteration on finite differences inside each start's bracket (the
  grid neighbours), falling back to bisection toward descent and backtracking on any rise or
  infeasible point; it converges to a constraint boundary when the minimum lies beyond it.
- :func:`minimize_2d` (d and alpha free, alpha in a box): a coarse 2-D grid, the best local minima,
  then a projected Newton iteration on a 3x3 finite-difference stencil with a trust region
  (the objective is flat in alpha, so a single local start is not enough: erratum 7).
- :func:`minimize_nelder_mead`: the paper's method (fminsearch), scipy's Nelder-Mead from the best
  grid points, one problem at a time; slower, kept for comparison and as a cross-check.
- :func:`minimize_1d_one` and :func:`minimize_2d_one`: :func:`minimize_1d` and :func:`minimize_2d`
  for one problem in Python scalars (a single plan: a few dozen points, where numpy's per-call
  overhead would dominate). Both evaluate the whole grid (an earlier table of sample objects'
  minima, used to skip most of it, rested on sampling and was removed: issue 12).

Both Newton methods take their first step from the grid's own differences (the grid parabola's
vertex); if that step is rejected they sample the start itself for local derivatives. A Newton
step shorter than the finite-difference step, from a complete stencil, ends the iteration without
a further evaluation (it lands inside the evaluated stencil; its value is the quadratic model's).
Typically a plan costs the grid plus one or two stencils.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
IntArray = NDArray[np.int64]
Fun1D = Callable[[Array], Array]
Fun2D = Callable[[Array, Array], Array]


@dataclass(frozen=True)
class SolverOptions:
    """Tolerances and search sizes (defaults in ``config/planner.yaml``, section ``solver``).

    Attributes
    ----------
    grid_d, grid_alpha : int
        Coarse grid sizes over d and alpha.
    n_starts : int
        How many of the grid's best local minima are refined.
    fd_step_d, fd_step_alpha : float
        Finite-difference steps (m, rad).
    xtol_d, xtol_alpha : float
        Convergence tolerances on the step (m, rad).
    max_iter : int
        Maximum refinement iterations per start.
    method : {"newton", "nelder-mead"}
        Refinement method.
    nm_xatol, nm_fatol : float
        Nelder-Mead tolerances (scaled variables, m).
    chunk_points : int
        Batches are solved in chunks of about this many grid points per vectorized call (the
        temporaries then stay in the CPU cache); it changes speed, not results.
    """

    grid_d: int
    grid_alpha: int
    n_starts: int
    fd_step_d: float
    fd_step_alpha: float
    xtol_d: float
    xtol_alpha: float
    max_iter: int
    method: str
    nm_xatol: float
    nm_fatol: float
    chunk_points: int

    def __post_init__(self) -> None:
        if self.grid_d < 3 or self.grid_alpha < 1 or self.n_starts < 1 or self.max_iter < 1 or self.chunk_points < 1:
            raise ValueError(
                "solver options: grid_d >= 3, grid_alpha >= 1, n_starts >= 1, max_iter >= 1 and chunk_points >= 1 "
                "are required"
            )
        for name in ("fd_step_d", "fd_step_alpha", "xtol_d", "xtol_alpha", "nm_xatol", "nm_fatol"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"solver options: {name} must be a positive number, got {v!r}")
        if self.method not in ("newton", "nelder-mead"):
            raise ValueError(f"solver options: method must be 'newton' or 'nelder-mead', got {self.method!r}")


@dataclass(frozen=True)
class Minimum:
    """Result of a batched minimization over B problems (arrays of shape (B,)).

    ``x`` is (B,) for 1-D problems and ``(d, alpha)`` as two (B,) arrays for 2-D ones; ``f`` is
    ``+inf`` where no feasible point was found.
    """

    x: Array
    alpha: Array
    f: Array
    iterations: IntArray
    evaluations: IntArray


@lru_cache(maxsize=16)
def _unit_grid(n: int) -> Array:
    u = np.linspace(0.0, 1.0, n) if n > 1 else np.array([0.5])
    u.setflags(write=False)
    return u


def _grid_starts(F: Array, k: int) -> tuple[IntArray, NDArray[np.bool_]]:
    """The k best local minima along the last axis: indices (B, k) and which are genuine.

    Missing starts (fewer local minima than k) repeat the best one and are flagged False.
    """
    pad = np.full(F.shape[:-1] + (1,), np.inf)
    Fp = np.concatenate([pad, F, pad], -1)
    loc = (F <= Fp[..., :-2]) & (F <= Fp[..., 2:]) & np.isfinite(F)
    key = np.where(loc, F, np.inf)
    order = np.argsort(key, axis=-1, kind="stable")[..., :k]
    rows = np.arange(F.shape[0])[:, None]
    ok = np.isfinite(key[rows, order])
    ok[..., 0] = True
    return np.where(ok, order, order[..., :1]), ok


def _derivs(fm: Array, f0: Array, fp: Array, h: Array) -> tuple[Array, Array]:
    """Central differences; one-sided next to an infeasible (inf) neighbour, then no curvature."""
    g = (fp - fm) / (2.0 * h)
    H = (fp - 2.0 * f0 + fm) / (h * h)
    if not np.isfinite(H).all():
        okm, okp = np.isfinite(fm), np.isfinite(fp)
        g = np.where(okm & okp, g, np.where(okm, (f0 - fm) / h, np.where(okp, (fp - f0) / h, np.nan)))
        H = np.where(okm & okp, H, np.nan)
    return g, H


def minimize_1d(
    fun: Fun1D, lo: Array, hi: Array, *, n_grid: int, n_starts: int, step: float, xtol: float, max_iter: int
) -> Minimum:
    """Minimize B scalar functions of one variable over [lo, hi] (see module docstring).

    Parameters
    ----------
    fun : callable
        ``fun(X)`` with X of shape (B, m) returns the B functions' values at those points, shape
        (B, m); ``+inf`` marks infeasible points.
    lo, hi : ndarray, (B,)
        Search intervals.
    n_grid, n_starts, step, xtol, max_iter
        Grid size, refined starts, finite-difference step, step tolerance, iteration cap.

    Returns
    -------
    Minimum
        ``x`` (B,), ``f`` (B,) (``+inf`` where the grid found no feasible point), per-problem
        iterations and function evaluations; ``alpha`` is empty.

    Notes
    -----
    A Newton step shorter than the finite-difference step, from a complete stencil with positive
    curvature, is taken without a further evaluation (its end lies inside the evaluated stencil)
    and ends the iteration; ``f`` is then the local quadratic model's value there.
    """
    lo = np.asarray(lo, float)
    hi = np.asarray(hi, float)
    B = lo.shape[0]
    k = min(n_starts, n_grid)
    X = lo[:, None] + (hi - lo)[:, None] * _unit_grid(n_grid)
    F = fun(X)
    idx, genuine = _grid_starts(F, k)  # (B, k)
    rows = np.arange(B)[:, None]
    x = X[rows, idx]
    fx = F[rows, idx]
    im = np.maximum(idx - 1, 0)
    ip = np.minimum(idx + 1, n_grid - 1)
    blo = X[rows, im]
    bhi = X[rows, ip]
    dx = np.maximum((hi - lo) / max(n_grid - 1, 1), 1e-300)[:, None]
    h = np.minimum(step, 0.25 * dx)  # (B, 1)
    offs = h[..., None] * np.array([-1.0, 0.0, 1.0])  # (B, 1, 3)
    evals = np.full(B, n_grid, dtype=np.int64)
    iters = np.zeros(B, dtype=np.int64)
    active = np.isfinite(fx) & genuine
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        # Slope and curvature from the grid itself: the first step goes to the grid parabola's vertex.
        g, H = _derivs(np.where(idx > 0, F[rows, im], np.inf), fx, np.where(idx < n_grid - 1, F[rows, ip], np.inf), dx)
        # coarse: x's derivatives still come from the grid; resample: evaluate x itself next (a
        # coarse step was rejected, or the grid gave no slope) to get its local derivatives.
        coarse = np.ones_like(active)
        resample = ~np.isfinite(g)
        for _ in range(max_iter):
            s = -g / H
            c = x + s
            good = (H > 0) & (c > blo) & (c < bhi)
            c = np.where(good, c, 0.5 * (x + np.where(g < 0, bhi, blo)))
            resample &= coarse
            c = np.where(resample, x, c)
            # A short Newton step inside the evaluated stencil is the last one, taken unevaluated.
            last = active & ~coarse & good & (np.abs(s) <= h)
            x = np.where(last, c, x)
            fx = np.where(last, fx + 0.5 * g * s, fx)
            active &= ~last & (coarse | ((np.abs(c - x) >= xtol) & (bhi - blo >= xtol) & np.isfinite(g)))
            if not active.any():
                break
            c = np.where(active, c, x)
            S = fun((c[..., None] + offs).reshape(B, 3 * k)).reshape(B, k, 3)
            c0 = S[..., 1]
            gc, Hc = _derivs(S[..., 0], c0, S[..., 2], h)
            better = active & ((c0 <= fx) | resample)
            worse = active & ~better
            # A rejected candidate bounds the bracket on its side; an accepted one on the side its
            # slope points away from.
            bhi = np.where((worse & (c > x)) | (better & (gc > 0)), c, bhi)
            blo = np.where((worse & (c < x)) | (better & (gc < 0)), c, blo)
            x = np.where(better, c, x)
            fx = np.where(better, c0, fx)
            g = np.where(better, gc, g)
            H = np.where(better, Hc, H)
            coarse &= ~better
            resample = worse
            n_act = active.sum(axis=1)
            evals += 3 * n_act
            iters += n_act > 0
    j = np.argmin(fx, axis=1)
    r = np.arange(B)
    return Minimum(x[r, j], np.empty(0), fx[r, j], iters, evals)


def _local_minima_2d(F: Array, k: int) -> tuple[IntArray, IntArray, NDArray[np.bool_]]:
    """Grid indices (i over d, j over alpha), each (B, k), of the k best 3x3 local minima.

    Also returns which starts are genuine (missing ones repeat the best and are False).
    """
    B, n, m = F.shape
    Fp = np.full((B, n + 2, m + 2), np.inf)
    Fp[:, 1:-1, 1:-1] = F
    loc = np.isfinite(F)
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            if di or dj:
                loc &= F <= Fp[:, 1 + di : n + 1 + di, 1 + dj : m + 1 + dj]
    key = np.where(loc, F, np.inf).reshape(B, n * m)
    order = np.argsort(key, axis=-1, kind="stable")[:, :k]
    ok = np.take_along_axis(np.isfinite(key), order, -1)
    ok[:, 0] = True
    order = np.where(ok, order, order[:, :1])
    return order // m, order % m, ok


def minimize_2d(
    fun: Fun2D,
    d_lo: Array,
    d_hi: Array,
    a_lo: Array,
    a_hi: Array,
    *,
    n_d: int,
    n_a: int,
    n_starts: int,
    step_d: float,
    step_a: float,
    xtol_d: float,
    xtol_a: float,
    max_iter: int,
) -> Minimum:
    """Minimize B functions ``f(d, alpha)`` over ``[d_lo, d_hi] x [a_lo, a_hi]``.

    ``fun(D, A)`` with D, A of shape (B, m) returns (B, m). Alpha is a hard box constraint (the
    Newton step is projected on it, the gradient's sign decides whether a bound is active); d is
    unconstrained beyond its search interval's role in the grid. Returns ``x`` = d, ``alpha``.
    """
    d_lo, d_hi, a_lo, a_hi = (np.asarray(v, float) for v in (d_lo, d_hi, a_lo, a_hi))
    B = d_lo.shape[0]
    ud = _unit_grid(n_d)
    ua = _unit_grid(n_a)
    Dg = d_lo[:, None, None] + (d_hi - d_lo)[:, None, None] * ud[None, :, None] * np.ones((1, 1, n_a))
    Ag = a_lo[:, None, None] + (a_hi - a_lo)[:, None, None] * ua[None, None, :] * np.ones((1, n_d, 1))
    F = fun(Dg.reshape(B, -1), Ag.reshape(B, -1)).reshape(B, n_d, n_a)
    k = min(n_starts, n_d * n_a)
    ii, jj, genuine = _local_minima_2d(F, k)
    rows = np.arange(B)[:, None]
    d = Dg[rows, ii, jj]
    a = Ag[rows, ii, jj]
    fx = F[rows, ii, jj]
    sd = np.maximum((d_hi - d_lo) / max(n_d - 1, 1), 1e-300)[:, None] * np.ones((1, k))  # trust-region units
    sa = ((a_hi - a_lo) / max(n_a - 1, 1))[:, None] * np.ones((1, k))
    sa = np.where(sa > 0, sa, 1.0)
    hd = np.minimum(step_d, 0.25 * sd)
    ha = np.full_like(sa, step_a)
    alo = a_lo[:, None] * np.ones((1, k))
    ahi = a_hi[:, None] * np.ones((1, k))
    evals = np.full(B, n_d * n_a, dtype=np.int64)
    iters = np.zeros(B, dtype=np.int64)
    off = np.array([-1.0, 0.0, 1.0])
    ones3 = np.ones(3)

    def derivs(S: Array, hd: Array, ha: Array) -> tuple[Array, Array, Array, Array, Array]:
        gd, Hdd = _derivs(S[..., 0, 1], S[..., 1, 1], S[..., 2, 1], hd)
        ga, Haa = _derivs(S[..., 1, 0], S[..., 1, 1], S[..., 1, 2], ha)
        Hda = (S[..., 2, 2] - S[..., 2, 0] - S[..., 0, 2] + S[..., 0, 0]) / (4.0 * hd * ha)
        return gd, ga, Hdd, Haa, Hda

    # Derivatives from the grid itself for the first step.
    Fp = np.pad(F, ((0, 0), (1, 1), (1, 1)), constant_values=np.inf)
    Sg = np.stack([np.stack([Fp[rows, ii + 1 + di, jj + 1 + dj] for dj in (-1, 0, 1)], -1) for di in (-1, 0, 1)], -2)
    tr = np.ones_like(d)
    active = np.isfinite(fx) & genuine
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        gd, ga, Hdd, Haa, Hda = derivs(Sg, sd, sa)
        if n_a == 1:
            ga = np.zeros_like(ga)
        coarse = np.ones_like(active)  # as in minimize_1d
        resample = ~(np.isfinite(gd) & np.isfinite(ga))
        for _ in range(max_iter):
            at_lo = (a <= alo + 1e-15) & (ga > 0)
            at_hi = (a >= ahi - 1e-15) & (ga < 0)
            fixed_a = at_lo | at_hi | (ahi - alo <= 0)
            det = Hdd * Haa - Hda * Hda
            pd = (Hdd > 0) & (det > 0)
            nd = np.where(pd, -(Haa * gd - Hda * ga) / det, -np.sign(gd) * sd)
            na = np.where(pd, -(Hdd * ga - Hda * gd) / det, -np.sign(ga) * sa)
            # Bound active: Newton in d alone.
            newton = np.where(fixed_a, Hdd > 0, pd)
            nd = np.nan_to_num(np.where(fixed_a, np.where(Hdd > 0, -gd / Hdd, -np.sign(gd) * sd), nd))
            na = np.nan_to_num(np.where(fixed_a, 0.0, na))
            scale = np.maximum(np.abs(nd) / sd, np.abs(na) / sa)
            shrink = np.where(scale > tr, tr / np.maximum(scale, 1e-300), 1.0)
            ua = a + na * shrink
            ca = np.clip(ua, alo, ahi)
            # A step clipped onto an alpha bound: re-solve the quadratic model for d on that bound.
            clipped = ca != ua
            nd_b = np.clip(np.where(Hdd > 0, -(gd + Hda * (ca - a)) / Hdd, nd * shrink), -tr * sd, tr * sd)
            cd = d + np.where(clipped, np.nan_to_num(nd_b), nd * shrink)
            resample &= coarse
            cd = np.where(resample, d, cd)
            ca = np.where(resample, a, ca)
            stepd, stepa = cd - d, ca - a
            # A short Newton step inside the evaluated stencil is the last one, taken unevaluated.
            last = active & ~coarse & ~clipped & newton & (shrink == 1.0) & (np.abs(stepd) <= hd) & (np.abs(stepa) <= ha)
            model = fx + gd * stepd + ga * stepa + 0.5 * (Hdd * stepd**2 + 2.0 * Hda * stepd * stepa + Haa * stepa**2)
            d = np.where(last, cd, d)
            a = np.where(last, ca, a)
            fx = np.where(last, model, fx)
            small = (np.abs(stepd) < xtol_d) & (np.abs(stepa) < xtol_a)
            active &= ~last & (coarse | (~small & (tr * np.minimum(sd, sa) >= 1e-3 * min(xtol_d, xtol_a))))
            if not active.any():
                break
            cd = np.where(active, cd, d)
            ca = np.where(active, ca, a)
            DD = (cd[..., None, None] + hd[..., None, None] * off[:, None]) * ones3
            AA = (ca[..., None, None] + ha[..., None, None] * off[None, :]) * ones3[:, None]
            S = fun(DD.reshape(B, -1), AA.reshape(B, -1)).reshape(B, k, 3, 3)
            fc = S[..., 1, 1]
            better = active & ((fc <= fx) | resample)
            worse = active & ~better
            g2 = derivs(S, hd, ha)
            d = np.where(better, cd, d)
            a = np.where(better, ca, a)
            fx = np.where(better, fc, fx)
            gd, ga, Hdd, Haa, Hda = (np.where(better, new, old) for new, old in zip(g2, (gd, ga, Hdd, Haa, Hda), strict=True))
            used = np.maximum(np.abs(stepd) / sd, np.abs(stepa) / sa)
            tr = np.where(worse, 0.5 * used, np.where(better & ~resample, np.minimum(1.0, np.maximum(tr, 2.0 * used)), tr))
            coarse &= ~better
            resample = worse
            n_act = active.sum(axis=1)
            evals += 9 * n_act
            iters += n_act > 0
    j = np.argmin(fx, axis=1)
    r = np.arange(B)
    return Minimum(d[r, j], a[r, j], fx[r, j], iters, evals)


def minimize_nelder_mead(
    fun: Fun2D,
    d_lo: float,
    d_hi: float,
    a_lo: float,
    a_hi: float,
    opts: SolverOptions,
) -> Minimum:
    """One problem with scipy's Nelder-Mead (the paper's fminsearch) from the best grid points.

    The variables are scaled (d in m, alpha in rad times ``d`` spacing / alpha spacing) so that
    the simplex is well shaped; alpha is bounded, d is free. ``a_lo == a_hi`` optimizes d alone.
    """
    from scipy.optimize import minimize  # here, its only user: it is half of a planner process's start-up
    n_a = opts.grid_alpha if a_hi > a_lo else 1
    ud = np.linspace(d_lo, d_hi, opts.grid_d)
    ua = np.linspace(a_lo, a_hi, n_a) if n_a > 1 else np.array([a_lo])
    DD, AA = np.meshgrid(ud, ua, indexing="ij")
    F = fun(DD.reshape(1, -1), AA.reshape(1, -1)).reshape(1, opts.grid_d, n_a)
    ii, jj, genuine = _local_minima_2d(F, opts.n_starts)
    n_eval = opts.grid_d * n_a
    n_iter = 0
    best = (np.inf, np.nan, np.nan)
    free = a_hi > a_lo
    scale_a = (ud[1] - ud[0]) / (ua[1] - ua[0]) if n_a > 1 else 1.0
    for i, j, gen in zip(ii[0], jj[0], genuine[0], strict=True):
        if not (gen and np.isfinite(F[0, i, j])):
            continue
        if free:
            def f2(z: Array) -> float:
                return float(fun(np.array([[z[0]]]), np.array([[z[1] / scale_a]]))[0, 0])

            res = minimize(
                f2, [DD[i, j], AA[i, j] * scale_a], method="Nelder-Mead",
                bounds=[(None, None), (a_lo * scale_a, a_hi * scale_a)],
                options={"xatol": opts.nm_xatol, "fatol": opts.nm_fatol, "maxiter": 4000},
            )
            cand = (float(res.fun), float(res.x[0]), float(res.x[1] / scale_a))
        else:
            def f1(z: Array) -> float:
                return float(fun(np.array([[z[0]]]), np.array([[a_lo]]))[0, 0])

            res = minimize(f1, [DD[i, j]], method="Nelder-Mead",
                           options={"xatol": opts.nm_xatol, "fatol": opts.nm_fatol, "maxiter": 4000})
            cand = (float(res.fun), float(res.x[0]), a_lo)
        n_eval += int(res.nfev)
        n_iter += int(res.nit)
        if cand[0] < best[0]:
            best = cand
    return Minimum(np.array([best[1]]), np.array([best[2]]), np.array([best[0]]),
                   np.array([n_iter]), np.array([n_eval]))


# -- one problem, Python scalars: the single-plan path ----------------------------------------
# minimize_1d / minimize_2d for B = 1, step for step: the same grid, starts, stencils, tests and
# updates (np.where becomes if/else, numpy's IEEE semantics -- inf, nan, division by zero,
# nan_to_num -- are reproduced), so both give the same minimum. A numpy call costs ~0.3 us
# whatever its size, and a one-problem iteration is a few dozen scalar operations, so plain
# floats are several times faster here. The caller evaluates the grid (with a kernel of its
# choice) and passes its values.


class ScalarMinimum(NamedTuple):
    """Result of :func:`minimize_1d_one` / :func:`minimize_2d_one` (``f`` is inf if nothing was feasible)."""

    x: float
    alpha: float
    f: float
    iterations: int
    evaluations: int


_INF = math.inf
_NAN = math.nan
_BIG = float(np.finfo(float).max)


def _div(a: float, b: float) -> float:
    """``a / b`` with IEEE semantics (numpy's, under errstate ignore)."""
    try:
        return a / b
    except ZeroDivisionError:
        if a != a or a == 0.0:
            return _NAN
        return math.copysign(_INF, a) * math.copysign(1.0, b)


def _fin(v: float) -> bool:
    return -_INF < v < _INF


def _sign(v: float) -> float:
    return _NAN if v != v else (1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0))


def _nan_to_num(v: float) -> float:
    if v != v:
        return 0.0
    if v == _INF:
        return _BIG
    if v == -_INF:
        return -_BIG
    return v


def _maxn(a: float, b: float) -> float:
    """np.maximum: nan-propagating."""
    if a != a or b != b:
        return _NAN
    return a if a >= b else b


def _derivs_one(fm: float, f0: float, fp: float, h: float) -> tuple[float, float]:
    """:func:`_derivs` for one element."""
    if _fin(fm) and _fin(fp):
        return _div(fp - fm, 2.0 * h), _div(fp - 2.0 * f0 + fm, h * h)
    if _fin(fm):
        return _div(f0 - fm, h), _NAN
    if _fin(fp):
        return _div(fp - f0, h), _NAN
    return _NAN, _NAN


def _argmin(v: list[float]) -> int:
    """np.argmin: the first minimum (the first nan if there is one)."""
    j = 0
    for i in range(len(v)):
        if v[i] != v[i]:
            return i
        if v[i] < v[j]:
            j = i
    return j


def grid_1d(lo: float, hi: float, n: int) -> list[float]:
    """The points of :func:`minimize_1d`'s coarse grid over [lo, hi]."""
    return (lo + (hi - lo) * _unit_grid(n)).tolist()  # type: ignore[no-any-return]


def grid_2d(d_lo: float, d_hi: float, a_lo: float, a_hi: float, n_d: int, n_a: int) -> tuple[Array, Array]:
    """:func:`minimize_2d`'s coarse grid, flattened d-major: ``(D, A)``, each (n_d * n_a,)."""
    D = d_lo + (d_hi - d_lo) * _unit_grid(n_d)
    A = a_lo + (a_hi - a_lo) * _unit_grid(n_a)
    return np.repeat(D, n_a), np.tile(A, n_d)


def _local_minima(F: list[float]) -> list[int]:
    """:func:`_grid_starts`' local minima of one problem: finite values not above either neighbour, in order."""
    n = len(F)
    if n == 1:
        return [0] if -_INF < F[0] < _INF else []
    # interior points j with their neighbours F[j - 1], F[j + 1] (zip stops with the range)
    mins = [j for j, fl, f, fr in zip(range(1, n - 1), F, F[1:], F[2:], strict=False)
            if f <= fl and f <= fr and -_INF < f < _INF]
    if F[0] <= F[1] and -_INF < F[0] < _INF:
        mins.insert(0, 0)
    if F[-1] <= F[-2] and -_INF < F[-1] < _INF:
        mins.append(n - 1)
    return mins


def minimize_1d_one(
    fun: Callable[[list[float]], list[float]], X: list[float], F: list[float], lo: float, hi: float, *,
    n_starts: int, step: float, xtol: float, max_iter: int,
) -> ScalarMinimum:
    """:func:`minimize_1d` for one problem, from its grid ``X = grid_1d(lo, hi, n)`` and values ``F``.

    ``fun(points)`` returns the values at a list of points (``+inf`` where infeasible, never nan).
    """
    n = len(X)
    k = min(n_starts, n)
    # _grid_starts: the local minima (stable order by value), padded with the best one. A padding
    # start is never refined, but competes in the final argmin with its grid value.
    mins = _local_minima(F)
    mins.sort(key=F.__getitem__)
    idx = mins[:k] + [mins[0] if mins else 0] * (k - min(k, len(mins)))
    nbrs = [(F[j - 1] if j > 0 else _INF, F[j], F[j + 1] if j < n - 1 else _INF) for j in idx]
    return _refine_1d_one(fun, X, idx, nbrs, len(mins), lo, hi, step, xtol, max_iter, n)


def _refine_1d_one(
    fun: Callable[[list[float]], list[float]], X: list[float], idx: list[int],
    nbrs: list[tuple[float, float, float]], n_genuine: int, lo: float, hi: float, step: float, xtol: float,
    max_iter: int, evals: int,
) -> ScalarMinimum:
    """:func:`minimize_1d_one`'s Newton refinement of the grid starts ``idx`` (the first ``n_genuine``
    of them, at least one, are refined; the others only compete with their grid values), given each
    start's grid values ``(left neighbour, start, right neighbour)`` (inf beyond the grid's ends) and
    the evaluations made so far.

    The starts are refined one after the other (:func:`minimize_1d` refines them side by side:
    the same steps, since they are independent); ``iterations`` is the largest start's count.
    """
    n = len(X)
    dx = max((hi - lo) / max(n - 1, 1), 1e-300)
    h = min(step, 0.25 * dx)
    iters = 0
    xs, fxs = [], []
    for i, (j, (fm, f0, fp)) in enumerate(zip(idx, nbrs, strict=True)):
        x = X[j]
        if -_INF < f0 < _INF and (i == 0 or i < n_genuine):
            x, f0, it = _refine_start(fun, x, fm, f0, fp, X[max(j - 1, 0)], X[min(j + 1, n - 1)], dx, h, xtol,
                                      max_iter)
            iters = max(iters, it)
            evals += 3 * it
        xs.append(x)
        fxs.append(f0)
    j = _argmin(fxs)
    return ScalarMinimum(xs[j], _NAN, fxs[j], iters, evals)


def _refine_start(
    fun: Callable[[list[float]], list[float]], x: float, fm: float, f0: float, fp: float, blo: float, bhi: float,
    dx: float, h: float, xtol: float, max_iter: int,
) -> tuple[float, float, int]:
    """One grid start's safeguarded Newton iteration (:func:`minimize_1d`'s, for one start): from
    ``x`` with grid values ``fm, f0, fp`` (spacing ``dx``) inside the bracket ``[blo, bhi]``; returns
    the point, its value and the number of stencils evaluated."""
    g, H = _derivs_one(fm, f0, fp, dx)
    fx = f0
    coarse = True  # x's derivatives still come from the grid
    resample = not _fin(g)  # evaluate x itself next (a coarse step was rejected, or no slope)
    iters = 0
    for _ in range(max_iter):
        s = -_div(g, H)
        c = x + s
        good = H > 0.0 and blo < c < bhi
        if not good:
            c = 0.5 * (x + (bhi if g < 0.0 else blo))
        resample = resample and coarse
        if resample:
            c = x
        if not coarse and good and abs(s) <= h:  # the last, unevaluated step
            return c, fx + 0.5 * g * s, iters
        if not (coarse or (abs(c - x) >= xtol and bhi - blo >= xtol and _fin(g))):
            break
        fm, c0, fp = fun([c - h, c, c + h])
        gc, Hc = _derivs_one(fm, c0, fp, h)
        better = c0 <= fx or resample
        if (not better and c > x) or (better and gc > 0.0):
            bhi = c
        if (not better and c < x) or (better and gc < 0.0):
            blo = c
        if better:
            x, fx, g, H = c, c0, gc, Hc
            coarse = False
        resample = not better
        iters += 1
    return x, fx, iters


def _minn(a: float, b: float) -> float:
    """np.minimum: nan-propagating."""
    if a != a or b != b:
        return _NAN
    return a if a <= b else b


def _clip(v: float, lo: float, hi: float) -> float:
    """np.clip (nan stays nan)."""
    return lo if v < lo else (hi if v > hi else v)


_Derivs2 = tuple[float, float, float, float, float]


def _derivs_2d(S: list[float], hd: float, ha: float) -> _Derivs2:
    """The 3x3 stencil's (row-major, d over rows) gd, ga, Hdd, Haa, Hda, as in minimize_2d."""
    gd, Hdd = _derivs_one(S[1], S[4], S[7], hd)
    ga, Haa = _derivs_one(S[3], S[4], S[5], ha)
    Hda = _div(S[8] - S[6] - S[2] + S[0], 4.0 * hd * ha)
    return gd, ga, Hdd, Haa, Hda


def minimize_2d_one(
    fun: Callable[[list[float], list[float]], list[float]], D: list[float], A: list[float], F: Array,
    d_lo: float, d_hi: float, a_lo: float, a_hi: float, *, n_d: int, n_a: int, n_starts: int, step_d: float,
    step_a: float, xtol_d: float, xtol_a: float, max_iter: int,
) -> ScalarMinimum:
    """:func:`minimize_2d` for one problem, from its grid ``(D, A) = grid_2d(...)`` and values ``F``.

    ``F`` is an array of shape (n_d * n_a,) (d-major); ``fun(ds, alphas)`` returns the values at
    lists of points (``+inf`` where infeasible, never nan).
    """
    Fl: list[float] = F.tolist()
    Fa = F.reshape(n_d, n_a)
    Fp = np.full((n_d + 2, n_a + 2), _INF)
    Fp[1:-1, 1:-1] = Fa
    loc = np.isfinite(Fa)
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            if di or dj:
                loc &= Fa <= Fp[1 + di : n_d + 1 + di, 1 + dj : n_a + 1 + dj]
    mins: list[int] = np.flatnonzero(loc).tolist()
    mins.sort(key=Fl.__getitem__)
    k = min(n_starts, n_d * n_a)
    first = mins[0] if mins else 0
    idx = mins[:k] + [first] * (k - min(k, len(mins)))
    Fpl: list[list[float]] = Fp.tolist()
    sd = max((d_hi - d_lo) / max(n_d - 1, 1), 1e-300)
    sa = (a_hi - a_lo) / max(n_a - 1, 1)
    sa = sa if sa > 0.0 else 1.0
    hd = min(step_d, 0.25 * sd)
    ha = step_a
    alo, ahi = a_lo, a_hi
    evals = n_d * n_a
    iters = 0
    tol_tr = 1e-3 * min(xtol_d, xtol_a)
    st: list[list] = []  # per start: d, a, fx, tr, active, coarse, resample, [gd, ga, Hdd, Haa, Hda]
    for i, o in enumerate(idx):
        ii, jj = divmod(o, n_a)
        Sg = [Fpl[ii + 1 + di][jj + 1 + dj] for di in (-1, 0, 1) for dj in (-1, 0, 1)]
        gd, ga, Hdd, Haa, Hda = _derivs_2d(Sg, sd, sa)
        if n_a == 1:
            ga = 0.0
        genuine = i == 0 or i < len(mins)
        st.append([D[o], A[o], Fl[o], 1.0, _fin(Fl[o]) and genuine, True, not (_fin(gd) and _fin(ga)),
                   [gd, ga, Hdd, Haa, Hda], 0.0, 0.0, 0.0, 0.0])
    for _ in range(max_iter):
        for s in st:
            d, a, fx, tr, active, coarse, resample, (gd, ga, Hdd, Haa, Hda) = s[:8]
            fixed_a = ((a <= alo + 1e-15) and ga > 0.0) or ((a >= ahi - 1e-15) and ga < 0.0) or ahi - alo <= 0.0
            det = Hdd * Haa - Hda * Hda
            pd = Hdd > 0.0 and det > 0.0
            if fixed_a:
                newton = Hdd > 0.0
                nd = _nan_to_num(-_div(gd, Hdd) if Hdd > 0.0 else -_sign(gd) * sd)
                na = 0.0
            else:
                newton = pd
                if pd:
                    nd = _nan_to_num(-_div(Haa * gd - Hda * ga, det))
                    na = _nan_to_num(-_div(Hdd * ga - Hda * gd, det))
                else:
                    nd = _nan_to_num(-_sign(gd) * sd)
                    na = _nan_to_num(-_sign(ga) * sa)
            scale = _maxn(abs(nd) / sd, abs(na) / sa)
            shrink = _div(tr, max(scale, 1e-300)) if scale > tr else 1.0
            ua = a + na * shrink
            ca = _clip(ua, alo, ahi)
            clipped = ca != ua
            if clipped:
                nd_b = _clip(-_div(gd + Hda * (ca - a), Hdd) if Hdd > 0.0 else nd * shrink, -tr * sd, tr * sd)
                cd = d + _nan_to_num(nd_b)
            else:
                cd = d + nd * shrink
            resample = resample and coarse
            if resample:
                cd, ca = d, a
            stepd, stepa = cd - d, ca - a
            if (active and not coarse and not clipped and newton and shrink == 1.0 and abs(stepd) <= hd
                    and abs(stepa) <= ha):  # the last, unevaluated step
                s[0], s[1] = cd, ca
                s[2] = fx + gd * stepd + ga * stepa + 0.5 * (
                    Hdd * (stepd * stepd) + 2.0 * Hda * stepd * stepa + Haa * (stepa * stepa))
                active = False
            elif active:
                small = abs(stepd) < xtol_d and abs(stepa) < xtol_a
                active = coarse or (not small and tr * min(sd, sa) >= tol_tr)
            s[4], s[6] = active, resample
            s[8], s[9], s[10], s[11] = cd, ca, stepd, stepa
        live = [s for s in st if s[4]]
        if not live:
            break
        ds: list[float] = []
        als: list[float] = []
        for s in live:
            cd, ca = s[8], s[9]
            for dd in (cd - hd, cd, cd + hd):
                ds += [dd, dd, dd]
                als += [ca - ha, ca, ca + ha]
        V = fun(ds, als)
        for m, s in enumerate(live):
            S = V[9 * m : 9 * m + 9]
            fc = S[4]
            better = fc <= s[2] or s[6]
            stepd, stepa, tr = s[10], s[11], s[3]
            used = _maxn(abs(stepd) / sd, abs(stepa) / sa)
            if better:
                s[0], s[1], s[2] = s[8], s[9], fc
                s[7] = list(_derivs_2d(S, hd, ha))
                if not s[6]:
                    s[3] = _minn(1.0, _maxn(tr, 2.0 * used))
                s[5] = False
            else:
                s[3] = 0.5 * used
            s[6] = not better
        for s in st:
            if not s[4]:
                s[6] = False
        evals += 9 * len(live)
        iters += 1
    j = _argmin([s[2] for s in st])
    return ScalarMinimum(st[j][0], st[j][1], st[j][2], iters, evals)

"""The ``coupled`` formulation: the paper's objective over postures the hand can take (DIP = PIP).

Same objective f as the paper formulation (sum over the objective's fingers of the MCP, PIP and DIP
joints' distances from the object's surface) and the same palm tangency (the axis at ``r + t0``
from the palm plane), minimized over d (and alpha when free) and, per finger, over (MCP, PIP) with
the commanded DIP equal to the PIP, subject to:

- no link penetrates the object: link k is the capsule of radius ``t_k`` around its segment
  (proximal MCP-PIP, middle PIP-DIP, distal DIP-TIP), so every point of the segment keeps a
  distance ``>= r + t_k`` from the axis;
- MCP and PIP (hence DIP) inside the hand file's joint limits.

How the optimum is found (design note, "The coupled formulation"):

- Projected onto the plane normal to the axis (the wrapping module's step 1) a finger is a planar
  chain; a segment's distance from the axis is the distance of its projection from the origin.
- Given (d, alpha) the fingers are independent: each minimizes ``D_PIP + D_DIP`` (``D_MCP`` is
  fixed by d). Flexing a finger further brings its joints closer to the object until a link
  touches, so a finger's optimum lies on the boundary of its feasible set: the MCP at the largest
  value at which the proximal link clears the object (and the middle and distal links clear it
  with the PIP at its lower limit), and the PIP at the largest value at which the middle and
  distal links clear it, both capped by their limits (each boundary is found by a bracketing
  Illinois root search to ``coupled_xtol_angle``). The boundary point is checked: where the
  objective still falls when the joint is moved back from it (a stationary point inside), the
  joint is found by a golden-section search instead, so interior optima are found too.
- Over d the objective is flat near its optimum (for case A it rises a few micrometres within
  +-0.5 mm) and may have a second local minimum tens of mm away: the d grid of the paper
  formulation is searched globally, the best ``n_starts`` grid minima are refined by zooming
  (``coupled_zoom_points`` points between the neighbours, repeated) until the spacing is below
  ``coupled_xtol_d``: the search converges on d, not on f. Alpha free: the same on the 2-D grid.

Everything is vectorized over problems (finger x placement); pure numpy.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from grasp_common.hand_model import LONG_FINGERS, HandModel
from numpy.typing import NDArray

from grasp_planner.wrapping import ChainParams, chain_params

Array = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: Relative step (of the joint's range) used to test whether the objective still falls inside a bound.
_BACK_STEP = 1e-6
#: Points probed ahead per round by :func:`_first_boundary` (speed only: the result does not depend on it).
_PROBES = 16
#: Floor of a projected link's squared length (m^2) in :func:`_seg` (a link along the axis: its start point).
_TINY = 1e-300
#: Resolution (rad) of :func:`_first_boundary`'s certification: a cell this narrow, feasible at both
#: ends, counts as feasible, and a cell this narrow bracketing a boundary goes to the root search
#: (an overlap on the path to the result, undetected, is at most lipschitz x this / 2).
_BRACKET_WIDTH = 1e-6


@dataclass(frozen=True)
class CoupledOptions:
    """Solver settings of the coupled formulation (``config/planner.yaml``, ``solver.coupled_*``).

    Attributes
    ----------
    xtol_angle : float
        Joint-angle tolerance of the boundary (root) searches (rad).
    xtol_interior : float
        Joint-angle tolerance of the golden-section searches for an optimum inside the limits (rad).
    xtol_d : float
        Grid spacing in d at which the zooming stops (m).
    xtol_alpha : float
        The same for alpha (rad), alpha free.
    zoom_points : int
        Points per zoom step between a minimum's two neighbours (>= 3).
    max_iter : int
        Iterations of each root or golden-section search.
    """

    xtol_angle: float
    xtol_interior: float
    xtol_d: float
    xtol_alpha: float
    zoom_points: int
    max_iter: int

    def __post_init__(self) -> None:
        for name in ("xtol_angle", "xtol_interior", "xtol_d", "xtol_alpha"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"solver.coupled_{name} must be > 0, got {v}")
        if self.zoom_points < 3:
            raise ValueError(f"solver.coupled_zoom_points must be >= 3, got {self.zoom_points}")
        if self.max_iter < 1:
            raise ValueError(f"solver.coupled_max_iter must be >= 1, got {self.max_iter}")


@dataclass(frozen=True, eq=False)
class _Problems:
    """Flat arrays, one entry per problem (a finger at one placement), see :func:`_problems`."""

    q01: Array  # projected MCP, component along e1 = x_H
    q02: Array  # along e2 = (0, -sin a, cos a)
    ca: Array
    cr: Array
    srsa: Array  # sin rho sin a
    r: Array


@dataclass(frozen=True, eq=False)
class FingerSolution:
    """Per problem: the coupled posture and its joint distances from the axis.

    ``mcp``, ``pip`` (rad), ``D`` (4, n): MCP, PIP, DIP and TIP distances from the axis; ``clear``
    (3, n): proximal, middle and distal link clearances (m, negative = overlap); ``ok``: a
    posture inside the limits with every clearance >= 0 exists; ``skipped``: problems whose cost
    still falls inside the MCP bound but were left on it (``skip_inner``: an upper bound only).
    """

    mcp: Array
    pip: Array
    D: Array
    clear: Array
    ok: BoolArray
    skipped: BoolArray


@dataclass(frozen=True, eq=False)
class _Hand:
    p: ChainParams
    a: tuple[float, float, float]
    t: tuple[float, float, float, float]
    mcp_lim: tuple[float, float]
    pip_lim: tuple[float, float]  # PIP and DIP (= PIP) limits intersected


@lru_cache(maxsize=16)
def _hand(hand: HandModel) -> _Hand:
    lim = hand.joint_limits
    a = tuple(float(v) for v in hand.a)
    t = tuple(float(v) for v in hand.t)
    pip = (max(lim["pip"][0], lim["dip"][0]), min(lim["pip"][1], lim["dip"][1]))
    return _Hand(chain_params(hand), (a[0], a[1], a[2]), (t[0], t[1], t[2], t[3]),
                 (float(lim["mcp"][0]), float(lim["mcp"][1])), (float(pip[0]), float(pip[1])))


def _problems(h: _Hand, d: Array, alpha: Array, r: Array) -> _Problems:
    """The four long fingers at placements ``(d, alpha, r)`` (1-D arrays, m): finger-major, 4 m problems."""
    p = h.p
    ca, sa = np.cos(alpha), np.sin(alpha)
    mx, my, mz = p.mcp[:, 0:1], p.mcp[:, 1:2] - p.y_ref, p.mcp[:, 2:3]
    q01 = (mx - h.t[0]) - r[None, :]
    q02 = (mz - d[None, :]) * ca[None, :] - my * sa[None, :]
    shape = q02.shape
    return _Problems(
        np.broadcast_to(q01, shape).reshape(-1), q02.reshape(-1), np.broadcast_to(ca, shape).reshape(-1),
        np.broadcast_to(p.cr[:, None], shape).reshape(-1), (sa[None, :] * p.sr[:, None]).reshape(-1),
        np.broadcast_to(r, shape).reshape(-1),
    )


def _subset(P: _Problems, idx: NDArray[np.intp]) -> _Problems:
    return _Problems(P.q01[idx], P.q02[idx], P.ca[idx], P.cr[idx], P.srsa[idx], P.r[idx])


def _w(P: _Problems, phi: Array) -> tuple[Array, Array]:
    """Projection of the unit in-plane direction ``cos phi z_H + sin phi h`` (two components)."""
    s, c = np.sin(phi), np.cos(phi)
    return s * P.cr, c * P.ca - s * P.srsa


def _seg(x: Array, y: Array, vx: Array, vy: Array) -> Array:
    """Distance from the origin of the projected segment from (x, y) along (vx, vy)."""
    vv = np.maximum(vx * vx + vy * vy, _TINY)  # a link of zero projected length: its start point
    s = np.minimum(np.maximum(-(x * vx + y * vy) / vv, 0.0), 1.0)
    px, py = x + s * vx, y + s * vy
    return np.sqrt(px * px + py * py)


def _chain(h: _Hand, P: _Problems, mcp: Array, pip: Array) -> tuple[list[tuple[Array, Array]], Array]:
    """Projected joint points MCP, PIP, DIP, TIP and the three link clearances (3, n)."""
    a1, a2, a3 = h.a
    _, t1, t2, t3 = h.t
    x0, y0 = P.q01, P.q02
    w1 = _w(P, mcp)
    w2 = _w(P, mcp + pip)
    w3 = _w(P, mcp + 2.0 * pip)
    x1, y1 = x0 + a1 * w1[0], y0 + a1 * w1[1]
    x2, y2 = x1 + a2 * w2[0], y1 + a2 * w2[1]
    x3, y3 = x2 + a3 * w3[0], y2 + a3 * w3[1]
    c = np.stack([_seg(x0, y0, a1 * w1[0], a1 * w1[1]) - (P.r + t1),
                  _seg(x1, y1, a2 * w2[0], a2 * w2[1]) - (P.r + t2),
                  _seg(x2, y2, a3 * w3[0], a3 * w3[1]) - (P.r + t3)])
    return [(x0, y0), (x1, y1), (x2, y2), (x3, y3)], c


def _distal_clear(h: _Hand, P: _Problems, mcp: Array, pip: Array) -> Array:
    """``min(middle, distal)`` clearance at (mcp, pip)."""
    _, c = _chain(h, P, mcp, pip)
    return np.minimum(c[1], c[2])


def _mcp_clear(h: _Hand, P: _Problems, mcp: Array) -> Array:
    """The proximal clearance at ``mcp``, and the others with the PIP at its lower limit."""
    _, c = _chain(h, P, mcp, np.full_like(mcp, h.pip_lim[0]))
    return np.min(c, axis=0)


def _last_feasible(fn: Callable[[Array], Array], lo: Array, hi: Array, f_lo: Array, f_hi: Array, tol: float,
                   max_iter: int) -> Array:
    """Largest x in [lo, hi] with ``fn(x) >= 0`` for ``fn(lo) >= 0 > fn(hi)``, within ``tol`` (Illinois)."""
    lo, hi, f_lo, f_hi = lo.copy(), hi.copy(), f_lo.copy(), f_hi.copy()
    side = np.zeros(lo.shape, np.int8)
    for _ in range(max_iter):
        active = (hi - lo > tol) & (f_lo > 0.0)
        if not active.any():
            break
        with np.errstate(invalid="ignore", divide="ignore"):
            x = lo - f_lo * (hi - lo) / (f_hi - f_lo)
        mid = 0.5 * (lo + hi)
        x = np.where(np.isfinite(x) & (x > lo) & (x < hi), x, mid)
        fx = fn(x)
        good = fx >= 0.0
        # Illinois: a side kept twice has its value halved, so the secant moves off it
        f_hi = np.where(good & (side == 1), 0.5 * f_hi, f_hi)
        f_lo = np.where(~good & (side == -1), 0.5 * f_lo, f_lo)
        upd_lo = active & good
        upd_hi = active & ~good
        lo, f_lo = np.where(upd_lo, x, lo), np.where(upd_lo, fx, f_lo)
        hi, f_hi = np.where(upd_hi, x, hi), np.where(upd_hi, fx, f_hi)
        side = np.where(upd_lo, 1, np.where(upd_hi, -1, side)).astype(np.int8)
    return lo


def _first_boundary(fn: Callable[[Array, NDArray[np.intp]], Array], lo: Array, hi: Array, f_lo: Array, lipschitz: float,
                    tol: float, max_iter: int) -> Array:
    """The end x of the feasible interval ``[lo, x]`` of ``fn >= 0`` (``fn(lo) >= 0``), within ``tol``.

    ``fn(x, i)`` evaluates the problems of indices ``i`` at ``x``.

    ``fn`` changes by at most ``lipschitz`` per unit of x (a bound: it is a clearance of links
    turning about a joint), so a cell ``[a, b]`` with ``fn(a), fn(b) >= 0`` and
    ``fn(a) + fn(b) > lipschitz (b - a)`` is feasible throughout (``fn >= (fn(a) + fn(b) -
    lipschitz (b - a)) / 2 > 0`` on it): such a cell is *certified*. Every round evaluates
    :data:`_PROBES` points at a spacing h ahead of the current point x (all problems at once) and
    moves x over the certified cells only, so a violation (a split feasible set) is never jumped
    over. The first cell that is not certified is subdivided in the next round; a cell whose end
    is infeasible brackets the boundary and, once narrower than :data:`_BRACKET_WIDTH`, is handed
    to :func:`_last_feasible`. The probes never pass the first infeasible point known. A cell
    narrower than :data:`_BRACKET_WIDTH` that is feasible at both ends counts as certified: the
    path from ``lo`` to the result may graze the object by at most ``lipschitz _BRACKET_WIDTH / 2``
    (5e-8 m with this hand), far below the contact tolerance.
    """
    g = _PROBES
    steps = np.arange(1, g + 1, dtype=float)[None, :]
    x, fx = lo.copy(), f_lo.copy()
    b = hi.copy()  # the first infeasible point known (hi until one is found)
    h = (hi - lo) / g
    out = hi.copy()
    b_lo, b_hi, bf_lo, bf_hi = lo.copy(), hi.copy(), f_lo.copy(), f_lo.copy()
    bracketed = np.zeros(lo.shape, bool)
    live = hi > lo
    for _ in range(max_iter):
        idx = np.nonzero(live)[0]
        if idx.size == 0:
            break
        X = np.empty((idx.size, g + 1))
        X[:, 0] = x[idx]
        X[:, 1:] = np.minimum(x[idx, None] + h[idx, None] * steps, b[idx, None])
        F = np.empty_like(X)
        F[:, 0] = fx[idx]
        F[:, 1:] = fn(X[:, 1:].reshape(-1), np.repeat(idx, g)).reshape(idx.size, g)
        fa, fb, w = F[:, :-1], F[:, 1:], X[:, 1:] - X[:, :-1]
        cert = (fa >= 0.0) & (fb >= 0.0) & ((fa + fb > lipschitz * w) | (w <= _BRACKET_WIDTH))
        unc = ~cert
        has = unc.any(axis=1)
        k = np.argmax(unc, axis=1)
        neg = F < 0.0
        # certified to the last probe: done at hi, else move there; the spacing grows again (up to
        # the span left to the first infeasible point known, in g cells)
        done = ~has & (X[:, -1] >= hi[idx])
        out[idx[done]] = hi[idx[done]]
        live[idx[done]] = False
        adv = ~has & ~done
        ja = idx[adv]
        x[ja], fx[ja] = X[adv, -1], F[adv, -1]
        h[ja] = np.minimum(h[ja] * g, (b[ja] - x[ja]) / g)
        # the first cell that is not certified: move to its start and subdivide it
        ia = np.nonzero(has)[0]
        ka = k[ia]
        xa, xb, va, vb = X[ia, ka], X[ia, ka + 1], F[ia, ka], F[ia, ka + 1]
        j = idx[ia]
        x[j], fx[j] = xa, va
        any_neg = neg[ia].any(axis=1)
        first_neg = np.argmax(neg[ia], axis=1)
        b[j] = np.where(any_neg, X[ia, first_neg], b[j])
        h[j] = (xb - xa) / g
        narrow = (vb < 0.0) & (xb - xa <= _BRACKET_WIDTH)
        jb = j[narrow]
        b_lo[jb], b_hi[jb], bf_lo[jb], bf_hi[jb] = xa[narrow], xb[narrow], va[narrow], vb[narrow]
        bracketed[jb] = True
        live[jb] = False
    stuck = live & ~bracketed
    out[stuck] = x[stuck]  # iterations exhausted: the last point reached through certified cells
    bi = np.nonzero(bracketed)[0]
    if bi.size:
        def sub(v: Array, i: NDArray[np.intp] = bi) -> Array:
            return fn(v, i)

        out[bi] = _last_feasible(sub, b_lo[bi], b_hi[bi], bf_lo[bi], bf_hi[bi], tol, max_iter)
    return out


def _golden(fn: Callable[[Array], Array], lo: Array, hi: Array, tol: float, max_iter: int) -> Array:
    """A minimum of ``fn`` on [lo, hi] (vectorized golden-section search to ``tol``)."""
    g = 0.5 * (math.sqrt(5.0) - 1.0)
    a, b = lo.copy(), hi.copy()
    x1, x2 = b - g * (b - a), a + g * (b - a)
    f1, f2 = fn(x1), fn(x2)
    for _ in range(max_iter):
        if np.all(b - a <= tol):
            break
        left = f1 <= f2
        b = np.where(left, x2, b)
        a = np.where(left, a, x1)
        nx = np.where(left, b - g * (b - a), a + g * (b - a))
        nf = fn(nx)
        x2, f2, x1, f1 = (np.where(left, x1, nx), np.where(left, f1, nf), np.where(left, nx, x2),
                          np.where(left, nf, f2))
    return np.where(f1 <= f2, x1, x2)


def _pip_star(h: _Hand, P: _Problems, mcp: Array, o: CoupledOptions) -> tuple[Array, BoolArray]:
    """The best PIP for each MCP (see the module docstring) and whether one exists."""
    plo, phi = h.pip_lim
    lo = np.full_like(mcp, plo)
    hi = np.full_like(mcp, phi)
    c_lo = _distal_clear(h, P, mcp, lo)
    ok = c_lo >= 0.0
    pmax = lo.copy()
    need = np.nonzero(ok)[0]
    if need.size:
        Q = _subset(P, need)
        m_ = mcp[need]
        def clear_p(x: Array, i: NDArray[np.intp]) -> Array:
            return _distal_clear(h, _subset(Q, i), m_[i], x)

        pmax[need] = _first_boundary(clear_p, lo[need], hi[need], c_lo[need], h.a[1] + 2.0 * h.a[2], o.xtol_angle,
                                     o.max_iter)
    # D_DIP falls toward the bound? Else its (unimodal) minimum lies inside: golden-section search.
    back = pmax - _BACK_STEP * (phi - plo)
    d_at, d_back = _dip_distance(h, P, mcp, pmax), _dip_distance(h, P, mcp, back)
    inner = np.nonzero(ok & (d_back < d_at) & (pmax > plo))[0]
    if inner.size:
        Q = _subset(P, inner)
        pmax[inner] = _golden(lambda x: _dip_distance(h, Q, mcp[inner], x), lo[inner], pmax[inner],
                              o.xtol_interior, o.max_iter)
    return pmax, ok


def _dip_distance(h: _Hand, P: _Problems, mcp: Array, pip: Array) -> Array:
    a1, a2, _ = h.a
    w1, w2 = _w(P, mcp), _w(P, mcp + pip)
    x = P.q01 + a1 * w1[0] + a2 * w2[0]
    y = P.q02 + a1 * w1[1] + a2 * w2[1]
    return np.sqrt(x * x + y * y)


def _cost(h: _Hand, P: _Problems, mcp: Array, o: CoupledOptions) -> Array:
    """``D_PIP + D_DIP`` at ``mcp`` with the best PIP (``inf`` where none is feasible)."""
    pip, ok = _pip_star(h, P, mcp, o)
    pts, _ = _chain(h, P, mcp, pip)
    v = np.hypot(*pts[1]) + np.hypot(*pts[2])
    return np.where(ok, v, np.inf)


def solve_fingers(hand: HandModel, d: Array, alpha: Array, r: Array, o: CoupledOptions,
                  skip_inner: BoolArray | None = None) -> FingerSolution:
    """Each long finger's coupled posture at placements ``(d, alpha, r)`` (1-D arrays of m).

    Returns arrays of ``4 m`` problems, finger-major (index first). ``skip_inner`` (4 m): problems
    whose MCP is left on its bound even where the cost still falls inside it (their value is then
    an upper bound, used by :func:`coupled_objective` for placements that cannot be optimal).
    """
    h = _hand(hand)
    P = _problems(h, np.asarray(d, float), np.asarray(alpha, float), np.asarray(r, float))
    n = P.q01.shape[0]
    mlo, mhi = h.mcp_lim
    lo = np.full(n, mlo)
    hi = np.full(n, mhi)
    c_lo = _mcp_clear(h, P, lo)
    ok = c_lo >= 0.0
    mmax = lo.copy()
    need = np.nonzero(ok)[0]
    if need.size:
        Q = _subset(P, need)
        def clear_m(x: Array, i: NDArray[np.intp]) -> Array:
            return _mcp_clear(h, _subset(Q, i), x)

        mmax[need] = _first_boundary(clear_m, lo[need], hi[need], c_lo[need], sum(h.a), o.xtol_angle, o.max_iter)
    # The cost still falls when the MCP moves back from its bound: golden-section search below it.
    # The best PIPs at the bound and just behind it come from one call (2 n problems).
    back = mmax - _BACK_STEP * (mhi - mlo)
    P2 = _subset(P, np.concatenate([np.arange(n), np.arange(n)]))
    m2 = np.concatenate([mmax, back])
    pip2, ok2 = _pip_star(h, P2, m2, o)
    pts2, _ = _chain(h, P2, m2, pip2)
    cost2 = np.where(ok2, np.hypot(*pts2[1]) + np.hypot(*pts2[2]), np.inf)
    at, behind = cost2[:n], cost2[n:]
    interior = ok & (behind < at) & (mmax > mlo)
    skipped = np.zeros(n, bool)
    if skip_inner is not None:
        skipped = interior & skip_inner
        interior &= ~skip_inner
    inner = np.nonzero(interior)[0]
    mcp, pip, ok_p = mmax, pip2[:n], ok2[:n]
    if inner.size:
        Q = _subset(P, inner)
        mcp = mmax.copy()
        mcp[inner] = _golden(lambda x: _cost(h, Q, x, o), lo[inner], mmax[inner], o.xtol_interior, o.max_iter)
        pip, ok_p = pip.copy(), ok_p.copy()
        pip[inner], ok_p[inner] = _pip_star(h, Q, mcp[inner], o)
    pts, clear = _chain(h, P, mcp, pip)
    D = np.stack([np.hypot(x, y) for x, y in pts])
    return FingerSolution(mcp, pip, D, clear, ok & ok_p, skipped)


def lower_bound(hand: HandModel, fingers: tuple[str, ...], d: Array, alpha: Array, r: Array) -> Array:
    """A lower bound of f at each placement: every posture keeps the PIP at least ``r + max(t1, t2)``
    and the DIP at least ``r + max(t2, t3)`` from the axis, and ``D_MCP`` depends on the placement only."""
    h = _hand(hand)
    d = np.asarray(d, float)
    rr = np.broadcast_to(np.asarray(r, float), d.shape)
    P = _problems(h, d, np.broadcast_to(np.asarray(alpha, float), d.shape), rr)
    _, t1, t2, t3 = h.t
    per = (np.hypot(P.q01, P.q02) - np.tile(rr, 4) + (max(t1, t2) + max(t2, t3))).reshape(4, d.shape[0])
    w = np.array([1.0 if f in fingers else 0.0 for f in LONG_FINGERS])
    return np.asarray(w @ per)


def coupled_objective(hand: HandModel, fingers: tuple[str, ...], d: Array, alpha: Array, r: Array,
                      o: CoupledOptions, cutoff: float = math.inf) -> tuple[Array, FingerSolution]:
    """f at placements ``(d, alpha, r)`` (1-D arrays): ``inf`` where a finger has no feasible posture.

    All four long fingers are posed (every finger must clear the object); ``fingers`` enter the sum.
    Where :func:`lower_bound` is at least ``cutoff`` the value may be an upper bound of f only
    (such a placement cannot beat ``cutoff``); everywhere else it is f.
    """
    d = np.asarray(d, float)
    a = np.broadcast_to(np.asarray(alpha, float), d.shape)
    rr = np.broadcast_to(np.asarray(r, float), d.shape)
    skip = None
    if math.isfinite(cutoff):
        skip = np.tile(lower_bound(hand, fingers, d, a, rr) >= cutoff, 4)
    sol = solve_fingers(hand, d, a, rr, o, skip)
    m = d.shape[0]
    w = np.array([1.0 if f in fingers else 0.0 for f in LONG_FINGERS])
    per = (sol.D[0] + sol.D[1] + sol.D[2] - 3.0 * np.tile(rr, 4)).reshape(4, m)
    f = w @ per
    ok = sol.ok.reshape(4, m).all(axis=0)
    return np.where(ok, f, np.inf), sol


@dataclass(frozen=True)
class CoupledMinimum:
    """The coupled optimum of one object: ``d``, ``alpha``, ``f``, evaluations and zoom steps."""

    d: float
    alpha: float
    f: float
    evaluations: int
    iterations: int
    solution: FingerSolution | None = None  # the four fingers' postures there (4 problems), if kept


def placement(sol: FingerSolution, i: int, m: int) -> FingerSolution | None:
    """Placement ``i`` of ``m`` in a finger-major solution (its 4 problems); None if it was skipped."""
    j = np.arange(4) * m + i
    if sol.skipped[j].any():
        return None
    return FingerSolution(sol.mcp[j], sol.pip[j], sol.D[:, j], sol.clear[:, j], sol.ok[j], sol.skipped[j])


def _local_minima(F: Array, k: int) -> list[int]:
    """Indices of up to ``k`` best finite local minima of a 1-D profile (plateaus: their first point)."""
    n = F.shape[0]
    idx = []
    for i in range(n):
        if not math.isfinite(F[i]):
            continue
        left = F[i - 1] if i > 0 else math.inf
        right = F[i + 1] if i < n - 1 else math.inf
        if F[i] < left and F[i] <= right:
            idx.append(i)
    idx.sort(key=lambda i: F[i])
    return idx[:k]


def minimize_coupled(hand: HandModel, fingers: tuple[str, ...], r: float, alpha: float | tuple[float, float],
                     d_range: tuple[float, float], grid_d: int, grid_alpha: int, n_starts: int,
                     o: CoupledOptions) -> CoupledMinimum | None:
    """The coupled optimum of one cylinder of radius ``r``; None when no placement is feasible.

    ``alpha`` a number: alpha fixed; a pair ``(lo, hi)``: alpha free within it.
    """
    if isinstance(alpha, tuple):
        a_lo, a_hi = float(alpha[0]), float(alpha[1])
        free = True
    else:
        a_lo = a_hi = float(alpha)
        free = False
    n_a = grid_alpha if free and a_hi > a_lo else 1
    dg = np.linspace(d_range[0], d_range[1], grid_d)
    ag = np.linspace(a_lo, a_hi, n_a) if n_a > 1 else np.array([float(a_lo)])
    D, A = np.meshgrid(dg, ag, indexing="ij")
    # First the boundary postures everywhere (upper bounds of f); then f exactly where its lower
    # bound is below the best upper bound (elsewhere no placement can be the optimum).
    Dg, Ag, Rg = D.reshape(-1), A.reshape(-1), np.full(D.size, r)
    skip_all = np.ones(4 * D.size, bool)
    sol0 = solve_fingers(hand, Dg, Ag, Rg, o, skip_all)
    U = np.where(sol0.ok.reshape(4, -1).all(axis=0), np.array([1.0 if f in fingers else 0.0 for f in LONG_FINGERS])
                 @ (sol0.D[0] + sol0.D[1] + sol0.D[2] - 3.0 * np.tile(Rg, 4)).reshape(4, -1), np.inf)
    cutoff = float(np.min(U))
    F = U.copy()
    # Where no finger was left on its MCP bound with the cost still falling, U is f already.
    skipped = sol0.skipped.reshape(4, -1).any(axis=0)
    redo = np.nonzero((lower_bound(hand, fingers, Dg, Ag, Rg) < cutoff) & skipped)[0]
    sol_redo = None
    if redo.size:
        F[redo], sol_redo = coupled_objective(hand, fingers, Dg[redo], Ag[redo], Rg[redo], o)

    def grid_solution(i: int, j: int) -> FingerSolution | None:
        flat = i * n_a + j
        hit = np.nonzero(redo == flat)[0]
        if hit.size and sol_redo is not None:
            return placement(sol_redo, int(hit[0]), redo.size)
        return placement(sol0, flat, D.size)
    evals = D.size
    F = F.reshape(D.shape)
    starts: list[tuple[int, int]] = []
    if n_a == 1:
        starts = [(i, 0) for i in _local_minima(F[:, 0], n_starts)]
    else:
        cand = []
        for i in range(grid_d):
            for j in range(n_a):
                v = F[i, j]
                if not math.isfinite(v):
                    continue
                nb = F[max(i - 1, 0):i + 2, max(j - 1, 0):j + 2]
                if v <= nb.min():
                    cand.append((v, i, j))
        cand.sort()
        starts = [(i, j) for _, i, j in cand[:n_starts]]
    if not starts:
        return None
    sd = dg[1] - dg[0] if grid_d > 1 else 0.0
    sa = ag[1] - ag[0] if n_a > 1 else 0.0
    iters = 0
    # Zoom every start at once: each round evaluates zoom_points (x zoom_points) points around each
    # start's best point, between its neighbours, until the spacing is below the tolerance.
    cur = [(float(dg[i]), float(ag[j]), float(F[i, j]), grid_solution(i, j)) for i, j in starts]
    k = o.zoom_points
    while sd > o.xtol_d or sa > o.xtol_alpha:
        iters += 1
        nd = sd * 2.0 / (k + 1) if sd > o.xtol_d else sd
        na = sa * 2.0 / (k + 1) if sa > o.xtol_alpha else sa
        offs_d = (np.arange(k) - (k - 1) / 2.0) * nd if sd > o.xtol_d else np.zeros(1)
        offs_a = (np.arange(k) - (k - 1) / 2.0) * na if sa > o.xtol_alpha else np.zeros(1)
        pts_d, pts_a = [], []
        for d0, a0, _, _ in cur:
            dd, aa = np.meshgrid(np.clip(d0 + offs_d, d_range[0], d_range[1]),
                                 np.clip(a0 + offs_a, a_lo, a_hi), indexing="ij")
            pts_d.append(dd.reshape(-1))
            pts_a.append(aa.reshape(-1))
        Dz, Az = np.concatenate(pts_d), np.concatenate(pts_a)
        Fz, solz = coupled_objective(hand, fingers, Dz, Az, np.full(Dz.size, r), o, cutoff)
        evals += Dz.size
        per = Dz.size // len(cur)
        nxt = []
        for s, c0 in enumerate(cur):
            seg = Fz[s * per:(s + 1) * per]
            j = int(np.argmin(seg))
            if seg[j] < c0[2]:
                q = s * per + j
                nxt.append((float(Dz[q]), float(Az[q]), float(seg[j]), placement(solz, q, Dz.size)))
            else:
                nxt.append(c0)
        cur = nxt
        sd, sa = nd, na
        if iters > o.max_iter:
            break
    best = min(cur, key=lambda c: c[2])
    return CoupledMinimum(best[0], best[1], best[2], evals, iters, best[3])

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
  distal links clear it, both capped by their limits. Each boundary is the end of the *first*
  feasible interval from the lower limit: probes whose cells a Lipschitz bound of each link's
  clearance certifies feasible (:func:`_first_boundary`; a split feasible set is never jumped over),
  then a bracketing Illinois root search to ``coupled_xtol_angle``. The probes start crowded around a
  guess where one is known (on the grid every link's contact from its equation, :func:`_mcp_contacts`
  and :func:`_pip_contacts`; in the zoom the proximal link's in closed form, :func:`_proximal_contact`,
  and neighbouring placements' postures): fewer rounds, the same certificate and result.
  The boundary point is checked: where the objective still falls when the joint is moved back from
  it (a stationary point inside), the joint is found by a k-section search instead, so interior
  optima are found too.
- Over d the objective is flat near its optimum (for case A it rises a few micrometres within
  +-0.5 mm) and may have a second local minimum tens of mm away: the d grid of the paper
  formulation is searched globally, the best ``n_starts`` grid minima are refined by zooming
  (``coupled_zoom_points`` points between the neighbours, repeated) until the spacing is below
  ``coupled_xtol_d``: the search converges on d, not on f. Alpha free: the same on the 2-D grid.

Everything is vectorized over problems (finger x placement); pure numpy. A plan is some 40 such
evaluations in sequence on arrays of 100-5,000 points, so its time is numpy's per-operation cost:
each search precomputes its links' coefficients once (:class:`_Turning`), an evaluation reuses its
work arrays, and the searches carry only the problems still open.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache, partial

import numpy as np
from grasp_common.hand_model import LONG_FINGERS, HandModel
from numpy.typing import NDArray

from grasp_planner.wrapping import ChainParams, chain_params

Array = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: The MCP's guess from neighbouring placements replaces the closed form only this far (rad) before it (speed only).
_NEIGHBOUR_BEFORE = 3e-2
#: Points at which :func:`_mcp_contacts` samples its equations, and its Newton steps (speed only).
_CONTACT_SAMPLES = 32
_CONTACT_NEWTON = 3
#: The same for :func:`_pip_contacts` (a guess within 1e-7 rad is bracketed in one round).
_PIP_CONTACT_SAMPLES = 32
_PIP_CONTACT_NEWTON = 2
#: Relative step (of the joint's range) used to test whether the objective still falls inside a bound.
_BACK_STEP = 1e-6
#: Points probed ahead per round by :func:`_first_boundary` (speed only: the result does not depend on it).
_PROBES = 32
#: At most this many problems left, :func:`_first_boundary` probes ``_FEW_DENSER`` times as densely (speed only).
_FEW = 4
_FEW_DENSER = 4
#: Ratio of the geometric probes of :func:`_first_boundary` (speed only).
_RATIO = 0.6
#: Ratio of the probes past the secant's root (they bracket the boundary, need no certificate).
_RIGHT_RATIO = 0.25
#: Offsets (parts of the way to the upper end) of the probes past a guess (:func:`_first_boundary`'s
#: ``guess``; speed only): a good guess is bracketed within 1e-6 rad in one round.
_GUESS_RIGHT = np.array([1e-9, 1e-6, 1e-3, 0.1])
#: The largest ratio (a falling clearance much flatter than the Lipschitz bound) and the part of the
#: secant's slope counted on (speed only).
_MAX_RATIO = 0.95
_SLOPE_MARGIN = 0.8
#: Offsets (rad) of the probes around the boundary of a neighbouring MCP (:func:`_pip_star`'s ``near``):
#: the boundary moves by 0 to 7e-6 rad (median 1.3e-6) for the back step; probes 0.5e-6 apart there
#: make a bracket the Illinois search closes in one step (speed only; else the full search).
_NEAR_PROBES = np.array([-4e-5, -1e-5, -1e-6, 0.0, 5e-7, 1e-6, 1.5e-6, 2e-6, 2.5e-6, 3e-6, 4e-6, 5e-6, 6e-6, 8e-6,
                         1.5e-5, 4e-5])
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
        Joint-angle tolerance of the k-section searches for an optimum inside the limits (rad).
    xtol_d : float
        Grid spacing in d at which the zooming stops (m).
    xtol_alpha : float
        The same for alpha (rad), alpha free.
    zoom_points : int
        Points per zoom step between a minimum's two neighbours (>= 3).
    max_iter : int
        Iterations of each root or k-section search.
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


def _w(P: _Problems, s: Array, c: Array) -> tuple[Array, Array]:
    """Projection of the unit in-plane direction ``cos phi z_H + sin phi h`` (``s, c`` = sin, cos phi)."""
    return s * P.cr, c * P.ca - s * P.srsa


def _seg(x: Array, y: Array, vx: Array, vy: Array) -> Array:
    """Distance from the origin of the projected segment from (x, y) along (vx, vy)."""
    shape = np.broadcast_shapes(x.shape, y.shape, vx.shape, vy.shape)
    out = np.empty(shape)
    _seg_into(x, y, vx, vy, np.empty(shape), np.empty(shape), out)
    return out


def _add(sa: Array | float, ca: Array | float, sb: Array | float, cb: Array | float) -> tuple[Array, Array]:
    """sin and cos of a + b from those of a and b."""
    return sa * cb + ca * sb, ca * cb - sa * sb  # type: ignore[return-value]


def _points(h: _Hand, P: _Problems, mcp: Array, pip: Array) -> tuple[list[tuple[Array, Array]], list[tuple[Array, Array]]]:
    """Projected joint points MCP, PIP, DIP, TIP and the links' projected vectors."""
    sm, cm, sp, cp = np.sin(mcp), np.cos(mcp), np.sin(pip), np.cos(pip)
    s2, c2 = _add(sm, cm, sp, cp)
    a1, a2, a3 = h.a
    x0, y0 = P.q01, P.q02
    u1, v1 = _w(P, sm, cm)
    u2, v2 = _w(P, s2, c2)
    u3, v3 = _w(P, *_add(s2, c2, sp, cp))
    u1, v1, u2, v2, u3, v3 = a1 * u1, a1 * v1, a2 * u2, a2 * v2, a3 * u3, a3 * v3
    x1, y1 = x0 + u1, y0 + v1
    x2, y2 = x1 + u2, y1 + v2
    return [(x0, y0), (x1, y1), (x2, y2), (x2 + u3, y2 + v3)], [(u1, v1), (u2, v2), (u3, v3)]


def _chain(h: _Hand, P: _Problems, mcp: Array, pip: Array) -> tuple[list[tuple[Array, Array]], Array]:
    """Projected joint points MCP, PIP, DIP, TIP and the three link clearances (3, n)."""
    pts, vec = _points(h, P, mcp, pip)
    return pts, _link_clearances(h, P, pts, vec)


def _link_clearances(h: _Hand, P: _Problems, pts: list[tuple[Array, Array]], vec: list[tuple[Array, Array]]) -> Array:
    """The three link clearances (3, n) from :func:`_points`' points and vectors."""
    return np.stack([_seg(*pts[k], *vec[k]) - (P.r + h.t[k + 1]) for k in range(3)])


@dataclass(frozen=True, eq=False)
class _Turning:
    """Links turning with one joint angle x, per problem (:func:`_turning`, :func:`_clearances`).

    Link j starts where the link before it ends (the first at ``x0, y0``) and runs along the
    projected vector ``S_j A_j + C_j B_j``, ``S_j, C_j`` the sine and cosine of x (of 2 x for the
    last link where ``double``: the distal link turns with the PIP and the DIP = PIP). ``coef``
    (5 L + 2, n): ``A_j``'s components along e1 and e2, ``B_j``'s, ``r + t_j`` (L rows each), then
    ``x0`` and ``y0``: computed once per search, so that an evaluation is a few operations on the
    links stacked, (L, m, k).
    """

    coef: Array
    links: int
    double: bool
    acute: bool  # x stays inside (-pi/2, pi/2) (the joint's limits): cos x = sqrt(1 - sin^2 x)

    def subset(self, idx: NDArray[np.intp]) -> _Turning:
        return _Turning(self.coef[:, idx], self.links, self.double, self.acute)


def _turning(h: _Hand, P: _Problems, links: tuple[int, ...], so: Array, co: Array, x0: Array, y0: Array,
             double: bool, lim: tuple[float, float]) -> _Turning:
    """The links ``links`` (1: proximal, 2: middle, 3: distal) at the angles ``theta_j + x`` (``theta_j +
    2 x`` for the last where ``double``), ``so, co`` (L or 1, n or 1): the sines and cosines of the ``theta_j``."""
    L = len(links)
    a = np.array([h.a[k - 1] for k in links])[:, None]
    coef = np.empty((5 * L + 2, P.q01.shape[0]))
    # a w(theta_j + x): sin = so C + co S, cos = co C - so S
    acr = a * P.cr
    coef[:L] = acr * co
    coef[L:2 * L] = -a * (P.ca * so + P.srsa * co)
    coef[2 * L:3 * L] = acr * so
    coef[3 * L:4 * L] = a * (P.ca * co - P.srsa * so)
    coef[4 * L:5 * L] = P.r + np.array([h.t[k] for k in links])[:, None]
    coef[5 * L], coef[5 * L + 1] = x0, y0
    return _Turning(coef, L, double, -0.5 * math.pi < lim[0] and lim[1] < 0.5 * math.pi)


def _clearances(K: _Turning, x: Array, idx: NDArray[np.intp] | None = None) -> Array:
    """The links' clearances (L, ...) at the angles ``x`` of the problems ``idx`` (all: None), (m,) or
    (m, k): k angles per problem."""
    c = K.coef if idx is None else K.coef[:, idx]
    if x.ndim == 2:
        c = c[:, :, None]
    L = K.links
    s = np.sin(x)
    if K.acute:  # one sine and a square root: cheaper than a cosine
        co = np.multiply(s, s)
        np.subtract(1.0, co, out=co)
        np.sqrt(co, out=co)
    else:
        co = np.cos(x)
    out = np.empty((L,) + x.shape)
    X, Y = c[5 * L], c[5 * L + 1]
    U, V, t, tmp = (np.empty(x.shape) for _ in range(4))
    for j in range(L):
        if j == L - 1 and K.double:
            s, co = 2.0 * s * co, (co - s) * (co + s)
        # the link: from (X, Y) along (U, V)
        np.multiply(s, c[j], out=U)
        U += np.multiply(co, c[2 * L + j], out=tmp)
        np.multiply(s, c[L + j], out=V)
        V += np.multiply(co, c[3 * L + j], out=tmp)
        o = out[j]
        _seg_into(X, Y, U, V, t, tmp, o)
        o -= c[4 * L + j]
        if j < L - 1:
            X, Y = X + U, Y + V
    return out


def _seg_into(x: Array, y: Array, vx: Array, vy: Array, t: Array, tmp: Array, out: Array) -> None:
    """:func:`_seg` into ``out``; ``t`` and ``tmp``: work arrays of its shape."""
    vv = np.multiply(vx, vx, out=tmp)  # a link of zero projected length: its start point
    vv += np.multiply(vy, vy, out=out)
    np.maximum(vv, _TINY, out=vv)
    np.multiply(x, vx, out=t)
    t += np.multiply(y, vy, out=out)
    t /= vv  # minus the foot's parameter along the segment: clipped to [-1, 0]
    np.minimum(t, 0.0, out=t)
    np.maximum(t, -1.0, out=t)
    px = np.subtract(x, np.multiply(t, vx, out=tmp), out=tmp)
    py = np.subtract(y, np.multiply(t, vy, out=t), out=t)
    px *= px
    py *= py
    px += py
    np.sqrt(px, out=out)


def _mcp_links(h: _Hand, P: _Problems) -> _Turning:
    """The three links turning with the MCP, the PIP at its lower limit."""
    p0 = h.pip_lim[0]
    so = np.array([[0.0], [math.sin(p0)], [math.sin(2.0 * p0)]])
    co = np.array([[1.0], [math.cos(p0)], [math.cos(2.0 * p0)]])
    return _turning(h, P, (1, 2, 3), so, co, P.q01, P.q02, False, h.mcp_lim)


def _pip_links(h: _Hand, P: _Problems, sm: Array, cm: Array) -> _Turning:
    """The middle and distal links turning with the PIP (DIP = PIP) at the MCPs of sines and cosines ``sm, cm``."""
    u1, v1 = _w(P, sm, cm)
    return _turning(h, P, (2, 3), sm[None, :], cm[None, :], P.q01 + h.a[0] * u1, P.q02 + h.a[0] * v1, True, h.pip_lim)


def _last_feasible(fn: Callable[[Array, NDArray[np.intp]], Array], lo: Array, hi: Array, f_lo: Array, f_hi: Array,
                   tol: float, max_iter: int) -> Array:
    """Largest x in [lo, hi] with ``fn(x) >= 0`` for ``fn(lo) >= 0 > fn(hi)``, within ``tol`` (Illinois).

    ``fn(X, i)`` evaluates the problems of indices ``i`` (m,) at the points ``X`` (m, 3). Every step
    evaluates the Illinois point x and x -+ 0.499 ``tol`` at once, so a good step closes the bracket
    below ``tol`` at once; the bracket becomes the first sign change among them (``fn >= 0`` at its
    lower end, < 0 at its upper end, as before). Only the problems whose bracket is still open are
    evaluated.
    """
    out = lo.copy()
    pos = np.flatnonzero((hi - lo > tol) & (f_lo > 0.0))
    lo, hi, f_lo, f_hi = lo[pos], hi[pos], f_lo[pos], f_hi[pos]
    side = np.zeros(lo.shape, np.int8)
    e = np.array([-0.499 * tol, 0.0, 0.499 * tol])[None, :]
    with np.errstate(invalid="ignore", divide="ignore"):
        for _ in range(max_iter):
            if pos.size == 0:
                break
            x = lo - f_lo * (hi - lo) / (f_hi - f_lo)
            x = np.where(np.isfinite(x) & (x > lo) & (x < hi), x, 0.5 * (lo + hi))
            X = np.minimum(np.maximum(x[:, None] + e, lo[:, None]), hi[:, None])
            F = fn(X, pos)
            bad = F < 0.0
            new_hi = bad.any(axis=1)
            j = np.argmax(bad, axis=1)  # the first infeasible point (0 when none is)
            rows = np.arange(pos.size)
            jl = np.where(new_hi, j - 1, 2)  # the feasible point before it (-1: lo itself)
            new_lo = jl >= 0
            jl = np.maximum(jl, 0)
            only_lo, only_hi = new_lo & ~new_hi, new_hi & ~new_lo
            # Illinois: a side kept twice has its value halved, so the secant moves off it
            f_hi = np.where(only_lo & (side == 1), 0.5 * f_hi, f_hi)
            f_lo = np.where(only_hi & (side == -1), 0.5 * f_lo, f_lo)
            lo, f_lo = np.where(new_lo, X[rows, jl], lo), np.where(new_lo, F[rows, jl], f_lo)
            hi, f_hi = np.where(new_hi, X[rows, j], hi), np.where(new_hi, F[rows, j], f_hi)
            side = np.where(only_lo, 1, np.where(only_hi, -1, np.where(new_lo, 0, side))).astype(np.int8)
            open_ = (hi - lo > tol) & (f_lo > 0.0)
            if not open_.all():
                out[pos] = lo
                pos, lo, hi, f_lo, f_hi, side = pos[open_], lo[open_], hi[open_], f_lo[open_], f_hi[open_], side[open_]
    out[pos] = lo
    return out


@lru_cache(maxsize=4)
def _probe_layout(denser: int) -> tuple[int, Array, Array, Array, Array]:
    """:func:`_first_boundary`'s probes of a round: their number and, as rows, the evenly spaced
    probes' steps (of the spacing), the exponents of the geometric probes toward the root, the ratios
    of those past it, the exponents toward a guess. ``denser`` > 1: as many times more probes over
    the same spans, twice as far toward the root (few problems left: they cost time per round, not per probe)."""
    g = _PROBES
    g_right = g // 4
    G = denser * g
    deep = 2.0 if denser > 1 else 1.0
    uni = np.arange(1, G + 1, dtype=float)[None, :] / denser
    powers = np.arange(1, G - denser * g_right + 1, dtype=float)[None, :] * (deep / denser)  # toward the root from x
    # from the root toward b
    right = (_RIGHT_RATIO ** (np.arange(denser * g_right, 0, -1, dtype=float) * (deep / denser)))[None, :]
    # from a guess: closer to it on both sides (a good guess is bracketed within _BRACKET_WIDTH at once)
    k = G - _GUESS_RIGHT.size - 2  # and two probes at the guess -+ 0.4 tol
    powers_guess = np.arange(1, k + 1, dtype=float)[None, :] * ((g - _GUESS_RIGHT.size - 2) / k)
    for v in (uni, powers, right, powers_guess):
        v.setflags(write=False)
    return G, uni, powers, right, powers_guess


def _first_boundary(fn: Callable[[Array, NDArray[np.intp]], Array], lo: Array, hi: Array, f_lo: Array, lipschitz: Array,
                    tol: float, max_iter: int, guess: Array | None = None) -> Array:
    """The end x of the feasible interval ``[lo, x]`` of ``fn >= 0`` (``fn(lo) >= 0``), within ``tol``.

    ``fn(X, i)`` evaluates the problems of indices ``i`` (m,) at the points ``X`` (m, k), k per problem:
    K functions (K, m, k) (the links' clearances), feasible where all are >= 0; ``f_lo`` (K, n) their
    values at ``lo`` and ``lipschitz`` (K,) their Lipschitz bounds. Below, ``fn`` is their minimum
    and a cell is certified where every one of them is certified with its own bound.

    ``fn`` changes by at most ``lipschitz`` per unit of x (a bound: it is a clearance of links
    turning about a joint), so a cell ``[a, b]`` with ``fn(a), fn(b) >= 0`` and
    ``fn(a) + fn(b) > lipschitz (b - a)`` is feasible throughout (``fn >= (fn(a) + fn(b) -
    lipschitz (b - a)) / 2 > 0`` on it): such a cell is *certified*. Every round evaluates
    :data:`_PROBES` points ahead of the current point x (all problems at once) and moves x over
    the certified cells only, so a violation (a split feasible set) is never jumped over. The
    probes are evenly spaced until an infeasible point is known; then they crowd geometrically
    toward the secant's root between x and that point, from both sides (ratios :data:`_RATIO` or
    more below it, :data:`_RIGHT_RATIO` above), so
    that one round usually certifies the way to the boundary and brackets it closely. The first
    cell that is not certified is searched again in the next round (evenly subdivided where the
    geometric probes made no progress); a cell narrower than :data:`_BRACKET_WIDTH` whose end is
    infeasible brackets the boundary and goes to :func:`_last_feasible`. A cell that narrow,
    feasible at both ends, counts as certified: the path from ``lo`` to the result may graze the
    object by at most ``lipschitz _BRACKET_WIDTH / 2`` (5e-8 m with this hand), far below the
    contact tolerance.

    ``guess`` (NaN: none): where the boundary is expected (a neighbouring problem's). The first
    round's probes then crowd geometrically toward it from both sides, as toward a secant's root,
    with two at the guess -+ 0.4 ``tol`` (an exact guess: bracketed within ``tol``, no root search);
    the certificate is the same, so the result does not depend on the guess, only the rounds do.
    """
    g = _PROBES
    lk = np.asarray(lipschitz, float)[:, None, None]
    lmax = float(lk.max())
    out = hi.copy()
    b_lo, b_hi, bf_lo, bf_hi = np.empty((4, lo.shape[0]))
    bracketed = np.zeros(lo.shape[0], bool)
    root0 = np.full(lo.shape, np.nan) if guess is None else np.asarray(guess, float)
    # The state of the problems still searched (all of it compressed to them as problems finish):
    # their indices, the current point x and its values, the first infeasible point known b and its
    # value (NaN: none yet), the probes' spacing, whether they crowd geometrically, the guess.
    pos = np.flatnonzero(hi > lo)
    x, b = lo[pos], hi[pos]
    fxk = f_lo[:, pos]
    fx = fxk.min(axis=0)
    fb = np.full(pos.shape, np.nan)
    h = (b - x) / g
    root = root0[pos]
    geo = np.isfinite(root) & (root > x) & (root < b)
    top = hi[pos]
    with np.errstate(invalid="ignore", divide="ignore"):
        for _ in range(max_iter):
            m = pos.size
            if m == 0:
                break
            G, uni, powers, right, powers_guess = _probe_layout(_FEW_DENSER if m <= _FEW else 1)
            n_left, n_guess = powers.shape[1], powers_guess.shape[1]
            X = np.empty((m, G + 1))
            X[:, 0] = x
            all_geo = bool(geo.all())
            if not all_geo:
                X[:, 1:] = np.minimum(x[:, None] + h[:, None] * uni, b[:, None])
            if all_geo or geo.any():
                j: NDArray[np.intp] | slice = slice(None) if all_geo else np.flatnonzero(geo)
                xj, bj, fj, fbj = x[j], b[j], fx[j], fb[j]
                # > 0: fj >= 0 > fb; no infeasible point known yet: the slope toward the guess
                sec = np.isfinite(fbj)
                all_sec = bool(sec.all())
                if all_sec:
                    slope = (fj - fbj) / (bj - xj)
                else:
                    slope = np.where(sec, (fj - fbj) / (bj - xj), fj / (root[j] - xj))
                slope = np.where(np.isfinite(slope) & (slope > 0.0), slope, lmax)
                c = np.minimum(np.maximum(xj + fj / slope, xj), bj)[:, None]  # the secant's root
                # cells [c - e, c - rho e] are certified where fn falls at the secant's slope or more
                q = _SLOPE_MARGIN * slope / lmax
                rho = np.minimum(np.maximum((1.0 - q) / (1.0 + q), _RATIO), _MAX_RATIO)[:, None]
                if all_sec:
                    xs = xj[:, None]
                    X[j, 1:n_left + 1] = c - (c - xs) * rho ** powers
                    X[j, n_left + 1:] = c + (bj[:, None] - c) * right
                else:
                    jj = np.arange(m)[j]
                    js, jg = jj[sec], jj[~sec]
                    if js.size:
                        cs, xs = c[sec], xj[sec, None]
                        X[js, 1:n_left + 1] = cs - (cs - xs) * rho[sec] ** powers
                        X[js, n_left + 1:] = cs + (bj[sec, None] - cs) * right
                    cg, xg = c[~sec], xj[~sec, None]
                    # the ratio that ends the chain half a bracket width before the guess
                    rg = (0.5 * _BRACKET_WIDTH / np.maximum(cg - xg, _BRACKET_WIDTH)) ** (1.0 / (g - _GUESS_RIGHT.size - 2))
                    chain = cg - (cg - xg) * rg ** powers_guess
                    right_g = cg + (bj[~sec, None] - cg) * _GUESS_RIGHT[None, :]
                    X[jg, 1:n_guess + 1] = chain
                    # an exact guess brackets the boundary within tol at once (no root search left)
                    X[jg, n_guess + 1] = np.maximum(cg[:, 0] - 0.4 * tol, chain[:, -1])
                    X[jg, n_guess + 2] = np.minimum(cg[:, 0] + 0.4 * tol, right_g[:, 0])
                    X[jg, n_guess + 3:] = right_g
            Fk = np.empty((lk.shape[0],) + X.shape)
            Fk[:, :, 0] = fxk
            Fk[:, :, 1:] = fn(X[:, 1:], pos)
            F = Fk.min(axis=0)
            w = X[:, 1:] - X[:, :-1]
            ok = F >= 0.0
            cert = ok[:, :-1] & ok[:, 1:] & ((Fk[:, :, :-1] + Fk[:, :, 1:] > lk * w).all(axis=0) | (w <= _BRACKET_WIDTH))
            k = np.argmin(cert, axis=1)  # the first cell not certified (0 when all are)
            rows = np.arange(m)
            has = ~cert[rows, k]
            # certified to the last probe: done at hi, else move there (evenly spaced probes widen
            # again); else move to the start of the first cell not certified, to search it again
            p = np.where(has, k, G)
            xa, va, fxk = X[rows, p], F[rows, p], Fk[:, rows, p]
            p1 = np.minimum(p + 1, G)
            xb, vb = X[rows, p1], F[rows, p1]
            neg = F < 0.0
            any_neg = has & neg.any(axis=1)
            first = np.argmax(neg, axis=1)
            b_new = np.where(any_neg, X[rows, first], b)
            fb = np.where(any_neg, F[rows, first], fb)
            stalled = has & geo & (k == 0) & (vb >= 0.0)  # the geometric probes made no progress: subdivide evenly
            geo = np.isfinite(fb) & ~stalled
            h = np.where(has, (xb - xa) / g, np.minimum(h * g, (b - xa) / g))
            x, fx, b = xa, va, b_new
            done = ~has & (xa >= top)
            narrow = has & (vb < 0.0) & (xb - xa <= _BRACKET_WIDTH)
            fin = done | narrow
            if fin.any():
                out[pos[done]] = top[done]
                jb = pos[narrow]
                b_lo[jb], b_hi[jb], bf_lo[jb], bf_hi[jb] = xa[narrow], xb[narrow], va[narrow], vb[narrow]
                bracketed[jb] = True
                keep = ~fin
                pos, x, fx, fxk, b, fb, h, geo, root, top = (pos[keep], x[keep], fx[keep], fxk[:, keep], b[keep],
                                                             fb[keep], h[keep], geo[keep], root[keep], top[keep])
    out[pos] = x  # iterations exhausted: the last point reached through certified cells
    bi_ = np.flatnonzero(bracketed)
    if bi_.size:
        def sub(v: Array, i: NDArray[np.intp]) -> Array:
            return np.asarray(fn(v, bi_[i]).min(axis=0))

        out[bi_] = _last_feasible(sub, b_lo[bi_], b_hi[bi_], bf_lo[bi_], bf_hi[bi_], tol, max_iter)
    return out


def _ksection(fn: Callable[[Array, NDArray[np.intp]], Array], lo: Array, hi: Array, tol: float,
              max_iter: int) -> Array:
    """A minimum of a unimodal ``fn`` on [lo, hi], to ``tol`` (vectorized k-section search).

    ``fn(x, i)`` evaluates the problems of indices ``i`` at ``x``. Every round evaluates
    :data:`_PROBES` - 1 evenly spaced inner points of each interval and keeps the two cells around
    the best one (the interval shrinks by ``2 / _PROBES`` a round).
    """
    k = _PROBES - 1
    frac = (np.arange(k + 2, dtype=float) / (k + 1))[None, :]
    a, b = lo.copy(), hi.copy()
    n = lo.shape[0]
    best = 0.5 * (a + b)
    rows = np.arange(n)
    for _ in range(max_iter):
        if np.all(b - a <= tol):
            break
        X = a[:, None] + (b - a)[:, None] * frac
        F = np.full(X.shape, np.inf)
        F[:, 1:-1] = fn(X[:, 1:-1].reshape(-1), np.repeat(rows, k)).reshape(n, k)
        j = np.argmin(F, axis=1)
        best = X[rows, j]
        a, b = X[rows, np.maximum(j - 1, 0)], X[rows, np.minimum(j + 1, k + 1)]
    return best


def _pip_star(h: _Hand, P: _Problems, mcp: Array, o: CoupledOptions, near: Array | None = None,
              guess: Array | None = None, clear_lo: BoolArray | None = None) -> tuple[Array, BoolArray]:
    """The best PIP for each MCP (see the module docstring) and whether one exists.

    ``near``: the best PIPs at a neighbouring MCP (:data:`_BACK_STEP` away). The boundary is then
    the continuation of theirs: the first sign change of the clearance among :data:`_NEAR_PROBES`
    probes around them, refined by :func:`_last_feasible` (the full search where there is none).
    ``clear_lo`` (not with ``near``): problems whose posture with the PIP at its lower limit is known
    to clear the object (at the MCP bound: its search found it so), whatever the rounding of this
    evaluation (another sum of the same terms; at a bound set by the middle or distal link the
    clearance is 0 within 1e-17 m).
    """
    plo, phi = h.pip_lim
    n = mcp.shape[0]
    lo = np.full(n, plo)
    hi = np.full(n, phi)
    pmax = lo.copy()
    # per radian of the PIP the middle link's points move by at most a2, the distal link's by a2 + 2 a3
    L = np.array([h.a[1], h.a[1] + 2.0 * h.a[2]])
    K = _pip_links(h, P, np.sin(mcp), np.cos(mcp))
    if near is None:
        ck_lo = _clearances(K, lo)
        if clear_lo is not None:
            ck_lo[:, clear_lo] = np.maximum(ck_lo[:, clear_lo], 0.0)
        c_lo = ck_lo.min(axis=0)
        ok = c_lo >= 0.0
        full = ok
    else:
        X = np.empty((n, _NEAR_PROBES.size + 1))
        X[:, 0] = plo
        X[:, 1:] = np.minimum(np.maximum(near[:, None] + _NEAR_PROBES[None, :], plo), phi)
        Fk = _clearances(K, X)
        F = Fk.min(axis=0)
        ck_lo, c_lo = Fk[:, :, 0], F[:, 0]
        ok = c_lo >= 0.0
        neg = F[:, 1:] < 0.0
        change = ~neg[:, :-1] & neg[:, 1:]
        has = ok & change.any(axis=1)
        to_hi = ok & ~neg.any(axis=1) & (X[:, -1] >= phi)
        pmax[to_hi] = phi
        jb = np.flatnonzero(has)
        if jb.size:
            k = np.argmax(change[jb], axis=1) + 1
            Kb = K.subset(jb)
            pmax[jb] = _last_feasible(lambda x, i: _clearances(Kb, x, i).min(axis=0), X[jb, k], X[jb, k + 1], F[jb, k],
                                      F[jb, k + 1], o.xtol_angle, o.max_iter)
        full = ok & ~has & ~to_hi
    need = np.flatnonzero(full)
    if need.size:
        Kn = K.subset(need)
        g0 = _pip_contacts(Kn, plo, phi) if guess is None and near is None else None if guess is None else guess[need]
        pmax[need] = _first_boundary(partial(_clearances, Kn), lo[need], hi[need], ck_lo[:, need], L, o.xtol_angle, o.max_iter,
                                     g0)
    # D_DIP falls toward the bound? Else its (unimodal) minimum lies inside: k-section search.
    back = pmax - _BACK_STEP * (phi - plo)
    d2 = _dip_distance(h, P, mcp, np.stack([pmax, back]))  # (2, n): at the bound, behind it
    inner = np.flatnonzero(ok & (d2[1] < d2[0]) & (pmax > plo))
    if inner.size:
        Q = _subset(P, inner)
        m_ = mcp[inner]
        pmax[inner] = _ksection(lambda x, i: _dip_distance(h, _subset(Q, i), m_[i], x), lo[inner], pmax[inner],
                                o.xtol_interior, o.max_iter)
    return pmax, ok


def _dip_distance(h: _Hand, P: _Problems, mcp: Array, pip: Array) -> Array:
    a1, a2, _ = h.a
    sm, cm = np.sin(mcp), np.cos(mcp)
    u1, v1 = _w(P, sm, cm)
    u2, v2 = _w(P, *_add(sm, cm, np.sin(pip), np.cos(pip)))
    x = P.q01 + a1 * u1 + a2 * u2
    y = P.q02 + a1 * v1 + a2 * v2
    return np.sqrt(x * x + y * y)


def _cost(h: _Hand, P: _Problems, mcp: Array, o: CoupledOptions) -> Array:
    """``D_PIP + D_DIP`` at ``mcp`` with the best PIP (``inf`` where none is feasible)."""
    pip, ok = _pip_star(h, P, mcp, o)
    pts, _ = _points(h, P, mcp, pip)
    v = np.hypot(*pts[1]) + np.hypot(*pts[2])
    return np.where(ok, v, np.inf)


@lru_cache(maxsize=8)
def _contact_samples(lo: float, hi: float, n: int) -> tuple[Array, Array]:
    """``n + 1`` sample angles from ``lo`` to ``hi`` and the rows 1, cos, sin, cos 2x, sin 2x at them."""
    th = lo + (hi - lo) * np.arange(n + 1) / n
    T = np.stack([np.ones_like(th), np.cos(th), np.sin(th), np.cos(2.0 * th), np.sin(2.0 * th)])
    th.setflags(write=False)
    T.setflags(write=False)
    return th, T


def _mcp_contacts(K: _Turning, lo: float, hi: float) -> Array:
    """The first MCP in (lo, hi) at which a link touches the object, the PIP at its lower limit (NaN:
    none found), from closed-form contact equations: a guess for :func:`_mcp_bound` (its certificate decides).

    With the PIP fixed the finger turns rigidly: every point is ``p + S alpha + C beta`` and every link's
    vector ``D = S a + C b`` (``S, C`` = sin, cos of the MCP; :class:`_Turning`'s coefficients). A joint
    (PIP, DIP, TIP) at the distance R of its links: ``|p + S alpha + C beta|^2 = R^2``; a link's line at
    its distance: ``cross(Q, D)^2 = R^2 |D|^2``, ``cross(Q, D)`` being ``cross(p, D)`` plus a constant (a
    rotation keeps cross products). Both are trigonometric polynomials of degree 2 in the MCP: the first
    sign change of each among :data:`_CONTACT_SAMPLES` points is polished by Newton's method; a line's root
    counts where the foot of the perpendicular lies on the link.
    """
    c = K.coef
    L = K.links
    Au, Av, Bu, Bv, R = c[:L], c[L:2 * L], c[2 * L:3 * L], c[3 * L:4 * L], c[4 * L:5 * L]
    px, py = c[5 * L], c[5 * L + 1]
    # alpha_j, beta_j of the links' start points (j = L: the tip)
    zero = np.zeros((1, px.shape[0]))
    ax, ay = np.concatenate([zero, np.cumsum(Au, axis=0)]), np.concatenate([zero, np.cumsum(Av, axis=0)])
    bx, by = np.concatenate([zero, np.cumsum(Bu, axis=0)]), np.concatenate([zero, np.cumsum(Bv, axis=0)])
    # the joints PIP .. TIP (rows 1..L), at the larger distance of the links they join
    ex, ey, fx, fy = ax[1:], ay[1:], bx[1:], by[1:]
    Rj = np.maximum(R, np.concatenate([R[1:], R[-1:]]))
    pa, pb = px * ex + py * ey, px * fx + py * fy
    aa, bb, ab = ex * ex + ey * ey, fx * fx + fy * fy, ex * fx + ey * fy
    joint = [px * px + py * py + 0.5 * (aa + bb) - Rj * Rj, 2.0 * pb, 2.0 * pa, 0.5 * (bb - aa), ab]
    # the links' lines (rows 0..L-1)
    k0 = 0.5 * ((ax[:-1] * Av - ay[:-1] * Au) + (bx[:-1] * Bv - by[:-1] * Bu))
    ka, kb = px * Av - py * Au, px * Bv - py * Bu
    R2 = R * R
    aa, bb, ab = Au * Au + Av * Av, Bu * Bu + Bv * Bv, Au * Bu + Av * Bv
    line = [k0 * k0 + 0.5 * (ka * ka + kb * kb) - 0.5 * R2 * (aa + bb), 2.0 * k0 * kb, 2.0 * k0 * ka,
            0.5 * (kb * kb - ka * ka) - 0.5 * R2 * (bb - aa), ka * kb - R2 * ab]
    coef = np.stack([np.concatenate([u, v]) for u, v in zip(joint, line, strict=True)])  # (5, 2 L, n)
    c0, c1, s1, c2, s2 = coef
    th, T = _contact_samples(lo, hi, _CONTACT_SAMPLES)
    g = np.tensordot(T, coef, axes=(0, 0))  # (samples, 2 L, n)
    neg = g < 0.0
    change = ~neg[:-1] & neg[1:]
    k = np.argmax(change, axis=0)
    a, b = th[k], th[k + 1]
    ga, gb = np.take_along_axis(g, k[None], 0)[0], np.take_along_axis(g, k[None] + 1, 0)[0]
    with np.errstate(invalid="ignore", divide="ignore"):
        x = a - ga * (b - a) / (gb - ga)
        for _ in range(_CONTACT_NEWTON):
            sn, cs = np.sin(x), np.cos(x)
            sn2, cs2 = 2.0 * sn * cs, (cs - sn) * (cs + sn)
            x = np.minimum(np.maximum(x - (c0 + c1 * cs + s1 * sn + c2 * cs2 + s2 * sn2)
                                      / (s1 * cs - c1 * sn + 2.0 * (s2 * cs2 - c2 * sn2)), a), b)
        sn, cs = np.sin(x), np.cos(x)
        # a line's foot on its link: -(Q . D) / |D|^2 in [0, 1]
        l_ = slice(L, 2 * L)
        Qx, Qy = px + sn[l_] * ax[:-1] + cs[l_] * bx[:-1], py + sn[l_] * ay[:-1] + cs[l_] * by[:-1]
        Dx, Dy = sn[l_] * Au + cs[l_] * Bu, sn[l_] * Av + cs[l_] * Bv
        foot = -(Qx * Dx + Qy * Dy) / (Dx * Dx + Dy * Dy)
    ok: BoolArray = np.asarray(change.any(axis=0))
    ok[l_] &= (foot >= 0.0) & (foot <= 1.0)
    x = np.where(ok, x, np.inf).min(axis=0)
    return np.where(np.isfinite(x), x, np.nan)


def _proximal_contact(h: _Hand, P: _Problems, lo: Array, hi: Array) -> Array:
    """The first MCP in (lo, hi) at which the proximal link's segment touches the object along its
    length (NaN: none), in closed form: a guess for :func:`_mcp_bound` (its certificate decides).

    The link's line passes through the MCP, so its distance from the axis is ``|A c + B s| / |w|``
    (``c, s`` = cos, sin of the MCP, ``w`` the projected direction): ``= r + t1`` is a quadratic
    in ``tan(mcp)``. A root counts where the foot of the perpendicular lies on the segment.
    """
    R2 = (P.r + h.t[1]) ** 2
    A = P.q01 * P.ca
    B = -P.q01 * P.srsa - P.q02 * P.cr
    qa = B * B - R2 * (P.cr * P.cr + P.srsa * P.srsa)
    qb = 2.0 * (A * B + R2 * P.ca * P.srsa)
    qc = A * A - R2 * P.ca * P.ca
    with np.errstate(invalid="ignore", divide="ignore"):
        sq = np.sqrt(qb * qb - 4.0 * qa * qc)
        best = np.full(lo.shape, np.nan)
        for sign in (-1.0, 1.0):
            th = np.arctan((-qb + sign * sq) / (2.0 * qa))
            sn, cs = np.sin(th), np.cos(th)
            wx, wy = sn * P.cr, cs * P.ca - sn * P.srsa
            foot = -(P.q01 * wx + P.q02 * wy) / (h.a[0] * (wx * wx + wy * wy))
            good = (th > lo) & (th < hi) & (foot >= 0.0) & (foot <= 1.0)
            best = np.where(good, np.fmin(best, th), best)
    return best


def _pip_contacts(K: _Turning, lo: float, hi: float) -> Array:
    """The first PIP in (lo, hi) at which the middle or distal link touches the object (NaN: none found),
    the MCP fixed: a guess for :func:`_pip_star`'s search (its certificate decides).

    The contacts of :func:`_mcp_contacts` for the links turning with the PIP (:func:`_pip_links`: the
    middle link from the fixed PIP along ``S a + C b``, the distal one from the DIP along ``S2 a' + C2 b'``,
    ``S2, C2`` of twice the PIP): the middle link's line, the DIP, the distal link's line and the TIP,
    each ``g(PIP) = 0`` with ``g`` a squared distance less the squared radius (times ``|D|^2`` for a line).
    The distal ones are trigonometric polynomials of degree up to 4: they are evaluated at
    :data:`_CONTACT_SAMPLES` fixed angles directly, and the first sign change of each polished by Newton's
    method (analytic derivatives); a line's root counts where the foot of the perpendicular lies on the link.
    """
    c = K.coef
    (Au0, Au1), (Av0, Av1), (Bu0, Bu1), (Bv0, Bv1), (R0, R1) = c[0:2], c[2:4], c[4:6], c[6:8], c[8:10]
    x0, y0 = c[10], c[11]
    R01 = np.maximum(R0, R1)

    def contacts(S: Array, C: Array, S2: Array, C2: Array, D1: Array, D2: Array, sl: tuple[slice | None, ...]
                 ) -> tuple[list[Array], list[Array], list[Array]]:
        """The four g (and g' for S' = D1 C etc.; D1, D2: the derivative factors) and the lines' feet."""
        X0, Y0, a0, a1, b0, b1 = x0[sl], y0[sl], Au0[sl], Au1[sl], Bu0[sl], Bu1[sl]
        e0, e1, f0, f1 = Av0[sl], Av1[sl], Bv0[sl], Bv1[sl]
        ux, uy = S * a0 + C * b0, S * e0 + C * f0  # middle link
        wx, wy = S2 * a1 + C2 * b1, S2 * e1 + C2 * f1  # distal link
        dux, duy = D1 * (C * a0 - S * b0), D1 * (C * e0 - S * f0)
        dwx, dwy = D2 * (C2 * a1 - S2 * b1), D2 * (C2 * e1 - S2 * f1)
        px, py = X0 + ux, Y0 + uy  # the DIP
        tx, ty = px + wx, py + wy  # the TIP
        uu, ww = ux * ux + uy * uy, wx * wx + wy * wy
        k1, k3 = X0 * uy - Y0 * ux, px * wy - py * wx
        r0, r1, r01 = R0[sl] ** 2, R1[sl] ** 2, R01[sl] ** 2
        g = [k1 * k1 - r0 * uu, px * px + py * py - r01, k3 * k3 - r1 * ww, tx * tx + ty * ty - r1]
        dk1 = X0 * duy - Y0 * dux
        dk3 = (dux * wy + px * dwy) - (duy * wx + py * dwx)
        dg = [2.0 * (k1 * dk1 - r0 * (ux * dux + uy * duy)), 2.0 * (px * dux + py * duy),
              2.0 * (k3 * dk3 - r1 * (wx * dwx + wy * dwy)), 2.0 * (tx * (dux + dwx) + ty * (duy + dwy))]
        foot = [-(X0 * ux + Y0 * uy) / uu, -(px * wx + py * wy) / ww]
        return g, dg, foot

    th, T = _contact_samples(lo, hi, _PIP_CONTACT_SAMPLES)
    col = (slice(None), None)
    g, _, _ = contacts(T[2], T[1], T[4], T[3], np.ones(1), np.ones(1), col)
    G = np.stack(g)  # (4, n, samples)
    neg = G < 0.0
    change = ~neg[:, :, :-1] & neg[:, :, 1:]
    k = np.argmax(change, axis=2)[:, :, None]
    a, b = th[k][:, :, 0], th[k + 1][:, :, 0]
    ga, gb = np.take_along_axis(G, k, 2)[:, :, 0], np.take_along_axis(G, k + 1, 2)[:, :, 0]
    with np.errstate(invalid="ignore", divide="ignore"):
        x = a - ga * (b - a) / (gb - ga)  # (4, n): each contact's root
        row = (slice(None),)
        for _ in range(_PIP_CONTACT_NEWTON):  # the feet at the last point but one: near enough
            sn, cs = np.sin(x), np.cos(x)
            g, dg, foot = contacts(sn, cs, 2.0 * sn * cs, (cs - sn) * (cs + sn), np.ones(1), 2.0 * np.ones(1), row)
            x = np.minimum(np.maximum(x - np.stack([g[q][q] / dg[q][q] for q in range(4)]), a), b)
        ok: BoolArray = np.asarray(change.any(axis=2))
        ok[0] &= (foot[0][0] >= 0.0) & (foot[0][0] <= 1.0)
        ok[2] &= (foot[1][2] >= 0.0) & (foot[1][2] <= 1.0)
    x = np.where(ok, x, np.inf).min(axis=0)
    return np.where(np.isfinite(x), x, np.nan)


def _mcp_bound(h: _Hand, P: _Problems, o: CoupledOptions, guess: Array | None = None) -> tuple[Array, BoolArray]:
    """The MCP at the end of its first feasible interval (the PIP at its lower limit), and whether
    the lower-limit posture is feasible at all."""
    n = P.q01.shape[0]
    mlo, mhi = h.mcp_lim
    lo = np.full(n, mlo)
    hi = np.full(n, mhi)
    K = _mcp_links(h, P)
    ck_lo = _clearances(K, lo)
    ok = ck_lo.min(axis=0) >= 0.0
    mmax = lo.copy()
    need = np.nonzero(ok)[0]
    if need.size:
        Kn = K.subset(need)
        if guess is None:  # every link's contact (the grid: a third of its bounds are not the proximal link's)
            g0 = _mcp_contacts(Kn, mlo, mhi)
        else:
            # the zoom: the proximal link's contact (its bound almost always; cheaper), else the
            # neighbours' boundary where that lies clearly before it or there is none
            g0 = _proximal_contact(h, _subset(P, need), lo[need], hi[need])
            gn = guess[need]
            g0 = np.where(np.isnan(g0) | (gn < g0 - _NEIGHBOUR_BEFORE), gn, g0)
        # per radian of the MCP link k's points move by at most a1 + ... + ak
        mmax[need] = _first_boundary(partial(_clearances, Kn), lo[need], hi[need], ck_lo[:, need], np.cumsum(h.a), o.xtol_angle,
                                     o.max_iter, g0)
    return mmax, ok


def solve_fingers(hand: HandModel, d: Array, alpha: Array, r: Array, o: CoupledOptions,
                  skip_inner: BoolArray | None = None,
                  mcp_bound: tuple[Array, BoolArray] | None = None,
                  guess: tuple[Array, Array] | None = None) -> FingerSolution:
    """Each long finger's coupled posture at placements ``(d, alpha, r)`` (1-D arrays of m).

    Returns arrays of ``4 m`` problems, finger-major (index first). ``skip_inner`` (4 m): problems
    whose MCP is left on its bound even where the cost still falls inside it (their value is then
    an upper bound, used by :func:`coupled_objective` for placements that cannot be optimal).
    ``mcp_bound``: :func:`_mcp_bound` of these problems, when already known. ``guess``: (MCP, PIP)
    per problem of a neighbouring placement (NaN: none), where the boundary searches start (speed only).
    """
    h = _hand(hand)
    P = _problems(h, np.asarray(d, float), np.asarray(alpha, float), np.asarray(r, float))
    n = P.q01.shape[0]
    mlo, mhi = h.mcp_lim
    lo = np.full(n, mlo)
    mmax, ok = mcp_bound if mcp_bound is not None else _mcp_bound(h, P, o, None if guess is None else guess[0])
    # The cost still falls when the MCP moves back from its bound: k-section search below it.
    # The best PIPs at the bound and just behind it come from one call (2 n problems).
    back = mmax - _BACK_STEP * (mhi - mlo)
    pip_at, ok_at = _pip_star(h, P, mmax, o, guess=None if guess is None else guess[1], clear_lo=ok)
    pip_bk, ok_bk = _pip_star(h, P, back, o, near=pip_at)
    pts2, vec2 = _points(h, P, np.stack([mmax, back]), np.stack([pip_at, pip_bk]))  # (2, n): at, behind
    cost2 = np.where(np.stack([ok_at, ok_bk]), np.hypot(*pts2[1]) + np.hypot(*pts2[2]), np.inf)
    at, behind = cost2
    interior = ok & (behind < at) & (mmax > mlo)
    skipped = np.zeros(n, bool)
    if skip_inner is not None:
        skipped = interior & skip_inner
        interior &= ~skip_inner
    inner = np.nonzero(interior)[0]
    mcp, pip, ok_p = mmax, pip_at, ok_at
    if inner.size:
        Q = _subset(P, inner)
        mcp = mmax.copy()
        mcp[inner] = _ksection(lambda x, i: _cost(h, _subset(Q, i), x, o), lo[inner], mmax[inner], o.xtol_interior,
                               o.max_iter)
        pip, ok_p = pip.copy(), ok_p.copy()
        pip[inner], ok_p[inner] = _pip_star(h, Q, mcp[inner], o)
        pts, clear = _chain(h, P, mcp, pip)
    else:  # the postures at the bound, evaluated above
        pts = [(x if x.ndim == 1 else x[0], y if y.ndim == 1 else y[0]) for x, y in pts2]
        clear = _link_clearances(h, P, pts, [(u[0], v[0]) for u, v in vec2])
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
                      o: CoupledOptions, cutoff: float = math.inf, guess: tuple[Array, Array] | None = None
                      ) -> tuple[Array, FingerSolution]:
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
    sol = solve_fingers(hand, d, a, rr, o, skip, guess=guess)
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


class _Seen:
    """The boundary postures found so far along d (alpha fixed): guesses for new placements (speed only)."""

    def __init__(self) -> None:
        self.d: list[Array] = []
        self.q: list[Array] = []  # (2, 4, m): MCP, PIP per finger

    def add(self, d: Array, mcp: Array, pip: Array) -> None:
        self.d.append(np.asarray(d, float))
        self.q.append(np.stack([mcp.reshape(4, -1), pip.reshape(4, -1)]))

    def guess(self, d: Array) -> tuple[Array, Array]:
        """(MCP, PIP) at placements ``d``, finger-major, interpolated in d (NaN: nothing known): the MCP
        linearly (it only tempers the closed form of :func:`_mcp_bound`), the PIP quadratically through the
        three known placements around each (linearly where only two are known)."""
        D, Q = np.concatenate(self.d), np.concatenate(self.q, axis=2)
        order = np.argsort(D, kind="stable")
        D, Q = D[order], Q[:, :, order]
        first = np.r_[True, D[1:] > D[:-1]]  # a placement seen again (a zoom's centre): once
        D, Q = D[first], Q[:, :, first]
        out = np.full((2, 4, d.shape[0]), np.nan)
        for j in range(2):
            for k in range(4):
                ok = np.isfinite(Q[j, k])
                Dk, Qk = D[ok], Q[j, k, ok]
                if j == 1 and Dk.size >= 3:
                    i = np.clip(np.searchsorted(Dk, d), 1, Dk.size - 2)
                    x0, x1, x2, y0, y1, y2 = Dk[i - 1], Dk[i], Dk[i + 1], Qk[i - 1], Qk[i], Qk[i + 1]
                    out[j, k] = (y0 * (d - x1) * (d - x2) / ((x0 - x1) * (x0 - x2))
                                 + y1 * (d - x0) * (d - x2) / ((x1 - x0) * (x1 - x2))
                                 + y2 * (d - x0) * (d - x1) / ((x2 - x0) * (x2 - x1)))
                elif Dk.size >= 2:
                    out[j, k] = np.interp(d, Dk, Qk)
        return out[0].reshape(-1), out[1].reshape(-1)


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
    # Upper bounds of f everywhere, each a feasible posture: first the MCP at its bound with the PIP
    # at its lower limit (U1), then, where the lower bound is below the best U1, the boundary
    # postures (U); then f exactly where the lower bound is below the best U. Elsewhere no
    # placement can be the optimum.
    Dg, Ag, Rg = D.reshape(-1), A.reshape(-1), np.full(D.size, r)
    h = _hand(hand)
    m = D.size
    w = np.array([1.0 if f in fingers else 0.0 for f in LONG_FINGERS])
    Pg = _problems(h, Dg, Ag, Rg)
    mm, okm = _mcp_bound(h, Pg, o)
    pts1, _ = _points(h, Pg, mm, np.full(4 * m, h.pip_lim[0]))
    D1 = sum(np.hypot(x, y) for x, y in pts1[:3])
    F = np.where(okm.reshape(4, -1).all(axis=0), w @ (D1 - 3.0 * np.tile(Rg, 4)).reshape(4, -1), np.inf)
    LB = lower_bound(hand, fingers, Dg, Ag, Rg)
    keep = np.flatnonzero(LB < np.min(F))
    kp = (np.arange(4)[:, None] * m + keep[None, :]).reshape(-1)
    sol0 = solve_fingers(hand, Dg[keep], Ag[keep], Rg[keep], o, np.ones(kp.size, bool), (mm[kp], okm[kp]))
    F[keep] = np.where(sol0.ok.reshape(4, -1).all(axis=0),
                       w @ (sol0.D[0] + sol0.D[1] + sol0.D[2] - 3.0 * np.tile(Rg[keep], 4)).reshape(4, -1), np.inf)
    cutoff = float(np.min(F))
    # Where no finger was left on its MCP bound with the cost still falling, U is f already.
    skipped = sol0.skipped.reshape(4, -1).any(axis=0)
    redo = keep[(LB[keep] < cutoff) & skipped]
    sol_redo = None
    if redo.size:
        F[redo], sol_redo = coupled_objective(hand, fingers, Dg[redo], Ag[redo], Rg[redo], o)

    def grid_solution(i: int, j: int) -> FingerSolution | None:
        flat = i * n_a + j
        hit = np.flatnonzero(redo == flat)
        if hit.size and sol_redo is not None:
            return placement(sol_redo, int(hit[0]), redo.size)
        hit = np.flatnonzero(keep == flat)
        return placement(sol0, int(hit[0]), keep.size) if hit.size else None
    evals = D.size
    F = F.reshape(D.shape)
    seen = _Seen()
    if n_a == 1:
        pip0 = np.full(4 * m, np.nan)
        pip0[kp] = sol0.pip
        seen.add(dg, np.where(okm, mm, np.nan), pip0)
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
        guess = seen.guess(Dz) if n_a == 1 else None
        Fz, solz = coupled_objective(hand, fingers, Dz, Az, np.full(Dz.size, r), o, cutoff, guess)
        if n_a == 1:
            seen.add(Dz, solz.mcp, solz.pip)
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

"""Exact wrapping of the long fingers around a cylinder (the design note's steps 1-4).

The object is a cylinder of radius ``r`` whose axis passes through ``O_H = (r + t0, y_ref, d)``
with direction ``u = (0, cos a, sin a)`` in the hand frame H. For each finger, from joint k the
next link lies on the tangent, in the plane normal to the axis, to the circle of radius
``r + t_(k+1)`` (object on the link's palmar side, tangent point ahead), lifted back into the
finger's inclined flexion plane along the axis direction. This replaces the paper's eqs 2-6.

Everything is vectorized: ``d``, ``alpha`` and ``r`` broadcast together to any shape ``S``.
:func:`objective_terms` / :func:`objective` are the optimizer's hot path: plain real algebra
(no trigonometry beyond ``cos a``, ``sin a``) with the fingers on the *leading* axis, so numpy's
inner loops run over the long object/point axes. :func:`wrap` returns the full geometry with the
fingers on a trailing axis.

Derivation of the hot path: with ``q`` a joint's projected position relative to the axis
(components along ``e1 = x_H`` and ``e2 = (0, -sin a, cos a)``), ``D = |q|``, ``R = r + t``,
``T = sqrt(D^2 - R^2)``, the link's projected direction ``w = (sin theta, cos theta)`` is ``-q/D``
rotated by ``-asin(R/D)``. The lifted 3-D link ``a (cos phi z_H + sin phi h)`` projects onto
``a lambda w`` with ``lambda = cos a cos rho / |(cos a sin theta, cos rho cos theta +
sin rho sin a sin theta)|``, so ``q_next = q + a lambda w``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Any, NamedTuple

import numpy as np
from grasp_common.hand_model import LONG_FINGERS, HandModel
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: Slack (m) allowed on the joint-clearance checks for round-off.
CLEARANCE_TOL = 1e-12


@dataclass(frozen=True, eq=False)
class ChainParams:
    """The hand's finger chains as flat arrays, for a chosen subset and order of fingers."""

    names: tuple[str, ...]
    mcp: Array  # (F, 3) MCP positions in H
    rho: Array  # (F,)
    cr: Array  # (F,) cos rho
    sr: Array  # (F,) sin rho
    a: Array  # (3,) link lengths
    t: Array  # (4,) thicknesses
    y_ref: float


@lru_cache(maxsize=64)
def _cached(hand: HandModel, names: tuple[str, ...]) -> ChainParams:
    mcp = np.stack([hand.fingers[n].mcp for n in names]) if names else np.zeros((0, 3))
    rho = np.array([hand.fingers[n].rho for n in names], dtype=float)
    return ChainParams(names, mcp, rho, np.cos(rho), np.sin(rho), np.array(hand.a), np.array(hand.t), hand.y_ref)


def chain_params(hand: HandModel, fingers: tuple[str, ...] | list[str] | None = None) -> ChainParams:
    """Arrays of ``hand``'s fingers ``fingers`` (default all four long fingers, canonical order)."""
    names = tuple(LONG_FINGERS if fingers is None else fingers)
    for n in names:
        if n not in hand.fingers:
            raise KeyError(f"unknown finger {n!r}; expected one of {', '.join(LONG_FINGERS)}")
    return _cached(hand, names)


def _finger_axis(p: ChainParams, nd: int) -> tuple[Array, Array, Array, Array, Array]:
    """MCP x, y - y_ref, z and cos/sin rho shaped (F, 1, ..., 1) for ``nd`` trailing dims."""
    sh = (-1,) + (1,) * nd
    return (p.mcp[:, 0].reshape(sh), (p.mcp[:, 1] - p.y_ref).reshape(sh), p.mcp[:, 2].reshape(sh),
            p.cr.reshape(sh), p.sr.reshape(sh))


def _chain(
    p: ChainParams, d: ArrayLike, alpha: ArrayLike, r: ArrayLike, n_links: int, angles: bool
) -> tuple[list[Array], list[Array], BoolArray, tuple[Array, Array, Array, Array, Array, Array]]:
    """Wrap ``n_links`` links (2 or 3) of every finger; fingers on the leading axis.

    Returns the joint distances from the axis ``[D_MCP, D_PIP, D_DIP]`` (the third link only
    yields its angle), the cumulative flexions (if ``angles``), the per-finger feasibility and
    ``(q1, q2, ca, sa, cr, sr)`` at the DIP for the caller's further geometry.
    """
    dd = np.asarray(d, float)
    aa = np.asarray(alpha, float)
    rr = np.asarray(r, float)
    mx, my, mz, cr, sr = _finger_axis(p, max(dd.ndim, aa.ndim, rr.ndim))
    ca = np.cos(aa)
    sa = np.sin(aa)
    t = p.t
    # Projected joint position q = (q1 along e1, q2 along e2) relative to the axis.
    q2 = (mz - dd) * ca - my * sa
    q1 = ((mx - t[0]) - rr) + np.zeros_like(q2)
    cacr = ca * cr
    srsa = sa * sr
    s2 = q1 * q1 + q2 * q2
    D = np.sqrt(s2)
    Ds = [D]
    phis: list[Array] = []
    # each joint clear of its own offset cylinder r + t_k, and the next tangent (to r + t_(k+1)) exists
    ok = D >= rr + (max(t[0], t[1]) - CLEARANCE_TOL)
    q_dip = (q1, q2)
    for k in range(1, n_links + 1):
        R = rr + t[k]
        # Link direction (sin theta, cos theta): -q/D rotated by -asin(R/D), T = sqrt(D^2 - R^2).
        T = np.sqrt(np.maximum(s2 - R * R, 0.0))
        u1 = q1 / s2
        u2 = q2 / s2
        cth = -(u2 * T + u1 * R)
        sth = u2 * R - u1 * T
        A = ca * sth
        Bc = cr * cth + srsa * sth
        if angles:
            phis.append(np.arctan2(A, Bc))
        if k == 3:
            break
        lam = (p.a[k - 1] * cacr) / np.sqrt(A * A + Bc * Bc)
        q1 = q1 + lam * sth
        q2 = q2 + lam * cth
        s2 = q1 * q1 + q2 * q2
        D = np.sqrt(s2)
        Ds.append(D)
        ok &= D >= rr + ((max(t[1], t[2]) if k == 1 else t[2]) - CLEARANCE_TOL)
        q_dip = (q1, q2)
    return Ds, phis, ok, (q_dip[0], q_dip[1], ca, sa, cr, sr)


def objective_terms(p: ChainParams, d: ArrayLike, alpha: ArrayLike, r: ArrayLike) -> tuple[Array, BoolArray]:
    """Summed joint distances per finger and the geometric feasibility (the hot path).

    Parameters
    ----------
    p : ChainParams
    d, alpha, r : array_like
        Axis distance along z_H (m), axis inclination (rad), radius (m); broadcast to shape S.

    Returns
    -------
    per_finger : ndarray, (F,) + S
        ``dist_MCP + dist_PIP + dist_DIP`` of each finger (m); meaningless where infeasible.
    feasible : ndarray of bool, S
        True where every tangent exists and every joint keeps its clearance ``t_k``.
    """
    Ds, _, ok, _ = _chain(p, d, alpha, r, 2, False)
    return (Ds[0] + Ds[1] + Ds[2]) - 3.0 * np.asarray(r, float), np.all(ok, axis=0)


def objective_terms_with_angles(
    p: ChainParams, d: ArrayLike, alpha: ArrayLike, r: ArrayLike
) -> tuple[Array, BoolArray, Array, Array]:
    """As :func:`objective_terms`, plus the MCP and PIP angles (rad), each (F,) + S."""
    Ds, phis, ok, _ = _chain(p, d, alpha, r, 2, True)
    per = (Ds[0] + Ds[1] + Ds[2]) - 3.0 * np.asarray(r, float)
    return per, np.all(ok, axis=0), phis[0], phis[1] - phis[0]


def objective(p: ChainParams, d: ArrayLike, alpha: ArrayLike, r: ArrayLike) -> Array:
    """The objective f: joint distances to the surface summed over ``p``'s fingers (m).

    Returns ``+inf`` where the geometry is infeasible (a tangent does not exist or a joint is
    inside its offset cylinder ``r + t_k``). Shape: the broadcast shape of the inputs.
    """
    per, ok = objective_terms(p, d, alpha, r)
    return np.where(ok, per.sum(axis=0), np.inf)


@dataclass(frozen=True, eq=False)
class Wrap:
    """Full wrapped-chain geometry; shapes S + (F, ...) with F the fingers of the ChainParams.

    Attributes
    ----------
    phi : ndarray, S + (F, 3)
        Cumulative in-plane flexions of the proximal, middle and distal links with every link
        tangent (the distal one gives the geometric DIP), rad.
    D : ndarray, S + (F, 4)
        Distances of MCP, PIP, DIP and TIP from the axis (the TIP along the commanded distal
        link, DIP = PIP), m.
    points : ndarray, S + (F, 4, 3)
        MCP, PIP, DIP and commanded TIP positions in H.
    mcp, pip, dip_geometric : ndarray, S + (F,)
        Joint angles: MCP = phi1, PIP = phi2 - phi1, geometric DIP = phi3 - phi2.
    tip_clearance : ndarray, S + (F,)
        Commanded tip's distance from the axis minus ``r + t3`` (negative = penetration).
    tip_geometric : ndarray, S + (F, 3)
        The tip with the distal link tangent to ``r + t3`` (NaN if that tangent does not exist).
    feasible : ndarray of bool, S
    """

    phi: Array
    D: Array
    points: Array
    mcp: Array
    pip: Array
    dip_geometric: Array
    tip_clearance: Array
    tip_geometric: Array
    feasible: BoolArray


def wrap(p: ChainParams, d: ArrayLike, alpha: ArrayLike, r: ArrayLike) -> Wrap:
    """The complete wrapped geometry (angles, points, distances, clearances) at ``(d, alpha)``.

    ``d``, ``alpha``, ``r`` broadcast to shape S; the result has the fingers on a trailing axis.
    """
    d_, a_, r_ = np.broadcast_arrays(np.asarray(d, float), np.asarray(alpha, float), np.asarray(r, float))
    Ds, phis, ok, (q1, q2, ca, sa, cr, sr) = _chain(p, d_, a_, r_, 3, True)
    t = p.t
    mcp = phis[0]
    pip = phis[1] - phis[0]
    # The third tangent (to r + t3) gives the geometric DIP; it needs D_DIP >= r + t3.
    phi3 = np.where(Ds[2] >= r_ + (t[3] - CLEARANCE_TOL), phis[2], np.nan)
    # The commanded distal link (DIP = PIP) projects onto a3 (cos c ca - sin c sr sa, sin c cr).
    c3 = mcp + 2.0 * pip
    cc, sc = np.cos(c3), np.sin(c3)
    tip1 = q1 + p.a[2] * sc * cr
    tip2 = q2 + p.a[2] * (cc * ca - sc * sr * sa)
    D_tip = np.sqrt(tip1 * tip1 + tip2 * tip2)
    nd = d_.ndim
    order = tuple(range(1, nd + 1)) + (0, nd + 1)  # (F,) + S + (k,) -> S + (F, k)
    Dall = np.stack(Ds + [D_tip], -1).transpose(order)  # S + (F, 4)
    phi = np.stack([phis[0], phis[1], phi3], -1).transpose(order)  # S + (F, 3)
    mcp_s = phi[..., 0]
    pip_s = phi[..., 1] - phi[..., 0]
    dip_g = phi[..., 2] - phi[..., 1]
    tip_clear = Dall[..., 3] - (r_[..., None] + t[3])
    # Joint points in H by forward kinematics in each finger's plane.
    cum = np.stack([mcp_s, mcp_s + pip_s, mcp_s + 2.0 * pip_s], -1)  # S + (F, 3)
    h = np.stack([p.cr, p.sr, np.zeros_like(p.cr)], -1)[:, None, :]  # (F, 1, 3)
    zh = np.array([0.0, 0.0, 1.0])
    steps = p.a[:, None] * (np.cos(cum)[..., None] * zh + np.sin(cum)[..., None] * h)
    base = np.broadcast_to(p.mcp[:, None, :], mcp_s.shape + (1, 3))
    points = np.cumsum(np.concatenate([base, steps], -2), -2)  # S + (F, 4, 3)
    ph = phi[..., 2:3]
    tip_g = points[..., 2, :] + p.a[2] * (np.cos(ph) * zh + np.sin(ph) * h[:, 0, :])
    feasible = np.all(ok, axis=0)
    return Wrap(phi, Dall, points, mcp_s, pip_s, dip_g, tip_clear, tip_g, feasible)


# -- one object, few numpy calls: the single-plan hot path ------------------------------------
# A single plan evaluates f at a grid and at a few stencils of one object: a few dozen points, so
# each numpy call costs its fixed overhead (~0.3 us), not its arithmetic. The kernel below
# therefore uses as few calls as possible: the projected joint is the complex number
# q = q1 + i q2, the (unnormalized) tangent direction of the next link is W = q (T + i R)
# (-W / |q|^2 is the hot path's (sin theta, cos theta) as a complex number), the lift-back factor
# comes from |alpha W + beta conj(W)| with per-finger complex constants, and the next joint is
# q - (2 a cos(a) cos(rho) / |alpha W + beta conj(W)|) W. Same geometry as :func:`objective_terms`,
# equal to it within a few units in the last place.


@dataclass(frozen=True, eq=False)
class PointKernel:
    """Per-(hand, finger set) constants of the single-object kernel (see :func:`point_kernel`).

    Attributes
    ----------
    p : ChainParams
    mx0, my, mz, cr, sr : tuple of float
        Per finger: MCP x minus t0, MCP y minus y_ref, MCP z, cos rho, sin rho.
    always_feasible : bool
        Every point of every object is feasible for this hand (each joint clears its cylinder by
        construction: ``t0 >= t1 >= t2`` relative to the MCP x offsets), so the kernel skips the
        clearance tests; :func:`objective_terms` then finds every point feasible too.
    no_clamp : bool
        Moreover every joint lies well outside the next tangent's circle (``t0 > t1 > t2`` by more
        than 1 um), so ``D^2 - R^2 > 0`` and the kernel needs no ``max(., 0)`` before the root.
    """

    p: ChainParams
    mx0: tuple[float, ...]
    my: tuple[float, ...]
    mz: tuple[float, ...]
    cr: tuple[float, ...]
    sr: tuple[float, ...]
    mz_col: Array  # (F, 1)
    my_col: Array
    cr_col: Array
    sr_col: Array
    mx0_col: Array
    a1cr2: Array  # (F, 1): 2 a1 cos rho
    a2cr2: Array
    always_feasible: bool
    no_clamp: bool
    rows: tuple[tuple[float, float, float, float, float], ...]  # per finger (mx0, my, mz, cr, sr)
    t: tuple[float, ...]  # thicknesses t0..t3
    two_a: tuple[float, float]  # 2 a1, 2 a2


@lru_cache(maxsize=64)
def _point_kernel(p: ChainParams) -> PointKernel:
    t = [float(v) for v in p.t]
    mx0 = tuple(float(v) - t[0] for v in p.mcp[:, 0])
    my = tuple(float(v) - p.y_ref for v in p.mcp[:, 1])
    mz = tuple(float(v) for v in p.mcp[:, 2])
    cr = tuple(float(v) for v in p.cr)
    sr = tuple(float(v) for v in p.sr)

    def col(v: tuple[float, ...] | Array) -> Array:
        c = np.array(v, dtype=float).reshape(-1, 1)
        c.setflags(write=False)
        return c

    # |q1| = r + t0 - (MCP x) >= r + max(t0, t1) at the MCP; a joint on a tangent to r + t_k lies
    # at least r + t_k from the axis, so t1 >= t2 clears the PIP and the DIP.
    feasible = bool(len(mx0) > 0 and all(-m >= max(t[0], t[1]) for m in mx0) and t[1] >= t[2])
    no_clamp = feasible and min(-m for m in mx0) - t[1] > 1e-6 and t[1] - t[2] > 1e-6
    return PointKernel(
        p, mx0, my, mz, cr, sr, col(mz), col(my), col(cr), col(sr), col(mx0),
        col(2.0 * float(p.a[0]) * p.cr), col(2.0 * float(p.a[1]) * p.cr), feasible, no_clamp,
        tuple(zip(mx0, my, mz, cr, sr, strict=True)), tuple(t), (2.0 * float(p.a[0]), 2.0 * float(p.a[1])),
    )


def point_kernel(hand: HandModel, fingers: tuple[str, ...]) -> PointKernel:
    """The single-object kernel's constants for ``hand``'s ``fingers`` (cached)."""
    return _point_kernel(chain_params(hand, fingers))


def _kernel_core(
    K: PointKernel, q: NDArray[Any], al: NDArray[Any], be: NDArray[Any], ac1: Array, ac2: Array, r: float
) -> Array:
    """f (shape (m,)) from the projected MCPs ``q`` (F, m) and the lift-back constants.

    ``al``, ``be``: ``cos a + cos rho + i sin a sin rho`` and ``cos a - cos rho + i sin a sin rho``;
    ``ac1``, ``ac2``: ``2 a_k cos a cos rho`` (real or complex; all broadcast against (F, m)).
    """
    t = K.p.t
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):  # a joint on the axis: nan, infeasible
        D, q = _kernel_step(K, q, r + t[1], al, be, ac1)
        D1, q = _kernel_step(K, q, r + t[2], al, be, ac2)
        D2 = np.abs(q)
        f: Array = np.add.reduce(((D + D1) + D2) - np.array(3.0 * r), 0)
    if not K.always_feasible:
        ok = D >= r + (max(t[0], t[1]) - CLEARANCE_TOL)
        ok &= D1 >= r + (max(t[1], t[2]) - CLEARANCE_TOL)
        ok &= D2 >= r + (t[2] - CLEARANCE_TOL)
        ok = np.logical_and.reduce(ok, 0)
        if not ok.all():
            f[~ok] = np.inf
    return f


_ZERO = np.array(0.0)


def _kernel_step(
    K: PointKernel, q: NDArray[Any], R: float, al: NDArray[Any], be: NDArray[Any], ac: Array
) -> tuple[Array, NDArray[Any]]:
    """One link of :func:`_kernel_core`: the joint's distance from the axis and the next joint."""
    D: Array = np.abs(q)
    if K.no_clamp:
        T = np.sqrt(D * D - np.array(R * R))
    else:
        T = np.sqrt(np.maximum(D * D - np.array(R * R), _ZERO))
    W = q * (T + np.array(1j * R))
    return D, q - (ac / np.abs(al * W + be * W.conjugate())) * W


_Finger = tuple[float, float, float, float, float, float, float]


def _fingers_at(K: PointKernel, ca: float, sa: float, r: float) -> list[_Finger]:
    """Per finger: the MCP's projection at d = 0, ``q1`` and ``z cos a - y sin a``, then ``2 cos a``,
    ``2 cos rho``, ``2 sin a sin rho``, ``2 a1 cos a cos rho`` and ``2 a2 cos a cos rho`` (see
    :func:`_python_values`)."""
    a1, a2, ca2 = K.two_a[0] * ca, K.two_a[1] * ca, 2.0 * ca
    return [(m0 - r, z * ca - y * sa, ca2, 2.0 * c, 2.0 * sa * s, a1 * c, a2 * c) for m0, y, z, c, s in K.rows]


def _complex_columns(K: PointKernel, ca: float, sa: float, r: float) -> tuple[NDArray[Any], ...]:
    """:func:`_kernel_core`'s per-finger constants at one alpha, as (F, 1) columns: the MCP's
    projection ``q1 + i (z cos a - y sin a)`` at d = 0, ``alpha``, ``beta`` and ``2 a_k cos a cos rho``."""
    a1, a2 = K.two_a[0] * ca, K.two_a[1] * ca
    rows = [(complex(m0 - r, z * ca - y * sa), complex(ca + c, sa * s), complex(ca - c, sa * s), a1 * c, a2 * c)
            for m0, y, z, c, s in K.rows]
    return tuple(np.array(rows, dtype=complex).T[:, :, None])


_RadiusTerms = tuple[float, float, float, float, float, bool, float, float, float]


def _radius_terms(K: PointKernel, r: float) -> _RadiusTerms:
    """:func:`_python_values`' constants of one radius: the tangent circles' radii R1, R2 and their
    squares, 3 r, whether to test the clearances and the three clearance thresholds."""
    t0, t1, t2, _ = K.t
    R1, R2 = r + t1, r + t2
    return (R1, R2, R1 * R1, R2 * R2, 3.0 * r, not K.always_feasible, r + (max(t0, t1) - CLEARANCE_TOL),
            r + (max(t1, t2) - CLEARANCE_TOL), r + (t2 - CLEARANCE_TOL))


def _python_values(terms: _RadiusTerms, fingers: list[_Finger], ca: float, ds: list[float]) -> list[float]:
    """:func:`_kernel_core` in Python floats, one point at a time (for a few points); ``terms`` from
    :func:`_radius_terms`, ``fingers`` from :func:`_fingers_at`.

    The same steps in real arithmetic: with the projected joint ``q = (q1, q2)``, ``T`` its tangent
    length to the circle of radius R and ``W = q (T + i R)``, the next joint is ``q - lam W`` with
    ``lam = 2 a cos a cos rho / |(2 cos a Re W, 2 cos rho Im W + 2 sin a sin rho Re W)|``
    (``|alpha W + beta conj(W)|`` of the complex kernel).
    """
    R1, R2, RR1, RR2, r3, check, th0, th1, th2 = terms
    sqrt, hypot = math.sqrt, math.hypot
    out = []
    for d in ds:
        dc = d * ca
        tot = 0.0
        ok = True
        try:
            for q1, q2, ca2, cr2, ss2, ac1, ac2 in fingers:
                q2 -= dc
                s0 = q1 * q1 + q2 * q2
                T = s0 - RR1
                T = sqrt(T) if T > 0.0 else 0.0
                w1, w2 = q1 * T - q2 * R1, q1 * R1 + q2 * T
                lam = ac1 / hypot(ca2 * w1, cr2 * w2 + ss2 * w1)
                q1, q2 = q1 - lam * w1, q2 - lam * w2
                s1 = q1 * q1 + q2 * q2
                T = s1 - RR2
                T = sqrt(T) if T > 0.0 else 0.0
                w1, w2 = q1 * T - q2 * R2, q1 * R2 + q2 * T
                lam = ac2 / hypot(ca2 * w1, cr2 * w2 + ss2 * w1)
                D0, D1, D2 = sqrt(s0), sqrt(s1), hypot(q1 - lam * w1, q2 - lam * w2)
                tot += ((D0 + D1) + D2) - r3
                if check and not (D0 >= th0 and D1 >= th1 and D2 >= th2):
                    ok = False
        except ZeroDivisionError:  # a joint on the axis: numpy's nan, infeasible
            ok = False
        out.append(tot if ok else math.inf)
    return out


class FixedAlphaObjective:
    """``f(d)`` of one object at a fixed alpha (radius r), ``+inf`` where infeasible.

    Equals :func:`objective` within a few units in the last place. :meth:`values` evaluates many
    points with numpy, calling the object evaluates a short list of points in Python.
    """

    __slots__ = ("_K", "_r", "_ca", "_sa", "_fingers", "_terms")

    def __init__(self, K: PointKernel, alpha: float, r: float) -> None:
        self._ca, self._sa = math.cos(alpha), math.sin(alpha)
        self._K, self._r = K, r
        self._fingers = _fingers_at(K, self._ca, self._sa, r)
        self._terms = _radius_terms(K, r)

    def values(self, d: Array) -> Array:
        """f at the d values of a complex array (imaginary parts zero), shape (m,)."""
        base, al, be, ac1, ac2 = _complex_columns(self._K, self._ca, self._sa, self._r)
        return _kernel_core(self._K, base - d * np.array(1j * self._ca), al, be, ac1, ac2, self._r)

    def __call__(self, d: list[float]) -> list[float]:
        return _python_values(self._terms, self._fingers, self._ca, d)


class FreeAlphaObjective:
    """``f(d, alpha)`` of one object (radius r), ``+inf`` where infeasible.

    :meth:`grid` evaluates a grid whose radius-independent terms (:func:`grid_terms`) are cached;
    calling the object evaluates a short list of points in Python.
    """

    __slots__ = ("_K", "_r", "_q1", "_terms")

    def __init__(self, K: PointKernel, r: float) -> None:
        self._K, self._r = K, r
        self._q1 = (K.mx0_col - r).astype(complex)
        self._terms = _radius_terms(K, r)

    def __call__(self, d: list[float], alpha: list[float]) -> list[float]:
        out = [0.0] * len(d)
        groups: dict[float, list[int]] = {}
        for j, a in enumerate(alpha):
            groups.setdefault(a, []).append(j)
        for a, js in groups.items():
            ca = math.cos(a)
            vals = _python_values(self._terms, _fingers_at(self._K, ca, math.sin(a), self._r), ca, [d[j] for j in js])
            for j, v in zip(js, vals, strict=True):
                out[j] = v
        return out

    def grid(self, terms: GridTerms) -> Array:
        """f at the points of ``terms`` (from :func:`grid_terms`), shape (m,)."""
        return _kernel_core(self._K, terms[0] + self._q1, *terms[1:], self._r)


GridTerms = tuple[NDArray[Any], NDArray[Any], NDArray[Any], Array, Array]  # three complex, two real


def grid_terms(K: PointKernel, d: Array, alpha: Array) -> GridTerms:
    """The radius-independent terms of :class:`FreeAlphaObjective` at the points ``(d[j], alpha[j])``.

    The caller computes them once per grid; :meth:`FreeAlphaObjective.grid` adds the radius.
    """
    ca, sa = np.cos(alpha), np.sin(alpha)
    ssr = sa * K.sr_col  # (F, m)
    return (1j * ((K.mz_col - d) * ca - K.my_col * sa), (ca + K.cr_col) + 1j * ssr, (ca - K.cr_col) + 1j * ssr,
            K.a1cr2 * ca, K.a2cr2 * ca)


class PointWrap(NamedTuple):
    """:func:`wrap` at one point, as Python floats; per finger of the ChainParams (lists of F).

    ``D`` is [MCP, PIP, DIP, TIP] distances from the axis, ``points`` the MCP, PIP, DIP and
    commanded TIP as an (F, 4, 3) array, ``tip_geometric`` an [x, y, z] list (nan if it does not exist).
    """

    mcp: list[float]
    pip: list[float]
    dip_geometric: list[float]
    tip_clearance: list[float]
    D: list[list[float]]
    points: Array
    tip_geometric: list[list[float]]
    feasible: bool


@lru_cache(maxsize=64)
def _scalar_params(p: ChainParams) -> tuple[tuple[tuple[float, ...], ...], tuple[float, ...], tuple[float, ...]]:
    """Per finger MCP x, y, z, y - y_ref, x - t0, cos rho, sin rho; the thicknesses; the link lengths."""
    t0 = float(p.t[0])
    fingers = tuple((float(m[0]), float(m[1]), float(m[2]), float(m[1]) - p.y_ref, float(m[0]) - t0, float(c), float(s))
                    for m, c, s in zip(p.mcp, p.cr, p.sr, strict=True))
    return fingers, tuple(float(v) for v in p.t), tuple(float(v) for v in p.a)


def wrap_point(p: ChainParams, d: float, alpha: float, r: float) -> PointWrap:
    """:func:`wrap` at one ``(d, alpha, r)`` in Python floats: the same steps (equal within a few
    units in the last place), without numpy's per-call overhead."""
    fingers, t, a = _scalar_params(p)
    t0, t1, t2, t3 = t
    a1, a2, a3 = a
    ca, sa = math.cos(alpha), math.sin(alpha)
    sqrt, cos, sin, atan2 = math.sqrt, math.cos, math.sin, math.atan2
    th0, th1 = r + (max(t0, t1) - CLEARANCE_TOL), r + (max(t1, t2) - CLEARANCE_TOL)
    th2, th3 = r + (t2 - CLEARANCE_TOL), r + (t3 - CLEARANCE_TOL)
    R3 = r + t3
    # MCP -> PIP -> DIP (the steps of _chain), then the distal link's tangent (geometric DIP):
    # circle radius, link length (0: no next joint) and link length times cos a.
    links = ((r + t1, a1, a1 * ca), (r + t2, a2, a2 * ca), (R3, 0.0, 0.0))
    q1_0 = -r  # (mx - t0) - r, per finger below
    out_mcp, out_pip, out_dip, out_clear, out_D, out_tip = [], [], [], [], [], []
    out_pts: list[float] = []  # (F, 4, 3) flattened
    feasible = True
    for mx, my, mz, myr, mx0, cr, sr in fingers:
        q2 = (mz - d) * ca - myr * sa
        q1 = mx0 + q1_0
        srsa = sa * sr
        Ds, phis = [], []
        for R, length, aca in links:
            # From the joint at (q1, q2) of the projected plane: its distance from the axis, the angle
            # of the link tangent to the circle of radius R, and the next joint.
            s2 = q1 * q1 + q2 * q2
            T = s2 - R * R
            T = sqrt(0.0 if T < 0.0 else T)
            u1, u2 = q1 / s2, q2 / s2
            cth = -(u2 * T + u1 * R)
            sth = u2 * R - u1 * T
            A = ca * sth
            Bc = cr * cth + srsa * sth
            Ds.append(sqrt(s2))
            phis.append(atan2(A, Bc))
            if length:
                lam = (aca * cr) / sqrt(A * A + Bc * Bc)
                q1, q2 = q1 + lam * sth, q2 + lam * cth
        D0, D1, D2 = Ds
        phi1, phi2, phi3 = phis
        if D2 < th3:
            phi3 = math.nan
        feasible = feasible and D0 >= th0 and D1 >= th1 and D2 >= th2
        mcp = phi1
        pip = phi2 - phi1
        c3 = mcp + 2.0 * pip
        cc, sc = cos(c3), sin(c3)
        tip1 = q1 + a3 * sc * cr
        tip2 = q2 + a3 * (cc * ca - sc * sr * sa)
        Ds.append(sqrt(tip1 * tip1 + tip2 * tip2))
        # Joint points by forward kinematics in the finger's plane (the commanded distal link at c3).
        s_, c_ = sin(mcp), cos(mcp)
        x1, y1, z1 = mx + a1 * (s_ * cr), my + a1 * (s_ * sr), mz + a1 * c_
        s_, c_ = sin(mcp + pip), cos(mcp + pip)
        x2, y2, z2 = x1 + a2 * (s_ * cr), y1 + a2 * (s_ * sr), z1 + a2 * c_
        out_pts += (mx, my, mz, x1, y1, z1, x2, y2, z2, x2 + a3 * (sc * cr), y2 + a3 * (sc * sr), z2 + a3 * cc)
        s_, c_ = sin(phi3), cos(phi3)
        out_tip.append([x2 + a3 * (s_ * cr), y2 + a3 * (s_ * sr), z2 + a3 * c_])
        out_mcp.append(mcp)
        out_pip.append(pip)
        out_dip.append(phi3 - phi2)
        out_clear.append(Ds[3] - R3)
        out_D.append(Ds)
    points = np.array(out_pts).reshape(len(fingers), 4, 3)
    return PointWrap(out_mcp, out_pip, out_dip, out_clear, out_D, points, out_tip, feasible)

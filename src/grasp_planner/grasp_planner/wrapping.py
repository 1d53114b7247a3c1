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

from dataclasses import dataclass
from functools import lru_cache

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

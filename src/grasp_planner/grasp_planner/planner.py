"""High-level grasp planning: object pose in the world -> CMC pose and joint angles.

:func:`plan_grasp` plans one cylinder, :func:`plan_batch` many at once (vectorized; the single
call is the batch of one, so both give identical numbers). Conventions (design note):

- The object is given by its centre ``O_W`` (the axis point at the reference finger's closing
  height), its axis direction (either sign) and radius, in the world frame W (MIT-Manus base).
- The hand frame's nominal orientation is the hand model's ``R_WH``. The axis in H,
  ``u_H = R_WH^T axis``, must lie in the palm plane (no x_H component beyond
  ``axis_plane_tolerance``); its inclination there is the object's alpha
  ``atan2(u_z, u_y)`` (sign of the axis folded so that ``u_y >= 0``).
- ``alpha_mode="fixed"``: alpha is the object's alpha (the MIT-Manus cannot rotate the hand); it
  must lie inside ``alpha_bounds``. ``"free"``: alpha is optimized inside ``alpha_bounds`` and the
  returned orientation is ``R_WH @ Rx(alpha_object - alpha)`` (the hand rotated about x_H).
- ``CMC_W = O_W - R @ (r + t0, y_ref, d)``; joint points in W are ``CMC_W + R @ p_H``.
- Joint angles: MCP = phi1, PIP = phi2 - phi1, commanded DIP = PIP, abduction 0, thumb at its
  fixed posture. Limits are reported (``limit_violations``), never clipped; with
  ``enforce_limits`` the optimization is constrained to them and the plan says so.
- A radius above :func:`max_radius` is rejected: no placement lets the reference finger, its
  links tangent, reach past the object's mid-plane (through the axis, parallel to the palm), so
  the fingers cannot enclose the object (about 72 mm for the DLR-HIT-Hand II).
- ``R_WH`` is a proper rotation whose columns are x_H, y_H, z_H in W (the design note's text and
  reference numbers; the note prints that matrix transposed).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any, TypeVar

import numpy as np
from grasp_common.geometry import quat_from_matrix, rotation_x
from grasp_common.hand_model import JOINT_NAMES, JOINTS, LONG_FINGERS, HandModel, load_hand
from grasp_common.text import quote
from numpy.typing import ArrayLike, NDArray

from grasp_planner.coupled import minimize_coupled, solve_fingers
from grasp_planner.errors import (
    AlphaBoundsError,
    AxisOrientationError,
    InputShapeError,
    InvalidRadiusError,
    NoGraspError,
    NonFiniteInputError,
    PlanningError,
    ZeroAxisError,
)
from grasp_planner.objective import Objective, check_fingers
from grasp_planner.optimizer import (
    Minimum,
    SolverOptions,
    grid_1d,
    grid_2d,
    minimize_1d,
    minimize_1d_one,
    minimize_2d,
    minimize_2d_one,
    minimize_nelder_mead,
)
from grasp_planner.settings import ALPHA_MODES, FORMULATIONS, PlannerConfig, default_planner_config, file_version
from grasp_planner.wrapping import (
    ChainParams,
    FixedAlphaObjective,
    FreeAlphaObjective,
    GridTerms,
    PointKernel,
    chain_params,
    grid_terms,
    point_kernel,
    wrap,
    wrap_point,
)

Array = NDArray[np.float64]

_ZERO_AXIS = 1e-9  # norm below which an axis direction counts as zero (numerical, not tunable)


@dataclass(frozen=True)
class FingerPlan:
    """Planned geometry of one long finger (angles rad, lengths m).

    ``points_hand`` / ``points_world`` are MCP, PIP, DIP and the commanded TIP, (4, 3).
    """

    name: str
    abd: float
    mcp: float
    pip: float
    dip: float
    dip_geometric: float
    tip_clearance: float
    dist_mcp: float
    dist_pip: float
    dist_dip: float
    points_hand: Array
    points_world: Array
    in_objective: bool


@dataclass(frozen=True)
class GraspPlan:
    """A planned cylindrical power grasp (see module docstring for the conventions).

    Attributes
    ----------
    d : float
        Distance along z_H from the CMC to the object axis (m), the paper's CMC "y".
    alpha : float
        Axis inclination in the palm plane used by the plan (rad).
    objective : float
        f at the optimum (m).
    palm_offset : float
        ``r + t0``: palm plane to object axis (m).
    cmc_world : ndarray, (3,)
    R_WH : ndarray, (3, 3)
        The hand's orientation in W for this plan.
    orientation_xyzw : ndarray, (4,)
    joints : dict[str, float]
        All 20 joint angles by name (rad), DIP = PIP.
    fingers : dict[str, FingerPlan]
        The four long fingers.
    limit_violations : list[str]
        Joints outside their limits (never clipped).
    limits_enforced : bool
        Whether the optimization was constrained to the joint limits.
    warnings : list[str]
    iterations, evaluations : int
        Optimizer iterations and objective evaluations (points).
    solve_time : float
        Wall time of the planning call (s).
    """

    d: float
    alpha: float
    objective: float
    palm_offset: float
    cmc_world: Array
    R_WH: Array
    orientation_xyzw: Array
    joints: dict[str, float]
    fingers: dict[str, FingerPlan]
    limit_violations: list[str]
    limits_enforced: bool
    warnings: list[str]
    iterations: int
    evaluations: int
    solve_time: float
    radius: float = 0.0
    center_world: Array = field(default_factory=lambda: np.zeros(3))
    axis_world: Array = field(default_factory=lambda: np.zeros(3))
    alpha_object: float = 0.0
    alpha_mode: str = "fixed"
    objective_fingers: tuple[str, ...] = ()
    formulation: str = "paper"

    def joint_positions(self, names: tuple[str, ...] = JOINT_NAMES) -> list[float]:
        """Joint angles in the order of ``names`` (default all 20, finger-major)."""
        return [self.joints[n] for n in names]


@dataclass(frozen=True)
class _BatchAux:
    """What :meth:`BatchPlan.warnings_of` needs besides the result arrays."""

    lo: Array
    hi: Array
    alpha_bounds: tuple[float, float]
    d_range: tuple[float, float]
    reach: Array
    reference_finger: str


@dataclass(frozen=True)
class BatchPlan:
    """Plans of N objects as arrays (fingers in the order index, middle, ring, little).

    ``ok[i]`` is False when object i has no valid grasp; ``messages[i]`` says why (empty when
    ok) and ``errors[i]`` holds the exception :func:`plan_grasp` would raise. Arrays of a failed
    object hold NaN. ``joints`` is (N, 20) in :data:`JOINT_NAMES` order; ``limit_violation`` is
    the matching boolean mask.
    """

    ok: NDArray[np.bool_]
    messages: list[str]
    errors: list[PlanningError | None]
    d: Array
    alpha: Array
    alpha_object: Array
    objective: Array
    palm_offset: Array
    radius: Array
    center_world: Array
    axis_world: Array
    cmc_world: Array
    R_WH: Array
    orientation_xyzw: Array
    joints: Array
    limit_violation: NDArray[np.bool_]
    mcp: Array
    pip: Array
    dip_geometric: Array
    tip_clearance: Array
    dist: Array
    points_hand: Array
    points_world: Array
    iterations: NDArray[np.int64]
    evaluations: NDArray[np.int64]
    solve_time: float
    limits_enforced: bool
    alpha_mode: str
    objective_fingers: tuple[str, ...]
    aux: _BatchAux

    def __len__(self) -> int:
        return int(self.ok.shape[0])

    @property
    def warnings(self) -> list[list[str]]:
        """Every object's warnings (see :meth:`warnings_of`)."""
        return [self.warnings_of(i) for i in range(len(self))]

    def warnings_of(self, i: int) -> list[str]:
        """Object i's warnings: fingertip penetration, limit violations, alpha on its bound or the
        hand rotated (alpha free), a grasp that does not enclose the object, d on its search edge.
        """
        if not self.ok[i]:
            return []
        x = self.aux
        return _warnings(self.tip_clearance[i].tolist(), np.nonzero(self.limit_violation[i])[0].tolist(),
                         self.joints[i].tolist(), x.lo.tolist(), x.hi.tolist(), self.alpha_mode, float(self.alpha[i]),
                         float(self.alpha_object[i]), x.alpha_bounds, float(x.reach[i]), x.reference_finger,
                         float(self.d[i]), x.d_range)

    def plan(self, i: int) -> GraspPlan:
        """Object i's plan as a :class:`GraspPlan` (raises its error if it has none)."""
        err = self.errors[i]
        if err is not None:
            raise err
        return _assemble(
            d=float(self.d[i]), alpha=float(self.alpha[i]), objective=float(self.objective[i]),
            palm_offset=float(self.palm_offset[i]), cmc_world=self.cmc_world[i].copy(), R_WH=self.R_WH[i].copy(),
            orientation_xyzw=self.orientation_xyzw[i].copy(), joints=self.joints[i].tolist(),
            violated=np.nonzero(self.limit_violation[i])[0].tolist(), mcp=self.mcp[i].tolist(), pip=self.pip[i].tolist(),
            dip_geometric=self.dip_geometric[i].tolist(), tip_clearance=self.tip_clearance[i].tolist(),
            dist=self.dist[i].tolist(), points_hand=self.points_hand[i].copy(), points_world=self.points_world[i].copy(),
            limits_enforced=self.limits_enforced, warnings=self.warnings_of(i), iterations=int(self.iterations[i]),
            evaluations=int(self.evaluations[i]), solve_time=self.solve_time, radius=float(self.radius[i]),
            center_world=self.center_world[i].copy(), axis_world=self.axis_world[i].copy(),
            alpha_object=float(self.alpha_object[i]), alpha_mode=self.alpha_mode, objective_fingers=self.objective_fingers,
        )


def _warnings(
    tip_clearance: list[float], violated: list[int], joints: list[float], lo: Sequence[float], hi: Sequence[float],
    alpha_mode: str,
    alpha: float, alpha_object: float, alpha_bounds: tuple[float, float], reach: float, reference_finger: str,
    d: float, d_range: tuple[float, float],
) -> list[str]:
    """A plan's warnings (see :meth:`BatchPlan.warnings_of`); ``violated`` lists joint indices."""
    wl: list[str] = []
    pen = [k for k, c in enumerate(tip_clearance) if c < 0.0]
    if pen:
        wl.append(
            "with DIP = PIP the fingertips would penetrate the object ("
            + ", ".join(f"{LONG_FINGERS[k]} {-tip_clearance[k] * 1000:.1f} mm" for k in pen)
            + "); the real fingers stop at contact"
        )
    for j in violated:
        v = joints[j]
        side = f"< {math.degrees(lo[j]):.1f}" if v < lo[j] else f"> {math.degrees(hi[j]):.1f}"
        wl.append(f"{JOINT_NAMES[j]} = {math.degrees(v):.1f} deg {side} deg: outside its limits (not clipped)")
    if alpha_mode == "free":
        if alpha <= alpha_bounds[0] + 1e-9 or alpha >= alpha_bounds[1] - 1e-9:
            wl.append(f"the optimal alpha lies on its bound ({math.degrees(alpha):.2f} deg)")
        if abs(alpha - alpha_object) > 1e-9:
            wl.append(
                f"alpha free: the hand is rotated by {math.degrees(alpha_object - alpha):.2f} deg about x_H "
                "relative to its mounting (an arm with a wrist is needed)"
            )
    if reach < 0.0:
        wl.append(
            f"at this placement the {reference_finger} finger does not reach past the object's mid-plane "
            f"({-reach * 1000:.1f} mm short): the fingers do not enclose the object"
        )
    if d - d_range[0] < 1e-6 or d_range[1] - d < 1e-6:
        wl.append("the optimum lies on the edge of the searched d interval")
    return wl


def _assemble(
    *, d: float, alpha: float, objective: float, palm_offset: float, cmc_world: Array, R_WH: Array,
    orientation_xyzw: Array, joints: list[float], violated: list[int], mcp: list[float], pip: list[float],
    dip_geometric: list[float], tip_clearance: list[float], dist: list[list[float]], points_hand: Array,
    points_world: Array, limits_enforced: bool, warnings: list[str], iterations: int, evaluations: int,
    solve_time: float, radius: float, center_world: Array, axis_world: Array, alpha_object: float, alpha_mode: str,
    objective_fingers: tuple[str, ...], formulation: str = "paper",
) -> GraspPlan:
    """A :class:`GraspPlan` from one object's numbers (per-finger lists in LONG_FINGERS order, ``violated``
    the indices of the joints outside their limits; the arrays become the plan's own: pass copies)."""
    fingers = {}
    for k, name in enumerate(LONG_FINGERS):
        dk = dist[k]
        fingers[name] = _new(FingerPlan, {
            "name": name, "abd": 0.0, "mcp": mcp[k], "pip": pip[k], "dip": pip[k], "dip_geometric": dip_geometric[k],
            "tip_clearance": tip_clearance[k], "dist_mcp": dk[0], "dist_pip": dk[1], "dist_dip": dk[2],
            "points_hand": points_hand[k], "points_world": points_world[k], "in_objective": name in objective_fingers,
        })
    return _new(GraspPlan, {
        "d": d, "alpha": alpha, "objective": objective, "palm_offset": palm_offset, "cmc_world": cmc_world, "R_WH": R_WH,
        "orientation_xyzw": orientation_xyzw, "joints": dict(zip(JOINT_NAMES, joints, strict=True)), "fingers": fingers,
        "limit_violations": [JOINT_NAMES[j] for j in violated],
        "limits_enforced": limits_enforced, "warnings": warnings, "iterations": iterations, "evaluations": evaluations,
        "solve_time": solve_time, "radius": radius, "center_world": center_world, "axis_world": axis_world,
        "alpha_object": alpha_object, "alpha_mode": alpha_mode, "objective_fingers": objective_fingers,
        "formulation": formulation,
    })


_T = TypeVar("_T")


def _new(cls: type[_T], values: dict[str, Any]) -> _T:
    """``cls(**values)`` for the plain frozen dataclasses FingerPlan and GraspPlan, ~6x faster:
    their generated ``__init__`` only stores each field (via ``object.__setattr__``), so the
    instance's ``__dict__`` is filled directly. ``values`` must name every field (checked by
    test_grasp_planner_api.py::test_plans_built_field_by_field_have_every_field)."""
    obj = object.__new__(cls)
    obj.__dict__.update(values)
    return obj


# -- input checks -----------------------------------------------------------------------------
def _vectors(value: ArrayLike, what: str) -> Array:
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise InputShapeError(f"{what} must be numbers (x, y, z) in metres, got {value!r}") from None
    if a.ndim == 1:
        a = a[None, :]
    if a.ndim != 2 or a.shape[1] != 3:
        raise InputShapeError(f"{what} must be a 3-vector (or an N x 3 array, one per object), got shape {np.shape(value)}")
    return a


def _where(i: int, n: int) -> str:
    return "" if n == 1 else f" (object {i})"


def _check_inputs(
    centers: ArrayLike, axes: ArrayLike, radii: ArrayLike
) -> tuple[Array, Array, Array]:
    c = _vectors(centers, "the object's centre")
    ax = _vectors(axes, "the object's axis")
    try:
        r = np.array(radii, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InputShapeError(f"the radius must be a number in metres, got {quote(radii)}") from None
    sizes = {c.shape[0], ax.shape[0], r.shape[0]}
    n = max(sizes)
    if n == 0 or not sizes <= {1, n}:
        raise InputShapeError(
            f"batch inputs disagree: {c.shape[0]} centre(s), {ax.shape[0]} axis(es), {r.shape[0]} radius(es); "
            "give each once or once per object"
        )
    c = np.broadcast_to(c, (n, 3)).copy()
    ax = np.broadcast_to(ax, (n, 3)).copy()
    r = np.broadcast_to(r, (n,)).copy()
    norms = np.sqrt(np.einsum("ij,ij->i", ax, ax))
    bad = ~np.isfinite(c).all(axis=1) | ~np.isfinite(ax).all(axis=1) | ~np.isfinite(r) | (r <= 0.0) | (norms < _ZERO_AXIS)
    for i in np.nonzero(bad)[0][:1]:
        if not np.all(np.isfinite(c[i])):
            raise NonFiniteInputError(f"the object's centre{_where(i, n)} must be finite, got {c[i].tolist()}")
        if not np.all(np.isfinite(ax[i])):
            raise NonFiniteInputError(f"the object's axis{_where(i, n)} must be finite, got {ax[i].tolist()}")
        if not math.isfinite(r[i]):
            raise NonFiniteInputError(f"the radius{_where(i, n)} must be finite, got {r[i]}")
        if r[i] <= 0.0:
            raise InvalidRadiusError(f"the radius{_where(i, n)} must be > 0 m, got {r[i]}")
        raise ZeroAxisError(
            f"the object's axis{_where(i, n)} has zero length ({ax[i].tolist()}); give the cylinder's direction"
        )
    return c, ax / norms[:, None], r


def _check_bounds(bounds: tuple[float, float]) -> tuple[float, float]:
    try:
        lo, hi = bounds
        lo, hi = float(lo), float(hi)
    except (TypeError, ValueError):
        raise AlphaBoundsError(f"alpha bounds must be two angles (lo, hi) in rad, got {bounds!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise NonFiniteInputError(f"alpha bounds must be finite, got ({lo}, {hi})")
    if not lo <= hi:
        raise AlphaBoundsError(f"alpha bounds need lo <= hi, got ({math.degrees(lo):.2f}, {math.degrees(hi):.2f}) deg")
    if lo <= -math.pi / 2 or hi >= math.pi / 2:
        raise AlphaBoundsError(
            f"alpha bounds must lie inside (-90, 90) deg, got ({math.degrees(lo):.2f}, {math.degrees(hi):.2f}) deg"
        )
    return lo, hi


def object_alpha(hand: HandModel, axes_world: ArrayLike, tolerance: float) -> Array:
    """The objects' alpha: inclination of the axis in the palm plane of the nominal hand frame.

    Parameters
    ----------
    hand : HandModel
    axes_world : array_like, (N, 3)
        Unit axis directions in W (either sign).
    tolerance : float
        Max angle (rad) between an axis and the palm plane.

    Raises
    ------
    AxisOrientationError
        An axis leaves the palm plane by more than ``tolerance``.
    """
    u = np.atleast_2d(np.asarray(axes_world, float)) @ hand.R_WH  # rows: R_WH^T a
    n = u.shape[0]
    for i in np.nonzero(np.abs(u[:, 0]) > math.sin(tolerance))[0][:1]:
        out = math.degrees(math.asin(min(1.0, abs(float(u[i, 0])))))
        raise AxisOrientationError(
            f"the object's axis{_where(int(i), n)} is {out:.2f} deg out of the hand's palm plane (tolerance "
            f"{math.degrees(tolerance):.2f} deg): with the hand's orientation fixed by the arm it cannot "
            "wrap this cylinder; give an axis perpendicular to the palm normal x_H"
        )
    sgn = np.where(u[:, 1] < 0.0, -1.0, 1.0)
    alpha = np.arctan2(sgn * u[:, 2], sgn * u[:, 1])
    return np.where(alpha <= -math.pi / 2 + 1e-15, alpha + math.pi, alpha)


# -- solving ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class _HandData:
    """Arrays derived once per hand model."""

    d_range: tuple[float, float]
    lo: Array  # (20,) joint limits in JOINT_NAMES order
    hi: Array
    thumb: Array  # (4,) thumb posture
    kref: int  # index of the reference finger among LONG_FINGERS
    y_ref: float
    quat: Array  # (4,) orientation of the mounted hand, R_WH
    # The same as Python floats, for the single-object path.
    lo_list: list[float]
    hi_list: list[float]
    thumb_list: list[float]
    R_rows: list[list[float]]  # R_WH
    t: tuple[float, ...]


@lru_cache(maxsize=16)
def _hand_data(hand: HandModel) -> _HandData:
    z = hand.mcp_positions[:, 2]
    reach = float(np.sum(hand.a))
    lo = [hand.limits_of(j)[0] for j in JOINT_NAMES]
    hi = [hand.limits_of(j)[1] for j in JOINT_NAMES]
    thumb = [hand.thumb_posture[j] for j in JOINTS]
    return _HandData(
        d_range=(float(z.min() - reach), float(z.max() + reach)),
        lo=np.array(lo),
        hi=np.array(hi),
        thumb=np.array(thumb),
        kref=LONG_FINGERS.index(hand.reference_finger),
        y_ref=hand.y_ref,
        quat=quat_from_matrix(hand.R_WH),
        lo_list=[float(v) for v in lo], hi_list=[float(v) for v in hi], thumb_list=[float(v) for v in thumb],
        R_rows=hand.R_WH.tolist(), t=tuple(float(v) for v in hand.t),
    )


def _d_range(hand: HandModel, n: int) -> tuple[Array, Array]:
    """Search interval of d: the MCPs' z-range extended by one finger length on both sides."""
    lo, hi = _hand_data(hand).d_range
    return np.full(n, lo), np.full(n, hi)


#: Resolution (m) of :func:`max_radius`'s bisection: 30 halvings of its 1 m bracket (the last digit its
#: refusals print is 0.1 mm; a node computes it at start-up, so it is kept to the steps needed).
_MAX_RADIUS_XTOL = 1e-9


@lru_cache(maxsize=16)
def max_radius(hand: HandModel) -> float:
    """The largest cylinder radius the hand can wrap (m).

    A cylinder is wrappable when, for some placement d along the fingers (alpha = 0), the
    reference finger with every link tangent to the object reaches past the object's mid-plane
    (the plane through the axis parallel to the palm), so that the fingers enclose it. The
    reach decreases with r; the radius where it vanishes is found by bisection (cached per hand).
    """
    p = chain_params(hand, (hand.reference_finger,))
    lo_d, hi_d = _hand_data(hand).d_range
    d = np.linspace(lo_d, hi_d, 2001)

    def reach(r: float) -> float:
        w = wrap(p, d, 0.0, r)
        x = np.where(w.feasible & np.isfinite(w.tip_geometric[:, 0, 0]), w.tip_geometric[:, 0, 0], -np.inf)
        return float(np.max(x)) - (r + hand.t[0])

    lo, hi = 1e-6, 1.0
    if reach(hi) >= 0.0:
        return hi
    while hi - lo > _MAX_RADIUS_XTOL:
        mid = 0.5 * (lo + hi)
        if reach(mid) >= 0.0:
            lo = mid
        else:
            hi = mid
    return lo


def _solve(
    obj: Objective, r: Array, alpha_obj: Array, mode: str, bounds: tuple[float, float], s: SolverOptions
) -> Minimum:
    """Minimize for every object, in chunks of about ``s.chunk_points`` grid points (cache-sized)."""
    per = s.grid_d * (s.grid_alpha if mode == "free" else 1)
    size = max(1, s.chunk_points // per)
    n = r.shape[0]
    if n <= size or s.method != "newton":
        return _solve_chunk(obj, r, alpha_obj, mode, bounds, s)
    parts = [_solve_chunk(obj, r[i : i + size], alpha_obj[i : i + size], mode, bounds, s) for i in range(0, n, size)]
    return Minimum(*(np.concatenate([getattr(m, k) for m in parts]) for k in ("x", "alpha", "f", "iterations", "evaluations")))


def _solve_chunk(
    obj: Objective, r: Array, alpha_obj: Array, mode: str, bounds: tuple[float, float], s: SolverOptions
) -> Minimum:
    n = r.shape[0]
    d_lo, d_hi = _d_range(obj.hand, n)
    a_lo = alpha_obj if mode == "fixed" else np.full(n, bounds[0])
    a_hi = alpha_obj if mode == "fixed" else np.full(n, bounds[1])
    if s.method == "nelder-mead":
        res = []
        for i in range(n):
            ri = r[i]

            def f2(D: Array, A: Array, ri: float = ri) -> Array:
                return obj(D, A, ri)

            res.append(minimize_nelder_mead(f2, d_lo[i], d_hi[i], a_lo[i], a_hi[i], s))
        return Minimum(
            np.concatenate([m.x for m in res]), np.concatenate([m.alpha for m in res]),
            np.concatenate([m.f for m in res]), np.concatenate([m.iterations for m in res]),
            np.concatenate([m.evaluations for m in res]),
        )
    rc = r[:, None]
    if mode == "fixed":
        ac = alpha_obj[:, None]
        m = minimize_1d(lambda X: obj(X, ac, rc), d_lo, d_hi, n_grid=s.grid_d, n_starts=s.n_starts,
                        step=s.fd_step_d, xtol=s.xtol_d, max_iter=s.max_iter)
        return Minimum(m.x, alpha_obj.copy(), m.f, m.iterations, m.evaluations)
    if not obj.enforce_limits:
        return minimize_2d(lambda D, A: obj(D, A, rc), d_lo, d_hi, a_lo, a_hi, n_d=s.grid_d, n_a=s.grid_alpha,
                           n_starts=s.n_starts, step_d=s.fd_step_d, step_a=s.fd_step_alpha,
                           xtol_d=s.xtol_d, xtol_a=s.xtol_alpha, max_iter=s.max_iter)
    # Alpha free with joint limits: the feasible set's boundary is curved in (d, alpha), so nest:
    # minimize over alpha the profile p(alpha) = min over d (a 1-D constrained problem each).
    counts = {"iter": np.zeros(n, np.int64), "eval": np.zeros(n, np.int64)}

    def inner(A: Array) -> Minimum:
        m_ = A.shape[1]
        rr = np.repeat(r, m_)[:, None]
        aa = A.reshape(-1)[:, None]
        lo, hi = np.repeat(d_lo, m_), np.repeat(d_hi, m_)
        res = minimize_1d(lambda X: obj(X, aa, rr), lo, hi, n_grid=s.grid_d, n_starts=s.n_starts,
                          step=s.fd_step_d, xtol=s.xtol_d, max_iter=s.max_iter)
        counts["eval"] += res.evaluations.reshape(n, m_).sum(axis=1)
        return res

    def profile(A: Array) -> Array:
        return inner(A).f.reshape(A.shape)

    outer = minimize_1d(profile, a_lo, a_hi, n_grid=s.grid_alpha, n_starts=s.n_starts, step=s.fd_step_alpha,
                        xtol=s.xtol_alpha, max_iter=s.max_iter)
    best = inner(np.where(np.isfinite(outer.x), outer.x, 0.0)[:, None])
    counts["iter"] += outer.iterations + best.iterations
    return Minimum(best.x, outer.x, np.where(np.isfinite(outer.f), best.f, np.inf), counts["iter"], counts["eval"])


# -- public API -------------------------------------------------------------------------------
@lru_cache(maxsize=8)
def _hand_version(path: str, version: tuple[str, int, int, int]) -> HandModel:
    return load_hand(path)


def _load_hand(path: str) -> HandModel:
    """:func:`load_hand`, cached until the file changes (one HandModel, so its per-hand caches hold)."""
    version = file_version(path)
    if version is None:  # missing or unreadable: let the loader raise its ConfigError
        return load_hand(path)
    return _hand_version(path, version)


@lru_cache(maxsize=64)
def _fingers_cached(fingers: tuple[str, ...]) -> tuple[str, ...]:
    return check_fingers(fingers)


def _fingers(fingers: tuple[str, ...]) -> tuple[str, ...]:
    """:func:`check_fingers`, cached."""
    try:
        return _fingers_cached(fingers)
    except TypeError:  # unhashable names: validate without the cache
        return check_fingers(fingers)


def _resolve(
    hand: HandModel | None,
    config: PlannerConfig | None,
    alpha_mode: str | None,
    alpha_bounds: tuple[float, float] | None,
    fingers: tuple[str, ...] | list[str] | None,
    enforce_limits: bool | None,
    solver: SolverOptions | None,
) -> tuple[HandModel, PlannerConfig, str, tuple[float, float], tuple[str, ...], bool, SolverOptions]:
    cfg = config if config is not None else default_planner_config()
    hd = hand if hand is not None else _load_hand(cfg.hand_file)
    mode = cfg.alpha_mode if alpha_mode is None else alpha_mode
    if mode not in ALPHA_MODES:
        raise PlanningError(f"alpha_mode must be 'fixed' or 'free', got {quote(mode)}")
    bounds = _check_bounds(cfg.alpha_bounds if alpha_bounds is None else alpha_bounds)
    fs = _fingers(cfg.fingers if fingers is None else tuple(fingers))
    enf = cfg.enforce_limits if enforce_limits is None else bool(enforce_limits)
    return hd, cfg, mode, bounds, fs, enf, (cfg.solver if solver is None else solver)


def prepare(hand: HandModel | None = None, config: PlannerConfig | None = None) -> None:
    """Compute once what the first single plan with ``config``'s defaults (the file's when None) would:
    the hand's largest radius and the single-object constants, so that a service's first request
    with those defaults takes no longer than the next ones."""
    hd, cfg, _, _, fs, _, s = _resolve(hand, config, None, None, None, None, None)
    max_radius(hd)
    _single(hd, fs, s.grid_d, cfg.limit_tolerance)


def plan_batch(
    hand: HandModel | None,
    centers_world: ArrayLike,
    axes_world: ArrayLike,
    radii: ArrayLike,
    *,
    alpha_mode: str | None = None,
    alpha_bounds: tuple[float, float] | None = None,
    fingers: tuple[str, ...] | list[str] | None = None,
    enforce_limits: bool | None = None,
    config: PlannerConfig | None = None,
    solver: SolverOptions | None = None,
) -> BatchPlan:
    """Plan N cylinders at once (vectorized).

    Parameters
    ----------
    hand : HandModel or None
        None loads ``config.hand_file``.
    centers_world : array_like, (N, 3) or (3,)
        Object centres in W (m).
    axes_world : array_like, (N, 3) or (3,)
        Axis directions in W (any length > 0, either sign).
    radii : array_like, (N,) or scalar
        Radii (m).
    alpha_mode : {"fixed", "free"}, optional
    alpha_bounds : (float, float), optional
        Allowed alpha (rad).
    fingers : sequence of str, optional
        Fingers of the objective's sum.
    enforce_limits : bool, optional
        Constrain the optimization to the joint limits.
    config : PlannerConfig, optional
        Source of every default (when None, ``config/planner.yaml`` via :func:`default_planner_config`:
        a change to the file is seen within a second).
    solver : SolverOptions, optional
        Overrides ``config.solver``.

    Returns
    -------
    BatchPlan
        Objects without a valid grasp (nothing satisfies the enforced limits, or no feasible
        wrapping) have ``ok`` False and a message.

    Raises
    ------
    PlanningError
        Malformed input (its subclasses: NonFiniteInputError, InputShapeError, InvalidRadiusError for r <= 0 or
        above :func:`max_radius`, ZeroAxisError, AxisOrientationError, AlphaBoundsError, FingerSetError); the message
        names the object for N > 1.
    """
    t_start = time.perf_counter()
    hd, cfg, mode, bounds, fs, enf, s = _resolve(hand, config, alpha_mode, alpha_bounds, fingers, enforce_limits, solver)
    c, ax, r = _check_inputs(centers_world, axes_world, radii)
    n = r.shape[0]
    alpha_obj = object_alpha(hd, ax, cfg.axis_plane_tolerance)
    tol_a = 1e-12
    if mode == "fixed":
        for i in range(n):
            if not bounds[0] - tol_a <= alpha_obj[i] <= bounds[1] + tol_a:
                raise AlphaBoundsError(
                    f"the object's axis{_where(i, n)} is inclined by alpha = {math.degrees(alpha_obj[i]):.2f} deg in the "
                    f"palm plane, outside the allowed alpha bounds [{math.degrees(bounds[0]):.2f}, "
                    f"{math.degrees(bounds[1]):.2f}] deg"
                )
    r_max = max_radius(hd)
    for i in np.nonzero(r > r_max)[0][:1]:
        raise InvalidRadiusError(
            f"the radius{_where(int(i), n)} {r[i]:.4g} m is too large for the hand to wrap: it encloses cylinders up "
            f"to r = {r_max:.4f} m (its {hd.reference_finger} finger, links tangent, must reach past the object's "
            "mid-plane through the axis)"
        )
    # Enforced limits are enforced exactly (no slack); limit_tolerance only applies to reporting.
    obj = Objective(hd, fs, enf, 0.0)
    sol = _solve(obj, r, alpha_obj, mode, bounds, s)
    d, alpha, f = sol.x, sol.alpha, sol.f

    # Full geometry of all four long fingers at the optimum.
    hdat = _hand_data(hd)
    p4 = chain_params(hd)
    feas = np.isfinite(f)
    all_feas = bool(feas.all())
    d_e = d if all_feas else np.where(feas, d, 0.0)
    a_e = alpha if all_feas else np.where(feas, alpha, 0.0)
    w = wrap(p4, d_e, a_e, r)
    t = hd.t
    ok = feas & w.feasible
    # Whether the reference finger (links tangent) reaches past the object's mid-plane here.
    tip = w.tip_geometric[:, hdat.kref, :]
    reach = np.where(np.isfinite(tip[:, 0]), tip[:, 0], w.points[:, hdat.kref, 3, 0]) - (r + t[0])
    errors: list[PlanningError | None] = [None] * n
    for i in np.nonzero(~ok)[0].tolist():
        errors[i] = NoGraspError(
            f"no hand configuration{_where(i, n)} keeps every joint inside its limits for a cylinder of "
            f"radius {r[i]:.4f} m ({mode} alpha); plan without enforce_limits to see the violations"
            if enf else
            f"no valid wrapping{_where(i, n)} for a cylinder of radius {r[i]:.4f} m: a joint would be "
            "inside the object or a link cannot be tangent to it"
        )
    messages = ["" if e is None else str(e) for e in errors]
    # The reported objective is the exact sum at the returned point.
    wsel = np.array([1.0 if fn in fs else 0.0 for fn in LONG_FINGERS])
    f = (w.D[..., :3].sum(axis=-1) - 3.0 * r[:, None]) @ wsel

    # Frames: the hand rotated about x_H by (alpha_object - alpha) relative to its mounting.
    R = hd.R_WH @ rotation_x(alpha_obj - alpha) if mode == "free" else np.broadcast_to(hd.R_WH, (n, 3, 3)).copy()
    O_H = np.stack([r + t[0], np.full(n, hdat.y_ref), d], -1)
    cmc = c - np.einsum("nij,nj->ni", R, O_H)
    pts_w = cmc[:, None, None, :] + np.einsum("nij,nfkj->nfki", R, w.points)
    quat = quat_from_matrix(R) if mode == "free" else np.broadcast_to(hdat.quat, (n, 4)).copy()

    # Joints, finger-major in JOINT_NAMES order: thumb posture; abduction 0, MCP, PIP, DIP = PIP.
    jt = np.empty((n, 5, 4))
    jt[:, 0, :] = hdat.thumb
    jt[:, 1:, 0] = 0.0
    jt[:, 1:, 1] = w.mcp
    jt[:, 1:, 2] = w.pip
    jt[:, 1:, 3] = w.pip
    joints = jt.reshape(n, 20)
    tol = cfg.limit_tolerance
    viol = (joints < hdat.lo - tol) | (joints > hdat.hi + tol)

    dist = w.D[..., :3] - r[:, None, None]
    out = dict(
        d=d, alpha=alpha, objective=f, palm_offset=r + t[0], cmc_world=cmc, joints=joints, mcp=w.mcp, pip=w.pip,
        dip_geometric=w.dip_geometric, tip_clearance=w.tip_clearance, dist=dist, points_hand=w.points,
        points_world=pts_w,
    )
    if not ok.all():
        out = {key: np.where(ok.reshape((n,) + (1,) * (v.ndim - 1)), v, np.nan) for key, v in out.items()}
    elapsed = time.perf_counter() - t_start
    return BatchPlan(
        ok=ok, messages=messages, errors=errors, alpha_object=alpha_obj, radius=r, center_world=c, axis_world=ax,
        R_WH=R, orientation_xyzw=quat, limit_violation=viol & ok[:, None], iterations=sol.iterations,
        evaluations=sol.evaluations, solve_time=elapsed, limits_enforced=enf, alpha_mode=mode,
        objective_fingers=fs, aux=_BatchAux(hdat.lo, hdat.hi, bounds, hdat.d_range, reach, hd.reference_finger),
        **out,
    )


def plan_grasp(
    hand: HandModel | None,
    center_world: ArrayLike,
    axis_world: ArrayLike,
    radius: float,
    *,
    alpha_mode: str | None = None,
    alpha_bounds: tuple[float, float] | None = None,
    fingers: tuple[str, ...] | list[str] | None = None,
    enforce_limits: bool | None = None,
    config: PlannerConfig | None = None,
    solver: SolverOptions | None = None,
    formulation: str | None = None,
) -> GraspPlan:
    """Plan one cylindrical grasp; arguments as :func:`plan_batch` for a single object.

    ``formulation``: ``"paper"`` (the default of ``config``) or ``"coupled"`` (:func:`plan_coupled`).

    The same plan as ``plan_batch(...).plan(0)`` (equal within a few units in the last place):
    the Newton method without enforced limits runs a single-object path (Python scalars and a
    few numpy calls, the same grid, starts and iterations); everything else, and every request
    that raises, goes through :func:`plan_batch`.

    Raises
    ------
    PlanningError
        Its subclasses NonFiniteInputError, InputShapeError, InvalidRadiusError (r <= 0 or too large to wrap),
        ZeroAxisError, AxisOrientationError, AlphaBoundsError, FingerSetError, NoGraspError.
    """
    t_start = time.perf_counter()
    c, ax = _floats(center_world), _floats(axis_world)
    rr = radius if isinstance(radius, float) else _floats(radius)
    if _ndim(center_world, c) != 1:
        raise InputShapeError(f"the object's centre must be a 3-vector, got shape {np.shape(center_world)}")
    if _ndim(axis_world, ax) != 1:
        raise InputShapeError(f"the object's axis must be a 3-vector, got shape {np.shape(axis_world)}")
    if _ndim(radius, rr) != 0:
        raise InputShapeError(f"the radius must be a single number in metres, got {quote(radius)}")
    resolved = _resolve(hand, config, alpha_mode, alpha_bounds, fingers, enforce_limits, solver)
    form = resolved[1].formulation if formulation is None else formulation
    if form != "paper":
        if form not in FORMULATIONS:
            raise PlanningError(f"unknown formulation {str(form)[:100]!r}; choose among {', '.join(FORMULATIONS)}")
        return plan_coupled(t_start, resolved, center_world, axis_world, radius)
    plan = _plan_one(t_start, resolved, c, ax, rr)
    if plan is not None:
        return plan
    batch = plan_batch(
        hand, center_world, axis_world, radius, alpha_mode=alpha_mode, alpha_bounds=alpha_bounds, fingers=fingers,
        enforce_limits=enforce_limits, config=config, solver=solver,
    )
    return batch.plan(0)


# -- the single-object path -------------------------------------------------------------------
def _floats(value: ArrayLike) -> Array | None:
    """``value`` as a new float array, None if it is not numbers."""
    try:
        return np.array(value, dtype=float)
    except (TypeError, ValueError):
        return None


def _ndim(value: ArrayLike, converted: Array | float | None) -> int:
    """``np.ndim(value)``, read from its conversion (:func:`_floats`, or a float) when there is one."""
    if isinstance(converted, float):
        return 0
    return np.ndim(value) if converted is None else converted.ndim


@dataclass(frozen=True, eq=False)
class _Single:
    """What a single plan needs of its hand, fingers, d grid and limit tolerance (see :func:`_single`)."""

    hdat: _HandData
    p: ChainParams  # all four long fingers
    K: PointKernel  # the objective's fingers
    in_sum: tuple[int, ...]  # their indices among LONG_FINGERS
    r_max: float
    X: list[float]  # minimize_1d's grid over d
    Xc: Array  # the same as a complex array (for the kernel)
    lo_tol: list[float]  # joint limits widened by the tolerance, JOINT_NAMES order
    hi_tol: list[float]


@lru_cache(maxsize=16)
def _single(hand: HandModel, fingers: tuple[str, ...], grid_d: int, limit_tolerance: float) -> _Single:
    """The per-(hand, fingers, grid, tolerance) constants of :func:`_plan_one`, computed once."""
    hdat = _hand_data(hand)
    X = grid_1d(*hdat.d_range, grid_d)
    Xc = np.array(X, dtype=complex)
    Xc.setflags(write=False)
    return _Single(
        hdat, chain_params(hand), point_kernel(hand, fingers), tuple(LONG_FINGERS.index(f) for f in fingers),
        max_radius(hand), X, Xc, [lo - limit_tolerance for lo in hdat.lo_list],
        [hi + limit_tolerance for hi in hdat.hi_list],
    )


@lru_cache(maxsize=16)
def _grid_2d(
    K: PointKernel, d_lo: float, d_hi: float, a_lo: float, a_hi: float, n_d: int, n_a: int
) -> tuple[list[float], list[float], GridTerms]:
    """minimize_2d's grid as lists, and its radius-independent kernel terms."""
    D, A = grid_2d(d_lo, d_hi, a_lo, a_hi, n_d, n_a)
    return D.tolist(), A.tolist(), grid_terms(K, D, A)


def _plan_one(
    t_start: float,
    resolved: tuple[HandModel, PlannerConfig, str, tuple[float, float], tuple[str, ...], bool, SolverOptions],
    c: Array | None,
    ax: Array | None,
    radius: Array | float | None,
) -> GraspPlan | None:
    """:func:`plan_batch` for one object, step for step in Python scalars (see :func:`plan_grasp`).

    ``c``, ``ax`` and ``radius`` are the inputs as float arrays or a float (None: not numbers). Returns None
    for what it does not handle (enforced limits, Nelder-Mead) and for every request
    :func:`plan_batch` would reject or find no grasp for, so that plan_batch raises its error.
    """
    hd, cfg, mode, bounds, fs, enf, s = resolved
    if enf or s.method != "newton" or c is None or ax is None or radius is None or c.shape != (3,) or ax.shape != (3,):
        return None
    r = float(radius)
    cx, cy, cz = c.tolist()
    ux, uy, uz = ax.tolist()
    isfinite = math.isfinite
    if not (isfinite(ux) and isfinite(uy) and isfinite(uz) and isfinite(cx) and isfinite(cy) and isfinite(cz)
            and isfinite(r) and r > 0.0):
        return None
    norm = math.sqrt((ux * ux + uz * uz) + uy * uy)  # the order of np.einsum's sum of three squares
    if norm < _ZERO_AXIS:
        return None
    ux, uy, uz = ux / norm, uy / norm, uz / norm
    ctx = _single(hd, fs, s.grid_d, cfg.limit_tolerance)
    hdat = ctx.hdat
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = hdat.R_rows
    # object_alpha: u_H = R_WH^T u
    h0 = ux * r00 + uy * r10 + uz * r20
    h1 = ux * r01 + uy * r11 + uz * r21
    h2 = ux * r02 + uy * r12 + uz * r22
    if abs(h0) > math.sin(cfg.axis_plane_tolerance):
        return None
    sgn = -1.0 if h1 < 0.0 else 1.0
    alpha_obj = math.atan2(sgn * h2, sgn * h1)
    if alpha_obj <= -math.pi / 2 + 1e-15:
        alpha_obj += math.pi
    if mode == "fixed" and not bounds[0] - 1e-12 <= alpha_obj <= bounds[1] + 1e-12:
        return None
    if r > ctx.r_max:
        return None

    d_lo, d_hi = hdat.d_range
    K = ctx.K
    if mode == "fixed":
        obj = FixedAlphaObjective(K, alpha_obj, r)
        m = minimize_1d_one(obj, ctx.X, obj.values(ctx.Xc).tolist(), d_lo, d_hi, n_starts=s.n_starts,
                            step=s.fd_step_d, xtol=s.xtol_d, max_iter=s.max_iter)
        d, alpha = m.x, alpha_obj
    else:
        D, A, terms = _grid_2d(K, d_lo, d_hi, bounds[0], bounds[1], s.grid_d, s.grid_alpha)
        obj2 = FreeAlphaObjective(K, r)
        m = minimize_2d_one(obj2, D, A, obj2.grid(terms), d_lo, d_hi, bounds[0], bounds[1], n_d=s.grid_d,
                            n_a=s.grid_alpha, n_starts=s.n_starts, step_d=s.fd_step_d, step_a=s.fd_step_alpha,
                            xtol_d=s.xtol_d, xtol_a=s.xtol_alpha, max_iter=s.max_iter)
        d, alpha = m.x, m.alpha
    if not isfinite(m.f):
        return None
    w = wrap_point(ctx.p, d, alpha, r)
    if not w.feasible:
        return None

    t = hdat.t
    f = 0.0
    for k in ctx.in_sum:
        Dk = w.D[k]
        f += (Dk[0] + Dk[1] + Dk[2]) - 3.0 * r
    kref = hdat.kref
    tip_x = w.tip_geometric[kref][0]
    reach = (tip_x if isfinite(tip_x) else float(w.points[kref, 3, 0])) - (r + t[0])
    if mode == "free":
        R = hd.R_WH @ rotation_x(alpha_obj - alpha)
        quat = quat_from_matrix(R)
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R.tolist()
    else:
        R = hd.R_WH.copy()
        quat = hdat.quat.copy()
    o0, o1, o2 = r + t[0], hdat.y_ref, d
    cmc = np.array([cx - (r00 * o0 + r01 * o1 + r02 * o2), cy - (r10 * o0 + r11 * o1 + r12 * o2),
                    cz - (r20 * o0 + r21 * o1 + r22 * o2)])
    pts = w.points
    pts_w = pts @ R.T + cmc
    joints = hdat.thumb_list[:]
    for mcp, pip in zip(w.mcp, w.pip, strict=True):
        joints += (0.0, mcp, pip, pip)
    lo, hi = ctx.lo_tol, ctx.hi_tol
    violated = [j for j, v in enumerate(joints) if v < lo[j] or v > hi[j]]
    warnings = _warnings(w.tip_clearance, violated, joints, hdat.lo_list, hdat.hi_list, mode, alpha, alpha_obj,
                         bounds, reach, hd.reference_finger, d, hdat.d_range)
    dist = [[Dk[0] - r, Dk[1] - r, Dk[2] - r] for Dk in w.D]
    return _assemble(
        d=d, alpha=alpha, objective=f, palm_offset=r + t[0], cmc_world=cmc, R_WH=R, orientation_xyzw=quat,
        joints=joints, violated=violated, mcp=w.mcp, pip=w.pip, dip_geometric=w.dip_geometric,
        tip_clearance=w.tip_clearance, dist=dist, points_hand=pts, points_world=pts_w, limits_enforced=False,
        warnings=warnings, iterations=m.iterations, evaluations=m.evaluations,
        solve_time=time.perf_counter() - t_start, radius=r, center_world=c, axis_world=np.array([ux, uy, uz]),
        alpha_object=alpha_obj, alpha_mode=mode, objective_fingers=fs,
    )


# -- the coupled formulation ------------------------------------------------------------------
def plan_coupled(
    t_start: float,
    resolved: tuple[HandModel, PlannerConfig, str, tuple[float, float], tuple[str, ...], bool, SolverOptions],
    center_world: ArrayLike,
    axis_world: ArrayLike,
    radius: ArrayLike,
) -> GraspPlan:
    """One object's plan in the coupled formulation (:mod:`grasp_planner.coupled`).

    The same input checks, frames and reporting as the paper formulation; the joint limits are
    always part of the problem (``limits_enforced`` true). ``dip_geometric`` is the commanded DIP
    where the distal link touches the object, NaN where it does not.

    Raises
    ------
    PlanningError
        As :func:`plan_batch`; NoGraspError when no placement has a posture inside the limits that
        clears the object.
    """
    hd, cfg, mode, bounds, fs, _, s = resolved
    c, ax, r_arr = _check_inputs(center_world, axis_world, radius)
    if c.shape[0] != 1:
        raise InputShapeError("the coupled formulation plans one object at a time")
    r = float(r_arr[0])
    alpha_obj = float(object_alpha(hd, ax, cfg.axis_plane_tolerance)[0])
    if mode == "fixed" and not bounds[0] - 1e-12 <= alpha_obj <= bounds[1] + 1e-12:
        raise AlphaBoundsError(
            f"the object's axis is inclined by alpha = {math.degrees(alpha_obj):.2f} deg in the palm plane, outside "
            f"the allowed alpha bounds [{math.degrees(bounds[0]):.2f}, {math.degrees(bounds[1]):.2f}] deg")
    r_max = max_radius(hd)
    if r > r_max:
        raise InvalidRadiusError(
            f"the radius {r:.4f} m is too large for the hand to wrap: it encloses cylinders up to r = {r_max:.4f} m "
            f"(its {hd.reference_finger} finger, links tangent, must reach past the object's mid-plane through the axis)")
    hdat = _hand_data(hd)
    o = cfg.coupled
    m = minimize_coupled(hd, fs, r, alpha_obj if mode == "fixed" else bounds, hdat.d_range, s.grid_d, s.grid_alpha,
                         s.n_starts, o)
    if m is None:
        raise NoGraspError(
            f"coupled formulation: no placement of the hand has a posture with every joint inside its limits and no "
            f"link inside the cylinder of radius {r:.4f} m (DIP = PIP)")
    d, alpha = m.d, m.alpha
    sol = m.solution if m.solution is not None else solve_fingers(hd, np.array([d]), np.array([alpha]),
                                                                  np.array([r]), o)
    t = hd.t
    mcp, pip = sol.mcp.tolist(), sol.pip.tolist()
    pts = np.stack([hd.finger_fk(f, mcp[k], pip[k], pip[k]) for k, f in enumerate(LONG_FINGERS)])  # (4, 4, 3)
    D = sol.D.T  # (4 fingers, 4 points)
    dist = [[float(D[k, j]) - r for j in range(3)] for k in range(4)]
    tip_clear = [float(D[k, 3]) - (r + t[3]) for k in range(4)]
    dip_g = [pip[k] if abs(float(sol.clear[2, k])) <= cfg.contact_tolerance else math.nan for k in range(4)]
    f = sum(dist[k][0] + dist[k][1] + dist[k][2] for k, name in enumerate(LONG_FINGERS) if name in fs)
    R = hd.R_WH @ rotation_x(alpha_obj - alpha) if mode == "free" else hd.R_WH.copy()
    quat = quat_from_matrix(R) if mode == "free" else hdat.quat.copy()
    cmc = c[0] - R @ np.array([r + t[0], hdat.y_ref, d])
    pts_w = pts @ R.T + cmc
    joints = hdat.thumb_list[:]
    for a, b in zip(mcp, pip, strict=True):
        joints += (0.0, a, b, b)
    lo = [v - cfg.limit_tolerance for v in hdat.lo_list]
    hi = [v + cfg.limit_tolerance for v in hdat.hi_list]
    violated = [j for j, v in enumerate(joints) if v < lo[j] or v > hi[j]]
    reach = float(pts[hdat.kref, 3, 0]) - (r + t[0])
    warnings = _warnings(tip_clear, violated, joints, hdat.lo_list, hdat.hi_list, mode, alpha, alpha_obj, bounds,
                         reach, hd.reference_finger, d, hdat.d_range)
    return _assemble(
        d=d, alpha=alpha, objective=float(f), palm_offset=r + t[0], cmc_world=cmc, R_WH=R, orientation_xyzw=quat,
        joints=joints, violated=violated, mcp=mcp, pip=pip, dip_geometric=dip_g, tip_clearance=tip_clear, dist=dist,
        points_hand=pts, points_world=pts_w, limits_enforced=True, warnings=warnings, iterations=m.iterations,
        evaluations=m.evaluations, solve_time=time.perf_counter() - t_start, radius=r, center_world=c[0],
        axis_world=ax[0], alpha_object=alpha_obj, alpha_mode=mode, objective_fingers=fs, formulation="coupled",
    )

"""Every invariant of the design note, as property tests over the note's ranges.

Radii 12-40 mm, object centres in the MIT-Manus workspace (x, y in [-0.2, 0.2] m, the hand's
height fixed by the arm), axis inclinations alpha in +-20 deg (the axis tilted in the palm plane).
"""

from __future__ import annotations

import math

import numpy as np
from grasp_common.hand_model import LONG_FINGERS, load_hand
from grasp_planner.objective import Objective
from grasp_planner.planner import plan_batch, plan_grasp
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

HAND = load_hand()
MIRROR = HAND.mirrored()
FOUR = ("index", "middle", "ring", "little")
T = HAND.t
A = HAND.a

SETTINGS = settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
radii = st.floats(0.012, 0.040)
alphas = st.floats(-20.0, 20.0).map(math.radians)
centres = st.tuples(st.floats(-0.2, 0.2), st.floats(-0.2, 0.2), st.just(0.0)).map(np.array)
finger_sets = st.sampled_from([FOUR, ("little",), ("index", "middle"), ("middle", "ring", "little")])
modes = st.sampled_from(["fixed", "free"])


def axis_world(alpha: float, hand=HAND) -> np.ndarray:
    """World axis whose inclination in the palm plane is alpha."""
    return hand.R_WH @ np.array([0.0, math.cos(alpha), math.sin(alpha)])


def _line_distance(p: np.ndarray, direction: np.ndarray, o: np.ndarray, u: np.ndarray) -> float:
    n = np.cross(direction, u)
    return abs(float(np.dot(p - o, n))) / float(np.linalg.norm(n))


@SETTINGS
@given(r=radii, alpha=alphas, c=centres, fingers=finger_sets, mode=modes)
def test_geometric_invariants(r: float, alpha: float, c: np.ndarray, fingers, mode: str) -> None:
    plan = plan_grasp(HAND, c, axis_world(alpha), r, fingers=fingers, alpha_mode=mode)
    R = plan.R_WH
    assert np.allclose(R @ R.T, np.eye(3)) and np.linalg.det(R) > 0
    # The object axis in the plan's hand frame and its centre O_H = (r + t0, y_ref, d).
    u = R.T @ axis_world(alpha)
    u = u if u[1] >= 0 else -u
    assert np.allclose(u, [0.0, math.cos(plan.alpha), math.sin(plan.alpha)], atol=1e-12)
    centre = R.T @ (c - plan.cmc_world)
    # Palm tangency: the axis lies r + t0 from the palm plane x_H = 0.
    assert np.allclose(centre, [r + T[0], HAND.y_ref, plan.d], atol=1e-12)
    assert plan.palm_offset == np.float64(r + T[0])
    for name in LONG_FINGERS:
        fp = plan.fingers[name]
        pts = fp.points_hand
        assert np.allclose(plan.cmc_world + pts @ R.T, fp.points_world, atol=1e-12)
        # Clearances: every joint at least t_k from the surface.
        assert fp.dist_mcp >= T[0] - 1e-12 and fp.dist_pip >= T[1] - 1e-12 and fp.dist_dip >= T[2] - 1e-12
        D = [np.linalg.norm(np.cross(q - centre, u)) for q in pts[:3]]
        assert np.allclose(np.array(D) - r, [fp.dist_mcp, fp.dist_pip, fp.dist_dip], atol=1e-12)
        # Link tangency: proximal and middle links tangent to r + t1, r + t2.
        assert math.isclose(_line_distance(pts[0], pts[1] - pts[0], centre, u), r + T[1], abs_tol=1e-9)
        assert math.isclose(_line_distance(pts[1], pts[2] - pts[1], centre, u), r + T[2], abs_tol=1e-9)
        # Rigid links.
        assert np.allclose(np.linalg.norm(np.diff(pts, axis=0), axis=1), A, atol=1e-12)
        # Planarity: in the plane through the MCP spanned by z_H and (cos rho, sin rho, 0).
        rho = HAND.fingers[name].rho
        assert np.allclose((pts - pts[0]) @ [-math.sin(rho), math.cos(rho), 0.0], 0.0, atol=1e-12)
        # Commanded DIP = PIP, abduction 0; the tip clearance is the commanded tip's.
        assert plan.joints[f"{name}_dip"] == plan.joints[f"{name}_pip"] == fp.pip == fp.dip
        assert plan.joints[f"{name}_abd"] == 0.0
        tip = np.linalg.norm(np.cross(pts[3] - centre, u)) - (r + T[3])
        assert math.isclose(tip, fp.tip_clearance, abs_tol=1e-12)
        assert fp.in_objective == (name in fingers)
    # f: its value, its lower bound.
    f = sum(plan.fingers[n].dist_mcp + plan.fingers[n].dist_pip + plan.fingers[n].dist_dip for n in fingers)
    assert math.isclose(plan.objective, f, abs_tol=1e-12)
    assert plan.objective >= len(fingers) * (T[0] + T[1] + T[2])


@SETTINGS
@given(r=radii, alpha=alphas, fingers=finger_sets, mode=modes)
def test_optimum_is_a_local_minimum(r: float, alpha: float, fingers, mode: str) -> None:
    plan = plan_grasp(HAND, np.zeros(3), axis_world(alpha), r, fingers=fingers, alpha_mode=mode)
    obj = Objective(HAND, fingers, False, 0.0)
    f0 = float(obj(plan.d, plan.alpha, r))
    assert math.isclose(f0, plan.objective, abs_tol=1e-12)
    for delta in (1e-5, 1e-4, 1e-3):
        for sd in (-1, 1):
            assert obj(plan.d + sd * delta, plan.alpha, r) >= f0 - 1e-13
    if mode == "free":
        lo, hi = (math.radians(-30.0), math.radians(30.0))
        for delta in (1e-4, 1e-3, 1e-2):
            for sa in (-1, 1):
                a = plan.alpha + sa * delta
                if lo <= a <= hi:
                    assert obj(plan.d, a, r) >= f0 - 1e-12
                for sd in (-1, 1):
                    if lo <= a <= hi:
                        assert obj(plan.d + sd * delta * 0.1, a, r) >= f0 - 1e-12


@SETTINGS
@given(rs=st.lists(radii, min_size=2, max_size=6, unique=True))
def test_angles_decrease_with_radius_and_mcp_order(rs: list[float]) -> None:
    rs = sorted(rs)
    if min(np.diff(rs)) < 1e-4:  # strictness needs radii that differ
        rs = rs[:1]
    b = plan_batch(HAND, np.zeros(3), axis_world(0.0), rs, alpha_mode="fixed")
    assert b.ok.all()
    if len(rs) > 1:
        assert np.all(np.diff(b.mcp, axis=0) < 0.0)
        assert np.all(np.diff(b.pip, axis=0) < 0.0)
    i, m, rg, lt = (LONG_FINGERS.index(n) for n in ("index", "middle", "ring", "little"))
    assert np.all((b.mcp[:, m] > b.mcp[:, rg]) & (b.mcp[:, rg] > b.mcp[:, i]) & (b.mcp[:, i] > b.mcp[:, lt]))


@SETTINGS
@given(r=radii, alpha=alphas, c=centres, v=centres, mode=modes)
def test_translation_equivariance(r: float, alpha: float, c: np.ndarray, v: np.ndarray, mode: str) -> None:
    v = v + np.array([0.0, 0.0, 0.05])
    p1 = plan_grasp(HAND, c, axis_world(alpha), r, alpha_mode=mode)
    p2 = plan_grasp(HAND, c + v, axis_world(alpha), r, alpha_mode=mode)
    assert np.allclose(p2.cmc_world - p1.cmc_world, v, atol=1e-12)
    assert np.allclose(p2.orientation_xyzw, p1.orientation_xyzw, atol=1e-12)
    assert np.allclose(p2.joint_positions(), p1.joint_positions(), atol=1e-9)
    assert abs(p2.d - p1.d) < 1e-9 and abs(p2.objective - p1.objective) < 1e-12


@SETTINGS
@given(r=radii, alpha=alphas, fingers=finger_sets, mode=modes)
def test_mirror_symmetry(r: float, alpha: float, fingers, mode: str) -> None:
    p = plan_grasp(HAND, np.zeros(3), axis_world(alpha), r, fingers=fingers, alpha_mode=mode)
    m = plan_grasp(MIRROR, np.zeros(3), axis_world(-alpha), r, fingers=fingers, alpha_mode=mode)
    assert abs(m.alpha + p.alpha) < 1e-6
    assert abs(m.d - p.d) < 1e-6
    assert abs(m.objective - p.objective) < 1e-10
    for name in LONG_FINGERS:
        assert abs(m.fingers[name].mcp - p.fingers[name].mcp) < 1e-6
        assert abs(m.fingers[name].pip - p.fingers[name].pip) < 1e-6


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(r=radii, alpha=alphas, fingers=finger_sets, mode=modes)
def test_enforced_limits_hold_and_cost(r: float, alpha: float, fingers, mode: str) -> None:
    free = plan_grasp(HAND, np.zeros(3), axis_world(alpha), r, fingers=fingers, alpha_mode=mode)
    p = plan_grasp(HAND, np.zeros(3), axis_world(alpha), r, fingers=fingers, alpha_mode=mode, enforce_limits=True)
    assert p.limits_enforced and p.limit_violations == []
    for name, value in p.joints.items():
        lo, hi = HAND.limits_of(name)
        assert lo <= value <= hi
    assert p.objective >= free.objective - 1e-12
    if not free.limit_violations:
        # The same optimum, found along another path: within 10 nm of f. (With alpha on its bound
        # the two solves were seen to stop 1.7 um apart in d, 1.6 nm apart in f.)
        assert abs(p.objective - free.objective) < 1e-8


@settings(max_examples=60, deadline=None)
@given(r=radii, alpha=st.floats(-0.35, 0.35), d=st.floats(0.06, 0.16))
def test_the_scalar_wrap_equals_the_vectorized_one(r: float, alpha: float, d: float) -> None:
    # wrap_point (single plans, Python floats) is a twin of wrap (batches, numpy): the same steps.
    from grasp_planner.wrapping import chain_params, wrap, wrap_point

    p = chain_params(HAND)
    w, s = wrap(p, d, alpha, r), wrap_point(p, d, alpha, r)
    assert bool(w.feasible) == s.feasible
    np.testing.assert_allclose(s.mcp, w.mcp, rtol=0, atol=1e-12)
    np.testing.assert_allclose(s.pip, w.pip, rtol=0, atol=1e-12)
    np.testing.assert_allclose(s.tip_clearance, w.tip_clearance, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.array(s.D), w.D, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.array(s.points), w.points, rtol=0, atol=1e-12)
    np.testing.assert_allclose(s.dip_geometric, w.dip_geometric, rtol=0, atol=1e-12, equal_nan=True)

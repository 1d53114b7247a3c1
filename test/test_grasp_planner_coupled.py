"""The coupled formulation (DIP = PIP, no link inside the object, joints in limits).

Reference numbers are computed here independently of the planner's solver: a dense two-level grid
over (MCP, PIP) per finger, with the hand model's forward kinematics and
``grasp_common.geometry.segment_axis_distance`` for the capsules' clearances.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from grasp_common.geometry import segment_axis_distance
from grasp_common.hand_model import LONG_FINGERS, load_hand
from grasp_planner.errors import NoGraspError, PlanningError
from grasp_planner.planner import plan_grasp
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

HAND = load_hand()
CENTER = np.array([-0.051, -0.257, 0.0])
UP = np.array([0.0, 0.0, 1.0])
CASES = {"A": 0.0224, "B": 0.0236, "C": 0.0158}
LIM = HAND.joint_limits


def _object_in_h(d: float, r: float, alpha: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    return np.array([r + HAND.t[0], HAND.y_ref, d]), np.array([0.0, math.cos(alpha), math.sin(alpha)])


def _finger_grid(finger: str, d: float, r: float, mcp: np.ndarray, pip: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """D_PIP + D_DIP on the grid (inf where a link is inside the object) and the three clearances."""
    axis_point, u = _object_in_h(d, r)
    M, P = np.meshgrid(mcp, pip, indexing="ij")
    pts = HAND.finger_fk(finger, M, P, P)  # (..., 4, 3)
    dist, _, _ = segment_axis_distance(pts[..., :3, :], pts[..., 1:, :], axis_point, u)
    clear = dist - (r + np.asarray(HAND.t[1:4]))
    rel = pts - axis_point
    radial = rel - (rel @ u)[..., None] * u
    D = np.linalg.norm(radial, axis=-1)
    cost = np.where(np.all(clear >= 0.0, axis=-1), D[..., 1] + D[..., 2], np.inf)
    return cost, clear


def reference_finger(finger: str, d: float, r: float) -> tuple[float, float, float]:
    """(min of D_PIP + D_DIP, MCP, PIP) by a 0.5 deg grid over the limits, then grids of 0.01 deg and
    0.0002 deg around the best point of the previous one."""
    lo_m, hi_m = LIM["mcp"]
    lo_p, hi_p = max(LIM["pip"][0], LIM["dip"][0]), min(LIM["pip"][1], LIM["dip"][1])
    mcp = np.linspace(lo_m, hi_m, int(round(math.degrees(hi_m - lo_m) / 0.5)) + 1)
    pip = np.linspace(lo_p, hi_p, int(round(math.degrees(hi_p - lo_p) / 0.5)) + 1)
    cost, _ = _finger_grid(finger, d, r, mcp, pip)
    i, j = np.unravel_index(np.argmin(cost), cost.shape)
    m0, p0 = mcp[i], pip[j]
    for width, step in ((1.2, 0.01), (0.024, 0.0002)):
        w, h = math.radians(width / 2), math.radians(step)
        mcp = np.clip(np.arange(m0 - w, m0 + w + h / 2, h), lo_m, hi_m)
        pip = np.clip(np.arange(p0 - w, p0 + w + h / 2, h), lo_p, hi_p)
        cost, _ = _finger_grid(finger, d, r, mcp, pip)
        i, j = np.unravel_index(np.argmin(cost), cost.shape)
        m0, p0 = mcp[i], pip[j]
    return float(cost[i, j]), float(m0), float(p0)


def reference_f(d: float, r: float) -> float:
    axis_point, u = _object_in_h(d, r)
    total = 0.0
    for f in LONG_FINGERS:
        mcp0 = HAND.fingers[f].mcp
        rel = mcp0 - axis_point
        total += float(np.linalg.norm(rel - (rel @ u) * u)) - r + reference_finger(f, d, r)[0] - 2.0 * r
    return total


def _plan(r: float, **kw: object):  # type: ignore[no-untyped-def]
    return plan_grasp(HAND, CENTER, UP, r, formulation="coupled", alpha_mode="fixed", **kw)  # type: ignore[arg-type]


@pytest.mark.parametrize("case", sorted(CASES))
def test_coupled_against_dense_grid(case: str) -> None:
    r = CASES[case]
    plan = _plan(r)
    assert plan.formulation == "coupled" and plan.limits_enforced
    # per finger, at the plan's d: the grid's minimum and its angles
    total = 0.0
    for f in LONG_FINGERS:
        cost, mcp, pip = reference_finger(f, plan.d, r)
        fp = plan.fingers[f]
        assert math.degrees(fp.mcp) == pytest.approx(math.degrees(mcp), abs=0.005), f
        assert math.degrees(fp.pip) == pytest.approx(math.degrees(pip), abs=0.005), f
        assert fp.dip == fp.pip
        total += fp.dist_mcp + cost - 2.0 * r
    assert plan.objective == pytest.approx(total, abs=2e-6)
    assert plan.objective <= total + 1e-9  # the grid's points are feasible: never below the optimum
    # over d: the plan's d is the optimum (f is flat near it: compare values, not positions)
    for delta in (-0.02, -0.003, 0.003, 0.02):
        assert reference_f(plan.d + delta, r) >= plan.objective - 1e-6, delta


@pytest.mark.parametrize("case", sorted(CASES))
def test_coupled_plan_touches_and_never_penetrates(case: str) -> None:
    r = CASES[case]
    plan = _plan(r)
    for f in LONG_FINGERS:
        fp = plan.fingers[f]
        _, clear = _finger_grid(f, plan.d, r, np.array([fp.mcp]), np.array([fp.pip]))
        c = clear.reshape(3)
        assert np.all(c >= -1e-9), (f, c)
        assert min(c) <= 1e-6, (f, c)  # some link touches
        assert fp.tip_clearance >= -1e-9
    assert not plan.limit_violations
    paper = plan_grasp(HAND, CENTER, UP, r, formulation="paper", alpha_mode="fixed")
    assert plan.objective >= paper.objective


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(r=st.floats(0.012, 0.040), alpha_deg=st.floats(-20.0, 20.0))
def test_no_link_penetrates_and_f_coupled_at_least_f_paper(r: float, alpha_deg: float) -> None:
    a = math.radians(alpha_deg)
    # an axis inclined by alpha in the palm plane: u_H = (0, cos a, sin a), u_W = R_WH u_H
    axis = HAND.R_WH @ np.array([0.0, math.cos(a), math.sin(a)])
    plan = plan_grasp(HAND, CENTER, axis, r, formulation="coupled", alpha_mode="fixed")
    assert plan.alpha == pytest.approx(a, abs=1e-9)
    axis_point, u = _object_in_h(plan.d, r, plan.alpha)
    for f in LONG_FINGERS:
        fp = plan.fingers[f]
        pts = HAND.finger_fk(f, fp.mcp, fp.pip, fp.pip)
        dist, _, _ = segment_axis_distance(pts[:3], pts[1:], axis_point, u)
        assert np.all(dist - (r + np.asarray(HAND.t[1:4])) >= -1e-9), (f, dist)
        assert LIM["mcp"][0] - 1e-12 <= fp.mcp <= LIM["mcp"][1] + 1e-12
        assert LIM["pip"][0] - 1e-12 <= fp.pip <= LIM["pip"][1] + 1e-12
    paper = plan_grasp(HAND, CENTER, axis, r, formulation="paper", alpha_mode="fixed")
    assert plan.objective >= paper.objective - 1e-9


def test_alpha_free_coupled() -> None:
    plan = plan_grasp(HAND, CENTER, UP, CASES["A"], formulation="coupled", alpha_mode="free")
    fixed = _plan(CASES["A"])
    assert plan.objective <= fixed.objective + 1e-9
    assert plan.formulation == "coupled"


def test_every_finger_touches_even_a_thin_rod() -> None:
    # The "radius too small for the limits" does not occur with this hand: the optimum moves
    # the rod along the fingers until each finger, within its limits, touches it.
    plan = _plan(0.002)
    for f in LONG_FINGERS:
        fp = plan.fingers[f]
        _, clear = _finger_grid(f, plan.d, 0.002, np.array([fp.mcp]), np.array([fp.pip]))
        assert -1e-9 <= clear.min() <= 1e-6, f


def test_no_feasible_placement_is_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    import grasp_planner.planner as planner

    monkeypatch.setattr(planner, "minimize_coupled", lambda *a, **k: None)
    with pytest.raises(NoGraspError, match="coupled formulation: no placement"):
        plan_grasp(HAND, CENTER, UP, 0.02, formulation="coupled", alpha_mode="fixed")


def test_infeasible_lower_limits_are_flagged() -> None:
    # The lower-limit posture inside the object: that finger has no feasible posture there.
    from grasp_planner.coupled import solve_fingers

    lim = dict(HAND.joint_limits)
    lim["mcp"] = (math.radians(60.0), math.radians(85.0))
    stiff = replace(HAND, joint_limits=lim)
    d = float(HAND.fingers["middle"].mcp[2]) + 0.03
    sol = solve_fingers(stiff, np.array([d]), np.array([0.0]), np.array([0.02]), _options())
    assert not sol.ok.all()


def _options():  # type: ignore[no-untyped-def]
    from grasp_planner.planner import default_planner_config

    return default_planner_config().coupled


def test_unknown_formulation() -> None:
    with pytest.raises(PlanningError, match="unknown formulation 'wrapped'"):
        plan_grasp(HAND, CENTER, UP, 0.02, formulation="wrapped")


def test_markers_show_contacts_and_normals() -> None:
    from builtin_interfaces.msg import Time
    from grasp_planner.contacts import plan_contacts
    from grasp_planner.markers import plan_markers
    from grasp_planner.service import ServiceSettings, default_parameters

    style = ServiceSettings.from_parameters(default_parameters()).markers
    plan = _plan(CASES["A"])
    contacts = plan_contacts(HAND, plan, 1e-4)
    arr = plan_markers(plan, "world", Time(), style, contacts=[(c.point, c.normal) for c in contacts])
    spheres = [m for m in arr.markers if m.ns == "contacts"]
    arrows = [m for m in arr.markers if m.ns == "normals"]
    assert len(spheres) == 1 and len(spheres[0].points) == len(contacts) == 9
    assert len(arrows) == 9
    for a, c in zip(arrows, contacts, strict=True):
        p0, p1 = (np.array([p.x, p.y, p.z]) for p in a.points)
        assert np.allclose(p0, c.point)
        assert np.allclose((p1 - p0) / np.linalg.norm(p1 - p0), c.normal)
        # the normal points out of the object: away from the axis
        rel = p0 - plan.center_world
        radial = rel - (rel @ plan.axis_world) * plan.axis_world
        assert np.linalg.norm(radial) == pytest.approx(plan.radius, abs=1e-12)
        assert np.allclose(radial / plan.radius, c.normal)


def _mcp_problems(r: float, alpha: float):  # type: ignore[no-untyped-def]
    from grasp_planner import coupled

    h = coupled._hand(HAND)
    d = np.linspace(0.05, 0.17, 61)
    P = coupled._problems(h, d, np.full(d.size, alpha), np.full(d.size, r))
    n = P.q01.size
    return coupled, h, P, np.full(n, h.mcp_lim[0]), np.full(n, h.mcp_lim[1])


@pytest.mark.parametrize("r, alpha", [(0.0224, 0.0), (0.0158, 0.0), (0.035, math.radians(15.0)),
                                      (0.013, math.radians(-20.0))])
def test_proximal_contact_closed_form_equals_the_certified_search(r: float, alpha: float) -> None:
    # Where the proximal link limits the MCP, the closed form (a quadratic in tan MCP) is the search's
    # boundary; elsewhere the search ends earlier (another link) or the closed form has no root.
    coupled, h, P, lo, hi = _mcp_problems(r, alpha)
    closed = coupled._proximal_contact(h, P, lo, hi)
    K = coupled._mcp_links(h, P)
    cert = coupled._first_boundary(lambda x, i: coupled._clearances(K, x, i), lo, hi, coupled._clearances(K, lo),
                                   np.cumsum(h.a), 1e-12, 100)
    c = coupled._clearances(K, cert)
    wx, wy = coupled._w(P, np.sin(cert), np.cos(cert))
    foot = -(P.q01 * wx + P.q02 * wy) / (h.a[0] * (wx * wx + wy * wy))  # 0..1: along the link, not its end
    proximal_limits = (np.abs(c[0]) < 1e-9) & (c[1:].min(axis=0) > 1e-6) & (cert < hi) & (foot > 1e-6) & (
        foot < 1.0 - 1e-6)
    assert proximal_limits.sum() >= 10
    assert np.all(np.isfinite(closed[proximal_limits]))
    assert np.max(np.abs(closed[proximal_limits] - cert[proximal_limits])) < 1e-9
    # never a root before the first boundary: the proximal link clears the object up to it
    fin = np.isfinite(closed)
    assert np.all(closed[fin] >= cert[fin] - 1e-9)


@pytest.mark.parametrize("r, alpha", [(0.0224, 0.0), (0.0158, 0.0), (0.035, math.radians(15.0)),
                                      (0.013, math.radians(-20.0))])
def test_every_links_contact_equation_gives_the_certified_boundary(r: float, alpha: float) -> None:
    # With the PIP at its lower limit each contact (a joint at its links' distance, a link's line with its
    # foot on the link) is a trigonometric polynomial of degree 2 in the MCP; the first of their roots is
    # the search's boundary wherever a link touches before the MCP's limit, whichever link it is.
    coupled, h, P, lo, hi = _mcp_problems(r, alpha)
    K = coupled._mcp_links(h, P)
    cert = coupled._first_boundary(lambda x, i: coupled._clearances(K, x, i), lo, hi, coupled._clearances(K, lo),
                                   np.cumsum(h.a), 1e-12, 100)
    closed = coupled._mcp_contacts(K, h.mcp_lim[0], h.mcp_lim[1])
    touches = cert < hi
    limiting = np.argmin(np.abs(coupled._clearances(K, cert)), axis=0)
    assert touches.sum() >= 20 and np.unique(limiting[touches]).size >= 2  # not only the proximal link
    assert np.all(np.isfinite(closed[touches]))
    assert np.max(np.abs(closed[touches] - cert[touches])) < 1e-9
    assert np.all(np.isnan(closed[~touches]) | (closed[~touches] >= hi[~touches] - 1e-9))


@pytest.mark.parametrize("r, alpha", [(0.0224, 0.0), (0.035, math.radians(15.0)), (0.013, math.radians(-20.0))])
def test_the_middle_and_distal_links_contact_equations_give_the_certified_pip_boundary(r: float, alpha: float) -> None:
    # At the MCP bound the PIP's boundary is a contact of the middle link (line or DIP) or the distal link
    # (line or TIP); their equations' first root (sampled, Newton-polished) is the certified search's.
    coupled, h, P, _, _ = _mcp_problems(r, alpha)
    Km = coupled._mcp_links(h, P)
    lo_m = np.full(P.q01.size, h.mcp_lim[0])
    mcp = coupled._first_boundary(lambda x, i: coupled._clearances(Km, x, i), lo_m, np.full(P.q01.size, h.mcp_lim[1]),
                                  coupled._clearances(Km, lo_m), np.cumsum(h.a), 1e-12, 100)
    K = coupled._pip_links(h, P, np.sin(mcp), np.cos(mcp))
    lo, hi = np.full(mcp.size, h.pip_lim[0]), np.full(mcp.size, h.pip_lim[1])
    f_lo = coupled._clearances(K, lo)
    cert = coupled._first_boundary(lambda x, i: coupled._clearances(K, x, i), lo, hi, f_lo,
                                   np.array([h.a[1], h.a[1] + 2.0 * h.a[2]]), 1e-12, 100)
    closed = coupled._pip_contacts(K, h.pip_lim[0], h.pip_lim[1])
    touches = (f_lo.min(axis=0) > 1e-9) & (cert < hi)
    assert touches.sum() >= 20
    hit = np.abs(closed[touches] - cert[touches]) < 1e-9
    assert hit.mean() >= 0.95  # a guess: two Newton steps leave a few off (the search still finds them)


def test_the_guess_does_not_change_the_boundary() -> None:
    # The certificate decides: a wrong guess (too early, too late, off the range) costs rounds only.
    coupled, h, P, lo, hi = _mcp_problems(0.0224, 0.1)
    K = coupled._mcp_links(h, P)
    def fn(x, i):  # type: ignore[no-untyped-def]
        return coupled._clearances(K, x, i)

    f_lo = coupled._clearances(K, lo)
    ref = coupled._first_boundary(fn, lo, hi, f_lo, np.cumsum(h.a), 1e-12, 100)
    rng = np.random.default_rng(3)
    for guess in (ref - 0.2, ref + 0.3, ref + rng.normal(0.0, 1e-5, ref.size), np.full(ref.size, -1.0)):
        got = coupled._first_boundary(fn, lo, hi, f_lo, np.cumsum(h.a), 1e-12, 100, guess)
        assert np.max(np.abs(got - ref)) < 1e-11

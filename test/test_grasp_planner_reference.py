"""The planner against the design note's reference numbers, the planar closed form and Table I."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from grasp_common.hand_model import LONG_FINGERS, Finger, load_hand
from grasp_planner.planner import plan_grasp
from grasp_planner.wrapping import chain_params, objective, wrap
from scipy.optimize import minimize_scalar

HAND = load_hand()
CENTER = np.array([-0.051, -0.257, 0.0])  # object centre W of the reference numbers
UP = np.array([0.0, 0.0, 1.0])  # upright cylinder: alpha = 0 on the MIT-Manus
FOUR = ("index", "middle", "ring", "little")

# Design note, "Reference numbers": (r, fingers, d mm, CMC_W m, f m or None, MCP deg, PIP deg).
REFERENCE = {
    "A four": (0.0224, FOUR, 108.70, (-0.1059, -0.1483, -0.0100), 0.26710,
               (44.4, 56.0, 50.5, 32.4), (55.1, 52.7, 53.4, 50.0)),
    "B four": (0.0236, FOUR, 108.74, (-0.1071, -0.1483, -0.0100), 0.26608,
               (43.9, 55.2, 49.8, 32.1), (52.9, 50.5, 51.2, 47.9)),
    "C four": (0.0158, FOUR, 108.37, (-0.0993, -0.1486, -0.0100), 0.27437,
               (47.9, 61.1, 54.8, 34.2), (69.7, 66.6, 67.5, 63.7)),
    "A little": (0.0224, ("little",), 94.59, (-0.1059, -0.1624, -0.0100), None,
                 (60.7, 73.2, 67.3, 45.1), (49.8, 40.7, 44.1, 54.3)),
    "C little": (0.0158, ("little",), 94.13, (-0.0993, -0.1629, -0.0100), None,
                 (66.5, 80.3, 73.8, 48.8), (62.9, 51.6, 56.0, 68.6)),
}

# The paper's Table I, optimal angles (deg), fingers index, middle, ring, little. Case B's MCP
# row is a copy of its effective PIP row (erratum 9) and is left out of comparisons.
TABLE_I = {
    "A": (0.0224, (61.4, 74.6, 67.4, 44.1), (49.8, 38.9, 45.5, 55.1)),
    "B": (0.0236, None, (47.8, 37.4, 43.6, 52.9)),
    "C": (0.0158, (66.7, 81.2, 73.4, 47.2), (63.4, 49.9, 58.1, 69.8)),
}


def _angles(plan, kind: str) -> np.ndarray:
    return np.degrees([plan.joints[f"{f}_{kind}"] for f in LONG_FINGERS])


@pytest.mark.parametrize("case", sorted(REFERENCE))
def test_reference_numbers(case: str) -> None:
    r, fingers, d_mm, cmc, f, mcp, pip = REFERENCE[case]
    plan = plan_grasp(HAND, CENTER, UP, r, fingers=fingers, alpha_mode="fixed")
    assert plan.alpha == 0.0
    assert plan.d * 1000 == pytest.approx(d_mm, abs=0.5)
    assert np.allclose(plan.cmc_world, cmc, atol=0.0005)
    if f is not None:
        assert plan.objective == pytest.approx(f, abs=0.00005)
    assert np.allclose(_angles(plan, "mcp"), mcp, atol=0.3)
    assert np.allclose(_angles(plan, "pip"), pip, atol=0.3)
    assert plan.palm_offset == pytest.approx(r + HAND.t[0])


# -- the planar idealisation ------------------------------------------------------------------
def _planar_hand():
    fingers = {n: Finger(n, f.mcp, 0.0) for n, f in HAND.fingers.items()}
    return replace(HAND, fingers=fingers)


def _closed_form(hand, d: float, r: float) -> tuple[float, np.ndarray, np.ndarray]:
    """Eqs 2-4 corrected (design note): f, MCP and PIP angles for rho = alpha = 0."""
    a1, a2 = hand.a[0], hand.a[1]
    R0, R1, R2 = r + hand.t[0], r + hand.t[1], r + hand.t[2]
    f = 0.0
    mcp, pip = [], []
    for name in LONG_FINGERS:
        delta = hand.fingers[name].mcp[2] - d
        D0 = math.sqrt(delta**2 + R0**2)
        D1 = math.sqrt((a1 - math.sqrt(D0**2 - R1**2)) ** 2 + R1**2)
        D2 = math.sqrt((a2 - math.sqrt(D1**2 - R2**2)) ** 2 + R2**2)
        f += D0 + D1 + D2 - 3 * r
        mcp.append(math.atan2(delta, R0) + math.acos(R1 / D0))
        pip.append(math.atan2(a1 - math.sqrt(D0**2 - R1**2), R1) + math.acos(R2 / D1))
    return f, np.array(mcp), np.array(pip)


@pytest.mark.parametrize("r", [0.012, 0.0158, 0.0224, 0.03, 0.04])
def test_planar_idealisation_equals_the_closed_form(r: float) -> None:
    hand = _planar_hand()
    p = chain_params(hand)
    for d in (0.06, 0.09, 0.1087, 0.13, 0.16):
        f_cf, mcp_cf, pip_cf = _closed_form(hand, d, r)
        assert objective(p, d, 0.0, r) == pytest.approx(f_cf, abs=1e-9)
        w = wrap(p, d, 0.0, r)
        assert np.allclose(w.mcp, mcp_cf, atol=1e-9, rtol=0)
        assert np.allclose(w.pip, pip_cf, atol=1e-9, rtol=0)
    # And the optimum: the planner's d* and f* against a tight scalar minimization of eq. 2-4.
    res = minimize_scalar(lambda d: _closed_form(hand, d, r)[0], bracket=(0.09, 0.11, 0.13),
                          method="brent", options={"xtol": 1e-12})
    plan = plan_grasp(hand, CENTER, UP, r, fingers=FOUR, alpha_mode="fixed")
    assert plan.objective == pytest.approx(res.fun, abs=1e-9)
    assert plan.d == pytest.approx(res.x, abs=1e-6)
    _, mcp_cf, pip_cf = _closed_form(hand, plan.d, r)
    assert np.allclose(np.radians(_angles(plan, "mcp")), mcp_cf, atol=1e-9, rtol=0)
    assert np.allclose(np.radians(_angles(plan, "pip")), pip_cf, atol=1e-9, rtol=0)


# -- Table I ----------------------------------------------------------------------------------
def _rms(a, b) -> float:
    return float(np.sqrt(np.mean((np.asarray(a) - np.asarray(b)) ** 2)))


def test_table_one_comparison_for_both_objective_modes() -> None:
    """Prints planned angles against Table I; checks erratum 11's claim both ways.

    The stated objective (all four fingers) places the MCPs around the axis and gives MCP angles
    15-25 deg below Table I: large differences, the documented discrepancy. The sum over the
    little finger alone reproduces Table I (rms under 1.5 deg for MCP and for PIP, cases A, C).
    """
    lines = ["", "Table I comparison (deg; index, middle, ring, little; planned - Table I)"]
    rms: dict[str, dict[str, list[float]]] = {}
    for mode, fingers in (("four fingers", FOUR), ("little only", ("little",))):
        rms[mode] = {"mcp": [], "pip": []}
        for case, (r, mcp_t, pip_t) in TABLE_I.items():
            plan = plan_grasp(HAND, CENTER, UP, r, fingers=fingers, alpha_mode="fixed")
            mcp, pip = _angles(plan, "mcp"), _angles(plan, "pip")
            for kind, mine, paper in (("MCP", mcp, mcp_t), ("PIP", pip, pip_t)):
                if paper is None:
                    lines.append(f"  {mode:13s} {case} {kind}: planned {np.round(mine, 1)}  (Table I row is erratum 9)")
                    continue
                diff = mine - np.array(paper)
                lines.append(
                    f"  {mode:13s} {case} {kind}: planned {np.round(mine, 1)}  Table I {np.array(paper)}  "
                    f"diff {np.round(diff, 1)}  rms {_rms(mine, paper):.2f}"
                )
                if case in ("A", "C"):
                    rms[mode][kind.lower()].extend(diff.tolist())
            lines.append(f"  {mode:13s} {case} d = {plan.d * 1000:.2f} mm, CMC_W = {np.round(plan.cmc_world, 4)}")
    summary = {m: {k: float(np.sqrt(np.mean(np.square(v)))) for k, v in kinds.items()} for m, kinds in rms.items()}
    lines.append(f"  rms over cases A and C: {summary}")
    print("\n".join(lines))
    # Little finger only: Table I reproduced.
    assert summary["little only"]["mcp"] < 1.5
    assert summary["little only"]["pip"] < 1.5
    # Four fingers (the paper's stated objective): MCP angles far below Table I's.
    assert summary["four fingers"]["mcp"] > 10.0
    plan = plan_grasp(HAND, CENTER, UP, TABLE_I["A"][0], fingers=FOUR, alpha_mode="fixed")
    assert np.all(_angles(plan, "mcp") < np.array(TABLE_I["A"][1]) - 10.0)


def _literal_chain(hand, name: str, d: float, alpha: float, r: float) -> tuple[list[np.ndarray], list[float]]:
    """The design note's steps 1-4 written out in 3-D, one joint at a time (atan2, asin, lift-back)."""
    ca, sa = math.cos(alpha), math.sin(alpha)
    centre = np.array([r + hand.t[0], hand.y_ref, d])
    e1, e2 = np.array([1.0, 0.0, 0.0]), np.array([0.0, -sa, ca])
    f = hand.fingers[name]
    h = np.array([math.cos(f.rho), math.sin(f.rho), 0.0])
    J = f.mcp.copy()
    pts, phis = [J], []
    for k in (1, 2, 3):
        q = np.array([(J - centre) @ e1, (J - centre) @ e2])
        D = float(np.hypot(*q))
        theta = math.atan2(-q[0], -q[1]) - math.asin((r + hand.t[k]) / D)
        phi = math.atan2(ca * math.sin(theta), math.cos(f.rho) * math.cos(theta) + math.sin(f.rho) * sa * math.sin(theta))
        phis.append(phi)
        J = J + hand.a[k - 1] * (math.cos(phi) * np.array([0.0, 0.0, 1.0]) + math.sin(phi) * h)
        pts.append(J)
    return pts, phis


def test_hot_path_equals_the_literal_steps() -> None:
    rng = np.random.default_rng(11)
    p = chain_params(HAND)
    for _ in range(50):
        d, alpha, r = rng.uniform(0.06, 0.16), math.radians(rng.uniform(-30, 30)), rng.uniform(0.012, 0.04)
        w = wrap(p, d, alpha, r)
        total = 0.0
        for k, name in enumerate(LONG_FINGERS):
            pts, phis = _literal_chain(HAND, name, d, alpha, r)
            assert np.allclose(w.phi[k], phis, atol=1e-12, rtol=0)
            assert np.allclose(w.points[k, :3], pts[:3], atol=1e-12, rtol=0)
            u = np.array([0.0, math.cos(alpha), math.sin(alpha)])
            centre = np.array([r + HAND.t[0], HAND.y_ref, d])
            total += sum(np.linalg.norm(np.cross(q - centre, u)) - r for q in pts[:3])
        assert objective(p, d, alpha, r) == pytest.approx(total, abs=1e-12)

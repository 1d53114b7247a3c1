"""Benchmark: grasp planning time, the vectorized planner against a straightforward implementation.

The straightforward implementation is what a port of the paper's MATLAB would look like: scipy's
Nelder-Mead with fminsearch's default tolerances (TolX = TolFun = 1e-4) over an objective that
loops over the fingers in Python and wraps each finger literally with the design note's steps 1-4
(3-D points, atan2/asin, lift-back), from one start (alpha fixed) or three starts (alpha free, the
objective being flat in alpha). It comes in two flavours: numpy 3-vectors (the literal port: the
issue's baseline, what a port of MATLAB vector code looks like) and the same arithmetic on Python
floats with the math module (a hand-tuned scalar rewrite, the fastest scalar Python; a much
stronger reference for single plans, printed for comparison, not a target). All run in this one
process on the same random objects (radii 12-40 mm, centres in the MIT-Manus workspace, axes
inclined up to +-20 deg in the palm plane) and must reach the same optimum (|delta f| <= 1e-6 m;
the exit code is 1 otherwise).

Figures: time per plan (median, p90) for alpha fixed and alpha free, single calls
(``plan_grasp``) and a batch (``plan_batch``), and the speed-up over the straightforward version.
Targets (issue 3): alpha fixed <= 1 ms median, alpha free <= 5 ms, batch >= 5,000 plans/s with
alpha fixed, >= 20x faster than the straightforward implementation (the literal port). Issue 12
adds the coupled formulation (alpha fixed, single plans: target <= 5 ms median) and the grasp
quality of a plan's contacts (``grasp_planner.contacts.analyse``: clearances, contacts and the
Ferrari-Canny hull; target <= 10 ms median; qhull's hull of the same wrenches alone is timed too:
the floor of an exact quality with qhull). Wall-clock figures depend on the machine and its
load; the ratios are what compare.

Run: ``.venv/bin/python bench/bench_planner.py [--quick] [--objects N] [--batch N] [--seed S]``.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass

import numpy as np
from grasp_common.hand_model import HandModel, load_hand
from grasp_planner.contacts import analyse
from grasp_planner.planner import plan_batch, plan_grasp
from grasp_planner.quality import contact_wrenches, torque_scale, wrench_hull
from grasp_planner.settings import load_planner_config
from scipy.optimize import minimize

TOL_F = 1e-6  # m: both implementations must agree on the optimum this well


# -- the straightforward implementation -----------------------------------------------------
def straightforward_objective_numpy(hand: HandModel, fingers: tuple[str, ...], d: float, alpha: float, r: float) -> float:
    """f(d, alpha) by the design note's steps, one finger and one joint at a time (numpy 3-vectors)."""
    ca, sa = np.cos(alpha), np.sin(alpha)
    centre = np.array([r + hand.t[0], hand.y_ref, d])
    e1 = np.array([1.0, 0.0, 0.0])
    e2 = np.array([0.0, -sa, ca])
    z = np.array([0.0, 0.0, 1.0])
    total = 0.0
    for name in fingers:
        f = hand.fingers[name]
        cr, sr = np.cos(f.rho), np.sin(f.rho)
        h = np.array([cr, sr, 0.0])
        J = f.mcp.copy()
        for k in range(3):
            q = np.array([np.dot(J - centre, e1), np.dot(J - centre, e2)])
            D = float(np.linalg.norm(q))
            total += D - r
            if k == 2:
                break
            R = r + hand.t[k + 1]
            if D < R or D < r + hand.t[k] - 1e-12:
                return math.inf
            theta = np.arctan2(-q[0], -q[1]) - np.arcsin(R / D)
            phi = np.arctan2(ca * np.sin(theta), cr * np.cos(theta) + sr * sa * np.sin(theta))
            J = J + hand.a[k] * (np.cos(phi) * z + np.sin(phi) * h)
    return float(total)


def straightforward_objective(hand: HandModel, fingers: tuple[str, ...], d: float, alpha: float, r: float) -> float:
    """f(d, alpha) by the design note's steps, one finger and one joint at a time (math module)."""
    a1, a2, _ = (float(v) for v in hand.a)
    t = [float(v) for v in hand.t]
    ca, sa = math.cos(alpha), math.sin(alpha)
    centre = (r + t[0], hand.y_ref, d)
    e2 = (0.0, -sa, ca)
    total = 0.0
    for name in fingers:
        f = hand.fingers[name]
        cr, sr = math.cos(f.rho), math.sin(f.rho)
        J = [float(v) for v in f.mcp]
        for k, length in ((1, a1), (2, a2), (3, 0.0)):
            rel = [J[i] - centre[i] for i in range(3)]
            q1 = rel[0]
            q2 = rel[1] * e2[1] + rel[2] * e2[2]
            D = math.hypot(q1, q2)
            total += D - r
            if k == 3:
                break
            R = r + t[k]
            if D < R or D < r + t[k - 1] - 1e-12:
                return math.inf
            theta = math.atan2(-q1, -q2) - math.asin(R / D)
            phi = math.atan2(ca * math.sin(theta), cr * math.cos(theta) + sr * sa * math.sin(theta))
            step = (math.sin(phi) * cr, math.sin(phi) * sr, math.cos(phi))
            J = [J[i] + length * step[i] for i in range(3)]
    return total


FMINSEARCH_OPTIONS = {"xatol": 1e-4, "fatol": 1e-4, "maxiter": 5000}  # fminsearch's TolX, TolFun


def straightforward_plan(hand: HandModel, fingers: tuple[str, ...], alpha_obj: float, r: float, free: bool,
                         bounds: tuple[float, float], objective=straightforward_objective) -> tuple[float, float, float]:
    """Nelder-Mead from the middle finger's MCP level (and alpha starts lo, 0, hi when free)."""
    d0 = float(hand.fingers[hand.reference_finger].mcp[2])
    opts = FMINSEARCH_OPTIONS
    if not free:
        res = minimize(lambda x: objective(hand, fingers, x[0], alpha_obj, r), [d0],
                       method="Nelder-Mead", options=opts)
        return float(res.x[0]), alpha_obj, float(res.fun)
    best = (math.inf, math.nan, math.nan)
    for a0 in (bounds[0], 0.0, bounds[1]):
        res = minimize(lambda x: objective(hand, fingers, x[0], x[1], r), [d0, a0],
                       method="Nelder-Mead", bounds=[(None, None), bounds], options=opts)
        if res.fun < best[0]:
            best = (float(res.fun), float(res.x[0]), float(res.x[1]))
    return best[1], best[2], best[0]


# -- measuring --------------------------------------------------------------------------------
@dataclass
class Row:
    case: str
    impl: str
    times: np.ndarray  # seconds per plan
    speedup: float | None = None  # against the literal (numpy) port
    speedup_math: float | None = None  # against the math-module flavour
    max_df: float | None = None

    @property
    def median_ms(self) -> float:
        return float(np.median(self.times) * 1e3)

    @property
    def p90_ms(self) -> float:
        return float(np.percentile(self.times, 90) * 1e3)


def objects(n: int, seed: int, hand: HandModel) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    centres = np.c_[rng.uniform(-0.2, 0.2, n), rng.uniform(-0.2, 0.2, n), np.zeros(n)]
    alphas = np.radians(rng.uniform(-20.0, 20.0, n))
    axes = (hand.R_WH @ np.stack([np.zeros(n), np.cos(alphas), np.sin(alphas)])).T
    radii = rng.uniform(0.012, 0.040, n)
    return centres, axes, radii, alphas


def run(n_single: int, n_batch: int, n_ref: int, batch_reps: int, seed: int) -> tuple[list[Row], bool]:
    hand = load_hand()
    cfg = load_planner_config()
    fingers = cfg.fingers
    bounds = cfg.alpha_bounds
    C, A, R, AL = objects(max(n_single, n_batch), seed, hand)
    rows: list[Row] = []
    agree = True
    for mode in ("fixed", "free"):
        free = mode == "free"
        # Warm-up (imports, caches).
        plan_grasp(hand, C[0], A[0], R[0], alpha_mode=mode)
        # Single calls.
        ts, fs = [], []
        for i in range(n_single):
            t0 = time.perf_counter()
            p = plan_grasp(hand, C[i], A[i], R[i], alpha_mode=mode)
            ts.append(time.perf_counter() - t0)
            fs.append(p.objective)
        single = Row(f"alpha {mode}, single", "vectorized (plan_grasp)", np.array(ts))
        # Batch.
        bt = []
        for _ in range(batch_reps):
            t0 = time.perf_counter()
            b = plan_batch(hand, C[:n_batch], A[:n_batch], R[:n_batch], alpha_mode=mode)
            bt.append((time.perf_counter() - t0) / n_batch)
        batch = Row(f"alpha {mode}, batch of {n_batch}", "vectorized (plan_batch)", np.array(bt))
        # The straightforward implementations on the first n_ref objects.
        refs = []
        for label, fun in (("numpy 3-vectors", straightforward_objective_numpy), ("math module", straightforward_objective)):
            rt, dfs = [], []
            for i in range(n_ref):
                t0 = time.perf_counter()
                _, _, f_ref = straightforward_plan(hand, fingers, float(AL[i]), float(R[i]), free, bounds, fun)
                rt.append(time.perf_counter() - t0)
                dfs.append(abs(f_ref - fs[i]))
                dfs.append(abs(f_ref - b.objective[i]))
            ref = Row(f"alpha {mode}, single", f"straightforward: Nelder-Mead, per-finger loop, {label}", np.array(rt))
            ref.max_df = float(max(dfs))
            agree &= ref.max_df <= TOL_F
            refs.append(ref)
        for row in (single, batch):
            row.speedup = refs[0].median_ms / row.median_ms
            row.speedup_math = refs[1].median_ms / row.median_ms
        rows += [single, batch, *refs]
    # The coupled formulation (alpha fixed) and the quality of its plans' contacts.
    n_c = max(3, n_single // 10)
    plan_grasp(hand, C[0], A[0], R[0], alpha_mode="fixed", formulation="coupled")
    tc, tq, th = [], [], []
    for i in range(n_c):
        t0 = time.perf_counter()
        p = plan_grasp(hand, C[i], A[i], R[i], alpha_mode="fixed", formulation="coupled")
        t1 = time.perf_counter()
        a = analyse(hand, p, cfg.contact_tolerance, 0.0, cfg.mu, cfg.friction_edges)
        tq.append(time.perf_counter() - t1)
        tc.append(t1 - t0)
        # the floor of the quality: qhull's hull of the same wrenches alone
        W = contact_wrenches(np.array([c.point for c in a.contacts]), np.array([c.normal for c in a.contacts]),
                             p.center_world, p.axis_world, cfg.mu, torque_scale(p.radius), cfg.friction_edges)
        t2 = time.perf_counter()
        wrench_hull(W)
        th.append(time.perf_counter() - t2)
    rows.append(Row("coupled, alpha fixed, single", "vectorized (plan_grasp, formulation coupled)", np.array(tc)))
    rows.append(Row("quality of a coupled plan", "grasp_planner.contacts.analyse (9 contacts, 8 edges)", np.array(tq)))
    rows.append(Row("quality: its 6-D hull alone", "qhull (72 wrenches, Qx, untriangulated; the floor)", np.array(th)))
    return rows, agree


def table(rows: list[Row]) -> str:
    out = [
        "| case | implementation | median per plan (ms) | p90 (ms) | plans/s (median) | speed-up vs numpy port "
        "| speed-up vs math port | max abs(delta f) vs planner (m) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        sp = f"{r.speedup:.1f}x" if r.speedup is not None else ""
        sm = f"{r.speedup_math:.1f}x" if r.speedup_math is not None else ""
        df = f"{r.max_df:.1e}" if r.max_df is not None else ""
        out.append(
            f"| {r.case} | {r.impl} | {r.median_ms:.3f} | {r.p90_ms:.3f} | {1e3 / r.median_ms:,.0f} | {sp} | {sm} | {df} |"
        )
    return "\n".join(out)


def targets(rows: list[Row]) -> str:
    by = {(r.case.split(",")[0], r.impl.split()[0], "batch" in r.case): r for r in rows if r.impl.startswith("vector")}
    fs, ff = by[("alpha fixed", "vectorized", False)], by[("alpha free", "vectorized", False)]
    fb, fbf = by[("alpha fixed", "vectorized", True)], by[("alpha free", "vectorized", True)]
    coupled = next(r for r in rows if r.case == "coupled, alpha fixed, single")
    quality = next(r for r in rows if r.case.startswith("quality of"))
    hull = next(r for r in rows if r.case.startswith("quality: its"))
    sp = [fs.speedup or 0.0, ff.speedup or 0.0, fb.speedup or 0.0, fbf.speedup or 0.0]
    sm = [fs.speedup_math or 0.0, ff.speedup_math or 0.0, fb.speedup_math or 0.0, fbf.speedup_math or 0.0]
    checks = [
        (f"alpha fixed single median {fs.median_ms:.3f} ms <= 1 ms", fs.median_ms <= 1.0),
        (f"alpha free single median {ff.median_ms:.3f} ms <= 5 ms", ff.median_ms <= 5.0),
        (f"alpha fixed batch {1e3 / fb.median_ms:,.0f} plans/s >= 5,000", 1e3 / fb.median_ms >= 5000.0),
        (f"coupled, alpha fixed, single median {coupled.median_ms:.3f} ms <= 5 ms", coupled.median_ms <= 5.0),
        (f"quality of a plan's contacts median {quality.median_ms:.3f} ms <= 10 ms (qhull's hull alone "
         f"{hull.median_ms:.3f} ms: the floor of an exact quality with qhull)", quality.median_ms <= 10.0),
        ("speed-up >= 20x over the straightforward implementation (the literal numpy port), single and batch "
         f"(fixed {sp[0]:.1f}x / {sp[2]:.0f}x, free {sp[1]:.0f}x / {sp[3]:.0f}x)", min(sp) >= 20.0),
    ]
    lines = [f"- {'met' if ok else 'NOT met'}: {text}" for text, ok in checks]
    lines.append("- for reference, not a target: against the hand-tuned math-module port, single and batch "
                 f"(fixed {sm[0]:.1f}x / {sm[2]:.0f}x, free {sm[1]:.1f}x / {sm[3]:.0f}x)")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a short run")
    ap.add_argument("--objects", type=int, default=None, help="single plans per mode")
    ap.add_argument("--batch", type=int, default=None, help="objects per batch")
    ap.add_argument("--reference", type=int, default=None, help="straightforward plans per mode")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)
    n_single = args.objects or (60 if args.quick else 400)
    n_batch = args.batch or (500 if args.quick else 2000)
    n_ref = min(args.reference or (8 if args.quick else 40), n_single)
    reps = 3 if args.quick else 7
    rows, agree = run(n_single, n_batch, n_ref, reps, args.seed)
    print(f"Grasp planner: {n_single} single plans, batches of {n_batch} (x{reps}), {n_ref} straightforward "
          "plans per mode; hand DLR-HIT-Hand II, objective over index, middle, ring, little.\n")
    print(table(rows))
    print()
    print(targets(rows))
    print(f"- {'met' if agree else 'NOT met'}: same optimum as the straightforward implementation "
          f"(|delta f| <= {TOL_F:g} m)")
    return 0 if agree else 1


if __name__ == "__main__":
    sys.exit(main())

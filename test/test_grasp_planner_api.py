"""The planner's public API: results, limits, modes, batch, errors, settings."""

from __future__ import annotations

import math
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest
from grasp_common.config import ConfigError, node_parameters
from grasp_common.geometry import matrix_from_quat
from grasp_common.hand_model import JOINT_NAMES, LONG_FINGERS, HandModel, load_hand
from grasp_planner.planner import max_radius, plan_batch, plan_grasp
from grasp_planner.settings import PlannerConfig, load_planner_config

from grasp_planner import errors as E

HAND = load_hand()
CENTER = np.array([-0.051, -0.257, 0.0])
UP = np.array([0.0, 0.0, 1.0])
CFG = load_planner_config()


def tilted(alpha_deg: float) -> np.ndarray:
    a = math.radians(alpha_deg)
    return HAND.R_WH @ np.array([0.0, math.cos(a), math.sin(a)])


def test_plan_has_every_field() -> None:
    p = plan_grasp(HAND, CENTER, UP, 0.0224)
    assert set(p.joints) == set(JOINT_NAMES) and len(p.joint_positions()) == 20
    for j in ("abd", "mcp", "pip", "dip"):
        assert p.joints[f"thumb_{j}"] == pytest.approx(HAND.thumb_posture[j])
    assert set(p.fingers) == set(LONG_FINGERS)
    f = p.fingers["middle"]
    assert f.points_hand.shape == (4, 3) and f.points_world.shape == (4, 3)
    assert f.dip == f.pip and f.abd == 0.0 and f.in_objective
    assert f.dip_geometric > 0 and f.tip_clearance < 0  # DIP = PIP: the tip would penetrate (design note)
    assert any("penetrate" in w for w in p.warnings)
    assert p.orientation_xyzw.shape == (4,) and np.allclose(matrix_from_quat(p.orientation_xyzw), p.R_WH)
    assert np.allclose(p.R_WH, HAND.R_WH)
    # The start table's guess, its two grid neighbours, any descent steps, then 3 per stencil.
    assert p.iterations >= 1 and p.evaluations >= 3 + 3 * p.iterations and p.solve_time > 0
    assert p.limits_enforced is False and p.limit_violations == []
    assert p.alpha_mode == "fixed" and p.objective_fingers == ("index", "middle", "ring", "little")


def test_plans_built_field_by_field_have_every_field() -> None:
    # The single path and BatchPlan.plan fill the frozen dataclasses' __dict__ directly (planner._new).
    from dataclasses import fields

    from grasp_planner.planner import FingerPlan, GraspPlan

    for p in (plan_grasp(HAND, CENTER, UP, 0.0224), plan_batch(HAND, CENTER, UP, 0.0224).plan(0),
              plan_grasp(HAND, CENTER, UP, 0.0224, alpha_mode="free")):
        assert set(vars(p)) == {f.name for f in fields(GraspPlan)}
        for fp in p.fingers.values():
            assert set(vars(fp)) == {f.name for f in fields(FingerPlan)}


def test_defaults_come_from_planner_yaml() -> None:
    params = node_parameters("planner.yaml", "grasp_planner")
    assert CFG.fingers == tuple(params["fingers"])
    assert CFG.alpha_mode == params["alpha_mode"]
    assert CFG.alpha_bounds == pytest.approx(tuple(math.radians(b) for b in params["alpha_bounds_deg"]))
    assert CFG.solver.grid_d == params["solver.grid_d"]
    explicit = plan_grasp(HAND, CENTER, UP, 0.0224, alpha_mode=CFG.alpha_mode, fingers=CFG.fingers,
                          alpha_bounds=CFG.alpha_bounds, enforce_limits=CFG.enforce_limits, config=CFG)
    default = plan_grasp(None, CENTER, UP, 0.0224)
    assert default.d == explicit.d and default.objective == explicit.objective


def test_limit_violations_are_reported_not_clipped() -> None:
    # Case C with the stated objective: index, middle and ring PIP beyond the 65 deg limit.
    p = plan_grasp(HAND, CENTER, UP, 0.0158)
    hi = HAND.limits_of("index_pip")[1]
    assert p.limit_violations == ["index_pip", "index_dip", "middle_pip", "middle_dip", "ring_pip", "ring_dip"]
    assert p.joints["index_pip"] > hi and p.joints["index_dip"] == p.joints["index_pip"]
    assert any("index_pip" in w and "not clipped" in w for w in p.warnings)
    assert p.limits_enforced is False


def test_enforcing_the_limits() -> None:
    free = plan_grasp(HAND, CENTER, UP, 0.0158)
    p = plan_grasp(HAND, CENTER, UP, 0.0158, enforce_limits=True)
    assert p.limits_enforced is True and p.limit_violations == []
    for name in JOINT_NAMES:
        lo, hi = HAND.limits_of(name)
        assert lo <= p.joints[name] <= hi
    assert p.objective > free.objective
    # The constrained optimum: the feasible set's edge (a dense scan of d, design note hand).
    assert max(p.joints[f"{f}_pip"] for f in LONG_FINGERS) == pytest.approx(HAND.limits_of("pip")[1], abs=1e-6)
    # Nothing to constrain in case A: the same plan either way.
    a0 = plan_grasp(HAND, CENTER, UP, 0.0224)
    a1 = plan_grasp(HAND, CENTER, UP, 0.0224, enforce_limits=True)
    assert a1.d == pytest.approx(a0.d, abs=1e-9) and a1.limits_enforced


def test_enforcing_limits_with_alpha_free() -> None:
    p = plan_grasp(HAND, CENTER, UP, 0.0158, alpha_mode="free", enforce_limits=True)
    assert p.limit_violations == [] and p.limits_enforced
    q = plan_grasp(HAND, CENTER, UP, 0.0158, alpha_mode="fixed", enforce_limits=True)
    assert p.objective <= q.objective + 1e-12


def test_unsatisfiable_limits_raise_no_grasp() -> None:
    tight = replace(HAND, joint_limits={**HAND.joint_limits, "mcp": (math.radians(80), math.radians(85))})
    with pytest.raises(E.NoGraspError, match="joint inside its limits"):
        plan_grasp(tight, CENTER, UP, 0.0224, enforce_limits=True)
    b = plan_batch(tight, CENTER, UP, [0.0224, 0.03], enforce_limits=True)
    assert not b.ok.any() and "object 1" in b.messages[1] and np.isnan(b.d).all()
    with pytest.raises(E.NoGraspError):
        b.plan(0)


def test_axis_sign_does_not_matter() -> None:
    for axis in (UP, tilted(12.0)):
        p, m = plan_grasp(HAND, CENTER, axis, 0.02), plan_grasp(HAND, CENTER, -3.0 * axis, 0.02)
        assert p.alpha == pytest.approx(m.alpha, abs=1e-15) and p.d == pytest.approx(m.d, abs=1e-12)
        assert np.allclose(p.cmc_world, m.cmc_world, atol=1e-12)


def test_fixed_alpha_follows_the_axis_and_free_alpha_is_optimized() -> None:
    p = plan_grasp(HAND, CENTER, tilted(10.0), 0.0224, alpha_mode="fixed")
    assert p.alpha == pytest.approx(math.radians(10.0)) and np.allclose(p.R_WH, HAND.R_WH)
    q = plan_grasp(HAND, CENTER, tilted(10.0), 0.0224, alpha_mode="free")
    lo, hi = CFG.alpha_bounds
    assert lo <= q.alpha <= hi and q.objective <= p.objective
    # The hand is rotated about x_H so that the object axis has inclination alpha* in H.
    u = q.R_WH.T @ tilted(10.0)
    assert np.allclose(u, [0.0, math.cos(q.alpha), math.sin(q.alpha)], atol=1e-12)
    assert any("rotated" in w for w in q.warnings)
    # Narrow bounds are honoured (the optimum then sits on one).
    n = plan_grasp(HAND, CENTER, UP, 0.0224, alpha_mode="free", alpha_bounds=(-0.05, 0.05))
    assert n.alpha == pytest.approx(0.05) and any("bound" in w for w in n.warnings)


def test_nelder_mead_reaches_the_same_optimum() -> None:
    nm = replace(CFG.solver, method="nelder-mead")
    for mode in ("fixed", "free"):
        for fingers in (("index", "middle", "ring", "little"), ("little",)):
            a = plan_grasp(HAND, CENTER, tilted(5.0), 0.02, alpha_mode=mode, fingers=fingers)
            b = plan_grasp(HAND, CENTER, tilted(5.0), 0.02, alpha_mode=mode, fingers=fingers, solver=nm)
            assert abs(a.objective - b.objective) < 1e-9
            assert a.objective <= b.objective + 1e-12
            assert abs(a.d - b.d) < 1e-5


B86 = (-math.radians(86.0), math.radians(86.0))


@pytest.mark.parametrize("hand, fingers, bounds, r, a, n, margin", [
    # Found by two reviews of the start table (removed, issue 12): flat d profiles with two local
    # minima, where planning from sample objects' minima went wrong. The single plan evaluates the
    # whole grid, as the batch does: both find the same optimum.
    (HAND, ("little",), B86, 0.0060369472273837065, -0.23699734053396693, 12, 3.0),
    (HAND, ("index", "ring"), B86, 0.006040399687485369, 0.8187463544698119, 12, 3.0),
    (HAND, ("index", "middle", "ring"), (-1.1715633919514332, -0.8908588878752105), 0.012685230882848036,
     -1.118813552259257, 12, 3.0),
    (HAND, ("index",), (0.0, math.radians(86.0)), 0.006036947233414617, 0.12129156821940391, 12, 3.0),
    (HAND.mirrored(), ("middle", "ring"), (-math.radians(86.0), -math.radians(40.0)), 0.010060783451442618,
     -1.1360506767526726, 12, 3.0),
    (HAND, ("ring", "little"), (math.radians(60.0), math.radians(61.0)), 0.007547876275609378, 1.0478594701522428,
     16, 1.0),
    (HAND, ("middle", "little"), (1.2661703724762223, 1.2661703724762223), 0.012993053713059078, 1.2661703724762223,
     8, 3.0),
    # Thin links: inside one cell the minimum wanders 21 -> 20 -> {20, 22} -> 22; only the
    # cell's centre tells.
    (replace(HAND, t=np.r_[HAND.t[0], 0.008, 0.008, 0.008]), ("index", "ring", "little"),
     (0.3665191429188092, 0.3665191429188092), 0.03434595277271898, 0.3665191429188092, 16, 3.0),
    # t1 == t2 (a clamped kernel): kinked profiles, the table is not used for such a hand.
    (replace(HAND, t=np.r_[HAND.t[0], 0.005, 0.005, 0.005]), ("index", "middle", "little"),
     (math.radians(15.5), math.radians(25.5)), 0.03068434262814641, math.radians(20.5), 16, 3.0),
])
def test_two_valley_objects_single_equals_batch(
    hand: HandModel, fingers: tuple[str, ...], bounds: tuple[float, float], r: float, a: float, n: int, margin: float
) -> None:
    axis = hand.R_WH @ np.array([0.0, math.cos(a), math.sin(a)])
    kw = {"alpha_mode": "fixed", "fingers": fingers, "alpha_bounds": bounds}
    batch = plan_batch(hand, CENTER, axis, r, **kw).plan(0)
    p = plan_grasp(hand, CENTER, axis, r, **kw)
    assert abs(p.d - batch.d) < 1e-9 and abs(p.objective - batch.objective) < 1e-12
    assert p.evaluations > CFG.solver.grid_d  # the whole grid


def test_prepare_leaves_nothing_for_the_first_request() -> None:
    from grasp_planner import planner

    planner._single.cache_clear()
    planner.prepare(HAND, CFG)
    singles = planner._single.cache_info()
    assert singles.currsize == 1
    plan_grasp(HAND, CENTER, UP, 0.0224, config=CFG)
    assert planner._single.cache_info().misses == singles.misses


def test_batch_equals_single() -> None:
    rng = np.random.default_rng(5)
    n = 12
    centres = np.c_[rng.uniform(-0.2, 0.2, n), rng.uniform(-0.2, 0.2, n), np.zeros(n)]
    axes = np.array([tilted(a) for a in rng.uniform(-20, 20, n)])
    radii = rng.uniform(0.012, 0.04, n)
    for mode in ("fixed", "free"):
        b = plan_batch(HAND, centres, axes, radii, alpha_mode=mode)
        assert len(b) == n and b.ok.all() and b.joints.shape == (n, 20)
        for i in (0, 5, 11):
            s = plan_grasp(HAND, centres[i], axes[i], radii[i], alpha_mode=mode)
            assert abs(b.d[i] - s.d) < 1e-9 and abs(b.objective[i] - s.objective) < 1e-12
            assert np.allclose(b.cmc_world[i], s.cmc_world, atol=1e-9)
            assert np.allclose(b.joints[i], s.joint_positions(), atol=1e-7)
            assert b.plan(i).limit_violations == s.limit_violations


def test_batch_errors_name_the_object() -> None:
    centres = np.zeros((3, 3))
    with pytest.raises(E.InvalidRadiusError, match=r"object 2"):
        plan_batch(HAND, centres, UP, [0.02, 0.03, -0.01])
    with pytest.raises(E.NonFiniteInputError, match=r"object 1"):
        plan_batch(HAND, np.array([[0, 0, 0], [0, np.nan, 0], [0, 0, 0]]), UP, 0.02)
    with pytest.raises(E.InputShapeError, match="disagree"):
        plan_batch(HAND, centres, UP, [0.02, 0.03])


@pytest.mark.parametrize(
    ("kwargs", "error", "words"),
    [
        ({"center_world": [0.0, np.nan, 0.0]}, E.NonFiniteInputError, "centre"),
        ({"center_world": [0.0, 0.0]}, E.InputShapeError, "3-vector"),
        ({"axis_world": [np.inf, 0.0, 1.0]}, E.NonFiniteInputError, "axis"),
        ({"axis_world": [0.0, 0.0, 0.0]}, E.ZeroAxisError, "zero length"),
        ({"axis_world": [1.0, 0.0, 0.0]}, E.AxisOrientationError, "palm plane"),
        ({"radius": float("nan")}, E.NonFiniteInputError, "radius"),
        ({"radius": 0.0}, E.InvalidRadiusError, "> 0"),
        ({"radius": -0.02}, E.InvalidRadiusError, "> 0"),
        ({"radius": 0.2}, E.InvalidRadiusError, "too large"),
        ({"axis_world": tilted(40.0)}, E.AlphaBoundsError, "outside the allowed alpha bounds"),
        ({"alpha_bounds": (0.1, 0.3)}, E.AlphaBoundsError, "alpha = 0.00 deg"),
        ({"alpha_bounds": (0.3, 0.1)}, E.AlphaBoundsError, "lo <= hi"),
        ({"alpha_bounds": (-2.0, 0.1)}, E.AlphaBoundsError, "-90, 90"),
        ({"alpha_bounds": (float("nan"), 0.1)}, E.NonFiniteInputError, "finite"),
        ({"fingers": ("thumb",)}, E.FingerSetError, "unknown finger"),
        ({"fingers": ()}, E.FingerSetError, "at least one"),
        ({"fingers": ("ring", "ring")}, E.FingerSetError, "repeated"),
        ({"alpha_mode": "wobbly"}, E.PlanningError, "alpha_mode"),
    ],
)
def test_bad_requests_raise_specific_errors(kwargs: dict, error: type, words: str) -> None:
    args = {"center_world": CENTER, "axis_world": UP, "radius": 0.02, **kwargs}
    with pytest.raises(error, match=words) as info:
        plan_grasp(HAND, args.pop("center_world"), args.pop("axis_world"), args.pop("radius"), **args)
    assert isinstance(info.value, E.PlanningError) and isinstance(info.value, ValueError)


def test_maximum_radius() -> None:
    r_max = max_radius(HAND)
    assert 0.05 < r_max < 0.1
    plan_grasp(HAND, CENTER, UP, 0.98 * r_max)
    with pytest.raises(E.InvalidRadiusError, match="too large"):
        plan_grasp(HAND, CENTER, UP, 1.02 * r_max)


def test_settings_from_parameters_reject_bad_values() -> None:
    params = node_parameters("planner.yaml", "grasp_planner")
    assert PlannerConfig.from_parameters(params) == CFG
    for key, value, words in [
        ("fingers", ["index", "toe"], "fingers"),
        ("alpha_mode", "sideways", "alpha_mode"),
        ("alpha_bounds_deg", [10.0, -10.0], "alpha_bounds_deg"),
        ("solver.grid_d", 2, "grid_d"),
        ("solver.xtol_d", -1.0, "xtol_d"),
        ("solver.method", "simplex", "method"),
        ("enforce_limits", "yes", "enforce_limits"),
    ]:
        with pytest.raises(ConfigError, match=words):
            PlannerConfig.from_parameters({**params, key: value})
    missing = dict(params)
    missing.pop("solver.max_iter")
    with pytest.raises(ConfigError, match="solver.max_iter"):
        PlannerConfig.from_parameters(missing)


def test_pure_modules_do_not_import_rclpy() -> None:
    code = (
        "import sys\n"
        "import grasp_planner.planner, grasp_planner.optimizer, grasp_planner.wrapping, grasp_planner.objective\n"
        "import grasp_planner.settings, grasp_planner.errors, grasp_common.hand_model, grasp_common.geometry\n"
        "assert 'rclpy' not in sys.modules, 'rclpy imported'\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_settings_accept_ros_array_values() -> None:
    import array

    params = node_parameters("planner.yaml", "grasp_planner")
    cfg = PlannerConfig.from_parameters({**params, "alpha_bounds_deg": array.array("d", [-10.0, 10.0])})
    assert cfg.alpha_bounds == pytest.approx((math.radians(-10), math.radians(10)))


def test_another_hand_with_an_infeasible_region() -> None:
    # t0 < t1: near the axis the proximal link's tangent does not exist; the optimum sits on the
    # edge of the feasible set, found as a dense scan finds it.
    from grasp_planner.objective import Objective

    hand = replace(HAND, t=np.array([0.010, 0.020, 0.0136, 0.0136]))
    obj = Objective(hand, ("index", "middle", "ring", "little"), False, 0.0)
    d = np.linspace(-0.01, 0.23, 240001)
    f = obj(d, 0.0, 0.02)
    assert np.isinf(f).any()
    p = plan_grasp(hand, CENTER, UP, 0.02, alpha_mode="fixed")
    assert p.objective == pytest.approx(f.min(), abs=1e-9)
    for fp in p.fingers.values():
        assert fp.dist_mcp >= hand.t[1] - 1e-12  # the MCP must clear r + t1 for the tangent to exist

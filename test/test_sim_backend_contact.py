"""Finger-object contact of the simulation backend (pure modules, no ROS graph)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from grasp_common.arm_model import load_arm
from grasp_common.geometry import segment_axis_distance
from grasp_common.hand_model import JOINT_NAMES, LONG_FINGERS, load_hand
from hypothesis import given, settings
from hypothesis import strategies as st
from sim_backend.contact import ContactModel, ContactParameters, Cylinder, solve_lcp
from sim_backend.simulator import Simulator, build_simulator, default_parameters

P = default_parameters()
ARM = load_arm(str(P["arm_file"]))
HAND = load_hand(str(P["hand_file"]))
T1 = float(HAND.t[1])
DEG = math.pi / 180.0


def model() -> ContactModel:
    return ContactModel(HAND, ContactParameters(float(P["contact.margin"]), float(P["contact.erp"]),
                                                float(P["contact.report_distance"])))


def sim_without_object() -> Simulator:
    p = dict(P)
    p["object.present"] = False
    return build_simulator(p, ARM, HAND)


def place_in_hand(sim: Simulator, axis_point_h: np.ndarray, radius: float, height: float) -> None:
    """Put a cylinder whose axis is along y_H (world z: upright) through a point given in H."""
    pos_w = sim.cmc_world() + HAND.R_WH @ axis_point_h
    sim.set_cylinder(Cylinder.create(pos_w, [0.0, 0.0, 0.0, 1.0], radius, height))


def torques(**named: float) -> np.ndarray:
    tau = np.zeros(len(JOINT_NAMES))
    for name, value in named.items():
        tau[JOINT_NAMES.index(name)] = value
    return tau


def run(sim: Simulator, tau: np.ndarray, cycles: int) -> list[np.ndarray]:
    """Step 2 ms cycles with constant torques, the abductions held at 0 by a PD (as the hand driver does)."""
    trace = []
    abd = [JOINT_NAMES.index(f"{f}_abd") for f in LONG_FINGERS]
    for _ in range(cycles):
        t = tau.copy()
        t[abd] = -2.0 * sim.hand_q[:, 0] - 0.05 * sim.hand_v[:, 0]
        sim.step(2, [0.0, 0.0], t)
        trace.append(sim.hand_q.copy())
    return trace


# -- kinematics -------------------------------------------------------------------------------
def test_chains_are_the_planners_finger_fk_and_abduction_keeps_link_lengths() -> None:
    cm = model()
    q = np.array([[0.0, 0.4, 0.7], [0.0, 0.5, 0.3], [0.0, 0.9, 0.2], [0.0, 0.1, 1.0]])
    pts = cm.chains(q)
    for f, name in enumerate(LONG_FINGERS):
        assert np.allclose(pts[f], HAND.finger_fk(name, q[f, 1], q[f, 2], q[f, 2]), atol=1e-15)
    q[:, 0] = 0.2
    abducted = cm.chains(q)
    lengths = np.linalg.norm(np.diff(abducted, axis=1), axis=-1)
    assert np.allclose(lengths, HAND.a, atol=1e-12)
    assert np.allclose(abducted[:, 0], HAND.mcp_positions)
    assert not np.allclose(abducted, pts)


def test_gap_jacobian_matches_finite_differences() -> None:
    cm = model()
    rng = np.random.default_rng(3)
    axis_point = np.array([0.045, 0.01, 0.15])
    axis_dir = np.array([0.0, math.cos(0.3), math.sin(0.3)])
    for _ in range(5):
        q = np.column_stack([rng.uniform(-0.2, 0.2, 4), rng.uniform(0.2, 1.2, 4), rng.uniform(0.2, 1.0, 4)])
        gap, closest, normal, pts = cm.gaps(q, axis_point, axis_dir, 0.02, 10.0)
        jac = cm.jacobian(closest, normal, pts)
        eps = 1e-7
        for d in range(3):
            dq = np.zeros((4, 3))
            dq[:, d] = eps
            gp = cm.gaps(q + dq, axis_point, axis_dir, 0.02, 10.0)[0]
            gm = cm.gaps(q - dq, axis_point, axis_dir, 0.02, 10.0)[0]
            assert np.allclose(jac[:, :, d], (gp - gm) / (2 * eps), atol=1e-6)


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 3), st.integers(0, 2**31 - 1))
def test_lcp_solution_is_complementary(n: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    B = rng.normal(size=(n, n))
    A = B @ B.T + 1e-3 * np.eye(n)
    b = rng.normal(size=n)
    x, _ = solve_lcp(A.tolist(), b.tolist())
    w = A @ np.array(x) + b
    assert min(x) >= 0.0
    assert np.all(w >= -1e-9)
    assert abs(float(np.dot(x, w))) < 1e-9


# -- contact in the simulator -----------------------------------------------------------------
def stopping_mcp(finger: str, axis_point: np.ndarray, radius: float, pip: float) -> float:
    """MCP angle at which the proximal link's surface (r + t1) touches the axis (bisection on the planner's geometry)."""
    def gap(mcp: float) -> float:
        pts = HAND.finger_fk(finger, mcp, pip, pip)
        d, _, _ = segment_axis_distance(pts[0], pts[1], axis_point, np.array([0.0, 1.0, 0.0]))
        return float(d) - (radius + T1)

    lo, hi = 5 * DEG, 60 * DEG
    assert gap(lo) > 0 > gap(hi)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if gap(mid) > 0 else (lo, mid)
    return 0.5 * (lo + hi)


def test_link_pushed_into_the_cylinder_stops_at_its_surface_while_other_joints_and_fingers_move() -> None:
    sim = sim_without_object()
    mcp_middle = HAND.fingers["middle"].mcp
    axis_point = np.array([0.035, mcp_middle[1], mcp_middle[2] + 0.03])
    radius = 0.008
    place_in_hand(sim, axis_point, radius, 0.02)           # spans y_H 0..0.02: only the middle finger's links
    tau_mcp = 0.2
    tau = torques(middle_mcp=tau_mcp, middle_pip=0.02, ring_mcp=tau_mcp)
    trace = run(sim, tau, 300)                             # 0.6 s
    q = sim.hand_q
    m, r = LONG_FINGERS.index("middle"), LONG_FINGERS.index("ring")
    expected = stopping_mcp("middle", axis_point, radius, float(q[m, 2]))
    assert q[m, 1] == pytest.approx(expected, abs=1e-6)    # stopped at the surface
    assert _proximal_gap(q[m, 1], q[m, 2], axis_point, radius) == pytest.approx(0.0, abs=1e-7)  # surface at r + t1
    assert max(abs(t[m, 1] - q[m, 1]) for t in trace[-100:]) < 1e-7   # and stays there
    # The PIP of the same finger kept moving, the ring finger closed freely to its limit.
    assert q[m, 2] > 15 * DEG and trace[-50][m, 2] < q[m, 2] - 0.02
    assert q[r, 1] == pytest.approx(HAND.joint_limits["mcp"][1])
    contacts = {(c.finger, c.link): c for c in sim.contacts}
    assert ("middle", "proximal") in contacts
    assert all(c.finger == "middle" for c in sim.contacts)
    c = contacts[("middle", "proximal")]
    assert c.joint == "middle_mcp" and c.penetration < 1e-6
    # The contact point lies on the object's surface (world frame: distance r from the axis).
    p_w = sim.to_world(c.point_h)
    axis_w = np.asarray(sim.cylinder.position)
    assert math.hypot(p_w[0] - axis_w[0], p_w[1] - axis_w[1]) == pytest.approx(radius, abs=1e-9)
    # Static balance about the MCP: the normal force times the lever |dg/dmcp| equals the torque
    # less the Coulomb friction the joint still carries.
    eps = 1e-7
    lever = abs(stopping_gap_slope := (
        _proximal_gap(q[m, 1] + eps, q[m, 2], axis_point, radius) - _proximal_gap(q[m, 1] - eps, q[m, 2],
                                                                                   axis_point, radius)) / (2 * eps))
    assert stopping_gap_slope < 0
    friction = float(P["hand_friction"][1])
    assert c.normal_force == pytest.approx((tau_mcp - friction) / lever, rel=1e-3)


def _proximal_gap(mcp: float, pip: float, axis_point: np.ndarray, radius: float) -> float:
    pts = HAND.finger_fk("middle", mcp, pip, pip)
    d, _, _ = segment_axis_distance(pts[0], pts[1], axis_point, np.array([0.0, 1.0, 0.0]))
    return float(d) - (radius + T1)


def test_closing_on_the_papers_object_stops_the_mcps_at_the_planned_tangency() -> None:
    """Case A of the design note: the proximal links stop tangent to r + t1, at the planner's MCP angles."""
    p = dict(P)
    p["object.radius"] = 0.0224
    p["object.position"] = [-0.051, -0.257, 0.0]
    sim = build_simulator(p, ARM, HAND)
    cmc = np.array([-0.1059, -0.1483, -0.0100])            # the design note's planned CMC for case A
    sim.reset(ARM.ik(ARM.cmc_to_ee(cmc)), sim.hand_q)
    tau = torques(**{f"{f}_{j}": v for f in LONG_FINGERS for j, v in (("mcp", 0.1), ("pip", 0.05))})
    run(sim, tau, 750)
    mcp = np.degrees(sim.hand_q[:, 1])
    assert np.allclose(mcp, [44.4, 56.0, 50.5, 32.4], atol=0.15)
    assert np.all(np.abs(sim.hand_v[:, 1]) < 1e-3)        # the MCPs have stopped
    touching = {(c.finger, c.link) for c in sim.contacts}
    assert {(f, "proximal") for f in LONG_FINGERS} <= touching
    assert max(c.penetration for c in sim.contacts) < 1e-6
    # With DIP = PIP the tip reaches the object before the middle link is tangent: the PIPs stop
    # short of the plan (55.1 52.7 53.4 50.0 deg), as the design note says a real hand does.
    assert np.all(np.degrees(sim.hand_q[:, 2]) < [55.1, 52.7, 53.4, 50.0])
    assert {(f, "distal") for f in LONG_FINGERS} <= touching


def test_no_contact_without_object_and_none_when_far() -> None:
    sim = build_simulator(P, ARM, HAND)                    # the arm at its start point, far from the object
    sim.step(100, [0.0, 0.0], torques(index_mcp=0.2))
    assert sim.contacts == []
    sim.set_cylinder(Cylinder.create([0, 0, 0], [0, 0, 0, 1], 1.0, 1.0, present=False))
    sim.step(10)
    assert sim.contacts == []


def test_cylinder_validation() -> None:
    with pytest.raises(ValueError, match="radius and height"):
        Cylinder.create([0, 0, 0], [0, 0, 0, 1], -0.01, 0.1)
    with pytest.raises(ValueError, match="finite"):
        Cylinder.create([0, math.nan, 0], [0, 0, 0, 1], 0.01, 0.1)
    with pytest.raises(ValueError, match="quaternion"):
        Cylinder.create([0, 0, 0], [0, 0, 0, 0], 0.01, 0.1)
    Cylinder.create([0, 0, 0], [0, 0, 0, 0], -1.0, 0.0, present=False)   # absent: anything goes
    tilted = Cylinder.create([0, 0, 0], [math.sin(0.25), 0, 0, math.cos(0.25)], 0.01, 0.1)
    assert np.allclose(tilted.axis, [0.0, -math.sin(0.5), math.cos(0.5)])


def test_linearized_geometry_between_full_evaluations_matches_full_geometry_every_step() -> None:
    results = []
    for every in (1, 2, 4):
        p = dict(P)
        p["contact.geometry_every"] = every
        sim = build_simulator(p, ARM, HAND)
        sim.reset(ARM.ik(ARM.cmc_to_ee(np.array([-0.1059, -0.1483, -0.0100]))), sim.hand_q)
        tau = torques(**{f"{f}_{j}": v for f in LONG_FINGERS for j, v in (("mcp", 0.1), ("pip", 0.05))})
        run(sim, tau, 400)
        results.append((sim.hand_q.copy(), max(c.penetration for c in sim.contacts)))
    for q, penetration in results[1:]:
        assert np.allclose(q[:, 1:], results[0][0][:, 1:], atol=1e-5)     # MCP, PIP
        assert np.allclose(q[:, 0], results[0][0][:, 0], atol=1e-4)       # abduction: a slow sliding mode
        assert penetration < 1e-6


def test_no_link_ever_enters_the_object_while_arm_and_fingers_move() -> None:
    """The broad phases (skipping the geometry while every link is clear) never miss a contact."""
    sim = build_simulator(P, ARM, HAND)
    start = np.array([-0.1059, -0.1483 + 0.03, -0.0100])        # 3 cm short of case A's CMC
    sim.reset(ARM.ik(ARM.cmc_to_ee(start)), sim.hand_q)
    cm = model()
    cyl = sim.cylinder
    tau = torques(**{f"{f}_{j}": v for f in LONG_FINGERS for j, v in (("mcp", 0.12), ("pip", 0.06))})
    worst = math.inf
    skipped = 0
    goal = ARM.ik(ARM.cmc_to_ee(np.array([-0.1059, -0.1483, -0.0100])))
    for _ in range(700):                                         # the arm carries the hand onto the object
        q_arm, qd_arm = np.array(sim.arm_state[:2]), np.array(sim.arm_state[2:])
        sim.step(1, 60.0 * (goal - q_arm) - 4.0 * qd_arm, tau)
        skipped += sim.contact_state is None
        axis_point, axis_dir = cyl.in_frame(sim.cmc_world(), HAND.R_WH)
        gap = cm.gaps(sim.hand_q, axis_point, axis_dir, cyl.radius, cyl.height)[0]
        worst = min(worst, float(np.min(gap)))
    assert skipped > 50                                          # the broad phase did skip steps
    assert sim.contacts                                          # and contact happened
    assert worst > -1e-5


def test_an_object_placed_into_a_finger_is_pushed_out_gradually_by_erp() -> None:
    sim = sim_without_object()
    m = LONG_FINGERS.index("middle")
    q = sim.hand_q[m]
    pts = HAND.finger_fk("middle", q[1], q[2], q[2])
    # Axis parallel to y_H, 2 mm closer to the proximal link's midpoint than r + t1, on its back
    # (dorsal) side, so that it pushes the finger toward the palm (away from the MCP's lower stop).
    mid = 0.5 * (pts[0] + pts[1])
    n = np.array([1.0, 0.0, 0.0]) - np.dot([1.0, 0.0, 0.0], pts[1] - pts[0]) * (pts[1] - pts[0]) / 0.055 ** 2
    n /= np.linalg.norm(n)
    radius, overlap = 0.01, 0.002
    axis_point = mid - (radius + T1 - overlap) * n
    axis_point[1] = mid[1]
    place_in_hand(sim, axis_point, radius, 0.01)
    erp = float(P["contact.erp"])
    pens = []
    for _ in range(40):
        sim.step(1)
        pens.append(-_proximal_gap(sim.hand_q[m, 1], sim.hand_q[m, 2], axis_point, radius))
    assert pens[0] == pytest.approx((1 - erp) * overlap, rel=0.02)
    assert pens[1] == pytest.approx((1 - erp) ** 2 * overlap, rel=0.05)
    assert pens[-1] < 1e-5
    assert sim.hand_q[m, 1] > math.radians(5.0)         # pushed toward the palm
    assert np.allclose(sim.hand_q[[0, 2, 3], 1], math.radians(5.0), atol=1e-15)   # the other fingers stay put

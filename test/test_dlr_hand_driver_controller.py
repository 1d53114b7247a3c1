"""Hand driver: the GraspController state machine in closed loop with a small fake finger plant.

The plant (decoupled rotors with damping and Coulomb friction, DIP = PIP, optional stops standing
in for an object's surface) has dynamics of the order of the simulation backend's; the gains,
tolerances and stall thresholds are the shipped config/dlr_hand_driver.yaml.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest
from dlr_hand_driver.controller import Cycle, GoalRefused, GraspController, Outcome
from dlr_hand_driver.goal import make_goal
from dlr_hand_driver.settings import NODE_NAME, PARAMS_FILE, build_controller, build_tolerances
from dlr_hand_driver.structure import HandStructure
from grasp_common.config import node_parameters
from grasp_common.hand_model import load_hand

D = math.radians
NS = 1_000_000_000
CYCLE_NS = 2_000_000  # 500 Hz
LONG = ("index", "middle", "ring", "little")
CASE_A_MCP = (44.4, 56.0, 50.5, 32.4)
CASE_A_PIP = (55.1, 52.7, 53.4, 50.0)


class Plant:
    """Rotors ``I qdd = tau - b qd - f sign(qd)`` per actuated joint, 1 kHz, DIP = PIP.

    ``stops`` maps a joint name to an angle it cannot pass going up (an object's surface);
    ``disturbance`` adds a constant torque to a joint.
    """

    def __init__(self, hand: HandStructure, q0: np.ndarray, stops: dict[str, float] | None = None,
                 disturbance: dict[str, float] | None = None) -> None:
        self.hand = hand
        self.q = hand.couple(q0)
        self.v = np.zeros(hand.size)
        kinds = [hand.kind(n) for n in hand.joint_names]
        # of the order of config/sim_backend.yaml: the PIP moves with the DIP (pair inertia)
        self.inertia = np.array([{"abd": 5e-4, "mcp": 5e-4, "pip": 4e-4, "dip": 1.0}[k] for k in kinds])
        self.damping = np.array([{"abd": 0.02, "mcp": 0.02, "pip": 0.02, "dip": 0.0}[k] for k in kinds])
        self.friction = np.array([{"abd": 0.01, "mcp": 0.01, "pip": 0.01, "dip": 0.0}[k] for k in kinds])
        self.stop = np.full(hand.size, np.inf)
        for n, a in (stops or {}).items():
            self.stop[hand.index(n)] = a
        self.dist = np.zeros(hand.size)
        for n, t in (disturbance or {}).items():
            self.dist[hand.index(n)] = t
        self.dt = 0.001

    def step(self, tau: np.ndarray, n: int = 2) -> None:
        act = self.hand.actuated
        for _ in range(n):
            w = self.v + self.dt * (tau + self.dist) / self.inertia
            stick = self.dt * self.friction / self.inertia
            v = (w - np.sign(w) * stick) / (1.0 + self.dt * self.damping / self.inertia)
            v[np.abs(w) <= stick] = 0.0
            v[~act] = 0.0
            q = self.q + self.dt * v
            hit = q > self.stop
            q[hit] = self.stop[hit]
            v[hit & (v > 0)] = 0.0
            self.q = self.hand.couple(q)
            self.v = self.hand.couple(v)


@pytest.fixture(scope="module")
def hand() -> HandStructure:
    return HandStructure.from_model(load_hand("hand_dlr_hit_ii.yaml"))


@pytest.fixture(scope="module")
def params() -> dict:
    return node_parameters(PARAMS_FILE, NODE_NAME)


def open_posture(hand: HandStructure) -> np.ndarray:
    q = np.zeros(hand.size)
    for f in LONG:
        q[hand.index(f"{f}_mcp")] = D(5)
        q[hand.index(f"{f}_pip")] = D(5)
    idx, val = hand.fixed_values()
    q[idx] = val
    return hand.couple(q)


def case_a_request() -> tuple[list[str], list[float]]:
    vals = {"thumb_abd": 0.0, "thumb_mcp": D(20), "thumb_pip": D(20), "thumb_dip": D(20)}
    for f, m, p in zip(LONG, CASE_A_MCP, CASE_A_PIP, strict=True):
        vals.update({f"{f}_abd": 0.0, f"{f}_mcp": D(m), f"{f}_pip": D(p), f"{f}_dip": D(p)})
    return list(vals), list(vals.values())


def run(ctrl: GraspController, plant: Plant, t_ns: int, cycles: int,
        until: Callable[[Cycle], bool] | None = None, zeroed: bool = False,
        efforts: bool = False) -> tuple[int, list[Cycle]]:
    """Lockstep loop: state at t -> cycle -> torque held for one control period. ``zeroed``: the
    device applies zero torque whatever the command; ``efforts``: the states report the applied torques."""
    out = []
    applied = None
    for _ in range(cycles):
        c = ctrl.step(t_ns, plant.q, plant.v, applied=applied)
        out.append(c)
        tau = np.zeros_like(c.effort) if zeroed else c.effort
        applied = tau.copy() if efforts else None
        plant.step(tau)
        t_ns += CYCLE_NS
        if until is not None and until(c):
            break
    return t_ns, out


def start_goal(ctrl: GraspController, hand: HandStructure, params: dict, names: list[str], pos: list[float],
               token: object = "g", start_ns: int = 0, duration: float = 0.0, clamp: bool = False) -> None:
    target = ctrl.target if ctrl.target is not None else np.zeros(hand.size)
    goal = make_goal(hand, names, pos, target, duration=duration, default_duration=params["default_duration"],
                     clamp=clamp, tolerances=build_tolerances(params))
    ctrl.begin(token, goal, start_ns)


def outcome_of(cycles: list[Cycle]) -> Outcome:
    done = [c.outcome for c in cycles if c.outcome is not None]
    assert len(done) == 1, f"expected one outcome, got {len(done)}"
    return done[0]


def test_holding_at_rest_is_exactly_zero_torque(hand: HandStructure, params: dict) -> None:
    ctrl = build_controller(hand, params)
    plant = Plant(hand, open_posture(hand))
    assert ctrl.mode == "waiting"
    _, cycles = run(ctrl, plant, 0, 50)
    assert ctrl.mode == "holding"
    assert all(np.all(c.effort == 0.0) for c in cycles)
    np.testing.assert_array_equal(ctrl.target, open_posture(hand))


def test_case_a_reached_within_half_a_degree(hand: HandStructure, params: dict) -> None:
    ctrl = build_controller(hand, params)
    plant = Plant(hand, open_posture(hand))
    t, _ = run(ctrl, plant, 0, 5)
    names, pos = case_a_request()
    start_goal(ctrl, hand, params, names, pos)
    t, cycles = run(ctrl, plant, t, 1500, until=lambda c: c.outcome is not None)
    o = outcome_of(cycles)
    assert o.status == "succeeded" and o.success, o.message
    assert o.stopped_on_contact == () and o.clamped_joints == ()
    act = hand.actuated
    assert np.max(np.abs(o.final_error[act])) < D(0.5)
    assert 1.2 <= o.elapsed <= 1.2 + params["settle_timeout"]
    np.testing.assert_array_equal(o.final_error, o.target - o.final_position)
    # the DIP is never driven; torques within their limits; feedback is desired - measured
    dips = ~act
    assert all(np.all(c.effort[dips] == 0.0) for c in cycles)
    assert all(np.all(np.abs(c.effort) <= ctrl.gains.tau_max + 1e-15) for c in cycles)
    fb = [c.feedback for c in cycles if c.feedback is not None]
    assert fb and fb[0].elapsed == 0.0 and fb[-1].elapsed == pytest.approx(o.elapsed)
    # tracking during the motion stays well inside the stall threshold (no false contact)
    assert max(float(np.max(np.abs(f.error[act]))) for f in fb) < params["stall.error"] / 2


def test_final_outcome_reports_the_measured_state(hand: HandStructure, params: dict) -> None:
    ctrl = build_controller(hand, params)
    plant = Plant(hand, open_posture(hand))
    t, _ = run(ctrl, plant, 0, 2)
    names, pos = case_a_request()
    start_goal(ctrl, hand, params, names, pos)
    seen = []
    for _ in range(1500):
        seen.append(plant.q.copy())
        c = ctrl.step(t, plant.q, plant.v)
        plant.step(c.effort)
        t += CYCLE_NS
        if c.outcome is not None:
            break
    assert c.outcome is not None
    np.testing.assert_array_equal(c.outcome.final_position, seen[-1])


def test_fingers_stopped_by_the_object_are_reported_on_contact(hand: HandStructure, params: dict) -> None:
    ctrl = build_controller(hand, params)
    stops = {"index_pip": D(35), "middle_mcp": D(40), "middle_pip": D(40)}
    plant = Plant(hand, open_posture(hand), stops=stops)
    t, _ = run(ctrl, plant, 0, 2)
    names, pos = case_a_request()
    start_goal(ctrl, hand, params, names, pos)
    t, cycles = run(ctrl, plant, t, 1500, until=lambda c: c.outcome is not None)
    o = outcome_of(cycles)
    assert o.success and o.status == "succeeded", o.message
    assert o.stopped_on_contact == ("index", "middle")
    assert "stopped on contact: index, middle" in o.message
    np.testing.assert_allclose(o.final_position[hand.index("index_pip")], D(35))
    np.testing.assert_allclose(o.final_error[hand.index("middle_mcp")], D(56.0 - 40.0))
    np.testing.assert_array_equal(o.final_error, o.target - o.final_position)
    for f in ("ring", "little"):
        for k in ("abd", "mcp", "pip"):
            assert abs(o.final_error[hand.index(f"{f}_{k}")]) < D(0.5)
    # after the goal the stalled fingers keep pressing: the PD torque of the remaining error (at rest),
    # saturated at the joint's limit: the grasp force
    _, after = run(ctrl, plant, t, 10)
    i = hand.index("middle_mcp")
    pressing = min(ctrl.gains.kp[i] * D(56.0 - 40.0), ctrl.gains.tau_max[i])
    assert pressing > 0.5 * ctrl.gains.tau_max[i]
    assert after[-1].effort[i] == pytest.approx(pressing, rel=1e-6)


def test_the_fingers_stopped_by_the_object_with_their_torque_applied_in_the_states_are_on_contact(
        hand: HandStructure, params: dict) -> None:
    ctrl = build_controller(hand, params)
    plant = Plant(hand, open_posture(hand), stops={"index_pip": D(35), "middle_mcp": D(40), "middle_pip": D(40)})
    t, _ = run(ctrl, plant, 0, 2, efforts=True)
    start_goal(ctrl, hand, params, *case_a_request())
    _, cycles = run(ctrl, plant, t, 1500, until=lambda c: c.outcome is not None, efforts=True)
    o = outcome_of(cycles)
    assert o.success and o.stopped_on_contact == ("index", "middle"), o.message


def test_fingers_whose_torque_the_hardware_does_not_apply_have_not_stopped_on_contact(
        hand: HandStructure, params: dict) -> None:
    """The device holds the hand at zero torque (a second commander on its command topic, its command
    watchdog) and its states say so (efforts 0): no object, the fingers stand still far short of their
    targets; that is no grasp "stopped on contact" but a failed goal naming the joints."""
    ctrl = build_controller(hand, params)
    plant = Plant(hand, open_posture(hand))
    t, _ = run(ctrl, plant, 0, 2, zeroed=True, efforts=True)
    start_goal(ctrl, hand, params, *case_a_request())
    _, cycles = run(ctrl, plant, t, 5000, until=lambda c: c.outcome is not None, zeroed=True, efforts=True)
    o = outcome_of(cycles)
    assert not o.success and o.status == "aborted" and o.stopped_on_contact == (), o.message
    assert "index_mcp" in o.message, o.message
    # states without efforts (a bridge without torque feedback): nothing tells the driver, and the same
    # standstill is taken for contact, as the hardware contract says
    ctrl = build_controller(hand, params)
    plant = Plant(hand, open_posture(hand))
    t, _ = run(ctrl, plant, 0, 2, zeroed=True)
    start_goal(ctrl, hand, params, *case_a_request())
    _, cycles = run(ctrl, plant, t, 5000, until=lambda c: c.outcome is not None, zeroed=True)
    assert outcome_of(cycles).stopped_on_contact != ()


def test_a_joint_held_short_of_the_tolerance_aborts_after_the_settle_timeout(hand: HandStructure,
                                                                              params: dict) -> None:
    ctrl = build_controller(hand, params)
    kp = params["gains.mcp.kp"]
    # a steady opposing torque leaves ring_mcp 1 deg short: outside 0.5 deg, but no stall (< 2 deg)
    plant = Plant(hand, open_posture(hand), disturbance={"ring_mcp": -kp * D(1.0)})
    t, _ = run(ctrl, plant, 0, 100)
    names, pos = case_a_request()
    start_goal(ctrl, hand, params, names, pos)
    t, cycles = run(ctrl, plant, t, 2000, until=lambda c: c.outcome is not None)
    o = outcome_of(cycles)
    assert o.status == "aborted" and not o.success
    assert "ring_mcp" in o.message and "index_mcp" not in o.message
    assert o.elapsed == pytest.approx(1.2 + params["settle_timeout"], abs=0.003)


def test_goal_waits_for_its_start_time(hand: HandStructure, params: dict) -> None:
    ctrl = build_controller(hand, params)
    plant = Plant(hand, open_posture(hand))
    t, _ = run(ctrl, plant, 10 * CYCLE_NS, 2)
    start = t + 50 * CYCLE_NS + 1  # not on a cycle: the first cycle at or after it
    names, pos = case_a_request()
    start_goal(ctrl, hand, params, names, pos, start_ns=start)
    t, before = run(ctrl, plant, t, 50)
    assert all(c.feedback is None and np.all(c.effort == 0.0) for c in before)
    times = []
    for _ in range(1500):
        c = ctrl.step(t, plant.q, plant.v)
        plant.step(c.effort)
        if c.feedback is not None:
            times.append((t, c.feedback.elapsed))
        t += CYCLE_NS
        if c.outcome is not None:
            break
    assert c.outcome is not None and c.outcome.success
    t_first, e_first = times[0]
    assert e_first == 0.0
    assert start <= t_first < start + CYCLE_NS  # the first cycle at or after start_time is t0
    t_last, e_last = times[-1]
    assert e_last == (t_last - t_first) / NS == c.outcome.elapsed


def test_cancel_holds_the_current_position(hand: HandStructure, params: dict) -> None:
    ctrl = build_controller(hand, params)
    plant = Plant(hand, open_posture(hand))
    t, _ = run(ctrl, plant, 0, 2)
    names, pos = case_a_request()
    start_goal(ctrl, hand, params, names, pos, token="c")
    t, _ = run(ctrl, plant, t, 300)  # 0.6 s: mid-motion
    assert ctrl.cancel("other") is False
    assert ctrl.cancel("c") is True
    q_cancel = plant.q.copy()
    t, cycles = run(ctrl, plant, t, 400)
    o = outcome_of(cycles)
    assert o.status == "canceled" and not o.success
    assert ctrl.mode == "holding" and not ctrl.busy
    act = hand.actuated
    # the fingers were moving at about 1.25 rad/s x 0.8: they stop within a few degrees of where they were
    assert np.max(np.abs(plant.q - q_cancel)[act]) < D(3.0)
    assert np.max(np.abs(plant.v)) < 1e-9
    np.testing.assert_allclose(ctrl.target, hand.couple(q_cancel))


def test_nan_state_stops_safely_and_fresh_state_recovers(hand: HandStructure, params: dict) -> None:
    ctrl = build_controller(hand, params)
    plant = Plant(hand, open_posture(hand))
    t, _ = run(ctrl, plant, 0, 2)
    names, pos = case_a_request()
    start_goal(ctrl, hand, params, names, pos)
    t, _ = run(ctrl, plant, t, 200)
    bad = plant.q.copy()
    bad[hand.index("ring_pip")] = math.nan
    c = ctrl.step(t, bad, plant.v)
    assert np.all(c.effort == 0.0)
    assert c.outcome is not None and c.outcome.status == "aborted" and not c.outcome.success
    assert "ring_pip" in c.outcome.message and "safe stop" in c.outcome.message
    assert ctrl.mode == "faulted" and "ring_pip" in (ctrl.fault or "")
    with pytest.raises(GoalRefused, match="safe stop"):
        start_goal(ctrl, hand, params, names, pos)
    # no torque: the plant coasts to rest under its damping and friction
    for _ in range(300):
        plant.step(np.zeros(hand.size))
        t += CYCLE_NS
    c = ctrl.step(t, plant.q, plant.v)
    assert ctrl.mode == "holding" and ctrl.fault is None
    assert np.all(c.effort == 0.0)  # holding exactly the recovered (resting) position
    np.testing.assert_array_equal(ctrl.target, hand.couple(plant.q))
    start_goal(ctrl, hand, params, names, pos)  # accepted again
    assert ctrl.busy


def test_safe_stop_reason_from_outside_and_refusals(hand: HandStructure, params: dict) -> None:
    ctrl = build_controller(hand, params)
    names, pos = case_a_request()
    goal = make_goal(hand, names, pos, np.zeros(hand.size), duration=0.0, default_duration=1.2, clamp=False,
                     tolerances=build_tolerances(params))
    with pytest.raises(GoalRefused, match="no joint state"):
        ctrl.begin("a", goal)
    plant = Plant(hand, open_posture(hand))
    run(ctrl, plant, 0, 1)
    ctrl.begin("a", goal)
    with pytest.raises(GoalRefused, match="another goal is active"):
        ctrl.begin("b", goal)
    c = ctrl.safe_stop("no joint state for 0.300 s")
    assert c.outcome is not None and c.outcome.token == "a" and "0.300 s" in c.outcome.message
    assert np.all(c.effort == 0.0) and ctrl.mode == "faulted" and not ctrl.busy


def test_wrong_size_state_is_a_safe_stop(hand: HandStructure, params: dict) -> None:
    ctrl = build_controller(hand, params)
    c = ctrl.step(0, np.zeros(5), np.zeros(5))
    assert ctrl.mode == "faulted" and np.all(c.effort == 0.0)


def test_lockstep_runs_are_bit_identical(hand: HandStructure, params: dict) -> None:
    def once() -> list[np.ndarray]:
        ctrl = build_controller(hand, params)
        plant = Plant(hand, open_posture(hand), stops={"little_mcp": D(20)})
        t, _ = run(ctrl, plant, 0, 3)
        names, pos = case_a_request()
        start_goal(ctrl, hand, params, names, pos, start_ns=t + 7 * CYCLE_NS)
        _, cycles = run(ctrl, plant, t, 900)
        return [c.effort for c in cycles]

    a, b = once(), once()
    assert len(a) == len(b)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))


def test_a_second_goal_keeps_unchanged_joints_steady(hand: HandStructure, params: dict) -> None:
    ctrl = build_controller(hand, params)
    plant = Plant(hand, open_posture(hand), stops={"index_mcp": D(30)})
    t, _ = run(ctrl, plant, 0, 2)
    names, pos = case_a_request()
    start_goal(ctrl, hand, params, names, pos, token=1)
    t, cycles = run(ctrl, plant, t, 1500, until=lambda c: c.outcome is not None)
    assert outcome_of(cycles).stopped_on_contact == ("index",)
    squeeze = cycles[-1].effort[hand.index("index_mcp")]
    # open the little finger only: the index keeps pressing on the object throughout
    start_goal(ctrl, hand, params, ["little_mcp"], [D(10)], token=2)
    t, cycles = run(ctrl, plant, t, 1500, until=lambda c: c.outcome is not None)
    o = outcome_of(cycles)
    assert o.success, o.message
    assert all(c.effort[hand.index("index_mcp")] == pytest.approx(squeeze) for c in cycles)
    assert abs(o.final_error[hand.index("little_mcp")]) < D(0.5)


def test_a_repeated_state_is_no_evidence_of_contact(hand: HandStructure, params: dict) -> None:
    """Timer mode: the loop runs on while the state stream hiccups (same stamp); no false contact.

    (The 0.3 s of stale measurements drive the plant far off its trajectory: tracking supervision,
    tested in test_driver_tracking.py, is widened here to isolate the contact detection.)"""
    ctrl = build_controller(hand, {**params, "path_tolerance": math.pi, "max_saturation_time": 10.0})
    plant = Plant(hand, open_posture(hand))
    t, _ = run(ctrl, plant, 0, 2)
    names, pos = case_a_request()
    start_goal(ctrl, hand, params, names, pos)
    seen: set[str] = set()
    measured = (plant.q.copy(), plant.v.copy(), t)  # the last measurement delivered (q, qd, stamp)
    for k in range(1500):
        # 0.3 s without a new measurement as the motion starts: the loop reuses the last one (the node
        # would safe-stop after state_timeout; the controller must not read the repeats as a blocked finger)
        if not 2 <= k < 152:
            measured = (plant.q.copy(), plant.v.copy(), t)
        c = ctrl.step(t, *measured)
        seen.update(ctrl.stopped_on_contact)
        plant.step(c.effort)
        t += CYCLE_NS
        if c.outcome is not None:
            break
    assert c.outcome is not None and c.outcome.success, c.outcome
    assert c.outcome.stopped_on_contact == () and seen == set()

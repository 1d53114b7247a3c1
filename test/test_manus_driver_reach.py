"""ReachController (the pure state machine of the manus driver) in closed loop with a small plant.

The plant here is the two-link rigid-body model (Spong et al.) with viscous and Coulomb friction,
integrated at 1 kHz with the controller at 500 Hz (zero-order hold): independent of the
simulation backend's code, which the integration tests use.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from grasp_common.arm_model import load_arm
from grasp_common.config import node_parameters
from manus_driver.reach import BUSY_MESSAGE, ReachController, ReachSettings

ARM = load_arm()
PARAMS = node_parameters("manus_driver.yaml", "manus_driver")
MS = 1_000_000
PAPER_TARGET_CMC = ARM.ee_to_cmc([-0.1, -0.1])


def settings(**over):
    kw = dict(kp=PARAMS["kp"], kd=PARAMS["kd"], torque_limits=ARM.dynamics.torque_limits,
              default_duration=PARAMS["default_duration"], default_settle=PARAMS["default_settle"],
              success_tolerance=PARAMS["success_tolerance"], stop_time=PARAMS["cancel_stop_time"])
    kw.update(over)
    return ReachSettings(**kw)


class Plant:
    """Two-link planar arm, semi-implicit Euler at 1 kHz."""

    def __init__(self, q0):
        d = ARM.dynamics
        self.m1, self.m2 = d.masses
        self.c1, self.c2 = d.com
        self.i1, self.i2 = d.inertias
        self.l1 = ARM.links[0]
        self.b = np.array(d.damping)
        self.fc = np.array(d.coulomb)
        self.q = np.array(q0, dtype=float)
        self.qd = np.zeros(2)

    def step(self, tau, dt=1e-3):
        c2, s2 = math.cos(self.q[1]), math.sin(self.q[1])
        m11 = self.i1 + self.i2 + self.m1 * self.c1**2 + self.m2 * (self.l1**2 + self.c2**2 + 2 * self.l1 * self.c2 * c2)
        m12 = self.i2 + self.m2 * (self.c2**2 + self.l1 * self.c2 * c2)
        m22 = self.i2 + self.m2 * self.c2**2
        h = self.m2 * self.l1 * self.c2 * s2
        v1, v2 = self.qd
        cor = np.array([-h * v2 * (2 * v1 + v2), h * v1 * v1])
        fr = self.b * self.qd + self.fc * np.tanh(self.qd / 1e-3)
        acc = np.linalg.solve([[m11, m12], [m12, m22]], np.asarray(tau) - cor - fr)
        self.qd = self.qd + dt * acc
        self.q = self.q + dt * self.qd


def run(ctl, plant, t_ns, n_cycles, on_cycle=None):
    """Run n control cycles (2 ms each) from t_ns; return (outcomes, cycles, end time)."""
    outcomes, cycles = [], []
    for _ in range(n_cycles):
        cyc = ctl.step(t_ns, plant.q, plant.qd)
        cycles.append((t_ns, cyc))
        if cyc.outcome is not None:
            outcomes.append(cyc.outcome)
        if on_cycle is not None:
            on_cycle(t_ns, cyc)
        for _ in range(2):
            plant.step(cyc.tau)
        t_ns += 2 * MS
    return outcomes, cycles, t_ns


def fresh():
    ctl = ReachController(ARM, settings())
    plant = Plant(ARM.ik(ARM.start_point))
    return ctl, plant


def test_paper_reach_within_1mm_and_tracking_under_5mm():
    ctl, plant = fresh()
    run(ctl, plant, 0, 1)
    assert ctl.submit(PAPER_TARGET_CMC) is None
    outcomes, cycles, _ = run(ctl, plant, 2 * MS, 1600)
    assert len(outcomes) == 1
    out = outcomes[0]
    assert out.status == "succeeded" and out.success, out.message
    assert out.final_error < 0.001
    assert out.max_error < 0.005
    assert not out.saturated
    assert out.elapsed == pytest.approx(3.0)
    np.testing.assert_allclose(out.start_position, ARM.ee_to_cmc(ARM.start_point), atol=1e-9)
    np.testing.assert_allclose(out.final_position, PAPER_TARGET_CMC, atol=0.001)
    np.testing.assert_allclose(ARM.fk(plant.q), [-0.1, -0.1], atol=0.001)
    feedback = [c.feedback for _, c in cycles if c.feedback is not None]
    assert {f.phase for f in feedback} == {"moving", "settling"}
    assert all(f.error <= out.max_error + 1e-15 for f in feedback)
    mid = min(feedback, key=lambda f: abs(f.elapsed - 1.0))
    np.testing.assert_allclose(mid.desired, ARM.ee_to_cmc([-0.1, 0.0]), atol=1e-12)   # half way at 1 s
    # after the goal the controller holds the target
    assert ctl.phase == "idle"
    np.testing.assert_allclose(ctl.hold_target, [-0.1, -0.1])


def test_runs_are_deterministic():
    results = []
    for _ in range(2):
        ctl, plant = fresh()
        run(ctl, plant, 0, 1)
        ctl.submit(PAPER_TARGET_CMC, 1.0, 0.2)
        outcomes, cycles, _ = run(ctl, plant, 2 * MS, 700)
        results.append((outcomes[0].final_error, outcomes[0].max_error, [c.tau.tolist() for _, c in cycles]))
    assert results[0] == results[1]


def test_at_rest_the_hold_torque_is_exactly_zero():
    ctl = ReachController(ARM, settings())
    q = ARM.ik([0.05, -0.02])
    for k in range(5):
        cyc = ctl.step(k * 2 * MS, q, [0.0, 0.0])
        assert np.all(cyc.tau == 0.0)
    np.testing.assert_array_equal(ctl.hold_target, ARM.fk(q))


def test_goal_refusals_say_why_and_by_how_much():
    ctl, plant = fresh()
    assert "no valid arm state" in ctl.check_goal(PAPER_TARGET_CMC)
    run(ctl, plant, 0, 1)
    far = ARM.ee_to_cmc([-0.1, -0.23])
    msg = ctl.submit(far)
    assert msg is not None and "0.0300 m outside the workspace" in msg
    assert not ctl.busy
    assert "duration" in ctl.submit(PAPER_TARGET_CMC, duration=-1.0)
    assert "settle_time" in ctl.submit(PAPER_TARGET_CMC, settle=math.nan)
    assert "finite" in ctl.submit([math.nan, 0.0, 0.0])
    assert ctl.submit(PAPER_TARGET_CMC) is None
    assert ctl.submit(PAPER_TARGET_CMC) == BUSY_MESSAGE
    # the first goal is unaffected by the refused second one
    outcomes, _, _ = run(ctl, plant, 2 * MS, 1600)
    assert [o.status for o in outcomes] == ["succeeded"]


def test_defaults_and_start_time():
    ctl, plant = fresh()
    run(ctl, plant, 0, 1)
    start = 100 * MS + 1      # not on a cycle: the first cycle at or after it starts
    ctl.submit(PAPER_TARGET_CMC, 0.0, -1.0, start_ns=start)
    seen = []
    outcomes, _, _ = run(ctl, plant, 2 * MS, 1700, lambda t, c: seen.append((t, ctl.phase)))
    first_moving = next(t for t, ph in seen if ph == "moving")
    assert first_moving == 102 * MS
    assert all(ph == "waiting" for t, ph in seen if t < 102 * MS)
    assert outcomes[0].elapsed == pytest.approx(PARAMS["default_duration"] + PARAMS["default_settle"])


def test_invalid_state_zero_torque_abort_and_recovery():
    ctl, plant = fresh()
    run(ctl, plant, 0, 1)
    ctl.submit(PAPER_TARGET_CMC)
    outcomes, _, t = run(ctl, plant, 2 * MS, 300)
    assert not outcomes and ctl.phase == "moving"
    cyc = ctl.step(t, [math.nan, 0.0], [0.0, 0.0])
    assert np.all(cyc.tau == 0.0)
    assert cyc.outcome is not None and cyc.outcome.status == "aborted" and not cyc.outcome.success
    assert "not finite" in cyc.outcome.message and "zero torque" in cyc.outcome.message
    assert ctl.phase == "fault" and not ctl.busy
    assert "no valid arm state" in ctl.check_goal(PAPER_TARGET_CMC)
    # stale-state fault from the node: same behaviour
    cyc = ctl.set_fault("joint states stale", t)
    assert np.all(cyc.tau == 0.0) and cyc.outcome is None
    # coast to rest, then recover: hold where the arm is, no jump
    for _ in range(3000):
        plant.step(np.zeros(2))
    cyc = ctl.step(t + 10 * MS, plant.q, plant.qd)
    assert ctl.fault is None and ctl.phase == "idle"
    np.testing.assert_allclose(ctl.hold_target, ARM.fk(plant.q))
    assert np.all(np.abs(cyc.tau) < 1e-3)
    assert ctl.faults == 1


def test_cancel_stops_smoothly_and_holds():
    ctl, plant = fresh()
    run(ctl, plant, 0, 1)
    ctl.submit(PAPER_TARGET_CMC)
    desired = []
    _, _, t = run(ctl, plant, 2 * MS, 250, lambda t, c: desired.append(c.feedback.desired))   # 0.5 s
    ctl.cancel()
    outcomes, cycles, t = run(ctl, plant, t, 400, lambda t, c: c.feedback and desired.append(c.feedback.desired))
    assert [o.status for o in outcomes] == ["canceled"]
    out = outcomes[0]
    assert "stopped smoothly" in out.message and not out.success
    d = np.array(desired)[:, 1]
    vel = np.diff(d) / 0.002
    assert np.max(np.abs(np.diff(vel))) / 0.002 < 1.0     # no jump in desired velocity (bounded acceleration)
    stop_y = ARM.ee_to_cmc(ctl.hold_target)[1]
    assert PAPER_TARGET_CMC[1] < stop_y < d[249]           # stopped on the line, short of the target
    assert stop_y == pytest.approx(d[-1], abs=1e-6)       # the last feedback is one cycle before the end
    np.testing.assert_allclose(ARM.fk(plant.q), ctl.hold_target, atol=0.001)


def test_cancel_before_start_and_while_settling():
    ctl, plant = fresh()
    run(ctl, plant, 0, 1)
    ctl.submit(PAPER_TARGET_CMC, start_ns=10**12)
    ctl.cancel()
    outcomes, _, t = run(ctl, plant, 2 * MS, 2)
    assert [o.status for o in outcomes] == ["canceled"]
    ctl.submit(PAPER_TARGET_CMC, 0.5, 1.0)
    _, _, t = run(ctl, plant, t, 300)
    assert ctl.phase == "settling"
    ctl.cancel()
    outcomes, _, _ = run(ctl, plant, t, 1)
    assert [o.status for o in outcomes] == ["canceled"]
    np.testing.assert_allclose(ctl.hold_target, [-0.1, -0.1])


def test_tolerance_miss_is_an_abort_with_the_numbers():
    ctl = ReachController(ARM, settings(kp=20.0, kd=5.0, path_tolerance=0.5))   # only the goal tolerance
    plant = Plant(ARM.ik(ARM.start_point))
    run(ctl, plant, 0, 1)
    ctl.submit(PAPER_TARGET_CMC, 1.0, 0.0)
    outcomes, _, _ = run(ctl, plant, 2 * MS, 600)
    out = outcomes[0]
    assert out.status == "aborted" and not out.success
    assert "exceeds the tolerance" in out.message


def test_saturation_is_reported():
    ctl = ReachController(ARM, settings(torque_limits=(0.5, 0.5), max_saturation_time=10.0, path_tolerance=0.5))
    plant = Plant(ARM.ik(ARM.start_point))
    run(ctl, plant, 0, 1)
    ctl.submit(PAPER_TARGET_CMC, 0.5, 0.5)
    outcomes, _, _ = run(ctl, plant, 2 * MS, 600)
    assert outcomes[0].saturated and "saturated" in outcomes[0].message
    assert ctl.saturated_cycles > 0


def test_settings_are_validated():
    with pytest.raises(ValueError, match="kp"):
        settings(kp=-1.0)
    with pytest.raises(ValueError, match="torque_limits"):
        settings(torque_limits=(1.0, 0.0))
    with pytest.raises(ValueError, match="law"):
        settings(law="septic")

"""Hand driver pure modules: the cubic trajectory, the PD law, loop timing, state reading."""

from __future__ import annotations

import ast
import math
from pathlib import Path

import numpy as np
import pytest
from dlr_hand_driver.control import JointGains, pd_torque
from dlr_hand_driver.state import StateError, StateReader
from dlr_hand_driver.trajectory import JointMotion
from grasp_common.timelaw import PolynomialTrajectory
from hypothesis import given, settings
from hypothesis import strategies as st

PKG = Path(__file__).resolve().parents[1] / "src" / "dlr_hand_driver" / "dlr_hand_driver"


def test_pure_modules_do_not_import_rclpy() -> None:
    for path in PKG.glob("*.py"):
        if path.name == "node.py":
            continue
        tree = ast.parse(path.read_text())
        names = {a.name.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
        names |= {(n.module or "").split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
        assert not names & {"rclpy", "sensor_msgs", "grasp_interfaces", "trajectory_msgs"}, path.name


# ---------------------------------------------------------------------------- cubic trajectory
def test_cubic_boundary_conditions() -> None:
    q0 = np.array([0.1, -0.2, 0.5])
    qf = np.array([0.9, 0.3, 0.5])
    m = JointMotion(q0, [(1.2, qf)])
    q, qd, qdd = m.sample(0.0)
    np.testing.assert_allclose(q, q0, atol=1e-15)
    np.testing.assert_allclose(qd, 0.0, atol=1e-15)
    q, qd, _ = m.sample(1.2)
    np.testing.assert_allclose(q, qf, atol=1e-15)
    np.testing.assert_allclose(qd, 0.0, atol=1e-15)
    # cubic: acceleration 6 (qf - q0) / T^2 at the start, the opposite at the end (just inside)
    _, _, qdd0 = m.sample(1e-9)
    _, _, qdd1 = m.sample(1.2 - 1e-9)
    np.testing.assert_allclose(qdd0, 6 * (qf - q0) / 1.2**2, rtol=1e-6)
    np.testing.assert_allclose(qdd1, -6 * (qf - q0) / 1.2**2, rtol=1e-6)
    # held outside the motion
    np.testing.assert_allclose(m.sample(-1.0)[0], q0)
    np.testing.assert_allclose(m.sample(5.0)[0], qf)
    np.testing.assert_allclose(m.sample(5.0)[1], 0.0)


def test_cubic_formula_and_peak_rate_for_a_1_2_s_move() -> None:
    qf = np.array([math.radians(44.4), math.radians(55.1), 1.0])
    m = JointMotion(np.zeros(3), [(1.2, qf)])
    for t in np.linspace(0.0, 1.2, 13):
        tau = t / 1.2
        np.testing.assert_allclose(m.sample(t)[0], qf * (3 * tau**2 - 2 * tau**3), atol=1e-14)
    ts = np.linspace(0.0, 1.2, 1201)
    rates = np.array([m.sample(t)[1] for t in ts])
    k = int(np.argmax(rates[:, 2]))
    assert ts[k] == pytest.approx(0.6, abs=1e-9)  # the peak is at mid-time
    np.testing.assert_allclose(m.sample(0.6)[1], 1.25 * qf, rtol=1e-12)  # 1.5 qf / T = 1.25 qf per second
    assert np.all(rates <= 1.25 * qf + 1e-12)


def test_joint_motion_is_the_shared_polynomial_trajectory() -> None:
    q0, qf = np.array([0.2, 0.0]), np.array([1.0, -0.5])
    m = JointMotion(q0, [(1.2, qf)])
    ref = PolynomialTrajectory(q0, qf, 1.2, law="cubic")
    assert len(m.segments) == 1 and isinstance(m.segments[0], PolynomialTrajectory)
    for t in (0.1, 0.37, 0.6, 1.1):
        for a, b in zip(m.sample(t), ref.sample(t), strict=True):
            np.testing.assert_array_equal(a, b)


def test_joint_motion_through_points_rests_at_each_point() -> None:
    p1, p2 = np.array([0.5, 0.2]), np.array([0.1, 0.9])
    m = JointMotion(np.zeros(2), [(1.0, p1), (2.5, p2)])
    assert m.duration == 2.5
    np.testing.assert_allclose(m.sample(1.0)[0], p1)
    np.testing.assert_allclose(m.sample(1.0)[1], 0.0)
    np.testing.assert_allclose(m.sample(1.75)[0], (p1 + p2) / 2)  # the cubic is symmetric about mid-segment
    np.testing.assert_allclose(m.sample(2.5)[0], p2)
    with pytest.raises(ValueError, match="increasing"):
        JointMotion(np.zeros(2), [(1.0, p1), (1.0, p2)])
    with pytest.raises(ValueError):
        JointMotion(np.zeros(2), [])


@settings(max_examples=50, deadline=None)
@given(st.floats(-1.5, 1.5), st.floats(-1.5, 1.5), st.floats(0.05, 5.0))
def test_cubic_is_monotonic_between_its_end_points(q0: float, qf: float, duration: float) -> None:
    m = JointMotion([q0], [(duration, [qf])])
    qs = np.array([m.sample(t)[0][0] for t in np.linspace(0.0, duration, 101)])
    d = np.diff(qs) * np.sign(qf - q0)
    assert np.all(d >= -1e-12)
    assert min(q0, qf) - 1e-12 <= qs.min() and qs.max() <= max(q0, qf) + 1e-12


# ---------------------------------------------------------------------------- PD law
GAINS = JointGains(kp=np.array([2.0, 3.0, 0.0]), kd=np.array([0.1, 0.2, 0.0]), tau_max=np.array([0.5, 0.4, 0.0]))


def test_pd_sign_pushes_toward_the_desired_point() -> None:
    tau, sat = pd_torque(GAINS, [0.1, -0.1, 0.3], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    np.testing.assert_allclose(tau, [0.2, -0.3, 0.0])
    assert not sat.any()
    # velocity term opposes motion away from the desired velocity
    tau, _ = pd_torque(GAINS, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, -1.0, 5.0])
    np.testing.assert_allclose(tau, [-0.1, 0.2, 0.0])
    tau, _ = pd_torque(GAINS, [0.0, 0.0, 0.0], [1.0, 1.0, 1.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    np.testing.assert_allclose(tau, [0.1, 0.2, 0.0])


def test_pd_saturates_symmetrically_and_reports_it() -> None:
    tau, sat = pd_torque(GAINS, [10.0, -10.0, 10.0], np.zeros(3), np.zeros(3), np.zeros(3))
    np.testing.assert_allclose(tau, [0.5, -0.4, 0.0])
    np.testing.assert_array_equal(sat, [True, True, False])
    tau, sat = pd_torque(GAINS, [-10.0, 10.0, 0.0], np.zeros(3), np.zeros(3), np.zeros(3))
    np.testing.assert_allclose(tau, [-0.5, 0.4, 0.0])


def test_pd_at_rest_on_target_is_exactly_zero() -> None:
    q = np.array([0.7734, 0.123456789, 1.1])
    tau, _ = pd_torque(GAINS, q, np.zeros(3), q.copy(), np.zeros(3))
    assert np.all(tau == 0.0)


def test_gains_validation() -> None:
    with pytest.raises(ValueError, match="kp"):
        JointGains(kp=[-1.0], kd=[0.0], tau_max=[1.0])
    with pytest.raises(ValueError, match="tau_max"):
        JointGains(kp=[1.0], kd=[0.0], tau_max=[math.nan])
    with pytest.raises(ValueError, match="one value per joint"):
        JointGains(kp=[1.0, 2.0], kd=[0.0], tau_max=[1.0])


# ---------------------------------------------------------------------------- state reading, timing
def test_state_reader_reorders_and_refuses_bad_states() -> None:
    r = StateReader(["a", "b", "c"])
    q, qd = r.read(["c", "x", "a", "b"], [3.0, 9.0, 1.0, 2.0], [30.0, 90.0, 10.0, 20.0])
    np.testing.assert_array_equal(q, [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(qd, [10.0, 20.0, 30.0])
    with pytest.raises(StateError, match="lacks b"):
        r.read(["a", "c"], [1.0, 2.0], [0.0, 0.0])
    with pytest.raises(StateError, match="not finite.*b"):
        r.read(["a", "b", "c"], [1.0, math.nan, 2.0], [0.0, 0.0, 0.0])
    with pytest.raises(StateError, match="not finite.*c"):
        r.read(["a", "b", "c"], [1.0, 1.0, 2.0], [0.0, 0.0, math.inf])
    with pytest.raises(StateError, match="velocities"):
        r.read(["a", "b", "c"], [1.0, 1.0, 2.0], [])
    with pytest.raises(StateError, match="more than once"):
        r.read(["a", "b", "a", "c"], [1.0, 1.0, 2.0, 0.0], [0.0] * 4)


def test_state_reader_efforts_are_optional() -> None:
    r = StateReader(["a", "b", "c"])
    names = ["c", "x", "a", "b"]
    r.read(names, [3.0, 9.0, 1.0, 2.0], [0.0] * 4)
    np.testing.assert_array_equal(r.efforts(names, [0.3, 0.9, 0.1, 0.2]), [0.1, 0.2, 0.3])
    assert r.efforts(names, []) is None                              # none reported: allowed
    assert r.efforts(names, [0.3, 0.9, 0.1]) is None                 # not one per name
    assert r.efforts(names, [0.3, 0.9, math.nan, 0.2]) is None       # not finite: no evidence either way

"""Cartesian PD torque law of the manus driver: sign, the J^T mapping, saturation."""

from __future__ import annotations

import numpy as np
from grasp_common.arm_model import load_arm
from hypothesis import given, settings
from hypothesis import strategies as st
from manus_driver.control import cartesian_pd

ARM = load_arm()
LIMITS = np.array(ARM.dynamics.torque_limits)
BIG = np.array([1e9, 1e9])

angles = st.tuples(st.floats(-np.pi, np.pi), st.floats(0.3, 2.8))
vec = st.tuples(st.floats(-0.01, 0.01), st.floats(-0.01, 0.01)).filter(lambda v: np.hypot(*v) > 1e-5)


@settings(max_examples=100, deadline=None)
@given(angles, vec)
def test_stiffness_term_pushes_towards_the_desired_point(q, e):
    jac = ARM.jacobian(np.array(q))
    tau, sat = cartesian_pd(jac, e, [0.0, 0.0], 2000.0, 100.0, BIG)
    assert not sat.any()
    # the joint motion that closes the error, dq = J^-1 e, is the direction the torque drives: positive power
    dq = np.linalg.solve(jac, np.array(e))
    assert tau @ dq > 0
    # tau = J^T F with F = kp e exactly
    np.testing.assert_allclose(tau, jac.T @ (2000.0 * np.array(e)))
    # the end-effector force the torques exert is kp e
    np.testing.assert_allclose(np.linalg.solve(jac.T, tau), 2000.0 * np.array(e), rtol=1e-9, atol=1e-9)


def test_damping_term_sign_and_zero_at_rest():
    q = ARM.ik(ARM.start_point)
    jac = ARM.jacobian(q)
    tau, _ = cartesian_pd(jac, [0.0, 0.0], [0.0, -0.1], 2000.0, 100.0, LIMITS)
    np.testing.assert_allclose(np.linalg.solve(jac.T, tau), [0.0, -10.0], atol=1e-12)
    tau0, sat0 = cartesian_pd(jac, [0.0, 0.0], [0.0, 0.0], 2000.0, 100.0, LIMITS)
    assert np.all(tau0 == 0.0) and not sat0.any()


def test_per_axis_gains():
    jac = np.eye(2)
    tau, _ = cartesian_pd(jac, [1.0, 1.0], [0.0, 0.0], [10.0, 20.0], 0.0, BIG)
    np.testing.assert_allclose(tau, [10.0, 20.0])


def test_saturation_clips_each_joint_and_reports_it():
    q = ARM.ik(ARM.start_point)
    jac = ARM.jacobian(q)
    e = np.array([0.0, -0.1])                      # 10 cm error: 200 N, beyond the limits
    raw = jac.T @ (2000.0 * e)
    tau, sat = cartesian_pd(jac, e, [0.0, 0.0], 2000.0, 100.0, LIMITS)
    assert np.all(np.abs(tau) <= LIMITS)
    np.testing.assert_array_equal(sat, np.abs(raw) > LIMITS)
    assert sat.any()
    np.testing.assert_allclose(tau[sat], np.sign(raw[sat]) * LIMITS[sat])
    np.testing.assert_allclose(tau[~sat], raw[~sat])
    # only one joint over its limit: only that one is clipped
    tau1, sat1 = cartesian_pd(np.eye(2), [25.0, 1.0], [0.0, 0.0], 1.0, 0.0, LIMITS)
    np.testing.assert_array_equal(sat1, [False, False])
    tau2, sat2 = cartesian_pd(np.eye(2), [35.0, 1.0], [0.0, 0.0], 1.0, 0.0, LIMITS)
    np.testing.assert_array_equal(sat2, [True, False])
    np.testing.assert_allclose(tau2, [30.0, 1.0])


def test_pure_modules_do_not_import_rclpy():
    import subprocess
    import sys
    code = ("import sys, manus_driver.trajectory, manus_driver.control, manus_driver.reach; "
            "print('rclpy' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"

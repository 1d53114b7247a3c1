"""Straight-line quintic trajectory, the smooth stop, and the line checks of the manus driver."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from grasp_common.arm_model import ArmModel, load_arm
from grasp_common.config import load_yaml
from grasp_common.timelaw import PolynomialTrajectory
from hypothesis import given, settings
from hypothesis import strategies as st
from manus_driver.trajectory import CartesianLine, check_line, line_singularity_distance, stop_warp

ARM = load_arm()
PAPER = CartesianLine(np.array([-0.1, 0.1]), np.array([-0.1, -0.1]), 2.0)


def test_boundary_conditions_of_the_quintic_line():
    for t, p in ((0.0, PAPER.start), (2.0, PAPER.end)):
        pos, vel, acc = PAPER.sample(t)
        np.testing.assert_allclose(pos, p, atol=1e-15)
        np.testing.assert_allclose(vel, 0.0, atol=1e-15)
        np.testing.assert_allclose(acc, 0.0, atol=1e-15)
    # just inside the ends velocity and acceleration tend to zero too (continuity)
    for t in (1e-6, 2.0 - 1e-6):
        _, vel, acc = PAPER.sample(t)
        assert np.linalg.norm(vel) < 1e-9 and np.linalg.norm(acc) < 1e-4
    # held outside the motion
    np.testing.assert_allclose(PAPER.sample(5.0)[0], PAPER.end)
    np.testing.assert_allclose(PAPER.sample(-1.0)[0], PAPER.start)


def test_paper_move_keeps_x_constant_and_peaks_at_0p1875_mps_at_1s():
    t = np.linspace(0.0, 2.0, 2001)
    pos, vel, _ = PAPER.sample_many(t)
    np.testing.assert_array_equal(pos[:, 0], -0.1)
    np.testing.assert_array_equal(vel[:, 0], 0.0)
    speed = np.linalg.norm(vel, axis=1)
    assert t[np.argmax(speed)] == pytest.approx(1.0)
    assert speed.max() == pytest.approx(0.1875, abs=1e-12)
    assert PAPER.peak_speed == pytest.approx(0.1875)
    assert PAPER.length == pytest.approx(0.2)
    # monotonic motion towards the target, half way at mid-time
    assert np.all(np.diff(pos[:, 1]) <= 0)
    assert PAPER.sample(1.0)[0][1] == pytest.approx(0.0, abs=1e-15)


def test_line_is_the_shared_polynomial_trajectory():
    ref = PolynomialTrajectory(PAPER.start, PAPER.end, 2.0, "quintic")
    for t in np.linspace(-0.5, 2.5, 37):
        for a, b in zip(PAPER.sample(t), ref.sample(t), strict=True):
            np.testing.assert_array_equal(a, b)
    with pytest.raises(ValueError, match="duration"):
        CartesianLine(np.zeros(2), np.ones(2), 0.0)


def test_velocity_and_acceleration_are_derivatives():
    line = CartesianLine(np.array([0.1, -0.05]), np.array([-0.12, 0.15]), 1.3)
    h = 1e-6
    for t in np.linspace(0.05, 1.25, 13):
        p_plus, v_plus, _ = line.sample(t + h)
        p_minus, v_minus, _ = line.sample(t - h)
        _, v, a = line.sample(t)
        np.testing.assert_allclose((p_plus - p_minus) / (2 * h), v, atol=1e-8)
        np.testing.assert_allclose((v_plus - v_minus) / (2 * h), a, atol=1e-6)


def test_stop_warp_slows_smoothly_to_rest():
    ts = 0.3
    assert stop_warp(0.0, ts) == (0.0, 1.0)
    advance, rate = stop_warp(ts, ts)
    assert advance == pytest.approx(ts / 2) and rate == 0.0
    assert stop_warp(10.0, ts) == stop_warp(ts, ts)
    h = 1e-7
    for t in np.linspace(0.01, 0.29, 15):
        d = (stop_warp(t + h, ts)[0] - stop_warp(t - h, ts)[0]) / (2 * h)
        assert d == pytest.approx(stop_warp(t, ts)[1], abs=1e-6)   # advance' = rate
    rates = [stop_warp(t, ts)[1] for t in np.linspace(0, ts, 50)]
    assert all(np.diff(rates) <= 0)
    assert stop_warp(0.1, 0.0) == (0.0, 0.0)


def _sampled_singularity_distance(arm, a, b, n=20001):
    s = np.linspace(0.0, 1.0, n)[:, None]
    return float(np.min(arm.singularity_distance(a + s * (b - a))))


@settings(max_examples=150, deadline=None)
@given(st.lists(st.floats(-0.9, 0.9), min_size=4, max_size=4))
def test_line_singularity_distance_is_exact(c):
    a, b = np.array(c[:2]), np.array(c[2:])
    exact = line_singularity_distance(ARM, a, b)
    sampled = _sampled_singularity_distance(ARM, a, b)
    step = np.linalg.norm(b - a) / 20000
    assert exact <= sampled + 1e-12
    assert sampled - exact <= step + 1e-9


def test_check_line_accepts_the_paper_move_and_refuses_out_of_workspace():
    assert check_line(ARM, [-0.1, 0.1], [-0.1, -0.1]) is None
    msg = check_line(ARM, [-0.1, 0.1], [-0.1, -0.25])
    assert msg is not None and "0.0500 m outside the workspace" in msg
    assert check_line(ARM, [-0.1, 0.1], [np.nan, 0.0]) is not None


def _wide_arm() -> ArmModel:
    """An arm whose workspace reaches to 5 mm of the outer singular circle."""
    data = copy.deepcopy(load_yaml("arm_mit_manus.yaml"))
    data["workspace"] = {"x": [-0.05, 0.05], "y": [-0.346, 0.2]}
    data["start_point"] = [0.0, 0.0]
    return ArmModel.from_dict(data)


def test_check_line_refuses_a_line_near_a_singularity_and_says_by_how_much():
    arm = _wide_arm()
    bx, by = arm.base
    reach = sum(arm.links)
    target = [bx, by - reach + 0.005]            # 5 mm from the outer boundary
    msg = check_line(arm, [bx, by - 0.4], target)
    assert msg is not None
    assert "0.0050 m from the arm's outer reach boundary" in msg
    assert "0.0150 m closer than the allowed 0.0200 m" in msg
    # Leaving a singular region is allowed: the line only moves away from the boundary.
    assert check_line(arm, target, [bx, by - 0.4]) is None
    # A line through the inner singularity (the shoulder axis for equal links) is refused.
    data = copy.deepcopy(load_yaml("arm_mit_manus.yaml"))
    data["base"] = [0.0, 0.1]
    arm2 = ArmModel.from_dict(data)
    msg2 = check_line(arm2, [-0.1, 0.15], [0.1, 0.05])
    assert msg2 is not None and "crosses the arm's inner reach boundary" in msg2

"""The polynomial time laws shared by both drivers."""

from __future__ import annotations

import numpy as np
import pytest
from grasp_common.timelaw import PolynomialTrajectory, time_law, time_law_at
from hypothesis import given, settings
from hypothesis import strategies as st


@pytest.mark.parametrize("law", ["cubic", "quintic"])
def test_boundary_conditions(law: str) -> None:
    s, ds, dds = time_law(law, np.array([0.0, 1.0]))
    np.testing.assert_allclose(s, [0.0, 1.0], atol=1e-15)
    np.testing.assert_allclose(ds, [0.0, 0.0], atol=1e-15)
    if law == "quintic":  # the quintic also starts and ends with zero acceleration
        np.testing.assert_allclose(time_law(law, np.array([1e-9, 1 - 1e-9]))[2], [0.0, 0.0], atol=1e-6)


def test_closed_forms() -> None:
    tau = np.linspace(0.0, 1.0, 101)[1:-1]
    s, ds, dds = time_law("quintic", tau)
    np.testing.assert_allclose(s, 10 * tau**3 - 15 * tau**4 + 6 * tau**5, rtol=0, atol=1e-14)
    np.testing.assert_allclose(ds, 30 * tau**2 - 60 * tau**3 + 30 * tau**4, atol=1e-13)
    np.testing.assert_allclose(dds, 60 * tau - 180 * tau**2 + 120 * tau**3, atol=1e-12)
    s, ds, dds = time_law("cubic", tau)
    np.testing.assert_allclose(s, 3 * tau**2 - 2 * tau**3, atol=1e-14)
    np.testing.assert_allclose(ds, 6 * tau - 6 * tau**2, atol=1e-13)
    np.testing.assert_allclose(dds, 6 - 12 * tau, atol=1e-12)


def test_paper_reach_peak_speed() -> None:
    """0.2 m in 2 s with the quintic: peak speed 0.1875 m/s at t = 1 s (design note)."""
    traj = PolynomialTrajectory(np.array([-0.1, 0.1]), np.array([-0.1, -0.1]), 2.0, "quintic")
    t = np.linspace(0.0, 2.0, 2001)
    p, v, _ = traj.sample_many(t)
    speed = np.linalg.norm(v, axis=1)
    assert speed.max() == pytest.approx(0.1875, abs=1e-9)
    assert t[np.argmax(speed)] == pytest.approx(1.0, abs=1e-3)
    np.testing.assert_array_equal(p[:, 0], -0.1)  # x constant along the paper's move


def test_cubic_peak_rate() -> None:
    """A 1.2 s cubic move peaks at 1.25 (qf - q0) per second at mid-time."""
    traj = PolynomialTrajectory(np.zeros(3), np.array([1.0, 0.5, -0.2]), 1.2, "cubic")
    _, v, _ = traj.sample(0.6)
    np.testing.assert_allclose(v, 1.25 * np.array([1.0, 0.5, -0.2]), rtol=1e-12)


@settings(max_examples=60, deadline=None)
@given(law=st.sampled_from(["cubic", "quintic"]),
       tau=st.lists(st.floats(0.0, 1.0), min_size=2, max_size=20))
def test_monotonic_and_bounded(law: str, tau: list[float]) -> None:
    t = np.sort(np.array(tau))
    s, ds, _ = time_law(law, t)
    assert np.all(np.diff(s) >= -1e-15)
    assert np.all((s >= 0.0) & (s <= 1.0))
    assert np.all(ds >= -1e-12)


@settings(max_examples=40, deadline=None)
@given(law=st.sampled_from(["cubic", "quintic"]), t=st.floats(-5.0, 10.0), t0=st.floats(-2.0, 2.0),
       duration=st.floats(0.05, 5.0))
def test_derivatives_match_finite_differences(law: str, t: float, t0: float, duration: float) -> None:
    traj = PolynomialTrajectory(np.array([0.3]), np.array([-0.7]), duration, law, t0)  # type: ignore[arg-type]
    h = 1e-6
    p1, v, a = traj.sample(t)
    if 0 < (t - t0) / duration - 2 * h / duration and (t - t0) / duration + 2 * h / duration < 1:
        pp, vp, _ = traj.sample(t + h)
        pm, vm, _ = traj.sample(t - h)
        np.testing.assert_allclose(v, (pp - pm) / (2 * h), atol=1e-6)
        np.testing.assert_allclose(a, (vp - vm) / (2 * h), atol=1e-4 / duration**2 + 1e-6)


def test_holds_outside_the_motion() -> None:
    traj = PolynomialTrajectory(np.array([1.0]), np.array([2.0]), 1.0, "cubic", t0=5.0)
    assert traj.sample(4.0)[0][0] == 1.0 and traj.sample(4.0)[1][0] == 0.0
    assert traj.sample(7.0)[0][0] == 2.0 and traj.sample(7.0)[1][0] == 0.0
    assert traj.t_end == 6.0


def test_rejects_bad_input() -> None:
    with pytest.raises(ValueError, match="positive"):
        PolynomialTrajectory(np.zeros(2), np.ones(2), 0.0)
    with pytest.raises(ValueError, match="finite"):
        PolynomialTrajectory(np.array([np.nan]), np.ones(1), 1.0)
    with pytest.raises(ValueError, match="shape"):
        PolynomialTrajectory(np.zeros(2), np.ones(3), 1.0)
    with pytest.raises(ValueError, match="unknown time law"):
        time_law("septic", 0.5)  # type: ignore[arg-type]


@pytest.mark.parametrize("law", ["cubic", "quintic"])
def test_the_scalar_time_law_equals_the_array_one_to_the_last_bit(law: str) -> None:
    taus = np.concatenate([[-1.0, -1e-300, 0.0, 1e-12, 0.5, 1.0 - 1e-16, 1.0, 1.5, 7.0],
                           np.random.default_rng(3).uniform(-0.2, 1.2, 500)])
    arrays = time_law(law, taus)  # type: ignore[arg-type]
    for i, tau in enumerate(taus):
        assert time_law_at(law, float(tau)) == tuple(float(a[i]) for a in arrays), tau  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="unknown time law"):
        time_law_at("septic", 0.5)  # type: ignore[arg-type]

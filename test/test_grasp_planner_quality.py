"""Grasp quality (Ferrari-Canny epsilon and volume, GraspIt!'s L1 definition): known answers and invariants."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from grasp_planner.quality import (
    check_mu,
    contact_wrenches,
    friction_edges,
    grasp_quality,
    hull_quality,
    torque_scale,
)
from scipy.spatial.transform import Rotation

R = 0.02  # disc radius (m)
Z = np.array([0.0, 0.0, 1.0])


def _ring(angles_deg: list[float]) -> tuple[np.ndarray, np.ndarray]:
    a = np.radians(angles_deg)
    n = np.stack([np.cos(a), np.sin(a), np.zeros_like(a)], 1)
    return R * n, n


def _brute_force_epsilon(W: np.ndarray) -> float:
    """The origin's distance to the hull's boundary by enumerating every hyperplane through 6 points
    (independent of qhull): the supporting ones (all points on one side) are the facets' planes."""
    best = math.inf
    combos = np.array(list(itertools.combinations(range(W.shape[0]), 6)))
    S = W[combos]  # (C, 6, 6)
    E = S[:, 1:, :] - S[:, :1, :]
    _, sv, vt = np.linalg.svd(E)
    n = vt[:, -1, :]
    good = sv[:, -1] > 1e-9 * sv[:, 0]  # the 6 points span a hyperplane
    n, S = n[good], S[good]
    off = np.einsum("ck,ck->c", n, S[:, 0, :])
    side = W @ n.T - off[None, :]  # (points, C)
    up = np.all(side <= 1e-12, axis=0)
    down = np.all(side >= -1e-12, axis=0)
    for sel, sign in ((up, 1.0), (down, -1.0)):
        if sel.any():
            best = min(best, float(np.min(sign * off[sel])))
    return best


def test_hull_known_polytopes() -> None:
    cube = np.array(list(itertools.product([-1.0, 1.0], repeat=6)))
    eps, vol, fc = hull_quality(cube)
    assert fc and eps == pytest.approx(1.0, rel=1e-12) and vol == pytest.approx(64.0, rel=1e-9)
    cross = np.vstack([np.eye(6), -np.eye(6)])
    eps, vol, fc = hull_quality(cross)
    assert fc and eps == pytest.approx(1.0 / math.sqrt(6.0), rel=1e-12)
    assert vol == pytest.approx(2.0**6 / math.factorial(6), rel=1e-9)
    eps, vol, fc = hull_quality(cross + np.array([2.0, 0, 0, 0, 0, 0]))  # origin outside: no closure, same volume
    assert not fc and eps == 0.0 and vol == pytest.approx(2.0**6 / math.factorial(6), rel=1e-9)


@pytest.mark.parametrize("mu", [0.0, 0.5])
def test_opposing_pair_is_not_force_closure(mu: float) -> None:
    # Two opposing point contacts cannot resist a torque about the line through them (with or
    # without friction): every wrench lies in a hyperplane.
    p, n = _ring([0.0, 180.0])
    q = grasp_quality(p, n, np.zeros(3), Z, mu, R)
    assert (q.epsilon, q.volume, q.force_closure) == (0.0, 0.0, False)


def test_three_contacts_at_120_deg() -> None:
    p, n = _ring([0.0, 120.0, 240.0])
    assert not grasp_quality(p, n, np.zeros(3), Z, 0.0, R).force_closure  # frictionless: 3 wrenches
    q = grasp_quality(p, n, np.zeros(3), Z, 0.5, R)
    assert q.force_closure and q.n_contacts == 3
    W = contact_wrenches(p, n, np.zeros(3), Z, 0.5, R)
    assert q.epsilon == pytest.approx(_brute_force_epsilon(W), rel=1e-9)
    # the force along the axis is resisted by friction alone: epsilon <= mu, the best support there
    assert q.epsilon <= 0.5


def test_grasp_missing_one_direction() -> None:
    # Every contact on one quarter of the disc: nothing pushes the object back toward that quarter.
    p, n = _ring([0.0, 40.0, 80.0])
    q = grasp_quality(p, n, np.zeros(3), Z, 0.8, R)
    assert not q.force_closure and q.epsilon == 0.0 and q.volume > 0.0


def test_first_edge_along_the_axis_and_its_phase_matters() -> None:
    p, n = _ring([0.0, 120.0, 240.0])
    e = friction_edges(n, Z, 0.5)
    assert e.shape == (3, 8, 3)
    assert np.allclose(e[:, 0, :], -n + 0.5 * Z)
    W = contact_wrenches(p, n, np.zeros(3), Z, 0.5, R)
    assert np.allclose(np.linalg.norm(W[:, :3], axis=1), math.hypot(1.0, 0.5))  # unit normal force
    # The same cones turned by 22.5 deg about each normal give another epsilon: the phase is part of
    # the definition.
    tilted = Rotation.from_rotvec(np.radians(22.5) * n[0]).apply(Z)
    q0 = grasp_quality(p[:1], n[:1], np.zeros(3), Z, 0.5, R)
    assert q0.epsilon == 0.0
    q1 = grasp_quality(p, n, np.zeros(3), Z, 0.5, R)
    q2 = grasp_quality(p, n, np.zeros(3), tilted, 0.5, R)
    assert abs(q1.epsilon - q2.epsilon) > 1e-6


def test_invariant_under_rigid_motion() -> None:
    p, n = _ring([0.0, 100.0, 200.0, 290.0])
    p = p + np.array([0.0, 0.0, 0.01]) * np.arange(4)[:, None] / 3.0
    q = grasp_quality(p, n, np.zeros(3), Z, 0.4, R)
    assert q.force_closure
    rot = Rotation.from_euler("xyz", [0.3, -1.1, 2.0])
    shift = np.array([0.4, -0.2, 1.3])
    q2 = grasp_quality(rot.apply(p) + shift, rot.apply(n), shift, rot.apply(Z), 0.4, R)
    assert q2.epsilon == pytest.approx(q.epsilon, rel=1e-9)
    assert q2.volume == pytest.approx(q.volume, rel=1e-9)


def test_monotone_in_mu() -> None:
    p, n = _ring([0.0, 120.0, 240.0])
    eps = [grasp_quality(p, n, np.zeros(3), Z, mu, R).epsilon for mu in np.linspace(0.0, 1.5, 16)]
    vol = [grasp_quality(p, n, np.zeros(3), Z, mu, R).volume for mu in np.linspace(0.0, 1.5, 16)]
    assert all(b >= a - 1e-12 for a, b in itertools.pairwise(eps))
    assert all(b >= a - 1e-15 for a, b in itertools.pairwise(vol))
    assert eps[-1] > eps[1] > 0.0


def test_degenerate_sets_never_raise() -> None:
    assert hull_quality(np.zeros((3, 6))) == (0.0, 0.0, False)  # fewer than 7
    flat = np.random.default_rng(1).normal(size=(40, 6))
    flat[:, 5] = 0.0  # all in a hyperplane
    assert hull_quality(flat) == (0.0, 0.0, False)
    assert hull_quality(np.full((10, 6), np.nan)) == (0.0, 0.0, False)
    q = grasp_quality(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(3), Z, 0.5, R)
    assert (q.epsilon, q.force_closure, q.n_contacts) == (0.0, False, 0)


@pytest.mark.parametrize("bad", [-0.1, math.nan, math.inf, "x"])
def test_bad_mu(bad: object) -> None:
    with pytest.raises(ValueError, match="mu"):
        check_mu(bad)  # type: ignore[arg-type]
    p, n = _ring([0.0, 120.0, 240.0])
    with pytest.raises(ValueError, match="mu"):
        grasp_quality(p, n, np.zeros(3), Z, bad, R)  # type: ignore[arg-type]


def test_torque_scale() -> None:
    assert torque_scale(0.02) == 0.02
    assert torque_scale(0.03, 0.08) == pytest.approx(0.05)

"""Geometry helpers: distances to a line, rotations and quaternions."""

from __future__ import annotations

import math

import numpy as np
import pytest
from grasp_common.geometry import (
    matrix_from_quat,
    point_axis_distance,
    quat_from_matrix,
    rotation_x,
    segment_axis_distance,
)
from scipy.spatial.transform import Rotation


def test_point_axis_distance() -> None:
    d = point_axis_distance([[3.0, 4.0, 7.0], [0.0, 0.0, -2.0]], [0.0, 0.0, 0.0], [0.0, 0.0, 5.0])
    assert np.allclose(d, [5.0, 0.0])
    # Broadcast over axes too; the direction's length and sign do not matter.
    d = point_axis_distance(np.zeros(3), [[1.0, 0.0, 0.0], [0.0, 2.0, 0.0]], [[0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
    assert np.allclose(d, [1.0, 2.0])


def test_segment_axis_distance_interior_end_and_parallel() -> None:
    axis_p, axis_u = np.zeros(3), np.array([0.0, 0.0, 1.0])
    # Segment crossing over the axis at distance 2: the closest point is its middle.
    dist, pt, s = segment_axis_distance([-1.0, 2.0, 5.0], [1.0, 2.0, -5.0], axis_p, axis_u)
    assert dist == pytest.approx(2.0) and s == pytest.approx(0.5) and np.allclose(pt, [0.0, 2.0, 0.0])
    # Segment moving away: the closest point is its start.
    dist, pt, s = segment_axis_distance([1.0, 0.0, 0.0], [3.0, 0.0, 1.0], axis_p, axis_u)
    assert dist == pytest.approx(1.0) and s == 0.0 and np.allclose(pt, [1.0, 0.0, 0.0])
    # Parallel to the axis: parameter 0 by convention, distance exact.
    dist, pt, s = segment_axis_distance([0.0, 3.0, 0.0], [0.0, 3.0, 4.0], axis_p, axis_u)
    assert dist == pytest.approx(3.0) and s == 0.0


def test_segment_axis_distance_matches_sampling() -> None:
    rng = np.random.default_rng(1)
    p0, p1 = rng.normal(size=(50, 3)), rng.normal(size=(50, 3))
    ap, au = rng.normal(size=(50, 3)), rng.normal(size=(50, 3))
    dist, pt, s = segment_axis_distance(p0, p1, ap, au)
    u = np.linspace(0, 1, 20001)[:, None, None]
    samples = point_axis_distance(p0 + u * (p1 - p0), ap, au).min(axis=0)
    assert np.all(dist <= samples + 1e-12) and np.allclose(dist, samples, atol=1e-6)
    assert np.allclose(point_axis_distance(pt, ap, au), dist)
    assert np.all((s >= 0) & (s <= 1))


def test_zero_axis_is_rejected() -> None:
    with pytest.raises(ValueError, match="non-zero"):
        point_axis_distance(np.zeros(3), np.zeros(3), np.zeros(3))


def test_quaternion_round_trip_against_scipy() -> None:
    R = Rotation.random(500, random_state=7)
    q = quat_from_matrix(R.as_matrix())
    ref = R.as_quat()  # scipy is (x, y, z, w) too
    ref = np.where(ref[:, 3:] < 0, -ref, ref)
    assert np.allclose(q, ref, atol=1e-12)
    assert np.allclose(matrix_from_quat(q), R.as_matrix(), atol=1e-12)


@pytest.mark.parametrize("angle", [0.0, math.pi / 2, math.pi, -math.pi / 2])
def test_quaternions_of_half_turns_and_axes(angle: float) -> None:
    for axis in np.eye(3):
        M = Rotation.from_rotvec(axis * angle).as_matrix()
        q = quat_from_matrix(M)
        assert np.linalg.norm(q) == pytest.approx(1.0) and q[3] >= 0.0
        assert np.allclose(matrix_from_quat(q), M, atol=1e-12)


def test_hand_orientation_quaternion() -> None:
    R_WH = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])  # +90 deg about x
    assert np.allclose(quat_from_matrix(R_WH), [math.sqrt(0.5), 0, 0, math.sqrt(0.5)])


def test_matrix_from_quat_normalizes_and_rejects_zero() -> None:
    assert np.allclose(matrix_from_quat([0.0, 0.0, 0.0, 2.0]), np.eye(3))
    with pytest.raises(ValueError, match="non-zero"):
        matrix_from_quat([0.0, 0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="shape"):
        matrix_from_quat([0.0, 0.0, 1.0])


def test_rotation_x() -> None:
    R = rotation_x([0.0, 0.3])
    assert R.shape == (2, 3, 3)
    assert np.allclose(R[0], np.eye(3))
    assert np.allclose(R[1], Rotation.from_rotvec([0.3, 0, 0]).as_matrix())

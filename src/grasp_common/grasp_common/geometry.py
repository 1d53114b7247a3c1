"""Small pure geometry helpers: distances to a line (a cylinder's axis) and rotations.

Everything is vectorized over leading dimensions with numpy broadcasting. Quaternions are
``(x, y, z, w)`` as in ROS messages. No rclpy here.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]

_EPS = 1e-300


def _unit(v: ArrayLike, name: str = "axis_dir") -> Array:
    """Normalize vectors along the last axis, rejecting zero or non-finite ones."""
    a = np.asarray(v, dtype=float)
    n = np.linalg.norm(a, axis=-1, keepdims=True)
    if not np.all(np.isfinite(n)) or np.any(n <= 1e-12):
        raise ValueError(f"{name} must be a finite non-zero 3-vector")
    return a / n


def point_axis_distance(points: ArrayLike, axis_point: ArrayLike, axis_dir: ArrayLike) -> Array:
    """Distance of points from an infinite line.

    Parameters
    ----------
    points : array_like, (..., 3)
    axis_point : array_like, (..., 3)
        A point on the line (broadcast against ``points``).
    axis_dir : array_like, (..., 3)
        The line's direction; need not be unit length, must be non-zero.

    Returns
    -------
    ndarray, (...)
        Perpendicular distance of each point from the line.
    """
    u = _unit(axis_dir)
    w = np.asarray(points, dtype=float) - np.asarray(axis_point, dtype=float)
    perp = w - np.sum(w * u, axis=-1, keepdims=True) * u
    return np.asarray(np.linalg.norm(perp, axis=-1))


def segment_axis_distance(
    p0: ArrayLike, p1: ArrayLike, axis_point: ArrayLike, axis_dir: ArrayLike
) -> tuple[Array, Array, Array]:
    """Smallest distance between segments ``p0 -> p1`` and an infinite line.

    Parameters
    ----------
    p0, p1 : array_like, (..., 3)
        Segment end points.
    axis_point, axis_dir : array_like, (..., 3)
        The line (direction need not be unit length).

    Returns
    -------
    distance : ndarray, (...)
        Minimum perpendicular distance from the line over the segment.
    closest : ndarray, (..., 3)
        The segment point where it is attained.
    param : ndarray, (...)
        Its parameter ``s`` in [0, 1] (``closest = p0 + s (p1 - p0)``); 0 for a segment parallel
        to the line or of zero length.
    """
    u = _unit(axis_dir)
    a0 = np.asarray(p0, dtype=float)
    seg = np.asarray(p1, dtype=float) - a0
    w0 = a0 - np.asarray(axis_point, dtype=float)
    w0p = w0 - np.sum(w0 * u, axis=-1, keepdims=True) * u
    sp = seg - np.sum(seg * u, axis=-1, keepdims=True) * u
    den = np.sum(sp * sp, axis=-1)
    num = -np.sum(w0p * sp, axis=-1)
    s = np.where(den > 1e-24, num / np.maximum(den, _EPS), 0.0)
    s = np.clip(s, 0.0, 1.0) + 0.0  # + 0.0 turns -0.0 into 0.0
    perp = w0p + s[..., None] * sp
    return np.asarray(np.linalg.norm(perp, axis=-1)), a0 + s[..., None] * seg, np.asarray(s)


def rotation_x(angle: ArrayLike) -> Array:
    """Rotation matrices about x by ``angle`` (rad), shape ``angle.shape + (3, 3)``."""
    a = np.asarray(angle, dtype=float)
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([o, z, z], -1), np.stack([z, c, -s], -1), np.stack([z, s, c], -1)], -2)


def quat_from_matrix(R: ArrayLike) -> Array:
    """Unit quaternion ``(x, y, z, w)`` of rotation matrices (..., 3, 3), with ``w >= 0``.

    Numerically stable for every rotation: ``4 q q^T`` is formed from the matrix entries and
    ``q`` read from its row with the largest diagonal entry (Shepperd's method).
    """
    m = np.asarray(R, dtype=float)
    if m.shape[-2:] != (3, 3):
        raise ValueError(f"expected rotation matrices of shape (..., 3, 3), got {m.shape}")
    m00, m01, m02 = m[..., 0, 0], m[..., 0, 1], m[..., 0, 2]
    m10, m11, m12 = m[..., 1, 0], m[..., 1, 1], m[..., 1, 2]
    m20, m21, m22 = m[..., 2, 0], m[..., 2, 1], m[..., 2, 2]
    tx = 1.0 + m00 - m11 - m22
    ty = 1.0 - m00 + m11 - m22
    tz = 1.0 - m00 - m11 + m22
    tw = 1.0 + m00 + m11 + m22
    A, B, C = m21 - m12, m02 - m20, m10 - m01  # 4wx, 4wy, 4wz
    D, E, F = m01 + m10, m02 + m20, m12 + m21  # 4xy, 4xz, 4yz
    Q = np.stack([tx, D, E, A, D, ty, F, B, E, F, tz, C, A, B, C, tw], -1).reshape(m.shape[:-2] + (4, 4))
    diag = np.stack([tx, ty, tz, tw], -1)
    k = np.argmax(diag, axis=-1)
    row = np.take_along_axis(Q, k[..., None, None], -2)[..., 0, :]
    q = row / np.linalg.norm(row, axis=-1, keepdims=True)
    return np.where(q[..., 3:4] < 0.0, -q, q)


def matrix_from_quat(xyzw: ArrayLike) -> Array:
    """Rotation matrices (..., 3, 3) of quaternions ``(x, y, z, w)`` (normalized here).

    Raises
    ------
    ValueError
        For a zero-length or non-finite quaternion.
    """
    q = np.asarray(xyzw, dtype=float)
    if q.shape[-1:] != (4,):
        raise ValueError(f"expected quaternions of shape (..., 4), got {q.shape}")
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    if not np.all(np.isfinite(n)) or np.any(n < 1e-12):
        raise ValueError("quaternion must be finite and non-zero")
    x, y, z, w = np.moveaxis(q / n, -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
    ], -2)

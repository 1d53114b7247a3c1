"""Cartesian PD torque law with per-joint saturation. Pure module: numpy only."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


def cartesian_pd(jacobian: ArrayLike, error: ArrayLike, error_rate: ArrayLike, kp: float | ArrayLike,
                 kd: float | ArrayLike, torque_limits: ArrayLike) -> tuple[FloatArray, BoolArray]:
    """Joint torques ``tau = J^T (Kp e + Kd e_dot)``, each clipped to its limit.

    Parameters
    ----------
    jacobian : array_like, shape (2, 2)
        End-effector Jacobian ``d p / d q`` at the measured joint angles.
    error, error_rate : array_like, shape (2,)
        ``e = p_desired - p`` (m) and ``e_dot = v_desired - v`` (m/s).
    kp, kd : float or array_like, shape (2,)
        Cartesian stiffness (N/m) and damping (N s/m): a scalar (isotropic) or per axis (x, y).
    torque_limits : array_like, shape (2,)
        Per-joint torque limits (N m), > 0.

    Returns
    -------
    tau : ndarray, shape (2,)
        Saturated joint torques (N m).
    saturated : ndarray of bool, shape (2,)
        Which joints were clipped.
    """
    jac = np.asarray(jacobian, dtype=float)
    force = np.asarray(kp, dtype=float) * np.asarray(error, dtype=float) \
        + np.asarray(kd, dtype=float) * np.asarray(error_rate, dtype=float)
    tau = jac.T @ force
    limits = np.asarray(torque_limits, dtype=float)
    saturated = np.abs(tau) > limits
    return np.clip(tau, -limits, limits), saturated

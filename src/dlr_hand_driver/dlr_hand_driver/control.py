"""Joint-space PD torque control with per-joint gains and torque saturation.

``tau = sat(Kp (q_d - q) + Kd (qd_d - qd), tau_max)``, element-wise per joint. Joints with
``kp = kd = 0`` and ``tau_max = 0`` (the hand's DIPs, coupled mechanically to the PIPs) always get
exactly zero. At rest on the desired point (``q = q_d``, ``qd = qd_d = 0``) the torque is exactly
zero. Pure module: numpy only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


@dataclass(frozen=True)
class JointGains:
    """Per-joint PD gains and torque limits.

    Attributes
    ----------
    kp : ndarray
        Proportional gains (N m / rad), >= 0.
    kd : ndarray
        Derivative gains (N m s / rad), >= 0.
    tau_max : ndarray
        Torque magnitude limits (N m), >= 0; 0 means the joint is never driven.
    """

    kp: FloatArray
    kd: FloatArray
    tau_max: FloatArray

    def __post_init__(self) -> None:
        arrays = {}
        for name in ("kp", "kd", "tau_max"):
            a = np.asarray(getattr(self, name), dtype=float).reshape(-1)
            if not np.all(np.isfinite(a)) or np.any(a < 0.0):
                raise ValueError(f"gains: every {name} must be a finite number >= 0, got {a.tolist()}")
            arrays[name] = a
        if not arrays["kp"].shape == arrays["kd"].shape == arrays["tau_max"].shape:
            raise ValueError("gains: kp, kd and tau_max must have one value per joint "
                             f"(got {arrays['kp'].size}, {arrays['kd'].size}, {arrays['tau_max'].size})")
        for name, a in arrays.items():
            a.setflags(write=False)
            object.__setattr__(self, name, a)

    @property
    def size(self) -> int:
        """Number of joints."""
        return int(self.kp.size)


def pd_torque(gains: JointGains, q_des: ArrayLike, qd_des: ArrayLike, q: ArrayLike,
              qd: ArrayLike) -> tuple[FloatArray, BoolArray]:
    """Saturated joint-space PD torque.

    Parameters
    ----------
    gains : JointGains
        Per-joint gains and limits.
    q_des, qd_des : array_like
        Desired joint positions (rad) and velocities (rad/s).
    q, qd : array_like
        Measured joint positions (rad) and velocities (rad/s).

    Returns
    -------
    tau : ndarray
        Commanded torques (N m), each within ``[-tau_max, tau_max]``.
    saturated : ndarray of bool
        Where the unsaturated PD torque exceeded the limit.
    """
    e = np.asarray(q_des, dtype=float) - np.asarray(q, dtype=float)
    ed = np.asarray(qd_des, dtype=float) - np.asarray(qd, dtype=float)
    raw = gains.kp * e + gains.kd * ed
    tau = np.clip(raw, -gains.tau_max, gains.tau_max)
    return tau, np.abs(raw) > gains.tau_max

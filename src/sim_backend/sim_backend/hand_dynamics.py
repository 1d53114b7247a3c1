"""Joint-level dynamics of the DLR-HIT-Hand II fingers (no rclpy).

The hand's 20 joints (``{thumb,index,middle,ring,little}_{abd,mcp,pip,dip}``, finger-major) reduce
to 12 degrees of freedom: for each of index, middle, ring and little an abduction, an MCP and a
PIP-DIP pair (the DIP is driven 1:1 by the PIP through the finger's mechanism, so the pair moves as
one coordinate with the pair's summed inertia, damping and friction, and the pair's torque is
``tau_pip + tau_dip`` by virtual work). The thumb is held by its mechanism in the fixed opposition
posture of the hand YAML and is not integrated.

Each degree of freedom is a decoupled rotor ``I qdd = tau - b qd - f_c sign(qd) + contact``
(reflected motor inertia dominates the links' own inertia, so coupling between joints is
neglected; an ASSUMPTION documented in config/sim_backend.yaml). The step is semi-implicit
Euler with the damping and the Coulomb friction taken implicitly: with
``w = qd + dt tau / I`` the new velocity is zero when ``|w| <= dt f_c / I`` (sticking) and
``(w - sign(w) dt f_c / I) / (1 + dt b / I)`` otherwise. That is unconditionally stable for any
damping and friction, keeps a joint exactly at rest under zero torque, and is exact for a free
joint (constant velocity, so kinetic energy is conserved without damping and torque). Contact
impulses (:mod:`sim_backend.contact`) are added to that velocity (through ``1 / (I + dt b)``,
as the implicit damping asks) before positions are updated;
the joint limits are hard stops.

Arrays are shaped ``(4, 3)``: fingers index, middle, ring, little by columns abd, mcp, pip.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from grasp_common.hand_model import FINGERS, JOINT_NAMES, JOINTS, LONG_FINGERS
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

__all__ = ["FINGERS", "JOINTS", "JOINT_NAMES", "LONG_FINGERS", "HandParameters", "HandDynamics"]

N_ACTIVE = len(LONG_FINGERS)


def _per_joint(name: str, value: ArrayLike, positive: bool) -> FloatArray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (4,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"hand dynamics: {name} must be 4 finite numbers (abd, mcp, pip, dip), got {value!r}")
    if positive and np.any(arr <= 0.0):
        raise ValueError(f"hand dynamics: {name} must be > 0, got {value!r}")
    if not positive and np.any(arr < 0.0):
        raise ValueError(f"hand dynamics: {name} must be >= 0, got {value!r}")
    return arr


@dataclass(frozen=True)
class HandParameters:
    """Per-joint-type dynamic parameters, each ordered (abd, mcp, pip, dip).

    Attributes
    ----------
    inertia : kg m^2 (effective, including reflected motor inertia)
    damping : N m s / rad
    friction : Coulomb friction, N m
    torque_limit : actuator saturation, N m
    lower, upper : joint limits (rad), hard stops
    thumb_posture : the thumb's held (abd, mcp, pip, dip) angles (rad)
    """

    inertia: FloatArray
    damping: FloatArray
    friction: FloatArray
    torque_limit: FloatArray
    lower: FloatArray
    upper: FloatArray
    thumb_posture: FloatArray

    @classmethod
    def create(cls, inertia: ArrayLike, damping: ArrayLike, friction: ArrayLike, torque_limit: ArrayLike,
               lower: ArrayLike, upper: ArrayLike, thumb_posture: ArrayLike) -> HandParameters:
        """Validate and build (every argument has 4 entries: abd, mcp, pip, dip)."""
        lo = np.asarray(lower, dtype=float)
        hi = np.asarray(upper, dtype=float)
        if lo.shape != (4,) or hi.shape != (4,) or not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
            raise ValueError("hand dynamics: joint limits must be 4 finite numbers each (abd, mcp, pip, dip)")
        if np.any(lo >= hi):
            raise ValueError(f"hand dynamics: lower limits {lo} must be below upper limits {hi}")
        return cls(
            inertia=_per_joint("inertia", inertia, True),
            damping=_per_joint("damping", damping, False),
            friction=_per_joint("friction", friction, False),
            torque_limit=_per_joint("torque_limit", torque_limit, False),
            lower=lo, upper=hi,
            thumb_posture=np.asarray(thumb_posture, dtype=float).reshape(4),
        )

    def without_dissipation(self) -> HandParameters:
        """The same hand with zero damping and friction (for energy checks)."""
        z = np.zeros(4)
        return HandParameters(self.inertia, z, z, self.torque_limit, self.lower, self.upper, self.thumb_posture)


def _reduce(per_type: FloatArray) -> FloatArray:
    """Map a per-joint-type (abd, mcp, pip, dip) quantity to the 3 DOF (abd, mcp, pip+dip)."""
    return np.array([per_type[0], per_type[1], per_type[2] + per_type[3]])


class HandDynamics:
    """Semi-implicit integrator for the 12 finger degrees of freedom.

    Parameters
    ----------
    params : HandParameters
    """

    def __init__(self, params: HandParameters) -> None:
        self.params = params
        row = _reduce(params.inertia)
        self.inertia = np.tile(row, (N_ACTIVE, 1))
        self.inv_inertia = 1.0 / self.inertia
        self.damping = np.tile(_reduce(params.damping), (N_ACTIVE, 1))
        self.friction = np.tile(_reduce(params.friction), (N_ACTIVE, 1))
        self.lower = np.tile(params.lower[:3], (N_ACTIVE, 1))
        # The pair's range is the intersection of the PIP's and the DIP's ranges.
        self.lower[:, 2] = max(params.lower[2], params.lower[3])
        self.upper = np.tile(params.upper[:3], (N_ACTIVE, 1))
        self.upper[:, 2] = min(params.upper[2], params.upper[3])
        lim = np.tile(params.torque_limit, (len(FINGERS), 1))
        self.torque_limit20 = lim.reshape(-1)

    # -- torque and state mapping -------------------------------------------------------------
    def reduce_torque(self, tau20: FloatArray) -> FloatArray:
        """Saturate the 20 joint torques and map them to the (4, 3) DOF torques (thumb dropped)."""
        lim = self.torque_limit20
        t = np.clip(tau20, -lim, lim).reshape(len(FINGERS), 4)[1:]
        out = t[:, :3].copy()
        out[:, 2] += t[:, 3]
        return out

    def expand(self, dof: FloatArray, thumb: FloatArray) -> FloatArray:
        """Map (4, 3) DOF values to the 20 joints: DIP = PIP, thumb row given."""
        out = np.empty((len(FINGERS), 4))
        out[0] = thumb
        out[1:, :3] = dof
        out[1:, 3] = dof[:, 2]
        return out.reshape(-1)

    def clip_to_limits(self, q: FloatArray) -> FloatArray:
        """Return ``q`` (4, 3) clipped into the joint ranges."""
        return np.clip(q, self.lower, self.upper)

    # -- integration ----------------------------------------------------------------------------
    def free_velocity(self, v: FloatArray, tau: FloatArray, dt: float) -> FloatArray:
        """Velocity after one step under ``tau`` with implicit damping and Coulomb friction, before contact."""
        w = v + dt * tau * self.inv_inertia
        stick = dt * self.friction * self.inv_inertia
        out = (w - np.sign(w) * stick) / (1.0 + dt * self.damping * self.inv_inertia)
        out[np.abs(w) <= stick] = 0.0
        return out

    def impulse_inverse_inertia(self, dt: float) -> FloatArray:
        """``1 / (I + dt b)``: how an impulse changes the velocity within the implicit damping step.

        From ``I (v' - v) = dt (tau - b v' - f) + J^T lambda``: ``v' = v_free + J^T lambda / (I + dt b)``.
        """
        return np.asarray(1.0 / (self.inertia + dt * self.damping), dtype=float)

    def integrate_positions(self, q: FloatArray, v: FloatArray, dt: float) -> tuple[FloatArray, FloatArray]:
        """Advance positions with the final velocity and apply the joint-limit stops.

        Returns the new positions and velocities (velocity into a limit is zeroed).
        """
        qn = q + dt * v
        below = qn < self.lower
        above = qn > self.upper
        if below.any() or above.any():
            qn = np.where(below, self.lower, np.where(above, self.upper, qn))
            v = np.where((below & (v < 0.0)) | (above & (v > 0.0)), 0.0, v)
        return qn, v

    def kinetic_energy(self, v: FloatArray) -> float:
        """Return the fingers' kinetic energy ``sum I v^2 / 2`` (J)."""
        return float(0.5 * np.sum(self.inertia * v * v))

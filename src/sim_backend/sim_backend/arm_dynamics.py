"""Rigid-body dynamics of the MIT-Manus modelled as a two-link planar arm (no rclpy).

Joint coordinates: ``q = (q1, q2)`` with ``q1`` the shoulder angle and ``q2`` the elbow angle
*relative* to the first link (0 = arm straight), as in :mod:`grasp_common.arm_model`. The arm
moves in the horizontal plane of the world frame (z_W up, along both joint axes), so gravity does
no work and does not appear. The equations of motion are

    M(q) qdd + C(q, qd) qd + B qd + F_c(qd) = tau

with, for link i of length ``l_i``, mass ``m_i``, centre of mass ``c_i`` from its joint and
inertia ``I_i`` about its centre of mass (Spong, Hutchinson and Vidyasagar, section 7.4):

    M11 = I1 + I2 + m1 c1^2 + m2 (l1^2 + c2^2 + 2 l1 c2 cos q2)
    M12 = I2 + m2 (c2^2 + l1 c2 cos q2),   M22 = I2 + m2 c2^2
    C qd = (-h qd2 (2 qd1 + qd2), h qd1^2),   h = m2 l1 c2 sin q2

``B`` is viscous joint damping and ``F_c`` Coulomb friction, regularized as
``coulomb * tanh(qd / friction_velocity)`` so that the fixed-step RK4 integrator stays accurate
(the arm's inertia is large enough that the regularization is not stiff at 1 kHz).

The code uses plain Python floats: for a 2x2 system that is several times faster than numpy and
keeps a physics step in a few microseconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

State = tuple[float, float, float, float]  # (q1, q2, qd1, qd2)


@dataclass(frozen=True)
class ArmParameters:
    """Link geometry and dynamic parameters of the two-link arm (SI units).

    Attributes
    ----------
    lengths : (l1, l2), m
    masses : (m1, m2), kg
    com : (c1, c2), centre-of-mass distance from each link's joint, m
    inertias : (I1, I2), about each link's centre of mass, kg m^2
    damping : viscous joint damping, N m s / rad
    coulomb : Coulomb joint friction, N m
    torque_limits : actuator saturation, N m (commands are clipped to +-limit)
    friction_velocity : velocity scale of the tanh-regularized Coulomb friction, rad/s
    """

    lengths: tuple[float, float]
    masses: tuple[float, float]
    com: tuple[float, float]
    inertias: tuple[float, float]
    damping: tuple[float, float]
    coulomb: tuple[float, float]
    torque_limits: tuple[float, float]
    friction_velocity: float = 1e-3

    def __post_init__(self) -> None:
        for name in ("lengths", "masses", "com", "inertias", "damping", "coulomb", "torque_limits"):
            value = getattr(self, name)
            if len(value) != 2 or not all(math.isfinite(float(v)) for v in value):
                raise ValueError(f"arm dynamics: {name} must be two finite numbers, got {value!r}")
        for name in ("lengths", "masses", "inertias"):
            if min(getattr(self, name)) <= 0.0:
                raise ValueError(f"arm dynamics: {name} must be positive, got {getattr(self, name)!r}")
        for name in ("com", "damping", "coulomb", "torque_limits"):
            if min(getattr(self, name)) < 0.0:
                raise ValueError(f"arm dynamics: {name} must be >= 0, got {getattr(self, name)!r}")
        if not self.friction_velocity > 0.0:
            raise ValueError(f"arm dynamics: friction_velocity must be > 0, got {self.friction_velocity!r}")

    @classmethod
    def from_model(cls, model: Any, friction_velocity: float) -> ArmParameters:
        """Build from a :class:`grasp_common.arm_model.ArmModel` (its ``links`` and ``dynamics``)."""
        dyn = model.dynamics

        def pair(v: Any) -> tuple[float, float]:
            a, b = (float(x) for x in v)
            return (a, b)

        return cls(
            lengths=pair(model.links),
            masses=pair(dyn.masses),
            com=pair(dyn.com),
            inertias=pair(dyn.inertias),
            damping=pair(dyn.damping),
            coulomb=pair(dyn.coulomb),
            torque_limits=pair(dyn.torque_limits),
            friction_velocity=float(friction_velocity),
        )

    def without_dissipation(self) -> ArmParameters:
        """The same arm with zero damping and friction (for energy checks)."""
        return ArmParameters(self.lengths, self.masses, self.com, self.inertias, (0.0, 0.0), (0.0, 0.0),
                             self.torque_limits, self.friction_velocity)


class ArmDynamics:
    """Equations of motion and a fixed-step RK4 integrator for the two-link arm.

    Parameters
    ----------
    params : ArmParameters
    """

    def __init__(self, params: ArmParameters) -> None:
        self.params = params
        l1, _ = params.lengths
        m1, m2 = params.masses
        c1, c2 = params.com
        i1, i2 = params.inertias
        # Constant parts of the mass matrix.
        self._a = i1 + i2 + m1 * c1 * c1 + m2 * (l1 * l1 + c2 * c2)
        self._b = m2 * l1 * c2
        self._d = i2 + m2 * c2 * c2
        self._b1, self._b2 = params.damping
        self._f1, self._f2 = params.coulomb
        self._vf = params.friction_velocity
        self._lim1, self._lim2 = params.torque_limits

    def mass_matrix(self, q2: float) -> tuple[float, float, float]:
        """Return ``(M11, M12, M22)`` of the symmetric mass matrix at elbow angle ``q2``."""
        bc = self._b * math.cos(q2)
        return self._a + 2.0 * bc, self._d + bc, self._d

    def coriolis(self, q2: float, qd1: float, qd2: float) -> tuple[float, float]:
        """Return the Coriolis and centrifugal torques ``C(q, qd) qd``."""
        h = self._b * math.sin(q2)
        return -h * qd2 * (2.0 * qd1 + qd2), h * qd1 * qd1

    def friction(self, qd1: float, qd2: float) -> tuple[float, float]:
        """Return viscous plus regularized Coulomb friction torques (opposing the motion)."""
        vf = self._vf
        return (self._b1 * qd1 + self._f1 * math.tanh(qd1 / vf),
                self._b2 * qd2 + self._f2 * math.tanh(qd2 / vf))

    def saturate(self, tau1: float, tau2: float) -> tuple[float, float]:
        """Clip commanded torques to the actuator limits."""
        l1, l2 = self._lim1, self._lim2
        return (l1 if tau1 > l1 else (-l1 if tau1 < -l1 else tau1),
                l2 if tau2 > l2 else (-l2 if tau2 < -l2 else tau2))

    def acceleration(self, q2: float, qd1: float, qd2: float, tau1: float, tau2: float) -> tuple[float, float]:
        """Forward dynamics: joint accelerations under the (already saturated) torques."""
        bc = self._b * math.cos(q2)
        m11 = self._a + 2.0 * bc
        m12 = self._d + bc
        m22 = self._d
        h = self._b * math.sin(q2)
        vf = self._vf
        r1 = tau1 + h * qd2 * (2.0 * qd1 + qd2) - self._b1 * qd1 - self._f1 * math.tanh(qd1 / vf)
        r2 = tau2 - h * qd1 * qd1 - self._b2 * qd2 - self._f2 * math.tanh(qd2 / vf)
        det = m11 * m22 - m12 * m12
        return (m22 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det

    def kinetic_energy(self, q2: float, qd1: float, qd2: float) -> float:
        """Return ``qd^T M(q) qd / 2`` (J); the arm has no potential energy in its plane."""
        m11, m12, m22 = self.mass_matrix(q2)
        return 0.5 * (m11 * qd1 * qd1 + 2.0 * m12 * qd1 * qd2 + m22 * qd2 * qd2)

    def step(self, state: State, tau1: float, tau2: float, dt: float) -> State:
        """Advance one fixed RK4 step of length ``dt`` with torques held constant (zero-order hold).

        Parameters
        ----------
        state : (q1, q2, qd1, qd2)
        tau1, tau2 : applied joint torques (N m), already saturated
        dt : step length (s)

        Returns
        -------
        (q1, q2, qd1, qd2) after the step.
        """
        q1, q2, v1, v2 = state
        acc = self.acceleration
        a1, b1 = acc(q2, v1, v2, tau1, tau2)
        h = 0.5 * dt
        k2v1, k2v2 = v1 + h * a1, v2 + h * b1
        a2, b2 = acc(q2 + h * v2, k2v1, k2v2, tau1, tau2)
        k3v1, k3v2 = v1 + h * a2, v2 + h * b2
        a3, b3 = acc(q2 + h * k2v2, k3v1, k3v2, tau1, tau2)
        k4v1, k4v2 = v1 + dt * a3, v2 + dt * b3
        a4, b4 = acc(q2 + dt * k3v2, k4v1, k4v2, tau1, tau2)
        s = dt / 6.0
        return (
            q1 + s * (v1 + 2.0 * k2v1 + 2.0 * k3v1 + k4v1),
            q2 + s * (v2 + 2.0 * k2v2 + 2.0 * k3v2 + k4v2),
            v1 + s * (a1 + 2.0 * a2 + 2.0 * a3 + a4),
            v2 + s * (b1 + 2.0 * b2 + 2.0 * b3 + b4),
        )

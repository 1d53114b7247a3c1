"""The whole simulated system: arm, fingers and object, advanced in fixed integer-nanosecond steps (no rclpy).

One physics step of length ``dt = 1 / physics_rate`` (exactly ``step_ns`` nanoseconds; time is
``steps * step_ns``, never a float sum):

1. the arm: saturated torques, one RK4 step of :class:`~sim_backend.arm_dynamics.ArmDynamics`;
2. the hand's pose in the world from the new arm angles (``CMC_W = ee_to_cmc(fk(q_arm))``,
   orientation ``R_WH``) and the cylinder expressed in the hand frame H;
3. the fingers: semi-implicit step of :class:`~sim_backend.hand_dynamics.HandDynamics` with the
   contact constraints of :class:`~sim_backend.contact.ContactModel`, then the joint-limit stops.

Torques are held constant over :meth:`Simulator.step`'s ``n`` substeps (zero-order hold, as the
hardware's amplifiers do between commands).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from grasp_common.arm_model import ArmModel, load_arm
from grasp_common.config import node_parameters
from grasp_common.hand_model import JOINT_NAMES, JOINTS, LONG_FINGERS, HandModel, load_hand
from numpy.typing import ArrayLike, NDArray

from sim_backend.arm_dynamics import ArmDynamics, ArmParameters
from sim_backend.contact import Contact, ContactModel, ContactParameters, ContactState, Cylinder, WorldContact
from sim_backend.hand_dynamics import HandDynamics, HandParameters

FloatArray = NDArray[np.float64]

NS_PER_S = 1_000_000_000


@dataclass(frozen=True)
class JointSnapshot:
    """Positions, velocities and efforts of one device at one instant (plain tuples)."""

    stamp_ns: int
    position: tuple[float, ...]
    velocity: tuple[float, ...]
    effort: tuple[float, ...]


def step_period_ns(rate: float, name: str = "physics_rate") -> int:
    """Integer period (ns) of a rate that divides one second exactly; ValueError otherwise."""
    if not (isinstance(rate, (int, float)) and math.isfinite(rate) and rate > 0):
        raise ValueError(f"{name} must be a positive number, got {rate!r}")
    period = round(NS_PER_S / rate)
    if period <= 0 or abs(period * rate - NS_PER_S) > 1e-6 * NS_PER_S or NS_PER_S % period:
        raise ValueError(f"{name} = {rate} Hz does not give an integer number of nanoseconds per step "
                         f"dividing one second; choose a divisor of 1e9 (e.g. 500, 1000, 2000)")
    return period


def open_hand_posture(hand: HandModel, mcp: float, pip: float, abd: float) -> FloatArray:
    """Initial DOF array (4, 3) of the long fingers: the same (abd, mcp, pip) on every finger."""
    return np.tile(np.array([abd, mcp, pip], dtype=float), (len(LONG_FINGERS), 1))


class Simulator:
    """Arm, fingers and the object, stepped together: the ``builtin`` engine (:class:`sim_backend.engine.Engine`).

    Parameters
    ----------
    arm_model : ArmModel
        Kinematics and the hand mount (``fk``, ``ee_to_cmc``).
    arm_params : ArmParameters
    hand : HandModel
    hand_params : HandParameters
    contact_params : ContactParameters
    physics_rate : float
        Hz; must give an integer number of nanoseconds per step.
    arm_q0 : (2,) initial arm angles (rad); zero velocity
    hand_q0 : (4, 3) initial finger DOF (abd, mcp, pip); zero velocity
    cylinder : Cylinder, optional
    """

    def __init__(self, arm_model: ArmModel, arm_params: ArmParameters, hand: HandModel, hand_params: HandParameters,
                 contact_params: ContactParameters, physics_rate: float, arm_q0: ArrayLike, hand_q0: ArrayLike,
                 cylinder: Cylinder | None = None) -> None:
        self.name = "builtin"
        self.arm_model = arm_model
        self.hand = hand
        self.arm = ArmDynamics(arm_params)
        self.fingers = HandDynamics(hand_params)
        self.contact = ContactModel(hand, contact_params)
        self.step_ns = step_period_ns(physics_rate)
        self.dt = self.step_ns / NS_PER_S
        self._R_WH = np.asarray(hand.R_WH, dtype=float)
        self._thumb = np.asarray(hand_params.thumb_posture, dtype=float).copy()
        self.arm_joint_names: tuple[str, ...] = tuple(arm_model.joint_names)
        self.hand_joint_names: tuple[str, ...] = JOINT_NAMES
        self.cylinder = Cylinder((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), 1.0, 1.0, present=False)
        self._cyl_world: tuple[FloatArray, FloatArray] | None = None
        self._clear_arm: tuple[float, float] | None = None
        l1, l2 = (float(x) for x in arm_model.links)
        self._reach1, self._reach2 = l1 + l2, l2
        self.reset(arm_q0, hand_q0)
        if cylinder is not None:
            self.set_cylinder(cylinder)

    # -- state ----------------------------------------------------------------------------------
    def reset(self, arm_q0: ArrayLike, hand_q0: ArrayLike) -> None:
        """Put the system at rest at the given angles, time zero, zero applied torques."""
        q = np.asarray(arm_q0, dtype=float).reshape(-1)
        if q.shape != (2,) or not np.all(np.isfinite(q)):
            raise ValueError(f"initial arm angles must be two finite numbers, got {arm_q0!r}")
        hq = np.asarray(hand_q0, dtype=float)
        if hq.shape != (len(LONG_FINGERS), 3) or not np.all(np.isfinite(hq)):
            raise ValueError(f"initial finger posture must be finite, shape (4, 3), got {hq.shape}")
        self.arm_state: tuple[float, float, float, float] = (float(q[0]), float(q[1]), 0.0, 0.0)
        self.hand_q = self.fingers.clip_to_limits(hq)
        self.hand_v = np.zeros_like(self.hand_q)
        self.arm_tau: tuple[float, float] = (0.0, 0.0)
        self.hand_tau20 = np.zeros(len(JOINT_NAMES))
        self.steps = 0
        self.contact_state: ContactState | None = None
        self._clear_arm = None
        if hasattr(self, "contact"):
            self.contact.forget_clearance()

    @property
    def contacts(self) -> list[Contact]:
        """The links touching the object after the last step (finger, link, point in H, force)."""
        return [] if self.contact_state is None else self.contact_state.contacts()

    @property
    def time_ns(self) -> int:
        """Simulated time (ns) = steps x step_ns."""
        return self.steps * self.step_ns

    movable_object = False

    def check_scene(self, p: dict[str, Any]) -> None:
        """ValueError unless the ``object.*`` parameters give a valid cylinder."""
        cylinder_from_parameters(p)

    def apply_scene(self, p: dict[str, Any]) -> None:
        """Place the cylinder of the ``object.*`` parameters (mass and friction mean nothing here)."""
        self.set_cylinder(cylinder_from_parameters(p))

    def object_in_hand(self) -> FloatArray | None:
        """The (fixed) object's centre in the hand frame H, or None without an object."""
        if not self.cylinder.present:
            return None
        return np.asarray(self._R_WH.T @ (np.asarray(self.cylinder.position) - self.cmc_world()), dtype=float)

    def object_world_pose(self) -> tuple[FloatArray, FloatArray] | None:
        """The (fixed) object's centre and quaternion (x, y, z, w) in the world, or None."""
        c = self.cylinder
        return (np.asarray(c.position, dtype=float), np.asarray(c.quaternion, dtype=float)) if c.present else None

    def set_object_force(self, force: ArrayLike) -> None:
        """ValueError: the builtin object is fixed in the world (no force can move it)."""
        raise ValueError("the builtin engine's object is fixed in the world: no force can act on it")

    def set_table(self, present: bool) -> None:
        """Nothing: the builtin object needs no table (it is fixed)."""

    @property
    def failure(self) -> str | None:
        """Always None: the builtin integrators are unconditionally stable (see the module docstrings)."""
        return None

    def world_contacts(self) -> list[WorldContact]:
        """The links touching the object after the last step, points in the world frame."""
        out = []
        for c in self.contacts:
            p = self.to_world(c.point_h)
            out.append(WorldContact(c.finger, c.link, c.joint, (float(p[0]), float(p[1]), float(p[2])),
                                    float(c.normal_force), float(c.penetration)))
        return out

    def save_state(self) -> tuple[Any, ...]:
        """A copy of the physical state (arm, fingers, applied torques, the last contact solve)."""
        return (self.arm_state, self.hand_q.copy(), self.hand_v.copy(), self.arm_tau, self.hand_tau20.copy(),
                self.contact_state)

    def restore_state(self, state: tuple[Any, ...]) -> None:
        """Put back a :meth:`save_state` copy; time (``steps``) keeps counting forward."""
        self.arm_state, hand_q, hand_v, self.arm_tau, hand_tau20, self.contact_state = state
        self.hand_q, self.hand_v, self.hand_tau20 = hand_q.copy(), hand_v.copy(), hand_tau20.copy()
        self._clear_arm = None
        self.contact.forget_clearance()

    def set_cylinder(self, cylinder: Cylinder) -> None:
        """Place (or, with ``present=False``, remove) the object."""
        self.cylinder = cylinder
        self._clear_arm = None
        self.contact.forget_clearance()
        self._cyl_world = (np.asarray(cylinder.position, dtype=float), cylinder.axis) if cylinder.present else None
        if not cylinder.present:
            self.contact_state = None

    def cmc_world(self) -> FloatArray:
        """The hand frame's origin (CMC) in the world for the current arm angles."""
        q1, q2 = self.arm_state[0], self.arm_state[1]
        return np.asarray(self.arm_model.ee_to_cmc(self.arm_model.fk(np.array([q1, q2]))), dtype=float)

    def to_world(self, p_h: ArrayLike) -> FloatArray:
        """Map a point from the hand frame H to the world, at the current arm pose."""
        return np.asarray(self.cmc_world() + self._R_WH @ np.asarray(p_h, dtype=float), dtype=float)

    # -- stepping -------------------------------------------------------------------------------
    def step(self, n: int, arm_tau: ArrayLike | None = None, hand_tau20: ArrayLike | None = None) -> None:
        """Advance ``n`` physics steps with the given torques held (None: keep the previous ones).

        Parameters
        ----------
        n : number of steps, >= 0
        arm_tau : (2,) shoulder and elbow torques (N m), saturated to the arm's limits
        hand_tau20 : (20,) hand joint torques in ``JOINT_NAMES`` order (N m), saturated; the
            thumb's are ignored (held), the DIP's is added to the PIP's (1:1 coupling)
        """
        if arm_tau is not None:
            t1, t2 = (float(x) for x in np.asarray(arm_tau, dtype=float).reshape(2))
            self.arm_tau = self.arm.saturate(t1, t2)
        if hand_tau20 is not None:
            self.hand_tau20 = np.clip(np.asarray(hand_tau20, dtype=float).reshape(-1),
                                      -self.fingers.torque_limit20, self.fingers.torque_limit20)
        tau_dof = self.fingers.reduce_torque(self.hand_tau20)
        tau1, tau2 = self.arm_tau
        dt = self.dt
        arm = self.arm
        fingers = self.fingers
        inv_i = fingers.impulse_inverse_inertia(dt)
        cyl = self.cylinder
        every = self.contact.params.geometry_every
        for _ in range(n):
            self.arm_state = arm.step(self.arm_state, tau1, tau2, dt)
            v = fingers.free_velocity(self.hand_v, tau_dof, dt)
            if self._cyl_world is not None and not self._certainly_clear():
                origin = self.cmc_world()
                pos_w, axis_w = self._cyl_world
                r_t = self._R_WH.T
                axis_point = r_t @ (pos_w - origin)
                axis_dir = r_t @ axis_w
                v, self.contact_state = self.contact.resolve(self.hand_q, v, inv_i, dt, axis_point, axis_dir,
                                                             cyl.radius, cyl.height, (self.steps + 1) % every == 0)
                self._clear_arm = self.arm_state[:2] if self.contact.is_clear else None
            elif self._cyl_world is not None:
                self.contact_state = None
            self.hand_q, self.hand_v = fingers.integrate_positions(self.hand_q, v, dt)
            self.steps += 1

    def _certainly_clear(self) -> bool:
        """Broad phase without kinematics: the arm and the fingers have not moved enough since every
        link was last found beyond the contact margin (the CMC moves at most
        ``(l1 + l2) |dq1| + l2 |dq2|``)."""
        ref = self._clear_arm
        if ref is None:
            return False
        q1, q2 = self.arm_state[0], self.arm_state[1]
        motion = self._reach1 * abs(q1 - ref[0]) + self._reach2 * abs(q2 - ref[1])
        return self.contact.certainly_clear(self.hand_q, motion)

    # -- outputs --------------------------------------------------------------------------------
    def arm_snapshot(self) -> JointSnapshot:
        """The arm's state now: positions, velocities, applied (saturated) torques."""
        q1, q2, v1, v2 = self.arm_state
        return JointSnapshot(self.time_ns, (q1, q2), (v1, v2), self.arm_tau)

    def hand_arrays(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The hand's 20 positions, velocities and efforts (JOINT_NAMES order).

        DIP = PIP (position, velocity); the PIP's and the DIP's effort are the coupled pair's
        applied torque; the thumb holds its posture with zero velocity and reports its applied torque.
        """
        f = self.fingers
        pos = f.expand(self.hand_q, self._thumb)
        vel = f.expand(self.hand_v, np.zeros(len(JOINTS)))
        t = self.hand_tau20.reshape(-1, len(JOINTS))
        eff = t.copy()
        pair = t[1:, 2] + t[1:, 3]
        eff[1:, 2] = pair
        eff[1:, 3] = pair
        return pos, vel, eff.reshape(-1)

    def hand_snapshot(self) -> JointSnapshot:
        """The hand's state now as plain tuples (see :meth:`hand_arrays`)."""
        pos, vel, eff = self.hand_arrays()
        return JointSnapshot(self.time_ns, tuple(pos.tolist()), tuple(vel.tolist()), tuple(eff.tolist()))

    def energy(self) -> float:
        """Total kinetic energy of arm and fingers (J); the system has no potential energy."""
        q1, q2, v1, v2 = self.arm_state
        return self.arm.kinetic_energy(q2, v1, v2) + self.fingers.kinetic_energy(self.hand_v)


def default_parameters(path: str = "sim_backend.yaml", node_name: str = "sim_backend") -> dict[str, Any]:
    """The backend's flat parameter dictionary from its ROS parameter file (defaults of the node)."""
    return node_parameters(path, node_name)


def cylinder_from_parameters(p: dict[str, Any]) -> Cylinder:
    """The scene's cylinder from the ``object.*`` parameters."""
    return Cylinder.create(p["object.position"], p["object.orientation"], float(p["object.radius"]),
                           float(p["object.height"]), bool(p["object.present"]))


def build_simulator(p: dict[str, Any], arm_model: ArmModel | None = None, hand: HandModel | None = None) -> Simulator:
    """Build the simulator from the backend's flat parameters (see config/sim_backend.yaml).

    The arm starts at rest at ``ik(start_point)`` of the arm file, every long finger at
    ``hand_initial_deg`` (clipped into the joint limits), the thumb at its posture.
    """
    arm_model = arm_model or load_arm(str(p["arm_file"]))
    hand = hand or load_hand(str(p["hand_file"]))
    arm_params = ArmParameters.from_model(arm_model, float(p["arm_friction_velocity"]))
    limits = [hand.joint_limits[k] for k in JOINTS]
    hand_params = HandParameters.create(
        p["hand_inertia"], p["hand_damping"], p["hand_friction"], p["hand_torque_limit"],
        [lo for lo, _ in limits], [hi for _, hi in limits], [hand.thumb_posture[k] for k in JOINTS])
    init = [math.radians(float(v)) for v in p["hand_initial_deg"]]
    if len(init) != 3:
        raise ValueError(f"hand_initial_deg must be [abd, mcp, pip], got {p['hand_initial_deg']!r}")
    contact = ContactParameters(float(p["contact.margin"]), float(p["contact.erp"]),
                                float(p["contact.report_distance"]), int(p["contact.geometry_every"]))
    return Simulator(arm_model, arm_params, hand, hand_params, contact, float(p["physics_rate"]),
                     arm_model.ik(arm_model.start_point), open_hand_posture(hand, init[1], init[2], init[0]),
                     cylinder_from_parameters(p))

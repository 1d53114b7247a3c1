"""The ``mujoco`` engine of the backend: MuJoCo behind :class:`sim_backend.engine.Engine` (no rclpy).

The model is built with MuJoCo's MjSpec API from the same sources as the builtin engine (the arm
file, the hand file, the backend's parameters and the scene), so there is no hand-written MJCF to
keep in step; :meth:`MujocoEngine.mjcf` gives the compiled model as MJCF for MuJoCo's viewer.

Model (world frame W, SI units, radians):

- the two-link arm in the horizontal plane at the CMC height: hinge joints about z at the
  shoulder (``base`` of the arm file) and the elbow, each link a body with the arm file's mass,
  centre of mass and inertia, joint damping and Coulomb friction (``frictionloss``); two wrist
  hinges coupled by equality constraints to ``-q1`` and ``-q2`` keep the hand's orientation
  ``R_WH`` fixed, as the project's arm model does (the hand's mass is part of link 2's);
- the hand (frame H at the CMC, ``flange_offset`` from the end effector): each long finger's
  abduction, MCP, PIP and DIP hinges (axes as in :mod:`sim_backend.contact`), each link a capsule
  of its thickness ``t_k``; DIP = PIP as an equality; the joints' inertia is the backend's
  ``hand_inertia`` as armature (reflected motor inertia), damping and friction as in the builtin
  engine; the palm a box whose palmar face is the palm surface ``x_H = t0``; the thumb, held in its
  posture, as fixed capsules from ``mujoco.thumb_base``. The hand's own geoms never collide with
  each other (neighbouring capsules overlap), only with the object. Gravity is compensated on the
  robot (its joints are torque-controlled as by the builtin engine) and acts on the object;
- MuJoCo's no-slip solver (``mujoco.noslip_iterations``) runs only while the hand touches the object
  (without it a held object creeps out; alone on its table the object does not need it);
- the object may sleep (``mujoco.object_sleep``, MuJoCo's island sleeping): once it has rested
  (every velocity below ``mujoco.sleep_tolerance``) it is no longer computed, nor are its contacts
  with the table, until something wakes it: a contact with the robot (which never sleeps: its
  joints are commanded every cycle), an applied force, or a change of the scene (the table switched,
  a snapshot restored, the model rebuilt), which this engine wakes it for;
- the cylinder, a free body of ``object.mass`` and ``object.friction``, standing on a table (a
  box that touches only the object; ``mujoco.table`` removes it), or welded to the world with
  ``mujoco.object_fixed``.

Actuators are torque motors; the commanded torques are saturated as the builtin engine does. A
state that goes non-finite or trips MuJoCo's instability warnings stops the engine for good
(:attr:`MujocoEngine.failure`); its states then stay frozen with zero applied torque.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, cast

import mujoco
import numpy as np
from grasp_common.arm_model import ArmModel, load_arm
from grasp_common.hand_model import JOINT_NAMES, JOINTS, LONG_FINGERS, HandModel, load_hand
from numpy.typing import ArrayLike, NDArray

from sim_backend.contact import LINK_JOINTS, LINKS, Cylinder, WorldContact
from sim_backend.simulator import JointSnapshot, cylinder_from_parameters, step_period_ns

FloatArray = NDArray[np.float64]

NS_PER_S = 1_000_000_000
_HAND_GROUP = 2      # contype of the hand's geoms (they touch the object only)
_TABLE_GROUP = 4     # contype of the table (it touches the object only)
_OBJECT_AFFINITY = _HAND_GROUP | _TABLE_GROUP
_AWAKE = -(1 + mujoco.mjMINAWAKE)   # MuJoCo's tree_asleep of a tree just woken (its countdown to sleep full)
_LAST_WARNING: list[str] = []


def _on_warning(text: str) -> None:
    """MuJoCo's warnings: kept for the failure message (MuJoCo would write MUJOCO_LOG.TXT in the cwd)."""
    _LAST_WARNING[:] = [str(text).strip()]


mujoco.set_mju_user_warning(_on_warning)
_WARNINGS = (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQVEL, mujoco.mjtWarning.mjWARN_BADQPOS)


@dataclass(frozen=True)
class MujocoSettings:
    """The MuJoCo engine's own tunables (``mujoco.*`` and ``object.mass`` / ``object.friction`` parameters).

    Attributes
    ----------
    gravity : (3,) m/s^2 in W (acts on the object; compensated on the robot)
    noslip_iterations : MuJoCo's no-slip solver iterations (a held object does not creep)
    impratio : ratio of frictional to normal constraint impedance
    object_mass : kg, > 0
    object_friction : sliding friction coefficient, >= 0 (0: frictionless)
    object_fixed : weld the object to the world (as the builtin engine's)
    palm_thumb_contact : whether the palm and the thumb collide with the object
    table : whether the table under the object is there
    hand_link_mass : kg of each finger link body (the joints' inertia is the armature)
    thumb_base : (3,) the thumb's base in H (m)
    thumb_links : (3,) the thumb's link lengths (m)
    table_size : (3,) the table's drawn half sizes (m)
    contact_solref : MuJoCo's contact (timeconst s, damping ratio); the time constant sets how soft
        the contacts are (>= 2 physics steps)
    object_sleep : whether the object may sleep while it rests untouched (module docstring)
    sleep_tolerance : MuJoCo's sleep threshold on the object's velocities (m/s, rad/s weighted), > 0
    """

    gravity: tuple[float, float, float]
    noslip_iterations: int
    impratio: float
    object_mass: float
    object_friction: float
    object_fixed: bool
    palm_thumb_contact: bool
    table: bool
    hand_link_mass: float
    thumb_base: tuple[float, float, float]
    thumb_links: tuple[float, float, float]
    table_size: tuple[float, float, float]
    contact_solref: tuple[float, float]
    object_sleep: bool = True
    sleep_tolerance: float = 1e-3

    def __post_init__(self) -> None:
        for name in ("gravity", "thumb_base", "thumb_links", "table_size"):
            v = getattr(self, name)
            if len(v) != 3 or not all(math.isfinite(float(x)) for x in v):
                raise ValueError(f"mujoco: {name} must be three finite numbers, got {v!r}")
        if not (math.isfinite(self.object_mass) and self.object_mass > 0.0):
            raise ValueError(f"object.mass must be > 0 kg, got {self.object_mass}")
        if not (math.isfinite(self.object_friction) and self.object_friction >= 0.0):
            raise ValueError(f"object.friction must be >= 0, got {self.object_friction}")
        if not (math.isfinite(self.impratio) and self.impratio >= 1.0):
            raise ValueError(f"mujoco.impratio must be >= 1, got {self.impratio}")
        if self.noslip_iterations < 0:
            raise ValueError(f"mujoco.noslip_iterations must be >= 0, got {self.noslip_iterations}")
        if not (math.isfinite(self.hand_link_mass) and self.hand_link_mass > 0.0):
            raise ValueError(f"mujoco.hand_link_mass must be > 0 kg, got {self.hand_link_mass}")
        if len(self.contact_solref) != 2 or not all(math.isfinite(v) and v > 0.0 for v in self.contact_solref):
            raise ValueError(f"mujoco.contact_solref must be two numbers > 0, got {self.contact_solref!r}")
        if min(self.thumb_links) <= 0.0 or min(self.table_size) <= 0.0:
            raise ValueError("mujoco: thumb_links and table_size must be > 0")
        if not (math.isfinite(self.sleep_tolerance) and self.sleep_tolerance > 0.0):
            raise ValueError(f"mujoco.sleep_tolerance must be > 0, got {self.sleep_tolerance}")

    @classmethod
    def from_parameters(cls, p: dict[str, Any]) -> MujocoSettings:
        """Build from the backend's flat parameters."""
        def vec3(key: str) -> tuple[float, float, float]:
            v = [float(x) for x in p[key]]
            if len(v) != 3:
                raise ValueError(f"{key} must be three numbers, got {p[key]!r}")
            return (v[0], v[1], v[2])

        return cls(
            gravity=vec3("mujoco.gravity"), noslip_iterations=int(p["mujoco.noslip_iterations"]),
            impratio=float(p["mujoco.impratio"]), object_mass=float(p["object.mass"]),
            object_friction=float(p["object.friction"]), object_fixed=bool(p["mujoco.object_fixed"]),
            palm_thumb_contact=bool(p["mujoco.palm_thumb_contact"]), table=bool(p["mujoco.table"]),
            hand_link_mass=float(p["mujoco.hand_link_mass"]), thumb_base=vec3("mujoco.thumb_base"),
            thumb_links=vec3("mujoco.thumb_links"), table_size=vec3("mujoco.table_size"),
            contact_solref=(float(p["mujoco.contact_solref"][0]), float(p["mujoco.contact_solref"][-1])),
            object_sleep=bool(p["mujoco.object_sleep"]), sleep_tolerance=float(p["mujoco.sleep_tolerance"]))


def _quat_wxyz(rot: FloatArray) -> list[float]:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(rot, dtype=float).reshape(9))
    return [float(v) for v in q]


def _rot_z(a: float) -> FloatArray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class _Dynamics:
    """Per-joint-kind (abd, mcp, pip, dip) hand dynamics and torque limits, arm torque limits."""

    inertia: FloatArray
    damping: FloatArray
    friction: FloatArray
    torque_limit: FloatArray
    arm_limits: tuple[float, float]


def build_spec(arm: ArmModel, hand: HandModel, dyn: _Dynamics, settings: MujocoSettings, cylinder: Cylinder,
               dt: float) -> mujoco.MjSpec:
    """The whole model as an MjSpec (see the module docstring)."""
    spec = mujoco.MjSpec()
    spec.modelname = "reach_and_grasp"
    spec.compiler.degree = False
    spec.option.timestep = dt
    spec.option.gravity = list(settings.gravity)
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.noslip_iterations = settings.noslip_iterations
    spec.option.impratio = settings.impratio
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    if settings.object_sleep:
        spec.option.enableflags |= int(mujoco.mjtEnableBit.mjENBL_SLEEP)
        spec.option.sleep_tolerance = settings.sleep_tolerance
    spec.default.geom.solref = list(settings.contact_solref)
    spec.default.joint.solref_limit = [2.0 * dt, 1.0]   # joint limits as stiff as MuJoCo allows (hard stops)
    # Every geom has the object's friction (a contact takes the larger of its two geoms'); with
    # friction 0 the contacts are frictionless (normal only), else they also resist torsion.
    mu = settings.object_friction
    spec.default.geom.friction = [mu, 0.005 * mu, 0.0001 * mu]
    spec.default.geom.condim = 4 if mu > 0.0 else 1
    world = spec.worldbody
    z = float(arm.cmc_height)
    l1, l2 = (float(v) for v in arm.links)
    ad = arm.dynamics

    # -- arm ----------------------------------------------------------------------------------
    def arm_body(parent: Any, name: str, pos: list[float], k: int, length: float) -> Any:
        body = parent.add_body(name=name, pos=pos, gravcomp=1.0)
        body.mass = float(ad.masses[k])
        body.ipos = [float(ad.com[k]), 0.0, 0.0]
        i = float(ad.inertias[k])
        body.inertia = [i, i, i]
        body.explicitinertial = True
        body.add_joint(name=arm.joint_names[k], type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1],
                       damping=float(ad.damping[k]), frictionloss=float(ad.coulomb[k]))
        body.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[0, 0, 0, length, 0, 0], size=[0.015, 0, 0],
                      contype=0, conaffinity=0, density=0.0, rgba=[0.6, 0.6, 0.65, 1])
        return body

    upper = arm_body(world, "upper_arm", [float(arm.base[0]), float(arm.base[1]), z], 0, l1)
    upper.sleep = mujoco.mjtSleepPolicy.mjSLEEP_NEVER   # the robot (one tree: arm and hand) is always commanded
    fore = arm_body(upper, "forearm", [l1, 0.0, 0.0], 1, l2)
    wrist = fore
    for k in (1, 2):
        wrist = wrist.add_body(name=f"wrist{k}", pos=[l2, 0.0, 0.0] if k == 1 else [0.0, 0.0, 0.0], gravcomp=1.0)
        wrist.mass = 1e-3
        wrist.inertia = [1e-6, 1e-6, 1e-6]
        wrist.ipos = [0.0, 0.0, 0.0]
        wrist.explicitinertial = True
        wrist.add_joint(name=f"wrist{k}", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1], armature=1e-3)
        spec.add_equality(type=mujoco.mjtEq.mjEQ_JOINT, name1=f"wrist{k}", name2=arm.joint_names[k - 1],
                          data=[0.0, -1.0, 0.0, 0.0, 0.0] + [0.0] * 7, solref=[2.0 * dt, 1.0])

    # -- hand ---------------------------------------------------------------------------------
    fx, fy = (float(v) for v in arm.flange_offset)
    palm = wrist.add_body(name="hand", pos=[fx, fy, 0.0], quat=_quat_wxyz(hand.R_WH), gravcomp=1.0)
    palm.mass = 1e-3
    palm.inertia = [1e-6, 1e-6, 1e-6]
    palm.ipos = [0.0, 0.0, 0.0]
    palm.explicitinertial = True
    hand_type = _HAND_GROUP if settings.palm_thumb_contact else 0
    t0 = float(hand.t[0])
    mcp = hand.mcp_positions
    y_lo, y_hi = float(np.min(mcp[:, 1])) - float(hand.t[1]), float(np.max(mcp[:, 1])) + float(hand.t[1])
    z_hi = float(np.max(mcp[:, 2]))
    palm.add_geom(name="palm", type=mujoco.mjtGeom.mjGEOM_BOX, pos=[0.5 * t0, 0.5 * (y_lo + y_hi), 0.5 * z_hi],
                  size=[0.5 * t0, 0.5 * (y_hi - y_lo), 0.5 * z_hi], contype=hand_type, conaffinity=0,
                  density=0.0, rgba=[0.8, 0.7, 0.6, 1])
    mass = settings.hand_link_mass
    lim = hand.joint_limits
    for f, name in enumerate(LONG_FINGERS):
        finger = hand.fingers[name]
        base = palm.add_body(name=f"{name}_base", pos=[float(v) for v in mcp[f]], quat=_quat_wxyz(_rot_z(finger.rho)))
        parent = base
        axes = {"abd": [1.0, 0.0, 0.0], "mcp": [0.0, 1.0, 0.0], "pip": [0.0, 1.0, 0.0], "dip": [0.0, 1.0, 0.0]}
        offsets = {"abd": 0.0, "mcp": 0.0, "pip": float(hand.a[0]), "dip": float(hand.a[1])}
        for k, kind in enumerate(JOINTS):
            body = parent.add_body(name=f"{name}_{kind}_link", pos=[0.0, 0.0, offsets[kind]], gravcomp=1.0)
            body.mass = mass
            body.inertia = [1e-8, 1e-8, 1e-8]
            body.ipos = [0.0, 0.0, 0.0]
            body.explicitinertial = True
            lo, hi = lim[kind]
            body.add_joint(name=f"{name}_{kind}", type=mujoco.mjtJoint.mjJNT_HINGE, axis=axes[kind],
                           range=[float(lo), float(hi)], limited=mujoco.mjtLimited.mjLIMITED_TRUE,
                           armature=float(dyn.inertia[k]), damping=float(dyn.damping[k]),
                           frictionloss=float(dyn.friction[k]))
            if k >= 1:
                link = k - 1
                body.add_geom(name=f"{name}_{LINKS[link]}", type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                              fromto=[0, 0, 0, 0, 0, float(hand.a[link])], size=[float(hand.t[link + 1]), 0, 0],
                              contype=_HAND_GROUP, conaffinity=0, density=0.0,
                              rgba=[0.85, 0.75, 0.65, 1])
            parent = body
        spec.add_equality(type=mujoco.mjtEq.mjEQ_JOINT, name1=f"{name}_dip", name2=f"{name}_pip",
                          data=[0.0, 1.0, 0.0, 0.0, 0.0] + [0.0] * 7, solref=[2.0 * dt, 1.0])
    # The thumb: fixed capsules, flexed by its posture toward the palm (+x_H) in the plane of its
    # base direction (inclination to z_H, opposition about z_H from +y_H) and x_H.
    inc, opp = float(hand.thumb_inclination), float(hand.thumb_opposition)
    u = np.array([math.sin(inc) * math.sin(opp), math.sin(inc) * math.cos(opp), math.cos(inc)])
    n = np.array([1.0, 0.0, 0.0]) - u * u[0]
    n /= np.linalg.norm(n)
    point = np.asarray(settings.thumb_base, dtype=float)
    phi = float(hand.thumb_posture["mcp"])
    for k, link_kind in enumerate(("mcp", "pip", "dip")):
        if k > 0:
            phi += float(hand.thumb_posture[link_kind])
        end = point + settings.thumb_links[k] * (math.cos(phi) * u + math.sin(phi) * n)
        palm.add_geom(name=f"thumb_{LINKS[k]}", type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                      fromto=[*point.tolist(), *end.tolist()], size=[float(hand.t[k + 1]), 0, 0],
                      contype=hand_type, conaffinity=0, density=0.0, rgba=[0.85, 0.75, 0.65, 1])
        point = end

    # -- actuators ----------------------------------------------------------------------------
    for k, jn in enumerate(arm.joint_names):
        spec.add_actuator(name=jn, target=jn, trntype=mujoco.mjtTrn.mjTRN_JOINT, gear=[1, 0, 0, 0, 0, 0],
                          ctrlrange=[-dyn.arm_limits[k], dyn.arm_limits[k]], ctrllimited=mujoco.mjtLimited.mjLIMITED_TRUE)
    for name in LONG_FINGERS:
        for k, kind in enumerate(JOINTS):
            jn = f"{name}_{kind}"
            spec.add_actuator(name=jn, target=jn, trntype=mujoco.mjtTrn.mjTRN_JOINT, gear=[1, 0, 0, 0, 0, 0],
                              ctrlrange=[-float(dyn.torque_limit[k]), float(dyn.torque_limit[k])],
                              ctrllimited=mujoco.mjtLimited.mjLIMITED_TRUE)

    # -- the object and its table ---------------------------------------------------------------
    if cylinder.present:
        pos = [float(v) for v in cylinder.position]
        qx, qy, qz, qw = (float(v) for v in cylinder.quaternion)
        # The table (always in the model; set_table switches its contact on and off): a plane, for
        # MuJoCo's exact multi-point plane-cylinder contact; it touches the object only.
        axis = cylinder.axis
        drop = 0.5 * cylinder.height * abs(float(axis[2])) + cylinder.radius * math.sqrt(
            max(0.0, 1.0 - float(axis[2]) ** 2))
        world.add_geom(name="table", type=mujoco.mjtGeom.mjGEOM_PLANE, pos=[pos[0], pos[1], pos[2] - drop],
                       size=list(settings.table_size), contype=_TABLE_GROUP if settings.table else 0, conaffinity=0,
                       rgba=[0.5, 0.4, 0.3, 1])
        obj = world.add_body(name="object", pos=pos, quat=[qw, qx, qy, qz])
        if not settings.object_fixed:
            obj.add_freejoint(name="object")
            obj.sleep = mujoco.mjtSleepPolicy.mjSLEEP_ALLOWED if settings.object_sleep else mujoco.mjtSleepPolicy.mjSLEEP_NEVER
        obj.mass = settings.object_mass
        r, h = cylinder.radius, cylinder.height
        m = settings.object_mass
        ixx = m * (3.0 * r * r + h * h) / 12.0
        obj.inertia = [ixx, ixx, 0.5 * m * r * r]
        obj.ipos = [0.0, 0.0, 0.0]
        obj.explicitinertial = True
        obj.add_geom(name="object", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[r, 0.5 * h, 0], contype=1,
                     conaffinity=_OBJECT_AFFINITY, density=0.0,

                     rgba=[0.2, 0.5, 0.9, 1])
    return spec


class MujocoEngine:
    """MuJoCo behind the backend's engine interface (see the module docstring).

    Parameters
    ----------
    arm_model : ArmModel
    hand : HandModel
    hand_dynamics : per-joint-kind inertia, damping, friction, torque limits (abd, mcp, pip, dip)
    settings : MujocoSettings
    physics_rate : Hz
    arm_q0 : (2,) initial arm angles (rad)
    hand_q0 : (3,) initial (abd, mcp, pip) of every long finger (rad; DIP = PIP)
    cylinder : the scene's object
    """

    def __init__(self, arm_model: ArmModel, hand: HandModel, hand_dynamics: _Dynamics, settings: MujocoSettings,
                 physics_rate: float, arm_q0: ArrayLike, hand_q0: ArrayLike, cylinder: Cylinder) -> None:
        self.name = "mujoco"
        self.arm_model = arm_model
        self.hand = hand
        self.settings = settings
        self.step_ns = step_period_ns(physics_rate)
        self.dt = self.step_ns / NS_PER_S
        self._dyn = hand_dynamics
        self.arm_joint_names: tuple[str, ...] = tuple(arm_model.joint_names)
        self.hand_joint_names: tuple[str, ...] = JOINT_NAMES
        self._thumb = np.array([float(hand.thumb_posture[k]) for k in JOINTS])
        self._limit20 = np.tile(np.asarray(hand_dynamics.torque_limit, dtype=float), len(JOINT_NAMES) // 4)
        self._neg_limit20 = -self._limit20
        self._arm_limits = hand_dynamics.arm_limits
        self._thumb20 = np.concatenate([self._thumb, np.zeros(len(JOINT_NAMES) - len(JOINTS))])
        self._eff20: FloatArray | None = None
        self.arm_tau: tuple[float, float] = (0.0, 0.0)
        self.hand_tau20 = np.zeros(len(JOINT_NAMES))
        self.steps = 0
        self._failure: str | None = None
        self._force = np.zeros(3)
        self.cylinder = cylinder
        self._build(cylinder, settings)
        q = np.asarray(arm_q0, dtype=float).reshape(2)
        hq = np.asarray(hand_q0, dtype=float).reshape(3)
        qpos = self.data.qpos
        qpos[self._arm_q] = q
        qpos[self._wrist_q] = -q
        for f in range(len(LONG_FINGERS)):
            qpos[self._hand_q[f]] = [hq[0], hq[1], hq[2], hq[2]]
        mujoco.mj_forward(self.model, self.data)
        self._update_noslip()

    # -- model ------------------------------------------------------------------------------------
    def _build(self, cylinder: Cylinder, settings: MujocoSettings) -> None:
        self.spec = build_spec(self.arm_model, self.hand, self._dyn, settings, cylinder, self.dt)
        try:
            self.model = self.spec.compile()
        except ValueError as exc:  # MuJoCo's compiler errors
            raise ValueError(f"mujoco cannot build the scene: {exc}") from None
        self.data = mujoco.MjData(self.model)
        self._rebind()

    def _rebind(self) -> None:
        """Look up the indices of the current model's joints, bodies and geoms."""
        m = self.model
        jid = {n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in self._joint_names()}
        adr = {n: int(m.jnt_qposadr[j]) for n, j in jid.items()}
        vadr = {n: int(m.jnt_dofadr[j]) for n, j in jid.items()}
        self._arm_q = [adr[n] for n in self.arm_joint_names]
        self._arm_v = [vadr[n] for n in self.arm_joint_names]
        self._wrist_q = [adr["wrist1"], adr["wrist2"]]
        self._hand_q = [[adr[f"{f}_{k}"] for k in JOINTS] for f in LONG_FINGERS]
        self._hand_v = [[vadr[f"{f}_{k}"] for k in JOINTS] for f in LONG_FINGERS]
        self._robot_nq = 4 + 4 * len(LONG_FINGERS)
        self._hand_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "hand")
        self._object_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "object")
        self._object_geom = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "object")
        self._table_geom = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "table")
        self._geom_info: dict[int, tuple[str, str, str]] = {}
        for f in LONG_FINGERS:
            for k, link in enumerate(LINKS):
                g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"{f}_{link}")
                self._geom_info[g] = (f, link, f"{f}_{LINK_JOINTS[k]}")
        self._geom_info[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "palm")] = ("palm", "palm", "")
        for link in LINKS:
            self._geom_info[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"thumb_{link}")] = ("thumb", link, "")
        self._force6 = np.zeros(6)
        # Per-cycle fast paths: index arrays, views into MjData (valid while this MjData lives), and
        # which geoms are the hand's (the no-slip switch looks only at the current contacts' geoms).
        self._arm_qi = np.asarray(self._arm_q, dtype=np.intp)
        self._arm_vi = np.asarray(self._arm_v, dtype=np.intp)
        self._hand_qi = np.asarray(self._hand_q, dtype=np.intp).reshape(-1)
        self._hand_vi = np.asarray(self._hand_v, dtype=np.intp).reshape(-1)
        d = self.data
        self._ctrl, self._qpos, self._qvel, self._qacc = d.ctrl, d.qpos, d.qvel, d.qacc
        self._hand_geoms = frozenset(np.flatnonzero(np.asarray(m.geom_contype) & _HAND_GROUP).tolist())
        self._noslip_on = int(m.opt.noslip_iterations)

    def _joint_names(self) -> list[str]:
        return [*self.arm_joint_names, "wrist1", "wrist2", *(f"{f}_{k}" for f in LONG_FINGERS for k in JOINTS)]

    def mjcf(self) -> str:
        """The model as MJCF text (open it with MuJoCo's viewer: ``python -m mujoco.viewer --mjcf=FILE``)."""
        return str(self.spec.to_xml())

    # -- interface ----------------------------------------------------------------------------------
    @property
    def time_ns(self) -> int:
        """Simulated time (ns) = steps x step_ns."""
        return self.steps * self.step_ns

    @property
    def failure(self) -> str | None:
        """Why the simulation stopped (non-finite state, MuJoCo instability warning), or None."""
        return self._failure

    def set_cylinder(self, cylinder: Cylinder) -> None:
        """Place or remove the object: the model is rebuilt, the robot's state kept, the object at rest."""
        self._rebuild(cylinder, self.settings)

    def set_settings(self, settings: MujocoSettings) -> None:
        """Change the engine's settings (object mass, friction, table, ...): the model is rebuilt."""
        self._rebuild(self.cylinder, settings)

    def _rebuild(self, cylinder: Cylinder, settings: MujocoSettings) -> None:
        """Rebuild the model; the robot's state is kept, and the object's too when the cylinder is the same
        (a change of mass, friction or table), else the object is placed at rest."""
        old_m, old_d = self.model, self.data
        keep = self._robot_nq
        same_object = cylinder == self.cylinder and cylinder.present and settings.object_fixed == self.settings.object_fixed
        saved = (self.spec, old_m, old_d, self.cylinder, self.settings)
        try:
            self._build(cylinder, settings)
        except ValueError:
            self.spec, self.model, self.data, self.cylinder, self.settings = saved
            self._rebind()
            raise
        self.cylinder, self.settings = cylinder, settings
        d = self.data
        if same_object and self.model.nq == old_m.nq:
            d.qpos[:], d.qvel[:], d.qacc_warmstart[:] = old_d.qpos, old_d.qvel, old_d.qacc_warmstart
        else:
            d.qpos[:keep], d.qvel[:keep] = old_d.qpos[:keep], old_d.qvel[:keep]
            d.qacc_warmstart[:keep] = old_d.qacc_warmstart[:keep]
        if self._object_body >= 0:
            d.xfrc_applied[self._object_body, :3] = self._force
        mujoco.mj_forward(self.model, d)
        self._update_noslip()

    movable_object = True

    def check_scene(self, p: dict[str, Any]) -> None:
        """ValueError (with the reason) unless the scene of ``p`` builds (cylinder, mass, friction)."""
        cylinder = cylinder_from_parameters(p)
        settings = MujocoSettings.from_parameters(p)
        try:
            build_spec(self.arm_model, self.hand, self._dyn, settings, cylinder, self.dt).compile()
        except ValueError as exc:
            raise ValueError(f"mujoco cannot build the scene: {exc}") from None

    def apply_scene(self, p: dict[str, Any]) -> None:
        """Rebuild the model for the scene of ``p`` (the robot's state kept, the object placed at rest)."""
        self._rebuild(cylinder_from_parameters(p), MujocoSettings.from_parameters(p))

    def object_in_hand(self) -> FloatArray | None:
        """The object's centre in the hand frame H (m), or None without an object."""
        pose = self.object_pose()
        return None if pose is None else np.asarray(pose[0], dtype=float)

    def object_world_pose(self) -> tuple[FloatArray, FloatArray] | None:
        """The object's centre and quaternion (x, y, z, w) in the world now, or None."""
        b = self._object_body
        if b < 0:
            return None
        w, x, y, z = (float(v) for v in self.data.xquat[b])
        return np.asarray(self.data.xpos[b], dtype=float).copy(), np.array([x, y, z, w])

    def set_table(self, present: bool) -> None:
        """Switch the table's contact with the object on or off (no rebuild: snapshots stay valid)."""
        g = self._table_geom
        if g >= 0:
            self.model.geom_contype[g] = _TABLE_GROUP if present else 0
            self._wake()

    def _wake(self, forward: bool = True) -> None:
        """Wake every body, its sleep countdown full (a change MuJoCo cannot see: the table switched, a
        snapshot restored); ``forward``: update the derived quantities now (else the caller does)."""
        d = self.data
        asleep = d.tree_asleep >= 0
        d.tree_asleep[~asleep] = _AWAKE
        if asleep.any():   # MuJoCo wakes a sleeping tree marked awake (as after a change of its qpos)
            d.tree_awake[asleep] = 1
            if forward:
                mujoco.mj_forward(self.model, d)

    def set_object_force(self, force: ArrayLike) -> None:
        """An external force (N, world frame) on the object's centre, held until changed."""
        f = np.asarray(force, dtype=float).reshape(3)
        if not np.all(np.isfinite(f)):
            raise ValueError(f"object force must be finite, got {f.tolist()}")
        self._force = f
        if self._object_body >= 0:
            self.data.xfrc_applied[self._object_body, :3] = f

    def step(self, n: int, arm_tau: ArrayLike | None = None, hand_tau20: ArrayLike | None = None) -> None:
        """Advance ``n`` physics steps with the given torques held (None: keep the previous ones)."""
        if self._failure is not None:
            return
        ctrl = self._ctrl
        if arm_tau is not None:
            lim1, lim2 = self._arm_limits
            t = cast("tuple[float, float]", arm_tau)   # (2,): a tuple or an array
            t1, t2 = float(t[0]), float(t[1])
            self.arm_tau = (min(max(t1, -lim1), lim1), min(max(t2, -lim2), lim2))
        if hand_tau20 is not None:
            tau = np.maximum(np.asarray(hand_tau20, dtype=float).reshape(-1), self._neg_limit20)
            np.minimum(tau, self._limit20, out=tau)
            self.hand_tau20 = tau
            self._eff20 = None
        ctrl[0], ctrl[1] = self.arm_tau
        ctrl[2:] = self.hand_tau20[4:]
        if n <= 0:
            return
        d = self.data
        qpos, qvel = self._qpos.copy(), self._qvel.copy()
        t_end = d.time + (n - 0.5) * self.dt
        mujoco.mj_step(self.model, d, nstep=n)
        self.steps += n
        # An unstable model (NaN, Inf or huge values) is reset by MuJoCo, time included: keep the last
        # good state instead, frozen. (A non-finite entry makes the dot product non-finite.)
        qacc = self._qacc
        if d.time < t_end or not math.isfinite(qacc @ qacc):
            self._qpos[:], self._qvel[:] = qpos, qvel
            mujoco.mj_forward(self.model, d)
            self._fail(d)
        else:
            self._update_noslip()

    def _update_noslip(self) -> None:
        """No-slip iterations only while the hand touches the object (they keep a held object from
        creeping; an object alone on the table does not need them, and they cost half the step)."""
        d = self.data
        held = d.ncon > 0 and not self._hand_geoms.isdisjoint(d.contact.geom.ravel().tolist())
        want = self.settings.noslip_iterations if held else 0
        if want != self._noslip_on:
            self.model.opt.noslip_iterations = want
            self._noslip_on = want

    def _fail(self, d: Any) -> None:
        names = [str(w).rsplit(".", 1)[-1] for w in _WARNINGS if d.warning[w].number]
        detail = ", ".join(names) or "non-finite state"
        if _LAST_WARNING:
            detail += f": {_LAST_WARNING[0]}"
        self._failure = (f"mujoco: the model went unstable at sim time {self.time_ns / NS_PER_S:.3f} s "
                         f"({detail}); simulation stopped with zero torque")
        self.arm_tau = (0.0, 0.0)
        self.hand_tau20 = np.zeros(len(JOINT_NAMES))
        self._eff20 = None

    def arm_snapshot(self) -> JointSnapshot:
        """The arm's state now: positions, velocities, applied (saturated) torques."""
        q = self._qpos.take(self._arm_qi).tolist()
        v = self._qvel.take(self._arm_vi).tolist()
        return JointSnapshot(self.time_ns, (q[0], q[1]), (v[0], v[1]), self.arm_tau)

    def hand_arrays(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The hand's 20 positions, velocities and efforts (JOINT_NAMES order), as the builtin engine reports them."""
        pos = self._thumb20.copy()
        vel = np.zeros(len(JOINT_NAMES))
        self._qpos.take(self._hand_qi, out=pos[4:])
        self._qvel.take(self._hand_vi, out=vel[4:])
        eff = self._eff20
        if eff is None:   # the applied torques change only with the commands: computed once per command
            e = self.hand_tau20.reshape(-1, 4).copy()
            e[1:, 2] += e[1:, 3]
            e[1:, 3] = e[1:, 2]
            eff = self._eff20 = e.reshape(-1)
        return pos, vel, eff.copy()

    def hand_snapshot(self) -> JointSnapshot:
        """The hand's state now as plain tuples (see :meth:`hand_arrays`)."""
        pos, vel, eff = self.hand_arrays()
        return JointSnapshot(self.time_ns, tuple(pos.tolist()), tuple(vel.tolist()), tuple(eff.tolist()))

    def world_contacts(self) -> list[WorldContact]:
        """The object's contacts with the hand, one per touching geom (summed force, force-weighted point)."""
        m, d = self.model, self.data
        obj = self._object_geom
        if obj < 0:
            return []
        acc: dict[int, list[Any]] = {}
        for i in range(d.ncon):
            c = d.contact[i]
            if c.geom1 == obj:
                other, sign = int(c.geom2), 1.0
            elif c.geom2 == obj:
                other, sign = int(c.geom1), -1.0
            else:
                continue
            if other not in self._geom_info:
                continue
            mujoco.mj_contactForce(m, d, i, self._force6)
            fn = max(0.0, float(self._force6[0]))
            # pos is midway between the surfaces; the frame's first row is the normal from geom1 to geom2.
            surface = np.asarray(c.pos) + sign * 0.5 * float(c.dist) * np.asarray(c.frame[:3])
            entry = acc.setdefault(other, [0.0, np.zeros(3), 0.0, surface])
            entry[0] += fn
            entry[1] += fn * surface
            entry[2] = max(entry[2], -float(c.dist))
        out = []
        for g in sorted(acc):
            fn, weighted, pen, first = acc[g]
            p = weighted / fn if fn > 0.0 else first
            finger, link, joint = self._geom_info[g]
            out.append(WorldContact(finger, link, joint, (float(p[0]), float(p[1]), float(p[2])), fn, max(0.0, pen)))
        return out

    def object_pose(self) -> tuple[FloatArray, FloatArray] | None:
        """The object's centre and orientation (3 x 3) in the hand frame H, or None without an object."""
        if self._object_body < 0:
            return None
        d = self.data
        hp, hr = d.xpos[self._hand_body], d.xmat[self._hand_body].reshape(3, 3)
        op, orot = d.xpos[self._object_body], d.xmat[self._object_body].reshape(3, 3)
        return hr.T @ (op - hp), hr.T @ orot

    def cmc_world(self) -> FloatArray:
        """The hand frame's origin (CMC) in the world."""
        return np.asarray(self.data.xpos[self._hand_body], dtype=float).copy()

    def save_state(self) -> tuple[Any, ...]:
        """A copy of the full MuJoCo state (positions, velocities, warm start, controls, applied forces)."""
        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        state = np.empty(mujoco.mj_stateSize(self.model, spec))
        mujoco.mj_getState(self.model, self.data, state, spec)
        return (self.model, state, self.arm_tau, self.hand_tau20.copy(), self._force.copy())

    def restore_state(self, state: tuple[Any, ...]) -> None:
        """Put back a :meth:`save_state` copy of the same model, every body awake; time (``steps``) keeps
        counting forward."""
        model, values, self.arm_tau, tau20, force = state
        if model is not self.model:
            raise ValueError("mujoco: the snapshot belongs to another model (the scene changed since)")
        mujoco.mj_setState(self.model, self.data, values, mujoco.mjtState.mjSTATE_INTEGRATION)
        self._wake(forward=False)   # every body awake, whatever slept since: the same state from the same copy
        self.hand_tau20, self._force = tau20.copy(), force.copy()
        self._eff20 = None
        mujoco.mj_forward(self.model, self.data)
        self._update_noslip()


def hand_dynamics_from_parameters(p: dict[str, Any], arm: ArmModel) -> _Dynamics:
    """The per-joint-kind hand dynamics and the arm's torque limits from the backend's parameters."""
    def four(key: str, positive: bool) -> FloatArray:
        v = np.asarray([float(x) for x in p[key]], dtype=float)
        if v.shape != (4,) or not np.all(np.isfinite(v)) or np.any(v <= 0.0 if positive else v < 0.0):
            raise ValueError(f"{key} must be 4 finite numbers {'> 0' if positive else '>= 0'}, got {p[key]!r}")
        return v

    lim = tuple(float(v) for v in arm.dynamics.torque_limits)
    return _Dynamics(four("hand_inertia", True), four("hand_damping", False), four("hand_friction", False),
                     four("hand_torque_limit", False), (lim[0], lim[1]))


def build_mujoco_engine(p: dict[str, Any], arm_model: ArmModel | None = None,
                        hand: HandModel | None = None) -> MujocoEngine:
    """Build the MuJoCo engine from the backend's flat parameters (the builtin engine's start state)."""
    arm_model = arm_model or load_arm(str(p["arm_file"]))
    hand = hand or load_hand(str(p["hand_file"]))
    init = [math.radians(float(v)) for v in p["hand_initial_deg"]]
    if len(init) != 3:
        raise ValueError(f"hand_initial_deg must be [abd, mcp, pip], got {p['hand_initial_deg']!r}")
    lim = hand.joint_limits
    init = [min(max(init[k], lim[kind][0]), lim[kind][1]) for k, kind in enumerate(("abd", "mcp", "pip"))]
    return MujocoEngine(arm_model, hand, hand_dynamics_from_parameters(p, arm_model),
                        MujocoSettings.from_parameters(p), float(p["physics_rate"]),
                        arm_model.ik(arm_model.start_point), init, cylinder_from_parameters(p))


__all__ = ["MujocoEngine", "MujocoSettings", "build_mujoco_engine", "build_spec"]

"""A reach and a grasp run straight on a physics engine (no ROS): the same control on any engine.

The arm follows a quintic straight line to the planned CMC with the manus driver's Cartesian PD
(gains from config/manus_driver.yaml), then holds its joints where the reach ended with a joint PID
(the integral removes the steady error a load leaves; the gains are stable at the 500 Hz cycle);
the fingers are closed with the hand driver's joint PD (config/dlr_hand_driver.yaml) toward the
planned angles.

The builtin engine never feeds the finger forces back to the arm; MuJoCo does. With the object
welded to the world and the palm's contact off (the cross-check's scene), the fingers' squeeze goes
through the hand and the arm into the world: about 25 N m at the joints in case A and 50 N m in
case C, beyond the arm's motors (30 / 20 N m). Held by its real motors, MuJoCo's arm yields, the
hand moves 1-3.5 mm toward the object and the fingers close 1-4.5 deg further than on the builtin
engine. :func:`strong_arm` is the arm with motors that can hold that load, for the cross-check.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
from grasp_common.arm_model import ArmModel, load_arm
from grasp_common.config import node_parameters
from grasp_common.hand_model import JOINT_NAMES, load_hand
from grasp_planner.planner import plan_grasp
from sim_backend.engine import Engine, build_engine
from sim_backend.mujoco_engine import build_mujoco_engine
from sim_backend.simulator import build_simulator, default_parameters

ARM = load_arm()
HAND = load_hand()
MANUS = node_parameters("manus_driver.yaml", "manus_driver")
HAND_DRIVER = node_parameters("dlr_hand_driver.yaml", "dlr_hand_driver")
CYCLE_STEPS = 2          # physics steps per 500 Hz control cycle
REACH_S, SETTLE_S = 2.0, 0.5
# Joint PID hold after the reach: kp (N m / rad), ki (N m / (rad s)), kd (N m s / rad). With the
# elbow's inertia (about 0.2 kg m^2) and the 2 ms cycle: kd T / I = 0.6, kp T^2 / I = 0.2 (stable).
HOLD_KP, HOLD_KI, HOLD_KD = 1e4, 2e5, 60.0
STRONG_ARM_TORQUE = 200.0       # N m, the motors of strong_arm()
TAIL_CYCLES = 250               # the stop angles: the mean over the last 0.5 s (a finger pressed by its PD
                                # on a frictionless surface chatters by about a degree on both engines)


def strong_arm() -> ArmModel:
    """The arm with motors of ``STRONG_ARM_TORQUE``: it holds the squeeze of fingers on a welded object."""
    dyn = dataclasses.replace(ARM.dynamics, torque_limits=(STRONG_ARM_TORQUE, STRONG_ARM_TORQUE))
    return dataclasses.replace(ARM, dynamics=dyn)


def engine_for(engine: str, radius: float, height: float = 0.2, arm: ArmModel | None = None,
               **params: Any) -> Engine:
    """An engine with the cylinder of the paper's cases at (-0.051, -0.257, 0), parameters overridden
    (``arm``: another arm model than the arm file's)."""
    p = default_parameters()
    p.update({"engine": engine, "object.radius": radius, "object.height": height, **params})
    if arm is None:
        return build_engine(p)
    return build_mujoco_engine(p, arm_model=arm) if engine == "mujoco" else build_simulator(p, arm_model=arm)


class JointHold:
    """The arm's joint PID hold at ``q_hold`` (see ``HOLD_KP``), one call per control cycle of ``period`` s."""

    def __init__(self, q_hold: np.ndarray, period: float) -> None:
        self.q_hold = np.asarray(q_hold, dtype=float).copy()
        self.period = period
        self.integral = np.zeros_like(self.q_hold)

    def __call__(self, q: np.ndarray, qd: np.ndarray, integrate: bool = True) -> np.ndarray:
        """The torque; ``integrate=False`` keeps the integral as it is (a hold test's ramps each start
        from the same state, so the controller must not carry one ramp's history into the next)."""
        e = self.q_hold - q
        if integrate:
            self.integral += e * self.period
        return np.asarray(HOLD_KP * e + HOLD_KI * self.integral - HOLD_KD * qd, dtype=float)


def gains(kind: str) -> tuple[float, float, float]:
    return (float(HAND_DRIVER[f"gains.{kind}.kp"]), float(HAND_DRIVER[f"gains.{kind}.kd"]),
            float(HAND_DRIVER[f"gains.{kind}.tau_max"]))


def reach_and_grasp(sim: Engine, close_s: float = 2.5) -> dict[str, Any]:
    """Reach the planned CMC, settle, close the fingers toward the plan; return what was reached.

    Returns
    -------
    dict with ``reach_ee`` (the end effector at the end of the settle, m), ``goal_ee`` (m),
    ``angles_deg`` (the 20 joint angles at the end), ``mean_angles_deg`` (their mean over the last
    ``TAIL_CYCLES``), ``cmc_end`` (the CMC at the end, m), ``cycles`` run, ``hold`` (the arm's JointHold)
    """
    cyl = sim.cylinder
    plan = plan_grasp(HAND, np.asarray(cyl.position), np.array([0.0, 0.0, 1.0]), cyl.radius)
    goal = np.asarray(ARM.cmc_to_ee(plan.cmc_world), dtype=float)
    start = np.asarray(ARM.start_point, dtype=float)
    target = np.asarray(plan.joint_positions(), dtype=float)
    kpc, kdc = float(MANUS["kp"]), float(MANUS["kd"])
    kind = [j.rsplit("_", 1)[1] for j in JOINT_NAMES]
    g = {k: gains("pip" if k == "dip" else k) for k in ("abd", "mcp", "pip", "dip")}
    kp = np.array([g[k][0] for k in kind])
    kd = np.array([g[k][1] for k in kind])
    tmax = np.array([g[k][2] for k in kind])
    tmax[[k == "dip" for k in kind]] = 0.0   # the driver never drives the DIP (coupled 1:1 to the PIP)
    open_q = np.radians([0.0, 5.0, 5.0, 5.0] * 5)
    cycles = int(round((REACH_S + SETTLE_S + close_s) * 500))
    reach_ee = None
    hold: JointHold | None = None
    tail: list[np.ndarray] = []
    for c in range(cycles):
        t = c * CYCLE_STEPS * sim.step_ns / 1e9
        s = min(t / REACH_S, 1.0)
        ref = start + (goal - start) * (10 * s**3 - 15 * s**4 + 6 * s**5)
        a = sim.arm_snapshot()
        q, qd = np.asarray(a.position), np.asarray(a.velocity)
        if t < REACH_S + SETTLE_S:
            jac = ARM.jacobian(q)
            tau_arm = jac.T @ (kpc * (ref - ARM.fk(q)) - kdc * (jac @ qd))
            goal_q = open_q
        else:
            if hold is None:
                hold, reach_ee = JointHold(q, CYCLE_STEPS * sim.step_ns / 1e9), np.asarray(ARM.fk(q), dtype=float)
            tau_arm = hold(q, qd)
            goal_q = target
        pos, vel, _ = sim.hand_arrays()
        tau = np.clip(kp * (goal_q - pos) - kd * vel, -tmax, tmax)
        sim.step(CYCLE_STEPS, tau_arm, tau)
        if sim.failure is not None:
            break
        if c >= cycles - TAIL_CYCLES:
            tail.append(sim.hand_arrays()[0])
    pos, _, _ = sim.hand_arrays()
    return {"reach_ee": reach_ee, "goal_ee": goal, "angles_deg": np.degrees(pos), "cycles": cycles,
            "mean_angles_deg": np.degrees(np.mean(tail, axis=0)) if tail else np.degrees(pos),
            "hold": hold, "cmc_end": np.asarray(sim.cmc_world(), dtype=float), "target": target, "kp": kp, "kd": kd, "tmax": tmax}


def hold_controls(sim: Engine, run: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """The torques that keep the arm and the hand holding after :func:`reach_and_grasp`."""
    a = sim.arm_snapshot()
    q, qd = np.asarray(a.position), np.asarray(a.velocity)
    tau_arm = run["hold"](q, qd, integrate=False)
    pos, vel, _ = sim.hand_arrays()
    tau = np.clip(run["kp"] * (run["target"] - pos) - run["kd"] * vel, -run["tmax"], run["tmax"])
    return tau_arm, tau

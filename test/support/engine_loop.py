"""A reach and a grasp run straight on a physics engine (no ROS): the same control on any engine.

The arm follows a quintic straight line to the planned CMC with the manus driver's Cartesian PD
(gains from config/manus_driver.yaml), then holds its joints stiffly (so that the finger forces,
which the builtin engine does not feed back to the arm, move neither engine's hand); the fingers
are closed with the hand driver's joint PD (config/dlr_hand_driver.yaml) toward the planned angles.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from grasp_common.arm_model import load_arm
from grasp_common.config import node_parameters
from grasp_common.hand_model import JOINT_NAMES, load_hand
from grasp_planner.planner import plan_grasp
from sim_backend.engine import Engine, build_engine
from sim_backend.simulator import default_parameters

ARM = load_arm()
HAND = load_hand()
MANUS = node_parameters("manus_driver.yaml", "manus_driver")
HAND_DRIVER = node_parameters("dlr_hand_driver.yaml", "dlr_hand_driver")
CYCLE_STEPS = 2          # physics steps per 500 Hz control cycle
REACH_S, SETTLE_S = 2.0, 0.5
HOLD_KP, HOLD_KD = 6e4, 500.0   # joint hold after the reach, N m / rad and N m s / rad
TAIL_CYCLES = 250               # the stop angles: the mean over the last 0.5 s (a finger pressed by its PD
                                # on a frictionless surface chatters by about a degree on both engines)


def engine_for(engine: str, radius: float, height: float = 0.2, **params: Any) -> Engine:
    """An engine with the cylinder of the paper's cases at (-0.051, -0.257, 0), parameters overridden."""
    p = default_parameters()
    p.update({"engine": engine, "object.radius": radius, "object.height": height, **params})
    return build_engine(p)


def gains(kind: str) -> tuple[float, float, float]:
    return (float(HAND_DRIVER[f"gains.{kind}.kp"]), float(HAND_DRIVER[f"gains.{kind}.kd"]),
            float(HAND_DRIVER[f"gains.{kind}.tau_max"]))


def reach_and_grasp(sim: Engine, close_s: float = 2.5) -> dict[str, Any]:
    """Reach the planned CMC, settle, close the fingers toward the plan; return what was reached.

    Returns
    -------
    dict with ``reach_ee`` (the end effector at the end of the settle, m), ``goal_ee`` (m),
    ``angles_deg`` (the 20 joint angles at the end), ``mean_angles_deg`` (their mean over the last
    ``TAIL_CYCLES``), ``cycles`` run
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
    open_q = np.radians([0.0, 5.0, 5.0, 5.0] * 5)
    cycles = int(round((REACH_S + SETTLE_S + close_s) * 500))
    reach_ee = None
    q_hold = None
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
            if q_hold is None:
                q_hold, reach_ee = q.copy(), np.asarray(ARM.fk(q), dtype=float)
            tau_arm = HOLD_KP * (q_hold - q) - HOLD_KD * qd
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
            "tau_arm_hold": (q_hold,), "target": target, "kp": kp, "kd": kd, "tmax": tmax}


def hold_controls(sim: Engine, run: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """The torques that keep the arm and the hand holding after :func:`reach_and_grasp`."""
    a = sim.arm_snapshot()
    q, qd = np.asarray(a.position), np.asarray(a.velocity)
    tau_arm = HOLD_KP * (run["tau_arm_hold"][0] - q) - HOLD_KD * qd
    pos, vel, _ = sim.hand_arrays()
    tau = np.clip(run["kp"] * (run["target"] - pos) - run["kd"] * vel, -run["tmax"], run["tmax"])
    return tau_arm, tau

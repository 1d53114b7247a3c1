"""Arm and finger dynamics of the simulation backend (pure modules, no ROS graph)."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys

import numpy as np
import pytest
from grasp_common.arm_model import load_arm
from grasp_common.hand_model import JOINT_NAMES, load_hand
from sim_backend.arm_dynamics import ArmDynamics, ArmParameters
from sim_backend.hand_dynamics import HandDynamics, HandParameters
from sim_backend.simulator import (
    Simulator,
    build_simulator,
    default_parameters,
    open_hand_posture,
    step_period_ns,
)

P = default_parameters()
ARM = load_arm(str(P["arm_file"]))
HAND = load_hand(str(P["hand_file"]))


def arm_params(**changes: object) -> ArmParameters:
    return dataclasses.replace(ArmParameters.from_model(ARM, float(P["arm_friction_velocity"])), **changes)


def first_principles_mass_matrix(q: np.ndarray) -> np.ndarray:
    """M(q) = sum_i m_i Jc_i^T Jc_i + I_i Jw_i^T Jw_i, with the centres of mass placed by arm_model's fk."""
    dyn = ARM.dynamics
    l1, _ = ARM.links
    c1, c2 = dyn.com
    com1 = dataclasses.replace(ARM, links=(c1, 0.0))      # fk of a "link 1 of length c1" = centre of mass 1
    com2 = dataclasses.replace(ARM, links=(l1, c2))
    eps = 1e-6
    M = np.zeros((2, 2))
    jw = [np.array([1.0, 0.0]), np.array([1.0, 1.0])]    # link angular rates: q1' and q1' + q2'
    for model, m, inertia, w in ((com1, dyn.masses[0], dyn.inertias[0], jw[0]),
                                 (com2, dyn.masses[1], dyn.inertias[1], jw[1])):
        J = np.stack([(model.fk(q + eps * e) - model.fk(q - eps * e)) / (2 * eps) for e in np.eye(2)], axis=1)
        M += m * J.T @ J + inertia * np.outer(w, w)
    return M


@pytest.mark.parametrize("q2", [-1.2, 0.0, 0.7, 2.0])
def test_mass_matrix_matches_first_principles_with_the_arm_models_kinematics(q2: float) -> None:
    dyn = ArmDynamics(arm_params())
    m11, m12, m22 = dyn.mass_matrix(q2)
    expected = first_principles_mass_matrix(np.array([0.3, q2]))
    assert np.allclose([[m11, m12], [m12, m22]], expected, rtol=1e-7, atol=1e-9)


def test_arm_energy_is_conserved_without_damping_friction_and_torque() -> None:
    dyn = ArmDynamics(arm_params().without_dissipation())
    state = (0.2, 1.0, 1.5, -2.5)
    e0 = dyn.kinetic_energy(state[1], state[2], state[3])
    energies = []
    for _ in range(3000):                       # 3 s at 1 kHz, the elbow swinging through large angles
        state = dyn.step(state, 0.0, 0.0, 1e-3)
        energies.append(dyn.kinetic_energy(state[1], state[2], state[3]))
    assert e0 > 0.3
    assert max(abs(e - e0) for e in energies) / e0 < 1e-7
    assert abs(state[1] - 1.0) > 0.5            # the motion is not trivial: the elbow angle changed


def test_arm_constant_torque_from_rest_gives_the_analytic_acceleration() -> None:
    dyn = ArmDynamics(arm_params().without_dissipation())
    q0 = ARM.ik(ARM.start_point)
    tau = np.array([1.5, -0.8])
    accel = np.linalg.solve(first_principles_mass_matrix(q0), tau)
    state = (float(q0[0]), float(q0[1]), 0.0, 0.0)
    dt, n = 1e-3, 4
    for _ in range(n):
        state = dyn.step(state, float(tau[0]), float(tau[1]), dt)
    t = n * dt
    # q(t) = q0 + a t^2 / 2 + O(t^4): M(q) and the Coriolis terms change only with the (small) velocity.
    assert np.allclose((np.array(state[:2]) - q0) / (0.5 * t * t), accel, rtol=1e-4)
    assert np.allclose(np.array(state[2:]) / t, accel, rtol=1e-4)


def test_arm_friction_holds_at_rest_and_damping_opposes_motion() -> None:
    dyn = ArmDynamics(arm_params())
    state = (0.1, 1.0, 0.0, 0.0)
    for _ in range(100):
        state = dyn.step(state, 0.0, 0.0, 1e-3)
    assert state == (0.1, 1.0, 0.0, 0.0)       # exactly at rest under zero torque
    state = (0.1, 1.0, 1.0, 0.0)
    e0 = dyn.kinetic_energy(1.0, 1.0, 0.0)
    for _ in range(100):
        state = dyn.step(state, 0.0, 0.0, 1e-3)
    assert dyn.kinetic_energy(state[1], state[2], state[3]) < e0


def test_arm_torques_saturate_at_the_limits() -> None:
    dyn = ArmDynamics(arm_params())
    lim = ARM.dynamics.torque_limits
    assert dyn.saturate(1e3, -1e3) == (lim[0], -lim[1])
    assert dyn.saturate(0.5, -0.25) == (0.5, -0.25)


def test_arm_parameters_reject_bad_values() -> None:
    with pytest.raises(ValueError, match="masses"):
        arm_params(masses=(0.0, 1.0))
    with pytest.raises(ValueError, match="friction_velocity"):
        arm_params(friction_velocity=0.0)


# -- fingers ----------------------------------------------------------------------------------
def hand_params(damping: float | None = None, friction: float | None = None) -> HandParameters:
    lim = [HAND.joint_limits[k] for k in ("abd", "mcp", "pip", "dip")]
    return HandParameters.create(
        P["hand_inertia"], P["hand_damping"] if damping is None else [damping] * 4,
        P["hand_friction"] if friction is None else [friction] * 4, P["hand_torque_limit"],
        [lo for lo, _ in lim], [hi for _, hi in lim], [HAND.thumb_posture[k] for k in ("abd", "mcp", "pip", "dip")])


def test_finger_constant_torque_from_rest_gives_tau_over_inertia() -> None:
    dyn = HandDynamics(hand_params(damping=0.0, friction=0.0))
    inertia = np.asarray(P["hand_inertia"], dtype=float)
    tau = np.full((4, 3), 0.01)
    v = np.zeros((4, 3))
    dt, n = 1e-3, 50
    for _ in range(n):
        v = dyn.free_velocity(v, tau, dt)
    expected = 0.01 / np.array([inertia[0], inertia[1], inertia[2] + inertia[3]]) * n * dt  # pair: I_pip + I_dip
    assert np.allclose(v, np.tile(expected, (4, 1)), rtol=1e-12)


def test_finger_coulomb_friction_sticks_below_and_slides_above_the_friction_torque() -> None:
    fr = 0.01
    dyn = HandDynamics(hand_params(damping=0.0, friction=fr))
    v = dyn.free_velocity(np.zeros((4, 3)), np.full((4, 3), 0.5 * fr), 1e-3)
    assert np.all(v == 0.0)
    tau = 3 * fr
    v = np.zeros((4, 3))
    for _ in range(10):
        v = dyn.free_velocity(v, np.full((4, 3), tau), 1e-3)
    inertia = np.asarray(P["hand_inertia"], dtype=float)
    i_mcp = inertia[1]
    assert v[0, 1] == pytest.approx((tau - fr) / i_mcp * 10e-3, rel=1e-12)
    # The pair has the PIP's plus the DIP's friction.
    assert v[0, 2] == pytest.approx((tau - 2 * fr) / (inertia[2] + inertia[3]) * 10e-3, rel=1e-12)


def test_finger_damping_is_implicit_and_stable_for_any_damping() -> None:
    dyn = HandDynamics(hand_params(damping=50.0, friction=0.0))   # b dt / I = 100: explicit Euler would explode
    v = np.full((4, 3), 3.0)
    speeds = []
    for _ in range(50):
        v = dyn.free_velocity(v, np.full((4, 3), 0.2), 1e-3)
        speeds.append(float(v[0, 1]))
    assert all(b <= a for a, b in zip(speeds, speeds[1:], strict=False))
    # DIP and PIP damping add up in the pair: terminal speed tau / (b_pip + b_dip).
    assert speeds[-1] == pytest.approx(0.2 / 50.0, rel=1e-9)
    assert v[0, 2] == pytest.approx(0.2 / 100.0, rel=1e-9)


def test_joint_limits_are_hard_stops() -> None:
    dyn = HandDynamics(hand_params())
    q = np.tile([0.0, math.radians(84.9), math.radians(30.0)], (4, 1))
    v = np.tile([0.0, 1.0, -1.0], (4, 1))
    q, v = dyn.integrate_positions(q, v, 0.01)
    assert np.allclose(q[:, 1], math.radians(85.0)) and np.all(v[:, 1] == 0.0)
    assert np.all(v[:, 2] == -1.0)       # away from its limit: untouched


def simulator(**kw: object) -> Simulator:
    p = dict(P)
    p.update(kw)
    return build_simulator(p, ARM, HAND)


def test_system_energy_is_conserved_with_no_damping_and_no_torque() -> None:
    arm = ArmParameters.from_model(ARM, 1e-3).without_dissipation()
    sim = Simulator(ARM, arm, HAND, hand_params(damping=0.0, friction=0.0),
                    build_simulator(P, ARM, HAND).contact.params, 1000.0, ARM.ik(ARM.start_point),
                    open_hand_posture(HAND, math.radians(30), math.radians(30), 0.0))
    sim.arm_state = (sim.arm_state[0], sim.arm_state[1], 0.8, -1.1)
    sim.hand_v = np.tile([0.05, 0.2, -0.2], (4, 1))
    e0 = sim.energy()
    for _ in range(10):
        sim.step(100)
        assert abs(sim.energy() - e0) / e0 < 1e-7
    assert sim.time_ns == 1_000_000_000


def test_dip_follows_pip_and_the_thumb_holds_its_posture() -> None:
    sim = simulator(**{"object.present": False})
    tau = np.zeros(20)
    tau[JOINT_NAMES.index("index_pip")] = 0.05
    tau[JOINT_NAMES.index("index_dip")] = 0.02
    tau[JOINT_NAMES.index("thumb_mcp")] = 0.3
    sim.step(100, [0.0, 0.0], tau)
    pos, vel, eff = sim.hand_arrays()
    i_pip, i_dip = JOINT_NAMES.index("index_pip"), JOINT_NAMES.index("index_dip")
    assert pos[i_dip] == pos[i_pip] and vel[i_dip] == vel[i_pip]
    assert pos[i_pip] > math.radians(5.0)
    assert eff[i_pip] == eff[i_dip] == pytest.approx(0.07)     # the coupled pair's torque
    thumb = [HAND.thumb_posture[k] for k in ("abd", "mcp", "pip", "dip")]
    assert pos[:4].tolist() == thumb and vel[:4].tolist() == [0.0] * 4
    # The other fingers did not move (zero torque, friction holds them).
    assert pos[JOINT_NAMES.index("middle_pip")] == pytest.approx(math.radians(5.0))


def test_initial_state_is_the_arm_start_point_and_the_open_hand() -> None:
    sim = simulator()
    assert np.allclose(ARM.fk(np.array(sim.arm_state[:2])), ARM.start_point, atol=1e-12)
    pos, vel, _ = sim.hand_arrays()
    assert np.allclose(pos[4:].reshape(4, 4)[:, 1:], math.radians(5.0))
    assert np.all(vel == 0.0)


def test_time_is_an_integer_step_count() -> None:
    assert step_period_ns(1000) == 1_000_000
    with pytest.raises(ValueError, match="integer number of nanoseconds"):
        step_period_ns(3000)
    sim = simulator()
    sim.step(7)
    assert sim.time_ns == 7_000_000 and isinstance(sim.time_ns, int)


def test_pure_modules_do_not_import_rclpy() -> None:
    code = ("import sys; import sim_backend.arm_dynamics, sim_backend.hand_dynamics, sim_backend.contact, "
            "sim_backend.simulator, sim_backend.commands, sim_backend.timing, sim_backend.faults; "
            "assert 'rclpy' not in sys.modules, 'rclpy imported'")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_stable_under_the_drivers_pd_gains_sampled_at_500_hz() -> None:
    """The drivers' gains (their config files), zero-order hold over 2 physics steps: converges."""
    from grasp_common.config import node_parameters

    arm_cfg = node_parameters("manus_driver.yaml", "manus_driver")
    hand_cfg = node_parameters("dlr_hand_driver.yaml", "dlr_hand_driver")
    kp, kd = float(arm_cfg["kp"]), float(arm_cfg["kd"])
    hkp = np.array([float(hand_cfg[f"gains.{k}.kp"]) for k in ("abd", "mcp", "pip")])
    hkd = np.array([float(hand_cfg[f"gains.{k}.kd"]) for k in ("abd", "mcp", "pip")])
    hmax = np.array([float(hand_cfg[f"gains.{k}.tau_max"]) for k in ("abd", "mcp", "pip")])
    sim = simulator(**{"object.present": False})
    x_goal = np.array(ARM.start_point) + [0.01, -0.01]
    q_goal = sim.hand_q + np.array([0.1, 0.2, 0.2])
    arm_err, hand_err = [], []
    for _ in range(750):                                  # 1.5 s of 500 Hz control
        q, qd = np.array(sim.arm_state[:2]), np.array(sim.arm_state[2:])
        J = ARM.jacobian(q)
        tau_arm = J.T @ (kp * (x_goal - ARM.fk(q)) - kd * (J @ qd))
        tau_dof = np.clip(hkp * (q_goal - sim.hand_q) - hkd * sim.hand_v, -hmax, hmax)
        tau = np.zeros(20)
        tau.reshape(5, 4)[1:, :3] = tau_dof
        sim.step(2, tau_arm, tau)
        arm_err.append(float(np.linalg.norm(x_goal - ARM.fk(np.array(sim.arm_state[:2])))))
        hand_err.append(float(np.max(np.abs(q_goal - sim.hand_q))))
    # Coulomb friction leaves at most friction / stiffness of static error.
    friction = np.array([P["hand_friction"][0], P["hand_friction"][1], P["hand_friction"][2] + P["hand_friction"][3]])
    assert max(arm_err[-100:]) < 1e-4
    assert hand_err[-1] <= float(np.max(friction / hkp)) + 1e-6
    assert np.all(np.abs(sim.hand_v) < 1e-3) and max(abs(v) for v in sim.arm_state[2:]) < 1e-3
    assert max(arm_err) < 0.0145 and max(hand_err) <= 0.2 + 1e-9   # no overshoot beyond the start error

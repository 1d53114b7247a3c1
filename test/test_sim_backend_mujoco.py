"""The MuJoCo engine alone (no ROS): model, cross-check with the builtin engine, determinism, contacts,
the hold test's known answers, bad input and instability."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from grasp_common.hand_model import JOINT_NAMES
from sim_backend.engine import ENGINES, build_engine
from sim_backend.hold import DIRECTIONS, HoldSettings, HoldTest, unavailable
from sim_backend.mujoco_engine import MujocoEngine
from sim_backend.simulator import default_parameters
from support.engine_loop import engine_for, hold_controls, reach_and_grasp, strong_arm

CASE_A, CASE_C = 0.0224, 0.0158
FINGER_JOINTS = [JOINT_NAMES.index(f"{f}_{k}") for f in ("index", "middle", "ring", "little") for k in ("mcp", "pip")]
# The cross-check's MuJoCo scene: the builtin engine's simplifications (frictionless, fixed object, fingers only).
LIKE_BUILTIN = {"object.friction": 0.0, "mujoco.object_fixed": True, "mujoco.palm_thumb_contact": False}


def test_engines_are_builtin_and_mujoco() -> None:
    assert ENGINES == ("builtin", "mujoco")
    assert isinstance(build_engine({**default_parameters(), "engine": "mujoco"}), MujocoEngine)


def test_model_is_built_from_the_yaml_files_and_its_mjcf_loads_in_mujoco() -> None:
    sim = engine_for("mujoco", CASE_A)
    m = sim.model
    names = {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(m.njnt)}
    assert {"shoulder", "elbow", "wrist1", "wrist2", "object"} <= names
    assert all(f"{f}_{k}" in names for f in ("index", "middle", "ring", "little") for k in ("abd", "mcp", "pip", "dip"))
    assert m.nu == 2 + 16 and m.neq == 2 + 4          # wrist couplings, DIP = PIP
    assert sim.settings.noslip_iterations == 20 and m.opt.noslip_iterations == 0   # on while the hand holds
    pip = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "index_pip")
    np.testing.assert_allclose(m.jnt_range[pip], np.radians([5.0, 65.0]))   # radians, not degrees
    # the start state is the builtin engine's: same arm angles, the hand's CMC at the arm model's
    builtin = engine_for("builtin", CASE_A)
    np.testing.assert_allclose(sim.arm_snapshot().position, builtin.arm_snapshot().position)
    np.testing.assert_allclose(sim.hand_arrays()[0], builtin.hand_arrays()[0])
    np.testing.assert_allclose(sim.cmc_world(), builtin.cmc_world(), atol=1e-9)
    again = mujoco.MjModel.from_xml_string(sim.mjcf())
    assert (again.nq, again.nv, again.nu, again.ngeom) == (m.nq, m.nv, m.nu, m.ngeom)


@pytest.mark.parametrize("radius", [CASE_A, CASE_C], ids=["A", "C"])
def test_cross_check_with_the_builtin_engine(radius: float) -> None:
    # The builtin engine's arm never carries the finger forces; on MuJoCo, with the object welded to the
    # world and no palm contact, the fingers' squeeze loads the arm beyond its motors: both run the arm
    # with motors strong enough to hold (see support/engine_loop.py), so that neither hand moves.
    builtin = reach_and_grasp(engine_for("builtin", radius, arm=strong_arm()))
    mj = reach_and_grasp(engine_for("mujoco", radius, arm=strong_arm(), **LIKE_BUILTIN))
    # the arm's reach: within 1 mm of the builtin engine's (and of the goal)
    assert np.linalg.norm(mj["reach_ee"] - builtin["reach_ee"]) < 1e-3
    assert np.linalg.norm(mj["reach_ee"] - mj["goal_ee"]) < 1e-3
    diff = np.abs(mj["mean_angles_deg"][FINGER_JOINTS] - builtin["mean_angles_deg"][FINGER_JOINTS])
    assert float(np.max(diff)) < 2.0, diff
    # the hand stayed where the reach put it (the finger forces moved neither engine's arm)
    assert np.linalg.norm(mj["cmc_end"] - builtin["cmc_end"]) < 2e-4


def test_lockstep_runs_are_bit_identical() -> None:
    runs = []
    for _ in range(2):
        sim = engine_for("mujoco", CASE_A)
        run = reach_and_grasp(sim, close_s=0.5)
        runs.append((run["angles_deg"], sim.data.qpos.copy(), sim.data.qvel.copy(),
                     [(c.point, c.normal_force) for c in sim.world_contacts()]))
    assert np.array_equal(runs[0][0], runs[1][0]) and np.array_equal(runs[0][1], runs[1][1])
    assert np.array_equal(runs[0][2], runs[1][2]) and runs[0][3] == runs[1][3]


def test_contacts_lie_on_the_object_surface_with_positive_forces() -> None:
    sim = engine_for("mujoco", CASE_A)
    reach_and_grasp(sim, close_s=1.0)
    contacts = sim.world_contacts()
    fingers = {c.finger for c in contacts}
    assert {"index", "middle", "ring", "little"} <= fingers and "palm" in fingers
    pos, _ = sim.object_world_pose()  # type: ignore[misc]
    for c in contacts:
        radial = math.hypot(c.point[0] - pos[0], c.point[1] - pos[1])   # upright cylinder
        assert abs(radial - CASE_A) < 1e-3 or c.finger == "palm", c
        assert c.normal_force > 0.0 and c.penetration < 2e-3, c
    assert sum(c.normal_force for c in contacts) > 5.0
    assert sim.model.opt.noslip_iterations == 20          # the no-slip solver runs while the hand holds


def _asleep(sim: MujocoEngine) -> bool:
    return bool(sim.data.body_awake[sim._object_body] == mujoco.mjtSleepState.mjS_ASLEEP)


def test_the_object_sleeps_untouched_on_its_table_and_wakes_for_what_acts_on_it() -> None:
    sim = engine_for("mujoco", CASE_A)
    assert isinstance(sim, MujocoEngine)
    assert sim.model.tree_sleep_policy.tolist() == [mujoco.mjtSleepPolicy.mjSLEEP_NEVER,     # the robot
                                                    mujoco.mjtSleepPolicy.mjSLEEP_ALLOWED]   # the object
    fresh = sim.save_state()                            # just placed, settling on its table: awake
    sim.step(100)
    assert _asleep(sim) and sim.data.ncon == 0          # its table contacts are no longer computed
    resting, _ = sim.object_world_pose()  # type: ignore[misc]
    asleep = sim.save_state()
    # a force wakes it (MuJoCo's own rule)
    sim.set_object_force([0.0, 0.0, 5.0])
    sim.step(20)
    assert not _asleep(sim) and sim.object_world_pose()[0][2] > resting[2] + 1e-3  # type: ignore[index]
    # a restored snapshot starts awake, whatever slept since: the same copy gives the same run, restored
    # over this moving object or over a sleeping one
    runs = []
    for _ in range(2):
        sim.restore_state(fresh)
        assert not _asleep(sim)
        sim.step(30, [0.0, 0.0], np.zeros(20))
        runs.append((sim.data.qpos.copy(), sim.data.tree_asleep.copy()))
        sim.step(100)
        assert _asleep(sim)
    assert np.array_equal(runs[0][0], runs[1][0]) and np.array_equal(runs[0][1], runs[1][1])
    # the table removed under a sleeping object: it falls (this engine wakes it: MuJoCo cannot see the change)
    sim.restore_state(asleep)
    sim.step(100)
    assert _asleep(sim)
    sim.set_table(False)
    sim.step(100)                                       # 0.1 s of free fall: 49 mm
    fallen = resting[2] - sim.object_world_pose()[0][2]  # type: ignore[index]
    assert fallen == pytest.approx(0.5 * 9.81 * 0.1 ** 2, rel=0.05)
    # off: the object never sleeps
    awake = engine_for("mujoco", CASE_A, **{"mujoco.object_sleep": False})
    awake.step(100)
    assert not _asleep(awake) and awake.data.ncon > 0   # type: ignore[arg-type]


def _grasped(friction: float) -> tuple[MujocoEngine, dict]:
    """A case-A grasp with the given friction (0: grasped with 0.8, then made frictionless)."""
    sim = engine_for("mujoco", CASE_A, **{"object.friction": friction or 0.8})
    assert isinstance(sim, MujocoEngine)
    run = reach_and_grasp(sim, close_s=1.5)
    if friction == 0.0:
        p = default_parameters()
        p.update({"engine": "mujoco", "object.radius": CASE_A, "object.height": 0.2, "object.friction": 0.0})
        sim.apply_scene(p)   # the friction changes; the object stays where the grasp holds it
    return sim, run


def _hold(sim: MujocoEngine, run: dict, settings: HoldSettings) -> dict:
    test = HoldTest(sim, settings)
    for _ in range(20_000):
        if test.done:
            break
        test.before_cycle(sim)
        sim.step(2, *hold_controls(sim, run))
        test.after_cycle(sim)
    assert test.done
    return test.result


def test_frictionless_grasp_slips_at_once_along_the_axis() -> None:
    sim, run = _grasped(0.0)
    before = sim.data.qpos.copy()
    result = _hold(sim, run, HoldSettings(hold_time=0.2, pull_rate=50.0, pull_max=10.0, slip_threshold=0.002))
    assert result["available"] and not result["held"]
    assert result["gravity"]["drift_m"] > 0.002
    pulls = {p["direction"]: p for p in result["pulls"]}
    assert [p["direction"] for p in result["pulls"]] == [d for d, _ in DIRECTIONS]
    # along the axis nothing but gravity acts: down at once, up as soon as the pull exceeds the weight
    assert pulls["-z"]["slipped"] and pulls["-z"]["slip_force_n"] < 1.0, pulls["-z"]
    assert pulls["+z"]["slipped"] and pulls["+z"]["slip_force_n"] < 0.2 * 9.81 + 2.0, pulls["+z"]
    assert np.array_equal(sim.data.qpos, before)   # the state right after the grasp is restored


def test_more_friction_holds_harder_along_the_axis() -> None:
    # (at mu = 0.5 and below the fingertips squeeze the cylinder out of this hand: no grasp to pull on)
    settings = HoldSettings(hold_time=0.1, pull_rate=200.0, pull_max=120.0, slip_threshold=0.002)
    forces = []
    for mu in (0.8, 1.0):
        sim, run = _grasped(mu)
        result = _hold(sim, run, settings)
        up = next(p for p in result["pulls"] if p["direction"] == "+z")
        assert result["held"] and up["slipped"], up
        forces.append(up["slip_force_n"])
    assert forces[1] > 1.2 * forces[0] > 10.0, forces


def test_hold_is_not_available_on_the_builtin_engine() -> None:
    sim = engine_for("builtin", CASE_A)
    assert "not available" in str(unavailable(sim))
    with pytest.raises(ValueError, match="fixed"):
        HoldTest(sim, HoldSettings(1.0, 10.0, 10.0, 0.002))


@pytest.mark.parametrize("change, reason", [
    ({"engine": "bullet"}, "engine must be one of builtin, mujoco"),
    ({"object.mass": -0.1}, "object.mass must be > 0"),
    ({"object.radius": 0.0}, "radius and height must be > 0"),
    ({"object.friction": math.nan}, "object.friction must be >= 0"),
    ({"mujoco.gravity": [0.0, math.inf, 0.0]}, "gravity must be three finite numbers"),
])
def test_bad_scenes_are_refused_with_the_reason(change: dict, reason: str) -> None:
    p = {**default_parameters(), "engine": "mujoco", **change}
    with pytest.raises(ValueError, match=reason):
        build_engine(p)
    if "engine" not in change:
        sim = build_engine({**default_parameters(), "engine": "mujoco"})
        with pytest.raises(ValueError, match=reason):
            sim.check_scene(p)


@pytest.mark.parametrize("settings", [
    dict(hold_time=math.nan), dict(pull_rate=-1.0), dict(pull_max=math.inf), dict(slip_threshold=0.0)])
def test_non_finite_or_negative_hold_parameters_are_refused(settings: dict) -> None:
    base = dict(hold_time=1.0, pull_rate=10.0, pull_max=10.0, slip_threshold=0.002)
    with pytest.raises(ValueError, match="must be a finite number > 0"):
        HoldSettings(**{**base, **settings})
    sim = engine_for("mujoco", CASE_A)
    with pytest.raises(ValueError, match="finite"):
        sim.set_object_force([0.0, math.nan, 0.0])


def test_an_unstable_model_stops_with_zero_torque_and_a_reason() -> None:
    sim = engine_for("mujoco", CASE_A)
    sim.step(10, [1.0, 1.0], np.full(20, 0.1))
    sim.set_object_force([0.0, 0.0, 1e300])   # finite, but no model survives it
    sim.step(10)
    assert sim.failure is not None and "unstable" in sim.failure
    assert sim.arm_tau == (0.0, 0.0) and not np.any(sim.hand_tau20)
    assert np.all(np.isfinite(sim.data.qpos))
    frozen = (sim.steps, sim.data.qpos.copy())
    sim.step(10, [5.0, 5.0])
    assert sim.steps == frozen[0] and np.array_equal(sim.data.qpos, frozen[1])

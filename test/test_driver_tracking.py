"""Tracking supervision of both drivers' pure controllers, as ros2_control's joint_trajectory_controller:
path tolerance and saturation time abort a goal to a hold of the measured position; a finger that
stops on the object (contact) is no tracking fault."""

from __future__ import annotations

import math

import numpy as np
import pytest
from dlr_hand_driver.settings import build_controller
from manus_driver.reach import ReachController
from test_dlr_hand_driver_controller import Plant as HandPlant
from test_dlr_hand_driver_controller import case_a_request, open_posture, outcome_of, start_goal
from test_dlr_hand_driver_controller import run as hand_run
from test_manus_driver_reach import ARM, MS, PAPER_TARGET_CMC, Plant, run, settings

D = math.radians


@pytest.fixture(scope="module")
def hand():  # type: ignore[no-untyped-def]
    from dlr_hand_driver.structure import HandStructure
    from grasp_common.hand_model import load_hand

    return HandStructure.from_model(load_hand("hand_dlr_hit_ii.yaml"))


@pytest.fixture(scope="module")
def params():  # type: ignore[no-untyped-def]
    from dlr_hand_driver.settings import NODE_NAME, PARAMS_FILE
    from grasp_common.config import node_parameters

    return node_parameters(PARAMS_FILE, NODE_NAME)


def test_arm_path_tolerance_aborts_and_holds_where_the_arm_is():
    ctl = ReachController(ARM, settings(path_tolerance=0.01))
    plant = Plant(ARM.ik(ARM.start_point))
    run(ctl, plant, 0, 1)
    assert ctl.submit(PAPER_TARGET_CMC) is None

    def push(_t, _cyc):           # the arm is held back: a stuck joint
        plant.qd[:] = 0.0
    outcomes, cycles, t = run(ctl, plant, 2 * MS, 1600, on_cycle=push)
    assert len(outcomes) == 1 and outcomes[0].status == "aborted", outcomes
    msg = outcomes[0].message
    assert "path tolerance exceeded" in msg and "path_tolerance 10.0 mm" in msg
    assert ctl.tracking_fault == msg and ctl.phase == "idle"
    # the safe state: hold the measured position (zero torque once at rest there)
    np.testing.assert_allclose(ARM.ee_to_cmc(ctl.hold_target), outcomes[0].final_position, atol=1e-12)
    q_hold = ARM.ik(ctl.hold_target)
    cyc = ctl.step(t, q_hold, [0.0, 0.0])
    assert np.all(np.abs(cyc.tau) < 1e-6)
    # the next accepted goal clears the fault report
    assert ctl.submit(ARM.ee_to_cmc(ARM.start_point)) is None and ctl.tracking_fault is None


def test_arm_saturation_time_aborts():
    ctl = ReachController(ARM, settings(torque_limits=(0.05, 0.05), max_saturation_time=0.1, path_tolerance=0.5))
    plant = Plant(ARM.ik(ARM.start_point))
    run(ctl, plant, 0, 1)
    assert ctl.submit(PAPER_TARGET_CMC) is None
    outcomes, _, _ = run(ctl, plant, 2 * MS, 1600)
    assert outcomes[0].status == "aborted" and "max_saturation_time 0.1 s" in outcomes[0].message
    assert 0.1 < outcomes[0].elapsed < 0.2


def test_arm_normal_reach_is_no_tracking_fault():
    ctl = ReachController(ARM, settings())
    plant = Plant(ARM.ik(ARM.start_point))
    run(ctl, plant, 0, 1)
    assert ctl.submit(PAPER_TARGET_CMC) is None
    outcomes, _, _ = run(ctl, plant, 2 * MS, 1600)
    assert outcomes[0].success and ctl.tracking_fault is None


def test_hand_contact_stop_is_no_tracking_fault_but_a_finger_ahead_of_its_trajectory_is(hand, params) -> None:  # type: ignore[no-untyped-def]
    # stopped on the object (a lag of any size): success, as before, even with a tight path tolerance
    ctrl = build_controller(hand, {**params, "path_tolerance": D(1.0)})
    plant = HandPlant(hand, open_posture(hand), stops={"index_pip": D(35), "middle_mcp": D(40), "middle_pip": D(40)})
    t, _ = hand_run(ctrl, plant, 0, 2)
    names, pos = case_a_request()
    start_goal(ctrl, hand, params, names, pos)
    t, cycles = hand_run(ctrl, plant, t, 1500, until=lambda c: c.outcome is not None)
    o = outcome_of(cycles)
    assert o.success and o.stopped_on_contact == ("index", "middle"), o.message
    assert ctrl.tracking_fault is None
    # a finger pushed ahead of its trajectory (an external torque along the motion): aborted
    ctrl = build_controller(hand, params)
    plant = HandPlant(hand, open_posture(hand), disturbance={"ring_mcp": 2.0})
    t, _ = hand_run(ctrl, plant, 0, 1)
    start_goal(ctrl, hand, params, names, pos, duration=2.0)
    t, cycles = hand_run(ctrl, plant, t, 1500, until=lambda c: c.outcome is not None)
    o = outcome_of(cycles)
    assert o.status == "aborted", o.message
    assert "path tolerance exceeded: ring_mcp" in o.message, o.message
    assert ctrl.tracking_fault == o.message and ctrl.mode == "holding"
    np.testing.assert_allclose(ctrl.target, hand.couple(o.final_position))

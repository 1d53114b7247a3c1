"""Hand driver pure modules: contact (stall) detection and joint-state freshness."""

from __future__ import annotations

import numpy as np
import pytest
from dlr_hand_driver.stall import StallDetector, StallParams
from dlr_hand_driver.state import Freshness

MS = 1_000_000
PARAMS = StallParams(velocity=0.05, error=0.035, time=0.1, release_error=0.0087)
# two "fingers" of two joints each: joint 0 and 2 actuated, 1 and 3 coupled
FINGERS = {"a": ([0, 1], [0]), "b": ([2, 3], [2])}


def run(det: StallDetector, steps: int, t0: int, q: np.ndarray, qd: np.ndarray, q_des: np.ndarray,
        target: np.ndarray) -> tuple[int, tuple[str, ...]]:
    out: tuple[str, ...] = ()
    t = t0
    for _ in range(steps):
        out = det.update(t, q, qd, q_des, target)
        t += 2 * MS
    return t, out



def test_a_stretch_across_a_stall_of_the_drivers_own_loop_proves_no_contact() -> None:
    """Cycles 60 ms apart (a starved loop, longer than max_cycle_gap 50 ms): the finger that does not
    move may have had zero torque meanwhile, so however long it stays so, it has not stopped on
    contact; the same finger with cycles 2 ms apart has, after stall.time."""
    q, qd = np.array([0.5, 0.5, 0.9, 0.9]), np.zeros(4)
    des, target = np.array([0.7, 0.7, 0.9, 0.9]), np.array([0.8, 0.8, 0.9, 0.9])
    det = StallDetector(FINGERS, PARAMS)
    assert PARAMS.max_cycle_gap == 0.05
    assert all(det.update(k * 60 * MS, q, qd, des, target) == () for k in range(50))      # 3 s of it
    # the loop runs on time again: a new stretch, stopped on contact after stall.time
    t = 50 * 60 * MS
    assert [det.update(t + k * 2 * MS, q, qd, des, target) for k in range(52)][-1] == ("a",)
    # a gap inside an otherwise continuous stretch restarts it
    det = StallDetector(FINGERS, PARAMS)
    _, out = run(det, 30, 0, q, qd, des, target)                      # 0..58 ms
    assert det.update(130 * MS, q, qd, des, target) == ()              # 72 ms gap
    _, out = run(det, 49, 132 * MS, q, qd, des, target)               # ..228 ms: 98 ms since the gap
    assert out == ()
    assert det.update(230 * MS, q, qd, des, target) == ("a",)          # 100 ms since the gap
    with pytest.raises(ValueError, match="max_cycle_gap"):
        StallParams(velocity=0.05, error=0.03, time=0.1, release_error=0.0, max_cycle_gap=0.0)

def test_a_finger_whose_applied_torque_is_zero_is_not_blocked() -> None:
    """The state reports the applied efforts: zero on every actuated joint of a finger (the hardware
    zeroed its torque) is no evidence of contact; any torque applied, or no efforts at all, is."""
    q, qd = np.array([0.5, 0.5, 0.5, 0.5]), np.zeros(4)
    des, target = np.array([0.7, 0.7, 0.7, 0.7]), np.array([0.8, 0.8, 0.8, 0.8])
    det = StallDetector(FINGERS, PARAMS)
    applied = np.array([0.0, 0.3, 0.4, 0.0])    # finger a: only its coupled joint reports torque
    assert all(det.update(k * 2 * MS, q, qd, des, target, applied) == ("b",) * (k >= 50) for k in range(100))
    assert not det.is_stalled("a")
    det = StallDetector(FINGERS, PARAMS)
    assert [det.update(k * 2 * MS, q, qd, des, target) for k in range(51)][-1] == ("a", "b")


def test_a_finger_blocked_short_of_target_for_the_stall_time_stopped_on_contact() -> None:
    det = StallDetector(FINGERS, PARAMS)
    q = np.array([0.5, 0.5, 0.9, 0.9])
    qd = np.zeros(4)
    des = np.array([0.7, 0.7, 0.9, 0.9])  # finger a held 0.2 rad behind its desired angle
    target = np.array([0.8, 0.8, 0.9, 0.9])
    t, out = run(det, 50, 0, q, qd, des, target)  # 0..98 ms: not yet
    assert out == ()
    t, out = run(det, 2, t, q, qd, des, target)  # 100 ms blocked
    assert out == ("a",) and det.is_stalled("a") and not det.is_stalled("b")
    # latched even if the finger creeps on slowly below the threshold, or the desired catches up
    _, out = run(det, 10, t, q, np.array([0.04, 0.04, 0.0, 0.0]), target, target)
    assert out == ("a",)


def test_motion_or_arrival_is_not_a_stall() -> None:
    det = StallDetector(FINGERS, PARAMS)
    target = np.array([0.8, 0.8, 0.9, 0.9])
    # at rest at the start of a move (desired = measured): not held back
    q = np.array([0.1, 0.1, 0.9, 0.9])
    _, out = run(det, 200, 0, q, np.zeros(4), q, target)
    assert out == ()
    # moving (even with a large lag): not still
    _, out = run(det, 200, 0, q, np.array([0.3, 0.3, 0.0, 0.0]), target, target)
    assert out == ()
    # resting within the error of the target (friction dead band): not short of it
    q = target - 0.01
    _, out = run(det, 200, 0, q, np.zeros(4), target, target)
    assert out == ()


def test_an_interruption_restarts_the_stall_timer_and_arrival_releases() -> None:
    det = StallDetector(FINGERS, PARAMS)
    q = np.array([0.5, 0.5, 0.9, 0.9])
    des = target = np.array([0.8, 0.8, 0.9, 0.9])
    still, moving = np.zeros(4), np.array([0.2, 0.2, 0.0, 0.0])
    t, _ = run(det, 40, 0, q, still, des, target)
    t, _ = run(det, 1, t, q, moving, des, target)  # moved once: timer restarts
    t, out = run(det, 45, t, q, still, des, target)
    assert out == ()
    t, out = run(det, 10, t, q, still, des, target)
    assert out == ("a",)
    _, out = run(det, 1, t, target - 0.001, still, des, target)  # it got there after all
    assert out == ()
    det.reset()
    assert det.stalled == ()


def test_stall_params_validation() -> None:
    with pytest.raises(ValueError):
        StallParams(velocity=0.0, error=0.03, time=0.1, release_error=0.0)
    with pytest.raises(ValueError):
        StallParams(velocity=0.05, error=0.03, time=-1.0, release_error=0.0)


def test_freshness_arrival_frozen_stamp_and_lag() -> None:
    f = Freshness(100 * MS)
    assert f.problem(5_000 * MS) is None  # nothing received yet: not stale, just waiting
    assert f.received(10 * MS, 1_000 * MS) is False
    assert f.problem(1_090 * MS) is None
    assert "no joint state for 0.150 s" in (f.problem(1_150 * MS) or "")
    # a frozen stream: messages keep coming with the same stamp
    for k in range(1, 20):
        f.received(10 * MS, 1_000 * MS + k * 10 * MS)
    assert "stamp frozen at 0.010 s" in (f.problem(1_190 * MS) or "")
    f.received(12 * MS, 1_200 * MS)
    assert f.problem(1_201 * MS) is None
    # a delayed stream (stamps comparable with the clock, as with sim time)
    assert f.problem(1_201 * MS, clock_ns=90 * MS) is None
    assert "lags the clock" in (f.problem(1_201 * MS, clock_ns=200 * MS) or "")
    # a clock that went backwards (restarted backend)
    assert f.received(2 * MS, 1_210 * MS) is True
    assert f.age_s(1_260 * MS) == pytest.approx(0.05)


def test_freshness_of_a_state_that_came_before_the_sim_clock_started() -> None:
    """On sim time a driver reads 0 until its first /clock; a state arriving then is not stale once
    the clock jumps to the backend's 42 s (it was a false 'no joint state for 42 s' stop at start-up)."""
    f = Freshness(100 * MS)
    f.received(41_990 * MS, 0)
    assert f.problem(42_000 * MS, clock_ns=42_000 * MS) is None
    assert f.problem(42_090 * MS, clock_ns=42_000 * MS) is None
    assert "no joint state for 0.150 s" in (f.problem(42_150 * MS) or "")   # then watched as any stream

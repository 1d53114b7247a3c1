"""grasp_common.safety alone: the watchdog and the stamp checks, on synthetic streams."""

from __future__ import annotations

import math

import pytest
from grasp_common.config import node_parameters
from grasp_common.safety import RANGES, SafetyLimits, SafetySupervisor, check_range

MS = 1_000_000
LIMITS = SafetyLimits(state_timeout=0.2, lockstep_state_timeout=1.5, max_stamp_lead=0.25, max_stamp_jump=0.02,
                      stamp_window=1.0)


def stream(sup: SafetySupervisor, stamps_walls: list[tuple[int, int]], clock: int | None = None) -> list[str | None]:
    return [sup.state(s, w, clock) for s, w in stamps_walls]


def test_both_drivers_files_have_valid_limits_in_range() -> None:
    for file, node in (("manus_driver.yaml", "manus_driver"), ("dlr_hand_driver.yaml", "dlr_hand_driver")):
        p = node_parameters(file, node)
        limits = SafetyLimits.from_params(p)
        assert limits.state_timeout == 0.2 and limits.lockstep_state_timeout == 1.5


@pytest.mark.parametrize("value", [math.nan, math.inf, -1.0, 0.0, 1e9, "0.1", True])
def test_out_of_range_values_are_refused_with_the_range(value: object) -> None:
    with pytest.raises(ValueError, match=r"state_timeout' must be a number of seconds in \[0.01, 2\]"):
        check_range("state_timeout", value)
    assert set(RANGES) == {"state_timeout", "lockstep_state_timeout", "max_stamp_lead", "max_stamp_jump",
                           "stamp_window"}


def test_watchdog_trips_after_two_checks_over_the_timeout_and_clears_on_a_state() -> None:
    sup = SafetySupervisor(LIMITS, lockstep=False)
    assert sup.check(10_000 * MS) is None                       # not watched before the first state
    assert sup.state(0, 1000 * MS) is None
    assert sup.check(1150 * MS) is None
    assert sup.check(1210 * MS) is None                         # first check over: not yet
    problem = sup.check(1250 * MS)
    assert problem is not None and "no joint state for 0.250 s" in problem and "state_timeout 0.2" in problem
    assert sup.silence == problem and sup.trips == 1
    assert sup.check(1300 * MS) is not None and sup.trips == 1  # still the same trip
    assert sup.state(2 * MS, 1301 * MS) is None and sup.silence is None
    assert sup.check(1310 * MS) is None


def test_a_stall_of_the_driver_alone_is_not_silence() -> None:
    """After a stall the first check may run before the queued states: one check over is not a trip."""
    sup = SafetySupervisor(LIMITS, lockstep=False)
    sup.state(0, 0)
    assert sup.check(500 * MS) is None                          # the process woke up after 0.5 s
    sup.state(4 * MS, 501 * MS)                                 # the queued states are taken
    assert sup.check(540 * MS) is None


def test_lockstep_uses_its_own_longer_timeout() -> None:
    sup = SafetySupervisor(LIMITS, lockstep=True)
    sup.state(0, 0)
    assert sup.check(1000 * MS) is None and sup.check(1400 * MS) is None
    sup.check(1600 * MS)
    problem = sup.check(1700 * MS)
    assert problem is not None and "lockstep_state_timeout 1.5" in problem


def test_a_healthy_250hz_stream_with_50ms_gaps_and_bursts_never_trips_nor_is_malformed() -> None:
    sup = SafetySupervisor(LIMITS, lockstep=False)
    wall, stamp, out = 0, 0, []
    for k in range(5000):
        stamp += 4 * MS
        if k % 100 == 50:       # a 50 ms gap at the source, delivered late and then in a burst
            wall += 50 * MS
        wall += 4 * MS if k % 100 != 51 else 0
        out.append(sup.state(stamp, wall + 1 * MS))
        assert sup.check(wall + 2 * MS) is None
    assert out == [None] * 5000


def test_correlated_stall_of_source_and_driver_is_not_a_jump() -> None:
    """Both processes stalled 40 ms: the state before the stall arrives late, the next on time."""
    sup = SafetySupervisor(LIMITS, lockstep=False)
    assert stream(sup, [(k * 2 * MS, k * 2 * MS + MS // 10) for k in range(50)]) == [None] * 50
    assert sup.state(100 * MS, 140 * MS) is None          # delivered 40 ms late
    assert sup.state(140 * MS, 140 * MS + MS // 10) is None  # the source resumes: +40 ms stamp, 0.1 ms later


def test_future_stamp_is_malformed_never_accepted_and_the_stream_recovers() -> None:
    sup = SafetySupervisor(LIMITS, lockstep=False)
    stream(sup, [(k * 2 * MS, k * 2 * MS) for k in range(10)])
    bad = sup.state(10_000 * MS, 20 * MS)                       # stamped 10 s ahead
    assert bad is not None and "jumped" in bad and "max_stamp_lead 0.25" in bad      # on a timer
    for k in range(4):                                          # five of them
        assert sup.state(10_000 * MS + k * 2 * MS, (22 + 2 * k) * MS) is not None
    assert sup.state(30 * MS, 30 * MS) is None                  # the genuine stream again: accepted at once
    assert sup.state(32 * MS, 32 * MS) is None                  # (the forged stamps are no reference)
    assert sup.malformed == 5


def test_a_forged_stamp_after_a_pause_that_empties_the_window_is_still_a_jump() -> None:
    """A lockstep backend waits 1.3 s for a participant (under lockstep_state_timeout 1.5 s)."""
    sup = SafetySupervisor(LIMITS, lockstep=True)
    assert stream(sup, [(k * 2 * MS, k * MS) for k in range(100)]) == [None] * 100
    pause = 99 * MS + 1300 * MS
    assert sup.check(pause - 1 * MS) is None                    # the watchdog has not tripped
    forged = sup.state(10_000 * MS, pause)
    assert forged is not None and "jumped" in forged and "max_stamp_jump 0.02" in forged
    # interleaved with the genuine stream, no forged state is ever taken, nor any genuine one refused
    results = [sup.state(stamp, pause + k * MS) for k, stamp in
               enumerate([200 * MS, 10_002 * MS, 202 * MS, 10_004 * MS, 204 * MS, 10_006 * MS, 206 * MS], 1)]
    assert results[0::2] == [None] * 4 and all(r is not None and "jumped" in r for r in results[1::2])
    # a genuine state after a pause (sim time stopped with it) is no jump
    assert sup.state(208 * MS, pause + 2000 * MS) is None


@pytest.mark.parametrize("stall_s", [1.2, 8.0, 60.0])
def test_in_lockstep_a_driver_that_stalled_takes_no_stamp_ahead_by_the_stall(stall_s: float) -> None:
    """The driver's own process stalled (its watchdog never ran, so it did not trip): the backend waited
    for it, and the next genuine state is one period on; a forged one the stall's length ahead is a jump
    (it was taken as the wall time elapsed once: seen beside two CPU burners, a 7.2 s lead taken)."""
    sup = SafetySupervisor(LIMITS, lockstep=True)
    assert stream(sup, [(k * 2 * MS, k * MS) for k in range(2000)]) == [None] * 2000
    woke = 1999 * MS + round(stall_s * 1000) * MS
    forged = sup.state(3998 * MS + round(0.9 * stall_s * 1000) * MS, woke)
    assert forged is not None and "jumped" in forged and "none in the last stamp_window" in forged, forged
    assert sup.state(4000 * MS, woke + MS) is None                          # the genuine stream goes on
    assert sup.state(4002 * MS, woke + 2 * MS) is None
    # on a timer the stream runs on with the wall clock while the driver stalls: that is no jump
    sup = SafetySupervisor(LIMITS, lockstep=False)
    assert stream(sup, [(k * 2 * MS, k * 2 * MS) for k in range(1000)]) == [None] * 1000
    woke = 1998 * MS + round(stall_s * 1000) * MS
    assert sup.state(woke, woke + MS) is None


def test_a_stream_that_jumped_is_a_new_time_base_once_consistent_for_the_window_or_after_a_trip() -> None:
    """The state stream was dropped 1.2 s while a lockstep backend ran on (sim time 3 s ahead)."""
    sup = SafetySupervisor(LIMITS, lockstep=True)
    assert stream(sup, [(k * 2 * MS, k * MS) for k in range(100)]) == [None] * 100
    resumed = 99 * MS + 1200 * MS
    jumped = [sup.state(3_000 * MS + k * 2 * MS, resumed + k * MS) for k in range(1000)]
    assert all(r is not None and "jumped" in r for r in jumped)             # malformed for stamp_window...
    assert sup.state(5_000 * MS, resumed + 1000 * MS) is None              # ...then its time base
    assert sup.state(5_002 * MS, resumed + 1001 * MS) is None
    # a genuine state between the jumped ones restarts the count
    sup = SafetySupervisor(LIMITS, lockstep=True)
    stream(sup, [(k * 2 * MS, k * MS) for k in range(100)])
    assert sup.state(3_000 * MS, resumed) is not None
    assert sup.state(200 * MS, resumed + 600 * MS) is None
    assert sup.state(3_002 * MS, resumed + 700 * MS) is not None
    assert sup.state(3_004 * MS, resumed + 1100 * MS) is not None           # 0.4 s since it restarted
    # after the watchdog tripped (the goal is aborted then) the new time base is taken at once
    sup = SafetySupervisor(LIMITS, lockstep=True)
    stream(sup, [(k * 2 * MS, k * MS) for k in range(100)])
    assert sup.check(99 * MS + 1600 * MS) is None and sup.check(99 * MS + 1700 * MS) is not None
    assert sup.state(3_000 * MS, 99 * MS + 1800 * MS) is None and sup.silence is None


def test_on_a_timer_the_end_of_a_delay_is_not_a_jump_but_in_lockstep_it_would_be() -> None:
    """Under load every state of the last second arrived >= 55 ms late; then one comes at once."""
    for lockstep, expected in ((False, None), (True, "max_stamp_jump")):
        sup = SafetySupervisor(LIMITS, lockstep=lockstep)
        assert stream(sup, [(k * 2 * MS, k * 2 * MS + 55 * MS) for k in range(600)]) == [None] * 600
        problem = sup.state(1200 * MS, 1200 * MS + MS // 10)
        assert (problem is None) if expected is None else (expected in str(problem))


def test_lead_over_the_clock_is_malformed() -> None:
    sup = SafetySupervisor(LIMITS, lockstep=True)
    assert sup.state(1000 * MS, 0, clock_ns=900 * MS) is None
    problem = sup.state(1300 * MS, 0, clock_ns=1000 * MS)
    assert problem is not None and "ahead of the driver's clock" in problem


def test_lockstep_faster_than_real_time_and_skipped_states() -> None:
    sup = SafetySupervisor(LIMITS, lockstep=True)
    # 2 ms of sim time per 0.5 ms of wall time: never a jump
    assert stream(sup, [(k * 2 * MS, k * MS // 2) for k in range(2000)]) == [None] * 2000
    # a lockstep jump of 30 ms of sim time in 0.5 ms of wall time is one
    assert sup.state(2000 * 2 * MS + 30 * MS, 1000 * MS) is not None


def test_repeated_stamps_are_not_backwards() -> None:
    sup = SafetySupervisor(LIMITS, lockstep=True)
    assert stream(sup, [(4 * MS, k * 50 * MS) for k in range(100)]) == [None] * 100    # a paused backend


@pytest.mark.parametrize("lockstep", [True, False])
def test_a_forged_past_stamp_is_no_reference_for_a_forged_future_one(lockstep: bool) -> None:
    """Past then future (sim time: no clock to compare with): both malformed, the genuine stream goes on."""
    sup = SafetySupervisor(LIMITS, lockstep=lockstep)
    assert stream(sup, [(10_000 * MS + k * 2 * MS, k * MS) for k in range(100)]) == [None] * 100
    past = sup.state(1_000 * MS, 100 * MS)
    assert past is not None and "went backwards" in past
    future = sup.state(30_000 * MS, 101 * MS)
    assert future is not None and "jumped" in future
    assert sup.state(10_200 * MS, 102 * MS) is None              # the genuine stream: accepted at once
    assert sup.malformed == 2
    # a second forged past stamp that continues the first is no restart when a genuine state came between
    assert sup.state(1_000 * MS, 103 * MS) is not None
    assert sup.state(10_202 * MS, 104 * MS) is None
    assert sup.state(1_002 * MS, 105 * MS) is not None


def test_a_restarted_clock_is_a_new_time_base_from_its_second_state() -> None:
    sup = SafetySupervisor(LIMITS, lockstep=True)
    assert stream(sup, [(10_000 * MS + k * 2 * MS, k * MS) for k in range(100)]) == [None] * 100
    assert sup.state(0, 100 * MS) is not None                     # the backend restarted at sim time 0
    assert stream(sup, [(k * 2 * MS, 100 * MS + k * MS) for k in range(1, 50)]) == [None] * 49
    # the old stream's offsets are no longer the reference: a jump on the new base is one
    assert sup.state(98 * MS + 30 * MS, 150 * MS) is not None
    # a restart whose second state jumps ahead of its first is not taken
    sup = SafetySupervisor(LIMITS, lockstep=True)
    stream(sup, [(10_000 * MS + k * 2 * MS, k * MS) for k in range(100)])
    assert sup.state(0, 100 * MS) is not None
    assert sup.state(5_000 * MS, 101 * MS) is not None

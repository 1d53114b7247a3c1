"""Commands, lockstep gate, real-time pacing and fault injection of the backend (pure modules)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from sim_backend.arbitration import CommandArbiter
from sim_backend.commands import MAX_COMMAND_TIMEOUT_S, CommandBuffer, command_timeout_ns, timeout_to_ns
from sim_backend.faults import FaultInjector, FaultSettings
from sim_backend.simulator import JointSnapshot
from sim_backend.timing import LockstepGate, RealtimePacer

MS = 1_000_000
NAMES = ["shoulder", "elbow"]


def test_valid_command_in_any_order() -> None:
    buf = CommandBuffer(NAMES, 50 * MS)
    assert buf.offer(["elbow", "shoulder"], [2.0, 1.0], 0, 0) is None
    assert buf.torque(0).tolist() == [1.0, 2.0]


def test_a_command_naming_some_joints_is_refused_and_does_not_zero_the_others() -> None:
    buf = CommandBuffer(NAMES, 50 * MS)
    assert buf.offer(NAMES, [1.0, 2.0], 0, 0) is None
    error = buf.offer(["shoulder"], [3.0], MS, MS)
    assert error == "names 1 of 2 joints; missing elbow"
    assert buf.torque(MS).tolist() == [1.0, 2.0]           # the last valid command still holds, whole
    assert buf.rejected == 1


@pytest.mark.parametrize("names, effort, reason", [
    (["shoulder", "wrist"], [1.0, 2.0], "unknown joint 'wrist'"),
    (["shoulder", "elbow"], [1.0], "2 joint names but 1 efforts"),
    (["shoulder", "elbow"], [1.0, math.nan], "non-finite effort for elbow"),
    (["shoulder", "elbow"], [math.inf, 0.0], "non-finite effort for shoulder"),
    (["elbow", "elbow"], [1.0, 1.0], "named twice"),
    (["elbow"], [1.0], "missing shoulder"),
    ([], [], "no joints named"),
])
def test_malformed_command_is_ignored_and_the_previous_one_kept(names: list[str], effort: list[float],
                                                                 reason: str) -> None:
    buf = CommandBuffer(NAMES, 50 * MS)
    buf.offer(NAMES, [1.0, -1.0], 0, 0)
    error = buf.offer(names, effort, MS, MS)
    assert error is not None and reason in error
    assert buf.torque(MS).tolist() == [1.0, -1.0]
    assert buf.rejected == 1 and buf.accepted == 1 and buf.stamp_ns == 0


def test_stale_command_means_zero_torque() -> None:
    buf = CommandBuffer(NAMES, 50 * MS)
    assert buf.torque(0).tolist() == [0.0, 0.0]            # nothing received yet
    buf.offer(NAMES, [1.0, 2.0], 10 * MS, 10 * MS)
    assert buf.torque(60 * MS).tolist() == [1.0, 2.0]       # exactly at the timeout: still fresh
    assert buf.torque(60 * MS + 1).tolist() == [0.0, 0.0]
    # A command that answers an old state is stale even when it just arrived.
    buf.offer(NAMES, [1.0, 2.0], 0, 100 * MS)
    assert buf.torque(100 * MS).tolist() == [0.0, 0.0]


def test_timeout_validation() -> None:
    assert timeout_to_ns(0.05) == 50 * MS
    for bad in (0.0, -1.0, math.nan):
        with pytest.raises(ValueError, match="command_timeout"):
            timeout_to_ns(bad)
    assert command_timeout_ns(MAX_COMMAND_TIMEOUT_S) == int(MAX_COMMAND_TIMEOUT_S * 1e9)
    for bad in (1e9, math.inf, MAX_COMMAND_TIMEOUT_S * 1.001, 0.0):
        with pytest.raises(ValueError, match=r"command_timeout must be a number of seconds > 0 and <= 1"):
            command_timeout_ns(bad)


def test_a_long_unknown_name_is_quoted_to_100_characters() -> None:
    error = CommandBuffer(NAMES, 50 * MS).offer(["x" * 10_000, "elbow"], [0.0, 0.0], 0, 0)
    assert error is not None and "x" * 99 in error and "x" * 101 not in error   # the repr quote counts too


def test_arbiter_allows_one_publisher_and_refuses_while_several_are_matched() -> None:
    arb = CommandArbiter("/manus/joint_commands", "arm")
    assert not arb.conflict and arb.problem() is None
    assert arb.update(1) is None and arb.allowed
    arb.set_nodes(["/manus_driver"])
    change = arb.update(2)
    assert change is not None and change.conflict and arb.conflict and not arb.allowed
    assert arb.problem() == ("2 publishers on /manus/joint_commands (nodes: /manus_driver (+1 not yet named)): "
                             "only one may command the arm; arm at zero torque until one remains")
    assert arb.unnamed
    # the graph knows a new participant's endpoint before its node's name: not a name
    assert not arb.set_nodes(["/manus_driver", "_NODE_NAMESPACE_UNKNOWN_/_NODE_NAME_UNKNOWN_"])
    assert "(+1 not yet named)" in (arb.problem() or "") and "UNKNOWN" not in (arb.problem() or "")
    assert arb.set_nodes(["/manus_driver", "/intruder"]) and not arb.unnamed
    assert "(nodes: /intruder, /manus_driver)" in (arb.problem() or "")
    assert arb.update(3) is None and arb.conflict                 # still in conflict: no new change
    change = arb.update(1)
    assert change is not None and not change.conflict and "applied again" in change.text
    assert arb.allowed and arb.problem() is None and arb.conflicts == 1
    assert arb.update(0) is None and not arb.conflict              # nobody: nothing to refuse
    drained = CommandArbiter("/manus/joint_commands", "arm", drain=3)
    drained.update(1)
    assert drained.admit()
    drained.update(2)
    assert not drained.admit()
    drained.update(1)                                              # the intruder left: 3 more refused
    assert [drained.admit() for _ in range(5)] == [False, False, False, True, True]
    with pytest.raises(ValueError):
        arb.update(-1)


def test_arbiter_counts_live_publishers_only() -> None:
    """A restarted driver next to its dead predecessor (still matched until its participant times out)."""
    arb = CommandArbiter("/manus/joint_commands", "arm")
    arb.update(1)
    change = arb.update(2)                                         # the new driver, the dead one still alive
    assert change is not None and change.conflict and arb.matched == 2
    change = arb.update(2, not_alive=1)                            # the dead one's liveliness lease ran out
    assert change is not None and not change.conflict and "1 more not alive" in change.text
    assert arb.allowed and arb.matched == 1 and arb.not_alive == 1
    assert arb.update(3, not_alive=1) is not None and arb.conflict  # a live intruder on top: conflict again
    assert "1 more not alive (not counted)" in (arb.problem() or "")
    assert arb.update(1, not_alive=5) is not None and arb.matched == 0 and arb.not_alive == 1
    with pytest.raises(ValueError):
        arb.update(1, not_alive=-1)


def test_lockstep_gate_waits_for_answers_stamped_at_or_after_the_published_state() -> None:
    gate = LockstepGate(["arm", "hand"])
    gate.begin({"arm": 4 * MS, "hand": 4 * MS})
    assert gate.awaited and not gate.ready and gate.pending == ["arm", "hand"]
    assert not gate.answer("arm", 2 * MS)                   # an answer to an earlier state
    assert gate.answer("arm", 4 * MS) and not gate.ready
    assert gate.pending == ["hand"]
    assert gate.answer("hand", 4 * MS) and gate.ready


def test_lockstep_gate_does_not_wait_for_streams_that_published_nothing_or_do_not_take_part() -> None:
    gate = LockstepGate(["arm"])
    gate.begin({"arm": None, "hand": 2 * MS})
    assert not gate.awaited and gate.ready
    gate.begin({"arm": 0, "hand": 0})
    assert not gate.answer("hand", 0) and not gate.ready
    # A delayed stream is awaited with its (older) published stamp.
    gate.begin({"arm": 1 * MS})
    assert gate.required_stamp("arm") == MS and gate.answer("arm", MS) and gate.ready


def test_realtime_pacer_follows_the_wall_clock_and_reports_slip() -> None:
    pacer = RealtimePacer(MS, 50)
    pacer.start(1_000 * MS, 0)
    assert pacer.due(1_000 * MS, 0) == (0, False)
    assert pacer.due(1_002 * MS + 10, 0) == (2, False)
    assert pacer.due(1_010 * MS, 2) == (8, False)
    n, slipped = pacer.due(1_200 * MS, 10)                  # 190 steps behind: only 50 now, the rest dropped
    assert (n, slipped) == (50, True) and pacer.slipped_ns == 140 * MS
    assert pacer.due(1_201 * MS, 60) == (1, False)


def snap(t_ms: int, q: float) -> JointSnapshot:
    return JointSnapshot(t_ms * MS, (q, -q), (0.0, 0.0), (0.0, 0.0))


def test_fault_drop_and_freeze() -> None:
    inj = FaultInjector()
    assert not inj.active
    assert inj.process(snap(0, 0.0)) == snap(0, 0.0)
    inj.configure(FaultSettings(freeze=True))
    assert inj.process(snap(2, 0.2)) == snap(0, 0.0)       # the last delivered message, unchanged
    assert inj.process(snap(4, 0.4)) == snap(0, 0.0)
    inj.configure(FaultSettings())
    assert inj.process(snap(6, 0.6)) == snap(6, 0.6)
    inj.configure(FaultSettings(drop=True))
    assert inj.process(snap(8, 0.8)) is None and inj.active


def test_fault_delay_keeps_measurement_stamps() -> None:
    inj = FaultInjector(FaultSettings(delay_ns=4 * MS))
    out = [inj.process(snap(t, t / 10)) for t in range(0, 12, 2)]
    assert out[:2] == [None, None]
    assert out[2:] == [snap(0, 0.0), snap(2, 0.2), snap(4, 0.4), snap(6, 0.6)]
    inj.configure(FaultSettings())                         # delay off: the newest state at once
    assert inj.process(snap(12, 1.2)) == snap(12, 1.2)


def test_fault_noise_is_gaussian_and_reproducible() -> None:
    settings = FaultSettings(noise_position_std=0.01, noise_velocity_std=0.1)
    a, b = FaultInjector(settings, seed=7), FaultInjector(settings, seed=7)
    xs = [a.process(snap(t, 0.5)) for t in range(2000)]
    ys = [b.process(snap(t, 0.5)) for t in range(2000)]
    assert xs == ys
    pos = np.array([x.position[0] for x in xs if x is not None])
    vel = np.array([x.velocity[1] for x in xs if x is not None])
    assert abs(pos.mean() - 0.5) < 0.002 and pos.std() == pytest.approx(0.01, rel=0.1)
    assert vel.std() == pytest.approx(0.1, rel=0.1)
    assert all(x is not None and x.stamp_ns == t * MS for t, x in enumerate(xs))


def test_fault_settings_validation() -> None:
    with pytest.raises(ValueError, match="delay"):
        FaultSettings(delay_ns=-1)
    with pytest.raises(ValueError, match="noise_position_std"):
        FaultSettings(noise_position_std=-0.1)

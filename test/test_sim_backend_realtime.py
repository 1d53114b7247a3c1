"""The backend's real-time clock mode: each stream at its own rate on the physics grid.

How closely sim time follows the wall clock is a timing figure, measured by
``bench/bench_sim_backend.py`` (tests assert no wall-clock time).
"""

from __future__ import annotations

from typing import Any

from grasp_common.ros import STATE_QOS, stamp_to_ns
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from sim_backend.node import SimBackendNode
from support.waiting import wait_for

MS = 1_000_000




def test_realtime_streams_keep_their_rates_on_the_physics_grid(ros_context: Any, spin: Any) -> None:
    sim = SimBackendNode(context=ros_context, parameter_overrides=[
        Parameter("clock_mode", value="realtime"), Parameter("arm_state_rate", value=500),
        Parameter("hand_state_rate", value=250)])
    probe = Node("rt_probe", context=ros_context)
    clock: list[int] = []
    arm: list[int] = []
    hand: list[int] = []
    probe.create_subscription(Clock, "/clock", lambda m: clock.append(stamp_to_ns(m.clock)), STATE_QOS)
    probe.create_subscription(JointState, "/manus/joint_states", lambda m: arm.append(stamp_to_ns(m.header.stamp)),
                              STATE_QOS)
    probe.create_subscription(JointState, "/dlr_hand/joint_states",
                              lambda m: hand.append(stamp_to_ns(m.header.stamp)), STATE_QOS)
    spin(sim, probe)
    assert wait_for(lambda: len(clock) > 10, 30.0)
    sim0 = sim.sim.time_ns
    assert wait_for(lambda: sim.sim.time_ns >= sim0 + 500 * MS, 60.0), "sim time does not advance"
    # Each stream at its own rate, stamped on the physics grid; /clock with each publication.
    late_arm = [s for s in arm if s > sim0]
    late_hand = [s for s in hand if s > sim0]
    assert all(s % (2 * MS) == 0 for s in late_arm) and all(s % (4 * MS) == 0 for s in late_hand)
    # the arm at 500 Hz fills the 2 ms grid points between the hand's 4 ms ones (counted by stamp, not
    # by message: a reader on a loaded machine may skip some)
    assert any(s % (4 * MS) for s in late_arm) and late_hand
    assert set(late_arm) <= set(clock)

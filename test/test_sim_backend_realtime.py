"""The backend's real-time clock mode: sim time follows the wall clock."""

from __future__ import annotations

import time
from typing import Any

import pytest
from grasp_common.ros import STATE_QOS, stamp_to_ns
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from sim_backend.node import SimBackendNode
from support.waiting import wait_for

MS = 1_000_000


# Wall-clock tests share one xdist worker with the heaviest tests (pyproject: --dist loadgroup), so
# that they do not run while those load both cores.
pytestmark = pytest.mark.xdist_group("wall_clock")

def test_realtime_sim_time_keeps_within_one_percent_of_wall_time_over_two_seconds(ros_context: Any,
                                                                                  spin: Any) -> None:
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
    assert wait_for(lambda: len(clock) > 10, 10.0)
    # Sim time against wall time, both sampled in this run (the tick quantizes sim time to 2 ms).
    wall0, sim0 = time.monotonic(), sim.sim.time_ns
    assert wait_for(lambda: time.monotonic() - wall0 >= 2.0, 5.0)
    wall1, sim1 = time.monotonic(), sim.sim.time_ns
    d_wall, d_sim = wall1 - wall0, (sim1 - sim0) / 1e9
    assert abs(d_sim - d_wall) <= 0.01 * d_wall, (
        f"sim advanced {d_sim:.4f} s in {d_wall:.4f} s of wall time; the pacer dropped "
        f"{sim.pacer.slipped_ns / 1e6:.1f} ms of backlog (an overloaded machine shows up here)")
    # Each stream at its own rate, stamped on the physics grid; /clock with each publication.
    late_arm = [s for s in arm if s > sim0]
    late_hand = [s for s in hand if s > sim0]
    assert all(s % (2 * MS) == 0 for s in late_arm) and all(s % (4 * MS) == 0 for s in late_hand)
    assert len(late_hand) < 0.75 * len(late_arm)
    assert set(late_arm) <= set(clock)

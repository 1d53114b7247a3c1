"""The backend obeys one commander per device: a second publisher on a command topic means zero
torque and an ERROR naming both nodes, until it leaves. Also: backend parameters that would make
a command outlive its sender, or the clock change under the simulation, are refused."""

from __future__ import annotations

import threading
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from grasp_common.ros import COMMAND_QOS, STATE_QOS, ns_to_stamp, stamp_to_ns
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from sim_backend.node import SimBackendNode
from sim_backend.responder import PdResponder
from support.waiting import wait_for

MS = 1_000_000
ARM_STATE, ARM_CMD = "/manus/joint_states", "/manus/joint_commands"
INTRUDER_TORQUE = [3.0, -3.0]


class Watcher(Node):
    """Records the arm's states (stamp, applied torque) and the backend's diagnostics."""

    def __init__(self, ctx: Any) -> None:
        super().__init__("watcher", context=ctx)
        self.lock = threading.Lock()
        self.states: list[tuple[int, tuple[float, ...]]] = []
        self.diagnostics: list[DiagnosticStatus] = []
        self.create_subscription(JointState, ARM_STATE, self._on_state, STATE_QOS)
        self.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, 10)

    def _on_state(self, msg: JointState) -> None:
        with self.lock:
            self.states.append((stamp_to_ns(msg.header.stamp), tuple(msg.effort)))

    def _on_diag(self, msg: DiagnosticArray) -> None:
        with self.lock:
            self.diagnostics.extend(s for s in msg.status if s.name == "sim_backend: simulation")

    def last_diagnostic(self) -> DiagnosticStatus | None:
        with self.lock:
            return self.diagnostics[-1] if self.diagnostics else None

    def efforts_after(self, stamp_ns: int) -> list[tuple[float, ...]]:
        with self.lock:
            return [e for s, e in self.states if s > stamp_ns]


def test_a_second_commander_gets_the_arm_zero_torque_and_an_error_until_it_leaves(ros_context: Any,
                                                                                   spin: Any) -> None:
    sim = SimBackendNode(context=ros_context, parameter_overrides=[
        Parameter("lockstep_wait_for", value=["arm"]), Parameter("object.present", value=False),
        Parameter("diagnostics_rate", value=5.0)])
    # The driver: a PD towards a pose 0.3 rad away, so its torques are never zero.
    start = list(sim.sim.arm_state[:2])
    driver = PdResponder("arm_driver", ARM_STATE, ARM_CMD, kp=2.0, kd=0.5, target=[start[0] + 0.3, start[1] - 0.3],
                         context=ros_context)
    watcher = Watcher(ros_context)
    intruder = Node("intruder", context=ros_context)
    spin(sim, driver, watcher, intruder)
    assert wait_for(lambda: any(any(e) for e in watcher.efforts_after(0)), 30.0), "the driver never drove the arm"

    pub = intruder.create_publisher(JointState, ARM_CMD, COMMAND_QOS)

    def intrude() -> None:
        msg = JointState(name=["shoulder", "elbow"], effort=INTRUDER_TORQUE)
        msg.header.stamp = ns_to_stamp(sim.sim.time_ns)
        pub.publish(msg)

    timer = intruder.create_timer(0.002, intrude)
    assert wait_for(lambda: sim.arbiters["arm"].conflict, 30.0), "the second publisher was never seen"
    t_conflict = sim.sim.time_ns

    def named_error() -> bool:
        d = watcher.last_diagnostic()
        return d is not None and d.level == DiagnosticStatus.ERROR and "/intruder" in d.message \
            and "/arm_driver" in d.message
    assert wait_for(named_error, 30.0), f"no ERROR naming both nodes; last: {watcher.last_diagnostic()}"
    assert "2 publishers on /manus/joint_commands" in watcher.last_diagnostic().message
    assert wait_for(lambda: len(watcher.efforts_after(t_conflict + 4 * MS)) > 50, 30.0)
    # States carry the torque applied over the cycle that ended at their stamp: one cycle later, zero.
    during = watcher.efforts_after(t_conflict + 4 * MS)
    assert set(during) == {(0.0, 0.0)}
    assert sim.arbiters["arm"].ignored > 0

    # The intruder leaves from the executor's own thread: its publisher destroyed from this thread while the
    # spinner was collecting its entities made the spinner fail (InvalidHandle: destruction was requested).
    left = threading.Event()

    def leave() -> None:
        leaver.cancel()
        intruder.destroy_timer(timer)
        intruder.destroy_publisher(pub)
        left.set()
    leaver = intruder.create_timer(0.01, leave)
    assert left.wait(30.0), "the intruder could not leave"
    assert wait_for(lambda: not sim.arbiters["arm"].conflict, 30.0), "the intruder's leaving was never seen"
    t_back = sim.sim.time_ns
    assert wait_for(lambda: any(any(e) for e in watcher.efforts_after(t_back)), 30.0), "the driver did not recover"
    assert wait_for(lambda: (d := watcher.last_diagnostic()) is not None and d.level != DiagnosticStatus.ERROR, 30.0)
    with watcher.lock:
        applied = {e for _, e in watcher.states}
    assert tuple(INTRUDER_TORQUE) not in applied              # the intruder's torque: never, at any time


def test_parameters_that_would_outlive_a_command_or_move_the_clock_are_refused(ros_context: Any) -> None:
    sim = SimBackendNode(context=ros_context)
    try:
        for value in (1e9, 1.5, float("inf"), 0.0):
            res = sim.set_parameters([Parameter("command_timeout", value=value)])[0]
            assert not res.successful and "command_timeout" in res.reason and "<= 1" in res.reason
        assert sim.commands["arm"].timeout_ns == 50 * MS and sim.get_parameter("command_timeout").value == 0.05
        assert sim.set_parameters([Parameter("command_timeout", value=1.0)])[0].successful
        assert sim.commands["hand"].timeout_ns == 1000 * MS
        res = sim.set_parameters([Parameter("fault_noise_seed", value=-1)])[0]
        assert not res.successful and "fault_noise_seed" in res.reason
        res = sim.set_parameters([Parameter("use_sim_time", value=True)])[0]
        assert not res.successful and "use_sim_time" in res.reason
        assert sim.get_parameter("use_sim_time").value is False
    finally:
        sim.destroy_node()

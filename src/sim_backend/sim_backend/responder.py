"""A trivial joint-space PD lockstep participant, for tests and benchmarks of the backend.

Not a driver: it answers every joint state at once with ``effort = kp (target - q) - kd qd``
(``target`` defaults to the first position it sees), stamped with the state's stamp, as the
lockstep protocol asks. ``target`` may be a function of the state's stamp (ns) for deterministic
motions.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from grasp_common.ros import STATE_QOS, command_writer_qos, stamp_to_ns
from rclpy.node import Node
from sensor_msgs.msg import JointState

Target = Callable[[int], Sequence[float]] | Sequence[float] | None


class PdResponder(Node):
    """Answers each state on ``state_topic`` with a PD torque on ``command_topic``.

    Parameters
    ----------
    name : node name
    state_topic, command_topic : topics
    kp, kd : gains (scalars or per joint)
    target : fixed target, a function of the stamp (ns), or None (hold the first position)
    stop_after_ns : do not answer states stamped later than this (a lockstep run then halts there)
    record : keep every answered state's (stamp, positions, velocities) in :attr:`history`
    liveliness_lease : s, the command publisher's liveliness lease, as the drivers offer one (the
        backend's command arbitration then tracks it; without one, its liveliness reader warns of an
        incompatible QoS at every match)
    """

    def __init__(self, name: str, state_topic: str, command_topic: str, kp: Any = 5.0, kd: Any = 0.5,
                 target: Target = None, stop_after_ns: int | None = None, record: bool = False,
                 liveliness_lease: float = 0.5, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.stop_after_ns = stop_after_ns
        self.record = record
        self.history: dict[int, tuple[tuple[float, ...], tuple[float, ...]]] = {}
        self.kp = np.asarray(kp, dtype=float)
        self.kd = np.asarray(kd, dtype=float)
        self.target = target
        self._hold: np.ndarray | None = None
        self.answers = 0
        self.last_state: JointState | None = None
        self._pub = self.create_publisher(JointState, command_topic, command_writer_qos(liveliness_lease))
        self._sub = self.create_subscription(JointState, state_topic, self._on_state, STATE_QOS)
        self._cmd = JointState()

    def _on_state(self, msg: JointState) -> None:
        stamp = stamp_to_ns(msg.header.stamp)
        if self.stop_after_ns is not None and stamp > self.stop_after_ns:
            self.last_state = msg
            return
        q = np.frombuffer(msg.position, dtype=float) if len(msg.position) else np.zeros(len(msg.name))
        qd = np.frombuffer(msg.velocity, dtype=float) if len(msg.velocity) else np.zeros(len(msg.name))
        if self.target is None:
            if self._hold is None:
                self._hold = q.copy()
            goal = self._hold
        elif callable(self.target):
            goal = np.asarray(self.target(stamp), dtype=float)
        else:
            goal = np.asarray(self.target, dtype=float)
        cmd = self._cmd
        cmd.header.stamp = msg.header.stamp
        cmd.name = msg.name
        cmd.effort = (self.kp * (goal - q) - self.kd * qd).tolist()
        self._pub.publish(cmd)
        self.last_state = msg
        self.answers += 1
        if self.record:
            self.history[stamp] = (tuple(msg.position), tuple(msg.velocity))

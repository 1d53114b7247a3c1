"""A reference lab bridge, written from docs/hardware.md alone: the tests' stand-in for the hardware.

It imports message types only (no module of the project), as a lab's bridge would, and follows
the document section by section:

- states of the arm (``shoulder``, ``elbow``) and of the hand (the 20 joints) at 250 Hz (the slowest
  rate the document advises, to load the test machine less) on its own
  wall-clock timer, reliable, stamped with the ROS clock of the machine (system time) at the
  instant of the measurement, strictly increasing (section "Stamps");
- the hand's DIP reported equal to its PIP (the 1:1 coupling) and its DIP torque ignored; the
  thumb starts in its fixed posture and is driven like any finger (section "The hand");
- commands taken by joint name, ignored whole unless they name every joint of the device once
  with finite efforts; a command older than ``COMMAND_TIMEOUT`` means zero torque (its own
  watchdog), and so does a second publisher on a command topic (the single-commander rule);
- a plant standing in for the robot: the arm as the two-link rigid body of section "The arm"
  (the masses and inertias the drivers' gains were tuned for), the fingers as independent joints
  stopped at their limits, both with far more joint damping than the document's nominal values,
  so that a loaded test machine stalling the loops for 0.1-0.4 s (seen) does not throw them off.
  The plant is this test's, not part of the contract.

Run it as a node (``python test/support/reference_bridge.py``) or create :class:`ReferenceBridge`.
"""

from __future__ import annotations

import math
import sys
import time
from typing import Any

import rclpy
import rclpy.time
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

# --- docs/hardware.md, "Topics" and "Rates"
STATE_RATE = 250.0          # Hz: the slowest rate the document advises (nominal 500), half the load
COMMAND_TIMEOUT = 0.05      # s: the bridge's own watchdog
WRITER_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE)
READER_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE)

# --- docs/hardware.md, "The arm"
BASE = (0.0, 0.45)          # shoulder axis in the world frame, m
LINKS = (0.40, 0.40)        # l1, l2, m
START = (-0.1, 0.1)         # end effector at the trial's start point, m (elbow branch +1)
MASSES, COM, INERTIAS = (2.5, 2.2), (0.20, 0.26), (0.040, 0.045)
DAMPING = (5.0, 3.0)        # N m s / rad (nominal 0.40, 0.30: see the module docstring)
TORQUE_LIMITS = (30.0, 20.0)

# --- docs/hardware.md, "The hand"
FINGERS = ("thumb", "index", "middle", "ring", "little")
KINDS = ("abd", "mcp", "pip", "dip")
HAND_NAMES = [f"{f}_{k}" for f in FINGERS for k in KINDS]
LIMITS_DEG = {"abd": (-15.0, 15.0), "mcp": (5.0, 85.0), "pip": (5.0, 65.0), "dip": (5.0, 65.0)}
THUMB_DEG = {"abd": 0.0, "mcp": 20.0, "pip": 20.0, "dip": 20.0}
OPEN_DEG = {"abd": 0.0, "mcp": 5.0, "pip": 5.0, "dip": 5.0}
HAND_INERTIA = {"abd": 5.0e-4, "mcp": 5.0e-4, "pip": 4.0e-4}   # kg m^2 (the PIP moves the PIP-DIP pair)
HAND_DAMPING = {"abd": 0.3, "mcp": 0.3, "pip": 0.3}           # N m s / rad (nominal 0.02)
PHYSICS_DT = 0.0005         # s, the plant's integration step
LATE_CYCLE = 0.1            # s between two state cycles: logged (the bridge itself stalled)


def arm_ik(x: float, y: float) -> tuple[float, float]:
    """Joint angles (shoulder, elbow) placing the end effector at (x, y): elbow angle >= 0."""
    dx, dy = x - BASE[0], y - BASE[1]
    l1, l2 = LINKS
    c2 = (dx * dx + dy * dy - l1 * l1 - l2 * l2) / (2 * l1 * l2)
    q2 = math.acos(max(-1.0, min(1.0, c2)))
    q1 = math.atan2(dy, dx) - math.atan2(l2 * math.sin(q2), l1 + l2 * math.cos(q2))
    return q1, q2


class ReferenceBridge(Node):
    """The hardware side of the contract; see the module docstring."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("reference_bridge", **kwargs)
        self.arm_q = list(arm_ik(*START))
        self.arm_qd = [0.0, 0.0]
        self.hand_q = {n: math.radians((THUMB_DEG if n.startswith("thumb") else OPEN_DEG)[n.split("_")[1]])
                       for n in HAND_NAMES}
        self.hand_qd = dict.fromkeys(HAND_NAMES, 0.0)
        self.arm_tau: dict[str, float] = {}
        self.hand_tau: dict[str, float] = {}
        self.arm_cmd_at: float | None = None
        self.hand_cmd_at: float | None = None
        self.watchdog_trips = 0
        self.commander_refusals = 0
        self._arm_pub = self.create_publisher(JointState, "/manus/joint_states", WRITER_QOS)
        self._hand_pub = self.create_publisher(JointState, "/dlr_hand/joint_states", WRITER_QOS)
        self.create_subscription(JointState, "/manus/joint_commands", self._on_arm_command, READER_QOS)
        self.create_subscription(JointState, "/dlr_hand/joint_commands", self._on_hand_command, READER_QOS)
        self._last_stamp = 0
        self._last_step = time.monotonic()
        self.create_timer(1.0 / STATE_RATE, self._cycle)

    # -- commands: by name, every joint of the device once, finite efforts (N m); else ignored whole
    @staticmethod
    def _valid(msg: JointState, names: list[str]) -> dict[str, float] | None:
        if len(msg.effort) != len(msg.name) or len(set(msg.name)) != len(msg.name) or set(msg.name) != set(names):
            return None
        if not all(math.isfinite(e) for e in msg.effort):
            return None
        return dict(zip(msg.name, msg.effort, strict=True))

    def _on_arm_command(self, msg: JointState) -> None:
        tau = self._valid(msg, ["shoulder", "elbow"])
        if tau is not None:
            self.arm_tau, self.arm_cmd_at = tau, time.monotonic()

    def _on_hand_command(self, msg: JointState) -> None:
        tau = self._valid(msg, HAND_NAMES)
        if tau is not None:
            self.hand_tau, self.hand_cmd_at = tau, time.monotonic()

    def _torques(self, now: float) -> tuple[list[float], dict[str, float]]:
        """The torques to apply now: zero without a fresh command from a single commander."""
        arm = [0.0, 0.0]
        hand = dict.fromkeys(HAND_NAMES, 0.0)
        single = (self.count_publishers("/manus/joint_commands") <= 1
                  and self.count_publishers("/dlr_hand/joint_commands") <= 1)
        if not single:
            self.commander_refusals += 1
            return arm, hand
        if self.arm_cmd_at is not None and now - self.arm_cmd_at <= COMMAND_TIMEOUT:
            arm = [max(-lim, min(lim, float(self.arm_tau.get(n, 0.0))))
                   for n, lim in zip(("shoulder", "elbow"), TORQUE_LIMITS, strict=True)]
        elif self.arm_cmd_at is not None:
            self.watchdog_trips += 1
        if self.hand_cmd_at is not None and now - self.hand_cmd_at <= COMMAND_TIMEOUT:
            hand = {n: float(self.hand_tau.get(n, 0.0)) for n in HAND_NAMES}
        return arm, hand

    # -- the plant
    def _arm_step(self, tau: list[float], dt: float) -> None:
        (m1, m2), (c1, c2), (i1, i2), l1 = MASSES, COM, INERTIAS, LINKS[0]
        q2 = self.arm_q[1]
        qd1, qd2 = self.arm_qd
        m11 = i1 + m1 * c1 * c1 + i2 + m2 * (l1 * l1 + c2 * c2 + 2 * l1 * c2 * math.cos(q2))
        m12 = i2 + m2 * (c2 * c2 + l1 * c2 * math.cos(q2))
        m22 = i2 + m2 * c2 * c2
        h = m2 * l1 * c2 * math.sin(q2)
        b1 = tau[0] + h * (2 * qd1 * qd2 + qd2 * qd2) - DAMPING[0] * qd1
        b2 = tau[1] - h * qd1 * qd1 - DAMPING[1] * qd2
        det = m11 * m22 - m12 * m12
        a1, a2 = (m22 * b1 - m12 * b2) / det, (m11 * b2 - m12 * b1) / det
        self.arm_qd = [qd1 + a1 * dt, qd2 + a2 * dt]
        self.arm_q = [self.arm_q[0] + self.arm_qd[0] * dt, self.arm_q[1] + self.arm_qd[1] * dt]

    def _hand_step(self, tau: dict[str, float], dt: float) -> None:
        for f in FINGERS:
            for k in ("abd", "mcp", "pip"):
                n = f"{f}_{k}"
                t = tau[n]   # the DIP has no motor: its torque slot is ignored
                qd = self.hand_qd[n] + (t - HAND_DAMPING[k] * self.hand_qd[n]) / HAND_INERTIA[k] * dt
                q = self.hand_q[n] + qd * dt
                lo, hi = (math.radians(v) for v in LIMITS_DEG[k])
                if q < lo or q > hi:
                    q, qd = min(max(q, lo), hi), 0.0
                self.hand_q[n], self.hand_qd[n] = q, qd
            self.hand_q[f"{f}_dip"], self.hand_qd[f"{f}_dip"] = self.hand_q[f"{f}_pip"], self.hand_qd[f"{f}_pip"]

    def _cycle(self) -> None:
        now = time.monotonic()
        if now - self._last_step > LATE_CYCLE:   # said in the log, so that a test's failure shows who stalled
            self.get_logger().warning(f"state cycle {now - self._last_step:.3f} s after the previous one")
        arm_tau, hand_tau = self._torques(now)
        steps = max(1, min(200, round((now - self._last_step) / PHYSICS_DT)))   # a stalled timer catches up
        self._last_step = now
        for _ in range(steps):
            self._arm_step(arm_tau, PHYSICS_DT)
            self._hand_step(hand_tau, PHYSICS_DT)
        stamp_ns = max(self.get_clock().now().nanoseconds, self._last_stamp + 1)   # strictly increasing
        self._last_stamp = stamp_ns
        stamp = rclpy.time.Time(nanoseconds=stamp_ns).to_msg()
        arm = JointState(name=["shoulder", "elbow"], position=list(self.arm_q), velocity=list(self.arm_qd),
                         effort=arm_tau)
        arm.header.stamp = stamp
        hand = JointState(name=list(HAND_NAMES), position=[self.hand_q[n] for n in HAND_NAMES],
                          velocity=[self.hand_qd[n] for n in HAND_NAMES], effort=[hand_tau[n] for n in HAND_NAMES])
        hand.header.stamp = stamp
        self._arm_pub.publish(arm)
        self._hand_pub.publish(hand)


def main() -> int:
    rclpy.init(args=sys.argv)
    node = ReferenceBridge()
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

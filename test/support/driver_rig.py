"""Both drivers as their console scripts against the backend, and an observer of their topics.

Used by the drivers' safety tests. Clock modes (``MODES``): ``lockstep`` (backend lockstep, drivers
triggered by each state, on sim time), ``realtime`` (backend on the wall clock, drivers on timers
and on the backend's ``/clock``), ``wall`` (drivers on wall-clock timers: the hardware setting).
"""

from __future__ import annotations

import threading
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from grasp_common.ros import ThreadSafeActionClient, stamp_to_ns
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from grasp_interfaces.action import Grasp, Reach

MODES: dict[str, tuple[list[str], list[str]]] = {   # mode: (backend params, driver params)
    "lockstep": (["clock_mode:=lockstep"], ["trigger:=state", "use_sim_time:=true"]),
    "realtime": (["clock_mode:=realtime"], ["trigger:=timer", "use_sim_time:=true"]),
    "wall": (["clock_mode:=realtime"], ["trigger:=timer", "use_sim_time:=false"]),
}
RECORD_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=50_000, reliability=ReliabilityPolicy.RELIABLE)
"""The observer's readers: 100 s of a 500 Hz stream, so that a lagging observer loses no command (with
5,000, beside two CPU burners, a lockstep run at 2-3x real time outran an observer that lagged 10 s:
the oldest unread commands were dropped, a driver's zero torque among them)."""
DRIVERS = {"arm": ("manus_driver_node", "/manus/joint_commands", "manus_driver"),
           "hand": ("dlr_hand_driver_node", "/dlr_hand/joint_commands", "dlr_hand_driver")}
STATE_TOPICS = {"arm": "/manus/joint_states", "hand": "/dlr_hand/joint_states"}


def ros_args(params: list[str]) -> list[str]:
    out = ["--ros-args"]
    for p in params:
        out += ["-p", p]
    return out


def start_backend(node_process: Any, mode: str, extra: list[str] | None = None) -> Any:
    return node_process("sim_backend_node", *ros_args([*MODES[mode][0], "object.present:=false", *(extra or [])]))


def start_driver(node_process: Any, which: str, mode: str, extra: list[str] | None = None,
                 env: dict[str, str] | None = None) -> Any:
    """The driver ``which`` as a process (``env``: another environment than the suite's)."""
    return node_process(DRIVERS[which][0], *ros_args([*MODES[mode][1], *(extra or [])]), env=env)


class Observer(Node):
    """Action clients of both drivers; records their commands and /diagnostics.

    Each record starts with its arrival time here (``time.monotonic()``) and ends with the time the
    driver published it (``source_timestamp`` of the DDS sample, system clock ns): commands as
    (arrival, names, efforts, published), diagnostics as (arrival, level, message, published).
    With ``backend``, also the backend's states (``states``: (arrival, names, applied efforts,
    published) per device) and its diagnostics (``backend_diagnostics``, as the drivers'). Without
    ``commands``, no reader on the command topics (a bench counting their readers).
    """

    def __init__(self, context: Any, backend: bool = False, commands: bool = True) -> None:
        super().__init__("safety_observer", context=context)
        self.lock = threading.Lock()
        self.reach = ThreadSafeActionClient(self, Reach, "/manus_driver/reach")
        self.grasp = ThreadSafeActionClient(self, Grasp, "/dlr_hand_driver/grasp")
        self.commands: dict[str, list[tuple[float, list[str], list[float], int]]] = {w: [] for w in DRIVERS}
        self.latest_values: dict[str, dict[str, str]] = {}
        """The key-values of each driver's latest diagnostics."""
        self.last_stamp: dict[str, int] = dict.fromkeys(DRIVERS, 0)
        """The stamp of each driver's latest command (that of the state it answered)."""
        self.diagnostics: dict[str, list[tuple[float, int, str, int]]] = {w: [] for w in DRIVERS}
        for which, (_, topic, _) in DRIVERS.items():
            if commands:
                self.create_subscription(JointState, topic, self._keep(which), RECORD_QOS)
        self.states: dict[str, list[tuple[float, list[str], list[float], int]]] = {w: [] for w in DRIVERS}
        self.backend_diagnostics: list[tuple[float, int, str, int]] = []
        self.backend_values: list[dict[str, str]] = []
        """The key-values of each of the backend's diagnostics (in the order of backend_diagnostics)."""
        if backend:
            for which, topic in STATE_TOPICS.items():
                self.create_subscription(JointState, topic, self._keep(which, self.states), RECORD_QOS)
        self.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, 50)

    def _keep(self, which: str, into: dict[str, list[tuple[float, list[str], list[float], int]]] | None = None) -> Any:
        records = self.commands if into is None else into

        def cb(msg: JointState, info: Any) -> None:
            with self.lock:
                records[which].append((time.monotonic(), list(msg.name), list(msg.effort),
                                       int(info["source_timestamp"])))
                if into is None:
                    self.last_stamp[which] = stamp_to_ns(msg.header.stamp)
        return cb

    def _on_diag(self, msg: DiagnosticArray, info: Any) -> None:
        now = time.monotonic()
        with self.lock:
            for s in msg.status:
                if s.name.startswith("sim_backend:"):
                    self.backend_diagnostics.append((now, int.from_bytes(s.level, "little"), s.message,
                                                     int(info["source_timestamp"])))
                    self.backend_values.append({kv.key: kv.value for kv in s.values})
                for which, (_, _, name) in DRIVERS.items():
                    if s.name.startswith(f"{name}:"):
                        self.diagnostics[which].append((now, int.from_bytes(s.level, "little"), s.message,
                                                        int(info["source_timestamp"])))
                        self.latest_values[which] = {kv.key: kv.value for kv in s.values}

    def quiet_for(self, seconds: float, which: str | None = None) -> bool:
        """Whether no command (of ``which``, or of any driver) arrived here for ``seconds``."""
        with self.lock:
            last = max((c[-1][0] for w, c in self.commands.items() if c and which in (None, w)), default=0.0)
        return time.monotonic() - last >= seconds

    def last_command(self, which: str) -> tuple[float, list[str], list[float], int] | None:
        with self.lock:
            cmds = self.commands[which]
            return cmds[-1] if cmds else None

    def commands_since(self, which: str, t: float) -> list[tuple[float, list[str], list[float], int]]:
        with self.lock:
            return [c for c in self.commands[which] if c[0] >= t]

    def diagnostics_since(self, which: str, t: float) -> list[tuple[float, int, str, int]]:
        with self.lock:
            return [d for d in self.diagnostics[which] if d[0] >= t]

    def published_since(self, which: str, wall_ns: int) -> list[tuple[float, list[str], list[float], int]]:
        """The commands ``which`` published at or after ``wall_ns`` (system clock), however late they arrived.

        A lagging observer takes commands seconds after their publication (seen beside two CPU
        burners): what arrived after a moment may have been published before it.
        """
        with self.lock:
            return [c for c in self.commands[which] if c[3] >= wall_ns]

    def diagnostics_published_since(self, which: str, wall_ns: int) -> list[tuple[float, int, str, int]]:
        """As :meth:`published_since`, for the diagnostics."""
        with self.lock:
            return [d for d in self.diagnostics[which] if d[3] >= wall_ns]


def reach_goal(cmc: tuple[float, float, float], duration: float = 2.0, settle: float = 0.5) -> Reach.Goal:
    goal = Reach.Goal()
    goal.target.header.frame_id = "world"
    goal.target.point.x, goal.target.point.y, goal.target.point.z = (float(c) for c in cmc)
    goal.duration, goal.settle_time = float(duration), float(settle)
    return goal


def grasp_goal(names: list[str], positions: list[float], duration: float = 2.0) -> Grasp.Goal:
    goal = Grasp.Goal()
    goal.target.name = list(names)
    goal.target.position = [float(v) for v in positions]
    goal.duration = float(duration)
    return goal

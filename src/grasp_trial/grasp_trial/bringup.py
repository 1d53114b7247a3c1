"""Starting the suite's nodes without ``ros2 launch``: in this process, or one process per node.

A lab's own program or test can use it as the trial does::

    from grasp_trial.bringup import Bringup

    bringup = Bringup(mode="lockstep", paused=False)   # backend, planner, both drivers
    bringup.start([lambda ctx: MyNode(context=ctx)])   # extra nodes of yours, spun with them
    try:
        ...                                            # plan, send Reach and Grasp goals
    finally:
        bringup.stop()

(``grasp_trial.testing`` wraps this as pytest fixtures.)

Modes (``Bringup.mode``):

- ``lockstep``: simulation backend in lockstep, drivers triggered by each state (deterministic,
  as fast as the nodes answer);
- ``realtime``: simulation backend on the wall clock, drivers on timers with ``use_sim_time``;
- ``hardware``: no backend; the drivers talk to the lab's hardware topics on their timers.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import rclpy
from grasp_common.processes import stop_process
from grasp_common.ros import make_executor, spin_until_shutdown
from rclpy.context import Context
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter

MODES = ("lockstep", "realtime", "hardware")


def node_overrides(mode: str) -> dict[str, dict[str, Any]]:
    """Per node (by its default name), the parameters a mode sets on top of config/."""
    if mode not in MODES:
        raise ValueError(f"unknown mode {mode!r}; expected one of {MODES}")
    if mode == "lockstep":
        driver = {"trigger": "state", "use_sim_time": True}
        return {"sim_backend": {"clock_mode": "lockstep"}, "manus_driver": dict(driver),
                "dlr_hand_driver": dict(driver), "grasp_planner": {}}
    if mode == "realtime":
        driver = {"trigger": "timer", "use_sim_time": True}
        return {"sim_backend": {"clock_mode": "realtime"}, "manus_driver": dict(driver),
                "dlr_hand_driver": dict(driver), "grasp_planner": {}}
    return {"manus_driver": {"trigger": "timer"}, "dlr_hand_driver": {"trigger": "timer"}, "grasp_planner": {}}


def node_names(mode: str) -> list[str]:
    """The names of the nodes a mode starts (``sim_backend`` only in simulation)."""
    return list(node_overrides(mode))


def node_parameter_defaults(names: list[str]) -> dict[str, dict[str, Any]]:
    """Per node name, its declared parameters with their defaults (its file in config/)."""
    from grasp_common.config import node_parameters

    from dlr_hand_driver import settings as hand
    from grasp_planner import service as planner_service
    from grasp_planner import settings as planner
    from manus_driver import node as manus
    from sim_backend import node as backend

    files = {"sim_backend": backend.PARAMS_FILE, "grasp_planner": planner_service.PARAMS_FILE,
             "manus_driver": manus.PARAMS_FILE, "dlr_hand_driver": hand.PARAMS_FILE, "trial_executive": "trial.yaml"}
    sections = {"grasp_planner": planner.NODE_NAME}
    return {n: node_parameters(files[n], sections.get(n, n)) for n in names}


def _factories() -> dict[str, tuple[Any, str]]:
    from dlr_hand_driver.node import DlrHandDriverNode
    from grasp_planner.node import GraspPlannerNode
    from manus_driver.node import ManusDriverNode
    from sim_backend.node import SimBackendNode

    return {"sim_backend": (SimBackendNode, "sim_backend_node"),
            "grasp_planner": (GraspPlannerNode, "grasp_planner_node"),
            "manus_driver": (ManusDriverNode, "manus_driver_node"),
            "dlr_hand_driver": (DlrHandDriverNode, "dlr_hand_driver_node")}


def _die_with_parent(parent: int) -> Callable[[], None]:
    """For a launched node (run in the child before exec): be killed when the trial's process
    ``parent`` dies, however it dies (Linux ``PR_SET_PDEATHSIG``), so that no node outlives a
    crashed or killed trial. A parent that died before the call is caught by the ``getppid`` check.

    SIGKILL, not SIGTERM: a SIGTERM that lands while rclpy is still initializing is swallowed by
    its signal handler (seen under load: the node then ran on). A node killed this way leaves the
    hardware to its command timeout (zero torque), as the hardware contract requires anyway.
    """

    def preexec() -> None:
        import ctypes

        try:
            ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG = 1
        except (OSError, AttributeError):  # not Linux: the trial's own shutdown still stops the nodes
            return
        if os.getppid() != parent:   # the trial died between fork and prctl
            os._exit(1)

    return preexec


@dataclass
class Bringup:
    """The suite's nodes for one run, and the executor thread that spins them (with extra nodes).

    Parameters
    ----------
    mode : str
        ``lockstep``, ``realtime`` or ``hardware``.
    processes : bool
        One process per node (the plain entry points) instead of all in this process.
    executor : str
        Executor of this process (``events``, ``single``, ``multi``).
    overrides : dict
        Extra parameters per node name, on top of the mode's (they win over ``ros_args``).
    log_dir : Path, optional
        Where the node processes' logs go (``<node>.log``; ``processes`` only).
    log_level : str, optional
        The in-process nodes' log level (``--ros-args --log-level``), e.g. ``warn`` for quiet runs;
        nodes in processes log in full to their files in ``log_dir``.
    paused : bool
        Simulation only: start the backend paused (``paused`` parameter). Nothing moves (no goal
        finishes) until someone sets ``paused`` to false on ``/sim_backend``; the trial does this
        to place its scene, plan and goals at sim time 0. Default false: running at once.
    ros_args : list of str
        ROS arguments for every node (what follows ``--ros-args``: ``-p NAME:=VALUE``,
        ``-p NODE:NAME:=VALUE``, ``--params-file FILE``), in this process and in the node processes.

    Attributes
    ----------
    context : rclpy.context.Context
        The context of this process's nodes (initialized by :meth:`start`).
    nodes : list of Node
        This process's nodes, once started.
    error : BaseException or None
        What stopped the executor thread, if anything did.
    """

    mode: str = "lockstep"
    processes: bool = False
    executor: str = "events"
    overrides: dict[str, dict[str, Any]] = field(default_factory=dict)
    log_dir: Path | None = None
    log_level: str | None = None
    paused: bool = False
    ros_args: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.context = Context()
        self.nodes: list[Node] = []
        self.procs: list[tuple[str, subprocess.Popen[bytes], Any]] = []
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.error: BaseException | None = None
        self._executor: Any = None

    def node_names(self) -> list[str]:
        """The names of the nodes this mode starts (``sim_backend`` only in simulation)."""
        return node_names(self.mode)

    def _params(self, name: str) -> dict[str, Any]:
        params = dict(node_overrides(self.mode).get(name, {}))
        if name == "sim_backend":
            params["paused"] = bool(self.paused)
        params.update(self.overrides.get(name, {}))
        return params

    def start(self, extra_nodes: list[Any] | None = None) -> None:
        """Initialize rclpy, create (or launch) the nodes and spin this process's nodes in a thread.

        ``extra_nodes`` are callables ``f(context) -> Node`` for nodes that live in this process
        whatever the mode (the trial executive).
        """
        rclpy.init(args=["--ros-args", *self._log_args(), *self.ros_args], context=self.context)
        factories = _factories()
        for name in self.node_names():
            cls, script = factories[name]
            params = self._params(name)
            if self.processes:
                self._launch(name, script, params)
            else:
                self.nodes.append(cls(context=self.context,
                                      parameter_overrides=[Parameter(k, value=v) for k, v in params.items()]))
        for make in extra_nodes or []:
            self.nodes.append(make(self.context))
        self._executor = make_executor(self.executor, self.context)
        for node in self.nodes:
            self._executor.add_node(node)
        self._thread = threading.Thread(target=self._spin, name="bringup-executor", daemon=True)
        self._thread.start()

    def _launch(self, name: str, script: str, params: dict[str, Any]) -> None:
        exe = Path(sys.executable).parent / script
        cmd = [str(exe) if exe.exists() else script, "--ros-args", *self.ros_args]  # full logs: they go to files
        for k, v in params.items():
            value = str(v).lower() if isinstance(v, bool) else str(v)
            cmd += ["-p", f"{k}:={value}"]
        if self.log_dir:
            self.log_dir.mkdir(parents=True, exist_ok=True)
        log = open(self.log_dir / f"{name}.log", "wb") if self.log_dir else subprocess.DEVNULL
        proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=dict(os.environ),
                                start_new_session=True, preexec_fn=_die_with_parent(os.getpid()))
        self.procs.append((name, proc, log))

    def _log_args(self) -> list[str]:
        return ["--log-level", self.log_level] if self.log_level else []

    def _spin(self) -> None:
        try:
            spin_until_shutdown(self._executor, self.context, self._stop.is_set)
        except ExternalShutdownException:
            pass
        except BaseException as exc:  # reported by the caller
            self.error = exc

    @property
    def executor_obj(self) -> Any:
        return self._executor

    def dead_processes(self) -> list[str]:
        """Names of node processes that have exited."""
        return [name for name, proc, _ in self.procs if proc.poll() is not None]

    def halt(self) -> None:
        """Stop spinning this process's nodes (they stay alive until :meth:`stop`)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=10.0)

    def stop(self) -> None:
        """Stop spinning, destroy the nodes, stop the processes (SIGINT, then harder), shut rclpy down."""
        self.halt()
        if self._executor is not None:
            self._executor.shutdown(timeout_sec=2.0)
        for node in self.nodes:
            try:
                node.destroy_node()
            except Exception:  # noqa: S110 - best effort at shutdown
                pass
        for _, proc, log in self.procs:
            stop_process(proc)
            if hasattr(log, "close"):
                log.close()
        rclpy.try_shutdown(context=self.context)

"""Test harness: DDS on loopback, one ROS domain per test process, ROS fixtures.

- ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` for this process and every subprocess it starts.
- Each pytest process (the plain session, or each pytest-xdist worker) takes its own
  ``ROS_DOMAIN_ID``, reserved with a lock file so that concurrent sessions on the machine do not
  share a domain either (shared domains answer each other's requests).
- ROS logs go to a temporary folder.

Fixtures: ``ros_context`` (the one of ``grasp_trial.testing``), ``module_ros_context``, ``spin``,
``node_process``, ``ros_env``, ``domain_id``.
"""

from __future__ import annotations

import os
import sys
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from grasp_common.isolation import domain_description, isolate
from support.processes import NodeProcess, ros_environment

from grasp_trial import testing as _lab_fixtures

ROOT = Path(__file__).resolve().parents[1]
DOMAIN_ID = isolate()
os.environ.setdefault("MPLBACKEND", "Agg")


def pytest_report_header(config: pytest.Config) -> str:
    """The ROS domain of this session (scripts/test prints it), so that another tool can watch the tests."""
    workers = " (each pytest-xdist worker reserves its own: see the summary)" if config.getoption("numprocesses", None) else ""
    return f"ROS: {domain_description(DOMAIN_ID)}{workers}"


def pytest_sessionfinish(session: pytest.Session) -> None:
    workeroutput = getattr(session.config, "workeroutput", None)
    if workeroutput is not None:  # an xdist worker: tell the controller its domain
        workeroutput["ros_domain"] = DOMAIN_ID


def pytest_testnodedown(node: Any, error: Any) -> None:
    domain = getattr(node, "workeroutput", {}).get("ros_domain")
    if domain is not None:
        print(f"\n[test] worker {node.gateway.id}: ROS_DOMAIN_ID={domain} (isolated)", file=sys.stderr)


@pytest.fixture(scope="session")
def domain_id() -> int:
    """The ROS domain id of this test process."""
    return DOMAIN_ID


@pytest.fixture
def ros_env() -> dict[str, str]:
    """Environment for subprocesses: loopback discovery, this process's domain, log folder."""
    return ros_environment()


@pytest.fixture(scope="session")
def ros_domain() -> int:
    """The ROS domain id of this test process (what ``ros_context`` uses)."""
    return DOMAIN_ID


# A fresh, initialized rclpy Context on this process's domain: the fixture a lab's tests get too.
ros_context = _lab_fixtures.ros_context


@pytest.fixture(scope="module")
def module_ros_context(ros_domain: int) -> Iterator[Any]:
    """As ``ros_context``, for module-scoped fixtures (one graph shared by a module's tests)."""
    yield from _lab_fixtures.context_on(ros_domain)


class Spinner:
    """Spins nodes in a background executor thread; :meth:`close` always tears everything down."""

    def __init__(self, context: Any, nodes: tuple[Any, ...], executor_cls: Any = None) -> None:
        from rclpy.executors import SingleThreadedExecutor

        cls = executor_cls or SingleThreadedExecutor
        self.executor = cls(context=context)
        self.nodes = list(nodes)
        for n in self.nodes:
            self.executor.add_node(n)
        self._stop = threading.Event()
        self.error: BaseException | None = None
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        from rclpy.executors import ExternalShutdownException

        try:
            while not self._stop.is_set():
                self.executor.spin_once(timeout_sec=0.05)
        except ExternalShutdownException:
            pass
        except BaseException as exc:  # surfaced by close()
            self.error = exc

    def close(self) -> None:
        self._stop.set()
        self.thread.join(timeout=10.0)
        self.executor.shutdown(timeout_sec=2.0)
        for n in self.nodes:
            try:
                n.destroy_node()
            except Exception:
                pass


@pytest.fixture
def spin(ros_context: Any) -> Iterator[Callable[..., Spinner]]:
    """``spin(*nodes, executor_cls=None)`` spins the nodes in a thread until the test ends."""
    spinners: list[Spinner] = []

    def _spin(*nodes: Any, executor_cls: Any = None) -> Spinner:
        s = Spinner(ros_context, nodes, executor_cls)
        spinners.append(s)
        return s

    try:
        yield _spin
    finally:
        errors = []
        for s in reversed(spinners):
            s.close()
            if s.error is not None:
                errors.append(s.error)
        if errors:
            raise errors[0]


@pytest.fixture
def node_process(ros_env: dict[str, str], tmp_path: Path) -> Iterator[Callable[..., NodeProcess]]:
    """``node_process(cmd...)`` starts a command (console script name, or argv list) in a subprocess.

    A bare console-script name is looked up in the venv's bin folder. Processes are stopped at the
    end of the test (SIGINT first, as a user would).
    """
    procs: list[NodeProcess] = []
    bindir = Path(sys.executable).parent

    def _start(*cmd: str, env: dict[str, str] | None = None) -> NodeProcess:
        argv = list(cmd)
        exe = bindir / argv[0]
        if exe.exists():
            argv[0] = str(exe)
        p = NodeProcess(argv, env or ros_env, tmp_path / f"proc{len(procs)}.log")
        procs.append(p)
        return p

    try:
        yield _start
    finally:
        for p in procs:
            p.stop()

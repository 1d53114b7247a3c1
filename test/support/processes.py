"""A node (or any command) run as a subprocess by the tests, stopped as a user would stop it."""

from __future__ import annotations

import functools
import os
import shutil
import subprocess
from pathlib import Path

from grasp_common.isolation import loopback
from grasp_common.processes import stop_process

ROOT = Path(__file__).resolve().parents[2]


def ros_environment() -> dict[str, str]:
    """Environment for node subprocesses: this test process's ROS domain (conftest sets it in
    ``os.environ``), DDS on loopback (:func:`grasp_common.isolation.loopback`), its log folder,
    unbuffered output."""
    env = dict(os.environ)
    loopback(env)
    env["PYTHONUNBUFFERED"] = "1"
    assert "ROS_DOMAIN_ID" in env, "conftest.py sets ROS_DOMAIN_ID"
    return env


#: The niceness node processes start with when the user may raise priority (root, CAP_SYS_NICE): the
#: way a robot PC runs its control loops. On a machine loaded beyond its cores (the suite beside CPU-bound
#: jobs), a 500 Hz wall-clock loop at normal priority gets a fraction of a core and stalls for hundreds of
#: milliseconds: its drivers then (rightly) abort. Only the nodes under test are raised, not pytest.
NODE_NICENESS = -10


@functools.cache
def priority_prefix() -> tuple[str, ...]:
    """``("nice", "-n", "-10")`` when this user may raise a process's priority, else ``()``."""
    nice = shutil.which("nice")
    if nice is None:
        return ()
    probe = subprocess.run([nice, "-n", str(NODE_NICENESS), "true"], capture_output=True, text=True, timeout=60)
    return (nice, "-n", str(NODE_NICENESS)) if probe.returncode == 0 and not probe.stderr else ()


class NodeProcess:
    """A node (or any command) running in a subprocess with the test's ROS environment."""

    def __init__(self, cmd: list[str], env: dict[str, str], log: Path) -> None:
        self.cmd = cmd
        self.log_path = log
        self._log = open(log, "wb")
        self.proc = subprocess.Popen([*priority_prefix(), *cmd], env=env, stdout=self._log, stderr=subprocess.STDOUT,
                                     start_new_session=True, cwd=str(ROOT))

    def output(self) -> str:
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text(errors="replace")

    def alive(self) -> bool:
        return self.proc.poll() is None

    def stop(self, timeout: float = 10.0) -> int:
        """SIGINT, then SIGTERM, then SIGKILL; return the exit code."""
        code = stop_process(self.proc, timeout)
        self._log.close()
        return code

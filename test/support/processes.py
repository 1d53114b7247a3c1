"""A node (or any command) run as a subprocess by the tests, stopped as a user would stop it."""

from __future__ import annotations

import contextlib
import functools
import io
import os
import shutil
import subprocess
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from grasp_common.isolation import loopback
from grasp_common.processes import stop_process

ROOT = Path(__file__).resolve().parents[2]


def run_main(main: Callable[[list[str]], int], prog: str, args: Sequence[str]) -> subprocess.CompletedProcess[str]:
    """A command's ``main`` in this process, its output captured as a subprocess's would be: the same
    code as the console script ``prog`` without an interpreter's start-up (a faster test)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(list(args))
    return subprocess.CompletedProcess([prog, *args], code, out.getvalue(), err.getvalue())


def ros_environment() -> dict[str, str]:
    """Environment for node subprocesses: this test process's ROS domain (conftest sets it in
    ``os.environ``), DDS on loopback (:func:`grasp_common.isolation.loopback`), its log folder,
    unbuffered output."""
    env = dict(os.environ)
    loopback(env)
    env["PYTHONUNBUFFERED"] = "1"
    assert "ROS_DOMAIN_ID" in env, "conftest.py sets ROS_DOMAIN_ID"
    return env


#: The niceness wall-clock node processes start with when the user may raise priority (root,
#: CAP_SYS_NICE): the way a robot PC runs its control loops. On a machine loaded beyond its cores (the
#: suite beside CPU-bound jobs), a 500 Hz wall-clock loop at normal priority gets a fraction of a core and
#: stalls for hundreds of milliseconds: its drivers then (rightly) abort. Only real-time processes are
#: raised (see :func:`runs_on_the_wall_clock`): lockstep nodes take all the CPU they are given, and raised
#: with them they would starve the other worker's real-time tests (seen: a 0.8 s gap in a bridge's states).
#: Each such process starts a session of its own, and the kernel schedules sessions as groups
#: (``sched_autogroup``): a niceness orders processes only within their group, so the group's niceness is
#: raised too (:func:`raise_session`). With the process's niceness alone, the reference bridge and a
#: hardware trial still stopped for 1-2 s beside two CPU burners; with the group's, the longest pause of
#: their loops was 0.34 s. (The real-time policy, ``chrt``, did as well for those two, but starved the
#: tests' own observers, at normal priority, for seconds.)
NODE_NICENESS = -10

#: Arguments that make a command a real-time one: a backend or driver on the wall clock or on timers.
REALTIME_MARKERS = ("clock_mode:=realtime", "trigger:=timer", "--realtime", "--hardware", "reference_bridge.py")


def runs_on_the_wall_clock(cmd: list[str] | tuple[str, ...]) -> bool:
    """Whether ``cmd`` runs a control loop paced by the wall clock (by its arguments)."""
    return any(marker in arg for arg in cmd for marker in REALTIME_MARKERS)


@functools.cache
def priority_prefix() -> tuple[str, ...]:
    """``("nice", "-n", "-10")`` when this user may raise a process's priority, else ``()``."""
    nice = shutil.which("nice")
    if nice is None:
        return ()
    probe = subprocess.run([nice, "-n", str(NODE_NICENESS), "true"], capture_output=True, text=True, timeout=60)
    return (nice, "-n", str(NODE_NICENESS)) if probe.returncode == 0 and not probe.stderr else ()


def raise_session(pid: int) -> None:
    """Give the scheduling group of ``pid``'s session (``sched_autogroup``) the raised niceness: with
    autogroups, a process's own niceness orders it only within its session's group."""
    try:
        Path(f"/proc/{pid}/autogroup").write_text(str(NODE_NICENESS))
    except OSError:
        pass


def _popen(cmd: list[str], raised: bool, **kwargs: Any) -> subprocess.Popen[Any]:
    """``cmd`` in a session of its own, from the repository's root; when ``raised`` (and permitted), at
    the raised niceness, its session's scheduling group too."""
    prefix = priority_prefix() if raised else ()
    proc = subprocess.Popen([*prefix, *cmd], start_new_session=True, cwd=str(ROOT), **kwargs)
    if prefix:
        raise_session(proc.pid)
    return proc


def run_raised(cmd: list[str], env: dict[str, str], timeout: float) -> subprocess.CompletedProcess[str]:
    """``subprocess.run(cmd)`` (output captured, as text) raised like a wall-clock node process, in a
    session of its own."""
    with _popen(cmd, True, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) as proc:
        try:
            out, err = proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            out, err = proc.communicate()
            raise
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


class NodeProcess:
    """A node (or any command) running in a subprocess with the test's ROS environment."""

    def __init__(self, cmd: list[str], env: dict[str, str], log: Path) -> None:
        self.cmd = cmd
        self.log_path = log
        self._log = open(log, "wb")
        self.proc = _popen(cmd, runs_on_the_wall_clock(cmd), env=env, stdout=self._log, stderr=subprocess.STDOUT)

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

"""Node processes: stop one the way a user would (SIGINT, then SIGTERM, then SIGKILL), and find
the suite's nodes running on a ROS domain.

Used by the trial's ``--processes`` bring-up, the benchmarks, the tests and the domain
reservation (:mod:`grasp_common.isolation`). A process to stop must have been started in a
session of its own (``start_new_session=True``): the signal goes to its group.
"""

from __future__ import annotations

import os
import signal
import subprocess
from pathlib import Path
from typing import Any

#: Seconds to wait after each signal before sending the next one.
STOP_WAITS = ((signal.SIGINT, 10.0), (signal.SIGTERM, 3.0), (signal.SIGKILL, 3.0))


def stop_process(proc: subprocess.Popen[Any], interrupt_timeout: float = STOP_WAITS[0][1]) -> int:
    """Stop ``proc`` (and its process group) and return its exit code (-9 if it never answered).

    Parameters
    ----------
    proc
        A process started with ``start_new_session=True``.
    interrupt_timeout
        Seconds to wait for a clean exit after SIGINT, before SIGTERM and SIGKILL.
    """
    waits = ((STOP_WAITS[0][0], interrupt_timeout), *STOP_WAITS[1:])
    for sig, wait in waits:
        if proc.poll() is not None:
            break
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            break
        try:
            proc.wait(timeout=wait)
        except subprocess.TimeoutExpired:
            continue
    return proc.returncode if proc.returncode is not None else -9


def nodes_on_domain(domain: int, proc_root: str | os.PathLike[str] = "/proc") -> list[str]:
    """Command lines of the suite's node processes (``python .../<name>_node ...``) whose
    environment sets ``ROS_DOMAIN_ID=domain``. Empty where there is no ``/proc`` (not Linux)."""
    found: list[str] = []
    root = Path(proc_root)
    if not root.is_dir():
        return found
    wanted = f"ROS_DOMAIN_ID={domain}".encode()
    for proc in root.iterdir():
        if not proc.name.isdigit():
            continue
        try:
            argv = (proc / "cmdline").read_bytes().split(b"\0")
            env = (proc / "environ").read_bytes().split(b"\0")
        except OSError:  # gone, or not ours to read
            continue
        script = Path(argv[1].decode(errors="replace")).name if len(argv) > 1 else ""   # python SCRIPT ...
        if script.endswith("_node") and wanted in env:
            found.append(b" ".join(argv).decode(errors="replace").strip())
    return found

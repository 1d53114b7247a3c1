"""Stop a node started as a subprocess the way a user would: SIGINT, then SIGTERM, then SIGKILL.

Used by the trial's ``--processes`` bring-up, the benchmarks and the tests. The process must have
been started in a session of its own (``start_new_session=True``): the signal goes to its group.
"""

from __future__ import annotations

import os
import signal
import subprocess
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

"""Keep test, benchmark and demo runs of ROS 2 to themselves: loopback discovery, own domain id.

Used by test/conftest.py, bench/run.py and the trial's ``--isolated`` runs. The nodes themselves
never call this: they respect whatever the user's environment sets.
"""

from __future__ import annotations

import fcntl
import os
import sys
import tempfile
from pathlib import Path
from typing import IO

from grasp_common.processes import nodes_on_domain

LOCK_DIR = Path(tempfile.gettempdir()) / "grasp-ros-domains"
DOMAIN_RANGE = range(1, 102)  # ROS 2's recommended range; 0 is left to users' defaults
_held: list[IO[str]] = []


def reserve_domain(preferred: int | None = None) -> int:
    """Reserve a free ROS domain id for this process, held (by a lock file) until it exits.

    Concurrent test sessions, xdist workers and benchmarks on one machine each get their own
    domain, so that none answers another's requests. A domain on which some of the suite's nodes
    still run (orphans of a session that died: they hold no lock) is skipped, with a warning.
    ``preferred``: that id or an error.
    """
    LOCK_DIR.mkdir(parents=True, exist_ok=True)
    ids = list(DOMAIN_RANGE)
    start = os.getpid() % len(ids)
    order = [preferred] if preferred is not None else [ids[(start + k) % len(ids)] for k in range(len(ids))]
    for dom in order:
        fh = open(LOCK_DIR / f"{dom}.lock", "w")
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            fh.close()
            continue
        busy = nodes_on_domain(dom)
        if busy:
            print(f"grasp_common.isolation: ROS domain {dom} skipped: {len(busy)} node process(es) of the suite "
                  f"run on it without a lock (orphans?): {busy[0][:120]}", file=sys.stderr)
            fh.close()
            continue
        _held.append(fh)
        return dom
    raise RuntimeError(f"no free ROS domain id among {order if preferred is not None else DOMAIN_RANGE} "
                       f"(lock files in {LOCK_DIR})")


def isolate(environ: dict[str, str] | None = None) -> int:
    """Set loopback discovery, a reserved domain and a log folder in ``environ`` (default: os.environ)."""
    env = os.environ if environ is None else environ
    dom = reserve_domain()
    env["ROS_DOMAIN_ID"] = str(dom)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.pop("ROS_STATIC_PEERS", None)
    env.setdefault("ROS_LOG_DIR", tempfile.mkdtemp(prefix="grasp-roslog-"))
    return dom


def domain_description(isolated: int | None = None, environ: dict[str, str] | None = None) -> str:
    """``ROS_DOMAIN_ID=37 (isolated)`` for a domain this run reserved, else the environment's
    (``ROS_DOMAIN_ID=0 (from the environment)``): what a command prints so that others can watch it."""
    if isolated is not None:
        return f"ROS_DOMAIN_ID={isolated} (isolated)"
    env = os.environ if environ is None else environ
    return f"ROS_DOMAIN_ID={env.get('ROS_DOMAIN_ID') or '0'} (from the environment)"

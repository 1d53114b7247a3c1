"""Keep test, benchmark and demo runs of ROS 2 to themselves: DDS on loopback, own domain id.

Used by test/conftest.py, bench/run.py and the trial's ``--isolated`` runs. The nodes themselves
never call this: they respect whatever the user's environment sets.

Loopback means loopback: :func:`loopback` points Fast DDS at ``config/fastdds_loopback.xml``
(UDPv4 on 127.0.0.1 and shared memory only, unicast discovery on 127.0.0.1) with
``ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT``, so that the rmw leaves transports and discovery
to that profile. (With ``LOCALHOST`` the rmw adds a UDPv4 transport of its own, without an
interface whitelist, and the nodes bound sockets on 0.0.0.0 and on the external address.)
test/test_grasp_common_loopback.py checks the nodes' sockets in the kernel's tables.
"""

from __future__ import annotations

import fcntl
import os
import sys
import tempfile
from collections.abc import MutableMapping
from pathlib import Path
from typing import IO

from grasp_common.config import ConfigError, resolve
from grasp_common.processes import nodes_on_domain

LOCK_DIR = Path(tempfile.gettempdir()) / "grasp-ros-domains"
LOOPBACK_PROFILE = "fastdds_loopback.xml"  # in config/
#: Fast DDS 2.x (the wheels' 2.14) reads the first, Fast DDS 3 the second: both are set.
PROFILE_VARIABLES = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")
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


def loopback_profile() -> Path:
    """The Fast DDS profile keeping DDS on 127.0.0.1 and shared memory (``config/fastdds_loopback.xml``).

    Raises
    ------
    grasp_common.config.ConfigError
        When the file is missing: without it, ``SYSTEM_DEFAULT`` discovery would use every interface.
    """
    path = resolve(LOOPBACK_PROFILE).resolve()
    if not path.is_file():
        raise ConfigError(f"the loopback DDS profile {path} is missing: refusing to run DDS off loopback")
    return path


def loopback(environ: MutableMapping[str, str] | None = None) -> None:
    """Keep DDS on loopback in ``environ`` (default: os.environ): the profile and SYSTEM_DEFAULT discovery."""
    env: MutableMapping[str, str] = os.environ if environ is None else environ
    profile = str(loopback_profile())
    for name in PROFILE_VARIABLES:
        env[name] = profile
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SYSTEM_DEFAULT"
    env.pop("ROS_STATIC_PEERS", None)
    env.pop("ROS_LOCALHOST_ONLY", None)


def isolate(environ: MutableMapping[str, str] | None = None) -> int:
    """Set DDS on loopback (:func:`loopback`), a reserved domain and a log folder in ``environ``
    (default: os.environ); return the domain id."""
    env: MutableMapping[str, str] = os.environ if environ is None else environ
    dom = reserve_domain()
    env["ROS_DOMAIN_ID"] = str(dom)
    loopback(env)
    env.setdefault("ROS_LOG_DIR", tempfile.mkdtemp(prefix="grasp-roslog-"))
    return dom


def domain_description(isolated: int | None = None, environ: dict[str, str] | None = None) -> str:
    """``ROS_DOMAIN_ID=37 (isolated)`` for a domain this run reserved, else the environment's
    (``ROS_DOMAIN_ID=0 (from the environment)``): what a command prints so that others can watch it."""
    if isolated is not None:
        return f"ROS_DOMAIN_ID={isolated} (isolated)"
    env = os.environ if environ is None else environ
    return f"ROS_DOMAIN_ID={env.get('ROS_DOMAIN_ID') or '0'} (from the environment)"

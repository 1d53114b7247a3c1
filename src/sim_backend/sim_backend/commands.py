"""Torque commands as the hardware's amplifiers treat them: validated, timed out to zero (no rclpy).

A command names every joint of the device once (in any order) and gives one finite effort (N m)
per name. It is *malformed*, and ignored whole, when a name is unknown, repeated or missing (a
command for the shoulder alone does not zero the elbow: it is refused), the effort list's length
differs from the name list's, or an effort is NaN or infinite.

A command is *stale* (zero torque on every joint) once it is older than ``timeout`` seconds of
simulated time, measured both from its ``header.stamp`` (the state it was computed from) and from
the simulated time it arrived at: a driver that stops answering, or answers about old states, no
longer drives the device. ``timeout`` lies in ``(0, MAX_COMMAND_TIMEOUT_S]``: a longer one would let
a single command keep driving the device for seconds after its sender stopped.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from grasp_common.text import quote
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
#: The largest command timeout accepted, s (the documented range of ``command_timeout``).
MAX_COMMAND_TIMEOUT_S = 1.0


class CommandBuffer:
    """The latest valid torque command of one device.

    Parameters
    ----------
    joint_names : the device's joints, in the order torques are returned
    timeout_ns : command timeout in simulated nanoseconds (> 0)
    """

    def __init__(self, joint_names: Sequence[str], timeout_ns: int) -> None:
        self.joint_names = list(joint_names)
        self._index = {n: i for i, n in enumerate(self.joint_names)}
        self.timeout_ns = int(timeout_ns)
        self._torque = np.zeros(len(self.joint_names))
        self._zero = np.zeros(len(self.joint_names))
        self.stamp_ns: int | None = None
        self.received_ns: int | None = None
        self.accepted = 0
        self.rejected = 0
        self.last_error = ""

    def parse(self, names: Sequence[str], effort: Sequence[float]) -> FloatArray | str:
        """Validate a command; return the full torque vector or the reason it is malformed."""
        n = len(names)
        if len(effort) != n:
            return f"{n} joint names but {len(effort)} efforts"
        if n == 0:
            return "no joints named"
        try:
            eff = np.asarray(effort, dtype=float)
        except (TypeError, ValueError):
            return "efforts are not numbers"
        if not np.all(np.isfinite(eff)):
            bad = [str(names[int(i)]) for i in np.flatnonzero(~np.isfinite(eff))]
            return f"non-finite effort for {', '.join(bad)}"
        if list(names) == self.joint_names:
            return np.array(eff, dtype=float)
        out = np.zeros(len(self.joint_names))
        seen: set[str] = set()
        for name, value in zip(names, eff, strict=True):
            i = self._index.get(name)
            if i is None:
                return f"unknown joint {quote(name)} (expected {', '.join(self.joint_names)})"
            if name in seen:
                return f"joint {name!r} named twice"
            seen.add(name)
            out[i] = value
        if len(seen) < len(self.joint_names):
            missing = [n for n in self.joint_names if n not in seen]
            return f"names {len(seen)} of {len(self.joint_names)} joints; missing {', '.join(missing)}"
        return out

    def offer(self, names: Sequence[str], effort: Sequence[float], stamp_ns: int, received_ns: int) -> str | None:
        """Take a command if it is well formed; return None, or the reason it was ignored."""
        result = self.parse(names, effort)
        if isinstance(result, str):
            self.rejected += 1
            self.last_error = result
            return result
        self._torque = result
        self.stamp_ns = int(stamp_ns)
        self.received_ns = int(received_ns)
        self.accepted += 1
        return None

    def is_fresh(self, now_ns: int) -> bool:
        """Whether the latest command still drives the device at simulated time ``now_ns``."""
        if self.stamp_ns is None or self.received_ns is None:
            return False
        return (now_ns - self.stamp_ns <= self.timeout_ns) and (now_ns - self.received_ns <= self.timeout_ns)

    def torque(self, now_ns: int) -> FloatArray:
        """The torques to apply at ``now_ns``: the latest command's, or zeros when stale or absent."""
        return self._torque if self.is_fresh(now_ns) else self._zero

    def clear(self) -> None:
        """Forget the latest command (zero torque until the next one)."""
        self.stamp_ns = None
        self.received_ns = None
        self._torque = self._zero.copy()


def timeout_to_ns(seconds: float, name: str = "command_timeout", maximum: float = math.inf) -> int:
    """Convert a timeout in ``(0, maximum]`` seconds to integer nanoseconds; ValueError otherwise."""
    if not (isinstance(seconds, (int, float)) and math.isfinite(seconds) and 0 < seconds <= maximum):
        bound = f" and <= {maximum:g}" if math.isfinite(maximum) else ""
        raise ValueError(f"{name} must be a number of seconds > 0{bound}, got {seconds!r}")
    return int(round(seconds * 1e9))


def command_timeout_ns(seconds: float) -> int:
    """``command_timeout`` in nanoseconds, within ``(0, MAX_COMMAND_TIMEOUT_S]``; ValueError otherwise."""
    return timeout_to_ns(seconds, "command_timeout", MAX_COMMAND_TIMEOUT_S)

"""Reading joint states by name, and their freshness.

:class:`StateReader` maps a ``sensor_msgs/JointState``'s (names, position, velocity) onto the
structure's joint order, in any order and with extra joints ignored, and refuses missing joints,
wrong lengths and non-finite values with a message naming them; :class:`Freshness` says when the
stream went stale. (The loop's timing is :class:`grasp_common.loop_timing.LoopTiming`.) Pure
module: numpy only.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


class StateError(ValueError):
    """A joint state that cannot be used; the message says why."""


class StateReader:
    """Reorders joint-state arrays into a fixed joint order.

    Parameters
    ----------
    joint_names : sequence of str
        The order of the returned arrays.
    """

    def __init__(self, joint_names: Sequence[str]) -> None:
        self.joint_names = tuple(joint_names)
        self._cache_key: tuple[str, ...] | None = None
        self._cache_idx: NDArray[np.intp] | None = None

    def _indices(self, names: Sequence[str]) -> NDArray[np.intp]:
        key = tuple(names)
        if key != self._cache_key:
            where = {}
            for i, n in enumerate(key):
                if n in where:
                    raise StateError(f"joint state names {n} more than once")
                where[n] = i
            missing = [n for n in self.joint_names if n not in where]
            if missing:
                raise StateError(f"joint state lacks {', '.join(missing)}")
            self._cache_idx = np.array([where[n] for n in self.joint_names], dtype=np.intp)
            self._cache_key = key
        assert self._cache_idx is not None
        return self._cache_idx

    def read(self, names: Sequence[str], position: ArrayLike, velocity: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Positions and velocities in the reader's order.

        Raises
        ------
        StateError
            Missing or repeated joints, lengths that differ from the names, non-finite values.
        """
        pos = np.asarray(position, dtype=float).reshape(-1)
        vel = np.asarray(velocity, dtype=float).reshape(-1)
        if pos.size != len(names):
            raise StateError(f"joint state has {len(names)} names but {pos.size} positions")
        if vel.size != len(names):
            raise StateError(f"joint state has {len(names)} names but {vel.size} velocities")
        idx = self._indices(names)
        q, qd = pos[idx], vel[idx]
        bad = ~(np.isfinite(q) & np.isfinite(qd))
        if np.any(bad):
            raise StateError("joint state is not finite (NaN or inf) for "
                             + ", ".join(self.joint_names[i] for i in np.flatnonzero(bad)))
        return q, qd

    def efforts(self, names: Sequence[str], effort: ArrayLike) -> FloatArray | None:
        """The applied efforts in the reader's order, or None when the state carries none (or not one
        finite value per name: efforts are optional in a hand state). Call after :meth:`read`."""
        eff = np.asarray(effort, dtype=float).reshape(-1)
        if eff.size != len(names) or not np.all(np.isfinite(eff)):
            return None
        return eff[self._indices(names)]


class Freshness:
    """Whether the joint-state stream is alive: it arrives, and its stamps advance.

    A stream is stale when no valid state arrived for ``timeout`` (the hardware or the backend
    stopped), when its stamp has not advanced for ``timeout`` (a frozen stream repeating one
    message), or, when a clock comparable with the stamps is given (sim time), when the newest stamp
    lags that clock by more than ``timeout`` (a delayed stream). Arrival times are any monotonic
    clock in ns; stamps and the clock are ns.

    Parameters
    ----------
    timeout_ns : int
        Staleness threshold (ns), > 0.
    """

    def __init__(self, timeout_ns: int) -> None:
        if timeout_ns <= 0:
            raise ValueError(f"state timeout must be > 0, got {timeout_ns} ns")
        self.timeout_ns = int(timeout_ns)
        self.stamp_ns: int | None = None
        self.received_ns: int | None = None
        self.advanced_ns: int | None = None

    def received(self, stamp_ns: int, now_ns: int) -> bool:
        """Record a valid state; return True when its stamp went backwards (a restarted clock)."""
        back = self.stamp_ns is not None and stamp_ns < self.stamp_ns
        if self.stamp_ns is None or stamp_ns != self.stamp_ns:
            self.advanced_ns = now_ns
        self.stamp_ns = int(stamp_ns)
        self.received_ns = int(now_ns)
        return back

    def age_s(self, now_ns: int) -> float:
        """Seconds since the last valid state arrived (inf before the first)."""
        return math.inf if self.received_ns is None else (now_ns - self.received_ns) / 1e9

    def problem(self, now_ns: int, clock_ns: int | None = None) -> str | None:
        """Why the stream is stale at ``now_ns``, or None (also None before the first state).

        A state that arrived at time 0 came before a simulated clock started (a node on sim time
        reads 0 until its first ``/clock``): it counts as arrived when the clock started, the first
        ``now_ns`` after it, not as tens of seconds old once ``/clock`` jumps to the backend's time.
        """
        if self.received_ns is None or self.advanced_ns is None or self.stamp_ns is None:
            return None
        if self.received_ns == 0 and now_ns > 0:
            self.received_ns = self.advanced_ns = int(now_ns)
        t = self.timeout_ns / 1e9
        age = now_ns - self.received_ns
        if age > self.timeout_ns:
            return f"no joint state for {age / 1e9:.3f} s (state_timeout {t:g} s)"
        frozen = now_ns - self.advanced_ns
        if frozen > self.timeout_ns:
            return (f"joint state stamp frozen at {self.stamp_ns / 1e9:.3f} s for {frozen / 1e9:.3f} s "
                    f"(state_timeout {t:g} s)")
        if clock_ns is not None and clock_ns - self.stamp_ns > self.timeout_ns:
            return (f"joint state stamped {self.stamp_ns / 1e9:.3f} s lags the clock {clock_ns / 1e9:.3f} s "
                    f"by more than state_timeout {t:g} s")
        return None

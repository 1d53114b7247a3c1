"""The safety supervisor both drivers share: a wall-clock watchdog on the state stream and stamp checks.

:class:`SafetySupervisor` is fed every joint state the driver receives (:meth:`~SafetySupervisor.state`)
and polled by a wall-clock timer (:meth:`~SafetySupervisor.check`). It says when the driver must
command zero torque and abort its goal:

- **silence** (the watchdog): no state message at all for ``timeout`` of *wall* time, at two checks
  in a row (after a stall of the driver's own process its first check runs before the queued states
  are taken: that alone is not a silent stream). It runs in every clock mode, so a killed or frozen
  backend is caught when sim time stops too. The timeout is ``state_timeout`` when the driver runs on
  its timer (hardware, real time) and ``lockstep_state_timeout`` in lockstep (trigger ``state``),
  where a backend legitimately waits for its slowest participant. The fault clears at the next state.
- **malformed stamps**: a stamp going backwards (the last accepted state's stamp is later); a stamp
  ahead of the driver's clock by more than ``max_stamp_lead``, when the driver passes a clock (the
  system clock: not with sim time, whose ``/clock`` comes on another topic than the states, in an
  order that after a stall of the driver is arbitrary: states 0.6 s ahead of it were seen); or a
  stamp that jumps forward: its offset from the wall time it arrived at (``stamp - arrival``)
  exceeds the largest offset of the states accepted in the last ``stamp_window`` of wall time by
  more than ``max_stamp_jump`` in lockstep, ``max_stamp_lead`` on a timer. A state's offset exceeds
  that only when its stamp advanced faster than wall time since the least-delayed recent state. In
  lockstep, where sim time advances one state period per state, a healthy stream gains at most one
  state period per state (10 x less than ``max_stamp_jump``), whatever the speed of the run; on a
  timer (a bridge or a real-time backend) delays and bursts only lower the offset, but the end of
  a delay raises it by as much (the least-delayed state of the last second may still be 50 ms
  late on a loaded machine): hence the larger bound there. (On a timer a stamp never sets a
  trajectory's time; in lockstep it does.)
  When no state was accepted in the last ``stamp_window`` (a lockstep backend may wait longer than
  that for a participant without the watchdog tripping, or the driver's own process stalled), the
  reference is the last accepted state: on a timer its offset (a pause lowers a genuine stream's
  offset, so a forged stamp after a pause is still a jump); in lockstep its stamp, which a genuine
  stream continues by one state period however long the pause (the backend waited), so that a
  driver whose process stalled for D s takes no stamp up to D s ahead. A stream
  that did jump forward (its source kept running while it was silent, or its clock was set ahead)
  starts a new time base in two ways only: at once after the watchdog tripped on it (its goal was
  aborted then), or once its states have agreed with one another, each within the jump bound of
  the one before, for ``stamp_window`` of wall time, every one of them malformed until then (so a
  forged state between genuine ones never founds a time base).
  A malformed state is never used; the next well-formed one clears the fault. A backwards state is
  no reference either: a state that continues the stream accepted before it is checked as if the
  backwards one had not come (so a forged past stamp opens no way to a forged future one), and a
  restarted clock is accepted from its second state on, when that state continues the backwards
  one (no earlier stamp, offset within the jump bound); it is then a new time base.

All times are integer nanoseconds. Pure module: no rclpy.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

NS = 1_000_000_000

RANGES: dict[str, tuple[float, float]] = {
    "state_timeout": (0.01, 2.0),
    "lockstep_state_timeout": (0.1, 10.0),
    "max_stamp_lead": (0.001, 10.0),
    "max_stamp_jump": (0.001, 1.0),
    "stamp_window": (0.01, 10.0),
}
"""Documented range (s) of each supervisor parameter, inclusive."""


def saturation_run(since_ns: int | None, saturated: bool, t_ns: int, max_time_s: float) -> tuple[int | None, float | None]:
    """Track a run of saturated control cycles (``max_saturation_time`` of both drivers).

    Returns the run's new start (None when not saturated) and, once the run has lasted longer than
    ``max_time_s``, its length in s (else None).
    """
    if not saturated:
        return None, None
    if since_ns is None:
        return t_ns, None
    if t_ns - since_ns > round(max_time_s * NS):
        return since_ns, (t_ns - since_ns) / NS
    return since_ns, None


def check_range(name: str, value: Any, ranges: Mapping[str, tuple[float, float]] = RANGES) -> float:
    """``value`` as a float when it is a finite number in ``ranges[name]``; ValueError saying why otherwise."""
    lo, hi = ranges[name]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or not lo <= value <= hi:
        raise ValueError(f"parameter '{name}' must be a number of seconds in [{lo:g}, {hi:g}], got {value!r}")
    return float(value)


@dataclass(frozen=True)
class SafetyLimits:
    """Thresholds of the supervisor (s), each within :data:`RANGES`.

    Attributes
    ----------
    state_timeout : float
        Wall time without any state before the watchdog trips (timer trigger).
    lockstep_state_timeout : float
        The same in lockstep (trigger ``state``).
    max_stamp_lead : float
        Largest lead of a stamp over the driver's system clock, and on a timer the largest advance
        of a stamp beyond the wall time elapsed (see the module docstring).
    max_stamp_jump : float
        In lockstep, the largest advance of a stamp beyond the wall time elapsed.
    stamp_window : float
        Wall time over which the stamps' offsets are compared.
    """

    state_timeout: float
    lockstep_state_timeout: float
    max_stamp_lead: float
    max_stamp_jump: float
    stamp_window: float

    def __post_init__(self) -> None:
        for name in RANGES:
            check_range(name, getattr(self, name))

    @classmethod
    def from_params(cls, params: Mapping[str, Any]) -> SafetyLimits:
        """From a driver's parameters (the keys of :data:`RANGES`)."""
        return cls(**{name: check_range(name, params[name]) for name in RANGES})


class SafetySupervisor:
    """Watchdog and stamp checks of one joint-state stream; see the module docstring.

    Parameters
    ----------
    limits : SafetyLimits
        Thresholds.
    lockstep : bool
        Whether the driver runs in lockstep (its watchdog then uses ``lockstep_state_timeout``).
    """

    def __init__(self, limits: SafetyLimits, lockstep: bool) -> None:
        self.lockstep = bool(lockstep)
        self.limits = limits
        self._arrived_ns: int | None = None        # wall time of the last state message
        self._stamp_ns: int | None = None          # stamp of the last accepted state
        self._restart: tuple[int, int] | None = None   # (stamp, offset) of the last backwards state
        self._over = 0                             # consecutive checks that found the stream silent
        self._offsets: deque[tuple[int, int]] = deque()   # (arrival, stamp - arrival), decreasing offsets
        self._last_offset: int | None = None       # offset of the last accepted state
        self._rebase: tuple[int, int] | None = None   # (first arrival, last offset) of states that jumped together
        self.silence: str | None = None
        """The watchdog's current fault, or None."""
        self.trips = 0
        """Watchdog trips since creation."""
        self.malformed = 0
        """Malformed stamps since creation."""

    @property
    def limits(self) -> SafetyLimits:
        """The thresholds (assignable at run time)."""
        return self._limits

    @limits.setter
    def limits(self, limits: SafetyLimits) -> None:
        self._limits = limits
        self.timeout_ns = round((limits.lockstep_state_timeout if self.lockstep else limits.state_timeout) * NS)
        self._lead_ns = round(limits.max_stamp_lead * NS)
        self._jump_ns = round(limits.max_stamp_jump * NS)
        self._window_ns = round(limits.stamp_window * NS)

    @property
    def timeout_name(self) -> str:
        """The name of the parameter the watchdog applies."""
        return "lockstep_state_timeout" if self.lockstep else "state_timeout"

    def age_s(self, wall_ns: int) -> float:
        """Wall seconds since the last state message (inf before the first)."""
        return math.inf if self._arrived_ns is None else (int(wall_ns) - self._arrived_ns) / NS

    def state(self, stamp_ns: int, wall_ns: int, clock_ns: int | None = None) -> str | None:
        """Account for a state message; return why its stamp is malformed, or None.

        Parameters
        ----------
        stamp_ns : int
            The state's ``header.stamp``.
        wall_ns : int
            Its arrival on a monotonic wall clock.
        clock_ns : int, optional
            The driver's system clock, comparable with the stamps; None on sim time (no lead check).
        """
        stamp, wall = int(stamp_ns), int(wall_ns)
        previous = self._stamp_ns
        tripped = self.silence is not None
        self._arrived_ns = wall
        self._over = 0
        self.silence = None
        problem: str | None = None
        offset = stamp - wall
        window = self._offsets
        while window and window[0][0] < wall - self._window_ns:
            window.popleft()
        # how far the stamp ran ahead of its reference (None: no reference, a new time base)
        if window:
            over: int | None = offset - window[0][1]
        elif tripped or previous is None or self._last_offset is None:
            over = None
        elif self.lockstep:     # after a pause: one state period ahead of the last state, whatever the wall time
            over = stamp - previous
        else:
            over = offset - self._last_offset
        bound_ns = self._jump_ns if self.lockstep else self._lead_ns
        restart, self._restart = self._restart, None
        if previous is not None and stamp < previous:
            if restart is not None and stamp >= restart[0] and offset - restart[1] <= bound_ns:
                window.clear()              # the second state of a restarted clock: a new time base
                over = None
            else:
                self._restart = (stamp, offset)
                return self._malformed(
                    f"joint state stamp went backwards: {stamp / NS:.6f} s after {previous / NS:.6f} s "
                    "(a restarted clock is accepted from its next state)")
        if clock_ns is not None and stamp - int(clock_ns) > self._lead_ns:
            problem = (f"joint state stamped {stamp / NS:.6f} s, {(stamp - int(clock_ns)) / NS:.6f} s ahead of the "
                       f"driver's clock (max_stamp_lead {self._limits.max_stamp_lead:g} s)")
        elif over is not None and over > bound_ns and not self._rebased(wall, offset, bound_ns):
            bound = (f"max_stamp_jump {self._limits.max_stamp_jump:g} s" if self.lockstep
                     else f"max_stamp_lead {self._limits.max_stamp_lead:g} s")
            since = ("the wall time elapsed" if window or not self.lockstep else
                     f"the last accepted state, none in the last stamp_window {self._limits.stamp_window:g} s")
            problem = f"joint state stamp {stamp / NS:.6f} s jumped {over / NS:.6f} s ahead of {since} ({bound})"
            return self._malformed(problem)
        self._rebase = None
        if problem is not None:
            return self._malformed(problem)
        while window and window[-1][1] <= offset:
            window.pop()
        window.append((wall, offset))
        self._last_offset = offset
        self._stamp_ns = stamp
        return None

    def _malformed(self, problem: str) -> str:
        self.malformed += 1
        return problem

    def _rebased(self, wall: int, offset: int, bound_ns: int) -> bool:
        """Account for a state that jumped; whether it completes a new time base (see the module docstring)."""
        run = self._rebase
        if run is None or offset - run[1] > bound_ns:
            self._rebase = (wall, offset)
            return False
        if wall - run[0] < self._window_ns:
            self._rebase = (run[0], offset)
            return False
        self._offsets.clear()
        return True

    def check(self, wall_ns: int) -> str | None:
        """The watchdog, called periodically on wall time: the silence fault, or None.

        Silent means no state for the timeout at two checks in a row; before the first state the
        stream is not watched (the driver is waiting for it, at zero torque).
        """
        if self._arrived_ns is None:
            return None
        age = int(wall_ns) - self._arrived_ns
        if age <= self.timeout_ns:
            self._over = 0
            return None
        self._over += 1
        if self._over >= 2:
            if self.silence is None:
                self.trips += 1
            self.silence = (f"joint states stale: no joint state for {age / NS:.3f} s of wall time "
                            f"({self.timeout_name} {self.timeout_ns / NS:g} s)")
        return self.silence

"""Clock bookkeeping of the backend: the lockstep gate and real-time pacing (no rclpy).

Lockstep protocol (docs/conventions.md, "Time and lockstep"):

1. The backend publishes the states of time t (each stream's message stamped with the
   simulated time of its content) and ``/clock`` = t.
2. :class:`LockstepGate` then waits, for every stream in ``lockstep_wait_for`` that published a
   state in this cycle, for the next command on that stream's command topic whose
   ``header.stamp`` is >= the published state's stamp. Drivers stamp each command with the stamp
   of the state it was computed from, so such a command *is* the answer to that state.
3. When every awaited stream has answered, the backend integrates ``physics_rate / state_rate``
   steps with exactly those answers' torques and publishes the next states.

Sim time never advances without every participant's answer, and each step's torques are a
function of the published states only, so a run is bit-identical whatever the machine's load.
A stream that published nothing in a cycle (its state is dropped by fault injection) is not
awaited; a cycle in which nothing is awaited is paced by a wall timer at ``state_rate``.
"""

from __future__ import annotations

from collections.abc import Iterable


class LockstepGate:
    """Which command streams the backend still waits for in the current lockstep cycle.

    Parameters
    ----------
    wait_for : names of the streams that take part in lockstep (e.g. ``arm``, ``hand``)
    """

    def __init__(self, wait_for: Iterable[str]) -> None:
        self.wait_for = tuple(dict.fromkeys(wait_for))
        self._required: dict[str, int] = {}
        self._answered: set[str] = set()

    def begin(self, published: dict[str, int | None]) -> None:
        """Start a cycle: ``published`` maps a stream to the stamp (ns) of the state it just sent, or None."""
        self._required = {s: st for s, st in published.items() if s in self.wait_for and st is not None}
        self._answered = set()

    def required_stamp(self, stream: str) -> int | None:
        """The minimum command stamp that answers this cycle on ``stream`` (None: not awaited)."""
        return self._required.get(stream)

    def answer(self, stream: str, stamp_ns: int) -> bool:
        """Record a command on ``stream``; return whether it answers the current cycle."""
        req = self._required.get(stream)
        if req is None or stamp_ns < req:
            return False
        self._answered.add(stream)
        return True

    @property
    def awaited(self) -> bool:
        """Whether this cycle waits for anybody at all."""
        return bool(self._required)

    @property
    def ready(self) -> bool:
        """Every awaited stream has answered."""
        return self._answered.issuperset(self._required)

    @property
    def pending(self) -> list[str]:
        """Streams not yet answered, in ``wait_for`` order."""
        return [s for s in self.wait_for if s in self._required and s not in self._answered]


class RealtimePacer:
    """How many physics steps are due to keep simulated time on the wall clock.

    Parameters
    ----------
    step_ns : physics step (ns)
    max_catchup_steps : at most this many steps per call; when further behind, the pacer drops
        the backlog (simulated time slips behind wall time) and reports it
    """

    def __init__(self, step_ns: int, max_catchup_steps: int) -> None:
        if step_ns <= 0 or max_catchup_steps <= 0:
            raise ValueError("step_ns and max_catchup_steps must be positive")
        self.step_ns = int(step_ns)
        self.max_catchup = int(max_catchup_steps)
        self._wall0: int | None = None
        self._steps0 = 0
        self.slipped_ns = 0

    def start(self, wall_ns: int, steps: int) -> None:
        """Anchor simulated step ``steps`` to wall time ``wall_ns``."""
        self._wall0 = int(wall_ns)
        self._steps0 = int(steps)

    def due(self, wall_ns: int, steps: int) -> tuple[int, bool]:
        """Steps to integrate now, and whether the backlog exceeded ``max_catchup_steps`` (slip)."""
        if self._wall0 is None:
            self.start(wall_ns, steps)
            return 0, False
        target = self._steps0 + (int(wall_ns) - self._wall0) // self.step_ns
        n = target - steps
        if n <= self.max_catchup:
            return max(n, 0), False
        # Too far behind: do the allowed steps and re-anchor so that the rest is forgotten.
        self.slipped_ns += (n - self.max_catchup) * self.step_ns
        self.start(wall_ns, steps + self.max_catchup)
        return self.max_catchup, True

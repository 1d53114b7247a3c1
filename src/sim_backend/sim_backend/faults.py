"""Fault injection on a state stream, for testing the drivers' watchdogs (no rclpy).

Per stream (arm, hand), applied in this order to every state the backend would publish:

- ``delay`` (s of simulated time): the stream delivers each state ``delay`` late, keeping its
  measurement stamp (so the receiver sees stamps lag behind ``/clock``). Until the first delayed
  state is due nothing is delivered; when several are due only the newest is delivered.
- ``noise``: zero-mean Gaussian noise of the given standard deviations added to the delivered
  positions and velocities, from a seeded generator (reproducible, also in lockstep).
- ``freeze``: the stream repeats the last message it delivered before the freeze began,
  unchanged (same stamp, same values), at its usual rate.
- ``drop``: nothing is delivered.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from sim_backend.simulator import JointSnapshot


@dataclass(frozen=True)
class FaultSettings:
    """Fault settings of one stream (all off by default)."""

    drop: bool = False
    freeze: bool = False
    delay_ns: int = 0
    noise_position_std: float = 0.0
    noise_velocity_std: float = 0.0

    def __post_init__(self) -> None:
        if self.delay_ns < 0:
            raise ValueError(f"fault delay must be >= 0, got {self.delay_ns} ns")
        for name in ("noise_position_std", "noise_velocity_std"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"fault {name} must be a finite number >= 0, got {v}")


class FaultInjector:
    """Applies :class:`FaultSettings` to one stream of :class:`JointSnapshot`.

    Parameters
    ----------
    settings : FaultSettings
    seed : seed of the noise generator
    """

    def __init__(self, settings: FaultSettings | None = None, seed: int = 0) -> None:
        self.settings = settings or FaultSettings()
        self._rng = np.random.default_rng(seed)
        self._queue: deque[JointSnapshot] = deque()
        self._frozen: JointSnapshot | None = None
        self._last: JointSnapshot | None = None
        self._active = self.active

    def configure(self, settings: FaultSettings) -> None:
        """Change the settings at run time (a freeze starts from the last delivered message)."""
        if not settings.freeze:
            self._frozen = None
        elif self._frozen is None:
            self._frozen = self._last
        self.settings = settings
        self._active = self.active

    @property
    def active(self) -> bool:
        """Whether any fault is on."""
        s = self.settings
        return s.drop or s.freeze or s.delay_ns > 0 or s.noise_position_std > 0.0 or s.noise_velocity_std > 0.0

    def process(self, sample: JointSnapshot) -> JointSnapshot | None:
        """The message to deliver now for the true state ``sample`` (None: deliver nothing)."""
        s = self.settings
        if not self._active:
            self._last = sample
            return sample
        out: JointSnapshot | None = sample
        if s.delay_ns > 0 or self._queue:
            self._queue.append(sample)
            horizon = sample.stamp_ns - s.delay_ns
            out = None
            while self._queue and self._queue[0].stamp_ns <= horizon:
                out = self._queue.popleft()
        if out is not None and (s.noise_position_std > 0.0 or s.noise_velocity_std > 0.0):
            n = len(out.position)
            pos = np.asarray(out.position) + self._rng.normal(0.0, 1.0, n) * s.noise_position_std
            vel = np.asarray(out.velocity) + self._rng.normal(0.0, 1.0, n) * s.noise_velocity_std
            out = JointSnapshot(out.stamp_ns, tuple(pos.tolist()), tuple(vel.tolist()), out.effort)
        if s.freeze:
            if self._frozen is None:
                self._frozen = out if out is not None else self._last
            out = self._frozen
        if s.drop:
            return None
        if out is not None:
            self._last = out
        return out

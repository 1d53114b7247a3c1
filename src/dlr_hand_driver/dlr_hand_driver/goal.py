"""Goal validation: names, finiteness, the fixed thumb, the DIP-PIP coupling, joint limits, clamping.

A goal names some joints with target angles; joints it does not name keep their current target.
Rules, in this order (every violation is collected, and the message names each joint):

1. names and positions have the same length, no name twice, every name a joint of the hand;
2. every target is a finite number;
3. a finger held in a fixed posture (the thumb) may be named only with its posture's angles
   (within ``fixed_tolerance``); it is always commanded to that posture;
4. a coupled joint (DIP) may be named only with its leader's (PIP's) target, within
   ``coupling_tolerance``; otherwise the goal is *unreachable by the coupling* (the hand cannot
   do it) and is refused, never silently changed. An unnamed DIP follows its PIP;
5. a target outside its joint's limits (by more than ``limit_tolerance``) is refused with the
   joint's name and the limit, unless clamping is asked for: then it is clamped to the limit and
   the joint is listed in :attr:`JointGoal.clamped`.

Pure module: numpy only.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dlr_hand_driver.structure import HandStructure

FloatArray = NDArray[np.float64]


class GoalError(ValueError):
    """A goal that cannot be executed; the message says why, naming the joints."""


@dataclass(frozen=True)
class GoalTolerances:
    """Tolerances of goal validation (rad).

    Attributes
    ----------
    coupling : float
        Largest accepted difference between a DIP target and its PIP target.
    fixed : float
        Largest accepted difference between a named thumb joint and its fixed posture.
    limit : float
        Targets this far past a limit still count as inside (rounding of the planner's output).
    """

    coupling: float
    fixed: float
    limit: float

    def __post_init__(self) -> None:
        for name in ("coupling", "fixed", "limit"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"goal tolerance {name} must be a finite number >= 0, got {v}")


@dataclass(frozen=True)
class JointGoal:
    """A validated joint-space goal.

    Attributes
    ----------
    target : ndarray
        Target angle per joint of the structure (rad), coupled joints equal to their leaders.
    duration : float
        Trajectory duration (s), > 0.
    named : tuple of str
        The joints the request named.
    clamped : tuple of str
        Named joints whose target was clamped to its limits.
    """

    target: FloatArray
    duration: float
    named: tuple[str, ...] = ()
    clamped: tuple[str, ...] = ()


def _deg(x: float) -> str:
    return f"{math.degrees(x):.2f} deg"


def resolve_duration(duration: float, default: float) -> float:
    """The trajectory duration to use: ``duration``, or ``default`` when it is 0.

    Raises
    ------
    GoalError
        When the duration is negative, NaN or infinite.
    """
    d = float(duration)
    if d == 0.0:
        d = float(default)
    if not (math.isfinite(d) and d > 0.0):
        raise GoalError(f"duration must be a positive number of seconds (or 0 for the default), got {duration}")
    return d


def resolve_target(structure: HandStructure, names: Sequence[str], positions: ArrayLike,
                   current_target: ArrayLike, *, clamp: bool,
                   tolerances: GoalTolerances) -> tuple[FloatArray, tuple[str, ...]]:
    """Merge a partial target into the current one and check it against the hand.

    Parameters
    ----------
    structure : HandStructure
        The hand.
    names : sequence of str
        Joints the request names.
    positions : array_like
        Their target angles (rad).
    current_target : array_like
        The current target of every joint (rad), kept for unnamed joints.
    clamp : bool
        Clamp out-of-limit targets instead of refusing them.
    tolerances : GoalTolerances
        Validation tolerances.

    Returns
    -------
    target : ndarray
        The full target (rad), fixed fingers at their posture, coupled joints equal to their leaders.
    clamped : tuple of str
        Named joints whose target was clamped.

    Raises
    ------
    GoalError
        Listing every violation.
    """
    names = [str(n) for n in names]
    pos = np.asarray(positions, dtype=float).reshape(-1)
    current = np.asarray(current_target, dtype=float).reshape(-1)
    if current.size != structure.size:
        raise GoalError(f"internal: current target has {current.size} values, the hand {structure.size} joints")
    if pos.size != len(names):
        raise GoalError(f"target: {len(names)} joint names but {pos.size} positions")
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise GoalError(f"target names joints more than once: {', '.join(dup)}")
    unknown = [n for n in names if not structure.has(n)]
    if unknown:
        raise GoalError(f"target names unknown joints: {', '.join(unknown)} "
                        f"(expected {{{','.join(structure.fingers)}}}_{{abd,mcp,pip,dip}})")
    bad = [n for n, v in zip(names, pos, strict=True) if not math.isfinite(v)]
    if bad:
        raise GoalError(f"target is not a finite number for: {', '.join(bad)}")
    requested = dict(zip(names, (float(v) for v in pos), strict=True))

    errors: list[str] = []
    # 3. fixed fingers
    for n, v in requested.items():
        if n in structure.fixed_posture:
            p = structure.fixed_posture[n]
            if abs(v - p) > tolerances.fixed:
                errors.append(f"{n}: target {_deg(v)} differs from the fixed posture {_deg(p)} "
                              f"({structure.finger_of(n)} is held in its fixed opposition)")
    # 4. coupling
    for n, v in requested.items():
        leader = structure.leader(n)
        if leader == n or n in structure.fixed_posture:
            continue
        lv = requested.get(leader, float(current[structure.index(leader)]))
        if abs(v - lv) > tolerances.coupling:
            src = "target" if leader in requested else "current target"
            errors.append(f"{n}: target {_deg(v)} differs from {leader}'s {src} {_deg(lv)}: "
                          f"unreachable by the coupling ({n} follows {leader} 1:1)")
    # 5. limits
    clamped: list[str] = []
    out_of_limits: list[str] = []
    for n, v in requested.items():
        if n in structure.fixed_posture:
            continue
        i = structure.index(n)
        lo, hi = float(structure.lower[i]), float(structure.upper[i])
        if v < lo - tolerances.limit or v > hi + tolerances.limit:
            side = f"lower limit {_deg(lo)}" if v < lo else f"upper limit {_deg(hi)}"
            if clamp:
                requested[n] = min(max(v, lo), hi)
                clamped.append(n)
            else:
                out_of_limits.append(f"{n}: target {_deg(v)} is outside its limits [{_deg(lo)}, {_deg(hi)}] "
                                     f"(past the {side})")
    errors.extend(out_of_limits)
    if errors:
        raise GoalError("; ".join(errors))

    target = current.copy()
    for n, v in requested.items():
        target[structure.index(n)] = v
    fidx, fval = structure.fixed_values()
    target[fidx] = fval
    target = structure.couple(target)
    return target, tuple(clamped)


def make_goal(structure: HandStructure, names: Sequence[str], positions: ArrayLike, current_target: ArrayLike,
              *, duration: float, default_duration: float, clamp: bool,
              tolerances: GoalTolerances) -> JointGoal:
    """Validate a goal request into a :class:`JointGoal` (see :func:`resolve_target`)."""
    d = resolve_duration(duration, default_duration)
    target, clamped = resolve_target(structure, names, positions, current_target, clamp=clamp,
                                     tolerances=tolerances)
    return JointGoal(target=target, duration=d, named=tuple(str(n) for n in names), clamped=clamped)

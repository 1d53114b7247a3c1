"""Run-time parameter changes of a node: each one either takes effect (validated and bounded) or is refused.

A node lists the parameters it can change while running, each with a validator (a function that
returns the accepted value or raises ValueError saying why); every other parameter is read-only
(declared so, and refused by rclpy with its name), and ``use_sim_time`` is refused with its own
reason: a node's clock cannot change under its control loop. :func:`check_changes` validates a
set of changes as a whole. Pure module: no rclpy.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any

Validator = Callable[[Any], Any]

FIXED_CLOCK = ("use_sim_time cannot change at run time: the control loop's clock and watchdogs are "
               "chosen at start-up (restart the node with the value)")


def number_in(lo: float, hi: float, unit: str, *, lo_open: bool = False) -> Validator:
    """A validator of a finite number in ``[lo, hi]`` (``(lo, hi]`` with ``lo_open``), returned as float."""
    def check(value: Any) -> float:
        ok = (not isinstance(value, bool) and isinstance(value, (int, float)) and math.isfinite(value)
              and (value > lo if lo_open else value >= lo) and value <= hi)
        if not ok:
            raise ValueError(f"must be a finite number in {'(' if lo_open else '['}{lo:g}, {hi:g}] {unit}, "
                             f"got {value!r}")
        return float(value)
    return check


def check_changes(changes: Mapping[str, Any], validators: Mapping[str, Validator],
                  joint: Callable[[dict[str, Any]], None] | None = None) -> tuple[dict[str, Any], str | None]:
    """Validate a set of run-time changes; return (accepted values, None) or ({}, the reason).

    Parameters
    ----------
    changes : mapping
        Parameter name -> new value.
    validators : mapping
        The parameters that may change at run time, each with its validator.
    joint : callable, optional
        Checks the accepted values together (raises ValueError), e.g. a limit against another one.
    """
    accepted: dict[str, Any] = {}
    for name, value in changes.items():
        if name == "use_sim_time":
            return {}, FIXED_CLOCK
        check = validators.get(name)
        if check is None:
            return {}, f"parameter '{name}' is read-only: it takes effect at start-up only (restart the node)"
        try:
            accepted[name] = check(value)
        except ValueError as exc:
            return {}, f"parameter '{name}' {exc}"
    if joint is not None:
        try:
            joint(accepted)
        except ValueError as exc:
            return {}, str(exc)
    return accepted, None

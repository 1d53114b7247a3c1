"""The trial's ``hold`` phase: would the grasp hold the object? (no rclpy: messages only)

After a successful grasp in simulation the executive runs the backend's hold test
(:mod:`sim_backend.hold`, in simulated time, with the drivers still in the loop and holding):

1. the backend's ``hold.*`` parameters are set from the trial's ``hold_time``, ``pull_rate``,
   ``pull_max`` and ``slip_threshold`` (trial.yaml);
2. ``/sim_backend/hold_test`` (std_srvs/Trigger) starts it; an engine whose object cannot move (the
   builtin engine) answers "not available", which the report says (not a failure);
3. the result (JSON on ``/sim_backend/hold_result``) is recorded as the trial's ``hold`` event,
   from which :func:`hold_section` makes the report's ``hold`` section and
   :func:`hold_markdown` its Markdown.

The phase fails when the backend stops the simulation during it (its reason).
"""

from __future__ import annotations

import json
import math
from collections.abc import Awaitable, Callable
from typing import Any

from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue

HOLD_KEYS = ("hold_time", "pull_rate", "pull_max", "slip_threshold")
"""The trial's hold parameters, forwarded to the backend's ``hold.*`` of the same names."""


def hold_parameters(p: dict[str, Any]) -> list[Parameter]:
    """The backend's ``hold.*`` parameter messages for the trial's settings ``p``.

    Raises
    ------
    ValueError
        For a value that is not a finite number > 0 (named).
    """
    out = []
    for key in HOLD_KEYS:
        v = p[f"hold.{key}"]
        if not (isinstance(v, (int, float)) and math.isfinite(float(v)) and float(v) > 0.0):
            raise ValueError(f"hold.{key} must be a finite number > 0, got {v!r}")
        out.append(Parameter(name=f"hold.{key}",
                             value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=float(v))))
    return out


def sim_duration(p: dict[str, Any]) -> float:
    """An upper bound of the hold test's simulated duration (s): gravity, then six full ramps."""
    return float(p["hold.hold_time"]) + 6.0 * float(p["hold.pull_max"]) / float(p["hold.pull_rate"])


async def run_hold(p: dict[str, Any], set_parameters: Callable[[list[Parameter]], Awaitable[tuple[bool, str]]],
                   trigger: Callable[[], Awaitable[tuple[bool, str]]],
                   result_of: Callable[[int], Awaitable[dict[str, Any]]]) -> dict[str, Any]:
    """Run the hold test through the given calls; return the backend's result (or why it is not available).

    Parameters
    ----------
    p : the executive's parameters (``hold.*``)
    set_parameters : sets the backend's parameters; returns (success, reason)
    trigger : starts the test; returns (success, the test's id or why not)
    result_of : waits for the result of the test with that id
    """
    ok, reason = await set_parameters(hold_parameters(p))
    if not ok:
        return {"available": False, "error": f"the backend refused the hold parameters: {reason}"}
    ok, message = await trigger()
    if not ok:
        return {"available": False, "error": None, "reason": message}
    return await result_of(int(message))


def parse_result(text: str) -> dict[str, Any] | None:
    """The backend's JSON result, or None for a malformed message."""
    try:
        out = json.loads(text)
    except ValueError:
        return None
    return out if isinstance(out, dict) and "id" in out else None


def hold_section(event: dict[str, Any]) -> dict[str, Any]:
    """The report's ``hold`` section from the trial's ``hold`` event (the samples left to the plot)."""
    if not event.get("available"):
        return {"available": False, "reason": event.get("reason") or event.get("error") or "not run"}
    gravity = event.get("gravity", {})
    return {
        "available": True, "engine": event.get("engine"), "held": bool(event.get("held")),
        "drift_mm": 1e3 * float(gravity.get("drift_m", math.nan)),
        "max_drift_mm": 1e3 * float(gravity.get("max_drift_m", math.nan)),
        "hold_time_s": event.get("hold_time_s"), "pull_rate_n_per_s": event.get("pull_rate_n_per_s"),
        "pull_max_n": event.get("pull_max_n"), "slip_threshold_mm": 1e3 * float(event.get("slip_threshold_m", math.nan)),
        "slip_force_n": {d["direction"]: d["slip_force_n"] for d in event.get("pulls", [])},
        "sim_s": (event.get("ended_s", math.nan) - event.get("started_s", math.nan)),
    }


def hold_markdown(section: dict[str, Any]) -> list[str]:
    """The report.md lines of the hold section."""
    lines = ["## Hold test", ""]
    if not section.get("available"):
        reason = str(section.get("reason") or "not run")
        prefix = "not available: "   # the backend's reasons say it already (sim_backend.hold.unavailable)
        reason = reason[len(prefix):] if reason.lower().startswith(prefix) else reason
        return lines + [f"Not available: {reason}", ""]
    forces = section["slip_force_n"]
    lines += [f"- under gravity alone (table removed, {section['hold_time_s']:g} s): drift "
              f"{section['drift_mm']:.3f} mm relative to the palm (max {section['max_drift_mm']:.3f} mm): "
              + ("**held**" if section["held"] else "**not held**")
              + f" (threshold {section['slip_threshold_mm']:g} mm)",
              f"- pulls on the object's centre from the state after the grasp, ramp {section['pull_rate_n_per_s']:g} N/s "
              f"up to {section['pull_max_n']:g} N; slip force per world direction (N):", "",
              "| " + " | ".join(forces) + " |", "|" + "---|" * len(forces),
              "| " + " | ".join("none" if v is None else f"{v:.1f}" for v in forces.values()) + " |", "",
              f"(\"none\": no slip up to {section['pull_max_n']:g} N; engine {section['engine']}, "
              f"{section['sim_s']:.2f} s of sim time)", ""]
    return lines

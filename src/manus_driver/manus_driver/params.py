"""Which of the arm driver's parameters change at run time, their bounds, and how they map onto the settings.

Every other parameter of ``config/manus_driver.yaml`` is read-only (refused at run time with the
reason; see :mod:`grasp_common.runtime_params`), and so is ``use_sim_time``. Pure module: no rclpy.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from grasp_common.runtime_params import Validator, number_in
from grasp_common.safety import RANGES

RUNTIME: dict[str, Validator] = {
    "kp": number_in(0.0, 5000.0, "N/m", lo_open=True),
    "kd": number_in(0.0, 500.0, "N s/m"),
    "success_tolerance": number_in(0.0, 0.05, "m", lo_open=True),
    "path_tolerance": number_in(0.0, 0.5, "m", lo_open=True),
    "max_saturation_time": number_in(0.0, 10.0, "s", lo_open=True),
    "default_duration": number_in(0.0, 60.0, "s", lo_open=True),
    "default_settle": number_in(0.0, 60.0, "s"),
    "cancel_stop_time": number_in(0.0, 5.0, "s"),
    **{name: number_in(lo, hi, "s") for name, (lo, hi) in RANGES.items()},
}
"""Parameters that take effect at run time, with their documented ranges."""

SETTINGS_FIELDS = {"kp": "kp", "kd": "kd", "success_tolerance": "success_tolerance", "path_tolerance": "path_tolerance",
                   "max_saturation_time": "max_saturation_time", "default_duration": "default_duration",
                   "default_settle": "default_settle", "cancel_stop_time": "stop_time"}
"""Parameter name -> field of :class:`manus_driver.reach.ReachSettings`."""


def settings_changes(accepted: Mapping[str, Any]) -> dict[str, Any]:
    """The ``ReachSettings`` fields to replace for accepted run-time changes."""
    return {SETTINGS_FIELDS[k]: v for k, v in accepted.items() if k in SETTINGS_FIELDS}

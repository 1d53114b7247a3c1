"""Which of the hand driver's parameters change at run time, and their bounds.

Every other parameter of ``config/dlr_hand_driver.yaml`` is read-only (refused at run time with the
reason; see :mod:`grasp_common.runtime_params`), and so is ``use_sim_time``. Torque limits are
bounded by the actuators' (``actuator_torque_limits.<kind>``, read-only). Pure module: no rclpy.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from grasp_common.runtime_params import Validator, number_in
from grasp_common.safety import RANGES

from dlr_hand_driver.structure import ACTUATED_KINDS


def actuator_limits(params: Mapping[str, Any]) -> dict[str, float]:
    """``actuator_torque_limits.<kind>`` per actuated joint kind (N m), each finite and > 0."""
    out = {}
    for kind in ACTUATED_KINDS:
        out[kind] = number_in(0.0, 100.0, "N m", lo_open=True)(params[f"actuator_torque_limits.{kind}"])
    return out


def runtime_validators(limits: Mapping[str, float]) -> dict[str, Validator]:
    """Parameters that take effect at run time, with their documented ranges; ``tau_max`` up to ``limits``."""
    out: dict[str, Validator] = {}
    for kind in ACTUATED_KINDS:
        out[f"gains.{kind}.kp"] = number_in(0.0, 50.0, "N m/rad")
        out[f"gains.{kind}.kd"] = number_in(0.0, 5.0, "N m s/rad")
        out[f"gains.{kind}.tau_max"] = number_in(0.0, limits[kind], "N m (the actuator's limit)")
    out.update({
        "default_duration": number_in(0.0, 60.0, "s", lo_open=True),
        "goal_tolerance": number_in(0.0, 0.2, "rad", lo_open=True),
        "settle_velocity": number_in(0.0, 1.0, "rad/s", lo_open=True),
        "settle_timeout": number_in(0.0, 10.0, "s"),
        "path_tolerance": number_in(0.0, 3.15, "rad", lo_open=True),
        "max_saturation_time": number_in(0.0, 10.0, "s", lo_open=True),
        "stall.velocity": number_in(0.0, 1.0, "rad/s", lo_open=True),
        "stall.error": number_in(0.0, 0.5, "rad", lo_open=True),
        "stall.time": number_in(0.0, 2.0, "s"),
        "stall.release_error": number_in(0.0, 0.5, "rad"),
        "stall.max_cycle_gap": number_in(0.0, 1.0, "s", lo_open=True),
        **{name: number_in(lo, hi, "s") for name, (lo, hi) in RANGES.items()},
    })
    return out


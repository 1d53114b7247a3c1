"""Building the driver's pure objects from its parameters (``config/dlr_hand_driver.yaml``).

The node passes the values :func:`grasp_common.ros.declare_from_yaml` returned; tests and tools can
pass :func:`grasp_common.config.node_parameters` of the same file. Pure module: no rclpy.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from dlr_hand_driver.control import JointGains
from dlr_hand_driver.controller import ControllerParams, GraspController
from dlr_hand_driver.goal import GoalTolerances
from dlr_hand_driver.stall import StallParams
from dlr_hand_driver.structure import ACTUATED_KINDS, HandStructure

PARAMS_FILE = "dlr_hand_driver.yaml"
NODE_NAME = "dlr_hand_driver"


def _get(params: Mapping[str, Any], key: str) -> Any:
    try:
        return params[key]
    except KeyError:
        raise ValueError(f"parameter {key} is missing (see config/{PARAMS_FILE})") from None


def _positive(params: Mapping[str, Any], key: str, *, allow_zero: bool = False) -> float:
    v = float(_get(params, key))
    if not (math.isfinite(v) and (v >= 0.0 if allow_zero else v > 0.0)):
        raise ValueError(f"parameter {key} must be a finite number {'>=' if allow_zero else '>'} 0, got {v}")
    return v


def build_gains(structure: HandStructure, params: Mapping[str, Any]) -> JointGains:
    """Per-joint gains from ``gains.<kind>.{kp,kd,tau_max}`` (0 on coupled, undriven joints)."""
    kp, kd, tmax = (np.zeros(structure.size) for _ in range(3))
    act = structure.actuated
    for i, name in enumerate(structure.joint_names):
        if not act[i]:
            continue
        kind = structure.kind(name)
        if kind not in ACTUATED_KINDS:
            raise ValueError(f"no gains for joint kind {kind!r} of {name}")
        kp[i] = _positive(params, f"gains.{kind}.kp", allow_zero=True)
        kd[i] = _positive(params, f"gains.{kind}.kd", allow_zero=True)
        tmax[i] = _positive(params, f"gains.{kind}.tau_max", allow_zero=True)
    return JointGains(kp, kd, tmax)


def build_tolerances(params: Mapping[str, Any]) -> GoalTolerances:
    """Goal validation tolerances."""
    return GoalTolerances(coupling=_positive(params, "coupling_tolerance", allow_zero=True),
                          fixed=_positive(params, "fixed_tolerance", allow_zero=True),
                          limit=_positive(params, "limit_tolerance", allow_zero=True))


def build_controller_params(params: Mapping[str, Any]) -> ControllerParams:
    """Goal completion criteria and stall thresholds."""
    stall = StallParams(velocity=_positive(params, "stall.velocity"), error=_positive(params, "stall.error"),
                        time=_positive(params, "stall.time", allow_zero=True),
                        release_error=_positive(params, "stall.release_error", allow_zero=True),
                        max_cycle_gap=_positive(params, "stall.max_cycle_gap"))
    return ControllerParams(goal_tolerance=_positive(params, "goal_tolerance", allow_zero=True),
                            settle_velocity=_positive(params, "settle_velocity", allow_zero=True),
                            settle_timeout=_positive(params, "settle_timeout", allow_zero=True), stall=stall,
                            path_tolerance=_positive(params, "path_tolerance"),
                            max_saturation_time=_positive(params, "max_saturation_time"))


def build_controller(structure: HandStructure, params: Mapping[str, Any]) -> GraspController:
    """The controller of the driver with these parameters."""
    return GraspController(structure, build_gains(structure, params), build_controller_params(params))

"""Human-inspired cylindrical grasp planner (Cordella et al.): optimization library, node and grasp-plan CLI.

The library (no rclpy): :func:`plan_grasp` / :func:`plan_batch` (``grasp_planner.planner``), the
exact finger wrapping (``wrapping``), the objective (``objective``), the minimizers
(``optimizer``), the settings read from ``config/planner.yaml`` (``settings``) and the errors
(``errors``). The formulation is the shared design note ``grasp-optimization.md``, which
corrects the paper's garbled equations (its errata list); where the note and the paper differ
this package follows the note.
"""

from grasp_planner.errors import (
    AlphaBoundsError,
    AxisOrientationError,
    FingerSetError,
    InputShapeError,
    InvalidRadiusError,
    NoGraspError,
    NonFiniteInputError,
    PlanningError,
    ZeroAxisError,
)
from grasp_planner.planner import BatchPlan, FingerPlan, GraspPlan, max_radius, object_alpha, plan_batch, plan_grasp
from grasp_planner.settings import PlannerConfig, load_planner_config

__all__ = [
    "AlphaBoundsError",
    "AxisOrientationError",
    "BatchPlan",
    "FingerPlan",
    "FingerSetError",
    "GraspPlan",
    "InputShapeError",
    "InvalidRadiusError",
    "NoGraspError",
    "NonFiniteInputError",
    "PlannerConfig",
    "PlanningError",
    "ZeroAxisError",
    "load_planner_config",
    "max_radius",
    "object_alpha",
    "plan_batch",
    "plan_grasp",
]

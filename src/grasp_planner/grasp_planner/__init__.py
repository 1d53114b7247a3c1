"""Human-inspired cylindrical grasp planner (Cordella et al.): optimization library, node and grasp-plan CLI.

The library (no rclpy): :func:`plan_grasp` / :func:`plan_batch` (``grasp_planner.planner``), the
exact finger wrapping (``wrapping``), the objective (``objective``), the minimizers
(``optimizer``), the settings read from ``config/planner.yaml`` (``settings``) and the errors
(``errors``). The formulation is the shared design note ``grasp-optimization.md``, which
corrects the paper's garbled equations (its errata list); where the note and the paper differ
this package follows the note.
"""

from typing import Any

_ERRORS = ("AlphaBoundsError", "AxisOrientationError", "FingerSetError", "InputShapeError", "InvalidRadiusError",
           "NoGraspError", "NonFiniteInputError", "PlanningError", "ZeroAxisError")
_WHERE = {**{name: "errors" for name in _ERRORS},
          **{name: "planner" for name in ("BatchPlan", "FingerPlan", "GraspPlan", "max_radius", "object_alpha",
                                          "plan_batch", "plan_grasp")},
          "PlannerConfig": "settings", "load_planner_config": "settings"}


def __getattr__(name: str) -> Any:
    """Import the library on first use (PEP 562): a service client (``grasp-plan``) never loads scipy."""
    if name not in _WHERE:
        raise AttributeError(f"module 'grasp_planner' has no attribute {name!r}")
    import importlib

    return getattr(importlib.import_module(f"grasp_planner.{_WHERE[name]}"), name)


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

"""Errors raised by the grasp planner; each message says what was wrong and what is accepted.

All derive from :class:`PlanningError` (a ``ValueError``), so a caller can catch one type.
"""

from __future__ import annotations


class PlanningError(ValueError):
    """Base class: the request cannot be planned (malformed input or no valid grasp)."""


class NonFiniteInputError(PlanningError):
    """An input (centre, axis, radius, alpha bounds) contains NaN or infinity."""


class InputShapeError(PlanningError):
    """An input is not a number / 3-vector, or the batch inputs' lengths do not match."""


class InvalidRadiusError(PlanningError):
    """The radius is <= 0, or too large for the hand's fingers to wrap around the object."""


class ZeroAxisError(PlanningError):
    """The object's axis direction has (near) zero length."""


class AxisOrientationError(PlanningError):
    """The object's axis leaves the palm plane: the hand cannot be placed to wrap it."""


class AlphaBoundsError(PlanningError):
    """Invalid alpha bounds, or (alpha fixed) bounds that exclude the object's alpha."""


class FingerSetError(PlanningError):
    """The set of fingers of the objective is empty or names an unknown or repeated finger."""


class NoGraspError(PlanningError):
    """No configuration satisfies the geometry (and, when enforced, the joint limits)."""

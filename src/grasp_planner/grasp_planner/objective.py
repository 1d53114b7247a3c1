"""The grasp objective ``f(d, alpha)``: joint distances to the object surface, summed over a
configurable set of fingers (design note, "Objective"; erratum 1: distances to the surface).

The paper's stated objective sums over index, middle, ring and little; the set ``{little}``
reproduces the paper's Table I (erratum 11). With ``enforce_limits`` the objective is ``+inf``
wherever any long finger's commanded angle (MCP, PIP, DIP = PIP, abduction 0) leaves its joint
limits, so the minimizers stay inside them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from grasp_common.hand_model import LONG_FINGERS, HandModel
from grasp_common.text import clip, quote
from numpy.typing import ArrayLike, NDArray

from grasp_planner.errors import FingerSetError
from grasp_planner.wrapping import ChainParams, chain_params, objective_terms, objective_terms_with_angles

Array = NDArray[np.float64]


def check_fingers(fingers: tuple[str, ...] | list[str]) -> tuple[str, ...]:
    """Validate a finger set for the objective, returned in canonical order.

    Raises
    ------
    FingerSetError
        Empty, unknown or repeated names.
    """
    names = tuple(str(f) for f in fingers)
    bad = [f for f in names if f not in LONG_FINGERS]
    if bad:
        raise FingerSetError(
            f"unknown finger(s) {clip(', '.join(map(repr, bad)))} in the objective; choose among {', '.join(LONG_FINGERS)}"
        )
    if not names:
        raise FingerSetError(f"the objective needs at least one finger among {', '.join(LONG_FINGERS)}")
    if len(set(names)) != len(names):
        raise FingerSetError(f"repeated finger in the objective's set {quote(list(names))}")
    return tuple(f for f in LONG_FINGERS if f in names)


@dataclass(frozen=True, eq=False)
class Objective:
    """``f(d, alpha; r)`` in metres, vectorized; ``+inf`` where infeasible.

    Parameters
    ----------
    hand : HandModel
    fingers : tuple of str
        Fingers in the sum.
    enforce_limits : bool
        Also make points with a joint outside its limits infeasible.
    limit_tolerance : float
        Slack (rad) on the limits.
    """

    hand: HandModel
    fingers: tuple[str, ...]
    enforce_limits: bool
    limit_tolerance: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "fingers", check_fingers(self.fingers))

    @property
    def params(self) -> ChainParams:
        """Chains evaluated: the summed fingers, or all four when limits are enforced."""
        return chain_params(self.hand, LONG_FINGERS if self.enforce_limits else self.fingers)

    @property
    def weights(self) -> Array:
        """1 for the fingers of :attr:`params` that enter the sum, else 0."""
        return np.array([1.0 if f in self.fingers else 0.0 for f in self.params.names])

    @property
    def lower_bound(self) -> float:
        """``n (t0 + t1 + t2)``: f can never be smaller (every joint keeps its clearance)."""
        t = self.hand.t
        return float(len(self.fingers) * (t[0] + t[1] + t[2]))

    def __call__(self, d: ArrayLike, alpha: ArrayLike, r: ArrayLike) -> Array:
        p = self.params
        if not self.enforce_limits:
            per, ok = objective_terms(p, d, alpha, r)
            return np.where(ok, per.sum(axis=0), np.inf)
        per, ok, mcp, pip = objective_terms_with_angles(p, d, alpha, r)
        ok = ok & within_limits(self.hand.joint_limits, mcp, pip, self.limit_tolerance)
        return np.where(ok, np.tensordot(self.weights, per, axes=1), np.inf)


def within_limits(lim: dict[str, tuple[float, float]], mcp: Array, pip: Array, tol: float) -> NDArray[np.bool_]:
    """True where every finger's MCP, PIP, commanded DIP (= PIP) and abduction (0) is in its limits.

    ``mcp`` and ``pip`` have the fingers on the leading axis, (F,) + S; the result is S.
    """
    ok = (mcp >= lim["mcp"][0] - tol) & (mcp <= lim["mcp"][1] + tol)
    ok &= (pip >= max(lim["pip"][0], lim["dip"][0]) - tol) & (pip <= min(lim["pip"][1], lim["dip"][1]) + tol)
    ok &= lim["abd"][0] - tol <= 0.0 <= lim["abd"][1] + tol
    return np.asarray(np.all(ok, axis=0))

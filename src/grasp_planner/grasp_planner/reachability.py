"""Whether the arm can hold the hand as planned: position (the arm model) and orientation (no rclpy).

The planar MIT-Manus has a shoulder and an elbow only: it carries the hand at one fixed
orientation, the hand model's ``R_WH`` (design note, "Frames"). A plan that rotates the hand
(``alpha`` free: about ``x_H``, by ``alpha_object - alpha``) asks for an orientation the arm cannot
produce, wherever its CMC lies, so it is out of reach. Its margin is then minus the distance by
which the rotation moves the object's centre in the hand, ``|(I - R_WH R^T) (O - CMC)|``: how far
off the grasp would be with the hand held at the arm's orientation.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from grasp_planner.conversions import Reach


def hand_rotation(mount: ArrayLike, held: ArrayLike) -> float:
    """The angle (rad, in [0, pi]) of the rotation taking the orientation ``mount`` to ``held`` (3x3 each)."""
    r = np.asarray(mount, dtype=float).T @ np.asarray(held, dtype=float)
    # atan2 of sine and cosine: accurate near 0 too (acos of the cosine loses half the digits there)
    sin = 0.5 * math.hypot(r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1])
    return math.atan2(sin, (float(np.trace(r)) - 1.0) / 2.0)


def orientation_reach(reach: Reach, mount: ArrayLike, held: ArrayLike, cmc: ArrayLike, center: ArrayLike,
                      tolerance: float) -> Reach:
    """``reach`` (the CMC position's), made unreachable when the hand is held rotated from ``mount``.

    Parameters
    ----------
    reach : the CMC position's reachability (:func:`grasp_planner.conversions.reach_of`)
    mount : (3, 3) the only hand orientation the arm can produce (the hand model's ``R_WH``)
    held : (3, 3) the plan's hand orientation
    cmc, center : (3,) the plan's CMC and the object's centre, world frame, m
    tolerance : largest rotation (rad) still counted as the arm's own orientation (round-off slack)
    """
    angle = hand_rotation(mount, held)
    if angle <= tolerance:
        return reach
    lever = np.asarray(center, dtype=float) - np.asarray(cmc, dtype=float)
    moved = float(np.linalg.norm(lever - np.asarray(mount, dtype=float) @ (np.asarray(held, dtype=float).T @ lever)))
    why = (f"the hand is rotated {math.degrees(angle):.2f} deg from the arm's fixed hand orientation (R_WH); the "
           "planar arm cannot rotate the hand")
    problem = why if reach.problem is None else f"{reach.problem}; {why}"
    return Reach(reachable=False, margin=min(reach.margin, -moved), problem=problem)

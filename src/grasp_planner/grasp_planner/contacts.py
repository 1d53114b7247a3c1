"""What a planned grasp touches: link clearances, contacts with their normals, feasibility, quality.

For either formulation, from the plan's joint points (DIP = PIP as commanded): link k of a finger
is the capsule of radius ``t_k`` around its segment, its clearance is the segment's distance from
the axis minus ``r + t_k`` (negative = overlap). A link within ``tolerance`` of the surface
(``|clearance| <= tolerance``) is a contact, at the point of the surface nearest to the link's
closest point, with the unit normal out of the object; the palm touches the object at its
tangency, the axis point at the reference height moved by ``r`` toward the palm. A plan is
feasible when no link overlaps the object by more than ``tolerance`` and no joint leaves its
limits. All in the world frame of the plan.

Pure numpy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from grasp_common.geometry import segment_axis_distance
from grasp_common.hand_model import LONG_FINGERS, HandModel
from numpy.typing import ArrayLike, NDArray

from grasp_planner.planner import GraspPlan
from grasp_planner.quality import GraspQuality, grasp_quality, torque_scale

Array = NDArray[np.float64]

LINKS: tuple[str, ...] = ("proximal", "middle", "distal")
"""A finger's links, proximal to distal; ``palm`` names the palm's contact (finger and link)."""
PALM = "palm"


@dataclass(frozen=True)
class PlanContact:
    """A contact of a grasp: ``finger`` (``palm`` for the palm), ``link`` (``palm`` for it), the point
    on the object's surface and the unit normal out of the object (world, m), and the clearance."""

    finger: str
    link: str
    point: Array
    normal: Array
    clearance: float


def link_clearances(hand: HandModel, points: ArrayLike, center: ArrayLike, axis: ArrayLike,
                    radius: float) -> tuple[Array, Array]:
    """Clearances (..., 3) of the links of joint points ``points`` (..., 4, 3), and their closest points.

    ``center``, ``axis``: a point of the object's axis and its direction, in the points' frame.
    """
    p = np.asarray(points, dtype=float)
    dist, closest, _ = segment_axis_distance(p[..., :3, :], p[..., 1:, :], np.asarray(center, float),
                                             np.asarray(axis, float))
    return dist - (radius + np.asarray(hand.t[1:4])), closest


def surface_contact(closest: ArrayLike, center: ArrayLike, axis: ArrayLike, radius: float) -> tuple[Array, Array]:
    """The surface point nearest to ``closest`` (..., 3) of a cylinder, and the outward unit normal there."""
    x = np.asarray(closest, dtype=float)
    u = np.asarray(axis, dtype=float)
    u = u / np.linalg.norm(u)
    c = np.asarray(center, dtype=float)
    foot = c + np.sum((x - c) * u, axis=-1, keepdims=True) * u
    n = x - foot
    n = n / np.linalg.norm(n, axis=-1, keepdims=True)
    return foot + radius * n, n


def plan_clearances(hand: HandModel, plan: GraspPlan) -> tuple[Array, Array]:
    """A plan's link clearances (4 fingers, 3 links) and the links' closest points (world)."""
    pts = np.stack([plan.fingers[f].points_world for f in LONG_FINGERS])
    return link_clearances(hand, pts, plan.center_world, plan.axis_world, plan.radius)


def plan_contacts(hand: HandModel, plan: GraspPlan, tolerance: float) -> list[PlanContact]:
    """The palm's contact, then every link within ``tolerance`` of the surface (finger, link order)."""
    clear, closest = plan_clearances(hand, plan)
    x_h = plan.R_WH[:, 0]  # the palm normal, toward the object
    out = [PlanContact(PALM, PALM, plan.center_world - plan.radius * x_h, -x_h.copy(), 0.0)]
    for k, f in enumerate(LONG_FINGERS):
        for j, link in enumerate(LINKS):
            if abs(float(clear[k, j])) <= tolerance:
                point, normal = surface_contact(closest[k, j], plan.center_world, plan.axis_world, plan.radius)
                out.append(PlanContact(f, link, point, normal, float(clear[k, j])))
    return out


def contact_quality(contacts: list[PlanContact], center: ArrayLike, axis: ArrayLike, radius: float, height: float,
                    mu: float, n_edges: int) -> GraspQuality:
    """:func:`grasp_quality` of contacts on a cylinder (torque scale :func:`torque_scale` of r and height)."""
    pts = np.array([c.point for c in contacts]).reshape(-1, 3)
    nrm = np.array([c.normal for c in contacts]).reshape(-1, 3)
    return grasp_quality(pts, nrm, center, axis, mu, torque_scale(radius, height), n_edges)


@dataclass(frozen=True)
class GraspAnalysis:
    """:func:`analyse`'s result: link clearances (4, 3), contacts, feasibility and quality."""

    clearance: Array
    contacts: list[PlanContact]
    feasible: bool
    quality: GraspQuality


def analyse(hand: HandModel, plan: GraspPlan, tolerance: float, height: float, mu: float,
            n_edges: int) -> GraspAnalysis:
    """Everything this module says about a plan; the quality uses the plan's contacts, the object's
    centre and axis, and the torque scale of its radius and ``height`` (0 = unknown)."""
    clear, _ = plan_clearances(hand, plan)
    contacts = plan_contacts(hand, plan, tolerance)
    feasible = bool(np.all(clear >= -tolerance)) and not plan.limit_violations
    quality = contact_quality(contacts, plan.center_world, plan.axis_world, plan.radius, height, mu, n_edges)
    return GraspAnalysis(clear, contacts, feasible, quality)

"""Conversions between ``grasp_interfaces/srv/PlanGrasp`` messages and the planner library.

Shared by the node and by ``grasp-plan --local``, so that both give the same numbers from the same
code: :func:`parse_request` (message -> :class:`PlanRequest`, validated), :func:`plan_response`
(:class:`~grasp_planner.planner.GraspPlan` -> message), :func:`failure_response`, and
:func:`response_to_dict`, the one representation of a response that the CLI prints (as JSON or
as a table).

Object pose convention (architecture note): the PoseStamped's origin lies on the cylinder's axis at
the middle finger's closing height and its z axis is the cylinder's axis. The response's CMC pose is
in the request's frame, stamped with the request's stamp.

Imports message types but not rclpy (no ROS graph needed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Pose, PoseStamped, Quaternion, Vector3
from grasp_common.arm_model import ArmModel
from grasp_common.hand_model import JOINT_NAMES, LONG_FINGERS
from numpy.typing import ArrayLike, NDArray
from sensor_msgs.msg import JointState
from std_msgs.msg import Header

from grasp_interfaces.msg import Contact, FingerGrasp, GraspQuality
from grasp_interfaces.srv import PlanGrasp
from grasp_planner.errors import PlanningError
from grasp_planner.quality import check_mu

if TYPE_CHECKING:  # annotations only: a client converting messages never imports the planner
    from grasp_planner.contacts import GraspAnalysis
    from grasp_planner.planner import GraspPlan

Array = NDArray[np.float64]


class RequestError(PlanningError):
    """A request field the planner library does not see is invalid (frame, orientation, height, names)."""


@dataclass(frozen=True)
class PlanRequest:
    """A validated PlanGrasp request in library terms (SI units, world frame).

    Attributes
    ----------
    center : ndarray, (3,)
        The object's centre (the axis point at the middle finger's closing height).
    orientation_xyzw : ndarray, (4,)
        The object's orientation, normalized.
    axis : ndarray, (3,)
        The cylinder's axis: the z axis of ``orientation_xyzw``.
    radius, height : float
        ``height`` 0 = unknown.
    alpha_mode : str or None
        None = the planner's default.
    fingers : tuple of str or None
        Fingers of the objective; None = the planner's default.
    frame_id : str
        The frame of the request and of the response (the world frame when the request's was empty).
    stamp : builtin_interfaces.msg.Time
    formulation : str or None
        None = the planner's default.
    mu : float or None
        Friction coefficient of the quality; None = the planner's default.
    """

    center: Array
    orientation_xyzw: Array
    axis: Array
    radius: float
    height: float
    alpha_mode: str | None
    fingers: tuple[str, ...] | None
    frame_id: str
    stamp: Time
    formulation: str | None = None
    mu: float | None = None


@dataclass(frozen=True)
class Reach:
    """Whether the arm can bring the hand's CMC to a point.

    Attributes
    ----------
    reachable : bool
    margin : float
        m; >= 0: distance to the nearest limit (workspace edge or CMC height tolerance);
        < 0: out of reach by ``-margin``.
    problem : str or None
        Why it cannot be reached (the arm model's explanation), None when reachable.
    """

    reachable: bool
    margin: float
    problem: str | None


def _finite(values: list[float], what: str) -> None:
    if not all(math.isfinite(v) for v in values):
        raise RequestError(f"{what} must be finite numbers, got {values}")


def parse_request(request: Any, world_frame: str, known_frames: tuple[str, ...],
                  quaternion_tolerance: float) -> PlanRequest:
    """Validate a ``PlanGrasp.Request`` and return it in library terms.

    The library checks the rest (radius, axis in the palm plane, alpha mode and bounds, finger set).

    Parameters
    ----------
    request : PlanGrasp.Request
    world_frame : str
        The planner's world frame; an empty ``frame_id`` means this one.
    known_frames : tuple of str
        Frames accepted (the world frame and its aliases).
    quaternion_tolerance : float
        Largest ``| |q| - 1 |`` accepted.

    Raises
    ------
    RequestError
        Unknown frame, non-finite position, zero or non-unit quaternion, bad height, empty finger name.
    """
    frame = str(request.object_pose.header.frame_id) or world_frame
    if frame not in known_frames:
        raise RequestError(
            f"unknown frame {frame!r} for the object's pose: the planner knows {', '.join(map(repr, known_frames))} "
            "(an empty frame_id means " + repr(world_frame) + ")"
        )
    pos = request.object_pose.pose.position
    center = [float(pos.x), float(pos.y), float(pos.z)]
    _finite(center, "the object's position (object_pose.pose.position)")
    o = request.object_pose.pose.orientation
    q = [float(o.x), float(o.y), float(o.z), float(o.w)]
    _finite(q, "the object's orientation quaternion (x, y, z, w)")
    norm = _norm(q)
    if norm == 0.0:
        raise RequestError("the object's orientation quaternion is zero; give a unit quaternion whose z axis is the "
                           "cylinder's axis ((0, 0, 0, 1) for an upright cylinder)")
    if abs(norm - 1.0) > quaternion_tolerance:
        raise RequestError(f"the object's orientation quaternion {q} is not a unit quaternion (norm {norm:.9g}; "
                           f"tolerance {quaternion_tolerance:g})")
    qn = [v / norm for v in q]
    axis = _z_axis(qn)
    height = float(request.height)
    if not math.isfinite(height) or height < 0.0:
        raise RequestError(f"the object's height must be a finite number >= 0 m (0 = unknown), got {height}")
    mode = str(request.alpha_mode)
    fingers = tuple(str(f) for f in request.fingers)
    if any(not f.strip() for f in fingers):
        raise RequestError(f"empty finger name in the finger set {list(fingers)}; choose among "
                           f"{', '.join(LONG_FINGERS)}")
    mus = [float(v) for v in request.mu]
    if len(mus) > 1:
        raise RequestError(f"mu takes at most one value (empty = the planner's default), got {len(mus)}")
    try:
        mu = check_mu(mus[0]) if mus else None
    except ValueError as exc:
        raise RequestError(str(exc)) from None
    return PlanRequest(
        center=np.array(center), orientation_xyzw=np.array(qn), axis=np.array(axis), radius=float(request.radius),
        height=height, alpha_mode=mode or None, fingers=fingers or None, frame_id=frame,
        stamp=request.object_pose.header.stamp, formulation=str(request.formulation) or None, mu=mu,
    )


def _norm(q: list[float]) -> float:
    return math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])


def _z_axis(q: list[float]) -> list[float]:
    """The z column of the rotation matrix of a unit quaternion (x, y, z, w), in Python floats."""
    x, y, z, w = q
    return [2.0 * (x * z + y * w), 2.0 * (y * z - x * w), 1.0 - 2.0 * (x * x + y * y)]


def axis_of_quaternion(xyzw: ArrayLike) -> Array:
    """The z axis of the rotation given by a quaternion ``(x, y, z, w)`` (normalized here).

    The same arithmetic as :func:`parse_request` (so a test can reproduce the service's axis exactly).

    Raises
    ------
    ValueError
        For a zero or non-finite quaternion, or not 4 numbers.
    """
    q = [float(v) for v in np.asarray(xyzw, dtype=float).reshape(-1)]
    n = _norm(q) if len(q) == 4 else math.nan
    if not math.isfinite(n) or n == 0.0:
        raise ValueError(f"a quaternion must be four finite numbers, not all zero, got {q}")
    return np.array(_z_axis([v / n for v in q]))


def quaternion_from_axis(axis: ArrayLike) -> Array:
    """The shortest rotation taking z to ``axis``, as a unit quaternion ``(x, y, z, w)``.

    Parameters
    ----------
    axis : array_like, (3,)
        Any finite non-zero direction.

    Raises
    ------
    ValueError
        For a zero or non-finite axis.
    """
    u = np.asarray(axis, dtype=float).reshape(-1)
    n = float(np.linalg.norm(u)) if u.shape == (3,) else math.nan
    if not math.isfinite(n) or n == 0.0:
        raise ValueError(f"the axis must be three finite numbers, not all zero, got {np.asarray(axis).tolist()}")
    u = u / n
    m = max(abs(u[0]), abs(u[1]))
    if m == 0.0:
        return np.array([0.0, 0.0, 0.0, 1.0]) if u[2] > 0 else np.array([1.0, 0.0, 0.0, 0.0])
    a, b = u[0] / m, u[1] / m  # scaled: exact directions even for subnormal components
    h = math.hypot(a, b)
    half = 0.5 * math.atan2(m * h, u[2])  # |z x u| = m h = sin(angle): accurate also near -z
    sh = math.sin(half)  # about the rotation axis (z x u) / |z x u| = (-b, a, 0) / h
    return np.array([-b / h * sh, a / h * sh, 0.0, math.cos(half)])


def reach_of(arm: ArmModel, cmc: ArrayLike) -> Reach:
    """Whether the arm can place the CMC at ``cmc`` (x, y, z in its world frame), with the margin
    of :meth:`ArmModel.cmc_margin` and, when out of reach, :meth:`ArmModel.cmc_problem`'s reason."""
    margin = arm.cmc_margin(cmc)
    if margin >= 0.0:
        return Reach(reachable=True, margin=margin, problem=None)
    return Reach(reachable=False, margin=margin, problem=arm.cmc_problem(cmc) or "out of the arm's reach")


def _header(stamp: Time, frame_id: str) -> Header:
    return Header(stamp=Time(sec=stamp.sec, nanosec=stamp.nanosec), frame_id=frame_id)


def failure_response(message: str) -> Any:
    """A ``PlanGrasp.Response`` with ``success`` false, ``message`` and no plan."""
    return PlanGrasp.Response(success=False, message=message)


def _point(v: ArrayLike) -> Point:
    x, y, z = (float(c) for c in np.asarray(v, dtype=float).reshape(3))
    return Point(x=x, y=y, z=z)


def contact_messages(analysis: GraspAnalysis) -> list[Any]:
    """The planned contacts as ``grasp_interfaces/Contact`` (the joint moving the link; no force)."""
    from grasp_planner.contacts import LINKS, PALM

    out = []
    for c in analysis.contacts:
        joint = "" if c.finger == PALM else f"{c.finger}_{('mcp', 'pip', 'dip')[LINKS.index(c.link)]}"
        n = [float(v) for v in c.normal]
        out.append(Contact(finger=c.finger, link=c.link, joint=joint, point=_point(c.point), normal_force=0.0,
                           penetration=max(0.0, -c.clearance), normal=Vector3(x=n[0], y=n[1], z=n[2])))
    return out


def plan_response(plan: GraspPlan, request: PlanRequest, reach: Reach, refuse_unreachable: bool = True,
                  analysis: GraspAnalysis | None = None) -> Any:
    """The ``PlanGrasp.Response`` of a plan (``analysis``: its contacts and quality, when computed).

    When the CMC is out of the arm's reach the plan is still filled in (``reachable`` false,
    ``reach_margin`` < 0) with a warning saying by how much, and, if ``refuse_unreachable``,
    ``success`` is false and the message says so. ``fingers`` lists the four long fingers (the
    thumb holds a fixed posture, given in ``joint_state``).
    """
    cmc = plan.cmc_world
    q = plan.orientation_xyzw
    pose = PoseStamped(
        header=_header(request.stamp, request.frame_id),
        pose=Pose(position=Point(x=float(cmc[0]), y=float(cmc[1]), z=float(cmc[2])),
                  orientation=Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3]))),
    )
    joints = JointState(header=_header(request.stamp, ""), name=list(JOINT_NAMES),
                        position=plan.joint_positions())
    fingers = [
        FingerGrasp(finger=f.name, mcp=f.mcp, pip=f.pip, dip=f.dip, dip_geometric=f.dip_geometric,
                    tip_clearance=f.tip_clearance, dist_mcp=f.dist_mcp, dist_pip=f.dist_pip, dist_dip=f.dist_dip,
                    in_objective=f.in_objective,
                    link_clearance=[float(v) for v in analysis.clearance[k]] if analysis is not None else [0.0] * 3)
        for k, f in enumerate(plan.fingers[name] for name in LONG_FINGERS)
    ]
    warnings = list(plan.warnings)
    summary = (f"planned ({plan.formulation}): d = {plan.d * 1000:.2f} mm, alpha = {math.degrees(plan.alpha):.2f} deg, "
               f"f = {plan.objective * 1000:.3f} mm ({'+'.join(plan.objective_fingers)}), "
               f"{len(plan.limit_violations)} limit violation(s), {len(warnings)} warning(s)")
    message = summary
    if not reach.reachable:
        why = f"out of reach by {-reach.margin * 1000:.1f} mm ({reach.problem})"
        warnings.append(f"the arm cannot reach the planned CMC: {why}")
        if refuse_unreachable:
            message = f"the arm cannot reach the planned CMC: {why}; {summary}"
    quality = GraspQuality()
    if analysis is not None:
        aq = analysis.quality
        quality = GraspQuality(mu=aq.mu, torque_scale=aq.torque_scale, epsilon=aq.epsilon, volume=aq.volume,
                               force_closure=aq.force_closure)
    return PlanGrasp.Response(
        success=reach.reachable or not refuse_unreachable, message=message, cmc_pose=pose, joint_state=joints, alpha=plan.alpha,
        objective=plan.objective, palm_offset=plan.palm_offset, axis_distance=plan.d, fingers=fingers,
        limit_violations=list(plan.limit_violations), limits_enforced=plan.limits_enforced,
        reachable=reach.reachable, reach_margin=reach.margin, warnings=warnings,
        iterations=int(plan.iterations), evaluations=int(plan.evaluations), solve_time=plan.solve_time,
        formulation=plan.formulation, feasible=analysis.feasible if analysis is not None else False,
        contacts=contact_messages(analysis) if analysis is not None else [],
        quality=quality,
    )


def make_request(position: ArrayLike, radius: float, *, axis: ArrayLike = (0.0, 0.0, 1.0), frame_id: str = "",
                 alpha_mode: str = "", fingers: tuple[str, ...] | list[str] = (), height: float = 0.0,
                 formulation: str = "", mu: float | None = None) -> Any:
    """A ``PlanGrasp.Request`` for a cylinder at ``position`` with its axis along ``axis``.

    Raises
    ------
    ValueError
        For a zero or non-finite axis (see :func:`quaternion_from_axis`).
    """
    p = np.asarray(position, dtype=float).reshape(3)
    q = quaternion_from_axis(axis)
    req = PlanGrasp.Request()
    req.object_pose.header.frame_id = frame_id
    req.object_pose.pose.position = Point(x=float(p[0]), y=float(p[1]), z=float(p[2]))
    req.object_pose.pose.orientation = Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3]))
    req.radius = float(radius)
    req.height = float(height)
    req.alpha_mode = alpha_mode
    req.fingers = list(fingers)
    req.formulation = formulation
    req.mu = [] if mu is None else [float(mu)]
    return req


def _num(x: float) -> float | None:
    """JSON has no NaN or infinity: those become null."""
    v = float(x)
    return v if math.isfinite(v) else None


def response_to_dict(response: Any) -> dict[str, Any]:
    """The one representation of a response that ``grasp-plan`` prints (SI units, radians).

    Keys: ``success``, ``message``, ``frame_id``, ``cmc_m``, ``hand_orientation_xyzw``, ``alpha_rad``,
    ``objective_m``, ``axis_distance_m``, ``palm_offset_m``, ``joints`` (all 20 names),
    ``fingers`` (per long finger: ``tip_clearance_m``, ``dip_geometric_rad``), ``limit_violations``,
    ``warnings``, ``reachable``, ``reach_margin_m``, ``iterations``, ``evaluations``, ``solve_time_s``,
    ``formulation``, ``feasible``, ``contacts`` (each ``finger`` (``palm`` for the palm), ``link``,
    ``point_m``, ``normal``), per finger ``link_clearance_m`` (proximal, middle, distal) and
    ``quality`` (``mu``, ``torque_scale_m``, ``epsilon``, ``volume``, ``force_closure``).
    A response without a plan has null numbers and empty collections.
    """
    planned = len(response.joint_state.name) > 0
    q = response.quality
    pose = response.cmc_pose.pose
    p, o = pose.position, pose.orientation
    return {
        "success": bool(response.success),
        "message": str(response.message),
        "frame_id": str(response.cmc_pose.header.frame_id) if planned else None,
        "cmc_m": [_num(p.x), _num(p.y), _num(p.z)] if planned else None,
        "hand_orientation_xyzw": [_num(o.x), _num(o.y), _num(o.z), _num(o.w)] if planned else None,
        "alpha_rad": _num(response.alpha) if planned else None,
        "objective_m": _num(response.objective) if planned else None,
        "axis_distance_m": _num(response.axis_distance) if planned else None,
        "palm_offset_m": _num(response.palm_offset) if planned else None,
        "joints": {str(n): _num(v) for n, v in zip(response.joint_state.name, response.joint_state.position,
                                                     strict=True)},
        "fingers": {str(f.finger): {"tip_clearance_m": _num(f.tip_clearance),
                                    "dip_geometric_rad": _num(f.dip_geometric),
                                    "link_clearance_m": [_num(v) for v in f.link_clearance]} for f in response.fingers},
        "limit_violations": [str(n) for n in response.limit_violations],
        "warnings": [str(w) for w in response.warnings],
        "reachable": bool(response.reachable),
        "reach_margin_m": _num(response.reach_margin) if planned else None,
        "iterations": int(response.iterations),
        "evaluations": int(response.evaluations),
        "solve_time_s": _num(response.solve_time) if planned else None,
        "formulation": str(response.formulation) if planned else None,
        "feasible": bool(response.feasible),
        "contacts": [{"finger": str(c.finger), "link": str(c.link), "point_m": [_num(c.point.x), _num(c.point.y),
                      _num(c.point.z)], "normal": [_num(c.normal.x), _num(c.normal.y), _num(c.normal.z)]}
                     for c in response.contacts],
        "quality": {"mu": _num(q.mu), "torque_scale_m": _num(q.torque_scale), "epsilon": _num(q.epsilon),
                    "volume": _num(q.volume), "force_closure": bool(q.force_closure)} if planned else None,
    }

"""RViz markers of a planned grasp (``visualization_msgs/MarkerArray``), built from a GraspPlan.

One array per plan: a DELETEALL (so markers of an earlier plan disappear), then the cylinder at the
requested pose (namespace ``object``), each long finger's links as a line list (``links``, id = the
finger's index in index, middle, ring, little) and its joints MCP, PIP, DIP and the fingertip as a
sphere list (``joints``), the CMC as a sphere (``cmc``) and, when given, the planned contacts as
spheres (``contacts``, id 0) with their normals out of the object as arrows (``normals``, one id
per contact, ``normal_length`` long). Sizes and colours are a
:class:`MarkerStyle`, read from the node's parameters.

Pure: message types only, no rclpy.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Pose, Quaternion, Vector3
from grasp_common.config import ParamReader
from grasp_common.hand_model import LONG_FINGERS
from numpy.typing import ArrayLike
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from grasp_planner.conversions import quaternion_from_axis
from grasp_planner.planner import GraspPlan

RGBA = tuple[float, float, float, float]


@dataclass(frozen=True)
class MarkerStyle:
    """Marker sizes (m) and colours (RGBA in [0, 1])."""

    default_object_height: float
    link_width: float
    joint_diameter: float
    cmc_diameter: float
    object_color: RGBA
    link_color: RGBA
    joint_color: RGBA
    cmc_color: RGBA
    contact_diameter: float
    normal_length: float
    contact_color: RGBA

    @classmethod
    def from_parameters(cls, params: dict[str, Any], prefix: str = "markers.") -> MarkerStyle:
        """Build from flat parameters ``markers.*``.

        Raises
        ------
        grasp_common.config.ConfigError
            Naming the missing or invalid parameter.
        """
        rd = ParamReader(params, prefix=prefix)

        def size(key: str) -> float:
            return rd.number(key, positive=True, what="must be a positive length (m)")

        def color(key: str) -> RGBA:
            v = rd.get(key)
            ok = (isinstance(v, (list, tuple)) and len(v) == 4
                  and all(isinstance(c, (int, float)) and not isinstance(c, bool) and 0.0 <= c <= 1.0 for c in v))
            if not ok:
                raise rd.error(key, "must be [r, g, b, a] in [0, 1]", v)
            return (float(v[0]), float(v[1]), float(v[2]), float(v[3]))

        return cls(
            default_object_height=size("default_object_height"), link_width=size("link_width"),
            joint_diameter=size("joint_diameter"), cmc_diameter=size("cmc_diameter"),
            object_color=color("object_color"), link_color=color("link_color"),
            joint_color=color("joint_color"), cmc_color=color("cmc_color"),
            contact_diameter=size("contact_diameter"), normal_length=size("normal_length"),
            contact_color=color("contact_color"),
        )


def _color(c: RGBA) -> ColorRGBA:
    return ColorRGBA(r=c[0], g=c[1], b=c[2], a=c[3])


def _point(p: ArrayLike) -> Point:
    a = np.asarray(p, dtype=float)
    return Point(x=float(a[0]), y=float(a[1]), z=float(a[2]))


def _marker(header: Header, ns: str, mid: int, mtype: int, scale: tuple[float, float, float], color: RGBA) -> Marker:
    m = Marker(header=header, ns=ns, id=mid, type=mtype, action=Marker.ADD)
    m.pose.orientation.w = 1.0
    m.scale = Vector3(x=scale[0], y=scale[1], z=scale[2])
    m.color = _color(color)
    return m


def plan_markers(plan: GraspPlan, frame_id: str, stamp: Time, style: MarkerStyle, *,
                 object_orientation_xyzw: ArrayLike | None = None, object_height: float = 0.0,
                 contacts: Sequence[tuple[ArrayLike, ArrayLike]] = ()) -> Any:
    """The MarkerArray showing ``plan`` in RViz (see the module docstring).

    Parameters
    ----------
    plan : GraspPlan
    frame_id : str
        Frame of every marker (the frame the plan's world coordinates are expressed in).
    stamp : builtin_interfaces.msg.Time
    style : MarkerStyle
    object_orientation_xyzw : array_like, (4,), optional
        The requested object orientation (unit quaternion); default: the shortest rotation taking
        z to the plan's axis.
    object_height : float
        The cylinder's height (m); 0 = unknown, drawn ``style.default_object_height`` tall.
    contacts : sequence of (point, normal)
        Contact points on the object and their unit normals out of it (the plan's frame).
    """
    header = Header(stamp=Time(sec=stamp.sec, nanosec=stamp.nanosec), frame_id=frame_id)
    out = MarkerArray()
    clear = Marker(header=header, action=Marker.DELETEALL)
    out.markers.append(clear)

    q = (np.asarray(object_orientation_xyzw, dtype=float) if object_orientation_xyzw is not None
         else quaternion_from_axis(plan.axis_world))
    height = object_height if object_height > 0.0 else style.default_object_height
    diam = 2.0 * plan.radius
    cyl = _marker(header, "object", 0, Marker.CYLINDER, (diam, diam, height), style.object_color)
    cyl.pose = Pose(position=_point(plan.center_world),
                    orientation=Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3])))
    out.markers.append(cyl)

    w, j = style.link_width, style.joint_diameter
    for k, name in enumerate(LONG_FINGERS):
        pts = plan.fingers[name].points_world  # MCP, PIP, DIP, TIP
        links = _marker(header, "links", k, Marker.LINE_LIST, (w, 0.0, 0.0), style.link_color)
        links.points = [_point(pts[i]) for i in (0, 1, 1, 2, 2, 3)]
        out.markers.append(links)
        joints = _marker(header, "joints", k, Marker.SPHERE_LIST, (j, j, j), style.joint_color)
        joints.points = [_point(p) for p in pts]
        out.markers.append(joints)

    c = style.cmc_diameter
    cmc = _marker(header, "cmc", 0, Marker.SPHERE, (c, c, c), style.cmc_color)
    cmc.pose.position = _point(plan.cmc_world)
    out.markers.append(cmc)
    if contacts:
        d = style.contact_diameter
        spheres = _marker(header, "contacts", 0, Marker.SPHERE_LIST, (d, d, d), style.contact_color)
        spheres.points = [_point(p) for p, _ in contacts]
        out.markers.append(spheres)
        for i, (p, n) in enumerate(contacts):
            arrow = _marker(header, "normals", i, Marker.ARROW, (0.2 * d, 0.4 * d, 0.4 * d), style.contact_color)
            start = np.asarray(p, dtype=float)
            arrow.points = [_point(start), _point(start + style.normal_length * np.asarray(n, dtype=float))]
            out.markers.append(arrow)
    return out

"""The robot description (URDF) of the MIT-Manus and the DLR-HIT-Hand II, generated from ``config/``.

One source of truth: the arm file (base, link lengths, flange offset, CMC height, dynamics), the
hand file (MCP positions, inclinations, link lengths, thicknesses, joint limits, ``R_WH``) and
``config/robot_description.yaml`` (the few display sizes those files do not give). The chain:

- ``world`` -> ``shoulder`` (about z at the arm's base) -> ``upper_arm`` -> ``elbow`` -> ``forearm``;
- the planar arm keeps the hand's orientation fixed in the world (``R_WH``): two passive joints at
  the end effector, ``manus_flange_elbow`` and ``manus_flange_shoulder``, mimic ``elbow`` and
  ``shoulder`` with multiplier -1, so ``manus_flange`` has the world's orientation;
- ``hand_base`` (the hand frame H, origin the CMC) is fixed on the flange at the flange offset and
  the CMC height;
- per finger, joints ``{finger}_abd`` (about the flexion plane's in-palm direction ``h``),
  ``{finger}_mcp``, ``{finger}_pip``, ``{finger}_dip`` (flexion, ``dip`` a mimic of ``pip``: the 1:1
  coupling) and a fixed ``{finger}_tip``, under the hardware contract's joint names, with the hand
  file's limits; each link collides as a cylinder of its thickness.

This is the kinematics of :meth:`grasp_common.arm_model.ArmModel.fk`,
:meth:`~grasp_common.arm_model.ArmModel.ee_to_cmc` and the fingers' chains (tested to 1e-9 m).
Pure: no rclpy.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from grasp_common.arm_model import ArmModel, load_arm
from grasp_common.config import ConfigError, load_yaml, resolve
from grasp_common.hand_model import FINGERS, LONG_FINGERS, HandModel, load_hand

DEFAULT_FILE = "robot_description.yaml"


@dataclass(frozen=True)
class DescriptionSettings:
    """What ``config/robot_description.yaml`` adds to the model files (display and collision sizes)."""

    name: str
    arm_file: str
    hand_file: str
    arm_link_radius: float
    thumb_base: tuple[float, float, float]
    arm_joint_velocity: float
    hand_joint_effort: float
    hand_joint_velocity: float


def load_settings(path: str | os.PathLike[str] = DEFAULT_FILE) -> DescriptionSettings:
    """Read and validate ``robot_description.yaml``; :class:`ConfigError` names the field."""
    data = load_yaml(path)
    where = str(resolve(path))
    try:
        name, arm_file, hand_file = (str(data[k]) for k in ("name", "arm_file", "hand_file"))
        positive = {k: data[k] for k in ("arm_link_radius", "arm_joint_velocity", "hand_joint_effort",
                                         "hand_joint_velocity")}
        base = data["thumb_base"]
    except KeyError as exc:
        raise ConfigError(f"{where}: missing field {exc.args[0]!r}") from None
    for key, v in positive.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
            raise ConfigError(f"{where}: {key} must be a number > 0, got {v!r}")
    if (not isinstance(base, list) or len(base) != 3
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in base)):
        raise ConfigError(f"{where}: thumb_base must be [x, y, z] in the hand frame (m), got {base!r}")
    return DescriptionSettings(name, arm_file, hand_file, float(positive["arm_link_radius"]),
                               (float(base[0]), float(base[1]), float(base[2])),
                               float(positive["arm_joint_velocity"]), float(positive["hand_joint_effort"]),
                               float(positive["hand_joint_velocity"]))


def _num(x: float) -> str:
    """Shortest text that reads back as the same float (FK to the last bit)."""
    v = float(x)
    return "0" if v == 0.0 else repr(v)


def _vec(values: Sequence[float] | np.ndarray) -> str:
    return " ".join(_num(v) for v in values)


def rpy_from_matrix(R: np.ndarray) -> tuple[float, float, float]:
    """URDF's fixed-axis roll, pitch, yaw of a rotation matrix (``R = Rz(yaw) Ry(pitch) Rx(roll)``)."""
    pitch = math.atan2(-R[2, 0], math.hypot(R[0, 0], R[1, 0]))
    if math.isclose(abs(pitch), math.pi / 2, abs_tol=1e-12):  # gimbal lock: put everything in yaw
        return 0.0, pitch, math.atan2(-R[0, 1], R[1, 1])
    return math.atan2(R[2, 1], R[2, 2]), pitch, math.atan2(R[1, 0], R[0, 0])


class _Builder:
    def __init__(self, name: str) -> None:
        self.robot = ET.Element("robot", name=name)

    def link(self, name: str, *, cylinder: tuple[float, float, Sequence[float], Sequence[float]] | None = None,
             box: tuple[Sequence[float], Sequence[float]] | None = None,
             inertial: tuple[float, Sequence[float], Sequence[float]] | None = None) -> None:
        """A link; ``cylinder`` (radius, length, xyz, rpy) or ``box`` (size, xyz) as visual and collision."""
        el = ET.SubElement(self.robot, "link", name=name)
        if inertial is not None:
            mass, com, diag = inertial
            ine = ET.SubElement(el, "inertial")
            ET.SubElement(ine, "origin", xyz=_vec(com), rpy="0 0 0")
            ET.SubElement(ine, "mass", value=_num(mass))
            ET.SubElement(ine, "inertia", ixx=_num(diag[0]), ixy="0", ixz="0", iyy=_num(diag[1]), iyz="0",
                          izz=_num(diag[2]))
        if cylinder is None and box is None:
            return
        for tag in ("visual", "collision"):
            part = ET.SubElement(el, tag)
            geom_parent: ET.Element
            if cylinder is not None:
                radius, length, xyz, rpy = cylinder
                ET.SubElement(part, "origin", xyz=_vec(xyz), rpy=_vec(rpy))
                geom_parent = ET.SubElement(part, "geometry")
                ET.SubElement(geom_parent, "cylinder", radius=_num(radius), length=_num(length))
            elif box is not None:
                size, xyz = box
                ET.SubElement(part, "origin", xyz=_vec(xyz), rpy="0 0 0")
                geom_parent = ET.SubElement(part, "geometry")
                ET.SubElement(geom_parent, "box", size=_vec(size))

    def joint(self, name: str, kind: str, parent: str, child: str, xyz: Sequence[float] = (0, 0, 0),
              rpy: Sequence[float] = (0, 0, 0), axis: Sequence[float] | None = None,
              limit: dict[str, float] | None = None, mimic: tuple[str, float] | None = None) -> None:
        el = ET.SubElement(self.robot, "joint", name=name, type=kind)
        ET.SubElement(el, "origin", xyz=_vec(xyz), rpy=_vec(rpy))
        ET.SubElement(el, "parent", link=parent)
        ET.SubElement(el, "child", link=child)
        if axis is not None:
            ET.SubElement(el, "axis", xyz=_vec(axis))
        if limit is not None:
            ET.SubElement(el, "limit", {k: _num(v) for k, v in limit.items()})
        if mimic is not None:
            ET.SubElement(el, "mimic", joint=mimic[0], multiplier=_num(mimic[1]), offset="0")

    def text(self) -> str:
        ET.indent(self.robot, space="  ")
        return '<?xml version="1.0"?>\n' + ET.tostring(self.robot, encoding="unicode") + "\n"


def _finger(b: _Builder, hand: HandModel, finger: str, origin: Sequence[float], rpy: Sequence[float],
            settings: DescriptionSettings) -> None:
    """The chain abd -> mcp -> pip -> dip (mimic) -> tip of one finger, from ``hand_base``."""
    a1, a2, a3 = (float(x) for x in hand.a)
    t1, t2, t3 = (float(x) for x in hand.t[1:])
    lim = hand.joint_limits
    y = (0.0, 1.0, 0.0)

    def limit(kind: str) -> dict[str, float]:
        lo, hi = lim[kind]
        return {"lower": lo, "upper": hi, "effort": settings.hand_joint_effort,
                "velocity": settings.hand_joint_velocity}

    b.link(f"{finger}_base")
    b.joint(f"{finger}_abd", "revolute", "hand_base", f"{finger}_base", origin, rpy, (1.0, 0.0, 0.0), limit("abd"))
    for kind, parent, child, offset, length, radius in (
            ("mcp", f"{finger}_base", f"{finger}_proximal", 0.0, a1, t1),
            ("pip", f"{finger}_proximal", f"{finger}_middle", a1, a2, t2),
            ("dip", f"{finger}_middle", f"{finger}_distal", a2, a3, t3)):
        b.link(child, cylinder=(radius, length, (0.0, 0.0, length / 2), (0.0, 0.0, 0.0)))
        b.joint(f"{finger}_{kind}", "revolute", parent, child, (0.0, 0.0, offset), (0, 0, 0), y, limit(kind),
                mimic=(f"{finger}_pip", 1.0) if kind == "dip" else None)
    b.link(f"{finger}_tip")
    b.joint(f"{finger}_tip_joint", "fixed", f"{finger}_distal", f"{finger}_tip", (0.0, 0.0, a3))


def robot_description(arm: ArmModel, hand: HandModel, settings: DescriptionSettings) -> str:
    """The URDF text of the arm with the hand on its flange (see the module docstring)."""
    b = _Builder(settings.name)
    l1, l2 = arm.links
    r = settings.arm_link_radius
    dyn = arm.dynamics
    side = (0.0, math.pi / 2, 0.0)  # a URDF cylinder lies along z: turned onto the link's x axis
    b.link("world")
    b.link("manus_base")
    b.joint("world_to_manus_base", "fixed", "world", "manus_base")
    for i, (link, length) in enumerate((("upper_arm", l1), ("forearm", l2))):
        inertia, mass = float(dyn.inertias[i]), float(dyn.masses[i])
        b.link(link, cylinder=(r, length, (length / 2, 0.0, 0.0), side),
               inertial=(mass, (float(dyn.com[i]), 0.0, 0.0), (0.5 * mass * r * r, inertia, inertia)))
    tau = [float(v) for v in dyn.torque_limits]
    b.joint(arm.joint_names[0], "continuous", "manus_base", "upper_arm", (arm.base[0], arm.base[1], 0.0),
            axis=(0.0, 0.0, 1.0), limit={"effort": tau[0], "velocity": settings.arm_joint_velocity})
    b.joint(arm.joint_names[1], "continuous", "upper_arm", "forearm", (l1, 0.0, 0.0), axis=(0.0, 0.0, 1.0),
            limit={"effort": tau[1], "velocity": settings.arm_joint_velocity})
    # the five-bar keeps the end effector's orientation: undo the elbow, then the shoulder
    b.link("manus_flange_counter")
    b.link("manus_flange")
    b.joint("manus_flange_elbow", "continuous", "forearm", "manus_flange_counter", (l2, 0.0, 0.0),
            axis=(0.0, 0.0, 1.0), mimic=(arm.joint_names[1], -1.0))
    b.joint("manus_flange_shoulder", "continuous", "manus_flange_counter", "manus_flange", axis=(0.0, 0.0, 1.0),
            mimic=(arm.joint_names[0], -1.0))

    # the hand frame H at the CMC; the palm collides as a box, MCP axes t0 behind its palmar surface
    t0 = float(hand.t[0])
    mcp = hand.mcp_positions
    y_lo, y_hi = float(mcp[:, 1].min()) - float(hand.t[1]), float(mcp[:, 1].max()) + float(hand.t[1])
    z_hi = float(mcp[:, 2].max())
    b.link("hand_base", box=((2 * t0, y_hi - y_lo, z_hi), (0.0, (y_lo + y_hi) / 2, z_hi / 2)))
    off = arm.flange_offset
    b.joint("manus_flange_to_hand", "fixed", "manus_flange", "hand_base", (off[0], off[1], arm.cmc_height),
            rpy_from_matrix(np.asarray(hand.R_WH)))

    for f in LONG_FINGERS:
        fg = hand.fingers[f]
        _finger(b, hand, f, [float(v) for v in fg.mcp], (0.0, 0.0, fg.rho), settings)
    # the thumb: its first joint at thumb_base, extended along the hand file's opposition (in the
    # xy-plane) and inclination (to z_H)
    _finger(b, hand, "thumb", settings.thumb_base, (0.0, hand.thumb_inclination, hand.thumb_opposition), settings)
    return b.text()


def thumb_direction(hand: HandModel) -> np.ndarray:
    """Unit vector in H of the extended thumb: ``inclination`` to z_H, its xy part at ``opposition`` from x_H."""
    inc, opp = hand.thumb_inclination, hand.thumb_opposition
    return np.array([math.sin(inc) * math.cos(opp), math.sin(inc) * math.sin(opp), math.cos(inc)])


def load_description(path: str | os.PathLike[str] = DEFAULT_FILE, *, arm_file: str | None = None,
                     hand_file: str | None = None) -> str:
    """The URDF from ``robot_description.yaml`` and its model files (``arm_file``/``hand_file`` override)."""
    settings = load_settings(path)
    return robot_description(load_arm(arm_file or settings.arm_file), load_hand(hand_file or settings.hand_file),
                             settings)


JOINT_CONTRACT: tuple[str, ...] = ("shoulder", "elbow") + tuple(f"{f}_{j}" for f in FINGERS
                                                                for j in ("abd", "mcp", "pip", "dip"))
"""The hardware contract's joint names (arm, then the hand's 20), every one a joint of the URDF."""


def main(argv: Sequence[str] | None = None) -> int:
    """Console script ``grasp-urdf``: print (or write) the URDF generated from ``config/``."""
    p = argparse.ArgumentParser(prog="grasp-urdf", description="Print the URDF of the MIT-Manus with the "
                                "DLR-HIT-Hand II, generated from config/ (for RViz, Foxglove, other planners).")
    p.add_argument("--description-file", default=DEFAULT_FILE, metavar="FILE",
                   help="display settings and model file names (default %(default)s, in config/)")
    p.add_argument("--arm-file", default=None, metavar="FILE", help="arm model (default: the description file's)")
    p.add_argument("--hand-file", default=None, metavar="FILE", help="hand model (default: the description file's)")
    p.add_argument("-o", "--output", default=None, metavar="FILE", help="write to FILE instead of printing")
    try:
        args = p.parse_args(list(argv) if argv is not None else None)
    except SystemExit as exc:
        return int(exc.code) if isinstance(exc.code, int) else 2
    try:
        text = load_description(args.description_file, arm_file=args.arm_file, hand_file=args.hand_file)
    except (ConfigError, ValueError) as exc:
        print(f"grasp-urdf: error: {exc}", file=sys.stderr)
        return 2
    if args.output:
        try:
            with open(args.output, "w", encoding="utf-8") as fh:
                fh.write(text)
        except OSError as exc:
            print(f"grasp-urdf: error: cannot write {args.output}: {exc.strerror}", file=sys.stderr)
            return 1
    else:
        sys.stdout.write(text)
    return 0

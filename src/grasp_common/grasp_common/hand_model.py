"""The hand model shared by the grasp planner, the hand driver and the simulation backend.

Loaded from a YAML file under ``config/`` (``hand_dlr_hit_ii.yaml`` by default); another hand is
another file. Frame H (hand base, origin = the CMC): ``x_H`` palm normal toward the palmar side,
``y_H`` across the palm (index side +), ``z_H`` along the extended fingers. SI units, radians.

Each long finger flexes in the plane through its MCP spanned by ``z_H`` and
``h = (cos rho, sin rho, 0)``: a cumulative flexion ``phi`` points a link along
``cos(phi) z_H + sin(phi) h`` (``phi = 0`` straight, positive toward the palm).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasp_common.config import ConfigError, load_yaml, resolve

Array = NDArray[np.float64]

FINGERS: tuple[str, ...] = ("thumb", "index", "middle", "ring", "little")
"""All fingers, in the order of :data:`JOINT_NAMES`."""
LONG_FINGERS: tuple[str, ...] = ("index", "middle", "ring", "little")
"""The four fingers that wrap the object (the thumb holds a fixed posture)."""
JOINTS: tuple[str, ...] = ("abd", "mcp", "pip", "dip")
"""Joint kinds of every finger, proximal to distal."""
JOINT_NAMES: tuple[str, ...] = tuple(f"{f}_{j}" for f in FINGERS for j in JOINTS)
"""The hand's 20 joint names, finger-major: ``thumb_abd, thumb_mcp, ..., little_dip``."""

_TOP_KEYS = {"name", "links", "thickness", "reference_finger", "fingers", "thumb", "joint_limits_deg", "R_WH"}


def _frozen(a: ArrayLike, shape: tuple[int, ...]) -> Array:
    arr = np.array(a, dtype=float).reshape(shape)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class Finger:
    """One long finger: its MCP position in H (m) and flexion-plane inclination ``rho`` (rad)."""

    name: str
    mcp: Array
    rho: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "mcp", _frozen(self.mcp, (3,)))
        object.__setattr__(self, "rho", float(self.rho))

    @property
    def plane_dir(self) -> Array:
        """``h = (cos rho, sin rho, 0)``: the in-plane direction of a link flexed by 90 deg."""
        return np.array([math.cos(self.rho), math.sin(self.rho), 0.0])


@dataclass(frozen=True, eq=False)
class HandModel:
    """Geometry, limits and mounting of an anthropomorphic hand (see module docstring).

    Attributes
    ----------
    name : str
    a : ndarray, (3,)
        Link lengths a1 (MCP-PIP), a2 (PIP-DIP), a3 (DIP-TIP), m.
    t : ndarray, (4,)
        Thicknesses: t0 MCP axis to palm surface, t1..t3 link axis to its palmar surface, m.
    fingers : dict[str, Finger]
        The four long fingers, keyed index, middle, ring, little.
    reference_finger : str
        The finger perpendicular to the object axis; its MCP y is the object's ``y_ref``.
    thumb_posture : dict[str, float]
        Fixed thumb joint angles (rad) keyed abd, mcp, pip, dip.
    thumb_opposition, thumb_inclination : float
        The thumb's fixed opposition (in the xy-plane) and inclination (to z_H), rad.
    joint_limits : dict[str, tuple[float, float]]
        Limits (lo, hi) in rad per joint kind abd, mcp, pip, dip.
    R_WH : ndarray, (3, 3)
        Orientation of H in the world frame (columns x_H, y_H, z_H expressed in W).
    """

    name: str
    a: Array
    t: Array
    fingers: dict[str, Finger]
    reference_finger: str
    thumb_posture: dict[str, float]
    thumb_opposition: float
    thumb_inclination: float
    joint_limits: dict[str, tuple[float, float]]
    R_WH: Array
    source: str = field(default="")

    def __post_init__(self) -> None:
        object.__setattr__(self, "a", _frozen(self.a, (3,)))
        object.__setattr__(self, "t", _frozen(self.t, (4,)))
        object.__setattr__(self, "R_WH", _frozen(self.R_WH, (3, 3)))

    # -- derived quantities -------------------------------------------------------------------
    @property
    def finger_names(self) -> tuple[str, ...]:
        """The long fingers in the canonical order index, middle, ring, little."""
        return tuple(f for f in LONG_FINGERS if f in self.fingers)

    @property
    def y_ref(self) -> float:
        """y_H of the reference finger's MCP: where the object's centre lies across the palm."""
        return float(self.fingers[self.reference_finger].mcp[1])

    @property
    def mcp_positions(self) -> Array:
        """MCP positions of the long fingers, (4, 3), in :attr:`finger_names` order."""
        return np.stack([self.fingers[f].mcp for f in self.finger_names])

    @property
    def rhos(self) -> Array:
        """Flexion-plane inclinations of the long fingers, (4,), in :attr:`finger_names` order."""
        return np.array([self.fingers[f].rho for f in self.finger_names])

    def limits_of(self, joint_name: str) -> tuple[float, float]:
        """Limits (lo, hi) in rad of a joint named ``{finger}_{kind}`` (or just ``kind``)."""
        kind = joint_name.rsplit("_", 1)[-1]
        if joint_name not in JOINT_NAMES and joint_name not in JOINTS:
            raise KeyError(f"unknown joint {joint_name!r}; expected one of {', '.join(JOINT_NAMES)}")
        return self.joint_limits[kind]

    def finger_fk(self, finger: str | Finger, mcp: ArrayLike, pip: ArrayLike, dip: ArrayLike) -> Array:
        """Joint points of a long finger in H for given joint angles (rad).

        Cumulative flexions ``phi1 = mcp``, ``phi2 = mcp + pip``, ``phi3 = mcp + pip + dip``;
        ``J_(k+1) = J_k + a_(k+1) (cos phi_(k+1) z_H + sin phi_(k+1) h)``.

        Parameters
        ----------
        finger : str or Finger
        mcp, pip, dip : array_like
            Joint angles, broadcast together (any leading shape ``...``).

        Returns
        -------
        ndarray, (..., 4, 3)
            MCP, PIP, DIP and TIP points in H (m).
        """
        fg = self.fingers[finger] if isinstance(finger, str) else finger
        m, p, d = np.broadcast_arrays(np.asarray(mcp, float), np.asarray(pip, float), np.asarray(dip, float))
        phis = np.stack([m, m + p, m + p + d], axis=-1)  # (..., 3)
        h = fg.plane_dir
        z = np.array([0.0, 0.0, 1.0])
        steps = self.a[:, None] * (np.cos(phis)[..., None] * z + np.sin(phis)[..., None] * h)  # (..., 3, 3)
        pts = np.concatenate([np.broadcast_to(fg.mcp, m.shape + (1, 3)), steps], axis=-2)
        return np.cumsum(pts, axis=-2)

    def mirrored(self) -> HandModel:
        """The mirror image across the x_H z_H plane (y_H -> -y_H, inclinations and opposition negated)."""
        flip = np.array([1.0, -1.0, 1.0])
        fingers = {n: Finger(n, f.mcp * flip, -f.rho) for n, f in self.fingers.items()}
        return replace(
            self,
            name=f"{self.name} (mirrored)",
            fingers=fingers,
            thumb_opposition=-self.thumb_opposition,
        )


# -- loading ----------------------------------------------------------------------------------
def _num(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{where}: expected a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ConfigError(f"{where}: must be finite, got {value!r}")
    return v


def _section(data: dict[str, Any], key: str, where: str) -> Any:
    if key not in data:
        raise ConfigError(f"{where}: missing field '{key}'")
    return data[key]


def _mapping(value: Any, where: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise ConfigError(f"{where}: expected a mapping, got {value!r}")
    return value


def hand_from_dict(data: dict[str, Any], source: str = "<dict>") -> HandModel:
    """Build and validate a :class:`HandModel` from a parsed YAML mapping.

    Raises
    ------
    grasp_common.config.ConfigError
        With a message naming the file and the offending field.
    """
    p = source
    unknown = sorted(set(data) - _TOP_KEYS)
    if unknown:
        raise ConfigError(f"{p}: unknown field(s) {', '.join(unknown)}; expected {', '.join(sorted(_TOP_KEYS))}")
    name = str(_section(data, "name", p))

    links = _mapping(_section(data, "links", p), f"{p}: links")
    a = []
    for k in ("a1", "a2", "a3"):
        v = _num(_section(links, k, f"{p}: links"), f"{p}: links.{k}")
        if v <= 0.0:
            raise ConfigError(f"{p}: links.{k} must be a positive length (m), got {v}")
        a.append(v)

    th = _mapping(_section(data, "thickness", p), f"{p}: thickness")
    t = []
    for k in ("t0", "t1", "t2", "t3"):
        v = _num(_section(th, k, f"{p}: thickness"), f"{p}: thickness.{k}")
        if v < 0.0:
            raise ConfigError(f"{p}: thickness.{k} must be >= 0 (m), got {v}")
        t.append(v)

    fsec = _mapping(_section(data, "fingers", p), f"{p}: fingers")
    missing = [f for f in LONG_FINGERS if f not in fsec]
    if missing:
        raise ConfigError(f"{p}: fingers: missing finger(s) {', '.join(missing)} (need {', '.join(LONG_FINGERS)})")
    extra = sorted(set(fsec) - set(LONG_FINGERS))
    if extra:
        raise ConfigError(f"{p}: fingers: unknown finger(s) {', '.join(extra)} (expected {', '.join(LONG_FINGERS)})")
    fingers: dict[str, Finger] = {}
    for fname in LONG_FINGERS:
        fd = _mapping(fsec[fname], f"{p}: fingers.{fname}")
        mcp = _section(fd, "mcp", f"{p}: fingers.{fname}")
        if not isinstance(mcp, (list, tuple)) or len(mcp) != 3:
            raise ConfigError(f"{p}: fingers.{fname}.mcp must be a list [x, y, z] (m), got {mcp!r}")
        mv = [_num(c, f"{p}: fingers.{fname}.mcp[{i}]") for i, c in enumerate(mcp)]
        rho = _num(_section(fd, "rho_deg", f"{p}: fingers.{fname}"), f"{p}: fingers.{fname}.rho_deg")
        if abs(rho) >= 45.0:
            raise ConfigError(f"{p}: fingers.{fname}.rho_deg must lie in (-45, 45) deg, got {rho}")
        fingers[fname] = Finger(fname, np.array(mv), math.radians(rho))

    ref = _section(data, "reference_finger", p)
    if ref not in fingers:
        raise ConfigError(f"{p}: reference_finger must be one of {', '.join(LONG_FINGERS)}, got {ref!r}")

    thumb = _mapping(_section(data, "thumb", p), f"{p}: thumb")
    opp = math.radians(_num(_section(thumb, "opposition_deg", f"{p}: thumb"), f"{p}: thumb.opposition_deg"))
    inc = math.radians(_num(_section(thumb, "inclination_deg", f"{p}: thumb"), f"{p}: thumb.inclination_deg"))
    post = _mapping(_section(thumb, "posture_deg", f"{p}: thumb"), f"{p}: thumb.posture_deg")
    posture = {
        j: math.radians(_num(_section(post, j, f"{p}: thumb.posture_deg"), f"{p}: thumb.posture_deg.{j}"))
        for j in JOINTS
    }

    lim = _mapping(_section(data, "joint_limits_deg", p), f"{p}: joint_limits_deg")
    limits: dict[str, tuple[float, float]] = {}
    for j in JOINTS:
        pair = _section(lim, j, f"{p}: joint_limits_deg")
        if not isinstance(pair, (list, tuple)) or len(pair) != 2:
            raise ConfigError(f"{p}: joint_limits_deg.{j} must be [lo, hi] (deg), got {pair!r}")
        lo = _num(pair[0], f"{p}: joint_limits_deg.{j}[0]")
        hi = _num(pair[1], f"{p}: joint_limits_deg.{j}[1]")
        if not lo < hi:
            raise ConfigError(f"{p}: joint_limits_deg.{j} needs lo < hi, got [{lo}, {hi}]")
        limits[j] = (math.radians(lo), math.radians(hi))

    R = _section(data, "R_WH", p)
    try:
        Rm = np.array(R, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(f"{p}: R_WH must be a 3x3 list of numbers, got {R!r}") from None
    if Rm.shape != (3, 3) or not np.all(np.isfinite(Rm)):
        raise ConfigError(f"{p}: R_WH must be a finite 3x3 matrix, got shape {Rm.shape}")
    if not np.allclose(Rm @ Rm.T, np.eye(3), atol=1e-6) or np.linalg.det(Rm) < 0.0:
        raise ConfigError(f"{p}: R_WH must be a proper rotation matrix (orthonormal, det +1)")

    return HandModel(
        name=name, a=np.array(a), t=np.array(t), fingers=fingers, reference_finger=str(ref),
        thumb_posture=posture, thumb_opposition=opp, thumb_inclination=inc, joint_limits=limits,
        R_WH=Rm, source=source,
    )


def load_hand(path: str | os.PathLike[str] = "hand_dlr_hit_ii.yaml") -> HandModel:
    """Load and validate a hand YAML file (a bare name is resolved in ``config/``).

    Raises
    ------
    grasp_common.config.ConfigError
        If the file is missing or a field is missing or invalid (the message names it).
    """
    return hand_from_dict(load_yaml(path), source=str(resolve(path)))

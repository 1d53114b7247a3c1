"""The MIT-Manus as an equivalent two-link planar arm (shoulder, elbow), loaded from config/.

Kinematics in the world frame W (the MIT-Manus base frame, z_W up), with the shoulder axis at
``base`` and joint angles measured counter-clockwise from +x_W::

    p = base + l1 (cos q1, sin q1) + l2 (cos(q1 + q2), sin(q1 + q2))

The hand's CMC is rigidly mounted on the end effector: ``CMC_xy = p + flange_offset`` and its
height is the constant ``cmc_height``. Every number is an assumption kept in
``config/arm_mit_manus.yaml`` (the paper gives none); see that file.

Pure module: numpy only, no rclpy.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasp_common.config import ConfigError, load_yaml, resolve

FloatArray = NDArray[np.float64]


class UnreachableError(ValueError):
    """A point lies outside the arm's annulus of reach.

    Attributes
    ----------
    point : tuple of float
        The requested end-effector point (x, y) in W.
    distance : float
        By how much it is out of reach (m, > 0).
    """

    def __init__(self, point: ArrayLike, distance: float, message: str) -> None:
        super().__init__(message)
        p = np.asarray(point, dtype=float).reshape(-1)
        self.point = (float(p[0]), float(p[1])) if p.size >= 2 else (math.nan, math.nan)
        self.distance = float(distance)


@dataclass(frozen=True)
class ArmDynamics:
    """Rigid-body parameters of the two links (shoulder link first), SI units.

    Attributes
    ----------
    masses : tuple of float
        Link masses (kg), > 0.
    com : tuple of float
        Distance of each link's centre of mass from its joint axis, along the link (m), >= 0.
    inertias : tuple of float
        Moment of inertia of each link about its centre of mass, about z (kg m^2), >= 0.
    damping : tuple of float
        Viscous joint damping (N m s / rad), >= 0.
    coulomb : tuple of float
        Coulomb joint friction (N m), >= 0.
    torque_limits : tuple of float
        Actuator torque limits (N m), > 0.
    """

    masses: tuple[float, float]
    com: tuple[float, float]
    inertias: tuple[float, float]
    damping: tuple[float, float]
    coulomb: tuple[float, float]
    torque_limits: tuple[float, float]


@dataclass(frozen=True)
class ArmModel:
    """Two-link planar arm geometry, workspace and flange offset; see the module docstring.

    Build it with :func:`load_arm` (or :meth:`from_dict`). All methods are pure; ``fk``,
    ``jacobian``, ``singularity_distance`` and ``workspace_margin`` accept leading dimensions.
    """

    name: str
    base: tuple[float, float]
    links: tuple[float, float]
    elbow: int
    joint_names: tuple[str, str]
    workspace_x: tuple[float, float]
    workspace_y: tuple[float, float]
    min_singularity_distance: float
    flange_offset: tuple[float, float]
    cmc_height: float
    height_tolerance: float
    start_point: tuple[float, float]
    dynamics: ArmDynamics

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str = "arm model") -> ArmModel:
        """Validate a parsed arm YAML mapping; raise :class:`ConfigError` naming the bad field."""
        def field(key: str, where: dict[str, Any] = data, prefix: str = "") -> Any:
            if key not in where:
                raise ConfigError(f"{source}: missing field '{prefix}{key}'")
            return where[key]

        def vec2(key: str, where: dict[str, Any] = data, prefix: str = "", *, positive: bool = False,
                 nonneg: bool = False) -> tuple[float, float]:
            value = field(key, where, prefix)
            name = f"{prefix}{key}"
            try:
                arr = np.asarray(value, dtype=float)
            except (TypeError, ValueError):
                raise ConfigError(f"{source}: field '{name}' must be two numbers, got {value!r}") from None
            if arr.shape != (2,) or not np.all(np.isfinite(arr)):
                raise ConfigError(f"{source}: field '{name}' must be two finite numbers, got {value!r}")
            if positive and not np.all(arr > 0):
                raise ConfigError(f"{source}: field '{name}' must be positive, got {value!r}")
            if nonneg and not np.all(arr >= 0):
                raise ConfigError(f"{source}: field '{name}' must not be negative, got {value!r}")
            return (float(arr[0]), float(arr[1]))

        def number(key: str, *, nonneg: bool = False) -> float:
            value = field(key)
            try:
                x = float(value)
            except (TypeError, ValueError):
                raise ConfigError(f"{source}: field '{key}' must be a number, got {value!r}") from None
            if not math.isfinite(x) or (nonneg and x < 0):
                raise ConfigError(f"{source}: field '{key}' must be a finite{' non-negative' if nonneg else ''} "
                                  f"number, got {value!r}")
            return x

        def interval(key: str, where: dict[str, Any], prefix: str) -> tuple[float, float]:
            lo, hi = vec2(key, where, prefix)
            if not lo < hi:
                raise ConfigError(f"{source}: field '{prefix}{key}' must be [min, max] with min < max, got {[lo, hi]}")
            return (lo, hi)

        elbow = field("elbow")
        if elbow not in (1, -1) or isinstance(elbow, bool):
            raise ConfigError(f"{source}: field 'elbow' must be +1 or -1, got {elbow!r}")
        names = field("joint_names")
        if (not isinstance(names, (list, tuple)) or len(names) != 2 or not all(isinstance(n, str) and n for n in names)
                or names[0] == names[1]):
            raise ConfigError(f"{source}: field 'joint_names' must be two distinct names, got {names!r}")
        ws = field("workspace")
        if not isinstance(ws, dict):
            raise ConfigError(f"{source}: field 'workspace' must be a mapping with x and y, got {ws!r}")
        dyn = field("dynamics")
        if not isinstance(dyn, dict):
            raise ConfigError(f"{source}: field 'dynamics' must be a mapping, got {dyn!r}")
        dynamics = ArmDynamics(
            masses=vec2("masses", dyn, "dynamics.", positive=True),
            com=vec2("com", dyn, "dynamics.", nonneg=True),
            inertias=vec2("inertias", dyn, "dynamics.", nonneg=True),
            damping=vec2("damping", dyn, "dynamics.", nonneg=True),
            coulomb=vec2("coulomb", dyn, "dynamics.", nonneg=True),
            torque_limits=vec2("torque_limits", dyn, "dynamics.", positive=True),
        )
        model = cls(
            name=str(data.get("name", "arm")),
            base=vec2("base"),
            links=vec2("links", positive=True),
            elbow=int(elbow),
            joint_names=(str(names[0]), str(names[1])),
            workspace_x=interval("x", ws, "workspace."),
            workspace_y=interval("y", ws, "workspace."),
            min_singularity_distance=number("min_singularity_distance", nonneg=True),
            flange_offset=vec2("flange_offset"),
            cmc_height=number("cmc_height"),
            height_tolerance=number("height_tolerance", nonneg=True),
            start_point=vec2("start_point"),
            dynamics=dynamics,
        )
        model._check_workspace(source)
        return model

    def _check_workspace(self, source: str) -> None:
        """The whole workspace rectangle must lie within the arm's annulus of reach.

        (Coming closer than ``min_singularity_distance`` to its boundaries is allowed here:
        goals there are refused by the driver's straight-line check, with a message.)
        """
        (x0, x1), (y0, y1) = self.workspace_x, self.workspace_y
        bx, by = self.base
        corners = np.array([[x0, y0], [x0, y1], [x1, y0], [x1, y1]])
        r_far = float(np.max(np.hypot(corners[:, 0] - bx, corners[:, 1] - by)))
        nearest = np.array([min(max(bx, x0), x1), min(max(by, y0), y1)])
        r_near = float(np.hypot(nearest[0] - bx, nearest[1] - by))
        l1, l2 = self.links
        if r_far > l1 + l2:
            raise ConfigError(f"{source}: field 'workspace' reaches {r_far:.4f} m from the base, "
                              f"{r_far - l1 - l2:.4f} m beyond the arm's reach l1 + l2 = {l1 + l2:.4f} m")
        if r_near < abs(l1 - l2):
            raise ConfigError(f"{source}: field 'workspace' comes within {r_near:.4f} m of the base, inside the "
                              f"arm's inner reach |l1 - l2| = {abs(l1 - l2):.4f} m")
        sx, sy = self.start_point
        if not (x0 <= sx <= x1 and y0 <= sy <= y1):
            raise ConfigError(f"{source}: field 'start_point' {list(self.start_point)} is outside the workspace")

    # ------------------------------------------------------------------ kinematics
    def fk(self, q: ArrayLike) -> FloatArray:
        """End-effector position in W.

        Parameters
        ----------
        q : array_like, shape (..., 2)
            Shoulder and elbow angles (rad).

        Returns
        -------
        ndarray, shape (..., 2)
            End-effector (x, y) in W (m).
        """
        qa = np.asarray(q, dtype=float)
        q1, q12 = qa[..., 0], qa[..., 0] + qa[..., 1]
        l1, l2 = self.links
        x = self.base[0] + l1 * np.cos(q1) + l2 * np.cos(q12)
        y = self.base[1] + l1 * np.sin(q1) + l2 * np.sin(q12)
        if qa.ndim == 1:  # one configuration (every control cycle): the same numbers without np.stack
            return np.array((x, y))
        return np.stack([x, y], axis=-1)

    def jacobian(self, q: ArrayLike) -> FloatArray:
        """Jacobian ``d p / d q`` of :meth:`fk`, shape (..., 2, 2) (rows x, y; columns q1, q2)."""
        qa = np.asarray(q, dtype=float)
        q1, q12 = qa[..., 0], qa[..., 0] + qa[..., 1]
        l1, l2 = self.links
        s1, c1, s12, c12 = np.sin(q1), np.cos(q1), np.sin(q12), np.cos(q12)
        if qa.ndim == 1:  # one configuration: the same numbers without np.stack
            return np.array(((-l1 * s1 - l2 * s12, -l2 * s12), (l1 * c1 + l2 * c12, l2 * c12)))
        row_x = np.stack([-l1 * s1 - l2 * s12, -l2 * s12], axis=-1)
        row_y = np.stack([l1 * c1 + l2 * c12, l2 * c12], axis=-1)
        return np.stack([row_x, row_y], axis=-2)

    def ik(self, p: ArrayLike, elbow: int | None = None) -> FloatArray:
        """Joint angles placing the end effector at ``p``.

        Parameters
        ----------
        p : array_like, shape (2,)
            End-effector (x, y) in W (m).
        elbow : {+1, -1}, optional
            Branch: sign of the elbow angle; default the configured ``elbow``.

        Returns
        -------
        ndarray, shape (2,)
            (q1, q2) in rad, q1 in (-pi, pi], q2 in [0, pi] * elbow.

        Raises
        ------
        UnreachableError
            When ``p`` is outside the annulus ``|l1 - l2| <= r <= l1 + l2`` (the error's
            ``distance`` says by how much) or not finite.
        """
        branch = self.elbow if elbow is None else elbow
        if branch not in (1, -1):
            raise ValueError(f"elbow branch must be +1 or -1, got {elbow!r}")
        pa = np.asarray(p, dtype=float).reshape(-1)
        if pa.shape != (2,) or not np.all(np.isfinite(pa)):
            raise UnreachableError(pa if pa.size >= 2 else [math.nan, math.nan], math.inf,
                                   f"IK needs a finite (x, y) point, got {p!r}")
        dx, dy = pa[0] - self.base[0], pa[1] - self.base[1]
        l1, l2 = self.links
        r = math.hypot(dx, dy)
        if r > l1 + l2:
            raise UnreachableError(pa, r - (l1 + l2), f"point ({pa[0]:.4f}, {pa[1]:.4f}) is {r - (l1 + l2):.4f} m "
                                   f"beyond the arm's reach l1 + l2 = {l1 + l2:.4f} m")
        if r < abs(l1 - l2):
            raise UnreachableError(pa, abs(l1 - l2) - r, f"point ({pa[0]:.4f}, {pa[1]:.4f}) is "
                                   f"{abs(l1 - l2) - r:.4f} m inside the arm's inner reach |l1 - l2| = "
                                   f"{abs(l1 - l2):.4f} m")
        c2 = (r * r - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
        q2 = branch * math.acos(min(1.0, max(-1.0, c2)))
        q1 = math.atan2(dy, dx) - math.atan2(l2 * math.sin(q2), l1 + l2 * math.cos(q2))
        q1 = math.atan2(math.sin(q1), math.cos(q1))
        return np.array([q1, q2])

    def singularity_distance(self, p: ArrayLike) -> FloatArray | float:
        """Distance of end-effector point(s) from the singular circles ``r = l1 + l2`` and ``r = |l1 - l2|``.

        Parameters
        ----------
        p : array_like, shape (..., 2)

        Returns
        -------
        float or ndarray, shape (...)
            ``min(|r - (l1 + l2)|, |r - |l1 - l2||)`` with ``r = |p - base|`` (m).
        """
        pa = np.asarray(p, dtype=float)
        r = np.hypot(pa[..., 0] - self.base[0], pa[..., 1] - self.base[1])
        l1, l2 = self.links
        d = np.minimum(np.abs(r - (l1 + l2)), np.abs(r - abs(l1 - l2)))
        return float(d) if d.ndim == 0 else d

    def workspace_margin(self, p: ArrayLike) -> FloatArray | float:
        """Signed margin of end-effector point(s) in the rectangular workspace.

        Returns
        -------
        float or ndarray, shape (...)
            >= 0 inside: distance to the nearest edge; < 0 outside: minus the distance to the
            rectangle (m). NaN coordinates give NaN.
        """
        pa = np.asarray(p, dtype=float)
        x, y = pa[..., 0], pa[..., 1]
        (x0, x1), (y0, y1) = self.workspace_x, self.workspace_y
        dx = np.minimum(x - x0, x1 - x)   # > 0 inside in x
        dy = np.minimum(y - y0, y1 - y)
        inside = np.minimum(dx, dy)
        outside = -np.hypot(np.minimum(dx, 0.0), np.minimum(dy, 0.0))
        m = np.where((dx >= 0) & (dy >= 0), inside, outside)
        m = np.where(np.isfinite(x) & np.isfinite(y), m, np.nan)
        return float(m) if m.ndim == 0 else m

    # ------------------------------------------------------------------ hand mount
    def ee_to_cmc(self, p_ee: ArrayLike) -> FloatArray:
        """CMC (x, y, z) in W of the hand mounted on an end effector at ``p_ee`` (shape (..., 2))."""
        pa = np.asarray(p_ee, dtype=float)
        if pa.ndim == 1:  # one point: the same numbers without np.full / np.concatenate
            off = self.flange_offset
            return np.array((pa[0] + off[0], pa[1] + off[1], self.cmc_height))
        xy = pa[..., :2] + np.asarray(self.flange_offset)
        z = np.full(xy.shape[:-1] + (1,), self.cmc_height)
        return np.concatenate([xy, z], axis=-1)

    def cmc_to_ee(self, cmc: ArrayLike) -> FloatArray:
        """End-effector (x, y) in W that puts the CMC at ``cmc`` ((..., 2) or (..., 3); z ignored)."""
        ca = np.asarray(cmc, dtype=float)
        return ca[..., :2] - np.asarray(self.flange_offset)

    def cmc_margin(self, cmc: ArrayLike) -> float:
        """Signed reach margin of a CMC point (x, y, z), m: < 0 exactly when :meth:`cmc_problem`
        has a problem. The end effector's :meth:`workspace_margin` when the height is within
        ``height_tolerance`` of ``cmc_height``; otherwise the smaller of that and the (negative)
        height slack ``height_tolerance - |z - cmc_height|``. NaN for non-finite input.
        """
        c = np.asarray(cmc, dtype=float).reshape(3)
        ws = float(self.workspace_margin(self.cmc_to_ee(c)))
        hz = self.height_tolerance - abs(float(c[2]) - self.cmc_height)
        return ws if hz >= 0.0 else min(ws, hz)

    def cmc_problem(self, cmc: ArrayLike) -> str | None:
        """Why a CMC point (x, y, z) cannot be reached, or None when it can.

        Reachable means: inside the workspace (:meth:`workspace_margin` of :meth:`cmc_to_ee` >= 0)
        and ``|z - cmc_height| <= height_tolerance``.
        """
        ca = np.asarray(cmc, dtype=float).reshape(-1)
        if ca.shape != (3,) or not np.all(np.isfinite(ca)):
            return f"CMC must be three finite numbers (x, y, z), got {cmc!r}"
        margin = float(self.workspace_margin(self.cmc_to_ee(ca)))
        if margin < 0:
            ee = self.cmc_to_ee(ca)
            return (f"CMC ({ca[0]:.4f}, {ca[1]:.4f}) needs the end effector at ({ee[0]:.4f}, {ee[1]:.4f}), "
                    f"{-margin:.4f} m outside the arm's workspace x {list(self.workspace_x)}, "
                    f"y {list(self.workspace_y)} m")
        dz = ca[2] - self.cmc_height
        if abs(dz) > self.height_tolerance:
            return (f"CMC height {ca[2]:.4f} m differs from the planar arm's fixed CMC height {self.cmc_height} m by "
                    f"{abs(dz):.4f} m (tolerance {self.height_tolerance} m)")
        return None

    @property
    def start_cmc(self) -> FloatArray:
        """CMC (x, y, z) when the end effector is at ``start_point``."""
        return self.ee_to_cmc(self.start_point)


def load_arm(path: str | os.PathLike[str] = "arm_mit_manus.yaml") -> ArmModel:
    """Load and validate an arm model file (a bare name is resolved in config/).

    Raises
    ------
    ConfigError
        Missing file, bad YAML, or an invalid field (the message names it).
    """
    return ArmModel.from_dict(load_yaml(path), source=str(resolve(path)))

"""The scene's cylinder and finger-link contact with it (no rclpy).

Geometry reuses the planner's code: the finger chains come from
:meth:`grasp_common.hand_model.HandModel.finger_fk` (evaluated once for all four fingers on a
canonical finger, then placed at each MCP and rotated by the finger's flexion-plane inclination
``rho`` and its abduction), link distances from :func:`grasp_common.geometry.segment_axis_distance`.

Contact model (deterministic, a velocity-level one-sided constraint per link):

- Link k of a finger (proximal MCP-PIP, middle PIP-DIP, distal DIP-TIP) is a capsule of radius
  ``t_k`` (the hand file's thickness) around its segment; the object is a cylinder of radius ``r``
  and height ``h`` whose origin is the middle of its axis. The gap of a link is
  ``g = dist(segment, axis) - (r + t_k)``, counted only where the segment's closest point lies
  within the cylinder's height (side contact; the end caps are not modelled).
- Every link with ``g < margin`` gives the constraint ``J v' + beta >= 0`` on the finger's new
  joint velocities ``v'`` (abduction, MCP, PIP-DIP pair), where ``J = dg/dq`` (exact, from the
  closest point's velocity along the outward normal) and ``beta = g / dt`` for ``g >= 0`` (the
  link may close the gap in one step, not more); a penetration left after the previous step
  recovers by the fraction ``erp`` per step, while one made by this step's arm motion goes at once.
- The constraint impulses ``lambda >= 0`` solve, per finger, the small linear complementarity
  problem ``w = A lambda + b >= 0, lambda >= 0, lambda . w = 0`` with ``A = J M^-1 J^T`` and
  ``b = J v_free + beta`` exactly (the previous step's active sets are tried first, for all
  fingers at once; a finger where they fail enumerates every active set), and
  ``v' = v_free + M^-1 J^T lambda``. Motion into the object stops; the joints keep moving in every
  other direction (a link slides along the surface without friction) and the other fingers are
  untouched. The normal force is ``lambda / dt`` (N), since ``J`` maps joint rates to the gap's
  rate in m/s. (``M`` here is ``I + dt b`` per DOF: the impulse acts inside the implicit damping step.)
- The chains, distances and Jacobian are evaluated in full every ``geometry_every`` steps; in
  between, the gaps are predicted to first order from the last evaluation (error about 1e-7 m).

Contact forces are not fed back to the arm (the fingers' forces are small against the arm's
inertia and its PD), the thumb and the palm are not in contact with the object, and the object is
fixed in the world.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from grasp_common.geometry import matrix_from_quat, rotation_x, segment_axis_distance
from grasp_common.hand_model import LONG_FINGERS, Finger, HandModel
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

LINKS: tuple[str, ...] = ("proximal", "middle", "distal")
"""Finger links, proximal to distal (link k spans joint points k and k+1 of ``finger_fk``)."""
LINK_JOINTS: tuple[str, ...] = ("mcp", "pip", "dip")
"""The joint at the proximal end of each link: the joint whose motion moves the link (DIP = PIP)."""


@dataclass(frozen=True)
class Cylinder:
    """The object: a cylinder in the world frame.

    Attributes
    ----------
    position : (3,) the origin, on the axis at the middle of its height (world, m)
    quaternion : (4,) orientation (x, y, z, w); the cylinder's axis is its local z
    radius, height : m, > 0 when present
    present : False means no object in the scene
    """

    position: tuple[float, float, float]
    quaternion: tuple[float, float, float, float]
    radius: float
    height: float
    present: bool = True

    def __post_init__(self) -> None:
        if not self.present:
            return
        vals = [*self.position, *self.quaternion, self.radius, self.height]
        if len(self.position) != 3 or len(self.quaternion) != 4:
            raise ValueError("cylinder: position needs 3 numbers and quaternion 4 (x, y, z, w)")
        if not all(math.isfinite(float(v)) for v in vals):
            raise ValueError(f"cylinder: every value must be finite, got position {self.position}, "
                             f"quaternion {self.quaternion}, radius {self.radius}, height {self.height}")
        if not (self.radius > 0.0 and self.height > 0.0):
            raise ValueError(f"cylinder: radius and height must be > 0, got {self.radius}, {self.height}")
        if math.sqrt(sum(float(c) * float(c) for c in self.quaternion)) < 1e-9:
            raise ValueError("cylinder: quaternion must be non-zero")

    @classmethod
    def create(cls, position: ArrayLike, quaternion: ArrayLike, radius: float, height: float,
               present: bool = True) -> Cylinder:
        """Build from array-likes (converted to plain floats), validating when present."""
        p = [float(v) for v in np.asarray(position, dtype=float).reshape(-1)]
        q = [float(v) for v in np.asarray(quaternion, dtype=float).reshape(-1)]
        if len(p) != 3 or len(q) != 4:
            raise ValueError(f"cylinder: position needs 3 numbers and quaternion 4, got {len(p)} and {len(q)}")
        return cls((p[0], p[1], p[2]), (q[0], q[1], q[2], q[3]), float(radius), float(height), bool(present))

    @property
    def axis(self) -> FloatArray:
        """Unit direction of the axis in the world frame."""
        return np.asarray(matrix_from_quat(np.asarray(self.quaternion))[:, 2], dtype=float)

    def in_frame(self, origin: FloatArray, rotation: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Axis point and unit direction in a frame with ``origin`` and ``rotation`` (columns = its axes in W)."""
        return (rotation.T @ (np.asarray(self.position) - origin), rotation.T @ self.axis)


@dataclass(frozen=True)
class ContactParameters:
    """Tunables of the contact model (from config/sim_backend.yaml).

    Attributes
    ----------
    margin : gap (m) below which a link's constraint is included (speculative contact), > 0
    erp : fraction of an existing penetration removed per step, in (0, 1]
    report_distance : gap (m) below which a touching link is reported even without force, >= 0
    geometry_every : full geometry (chains, distances, Jacobian) on every this-many-th physics step,
        the steps between reuse it linearized (1 = every step)
    """

    margin: float
    erp: float
    report_distance: float
    geometry_every: int = 1

    def __post_init__(self) -> None:
        if not (self.margin > 0.0 and math.isfinite(self.margin)):
            raise ValueError(f"contact: margin must be > 0, got {self.margin}")
        if not 0.0 < self.erp <= 1.0:
            raise ValueError(f"contact: erp must be in (0, 1], got {self.erp}")
        if not (self.report_distance >= 0.0 and math.isfinite(self.report_distance)):
            raise ValueError(f"contact: report_distance must be >= 0, got {self.report_distance}")
        if not (isinstance(self.geometry_every, int) and self.geometry_every >= 1):
            raise ValueError(f"contact: geometry_every must be an integer >= 1, got {self.geometry_every!r}")


@dataclass(frozen=True)
class Contact:
    """One link touching the object.

    Attributes
    ----------
    finger, link, joint : names (``index``, ``proximal``, ``index_mcp``)
    point_h : (3,) contact point on the object's surface, hand frame H (m)
    normal_force : estimated normal force (N), >= 0
    penetration : link-surface penetration (m), >= 0
    """

    finger: str
    link: str
    joint: str
    point_h: tuple[float, float, float]
    normal_force: float
    penetration: float


@dataclass(frozen=True)
class WorldContact:
    """One link (or the palm, or the thumb) touching the object, in the world frame.

    Attributes
    ----------
    finger, link, joint : names (``index``, ``proximal``, ``index_mcp``; the palm is finger
        ``palm``, link ``palm``, joint ``""``)
    point : (3,) contact point on the object's surface (world, m)
    normal_force : normal force (N), >= 0
    penetration : penetration depth (m), >= 0
    """

    finger: str
    link: str
    joint: str
    point: tuple[float, float, float]
    normal_force: float
    penetration: float


def solve_lcp(A: list[list[float]], b: list[float], first: tuple[int, ...] = (),
              tol: float = 1e-12) -> tuple[list[float], tuple[int, ...]]:
    """Solve a small LCP ``w = A x + b >= 0, x >= 0, x . w = 0`` exactly by enumerating active sets.

    Parameters
    ----------
    A : (n, n) symmetric positive semi-definite (a Delassus matrix), ``n <= 3``
    b : (n,)
    first : an active set to try first (the previous step's: contacts persist, so this usually
        answers at once); then every set from the smallest, in a fixed order, so the answer is
        deterministic. For a degenerate ``A`` with no exact solution, projected Gauss-Seidel.

    Returns
    -------
    x : (n,) the impulses
    active : the indices with ``x > 0`` solved for (empty when ``x = 0``)
    """
    n = len(b)
    if all(bi >= 0.0 for bi in b):
        return [0.0] * n, ()
    scale = tol * (1.0 + max(abs(v) for v in b))
    if first and max(first) < n:
        x = _try_active_set(A, b, first, tol, scale)
        if x is not None:
            return x, first
    for size in range(1, n + 1):
        for subset in itertools.combinations(range(n), size):
            x = _try_active_set(A, b, subset, tol, scale)
            if x is not None:
                return x, subset
    # Projected Gauss-Seidel fallback (converges for PSD A with a positive diagonal).
    x = [0.0] * n
    for _ in range(100):
        for i in range(n):
            if A[i][i] <= 0.0:
                continue
            w = b[i] + sum(A[i][j] * x[j] for j in range(n))
            x[i] = max(0.0, x[i] - w / A[i][i])
    return x, tuple(i for i in range(n) if x[i] > 0.0)


def _try_active_set(A: list[list[float]], b: list[float], subset: tuple[int, ...], tol: float,
                    scale: float) -> list[float] | None:
    """The LCP's solution with exactly ``subset`` active, or None when that set is not complementary."""
    x_s = _solve_small([[A[i][j] for j in subset] for i in subset], [-b[i] for i in subset])
    if x_s is None or min(x_s) < -tol:
        return None
    n = len(b)
    x = [0.0] * n
    for k, i in enumerate(subset):
        x[i] = x_s[k] if x_s[k] > 0.0 else 0.0
    for i in range(n):
        if i not in subset and b[i] + sum(A[i][j] * x[j] for j in subset) < -scale:
            return None
    return x


def _solve_small(M: list[list[float]], r: list[float]) -> list[float] | None:
    """Solve ``M x = r`` for n <= 3 by Cramer's rule; None when (numerically) singular."""
    n = len(r)
    if n == 1:
        a = M[0][0]
        return [r[0] / a] if a > 1e-300 else None
    if n == 2:
        (a, b), (c, d) = M
        det = a * d - b * c
        if abs(det) <= 1e-12 * (abs(a * d) + abs(b * c)) or det == 0.0:
            return None
        return [(r[0] * d - b * r[1]) / det, (a * r[1] - c * r[0]) / det]
    (a, b, c), (d, e, f), (g, h, i) = M
    co0, co1, co2 = e * i - f * h, f * g - d * i, d * h - e * g
    det = a * co0 + b * co1 + c * co2
    size = abs(a * co0) + abs(b * co1) + abs(c * co2)
    if det == 0.0 or abs(det) <= 1e-12 * size:
        return None
    r0, r1, r2 = r
    x0 = (r0 * co0 + b * (f * r2 - r1 * i) + c * (r1 * h - e * r2)) / det
    x1 = (a * (r1 * i - f * r2) + r0 * co1 + c * (d * r2 - r1 * g)) / det
    x2 = (a * (e * r2 - r1 * h) + b * (r1 * g - d * r2) + r0 * co2) / det
    return [x0, x1, x2]


_LEVI_CIVITA = np.zeros((3, 3, 3))
_LEVI_CIVITA[0, 1, 2] = _LEVI_CIVITA[1, 2, 0] = _LEVI_CIVITA[2, 0, 1] = 1.0
_LEVI_CIVITA[0, 2, 1] = _LEVI_CIVITA[2, 1, 0] = _LEVI_CIVITA[1, 0, 2] = -1.0


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """Cross product along the last axis (b broadcast to a's shape); faster than np.cross for small arrays."""
    return np.asarray(np.einsum("ijk,...j,...k->...i", _LEVI_CIVITA, a, np.broadcast_to(b, a.shape)))


@dataclass
class ContactState:
    """The contact solve of one physics step (raw arrays; :meth:`contacts` builds the report).

    Attributes
    ----------
    gap : (4, 3) link gaps (m), inf beyond the cylinder's height
    impulse : (4, 3) constraint impulses (N s), 0 where inactive
    closest, normal : (4, 3, 3) the links' closest points to the axis and the outward normals (H)
    dt : the step (s)
    """

    gap: FloatArray
    impulse: FloatArray
    closest: FloatArray
    normal: FloatArray
    dt: float
    thickness: FloatArray
    report_distance: float

    def contacts(self) -> list[Contact]:
        """Touching links: impulse > 0 or gap <= report_distance; point on the object surface (H)."""
        out: list[Contact] = []
        touching = (self.impulse > 0.0) | (self.gap <= self.report_distance)
        for f, k in zip(*np.nonzero(touching), strict=True):
            g = float(self.gap[f, k])
            p = self.closest[f, k] - (g + self.thickness[k]) * self.normal[f, k]
            finger = LONG_FINGERS[int(f)]
            out.append(Contact(finger, LINKS[int(k)], f"{finger}_{LINK_JOINTS[int(k)]}",
                               (float(p[0]), float(p[1]), float(p[2])), float(self.impulse[f, k]) / self.dt,
                               max(0.0, -g)))
        return out


def _rotation_z(angle: FloatArray) -> FloatArray:
    c, s = np.cos(angle), np.sin(angle)
    o, z = np.ones_like(angle), np.zeros_like(angle)
    return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2)


class ContactModel:
    """Finger chains, link-object gaps and the contact constraint solve for the four long fingers.

    Parameters
    ----------
    hand : HandModel
    params : ContactParameters

    Notes
    -----
    Abduction (not part of the planner's ``finger_fk``) rotates a finger's chain about the axis
    through its MCP along ``h = (cos rho, sin rho, 0)``, right-handed: positive abduction moves the
    extended finger toward -y_H. The state arrays are ``(4, 3)``: fingers index, middle, ring,
    little by (abd, mcp, pip), DIP = PIP.
    """

    def __init__(self, hand: HandModel, params: ContactParameters) -> None:
        self.hand = hand
        self.params = params
        self._canonical = Finger("canonical", np.zeros(3), 0.0)
        self._mcp = np.ascontiguousarray(hand.mcp_positions)          # (4, 3)
        rho = hand.rhos
        self._rz = _rotation_z(rho)                                   # (4, 3, 3)
        self._h = np.ascontiguousarray(self._rz[:, :, 0])             # (4, 3) abduction axes
        self._thick = np.asarray(hand.t[1:], dtype=float)              # (3,) t1, t2, t3
        self._reach = float(np.sum(hand.a)) + float(np.max(self._thick))
        self._abd_cache: FloatArray | None = None
        self._rot = self._rz.copy()
        self._warm = np.zeros((4, 3), dtype=bool)             # last step's active sets (LCP warm start)
        self._post_gap = np.full((4, 3), np.nan)              # predicted gaps after the last step (nan: no contact)
        self._lin: tuple[Any, ...] | None = None              # last full evaluation with contacts
        a1, a2, a3 = (float(x) for x in hand.a)
        self._lever = np.array([a1 + a2 + a3, a1 + a2 + a3, a2 + 2.0 * a3])  # max link-point motion per rad
        self._clear: tuple[FloatArray, FloatArray, FloatArray, float, float, float] | None = None
        self._radial_gap = np.full((4, 3), np.inf)
        self._k_ge1 = np.array([0.0, 1.0, 1.0])
        self._k_eq2 = np.array([0.0, 0.0, 1.0])

    # -- kinematics ---------------------------------------------------------------------------
    def rotations(self, abd: FloatArray) -> FloatArray:
        """Per-finger rotation ``Rz(rho) Rx(abd)`` from the canonical finger frame to H, (4, 3, 3)."""
        if self._abd_cache is None or not np.array_equal(abd, self._abd_cache):
            self._rot = np.matmul(self._rz, rotation_x(abd))
            self._abd_cache = abd.copy()
        return self._rot

    def chains(self, q: FloatArray) -> FloatArray:
        """MCP, PIP, DIP and TIP points of the four fingers in H, (4, 4, 3), for DOF ``q`` (4, 3)."""
        local = self.hand.finger_fk(self._canonical, q[:, 1], q[:, 2], q[:, 2])   # (4, 4, 3)
        rot = self.rotations(q[:, 0])
        return self._mcp[:, None, :] + np.matmul(local, np.transpose(rot, (0, 2, 1)))

    def gaps(self, q: FloatArray, axis_point: FloatArray, axis_dir: FloatArray, radius: float,
             height: float) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Link gaps to the cylinder surface.

        Returns
        -------
        gap : (4, 3) ``dist - (r + t_k)`` (m); ``inf`` where the closest point is beyond the height
        closest : (4, 3, 3) the links' closest points to the axis (H)
        normal : (4, 3, 3) unit outward normals from the axis to those points
        points : (4, 4, 3) the chains
        """
        pts = self.chains(q)
        dist, closest, _ = segment_axis_distance(pts[:, :-1], pts[:, 1:], axis_point, axis_dir)
        rel = closest - axis_point
        axial = rel @ axis_dir
        perp = rel - axial[..., None] * axis_dir
        normal = perp / np.maximum(dist, 1e-12)[..., None]
        gap = dist - (radius + self._thick)
        self._radial_gap = gap
        gap = np.where(np.abs(axial) <= 0.5 * height, gap, np.inf)
        return gap, closest, normal, pts

    @property
    def is_clear(self) -> bool:
        """Whether the last evaluation found every link beyond the margin (see :meth:`certainly_clear`)."""
        return self._clear is not None

    def forget_clearance(self) -> None:
        """Drop the clearance, linearization and warm start of earlier evaluations (scene or state reset)."""
        self._clear = None
        self._lin = None
        self._warm[:] = False
        self._post_gap[:] = np.nan

    def certainly_clear(self, q: FloatArray, axis_motion: float) -> bool:
        """Whether no link can be within the margin, given the fingers' DOF ``q`` and a bound on how far
        the object's axis has moved in H since the last evaluation that found every link clear."""
        ref = self._clear
        if ref is None:
            return False
        moved = float(np.max(np.abs(q - ref[0]) @ self._lever)) + axis_motion
        return ref[5] - moved >= self.params.margin

    def _clear_of(self, q: FloatArray, axis_point: FloatArray, axis_dir: FloatArray, radius: float,
                  height: float) -> bool:
        """Conservative advancement: certainly no link within the margin since the last narrow phase."""
        ref = self._clear
        if ref is None:
            return False
        q0, p0, u0, r0, h0, radial = ref
        if r0 != radius or h0 != height or not np.array_equal(u0, axis_dir):
            return False
        moved = float(np.max(np.abs(q - q0) @ self._lever)) + float(np.linalg.norm(axis_point - p0))
        return radial - moved >= self.params.margin

    def clearance(self, axis_point: FloatArray, axis_dir: FloatArray, radius: float, height: float) -> float:
        """Cheap broad phase: a lower bound on every link's distance to the (finite) cylinder (m).

        From the MCPs alone: a finger's links stay within ``a1 + a2 + a3 + max t`` of its MCP
        whatever its joint angles.
        """
        rel = self._mcp - axis_point
        axial = rel @ axis_dir
        d = np.sqrt(np.maximum(np.einsum("fi,fi->f", rel, rel) - axial * axial, 0.0))   # from the axis
        per_finger = np.maximum(d - (radius + self._reach), np.abs(axial) - (0.5 * height + self._reach))
        return float(np.min(per_finger))

    def jacobian(self, closest: FloatArray, normal: FloatArray, pts: FloatArray) -> FloatArray:
        """Gap Jacobian ``dg/dq``, (4 fingers, 3 links, 3 dofs: abd, mcp, pip-dip pair), from :meth:`gaps`' output.

        The closest point's velocity along the outward normal: a joint of axis ``w`` through a point
        at offset ``d`` from it contributes ``n . (w x d) = w . (d x n)``; the pair's coordinate turns
        both the PIP and (1:1) the DIP. Uses the rotations of the last :meth:`chains` call.
        """
        flex_axis = self._rot[:, :, 1]                                # (4, 3)
        offsets = closest[:, None, :, :] - pts[:, :3, None, :]         # (finger, pivot, link, 3)
        c = _cross(offsets, normal[:, None, :, :])
        flex = np.einsum("fpki,fi->fpk", c, flex_axis)
        jac = np.empty((4, 3, 3))
        jac[:, :, 0] = np.einsum("fki,fi->fk", c[:, 0], self._h)
        jac[:, :, 1] = flex[:, 0]
        jac[:, :, 2] = flex[:, 1] * self._k_ge1 + flex[:, 2] * self._k_eq2
        return jac

    # -- constraint solve ---------------------------------------------------------------------
    def resolve(self, q: FloatArray, v_free: FloatArray, inv_inertia: FloatArray, dt: float,
                axis_point: FloatArray, axis_dir: FloatArray, radius: float,
                height: float, relinearize: bool = True) -> tuple[FloatArray, ContactState | None]:
        """Apply the contact constraints to one step's free velocities.

        Parameters
        ----------
        q : (4, 3) DOF positions at the start of the step
        v_free : (4, 3) velocities after the step's torques, damping and friction
        inv_inertia : (4, 3) how an impulse changes each DOF's velocity (``1 / (I + dt b)``)
        dt : step (s)
        axis_point, axis_dir, radius, height : the cylinder in H (unit ``axis_dir``)
        relinearize : False reuses the last full evaluation's normals and Jacobian (when it had
            contacts, for the same cylinder) and predicts the gaps to first order,
            ``g = g0 + J (q - q0) - n . (o - o0)``; the error is second order in one step's motion
            (about 1e-7 m at 1 kHz), and it saves the chains and distances of every other step.

        Returns
        -------
        v : (4, 3) constrained velocities (``v_free`` itself when no link is within the margin)
        state : the solve's :class:`ContactState`, or None when no link is within the margin
        """
        lin = self._lin
        if (not relinearize and lin is not None and lin[6] == radius and lin[7] == height
                and np.array_equal(lin[8], axis_dir)):
            q0, o0, gap0, jac_full, closest, normal = lin[:6]
            gap = gap0 + np.einsum("fkd,fd->fk", jac_full, q - q0) - np.einsum("fki,i->fk", normal, axis_point - o0)
            active = gap < self.params.margin
            if not active.any():
                self._warm[:] = False
                self._post_gap[:] = np.nan
                return v_free, None
            jac = jac_full.copy()
        else:
            self._lin = None
            if self._clear_of(q, axis_point, axis_dir, radius, height):
                self._warm[:] = False
                self._post_gap[:] = np.nan
                return v_free, None
            far = self.clearance(axis_point, axis_dir, radius, height)
            if far > self.params.margin:
                self._warm[:] = False
                self._post_gap[:] = np.nan
                self._clear = (q.copy(), axis_point.copy(), axis_dir.copy(), radius, height, far)
                return v_free, None
            gap, closest, normal, pts = self.gaps(q, axis_point, axis_dir, radius, height)
            active = gap < self.params.margin
            if not active.any():
                self._warm[:] = False
                self._post_gap[:] = np.nan
                # Remember how far every link is from the (infinite) cylinder: until the fingers and
                # the axis have moved by more than that, no link can come within the margin.
                radial = np.min(self._radial_gap)
                self._clear = (q.copy(), axis_point.copy(), axis_dir.copy(), radius, height, float(radial))
                return v_free, None
            self._clear = None
            jac = self.jacobian(closest, normal, pts)
            self._lin = (q.copy(), axis_point.copy(), gap, jac.copy(), closest, normal, radius, height,
                         axis_dir.copy())
        jac[~active] = 0.0
        # Target gap after the step: 0, or, for a link that already penetrated after the previous
        # step, (1 - erp) of that penetration. For a link in contact the previous step that is its
        # predicted gap then, so penetration made by this step's arm motion (gaps are taken at the
        # new arm pose) goes at once: the fingers give way as the hand pushes on. A link that was
        # not in contact and penetrates (an object placed into the hand) recovers gradually.
        prior = np.minimum(np.where(np.isnan(self._post_gap), gap, self._post_gap), 0.0)
        target = (1.0 - self.params.erp) * prior
        bias = np.where(active, gap - target, 0.0) / dt     # inactive links (gap maybe inf) play no part
        A = np.matmul(jac * inv_inertia[:, None, :], np.transpose(jac, (0, 2, 1)))
        b = np.einsum("fkd,fd->fk", jac, v_free) + bias
        lam = self._solve(A, b, active)
        v = v_free + inv_inertia * np.einsum("fk,fkd->fd", lam, jac)
        self._post_gap = np.where(active, gap + dt * np.einsum("fkd,fd->fk", jac, v), np.nan)
        return v, ContactState(gap, lam, closest, normal, dt, self._thick, self.params.report_distance)

    def _solve(self, A: FloatArray, b: FloatArray, active: NDArray[np.bool_]) -> FloatArray:
        """Per-finger LCPs: first all fingers at once with last step's active sets, then exactly per finger."""
        tol = 1e-12
        warm = self._warm & active
        mask = warm.astype(float)
        M = A * (mask[:, :, None] * mask[:, None, :]) + np.eye(3) * (1.0 - mask)[:, None, :]
        x = np.zeros((4, 3))
        try:
            x = np.linalg.solve(M, np.where(warm, -b, 0.0)[..., None])[..., 0]
            w = np.einsum("fkl,fl->fk", A, x) + b
            scale = tol * (1.0 + np.max(np.abs(b), axis=1, keepdims=True))
            ok = np.all((x >= -tol) | ~warm, axis=1) & np.all((w >= -scale) | ~active | warm, axis=1)
            x = np.where(warm, np.maximum(x, 0.0), 0.0)
        except np.linalg.LinAlgError:
            ok = np.zeros(4, dtype=bool)
        if ok.all():
            return x
        act = active.tolist()
        A_l, b_l = A.tolist(), b.tolist()
        for f in np.flatnonzero(~ok).tolist():
            links = [k for k in range(3) if act[f][k]]
            x[f] = 0.0
            if not links:
                continue
            Af, bf = A_l[f], b_l[f]
            xs, used = solve_lcp([[Af[i][j] for j in links] for i in links], [bf[i] for i in links])
            self._warm[f] = False
            for i, k in enumerate(links):
                x[f, k] = xs[i]
            for i in used:
                self._warm[f, links[i]] = True
        # Next step starts from this step's active sets.
        self._warm = x > 0.0
        return x

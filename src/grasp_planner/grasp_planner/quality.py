"""Grasp quality of point contacts on an object: the Ferrari-Canny epsilon and volume (GraspIt!).

Definition (the issue's, as GraspIt! computes its L1 quality):

- each contact i has a point ``p_i`` on the object's surface and the unit surface normal ``n_i``
  pointing *out* of the object; the finger pushes along ``-n_i`` with a unit normal force;
- Coulomb friction of coefficient ``mu``; the cone is linearized with ``n_edges`` (8) edges
  ``f_ij = -n_i + mu (cos b_j s_i + sin b_j (n_i x s_i))``, ``b_j = 2 pi j / n_edges``, where
  ``s_i`` is the object's axis projected onto the contact's tangent plane (any tangent when the
  axis is along the normal): the phase of the edges is part of the definition (it changes
  epsilon by up to 50 %);
- the wrench of an edge is ``(f_ij, (p_i - c) x f_ij / rho)`` with ``c`` the object's centre and
  ``rho`` the torque scale (:func:`torque_scale`: the largest distance from the centre to the
  surface within the object's height, the radius when the height is unknown);
- the grasp wrench space is the convex hull of all edge wrenches (L1); ``epsilon`` is the radius of
  the largest ball about the origin inside it, ``volume`` its 6-D volume, ``force_closure`` whether
  the origin lies strictly inside. A degenerate set (fewer than 7 wrenches, or all in a
  hyperplane) has ``epsilon`` 0, ``force_closure`` false and volume 0; the origin outside or on
  the hull gives ``epsilon`` 0 (the volume is still the hull's).

The hull is computed by qhull (scipy's wrapper, options ``Qx``, scipy's default for 6-D, not
triangulated: :func:`wrench_hull`) without ``QJ`` (joggling would make a flat set look closed) and
without ``Qbb`` (which rescales a coordinate); epsilon is the smallest distance from the origin to
a facet plane (qhull's facet equations, in the input's coordinates), oriented with the wrenches'
centroid inside.

Pure numpy/scipy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]

#: qhull options: exact pre-merges for 5-D and up (Qx). Deliberately neither QJ nor Qbb (module docstring).
QHULL_OPTIONS = "Qx"
#: Relative size below which a singular value of the centred wrenches counts as zero (numerical).
_RANK_TOL = 1e-10


@dataclass(frozen=True)
class GraspQuality:
    """The quality of a contact set (see the module docstring).

    Attributes
    ----------
    mu : float
        Friction coefficient used.
    torque_scale : float
        ``rho`` (m) dividing the torques.
    epsilon : float
        Ferrari-Canny epsilon (L1), in units of the unit normal force.
    volume : float
        Volume of the grasp wrench space.
    force_closure : bool
    n_contacts : int
    """

    mu: float
    torque_scale: float
    epsilon: float
    volume: float
    force_closure: bool
    n_contacts: int


def check_mu(mu: float) -> float:
    """``mu`` as a float; raises ``ValueError`` unless it is finite and >= 0."""
    try:
        m = float(mu)
    except (TypeError, ValueError):
        raise ValueError(f"the friction coefficient mu must be a number >= 0, got {mu!r}") from None
    if not (math.isfinite(m) and m >= 0.0):
        raise ValueError(f"the friction coefficient mu must be a finite number >= 0, got {m}")
    return m


def torque_scale(radius: float, height: float = 0.0) -> float:
    """The torque scale of a cylinder about its centre: ``sqrt(r^2 + (h/2)^2)``, ``r`` when ``h`` is 0."""
    r, h = float(radius), float(height)
    return math.hypot(r, 0.5 * h) if h > 0.0 else r


def friction_edges(normals: ArrayLike, axis: ArrayLike, mu: float, n_edges: int = 8) -> Array:
    """The linearized friction cone edges of each contact, (N, n_edges, 3) (module docstring)."""
    n = np.atleast_2d(np.asarray(normals, dtype=float))
    n = n / np.linalg.norm(n, axis=-1, keepdims=True)
    u = np.asarray(axis, dtype=float).reshape(3)
    s = u[None, :] - (n @ u)[:, None] * n
    norm = np.linalg.norm(s, axis=-1)
    bad = norm < 1e-9
    if np.any(bad):  # axis along the normal: any tangent (the first that is not parallel to it)
        alt = np.where(np.abs(n[bad, 0:1]) < 0.9, np.array([[1.0, 0.0, 0.0]]), np.array([[0.0, 1.0, 0.0]]))
        s[bad] = alt - np.sum(alt * n[bad], axis=-1, keepdims=True) * n[bad]
        norm[bad] = np.linalg.norm(s[bad], axis=-1)
    s = s / norm[:, None]
    t = np.cross(n, s)
    b = 2.0 * math.pi * np.arange(n_edges) / n_edges
    cb, sb = np.cos(b)[None, :, None], np.sin(b)[None, :, None]
    return -n[:, None, :] + mu * (cb * s[:, None, :] + sb * t[:, None, :])


def contact_wrenches(points: ArrayLike, normals: ArrayLike, center: ArrayLike, axis: ArrayLike, mu: float,
                     scale: float, n_edges: int = 8) -> Array:
    """Every edge wrench ``(f, (p - c) x f / rho)`` of the contacts, (N * n_edges, 6)."""
    p = np.atleast_2d(np.asarray(points, dtype=float))
    f = friction_edges(normals, axis, mu, n_edges)
    arm = (p - np.asarray(center, dtype=float).reshape(1, 3))[:, None, :]
    tau = np.cross(np.broadcast_to(arm, f.shape), f) / scale
    return np.concatenate([f, tau], axis=-1).reshape(-1, 6)


def wrench_hull(W: Array) -> tuple[Array, float]:
    """The facet planes ``(F, 7)`` and the volume of the convex hull of ``W`` (qhull, :data:`QHULL_OPTIONS`).

    The hull is not triangulated: ``scipy.spatial.ConvexHull`` always adds ``Qt``, which splits each
    facet holding more than 6 wrenches into simplices (a friction cone's 8 edges lie in a plane, so
    most facets of a grasp do: about 5,000 simplices for 2,800 planes) and costs about a quarter of
    the time. The planes and the volume (qhull sums, per facet, the cones from its centrum over its
    ridges) are the same to rounding: 4e-15 relative on the cases of the design note. scipy's own
    qhull wrapper (``scipy.spatial._qhull``, the one under ``ConvexHull``) gives the untriangulated
    hull; without it (another scipy) ``ConvexHull`` is used.
    """
    try:
        from scipy.spatial._qhull import _Qhull
    except ImportError:  # pragma: no cover - another scipy layout
        _Qhull = None
    if _Qhull is not None:
        q = _Qhull(b"i", np.ascontiguousarray(W), QHULL_OPTIONS.encode(), required_options=b"")
        try:
            volume, _ = q.volume_area()
            _, eq = q.get_hull_facets()
        finally:
            q.close()
        return np.asarray(eq, dtype=float), float(volume)
    from scipy.spatial import ConvexHull  # pragma: no cover

    hull = ConvexHull(W, qhull_options=QHULL_OPTIONS)  # pragma: no cover
    return hull.equations, float(hull.volume)  # pragma: no cover


def hull_quality(wrenches: ArrayLike) -> tuple[float, float, bool]:
    """``(epsilon, volume, force_closure)`` of the convex hull of 6-D wrenches (module docstring).

    Never raises for a degenerate set: it gives ``(0.0, 0.0, False)``.
    """
    from scipy.spatial import QhullError

    W = np.asarray(wrenches, dtype=float).reshape(-1, 6)
    if W.shape[0] < 7 or not np.all(np.isfinite(W)):
        return 0.0, 0.0, False
    centred = W - W.mean(axis=0)
    sv = np.linalg.svd(centred, compute_uv=False)
    if sv[-1] <= _RANK_TOL * max(sv[0], 1e-300):
        return 0.0, 0.0, False
    try:
        equations, volume = wrench_hull(W)
    except (QhullError, ValueError):
        return 0.0, 0.0, False
    normal, offset = equations[:, :6], equations[:, 6]  # normal . x + offset = 0 on a facet
    inside = W.mean(axis=0)
    flip = normal @ inside + offset > 0.0  # qhull's normals point outward; make sure of it
    dist = np.where(flip, offset, -offset) / np.linalg.norm(normal, axis=1)  # > 0: origin on the inner side
    eps = float(np.min(dist))
    scale = float(np.max(np.abs(W)))
    if eps <= _RANK_TOL * scale:
        return 0.0, volume, False
    return eps, volume, True


def grasp_quality(points: ArrayLike, normals: ArrayLike, center: ArrayLike, axis: ArrayLike, mu: float,
                  scale: float, n_edges: int = 8) -> GraspQuality:
    """The :class:`GraspQuality` of point contacts on an object.

    Parameters
    ----------
    points, normals : array_like, (N, 3)
        Contact points on the surface and unit normals out of the object (any frame, the same for all).
    center, axis : array_like, (3,)
        The object's centre (torques are taken about it) and its axis direction.
    mu : float
        Coulomb friction coefficient, >= 0.
    scale : float
        Torque scale (m), > 0 (:func:`torque_scale`).
    n_edges : int
        Friction cone edges (8 by the definition).

    Raises
    ------
    ValueError
        A negative or non-finite ``mu``, a non-positive scale, or malformed arrays.
    """
    m = check_mu(mu)
    rho = float(scale)
    if not (math.isfinite(rho) and rho > 0.0):
        raise ValueError(f"the torque scale must be a finite number > 0 m, got {rho}")
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    nrm = np.asarray(normals, dtype=float).reshape(-1, 3)
    if p.shape != nrm.shape:
        raise ValueError(f"{p.shape[0]} contact point(s) but {nrm.shape[0]} normal(s)")
    if p.shape[0] == 0:
        return GraspQuality(m, rho, 0.0, 0.0, False, 0)
    W = contact_wrenches(p, nrm, center, axis, m, rho, n_edges)
    eps, vol, fc = hull_quality(W)
    return GraspQuality(m, rho, eps, vol, fc, int(p.shape[0]))

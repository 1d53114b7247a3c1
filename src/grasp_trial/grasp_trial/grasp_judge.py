"""The trial's judgement of its grasp: planned against reached contacts, quality and joint angles.

From a trial's recording only (the plan event, the hand's joint states and the backend's contact
stream): the formulation and whether the plan was feasible; the planned contacts (the plan's: the
palm and every link within the contact tolerance) and the reached ones (the links in contact in the
backend's last contact sample at or before the grasp's end, and the palm when the arm brought the
CMC within the contact tolerance of its plan: the simulation does not model the palm's contact);
the grasp quality of both sets with the plan's mu and torque scale (reached normals from the
cylinder's geometry at the backend's contact points); the largest |planned - reached| joint angle
and the status: ``reached as planned`` when it is within the tolerance, else ``stopped short of
the plan`` (every joint off by more is short of it) or ``off the plan``, with the joints and degrees.
An engine that reports the palm's contact (MuJoCo) gives the reached palm contact itself. Pure: numpy and the planner's quality code.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from grasp_planner.contacts import PALM, surface_contact
from grasp_planner.quality import grasp_quality

from grasp_trial.trial_config import FINGER_ORDER


def grasp_targets(joints: dict[str, float], feasible: bool, squeeze: float,
                  limits: dict[str, tuple[float, float]], mcp_squeeze: float | None = None) -> dict[str, float]:
    """The hand's joint targets for a plan: its joints, and for a feasible plan (links on the surface,
    none inside) each long finger's PIP and DIP ``squeeze`` rad further and its MCP ``mcp_squeeze``
    (default ``squeeze``) further (within the joint limits), so that the links press on the object
    where the plan puts them instead of stopping in the friction dead band just short of it.
    ``limits``: per joint name (rad)."""
    if not feasible or squeeze <= 0.0:
        return dict(joints)
    out = dict(joints)
    for f in FINGER_ORDER:
        for j in ("mcp", "pip", "dip"):
            name = f"{f}_{j}"
            if name in out:
                lo, hi = limits[name]
                more = squeeze if j != "mcp" or mcp_squeeze is None else mcp_squeeze
                out[name] = min(max(out[name] + more, lo), hi) if lo <= out[name] <= hi else out[name]
    return out


def mcp_squeeze_key(engine: str | None) -> str:
    """The trial parameter with the MCPs' squeeze: ``grasp_squeeze_deg`` on an object fixed in the world
    (the builtin engine's), ``grasp_squeeze_mcp_deg`` on one that can move (MuJoCo's, the lab's).

    A squeezed MCP loads the proximal link, whose contact normal on the plan's grasps points along the
    palm toward the wrist and off the palm (about (+0.4, -0.9) in (x_H, z_H), case A): on a free object
    that force is not held by the palm's friction, and the object rolls or slides toward the wrist
    (about 1.2 mm in case A) while the MCPs follow it past their plan. The PIP's squeeze loads the
    distal link along its normal, mostly into the palm, which the palm holds."""
    return "grasp_squeeze_deg" if engine == "builtin" else "grasp_squeeze_mcp_deg"


REACHED = "reached as planned"
SHORT = "stopped short of the plan"
PAST = "off the plan"
"""Some joint ended beyond its planned angle by more than the tolerance (e.g. a hand yielding on the arm)."""


def final_contacts(contacts: list[tuple[float, list[dict[str, Any]]]], t_end: float,
                    window: float) -> list[dict[str, Any]]:
    """Every link in contact in a sample of the last ``window`` s up to ``t_end`` (its latest sample)."""
    by_link: dict[tuple[str, str], dict[str, Any]] = {}
    for t, cs in contacts:
        if t_end - window <= t <= t_end:
            for c in cs:
                by_link[(str(c["finger"]), str(c["link"]))] = c
    return list(by_link.values())


def _quality(points: list[list[float]], normals: list[list[float]], center: np.ndarray, axis: np.ndarray,
             mu: float, scale: float, n_edges: int) -> dict[str, Any]:
    q = grasp_quality(np.array(points).reshape(-1, 3), np.array(normals).reshape(-1, 3), center, axis, mu, scale,
                      n_edges)
    return {"mu": q.mu, "torque_scale_m": q.torque_scale, "epsilon": q.epsilon, "volume": q.volume,
            "force_closure": q.force_closure, "contacts": q.n_contacts}


def grasp_section(plan: dict[str, Any], trial: dict[str, Any], fingers: dict[str, Any],
                  contacts: list[tuple[float, list[dict[str, Any]]]], t_end: float, cmc_error_m: float | None,
                  tolerance_deg: float, contact_tolerance: float, n_edges: int,
                  window: float) -> tuple[dict[str, Any], list[str]]:
    """The report's ``grasp`` section and its warnings.

    Parameters
    ----------
    plan : the plan event (``grasp-plan --json``'s keys); trial : the trial's configuration (object)
    fingers : the report's per-finger entries (``difference_deg``)
    contacts : ``(t, [contact dicts with finger, link, point])`` of the backend's stream
    t_end : the grasp's end, s; cmc_error_m : reached minus planned CMC in the arm's plane (None: unknown)
    tolerance_deg : largest |planned - reached| of a grasp "reached as planned"
    contact_tolerance : m; n_edges : friction cone edges
    window : s: the reached contacts are the links in contact in any sample of the last ``window`` s
    """
    center = np.asarray(trial.get("object_position", [0.0, 0.0, 0.0]), dtype=float)
    axis = np.asarray(trial.get("object_axis", [0.0, 0.0, 1.0]), dtype=float)
    axis = axis / np.linalg.norm(axis)
    radius = float(trial.get("radius", math.nan))
    q_plan = plan.get("quality") or {}
    mu = float(q_plan.get("mu", math.nan))
    scale = float(q_plan.get("torque_scale_m", math.nan))
    planned = [c for c in plan.get("contacts", [])]
    out: dict[str, Any] = {
        "formulation": plan.get("formulation"),
        "feasible": plan.get("feasible"),
        "planned_contacts": [f"{c['finger']}_{c['link']}" if c["finger"] != PALM else PALM for c in planned],
        "planned_quality": {k: q_plan.get(k) for k in ("mu", "torque_scale_m", "epsilon", "volume", "force_closure")}
        | {"contacts": len(planned)},
    }
    warnings: list[str] = []
    last = final_contacts(contacts, t_end, window) if math.isfinite(t_end) else []
    reached_names: list[str] = []
    points: list[list[float]] = []
    normals: list[list[float]] = []
    palm = next((c for c in planned if c["finger"] == PALM), None)
    backend_palm = any(str(c["finger"]) == PALM for c in last)  # an engine that models the palm's contact
    if palm is not None and not backend_palm and cmc_error_m is not None and cmc_error_m <= contact_tolerance:
        reached_names.append(PALM)
        points.append(list(palm["point_m"]))
        normals.append(list(palm["normal"]))
    for c in sorted(last, key=lambda c: (FINGER_ORDER.index(c["finger"]) if c["finger"] in FINGER_ORDER else 9,
                                         str(c["link"]))):
        p = c.get("point")
        if p is None or not math.isfinite(radius):
            continue
        sp, n = surface_contact(np.asarray(p, dtype=float), center, axis, radius)
        reached_names.append(PALM if c["finger"] == PALM else f"{c['finger']}_{c['link']}")
        points.append(sp.tolist())
        normals.append(n.tolist())
    out["reached_contacts"] = reached_names
    if math.isfinite(mu) and math.isfinite(scale) and scale > 0.0:
        out["reached_quality"] = _quality(points, normals, center, axis, mu, scale, n_edges)
    diffs = {f"{f}_{j}": float(v["difference_deg"][j]) for f, v in fingers.items() if "difference_deg" in v
             for j in ("mcp", "pip", "dip")}
    if diffs:
        worst = max(diffs, key=lambda k: abs(diffs[k]))
        out["largest_difference_deg"] = abs(diffs[worst])
        out["largest_difference_joint"] = worst
        off = {k: v for k, v in diffs.items() if abs(v) > tolerance_deg}
        out["tolerance_deg"] = tolerance_deg
        short = all(v < 0.0 for v in off.values())
        out["status"] = REACHED if not off else (SHORT if short else PAST)
        if off:
            what = "stopped on contact short of its plan" if short else "ended off its plan (past it at some joints)"
            warnings.append(f"the hand {what}: "
                            + ", ".join(f"{k} {v:+.1f} deg" for k, v in sorted(off.items(), key=lambda kv: -abs(kv[1])))
                            + f" (tolerance {tolerance_deg:g} deg)")
    return out, warnings


def render_grasp(g: dict[str, Any]) -> list[str]:
    """The ``grasp`` section as Markdown lines."""
    if not g:
        return []

    def q(d: dict[str, Any] | None) -> str:
        if not d or d.get("epsilon") is None:
            return "-"
        return (f"epsilon {d['epsilon']:.4f}, volume {d['volume']:.4g}, force closure "
                f"{'yes' if d['force_closure'] else 'no'} ({d.get('contacts', 0)} contacts)")

    lines = ["## Grasp", "",
             f"- formulation {g.get('formulation')}; plan feasible: {'yes' if g.get('feasible') else 'no'}",
             f"- status: **{g.get('status', '-')}**"
             + (f" (largest |planned - reached| {g['largest_difference_deg']:.2f} deg at {g['largest_difference_joint']},"
                f" tolerance {g['tolerance_deg']:g} deg)" if "largest_difference_deg" in g else ""),
             "", "| | contacts | quality |", "|---|---|---|",
             f"| planned | {', '.join(g.get('planned_contacts', [])) or 'none'} | {q(g.get('planned_quality'))} |",
             f"| reached | {', '.join(g.get('reached_contacts', [])) or 'none'} | {q(g.get('reached_quality'))} |"]
    mu = (g.get("planned_quality") or {}).get("mu")
    scale = (g.get("planned_quality") or {}).get("torque_scale_m")
    if mu is not None and scale is not None:
        lines += ["", f"Quality with mu {mu:g} and torque scale {1e3 * scale:.1f} mm (reached: the backend's "
                  "contact points, normals from the cylinder, the palm where the arm placed it)."]
    return lines + [""]

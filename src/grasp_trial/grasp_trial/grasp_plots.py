"""The grasp's geometry and the arm's reach as plots (matplotlib, Agg; used by :mod:`grasp_trial.plots`).

``grasp_geometry.png``: per finger, the planned (top row) and the reached (bottom row) chain in the
plane normal to the object's axis, each link drawn as the capsule of its thickness, the object,
the palm surface and the MCP axes (x_H = 0 is the MCP axes' plane, so the x axis's zero is that
line), and the contacts with their normals out of the object (planned: the plan's; reached: the
backend's contact stream at the grasp's end). ``arm_reach.png``: the arm's workspace (as CMC
positions) with the object, the desired and the measured CMC path and the hand's outline (palm and
middle finger, seen from above) at the reach's start and at the trial's end; the CMC speed and the
tracking error against time. Legends sit outside the data.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from grasp_common.arm_model import ArmModel  # noqa: E402
from grasp_common.geometry import matrix_from_quat  # noqa: E402
from grasp_common.hand_model import HandModel  # noqa: E402
from grasp_planner.contacts import PALM, surface_contact  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch, Polygon  # noqa: E402

from grasp_trial.grasp_judge import final_contacts  # noqa: E402
from grasp_trial.report import TrialData, arm_tracking, final_hand, trial_end  # noqa: E402
from grasp_trial.trial_config import FINGER_ORDER  # noqa: E402

COLORS = {"index": "tab:blue", "middle": "tab:orange", "ring": "tab:green", "little": "tab:red"}
NORMAL_MM = 10.0  # drawn length of a contact normal (mm): a plot's scale, not a model number


def _stadium(p: np.ndarray, q: np.ndarray, radius: float, n: int = 16) -> np.ndarray:
    """Outline of the 2-D capsule of ``radius`` around the segment p-q."""
    v = q - p
    ang = math.atan2(v[1], v[0]) if np.linalg.norm(v) > 0 else 0.0
    a1 = np.linspace(ang - math.pi / 2, ang + math.pi / 2, n)
    a2 = np.linspace(ang + math.pi / 2, ang + 3 * math.pi / 2, n)
    return np.vstack([q + radius * np.c_[np.cos(a1), np.sin(a1)], p + radius * np.c_[np.cos(a2), np.sin(a2)]])


class _Plane:
    """World or hand points to the plot's plane: x = x_H (mm), y = along the fingers from the object's axis (mm)."""

    def __init__(self, plan: dict[str, Any], hand: HandModel) -> None:
        alpha = float(plan.get("alpha_rad") or 0.0)
        self.origin = np.array([float(plan["palm_offset_m"]), hand.y_ref, float(plan["axis_distance_m"])])
        self.e2 = np.array([0.0, -math.sin(alpha), math.cos(alpha)])
        self.R = matrix_from_quat(np.asarray(plan["hand_orientation_xyzw"], dtype=float))
        self.cmc = np.asarray(plan["cmc_m"], dtype=float)

    def hand(self, p_h: np.ndarray) -> np.ndarray:
        rel = np.asarray(p_h, dtype=float) - self.origin
        return 1e3 * np.stack([rel[..., 0] + self.origin[0], rel @ self.e2], axis=-1)

    def world(self, p_w: np.ndarray) -> np.ndarray:
        return self.hand((np.asarray(p_w, dtype=float) - self.cmc) @ self.R)

    def direction(self, n_w: np.ndarray) -> np.ndarray:
        n_h = np.asarray(n_w, dtype=float) @ self.R
        d = np.array([n_h[0], n_h @ self.e2])
        norm = float(np.linalg.norm(d))
        return d / norm if norm > 0 else d


def _contacts_for(contacts: list[tuple[str, str, np.ndarray, np.ndarray]], finger: str,
                  ) -> list[tuple[str, str, np.ndarray, np.ndarray]]:
    return [c for c in contacts if c[0] in (finger, PALM)]


def plot_grasp_geometry(data: TrialData, hand: HandModel, path: Path, window: float = 0.1) -> Path:
    """``grasp_geometry.png`` (see the module docstring); ``window``: s of contact samples before the grasp's end."""
    plan = data.events["plan"]
    cfg = data.events["trial"]["config"]
    r = float(cfg["radius"])
    t = [float(v) for v in hand.t]
    plane = _Plane(plan, hand)
    center = np.asarray(cfg["object_position"], dtype=float)
    axis = np.asarray(cfg["object_axis"], dtype=float)
    axis = axis / np.linalg.norm(axis)
    final = final_hand(data)
    planned_c = [(str(c["finger"]), str(c["link"]), np.asarray(c["point_m"], float), np.asarray(c["normal"], float))
                 for c in plan.get("contacts", [])]
    reached_c = [c for c in planned_c if c[0] == PALM]
    for c in final_contacts(data.contacts, trial_end(data), window):
        p, n = surface_contact(np.asarray(c["point"], float), center, axis, r)
        reached_c.append((str(c["finger"]), str(c["link"]), p, n))
    rows = [("planned", [[plan["joints"][f"{f}_{j}"] for j in ("mcp", "pip", "dip")] for f in FINGER_ORDER], planned_c)]
    if final is not None:
        rows.append(("reached", [[float(final[data.hand.names.index(f"{f}_{j}")]) for j in ("mcp", "pip", "dip")]
                                 for f in FINGER_ORDER], reached_c))
    fig, axes = plt.subplots(len(rows), 4, figsize=(16, 4.2 * len(rows) + 1.0), sharex=True, sharey=True,
                             squeeze=False)
    theta = np.linspace(0.0, 2 * math.pi, 200)
    cx = 1e3 * (r + t[0])
    for i, (label, qs, contacts) in enumerate(rows):
        for k, f in enumerate(FINGER_ORDER):
            ax = axes[i][k]
            ax.fill(cx + 1e3 * r * np.cos(theta), 1e3 * r * np.sin(theta), color="0.82", zorder=1)
            ax.axvline(1e3 * t[0], color="k", lw=1.5, zorder=2)
            ax.axvline(0.0, color="k", lw=0.8, ls=":", zorder=2)
            q = qs[k]
            pts = plane.hand(np.asarray(hand.finger_fk(f, q[0], q[1], q[2])))
            for j in range(3):
                poly = _stadium(pts[j], pts[j + 1], 1e3 * t[j + 1])
                ax.add_patch(Polygon(poly, closed=True, facecolor=COLORS[f], edgecolor=COLORS[f], alpha=0.35, lw=1.0,
                                     zorder=3))
            ax.plot(pts[:, 0], pts[:, 1], "-o", color=COLORS[f], lw=1.2, ms=3, zorder=4)
            for _, _, p_w, n_w in _contacts_for(contacts, f):
                p2 = plane.world(p_w)
                d2 = plane.direction(n_w)
                ax.plot(p2[0], p2[1], "o", color="k", ms=4, zorder=6)
                ax.annotate("", xy=(p2[0] + NORMAL_MM * d2[0], p2[1] + NORMAL_MM * d2[1]), xytext=(p2[0], p2[1]),
                            arrowprops={"arrowstyle": "->", "color": "k", "lw": 1.0}, zorder=6)
            ax.set_title(f"{f}, {label}: MCP {math.degrees(q[0]):.1f}, PIP = DIP {math.degrees(q[1]):.1f} deg",
                         fontsize=9)
            ax.set_aspect("equal")
            ax.grid(alpha=0.3)
            if i == len(rows) - 1:
                ax.set_xlabel("x_H: palm normal, 0 at the MCP axes (mm)")
        axes[i][0].set_ylabel("along the fingers, from the object's axis (mm)")
    handles = [Patch(color="0.82", label=f"object (r = {1e3 * r:.1f} mm)"),
               Patch(facecolor="0.5", alpha=0.35, label="links: capsules of thickness t1, t2, t3"),
               Line2D([], [], color="k", lw=1.5, label=f"palm surface (x_H = t0 = {1e3 * t[0]:.1f} mm)"),
               Line2D([], [], color="k", lw=0.8, ls=":", label="MCP axes (x_H = 0)"),
               Line2D([], [], color="k", marker="o", ls="", ms=4, label="contact"),
               Line2D([], [], color="k", marker=r"$\rightarrow$", ls="", ms=10, label="normal, out of the object")]
    fig.legend(handles=handles, loc="lower center", ncol=6, fontsize=9, frameon=False)
    form = plan.get("formulation") or "paper"
    fig.suptitle(f"Grasp geometry, case {cfg.get('name', '')} ({form} formulation): projection along the object's "
                 "axis; planned (top) and reached (bottom)")
    fig.tight_layout(rect=(0.0, 0.05, 1.0, 0.97))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _hand_outline(hand: HandModel, q_middle: tuple[float, float, float]) -> list[np.ndarray]:
    """The palm (MCP plane to palm surface, CMC to the middle MCP) and the middle finger's links, in H."""
    t0 = float(hand.t[0])
    z_mcp = float(hand.fingers["middle"].mcp[2])
    palm = np.array([[0.0, 0.0, 0.0], [t0, 0.0, 0.0], [t0, 0.0, z_mcp], [0.0, 0.0, z_mcp], [0.0, 0.0, 0.0]])
    chain = np.asarray(hand.finger_fk("middle", *q_middle))
    return [palm, chain]


def plot_arm(data: TrialData, arm: ArmModel, path: Path, hand: HandModel | None = None) -> Path:
    """``arm_reach.png`` (see the module docstring)."""
    tr = arm_tracking(data, arm)
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(13, 5.6), gridspec_kw={"width_ratios": [1.1, 1.0]})
    if tr:
        (x0, x1), (y0, y1) = arm.workspace_x, arm.workspace_y
        box = np.array([arm.ee_to_cmc(np.array([x, y]))[:2] for x, y in ((x0, y0), (x1, y0), (x1, y1), (x0, y1))])
        ax1.add_patch(Polygon(1e3 * box, closed=True, facecolor="0.95", edgecolor="0.6", lw=0.8,
                              label="workspace (as CMC positions)"))
        obj = data.events["trial"]["config"]["object_position"]
        r = data.events["trial"]["config"]["radius"]
        ax1.add_patch(plt.Circle((1e3 * obj[0], 1e3 * obj[1]), 1e3 * r, color="0.6", label="object"))
        ax1.plot(1e3 * tr["desired"][:, 0], 1e3 * tr["desired"][:, 1], "k--", lw=1.5, label="desired path (quintic line)")
        ax1.plot(1e3 * tr["cmc"][:, 0], 1e3 * tr["cmc"][:, 1], color="tab:blue", lw=3, alpha=0.7, label="measured CMC")
        if hand is not None and data.hand.t.size:
            start_t = float(data.events.get("reach_goal", {}).get("start_s", 0.0))
            names = data.hand.names
            for when, label, color, cmc in (
                    (start_t, "hand at the start", "tab:purple", tr["cmc"][0]),
                    (trial_end(data), "hand at the end", "tab:green", tr["cmc"][-1])):
                qh = data.hand.at(when) if math.isfinite(when) else data.hand.position[-1]
                q = tuple(float(qh[names.index(f"middle_{j}")]) for j in ("mcp", "pip", "dip"))
                for n, part in enumerate(_hand_outline(hand, q)):  # type: ignore[arg-type]
                    w = cmc + part @ hand.R_WH.T
                    ax1.plot(1e3 * w[:, 0], 1e3 * w[:, 1], color=color, lw=2 if n else 1.5,
                             label=label if n == 0 else None)
        pad = 40.0
        ax1.set_xlim(1e3 * box[:, 0].min() - pad, 1e3 * box[:, 0].max() + pad)
        ax1.set_ylim(1e3 * box[:, 1].min() - pad, 1e3 * box[:, 1].max() + pad)
        ax1.set_aspect("equal")
        ax1.set_xlabel("x_W (mm)")
        ax1.set_ylabel("y_W (mm)")
        ax1.set_title("workspace, path and hand (seen from above)", fontsize=10)
        ax1.grid(alpha=0.3)
        ax1.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 1.0), frameon=False)
        ax2.plot(tr["t"], tr["desired_speed"], "k--", label="quintic")
        ax2.plot(tr["t"], tr["speed"], color="tab:blue", label="measured")
        ax2b = ax2.twinx()
        if "driver_error" in tr:  # as the driver computed it, from its feedback
            ax2b.plot(tr["driver_t"], 1e3 * tr["driver_error"], color="tab:red", lw=0.8, label="tracking error (driver)")
        else:
            ax2b.plot(tr["t"], 1e3 * tr["error"], color="tab:red", lw=0.8, label="tracking error")
        ax2b.set_ylabel("tracking error (mm)", color="tab:red")
        ax2.set_xlabel("time since the reach started (s)")
        ax2.set_ylabel("CMC speed (m/s)")
        lines = ax2.get_legend_handles_labels()
        lines_b = ax2b.get_legend_handles_labels()
        ax2.legend(lines[0] + lines_b[0], lines[1] + lines_b[1], fontsize=8, loc="upper center",
                   bbox_to_anchor=(0.5, -0.14), ncol=3, frameon=False)
        ax2.grid(alpha=0.3)
    fig.suptitle("Arm reach: quintic straight line under Cartesian PD torque control")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path

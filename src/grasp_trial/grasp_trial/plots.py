"""Plots of a trial (PNG, matplotlib's Agg backend): the paper's Figs 4 and 6 and the arm's reach."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from grasp_common.arm_model import ArmModel  # noqa: E402
from grasp_common.hand_model import HandModel  # noqa: E402

from grasp_trial.report import TrialData, arm_tracking, final_hand, hand_tracking  # noqa: E402
from grasp_trial.trial_config import FINGER_ORDER  # noqa: E402

COLORS = {"index": "tab:blue", "middle": "tab:orange", "ring": "tab:green", "little": "tab:red"}


def _wrap_plane(points_h: np.ndarray, origin: np.ndarray, alpha: float) -> np.ndarray:
    """Project hand-frame points onto the plane normal to the object axis (the note's step 1)."""
    e1 = np.array([1.0, 0.0, 0.0])
    e2 = np.array([0.0, -math.sin(alpha), math.cos(alpha)])
    rel = points_h - origin
    return np.stack([rel @ e1, rel @ e2], axis=-1)


def plot_grasp_geometry(data: TrialData, hand: HandModel, path: Path) -> Path:
    """Fig. 4: each finger's planned and reached chain around the cylinder, in the plane normal to its axis."""
    plan = data.events["plan"]
    cfg = data.events["trial"]["config"]
    r = float(cfg["radius"])
    alpha = float(plan.get("alpha_rad") or 0.0)
    origin = np.array([plan["palm_offset_m"], hand.y_ref, plan["axis_distance_m"]])
    final = final_hand(data)
    fig, axes = plt.subplots(1, 4, figsize=(16, 4.6), sharex=True, sharey=True)
    theta = np.linspace(0.0, 2 * math.pi, 200)
    for ax, f in zip(axes, FINGER_ORDER, strict=True):
        ax.fill(1e3 * r * np.cos(theta), 1e3 * r * np.sin(theta), color="0.85", label="object")
        for k, ls in ((1, ":"), (2, "--")):
            rr = r + float(hand.t[k])
            ax.plot(1e3 * rr * np.cos(theta), 1e3 * rr * np.sin(theta), ls, color="0.6", lw=0.8,
                    label=f"r + t{k}")
        # The MCP axes lie in the plane x_H = 0, t0 behind the palm surface that the object touches.
        ax.axvline(-1e3 * r, color="k", lw=1.5, label="palm surface")
        ax.axvline(-1e3 * (r + float(hand.t[0])), color="k", lw=0.8, ls=":", label="MCP axes (x_H = 0)")
        chains = [("planned", [plan["joints"][f"{f}_{j}"] for j in ("mcp", "pip", "dip")], "-", 1.0)]
        if final is not None:
            chains.append(("reached", [float(final[data.hand.names.index(f"{f}_{j}")]) for j in ("mcp", "pip", "dip")],
                           "--", 0.6))
        for label, q, ls, alpha_line in chains:
            pts = hand.finger_fk(f, q[0], q[1], q[2])
            xy = 1e3 * _wrap_plane(np.asarray(pts), origin, alpha)
            ax.plot(xy[:, 0], xy[:, 1], ls, marker="o", color=COLORS[f], alpha=alpha_line, lw=2,
                    label=f"{label} (MCP {math.degrees(q[0]):.1f}, PIP {math.degrees(q[1]):.1f} deg)")
        ax.set_title(f)
        ax.set_aspect("equal")
        ax.set_xlabel("x_H (mm, palm normal)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6, loc="lower left")
    axes[0].set_ylabel("along the fingers (mm)")
    fig.suptitle(f"Grasp geometry, case {cfg.get('name', '')}: r = {1e3 * r:.1f} mm (projection along the object axis)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_hand_tracking(data: TrialData, path: Path) -> Path:
    """Fig. 6: MCP and PIP tracking errors (desired cubic - measured) against time for every finger."""
    tr = hand_tracking(data)
    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    if tr:
        names = tr["names"]
        for ax, j in zip(axes, ("mcp", "pip"), strict=True):
            for f in FINGER_ORDER:
                ax.plot(tr["t"], np.degrees(tr["error"][:, names.index(f"{f}_{j}")]), color=COLORS[f], label=f)
            ax.set_ylabel(f"{j.upper()} error (deg)")
            ax.axvline(data.events["grasp_goal"]["duration_s"], color="k", ls=":", lw=0.8)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
    axes[-1].set_xlabel("time since the hand started closing (s)")
    fig.suptitle("Hand joint tracking errors (cubic trajectories, joint-space PD)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_arm(data: TrialData, arm: ArmModel, path: Path) -> Path:
    """The CMC's path in the arm's plane and its speed against the quintic's."""
    tr = arm_tracking(data, arm)
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 4.8))
    if tr:
        ax1.plot(1e3 * tr["desired"][:, 0], 1e3 * tr["desired"][:, 1], "k--", label="desired (straight line)")
        ax1.plot(1e3 * tr["cmc"][:, 0], 1e3 * tr["cmc"][:, 1], color="tab:blue", label="measured CMC")
        (x0, x1), (y0, y1) = arm.workspace_x, arm.workspace_y
        cx = [x0, x1, x1, x0, x0]
        cy = [y0, y0, y1, y1, y0]
        ee_box = np.array([arm.ee_to_cmc(np.array([x, y]))[:2] for x, y in zip(cx, cy, strict=True)])
        ax1.plot(1e3 * ee_box[:, 0], 1e3 * ee_box[:, 1], color="0.7", lw=0.8, label="workspace (as CMC)")
        obj = data.events["trial"]["config"]["object_position"]
        r = data.events["trial"]["config"]["radius"]
        ax1.add_patch(plt.Circle((1e3 * obj[0], 1e3 * obj[1]), 1e3 * r, color="0.8", label="object"))
        ax1.set_aspect("equal")
        ax1.set_xlabel("x_W (mm)")
        ax1.set_ylabel("y_W (mm)")
        ax1.legend(fontsize=8)
        ax1.grid(alpha=0.3)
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
        ax2.legend(fontsize=8, loc="upper right")
        ax2.grid(alpha=0.3)
    fig.suptitle("Arm reach: quintic straight line under Cartesian PD torque control")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def make_plots(data: TrialData, hand: HandModel, arm: ArmModel, folder: Path) -> list[Path]:
    """Every plot the data allows; returns the files written."""
    folder.mkdir(parents=True, exist_ok=True)
    out: list[Path] = []
    ev: dict[str, Any] = data.events
    if "plan" in ev and ev["plan"].get("success"):
        out.append(plot_grasp_geometry(data, hand, folder / "grasp_geometry.png"))
    if "grasp_goal" in ev:
        out.append(plot_hand_tracking(data, folder / "hand_tracking.png"))
    if "reach_goal" in ev:
        out.append(plot_arm(data, arm, folder / "arm_reach.png"))
    if ev.get("hold", {}).get("pulls"):
        out.append(plot_hold(ev["hold"], folder / "hold.png"))
    return out


def plot_hold(hold: dict[str, Any], path: Path) -> Path:
    """The hold test: the object's displacement relative to the palm against the pull force, per direction,
    and its drift under gravity alone."""
    fig, (ax, axg) = plt.subplots(1, 2, figsize=(13, 4.6), gridspec_kw={"width_ratios": [2, 1]})
    thr = 1e3 * float(hold["slip_threshold_m"])
    for pull in hold["pulls"]:
        s = np.asarray(pull["samples"], dtype=float).reshape(-1, 3)
        label = pull["direction"] + (f": slips at {pull['slip_force_n']:.1f} N" if pull["slipped"] else ": no slip")
        ax.plot(s[:, 1], 1e3 * s[:, 2], lw=1.5, label=label)
    ax.axhline(thr, color="k", ls="--", lw=0.8, label=f"slip threshold {thr:g} mm")
    ax.set_xlabel("pull force on the object's centre (N)")
    ax.set_ylabel("displacement relative to the palm (mm)")
    ax.set_yscale("symlog", linthresh=0.01)
    ax.set_ylim(bottom=0.0)
    ax.set_title(f"pulls from the state after the grasp ({hold['pull_rate_n_per_s']:g} N/s)")
    ax.legend(fontsize=8)
    g = np.asarray(hold.get("gravity", {}).get("samples", []), dtype=float).reshape(-1, 3)
    axg.plot(g[:, 0], 1e3 * g[:, 2], color="k")
    axg.axhline(thr, color="k", ls="--", lw=0.8)
    axg.set_yscale("symlog", linthresh=0.01)
    axg.set_ylim(bottom=0.0)
    axg.set_xlabel("time after the table is removed (s)")
    axg.set_ylabel("displacement (mm)")
    axg.set_title("gravity alone: " + ("held" if hold.get("held") else "NOT held"))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path

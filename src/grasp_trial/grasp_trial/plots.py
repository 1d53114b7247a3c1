"""Plots of a trial (PNG, matplotlib's Agg backend): the paper's Figs 4 and 6 and the arm's reach."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from grasp_common.arm_model import ArmModel  # noqa: E402
from grasp_common.hand_model import HandModel  # noqa: E402

from grasp_trial.grasp_plots import COLORS, plot_arm, plot_grasp_geometry  # noqa: E402
from grasp_trial.report import TrialData, hand_tracking  # noqa: E402
from grasp_trial.trial_config import FINGER_ORDER  # noqa: E402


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
        out.append(plot_arm(data, arm, folder / "arm_reach.png", hand))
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

"""The trial report: planned against reached values, laid out like the paper's Table I.

Everything here is computed from a trial's recording (its ``/trial/events`` and joint-state
topics), so the report of a live run and the one regenerated later from its MCAP file are the same
by construction. Pure: numpy and the models only.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from grasp_common.arm_model import ArmModel
from grasp_common.hand_model import JOINT_NAMES
from grasp_common.timelaw import PolynomialTrajectory
from numpy.typing import NDArray

from grasp_trial.grasp_judge import grasp_section, render_grasp
from grasp_trial.hold import hold_markdown, hold_section
from grasp_trial.trial_config import FINGER_ORDER

Array = NDArray[np.float64]
NS = 1_000_000_000


@dataclass
class Series:
    """A joint-state time series: times (s of the recording's clock), positions and velocities by joint."""

    t: Array
    names: list[str]
    position: Array  # (N, J)
    velocity: Array  # (N, J)

    def column(self, name: str) -> Array:
        return self.position[:, self.names.index(name)]

    def at(self, t: float) -> Array:
        """Positions of the last sample at or before ``t`` (the first sample before the series starts)."""
        i = int(np.searchsorted(self.t, t, side="right")) - 1
        return self.position[max(i, 0)]

    @classmethod
    def empty(cls, names: list[str]) -> Series:
        z = np.zeros((0, len(names)))
        return cls(np.zeros(0), names, z, z.copy())


def series_from_messages(messages: list[tuple[int, Any]], names: list[str], origin_ns: int = 0) -> Series:
    """Build a :class:`Series` from ``(log_time_ns, JointState)`` pairs, reordering joints by ``names``.

    The time of a sample is the message's header stamp when set, else its log time, minus
    ``origin_ns`` (subtracted in integer nanoseconds, so that runs shifted in time give equal series).
    A state re-sent with the same stamp (the lockstep backend's resend when an answer is late) is
    kept once.
    """
    ts, pos, vel = [], [], []
    for t_ns, msg in messages:
        index = {n: i for i, n in enumerate(msg.name)}
        if not all(n in index for n in names) or len(msg.position) != len(msg.name):
            continue
        stamp = msg.header.stamp.sec * NS + msg.header.stamp.nanosec
        ts.append(((stamp or t_ns) - origin_ns) / NS)
        p = np.asarray(msg.position, dtype=float)
        v = np.asarray(msg.velocity, dtype=float) if len(msg.velocity) == len(msg.name) else np.zeros(len(msg.name))
        pos.append([p[index[n]] for n in names])
        vel.append([v[index[n]] for n in names])
    if not ts:
        return Series.empty(names)
    order = np.argsort(np.asarray(ts), kind="stable")
    t = np.asarray(ts)[order]
    first = order[np.r_[True, np.diff(t) != 0.0]]
    return Series(np.asarray(ts)[first], list(names), np.asarray(pos)[first], np.asarray(vel)[first])


@dataclass
class TrialData:
    """What a report is made of: the trial's events and its recorded joint states."""

    events: dict[str, dict[str, Any]]
    arm: Series
    hand: Series
    contacts: list[tuple[float, list[dict[str, Any]]]] = field(default_factory=list)
    command_times: dict[str, Array] = field(default_factory=dict)
    """Per driver (``arm``, ``hand``): the stamps of its commands, s from the reach's start."""


def _deg(x: float) -> float:
    return math.degrees(x)


def trial_end(data: TrialData) -> float:
    """End of the trial (the grasp's, else the reach's result), s; +inf when it did not get that far."""
    for key in ("grasp_result", "reach_result"):
        if "end_s" in data.events.get(key, {}):
            return float(data.events[key]["end_s"])
    return math.inf


def final_hand(data: TrialData) -> Array | None:
    """Hand joint positions at the end of the trial (None without hand states)."""
    if data.hand.t.size == 0:
        return None
    end = trial_end(data)
    return data.hand.at(end) if math.isfinite(end) else data.hand.position[-1]


def hand_tracking(data: TrialData) -> dict[str, Any]:
    """Desired (cubic) against measured hand joints during the grasp; errors in rad, times from its start."""
    grasp = data.events.get("grasp_goal")
    if not grasp or data.hand.t.size == 0:
        return {}
    t0 = grasp["start_s"]
    duration = grasp["duration_s"]
    names = data.hand.names
    q0 = data.hand.at(t0)
    qf = q0.copy()
    for name, value in grasp["target"].items():
        if name in names:
            qf[names.index(name)] = value
    traj = PolynomialTrajectory(q0, qf, duration, "cubic", t0)
    mask = (data.hand.t >= t0) & (data.hand.t <= trial_end(data))
    if not mask.any():   # no hand state after the grasp's start (a trial cut short): nothing to compare
        return {}
    t = data.hand.t[mask]
    desired = traj.sample_many(t)[0]
    return {"t": t - t0, "desired": desired, "measured": data.hand.position[mask],
            "error": desired - data.hand.position[mask], "names": names}


def arm_tracking(data: TrialData, arm: ArmModel) -> dict[str, Any]:
    """The CMC path (world, m) and speed during the reach against the quintic straight line."""
    reach = data.events.get("reach_goal")
    if not reach or data.arm.t.size == 0:
        return {}
    t0, duration = reach["start_s"], reach["duration_s"]
    mask = (data.arm.t >= t0 - 1e-9) & (data.arm.t <= trial_end(data))
    if not mask.any():   # no arm state after the reach's start
        return {}
    t = data.arm.t[mask]
    cmc = np.array([arm.ee_to_cmc(arm.fk(q)) for q in data.arm.position[mask]])
    start = np.asarray(reach["start_cmc"], dtype=float)
    result = data.events.get("reach_result", {})
    driver_start = np.asarray(result.get("start_position") or [math.nan] * 3, dtype=float)
    if result.get("elapsed", 0.0) > 0.0 and np.all(np.isfinite(driver_start[:2])):
        start = driver_start  # where the driver's line began (measured at its first cycle)
    target = np.asarray(reach["target"], dtype=float)
    traj = PolynomialTrajectory(start[:2], target[:2], duration, "quintic", t0)
    p_des, v_des, _ = traj.sample_many(t)
    dt = np.gradient(t) if t.size > 1 else np.ones_like(t)
    speed = np.linalg.norm(np.gradient(cmc[:, :2], axis=0), axis=1) / np.maximum(dt, 1e-12) if t.size > 1 else np.zeros(t.size)
    out = {"t": t - t0, "cmc": cmc, "desired": p_des, "speed": speed, "desired_speed": np.linalg.norm(v_des, axis=1),
           "error": np.linalg.norm(p_des - cmc[:, :2], axis=1)}
    fb = result.get("feedback") or {}
    if fb.get("elapsed_s"):  # the tracking error as the driver computed it (its action feedback)
        out["driver_t"] = np.asarray(fb["elapsed_s"], dtype=float)
        out["driver_error"] = np.asarray(fb["error_m"], dtype=float)
    return out


def command_gaps(times: Array, start: float, end: float) -> dict[str, float | int]:
    """The pauses of a driver's command stream within ``[start, end)`` (s).

    In lockstep every state is answered, so the gaps equal the control period; in real time a
    longer gap means the driver (or the machine) did not keep up. The end is excluded: a command
    stamped at the result's instant may be sent after the result and miss the recording when
    the trial stops (seen with one process per node). Commands are counted by stamp: a state the
    lockstep backend re-sent is answered twice, and counts once.
    """
    t = np.unique(times[(times >= start) & (times < end)])
    if t.size < 2:
        return {"commands": int(t.size), "max_gap_ms": math.nan, "median_gap_ms": math.nan}
    gaps = np.diff(t)
    return {"commands": int(t.size), "max_gap_ms": float(1e3 * gaps.max()), "median_gap_ms": float(1e3 * np.median(gaps))}


def build_report(data: TrialData, arm: ArmModel, command_gap_warning: float = 0.01,
                 judge: dict[str, float] | None = None) -> dict[str, Any]:
    """The report as a JSON-ready dict.

    ``command_gap_warning`` (s): a longer pause in a driver's commands during the motion gets a
    warning (the controller was not running as designed: real time on a machine that did not
    keep up). ``judge``: ``tolerance_deg``, ``contact_tolerance`` (m), ``friction_edges`` and ``contact_window`` (s) of the
    report's ``grasp`` section (:mod:`grasp_trial.grasp_judge`); None leaves it out.
    """
    ev = data.events
    trial = ev.get("trial", {})
    plan = ev.get("plan", {})
    end = ev.get("end", {})
    reach = ev.get("reach_result", {})
    grasp = ev.get("grasp_result", {})
    report: dict[str, Any] = {
        "trial": trial.get("config", {}),
        "run": end.get("run") or trial.get("run", {}),
        "status": end.get("status", "incomplete"),
        "failed_phase": end.get("failed_phase"),
        "message": end.get("message", ""),
        "warnings": list(plan.get("warnings", [])) + list(end.get("warnings", [])),
    }
    if plan:
        report["plan"] = {k: plan.get(k) for k in ("success", "message", "cmc_m", "hand_orientation_xyzw", "alpha_rad",
                                                   "objective_m", "axis_distance_m", "palm_offset_m", "limit_violations",
                                                   "reachable", "reach_margin_m", "iterations", "evaluations",
                                                   "solve_time_s")}
    joints = plan.get("joints", {})
    final = final_hand(data)
    stopped = set(grasp.get("stopped_on_contact", []))
    fingers: dict[str, Any] = {}
    for f in FINGER_ORDER:
        entry: dict[str, Any] = {}
        if joints:
            entry["planned_deg"] = {j: _deg(joints[f"{f}_{j}"]) for j in ("mcp", "pip", "dip")}
        if final is not None:
            entry["reached_deg"] = {j: _deg(float(final[data.hand.names.index(f"{f}_{j}")])) for j in ("mcp", "pip", "dip")}
        if "planned_deg" in entry and "reached_deg" in entry:
            entry["difference_deg"] = {j: entry["reached_deg"][j] - entry["planned_deg"][j] for j in ("mcp", "pip", "dip")}
        info = plan.get("fingers", {}).get(f, {})
        if info:
            entry["tip_clearance_mm"] = 1e3 * info.get("tip_clearance_m", float("nan"))
            entry["dip_geometric_deg"] = _deg(info.get("dip_geometric_rad", float("nan")))
        if grasp:
            entry["stopped_on_contact"] = f in stopped
        fingers[f] = entry
    report["fingers"] = fingers
    if plan.get("cmc_m") and data.arm.t.size:
        planned = np.asarray(plan["cmc_m"], dtype=float)
        at = ev.get("reach_result", {}).get("end_s")
        q_end = data.arm.at(at) if at is not None else data.arm.position[-1]
        reached = arm.ee_to_cmc(arm.fk(q_end))
        report["cmc"] = {"planned_mm": (1e3 * planned).tolist(), "reached_mm": (1e3 * reached).tolist(),
                         "error_mm": float(1e3 * np.linalg.norm(reached[:2] - planned[:2]))}
    if reach:
        report["arm"] = {"success": reach.get("success"), "message": reach.get("message", ""),
                         "max_tracking_error_mm": 1e3 * reach.get("max_error", float("nan")),
                         "final_error_mm": 1e3 * reach.get("final_error", float("nan")),
                         "saturated": reach.get("saturated", False)}
    if grasp:
        report["hand"] = {"success": grasp.get("success"), "message": grasp.get("message", ""),
                          "stopped_on_contact": sorted(stopped, key=FINGER_ORDER.index),
                          "clamped_joints": list(grasp.get("clamped_joints", [])),
                          "final_error_deg": {n: _deg(e) for n, e in zip(grasp.get("joint_names", []),
                                                                          grasp.get("final_error", []), strict=False)}}
    contact_summary: dict[str, Any] = {}
    t_end = trial_end(data)
    for t, contacts in data.contacts:
        if t > t_end:
            continue
        for c in contacts:
            key = f"{c['finger']}_{c['link']}"
            entry = contact_summary.setdefault(key, {"max_normal_force_n": 0.0, "samples": 0})
            entry["max_normal_force_n"] = max(entry["max_normal_force_n"], float(c["normal_force"]))
            entry["samples"] += 1
    report["contacts"] = contact_summary
    phases: dict[str, float] = {}
    if reach and "reach_goal" in ev:
        phases["reach"] = ev["reach_goal"]["duration_s"]
        phases["settle"] = reach.get("elapsed", float("nan")) - ev["reach_goal"]["duration_s"]
    if grasp and "grasp_goal" in ev:
        phases["grasp"] = ev["grasp_goal"]["duration_s"]
        phases["hold"] = grasp.get("elapsed", float("nan")) - ev["grasp_goal"]["duration_s"]
        if "reach_goal" in ev:
            phases["grasp_start"] = ev["grasp_goal"]["start_s"] - ev["reach_goal"]["start_s"]
            phases["total"] = phases["grasp_start"] + phases["grasp"]
    report["phases_s"] = phases
    tracking = hand_tracking(data)
    if tracking:
        names = tracking["names"]
        report["hand_tracking_max_error_deg"] = {
            f"{f}_{j}": _deg(float(np.max(np.abs(tracking["error"][:, names.index(f"{f}_{j}")]))))
            for f in FINGER_ORDER for j in ("mcp", "pip")}
    clamped = list(grasp.get("clamped_joints", [])) if grasp else []
    if clamped:
        report["warnings"].append(f"the hand clamped {len(clamped)} planned joint target(s) to their limits "
                                  f"(hand.clamp_to_limits): {', '.join(clamped)}")
    if data.command_times and "reach_goal" in ev:
        start_t, end_t = float(ev["reach_goal"].get("start_s", 0.0)), trial_end(data)
        control = {name: command_gaps(times, start_t, end_t) for name, times in data.command_times.items()}
        report["control"] = control
        for name, c in control.items():
            if c["max_gap_ms"] > 1e3 * command_gap_warning:
                report["warnings"].append(
                    f"the {name} driver's commands paused for up to {c['max_gap_ms']:.1f} ms during the motion "
                    f"(median period {c['median_gap_ms']:.2f} ms): the controller did not run as designed, so "
                    "these results may not show it (in real time the machine did not keep up; lockstep cannot "
                    "pause)")
    for v in report["fingers"].values():
        if v.get("tip_clearance_mm", 0.0) < 0.0:
            report["warnings"].append("planned fingertips penetrate the object (DIP = PIP coupling): "
                                      "the fingers stop on contact, so reached angles differ from planned ones")
            break
    report["paper_reference"] = (trial.get("config", {}) or {}).get("paper_reference", {})
    if plan and judge is not None and plan.get("contacts") is not None:
        section, grasp_warnings = grasp_section(
            plan, trial.get("config", {}) or {}, report["fingers"], data.contacts, trial_end(data),
            report["cmc"]["error_mm"] / 1e3 if "cmc" in report else None, float(judge["tolerance_deg"]),
            float(judge["contact_tolerance"]), int(judge["friction_edges"]), float(judge["contact_window"]))
        report["grasp"] = section
        report["warnings"] += grasp_warnings
    report["hold"] = hold_section(ev["hold"]) if "hold" in ev else {
        "available": False, "reason": "not run (--no-hold, a hardware trial, or the trial ended before it)"}
    if "scene_model" in ev:
        report["scene_model"] = {k: ev["scene_model"].get(k) for k in ("model", "picture", "picture_reason")}
    report["warnings"] = list(dict.fromkeys(report["warnings"]))
    return report


def _fmt(v: Any, nd: int = 1) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else f"{v:.{nd}f}"
    return str(v)


def render_markdown(report: dict[str, Any]) -> str:
    """The report as Markdown (printed and saved as report.md)."""
    cfg = report.get("trial", {})
    lines = [f"# Reach-and-grasp trial {cfg.get('name', '?')}: {report['status'].upper()}", ""]
    if cfg.get("description"):
        lines += [cfg["description"], ""]
    if report.get("failed_phase"):
        lines += [f"**Failed in phase `{report['failed_phase']}`**: {report.get('message', '')}", ""]
    run = report.get("run", {})
    if run:
        lines += ["Run: " + ", ".join(f"{k} {v}" for k, v in run.items()), ""]
    plan = report.get("plan")
    if plan:
        cmc = report.get("cmc", {})
        lines += ["## Plan", "",
                  f"- object radius {1e3 * cfg.get('radius', float('nan')):.1f} mm at "
                  f"({', '.join(f'{x:.3f}' for x in cfg.get('object_position', []))}) m; "
                  f"fingers in the objective: {', '.join(cfg.get('fingers') or ['planner default'])}",
                  f"- objective f = {_fmt(1e3 * (plan.get('objective_m') or float('nan')), 2)} mm, "
                  f"alpha = {_fmt(math.degrees(plan.get('alpha_rad') or 0.0), 2)} deg, "
                  f"d = {_fmt(1e3 * (plan.get('axis_distance_m') or float('nan')), 2)} mm, "
                  f"solve time {_fmt(1e3 * (plan.get('solve_time_s') or float('nan')), 2)} ms", ""]
        if cmc:
            lines += ["| CMC (mm) | x | y | z |", "|---|---|---|---|",
                      "| planned | " + " | ".join(_fmt(v) for v in cmc["planned_mm"]) + " |",
                      "| reached | " + " | ".join(_fmt(v) for v in cmc["reached_mm"]) + " |",
                      "", f"CMC error in the arm's plane: {_fmt(cmc['error_mm'], 2)} mm", ""]
    fingers = report.get("fingers", {})
    if any("planned_deg" in v for v in fingers.values()):
        lines += ["## Joint angles (deg), laid out like Table I", "",
                  "| joint | " + " | ".join(FINGER_ORDER) + " |", "|---|" + "---|" * len(FINGER_ORDER)]
        ref = report.get("paper_reference", {})
        for j in ("mcp", "pip", "dip"):
            for kind, label in (("planned_deg", "planned"), ("reached_deg", "reached"), ("difference_deg", "reached - planned")):
                if all(kind in fingers[f] for f in FINGER_ORDER):
                    lines.append(f"| {j.upper()} {label} | " + " | ".join(_fmt(fingers[f][kind][j]) for f in FINGER_ORDER) + " |")
            if f"{j}_deg" in ref:
                lines.append(f"| {j.upper()} paper Table I, predicted | " + " | ".join(_fmt(v) for v in ref[f"{j}_deg"]) + " |")
            if f"measured_{j}_deg" in ref:
                lines.append(f"| {j.upper()} paper Table I, measured on the robot | "
                             + " | ".join(_fmt(v) for v in ref[f"measured_{j}_deg"]) + " |")
        if all("tip_clearance_mm" in fingers[f] for f in FINGER_ORDER):
            lines.append("| planned tip clearance (mm) | " + " | ".join(_fmt(fingers[f]["tip_clearance_mm"]) for f in FINGER_ORDER) + " |")
        if all("stopped_on_contact" in fingers[f] for f in FINGER_ORDER):
            lines.append("| stopped on contact | " + " | ".join("yes" if fingers[f]["stopped_on_contact"] else "no"
                                                             for f in FINGER_ORDER) + " |")
        lines.append("")
    lines += render_grasp(report.get("grasp", {}))
    arm_r = report.get("arm")
    if arm_r:
        lines += ["## Arm", "", f"- reach: {'ok' if arm_r['success'] else 'FAILED'} ({arm_r['message']})",
                  f"- tracking error: max {_fmt(arm_r['max_tracking_error_mm'], 2)} mm, final {_fmt(arm_r['final_error_mm'], 3)} mm"
                  + ("; torques saturated" if arm_r.get("saturated") else ""), ""]
    hand_r = report.get("hand")
    if hand_r:
        lines += ["## Hand", "", f"- grasp: {'ok' if hand_r['success'] else 'FAILED'} ({hand_r['message']})",
                  f"- fingers stopped on contact: {', '.join(hand_r['stopped_on_contact']) or 'none'}", ""]
    contacts = report.get("contacts", {})
    if contacts:
        lines += ["| contact | max normal force (N) |", "|---|---|"]
        lines += [f"| {k} | {_fmt(v['max_normal_force_n'], 2)} |" for k, v in sorted(contacts.items())]
        lines.append("")
    phases = report.get("phases_s", {})
    if phases:
        lines += ["## Phases (s on the trial's clock: sim time in simulation)", "", "| " + " | ".join(phases) + " |", "|" + "---|" * len(phases),
                  "| " + " | ".join(_fmt(v, 3) for v in phases.values()) + " |", ""]
    if report.get("hold"):
        lines += hold_markdown(report["hold"])
    scene = report.get("scene_model")
    if scene:
        lines += ["## MuJoCo model", "", f"- model: `{scene['model']}` (python -m mujoco.viewer --mjcf={scene['model']})",
                  (f"- the grasp's end, rendered: ![grasp]({scene['picture']})" if scene.get("picture") else
                   f"- no picture of the grasp: {scene.get('picture_reason')}"), ""]
    control = report.get("control")
    if control:
        lines += ["## Control loops (commands during the motion)", "", "| driver | commands | median period (ms) | "
                  "longest pause (ms) |", "|---|---|---|---|"]
        lines += [f"| {n} | {c['commands']} | {_fmt(c['median_gap_ms'], 2)} | {_fmt(c['max_gap_ms'], 2)} |"
                  for n, c in control.items()] + [""]
    if report.get("warnings"):
        lines += ["## Warnings", ""] + [f"- {w}" for w in report["warnings"]] + [""]
    return "\n".join(lines)


def report_json(report: dict[str, Any]) -> str:
    """The report as indented JSON (NaN written as null)."""
    def clean(x: Any) -> Any:
        if isinstance(x, float) and not math.isfinite(x):
            return None
        if isinstance(x, dict):
            return {k: clean(v) for k, v in x.items()}
        if isinstance(x, (list, tuple)):
            return [clean(v) for v in x]
        if isinstance(x, np.generic):
            return clean(x.item())
        return x
    return json.dumps(clean(report), indent=2, sort_keys=False)


HAND_NAMES = list(JOINT_NAMES)

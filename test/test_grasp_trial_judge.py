"""The report's grasp section (grasp_trial.grasp_judge) on synthetic inputs."""

from __future__ import annotations

import math

import numpy as np
from grasp_trial.grasp_judge import PAST, REACHED, SHORT, grasp_section, grasp_targets

R = 0.02
TRIAL = {"object_position": [0.0, 0.0, 0.0], "object_axis": [0.0, 0.0, 1.0], "radius": R}
PLAN = {"formulation": "coupled", "feasible": True,
        "quality": {"mu": 0.5, "torque_scale_m": R, "epsilon": 0.1, "volume": 1.0, "force_closure": True},
        "contacts": [{"finger": "palm", "link": "palm", "point_m": [-R, 0.0, 0.0], "normal": [-1.0, 0.0, 0.0]},
                     {"finger": "index", "link": "distal", "point_m": [R, 0.0, 0.0], "normal": [1.0, 0.0, 0.0]}]}


def _fingers(d: float) -> dict:
    return {f: {"difference_deg": {"mcp": d, "pip": 0.0, "dip": 0.0}} for f in ("index", "middle", "ring", "little")}


def _stream(points: list[tuple[str, str, list[float]]]) -> list:
    return [(0.95, [{"finger": f, "link": k, "point": p} for f, k, p in points])]


def test_status_reached_short_and_off() -> None:
    args = (_stream([("index", "distal", [R, 0.0, 0.0])]), 1.0, 0.0, 1.0, 1e-4, 8, 0.1)
    g, w = grasp_section(PLAN, TRIAL, _fingers(-0.3), *args)
    assert g["status"] == REACHED and not w and g["reached_contacts"] == ["palm", "index_distal"]
    g, w = grasp_section(PLAN, TRIAL, _fingers(-4.0), *args)
    assert g["status"] == SHORT and "short of its plan" in w[0] and "index_mcp -4.0 deg" in w[0]
    g, w = grasp_section(PLAN, TRIAL, _fingers(1.5), *args)
    assert g["status"] == PAST and "past it" in w[0]
    assert g["largest_difference_deg"] == 1.5


def test_palm_from_the_engine_or_assumed() -> None:
    # the builtin engine has no palm contact: assumed where the arm put the CMC (within the tolerance)
    g, _ = grasp_section(PLAN, TRIAL, _fingers(0.0), _stream([]), 1.0, 0.0, 1.0, 1e-4, 8, 0.1)
    assert g["reached_contacts"] == ["palm"]
    g, _ = grasp_section(PLAN, TRIAL, _fingers(0.0), _stream([]), 1.0, 0.001, 1.0, 1e-4, 8, 0.1)
    assert g["reached_contacts"] == []  # the arm missed by 1 mm
    # an engine reporting the palm: its contact, once
    g, _ = grasp_section(PLAN, TRIAL, _fingers(0.0), _stream([("palm", "palm", [-R, 0.0, 0.0])]), 1.0, 0.0, 1.0,
                         1e-4, 8, 0.1)
    assert g["reached_contacts"] == ["palm"]
    # samples older than the window do not count
    g, _ = grasp_section(PLAN, TRIAL, _fingers(0.0), [(0.5, [{"finger": "index", "link": "distal",
                                                              "point": [R, 0.0, 0.0]}])], 1.0, 0.0, 1.0, 1e-4, 8, 0.1)
    assert g["reached_contacts"] == ["palm"]


def test_squeeze_only_for_feasible_plans_and_inside_the_limits() -> None:
    joints = {"index_mcp": 0.5, "index_pip": 1.1, "index_dip": 1.1, "thumb_mcp": 0.3}
    lim = {"index_mcp": (0.0, 1.5), "index_pip": (0.0, 1.13), "index_dip": (0.0, 1.13), "thumb_mcp": (0.0, 1.0)}
    sq = math.radians(3.0)
    assert grasp_targets(joints, False, sq, lim) == joints
    t = grasp_targets(joints, True, sq, lim)
    assert np.isclose(t["index_mcp"], 0.5 + sq) and t["index_pip"] == 1.13 == t["index_dip"]
    assert t["thumb_mcp"] == 0.3

"""Trials with the coupled formulation: the fingers stop where the plan says (real nodes, lockstep).

The builtin simulation engine (passed explicitly: the trial's default is MuJoCo) with the trial's default gains: every finger joint
within 1 deg of its plan for cases A, B and C; with the hand's kp halved or doubled, within 2 deg
for each case too (the plan, not the gains, decides the grasp). (The paper formulation's trial, which says its hand
stopped short of the plan, is test_grasp_trial_e2e.py's case A.)
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from grasp_trial.cli import main

GAINS = {"mcp": 3.0, "pip": 3.0, "abd": 3.0}  # config/dlr_hand_driver.yaml, gains.*.kp


def _trial(out: Path, case: str, *extra: str) -> dict[str, Any]:
    code = main(["--engine", "builtin", "--case", case, "--formulation", "coupled", "--output", str(out), "--quiet", "--no-plots", *extra])
    report = json.loads((out / "report.json").read_text())
    assert code == 0, report.get("message")
    return report


@pytest.mark.parametrize("case", ["A", "B", "C"])
def test_coupled_grasp_is_reached_as_planned(case: str, tmp_path: Path) -> None:
    report = _trial(tmp_path, case)
    g = report["grasp"]
    assert g["formulation"] == "coupled" and g["feasible"] is True
    assert g["largest_difference_deg"] <= 1.0, g
    assert g["status"] == "reached as planned"
    assert not any("short of its plan" in w for w in report["warnings"])
    assert report["plan"]["limit_violations"] == [] and not report["hand"]["clamped_joints"]
    # every finger touches the object, and the reached contacts are planned ones (case C: the middle
    # finger's MCP target plus the squeeze meets its 85 deg limit, so it presses less and its distal
    # contact turns it back by 0.4 deg: its proximal link ends just off the surface)
    planned = set(g["planned_contacts"]) - {"palm"}
    reached = set(g["reached_contacts"]) - {"palm"}
    assert reached <= planned, (planned, reached)
    assert {c.split("_")[0] for c in reached} == {"index", "middle", "ring", "little"}
    assert len(reached) >= len(planned) - 1
    assert "palm" in g["reached_contacts"]
    assert g["planned_quality"]["force_closure"] and g["reached_quality"]["force_closure"]
    assert g["reached_quality"]["mu"] == g["planned_quality"]["mu"]


@pytest.mark.parametrize("case", ["A", "B", "C"])
@pytest.mark.parametrize("factor", [0.5, 2.0])
def test_coupled_grasp_does_not_depend_on_the_gains(case: str, factor: float, tmp_path: Path) -> None:
    args = ["--ros-args"]
    for joint, kp in GAINS.items():
        args += ["-p", f"dlr_hand_driver:gains.{joint}.kp:={kp * factor}"]
    report = _trial(tmp_path, case, *args)
    assert report["grasp"]["largest_difference_deg"] <= 2.0, report["grasp"]

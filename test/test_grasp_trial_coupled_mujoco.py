"""Coupled plans on the MuJoCo engine (the trial's default): the fingers end where the plan says
(real nodes, lockstep, the object free on its table).

With the trial's default gains every finger joint ends within 1 deg of its plan for cases A, B and
C; with the hand's kp halved or doubled, within 2 deg. On a free object the MCPs are squeezed less
than on the builtin engine's fixed one (``grasp_squeeze_mcp_deg``, see config/trial.yaml): the full
squeeze rolls the object toward the wrist and the MCPs follow it 1.2-1.6 deg past their plan.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from grasp_common.config import node_parameters
from grasp_trial.cli import main
from grasp_trial.grasp_judge import grasp_targets, mcp_squeeze_key

pytestmark = pytest.mark.xdist_group("trial_coupled_mujoco")  # one worker: the module fixture's trials run once

HAND_DRIVER = node_parameters("dlr_hand_driver.yaml", "dlr_hand_driver")
TRIAL = node_parameters("trial.yaml", "trial_executive")


def _trial(out: Path, case: str, *extra: str) -> dict[str, Any]:
    code = main(["--engine", "mujoco", "--case", case, "--formulation", "coupled", "--no-hold", "--output", str(out),
                 "--quiet", "--no-plots", *extra])
    report = json.loads((out / "report.json").read_text())
    assert code == 0, report.get("message")
    assert report["run"]["engine"] == "mujoco"
    return report


@pytest.fixture(scope="module")
def default_gains(tmp_path_factory: pytest.TempPathFactory) -> Callable[[str], dict[str, Any]]:
    """The report of each case's trial with the default gains, run once per module (two tests read case A's)."""
    base = tmp_path_factory.mktemp("coupled_mujoco")
    reports: dict[str, dict[str, Any]] = {}

    def run(case: str) -> dict[str, Any]:
        if case not in reports:
            reports[case] = _trial(base / case, case)
        return reports[case]
    return run


@pytest.mark.parametrize("case", ["A", "B", "C"])
def test_coupled_grasp_on_mujoco_is_reached_as_planned(case: str, default_gains: Callable[[str], dict[str, Any]]) -> None:
    g = default_gains(case)["grasp"]
    assert g["formulation"] == "coupled" and g["feasible"] is True
    assert g["largest_difference_deg"] <= 1.0, g
    assert g["status"] == "reached as planned"
    reached = set(g["reached_contacts"])
    assert "palm" in reached and {f"{f}_distal" for f in ("index", "middle", "ring", "little")} <= reached
    assert g["reached_quality"]["force_closure"]


@pytest.mark.parametrize("factor", [0.5, 2.0])
def test_coupled_grasp_on_mujoco_does_not_depend_on_the_gains(factor: float, tmp_path: Path) -> None:
    args = ["--ros-args"]
    for joint in ("abd", "mcp", "pip"):
        args += ["-p", f"dlr_hand_driver:gains.{joint}.kp:={float(HAND_DRIVER[f'gains.{joint}.kp']) * factor}"]
    g = _trial(tmp_path, "A", *args)["grasp"]
    assert g["largest_difference_deg"] <= 2.0, g


def test_no_hold_skips_the_phase(default_gains: Callable[[str], dict[str, Any]]) -> None:
    report = default_gains("A")   # run with --no-hold
    assert not report["hold"]["available"] and "not run" in report["hold"]["reason"]


def test_the_mcps_are_squeezed_less_on_a_movable_object() -> None:
    joints = {"index_mcp": 0.5, "index_pip": 0.6, "index_dip": 0.6}
    lim = {n: (0.0, 1.5) for n in joints}
    sq, sq_mcp = math.radians(3.0), math.radians(1.0)
    t = grasp_targets(joints, True, sq, lim, sq_mcp)
    assert math.isclose(t["index_mcp"], 0.5 + sq_mcp) and math.isclose(t["index_pip"], 0.6 + sq)
    assert math.isclose(t["index_dip"], 0.6 + sq)
    assert mcp_squeeze_key("builtin") == "grasp_squeeze_deg"          # a fixed object: the full squeeze
    assert mcp_squeeze_key("mujoco") == mcp_squeeze_key(None) == "grasp_squeeze_mcp_deg"   # MuJoCo, hardware
    assert 0.0 < float(TRIAL["grasp_squeeze_mcp_deg"]) < float(TRIAL["grasp_squeeze_deg"])

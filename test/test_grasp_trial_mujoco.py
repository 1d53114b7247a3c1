"""The main job's default: the case-A trial on the MuJoCo engine with the hold phase, end to end
(real nodes, real DDS on loopback, lockstep). The builtin engine's "not available" hold is checked on
test_grasp_trial_e2e.py's case-A trial, ``--no-hold`` on test_grasp_trial_coupled_mujoco.py's."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import mujoco
import pytest
from grasp_trial.cli import main

pytestmark = pytest.mark.xdist_group("trial_mujoco")  # one worker: the module fixture's trials run once


@pytest.fixture(scope="module")
def mujoco_case_a(tmp_path_factory: pytest.TempPathFactory) -> tuple[int, Path, dict[str, Any]]:
    out = tmp_path_factory.mktemp("mujoco_case_a")
    code = main(["--case", "A", "--output", str(out), "--quiet"])
    return code, out, json.loads((out / "report.json").read_text())


def test_case_a_runs_on_mujoco_with_the_hold_test_by_default(mujoco_case_a: tuple[int, Path, dict[str, Any]]) -> None:
    code, out, report = mujoco_case_a
    assert code == 0 and report["status"] == "success", report.get("message")
    assert report["run"]["engine"] == "mujoco"
    assert set(report["hand"]["stopped_on_contact"]) >= {"index", "middle", "ring"}
    hold = report["hold"]
    assert hold["available"] and hold["engine"] == "mujoco"
    assert hold["held"] and hold["drift_mm"] < hold["slip_threshold_mm"]
    assert list(hold["slip_force_n"]) == ["+x", "-x", "+y", "-y", "+z", "-z"]
    slipped = [v for v in hold["slip_force_n"].values() if v is not None]
    assert slipped and all(0.0 < v <= hold["pull_max_n"] for v in slipped)
    assert "hold.png" in report["files"]["plots"] and (out / "hold.png").stat().st_size > 10_000
    md = (out / "report.md").read_text()
    assert "## Hold test" in md and "**held**" in md


def test_the_trial_writes_its_mujoco_model_and_a_picture_or_why_not(
        mujoco_case_a: tuple[int, Path, dict[str, Any]]) -> None:
    _, out, report = mujoco_case_a
    scene = report["scene_model"]
    model = mujoco.MjModel.from_xml_path(str(out / scene["model"]))
    assert model.nu == 18 and mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "object") >= 0
    if scene["picture"]:
        assert (out / "grasp.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    else:
        assert scene["picture_reason"] and "\n" not in scene["picture_reason"]


def test_mujoco_lockstep_trials_are_bit_identical(mujoco_case_a: tuple[int, Path, dict[str, Any]],
                                                  tmp_path: Path) -> None:
    _, _, first = mujoco_case_a
    assert main(["--case", "A", "--output", str(tmp_path), "--quiet", "--no-plots"]) == 0
    second = json.loads((tmp_path / "report.json").read_text())
    for key in ("fingers", "cmc", "contacts", "hold"):
        assert second[key] == first[key], key


def test_an_unstable_model_fails_the_trial_in_its_phase_with_the_reason(tmp_path: Path) -> None:
    # A finite but absurd gravity on the object: MuJoCo's first step of the reach blows up.
    code = main(["--case", "A", "--output", str(tmp_path), "--quiet", "--no-plots", "--ros-args", "-p",
                 "sim_backend:mujoco.gravity:=[0.0, 0.0, -1.0e+11]"])
    report = json.loads((tmp_path / "report.json").read_text())
    assert code == 1 and report["status"] == "failed"
    assert report["failed_phase"] == "reach" and "unstable" in report["message"], report["message"]

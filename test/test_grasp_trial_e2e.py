"""The reach-and-grasp trial end to end: real nodes, real DDS on loopback, lockstep simulation.

These trials run on the builtin engine (``--engine builtin``), the reference whose numbers they
check; test_grasp_trial_mujoco.py runs the main job's default, MuJoCo with the hold phase."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from grasp_common.processes import nodes_on_domain
from grasp_trial.cli import main, write_report
from grasp_trial.trial_config import case_path, load_trial
from support.waiting import wait_for

# one xdist worker for the module (pyproject: --dist loadgroup): the case-A trial of its module fixture
# runs once, not once per worker that takes one of the tests reading it
pytestmark = pytest.mark.xdist_group("trial_e2e")

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
CONTROL_PERIOD = 0.002


def _strip_run(report: dict[str, Any]) -> dict[str, Any]:
    """The report without what legitimately differs between runs (wall times, the planner's solve time, file paths)."""
    out = json.loads(json.dumps(report))
    out.pop("run", None)
    out.pop("files", None)
    out.get("plan", {}).pop("solve_time_s", None)
    return out


@pytest.fixture(scope="module")
def case_a(tmp_path_factory: pytest.TempPathFactory) -> tuple[int, Path, dict[str, Any]]:
    out = tmp_path_factory.mktemp("case_a")
    code = main(["--engine", "builtin", "--case", "A", "--output", str(out), "--quiet"])
    return code, out, json.loads((out / "report.json").read_text())


def test_case_a_every_phase_succeeds(case_a: tuple[int, Path, dict[str, Any]]) -> None:
    code, out, report = case_a
    assert code == 0, report.get("message")
    assert report["status"] == "success" and report["failed_phase"] is None
    assert report["cmc"]["error_mm"] < 1.0
    assert report["arm"]["final_error_mm"] < 1.0
    assert report["arm"]["max_tracking_error_mm"] < 5.0
    # Lockstep answers every state: the commands come every control period, no pause, no warning.
    for driver in ("arm", "hand"):
        assert report["control"][driver]["max_gap_ms"] == pytest.approx(1e3 * CONTROL_PERIOD)
    assert not any("paused" in w for w in report["warnings"])
    assert "null" not in json.dumps({k: v for k, v in report.items() if k != "failed_phase"})  # every field filled


def test_case_a_phase_times_in_sim_time(case_a: tuple[int, Path, dict[str, Any]]) -> None:
    phases = case_a[2]["phases_s"]
    assert phases["reach"] == pytest.approx(2.0, abs=CONTROL_PERIOD)
    assert phases["settle"] == pytest.approx(1.0, abs=CONTROL_PERIOD)
    assert phases["grasp"] == pytest.approx(1.2, abs=CONTROL_PERIOD)
    assert phases["grasp_start"] == pytest.approx(3.0, abs=CONTROL_PERIOD)
    assert phases["total"] == pytest.approx(4.2, abs=2 * CONTROL_PERIOD)
    assert phases["hold"] >= 0.0


def test_case_a_fingers_touching_are_reported(case_a: tuple[int, Path, dict[str, Any]]) -> None:
    report = case_a[2]
    stopped = report["hand"]["stopped_on_contact"]
    assert stopped, "with DIP = PIP every planned fingertip penetrates: some finger must stop on contact"
    touched = {key.split("_")[0] for key in report["contacts"]}
    assert set(stopped) <= touched, (stopped, report["contacts"])
    for f in stopped:
        assert report["fingers"][f]["stopped_on_contact"] is True
        # A finger stopped on the object closes less than planned at the PIP (DIP coupled to it).
        assert report["fingers"][f]["reached_deg"]["pip"] < report["fingers"][f]["planned_deg"]["pip"]


def test_case_a_planned_angles_equal_the_planner(case_a: tuple[int, Path, dict[str, Any]]) -> None:
    from grasp_planner.planner import plan_grasp

    trial = load_trial(case_path("A"))
    plan = plan_grasp(None, trial.object_position, trial.object_axis, trial.radius)
    report = case_a[2]
    for f in ("index", "middle", "ring", "little"):
        for j in ("mcp", "pip", "dip"):
            assert report["fingers"][f]["planned_deg"][j] == pytest.approx(math.degrees(plan.joints[f"{f}_{j}"]),
                                                                           abs=1e-9)
    np.testing.assert_allclose(np.array(report["cmc"]["planned_mm"]) / 1e3, plan.cmc_world, atol=1e-12)


def test_case_a_recording_regenerates_the_report(case_a: tuple[int, Path, dict[str, Any]], tmp_path: Path) -> None:
    _, out, report = case_a
    again = write_report(out / "trial", tmp_path, plots=False, quiet=True)  # the bag folder (the trial made its plots from it)
    assert _strip_run(json.loads(json.dumps(again))) == _strip_run(report)
    # and through the command, as a user would
    res = subprocess.run([str(Path(sys.executable).parent / "reach-and-grasp"), "report", str(out / "trial" / "trial_0.mcap"),
                          "--output", str(tmp_path / "cli"), "--json", "--no-plots"],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert _strip_run(json.loads(res.stdout)) == _strip_run(report)


def test_case_a_recording_is_a_rosbag2_bag_rosbags_reads(case_a: tuple[int, Path, dict[str, Any]]) -> None:
    from test_grasp_trial_bag import check_bag

    _, out, _ = case_a
    counts = check_bag(out / "trial", latched=("/grasp_planner/plan_markers", "/sim_backend/scene_markers"))
    assert counts["/manus/joint_states"] > 1000 and counts["/trial/events"] >= 5


def test_case_a_output_has_the_robot_description(case_a: tuple[int, Path, dict[str, Any]]) -> None:
    from grasp_common.urdf import load_description

    assert (case_a[1] / "robot.urdf").read_text() == load_description()


def test_case_a_recording_is_on_sim_time_alone(case_a: tuple[int, Path, dict[str, Any]]) -> None:
    """Every recorded message's log time lies within the trial's sim time, stamp 0 included: one time base."""
    from grasp_trial.recording import read_recording

    rec = read_recording(case_a[1] / "trial")
    end = next(json.loads(m.data) for _, m in rec.messages("/trial/events") if json.loads(m.data)["event"] == "end")
    end_ns = round(end["t_s"] * 1e9) + 100_000_000  # the last states may run a few cycles past the last /clock
    assert 4.2 < end["t_s"] < 60.0  # sim s: the motion and the start-up, never a wall-clock date
    for topic in rec.topics:
        times = [t for t, _ in rec.messages(topic)]
        assert 0 <= min(times) and max(times) <= end_ns, (topic, min(times), max(times), end_ns)
    assert {"/diagnostics", "/clock", "/grasp_planner/plan_markers", "/trial/events"} <= rec.topics.keys()


def test_case_a_plots_are_png(case_a: tuple[int, Path, dict[str, Any]]) -> None:
    import matplotlib.image as mpimg

    _, out, report = case_a
    assert set(report["files"]["plots"]) == {"grasp_geometry.png", "hand_tracking.png", "arm_reach.png"}
    for name in report["files"]["plots"]:
        data = (out / name).read_bytes()
        assert data.startswith(PNG_MAGIC)
        img = mpimg.imread(out / name)
        assert img.ndim == 3 and img.shape[0] > 200 and img.shape[1] > 200
        assert float(np.std(img)) > 0.01  # not a blank canvas
    md = (out / "report.md").read_text()
    assert "laid out like Table I" in md and "![grasp_geometry.png]" in md


def test_case_a_paper_formulation_stops_short_and_says_so(case_a: tuple[int, Path, dict[str, Any]]) -> None:
    code, _, report = case_a   # the planner's default formulation (config/planner.yaml): the paper's
    assert code == 0, report.get("message")
    g = report["grasp"]
    assert g["formulation"] == "paper" and g["feasible"] is False
    assert g["status"] == "stopped short of the plan" and g["largest_difference_deg"] > 2.0
    warning = next(w for w in report["warnings"] if "short of its plan" in w)
    assert "index_mcp" in warning and "deg" in warning
    assert "distal" not in " ".join(g["planned_contacts"])  # the paper's distal links overlap the object
    assert any(c.endswith("_distal") for c in g["reached_contacts"])  # ... and are what the fingers stop on


def test_the_builtin_engine_reports_the_hold_test_as_not_available(case_a: tuple[int, Path, dict[str, Any]]) -> None:
    code, out, report = case_a
    assert code == 0 and report["run"]["engine"] == "builtin"
    assert not report["hold"]["available"] and "fixed" in report["hold"]["reason"]
    assert "scene_model" not in report
    md = (out / "report.md").read_text()
    assert "\nNot available: the builtin engine's object is fixed in the world\n" in md   # said once


def test_lockstep_is_deterministic(case_a: tuple[int, Path, dict[str, Any]], tmp_path: Path) -> None:
    code = main(["--engine", "builtin", "--case", "A", "--output", str(tmp_path), "--quiet", "--no-plots"])
    assert code == 0
    again = json.loads((tmp_path / "report.json").read_text())
    assert _strip_run(again) == _strip_run(case_a[2])


def _far_trial(tmp_path: Path) -> Path:
    """Case A with the object 0.35 m out of the arm's reach."""
    trial = yaml.safe_load(case_path("A").read_text())
    trial["name"] = "far"
    trial["object"]["position"] = [0.6, -0.257, 0.0]
    path = tmp_path / "far.yaml"
    path.write_text(yaml.safe_dump(trial))
    return path


def test_unreachable_object_fails_in_planning(tmp_path: Path) -> None:
    path = _far_trial(tmp_path)
    res = subprocess.run([str(Path(sys.executable).parent / "reach-and-grasp"), "--engine", "builtin", "--trial", str(path), "--output",
                          str(tmp_path / "out"), "--no-plots"], capture_output=True, text=True, timeout=180)
    assert res.returncode == 1, res.stdout + res.stderr
    assert "FAILED in phase 'plan'" in res.stderr
    assert "reach" in res.stderr  # says the arm cannot reach it
    report = json.loads((tmp_path / "out" / "report.json").read_text())
    assert report["failed_phase"] == "plan" and report["status"] == "failed"


def test_a_node_refusing_its_parameters_fails_the_ready_phase(tmp_path: Path) -> None:
    import os
    import shutil

    from grasp_common.config import config_dir

    cfg = tmp_path / "config"
    shutil.copytree(config_dir(), cfg)
    trial_yaml = cfg / "trial.yaml"
    text = trial_yaml.read_text()
    assert "lockstep_clock_every: 5" in text
    trial_yaml.write_text(text.replace("lockstep_clock_every: 5", "lockstep_clock_every: 0"))
    res = subprocess.run([str(Path(sys.executable).parent / "reach-and-grasp"), "--engine", "builtin", "--case", "A", "--output",
                          str(tmp_path / "out"), "--no-plots", "--quiet"], capture_output=True, text=True,
                         timeout=180, env=dict(os.environ, GRASP_CONFIG_DIR=str(cfg)))
    assert res.returncode == 1, res.stdout + res.stderr
    assert "FAILED in phase 'ready': a node could not start: lockstep_clock_every" in res.stderr
    assert "Traceback" not in res.stderr


def test_bad_arguments_exit_2(tmp_path: Path) -> None:
    assert main(["--case", "nope", "--output", str(tmp_path)]) == 2
    assert main(["--bogus-flag"]) == 2
    assert main(["report", str(tmp_path / "missing.mcap")]) == 2


def test_processes_mode_gives_the_same_report(case_a: tuple[int, Path, dict[str, Any]], tmp_path: Path) -> None:
    # The drivers' lockstep watchdog at its longest (10 s): with the colcon test's compilers on the other
    # worker, the backend process once stopped whole for 2 s (no resend timer ran either) and the 1.5 s
    # default tripped. The watchdog has tests of its own; lockstep results do not depend on wall time.
    params = tmp_path / "loaded_machine.yaml"
    params.write_text("/**:\n  ros__parameters:\n    lockstep_state_timeout: 10.0\n")
    res = subprocess.run([str(Path(sys.executable).parent / "reach-and-grasp"), "--engine", "builtin", "--case", "A", "--processes",
                          "--output", str(tmp_path / "out"), "--no-plots", "--quiet", "--params-file", str(params)],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    report = json.loads((tmp_path / "out" / "report.json").read_text())
    assert report["run"]["processes"] is True
    assert _strip_run(report) == _strip_run(case_a[2])


def test_a_failing_trial_with_processes_stops_every_node(tmp_path: Path, domain_id: int) -> None:
    path = _far_trial(tmp_path)
    res = subprocess.run([str(Path(sys.executable).parent / "reach-and-grasp"), "--engine", "builtin", "--trial", str(path), "--processes",
                          "--output", str(tmp_path / "out"), "--no-plots", "--quiet"], capture_output=True, text=True,
                         timeout=180)
    assert res.returncode == 1, res.stdout + res.stderr          # a failure, not a crash
    assert "FAILED in phase 'plan'" in res.stderr
    assert nodes_on_domain(domain_id) == []


def test_nodes_of_a_killed_trial_die_with_it(tmp_path: Path, domain_id: int) -> None:
    proc = subprocess.Popen([str(Path(sys.executable).parent / "reach-and-grasp"), "--engine", "builtin", "--processes", "--output",
                             str(tmp_path), "--no-plots", "--quiet"], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    assert wait_for(lambda: len(nodes_on_domain(domain_id)) == 4, 60.0)
    proc.kill()                                                   # SIGKILL: no clean-up code runs
    proc.wait(timeout=10)
    assert wait_for(lambda: nodes_on_domain(domain_id) == [], 15.0), nodes_on_domain(domain_id)


def test_case_c_clamps_the_out_of_limit_pips_and_says_so(tmp_path: Path) -> None:
    # Case C's planned PIPs (up to ~70 deg) exceed the hand's 65 deg limit: the trial file asks the
    # hand to clamp them, the report lists them, and the fingers still close on the cylinder.
    code = main(["--engine", "builtin", "--case", "C", "--output", str(tmp_path), "--quiet", "--no-plots"])
    report = json.loads((tmp_path / "report.json").read_text())
    assert code == 0, report.get("message")
    clamped = report["hand"]["clamped_joints"]
    assert "index_pip" in clamped and all(j.endswith(("_pip", "_dip")) for j in clamped)
    assert any("clamped" in w and "index_pip" in w for w in report["warnings"])
    assert set(report["hand"]["stopped_on_contact"]) == {"index", "middle", "ring", "little"}
    # The same trial without clamping is refused by the hand, naming the joint and its limit.
    trial = yaml.safe_load(case_path("C").read_text())
    trial["hand"]["clamp_to_limits"] = False
    path = tmp_path / "c_strict.yaml"
    path.write_text(yaml.safe_dump(trial))
    assert main(["--engine", "builtin", "--trial", str(path), "--output", str(tmp_path / "strict"), "--quiet", "--no-plots"]) == 1
    strict = json.loads((tmp_path / "strict" / "report.json").read_text())
    assert strict["failed_phase"] == "grasp" and "index_pip" in strict["message"] and "limit" in strict["message"]

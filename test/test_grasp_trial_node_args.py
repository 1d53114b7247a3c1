"""``reach-and-grasp --ros-args ... / --params-file FILE``: checked before any node starts, then passed to the nodes."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from grasp_common.config import ConfigError
from grasp_trial.bringup import node_names, node_parameter_defaults
from grasp_trial.cli import main
from grasp_trial.node_args import check_parameters, parse_node_args, split_ros_args

BIN = Path(sys.executable).parent


@pytest.fixture(scope="module")
def defaults() -> dict[str, dict[str, object]]:
    return node_parameter_defaults([*node_names("lockstep"), "trial_executive"])


def _check(ros: list[str], defaults: dict[str, dict[str, object]], files: list[str] | None = None) -> None:
    check_parameters(parse_node_args(ros, files), defaults)


def test_split_takes_everything_after_ros_args_up_to_double_dash() -> None:
    own, ros = split_ros_args(["--case", "A", "--ros-args", "-p", "kp:=1.0", "--", "--quiet"])
    assert own == ["--case", "A", "--quiet"]
    assert ros == ["-p", "kp:=1.0"]


def test_valid_arguments_pass_and_are_handed_on_unchanged(defaults: dict[str, dict[str, object]], tmp_path: Path) -> None:
    f = tmp_path / "p.yaml"
    f.write_text("manus_driver:\n  ros__parameters:\n    state_timeout: 0.3\n/**:\n  ros__parameters:\n"
                 "    diagnostics_rate: 2.0\n")
    args = parse_node_args(["-p", "state_timeout:=0.3", "-p", "dlr_hand_driver:gains.mcp.kp:=2.5",
                            "--log-level", "warn"], [str(f)])
    check_parameters(args, defaults)
    assert args.ros_args == ["--params-file", str(f.resolve()), "-p", "state_timeout:=0.3",
                             "-p", "dlr_hand_driver:gains.mcp.kp:=2.5", "--log-level", "warn"]
    assert {(a.node, a.name) for a in args.assignments} == {
        ("manus_driver", "state_timeout"), (None, "diagnostics_rate"), (None, "state_timeout"),
        ("dlr_hand_driver", "gains.mcp.kp")}


@pytest.mark.parametrize(("ros", "message"), [
    (["-p", "kp:=abc"], "parameter 'kp' of manus_driver must be a double like its default 800.0, got 'abc' (string)"),
    (["-p", "manus_driver:state_timeout:=1"], "parameter 'state_timeout' of manus_driver must be a double like its "
                                              "default 0.2, got 1 (integer) (write 1.0)"),
    (["-p", "trigger:=[1, 2]"], "parameter 'trigger' of dlr_hand_driver must be a string"),
    (["-p", "state_timout:=0.3"], "parameter 'state_timout' is not a parameter of any node of this trial"),
    (["-p", "grasp_planner:state_timeout:=0.3"], "parameter 'state_timeout' is not a parameter of node 'grasp_planner'"),
    (["-p", "manus:kp:=1.0"], "no node 'manus' in this trial"),
    (["-p", "kp"], "expected NAME:=VALUE"),
    (["-p"], "-p needs a value"),
    (["--bogus"], "unsupported argument '--bogus'"),
])
def test_bad_arguments_name_the_parameter(ros: list[str], message: str, defaults: dict[str, dict[str, object]]) -> None:
    with pytest.raises(ConfigError) as exc:
        _check(ros, defaults)
    assert message in str(exc.value)
    assert "\n" not in str(exc.value)


def test_bad_parameter_files_are_refused(defaults: dict[str, dict[str, object]], tmp_path: Path) -> None:
    missing = tmp_path / "missing.yaml"
    with pytest.raises(ConfigError, match="no such file"):
        _check([], defaults, [str(missing)])
    bad = tmp_path / "bad.yaml"
    bad.write_text("manus_driver: [unclosed\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        _check(["--params-file", str(bad)], defaults)
    flat = tmp_path / "flat.yaml"
    flat.write_text("kp: 1.0\n")
    with pytest.raises(ConfigError, match="section 'kp' has no 'ros__parameters:' mapping"):
        _check([], defaults, [str(flat)])
    wrong = tmp_path / "wrong.yaml"
    wrong.write_text("dlr_hand_driver:\n  ros__parameters:\n    gains:\n      mcp: {kp: fast}\n")
    with pytest.raises(ConfigError, match=r"wrong.yaml \(dlr_hand_driver\): parameter 'gains.mcp.kp' of dlr_hand_driver"):
        _check([], defaults, [str(wrong)])


def test_a_bad_type_exits_2_before_any_node_starts(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    assert main(["--case", "A", "--output", str(out), "--ros-args", "-p", "kp:=abc"]) == 2
    err = capsys.readouterr().err
    assert err.strip().splitlines() == [
        "reach-and-grasp: -p kp:=abc: parameter 'kp' of manus_driver must be a double like its default 800.0, "
        "got 'abc' (string)"]
    assert not out.exists()  # nothing started, nothing written
    assert main(["--case", "A", "--output", str(out), "--params-file", str(tmp_path / "none.yaml")]) == 2
    assert "no such file" in capsys.readouterr().err


def test_a_params_file_reaches_its_node_in_process(tmp_path: Path) -> None:
    """Scoped to the arm driver, a success tolerance no reach meets: the trial fails in the reach, as the driver says."""
    f = tmp_path / "strict.yaml"
    f.write_text("manus_driver:\n  ros__parameters:\n    success_tolerance: 1.0e-12\n")
    out = tmp_path / "out"
    assert main(["--case", "A", "--output", str(out), "--no-plots", "--quiet", "--params-file", str(f)]) == 1
    report = json.loads((out / "report.json").read_text())
    assert report["failed_phase"] == "reach"
    assert "exceeds the tolerance 0.000 mm" in report["message"]


def test_a_value_the_node_refuses_fails_the_ready_phase_with_its_reason(tmp_path: Path) -> None:
    out = tmp_path / "out"
    res = subprocess.run([str(BIN / "reach-and-grasp"), "--case", "A", "--output", str(out), "--no-plots",
                          "--isolated", "--ros-args", "-p", "state_timeout:=-1.0"],
                         capture_output=True, text=True, timeout=180)
    assert res.returncode == 1, res.stdout + res.stderr
    assert ("FAILED in phase 'ready': a node could not start: parameter 'state_timeout' must be a finite number "
            "in [0.01, 2] s, got -1.0") in res.stderr
    assert "Traceback" not in res.stderr
    start = next(line for line in res.stderr.splitlines() if line.startswith("[start]"))
    assert "ROS_DOMAIN_ID=" in start and "(isolated)" in start   # others can watch the run's domain
    assert not (out / "logs").exists()  # in-process nodes write no log files


def test_ros_args_reach_the_node_processes(tmp_path: Path) -> None:
    out = tmp_path / "out"
    assert main(["--case", "A", "--output", str(out), "--no-plots", "--quiet", "--processes",
                 "--ros-args", "-p", "manus_driver:state_timeout:=-1.0"]) == 1
    report = json.loads((out / "report.json").read_text())
    assert report["failed_phase"] == "ready"
    assert "manus_driver" in report["message"]
    log = (out / "logs" / "manus_driver.log").read_text()
    assert "parameter 'state_timeout' must be a finite number in [0.01, 2] s, got -1.0" in log
    assert "Traceback" not in log


def test_a_driver_started_with_a_wrong_type_says_so_in_one_line(ros_env: dict[str, str]) -> None:
    res = subprocess.run([str(BIN / "manus_driver_node"), "--ros-args", "-p", "kp:=abc"], capture_output=True,
                         text=True, timeout=120, env=ros_env)
    assert res.returncode == 2
    lines = [line for line in res.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "parameter 'kp'" in lines[0] and "'abc'" in lines[0], res.stderr

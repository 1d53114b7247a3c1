"""docs/hardware.md is enough to write a bridge: a reference bridge written from it alone runs a ``--hardware`` trial.

The bridge (test/support/reference_bridge.py) imports message types only. It runs in a process of
its own, on the wall clock, as a lab's bridge would; the trial runs in ``--hardware`` mode (no
simulation backend, the drivers on their 500 Hz timers). The report must be on the trial's clock,
relative to the reach's start, with every field filled.
"""

from __future__ import annotations

import ast
import json
import math
import re
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from support.processes import ros_environment, run_raised
from support.waiting import wait_for

BRIDGE = Path(__file__).parent / "support" / "reference_bridge.py"


def test_the_bridge_imports_message_types_only() -> None:
    tree = ast.parse(BRIDGE.read_text())
    modules = {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    modules |= {n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    project = {"grasp_common", "grasp_planner", "grasp_trial", "manus_driver", "dlr_hand_driver", "sim_backend", "support"}
    assert not {m.split(".")[0] for m in modules} & project
    assert {m for m in modules if m.endswith(".msg")} == {"sensor_msgs.msg"}


def _nulls(x: Any, path: str = "") -> list[str]:
    if x is None:
        return [path]
    if isinstance(x, dict):
        return [p for k, v in x.items() for p in _nulls(v, f"{path}.{k}")]
    if isinstance(x, list):
        return [p for i, v in enumerate(x) for p in _nulls(v, f"{path}[{i}]")]
    return []


STALL_S = 0.5   # s: a pause of the bridge's cycle or of the trial's loops this long is the machine's, not the contract's


def _stalls(bridge_log: str, report: dict[str, Any]) -> list[str]:
    """The stalls of the stand-in machine during one trial: the bridge's late cycles, the drivers' pauses."""
    found = [f"bridge {m.group(1)} s" for m in re.finditer(r"state cycle ([0-9.]+) s after", bridge_log)
             if float(m.group(1)) >= STALL_S]
    found += [f"{name} loop {c['max_gap_ms']:.0f} ms" for name, c in report.get("control", {}).items()
              if (c.get("max_gap_ms") or 0.0) >= 1e3 * STALL_S]     # null: a loop that never ran
    return found


def test_a_hardware_trial_against_the_reference_bridge(node_process: Any, tmp_path: Path,
                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    from grasp_common.arm_model import load_arm
    from grasp_common.isolation import reserve_domain
    from grasp_trial.analysis import load_trial_data
    from grasp_trial.report import arm_tracking

    # A ROS domain of this test's own: a node SIGKILLed by an earlier test of this worker stays a
    # matched publisher until its DDS lease expires, and the bridge (rightly) refuses to apply commands
    # while a command topic has two publishers (seen in full suite runs: the arm never moved).
    domain = str(reserve_domain())
    monkeypatch.setenv("ROS_DOMAIN_ID", domain)
    bridge = node_process(sys.executable, str(BRIDGE), env={**ros_environment(), "ROS_DOMAIN_ID": domain})
    assert wait_for(bridge.alive, 5.0)
    # A loaded 2-core test machine stalls the real-time loops for up to 0.6 s (seen), once 1.3 s during
    # the grasp (its 1.2 s cubic ran out meanwhile, and the 0.5 s to settle with it): a state timeout,
    # tolerances and a settle time to match; the contract, not the control quality, is under test here.
    params = tmp_path / "loaded_machine.yaml"
    params.write_text("/**:\n  ros__parameters:\n    state_timeout: 2.0\n    max_saturation_time: 10.0\n"
                      "    max_stamp_lead: 2.0\n"
                      "manus_driver:\n  ros__parameters:\n    success_tolerance: 0.01\n    path_tolerance: 0.5\n"
                      "dlr_hand_driver:\n  ros__parameters:\n    path_tolerance: 3.0\n    settle_timeout: 5.0\n")
    # The trial in a process of its own, as a lab runs it: in this worker's process, threads left by
    # earlier tests starved its 500 Hz drivers for 2 s now and then (a state-timeout abort, full runs only).
    # A whole process on this shared machine now and then stops for 1-2 s (seen with two CPU burners beside
    # the suite: the bridge's own timer, and even a faulthandler thread armed to report the stall, ran not
    # once). A wall-clock trial rightly fails then; the trial runs again, at most twice, only when the
    # bridge logged such a stall or the trial's own loops paused that long (report "control"), so that a
    # failure of the contract itself still fails here at once.
    for attempt in range(3):
        out = tmp_path / f"hw{attempt}"
        logged = len(bridge.output())
        trial = run_raised([str(Path(sys.executable).parent / "reach-and-grasp"), "--hardware", "--case", "A",
                            "--output", str(out), "--quiet", "--params-file", str(params)],
                           env={**ros_environment(), "ROS_DOMAIN_ID": domain}, timeout=600)
        code = trial.returncode
        assert (out / "report.json").is_file(), (code, trial.stdout[-3000:], trial.stderr[-3000:],
                                                 bridge.output()[-2000:])
        report = json.loads((out / "report.json").read_text())
        stalls = _stalls(bridge.output()[logged:], report)
        if code == 0 or not stalls or attempt == 2:
            break
        print(f"attempt {attempt + 1} failed ({report.get('failed_phase')}: {report.get('message')}) "
              f"while the machine stalled: {stalls}; again")
    assert code == 0, (report.get("failed_phase"), report.get("message"), stalls, bridge.output()[-2000:])
    assert bridge.alive()
    # one time base, relative to the reach's start: no epoch anywhere
    phases = report["phases_s"]
    assert phases["reach"] == pytest.approx(2.0) and phases["grasp"] == pytest.approx(1.2)
    # the driver's own clock, whole control periods: at least the 1 s asked; a stalled loop (wall clock) adds
    assert 1.0 - 0.01 <= phases["settle"] < 600.0
    # after the reach's result, with the start lead; how long after is wall time (the bridge runs on the
    # wall clock), so the upper bound only says "relative, not an epoch" (tests assert no wall time)
    assert 3.0 <= phases["grasp_start"] < 600.0
    run = report["run"]
    assert run["mode"] == "hardware"
    assert 4.2 <= run["motion_sim_s"] < 600.0 and run["motion_wall_s"] > 0
    assert not [p for p in _nulls(report) if p != ".failed_phase"], _nulls(report)
    assert report["arm"]["final_error_mm"] < 10.0 and report["cmc"]["error_mm"] < 10.0
    # the plot's data: the quintic drawn from where the driver's line began, the driver's own error
    data = load_trial_data(out / "trial")
    tr = arm_tracking(data, load_arm())
    # relative to the reach's start (when the first feedback comes is wall time: no bound on it here)
    assert 0.0 <= tr["t"][0] < tr["t"][-1] < 600.0
    start, target = data.events["reach_result"]["start_position"], data.events["reach_goal"]["target"]
    # the quintic's position and speed over the 2 s reach at every recorded sample (s = 10 tau^3 - 15 tau^4
    # + 6 tau^5 of the way from the driver's start; speed 30 L/T tau^2 (1 - tau)^2): exact at each sample,
    # so a stalled recording (a gap of 1.1 s seen on a busy machine; once the first state after the reach's
    # start came 0.3 s late, the line 4.4 mm along) cannot hide or fake it
    length, tau = math.dist(start[:2], target[:2]), np.clip(tr["t"] / 2.0, 0.0, 1.0)
    along = 10.0 * tau**3 - 15.0 * tau**4 + 6.0 * tau**5
    line = np.asarray(start[:2]) + along[:, None] * (np.asarray(target[:2]) - np.asarray(start[:2]))
    assert np.allclose(tr["desired"], line, rtol=0.0, atol=1e-9)
    assert math.dist(tr["desired"][-1], target[:2]) < 1e-6
    assert np.allclose(tr["desired_speed"], 30.0 * length / 2.0 * tau**2 * (1.0 - tau) ** 2, rtol=0.0, atol=1e-9)
    assert (tau > 0.25).any() and (tau < 0.75).any()
    assert max(tr["driver_error"]) <= report["arm"]["max_tracking_error_mm"] / 1e3 + 1e-12
    assert max(tr["driver_error"]) > 0.5 * report["arm"]["max_tracking_error_mm"] / 1e3
    assert set(report["files"]["plots"]) == {"grasp_geometry.png", "hand_tracking.png", "arm_reach.png"}


def test_the_bridge_stops_on_stale_commands_and_on_a_second_commander(ros_context: Any) -> None:
    """The contract's bridge-side rules, as the reference bridge implements them."""
    import time

    from rclpy.node import Node
    from sensor_msgs.msg import JointState
    from support.reference_bridge import COMMAND_TIMEOUT, ReferenceBridge

    bridge = ReferenceBridge(context=ros_context)
    other = Node("second_commander", context=ros_context)
    third = Node("third_commander", context=ros_context)
    try:
        now = time.monotonic()
        bridge.arm_tau, bridge.arm_cmd_at = {"shoulder": 1.5, "elbow": -0.5}, now
        assert bridge._torques(now)[0] == [1.5, -0.5]
        assert bridge._torques(now + 2 * COMMAND_TIMEOUT)[0] == [0.0, 0.0]   # its own watchdog
        assert bridge.watchdog_trips == 1
        first = other.create_publisher(JointState, "/manus/joint_commands", 10)
        assert wait_for(lambda: bridge.count_publishers("/manus/joint_commands") == 1, 10.0)
        assert bridge._torques(now)[0] == [1.5, -0.5]                         # one commander: applied
        second = third.create_publisher(JointState, "/manus/joint_commands", 10)
        assert wait_for(lambda: bridge.count_publishers("/manus/joint_commands") == 2, 10.0)
        assert bridge._torques(now)[0] == [0.0, 0.0]                          # two: zero torque
        assert bridge.commander_refusals >= 1
        del first, second
    finally:
        for n in (third, other, bridge):
            n.destroy_node()


def test_the_bridge_ignores_partial_and_invalid_commands(ros_context: Any) -> None:
    from sensor_msgs.msg import JointState
    from support.reference_bridge import ReferenceBridge

    bridge = ReferenceBridge(context=ros_context)
    try:
        bridge._on_arm_command(JointState(name=["shoulder", "elbow"], effort=[1.0, 2.0]))
        assert bridge.arm_tau == {"shoulder": 1.0, "elbow": 2.0}
        for bad in (JointState(name=["shoulder"], effort=[5.0]),                       # a joint left out
                    JointState(name=["shoulder", "shoulder"], effort=[5.0, 5.0]),      # repeated
                    JointState(name=["shoulder", "elbow"], effort=[5.0, float("nan")]),
                    JointState(name=["shoulder", "elbow"], effort=[5.0])):             # lengths differ
            bridge._on_arm_command(bad)
            assert bridge.arm_tau == {"shoulder": 1.0, "elbow": 2.0}
    finally:
        bridge.destroy_node()

"""The trial's pure parts: trial files, the MCAP recording, the report built from synthetic data."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from grasp_common.arm_model import load_arm
from grasp_common.config import ConfigError
from grasp_common.hand_model import JOINT_NAMES
from grasp_trial.recording import Recorder, message_definition, read_recording
from grasp_trial.report import Series, TrialData, build_report, hand_tracking, render_markdown, report_json
from grasp_trial.trial_config import TrialConfig, case_path, load_trial


@pytest.mark.parametrize("case,radius", [("A", 0.0224), ("B", 0.0236), ("C", 0.0158)])
def test_paper_cases(case: str, radius: float) -> None:
    t = load_trial(case_path(case))
    assert t.radius == radius
    assert t.object_position == (-0.051, -0.257, 0.0)
    assert t.start == (-0.1, 0.1)
    assert (t.reach_duration, t.settle_time, t.grasp_duration) == (2.0, 1.0, 1.2)
    assert t.total_time == pytest.approx(4.2)
    assert TrialConfig.from_dict(t.to_dict()) == t


def test_little_finger_case_and_unknown_case() -> None:
    assert load_trial(case_path("A_little")).fingers == ("little",)
    with pytest.raises(ConfigError, match="known cases: .*A"):
        case_path("Z")


@pytest.mark.parametrize("patch,match", [
    ({"object": {"position": [0, 0, 0]}}, "object.radius"),
    ({"object": {"position": [0, 0], "radius": 0.02}}, "object.position"),
    ({"object": {"position": [0, 0, 0], "radius": -0.02}}, "object.radius"),
    ({"object": {"position": [0, 0, 0], "radius": 0.02, "axis": [0, 0, 0]}}, "axis"),
    ({"object": {"position": [0, 0, 0], "radius": 0.02}, "planner": {"fingers": ["pinky"]}}, "unknown finger"),
    ({"object": {"position": [0, 0, 0], "radius": 0.02}, "arm": {"reach_duration": 0}}, "reach_duration"),
    ({"object": {"position": [float("nan"), 0, 0], "radius": 0.02}}, "finite"),
    ({"object": {"position": [0, 0, 0], "radius": 0.02}, "hand": {"clamp_to_limits": "yes"}}, "clamp_to_limits"),
])
def test_bad_trial_files_name_the_field(tmp_path: Path, patch: dict, match: str) -> None:
    import yaml

    p = tmp_path / "t.yaml"
    p.write_text(yaml.safe_dump(patch))
    with pytest.raises(ConfigError, match=match):
        load_trial(p)


def test_message_definitions_are_complete() -> None:
    text = message_definition("grasp_interfaces/msg/ContactArray")
    for dep in ("MSG: std_msgs/Header", "MSG: builtin_interfaces/Time", "MSG: grasp_interfaces/Contact",
                "MSG: geometry_msgs/Point"):
        assert dep in text
    assert text.count("MSG: builtin_interfaces/Time") == 1


def test_recording_roundtrip_and_third_party_decoding(tmp_path: Path) -> None:
    from mcap_ros2.reader import read_ros2_messages
    from sensor_msgs.msg import JointState

    from grasp_interfaces.msg import Contact, ContactArray

    path = tmp_path / "r"  # a bag folder
    rec = Recorder(path)
    js = JointState(name=["shoulder", "elbow"], position=[0.1, -0.2], velocity=[0.0, 1.0], effort=[2.0, 3.0])
    rec.write_message("/manus/joint_states", js, 1_000)
    rec.write_message("/c", ContactArray(contacts=[Contact(finger="ring", link="distal", normal_force=1.5)]), 2_000)
    rec.close()
    rec.close()  # idempotent
    back = read_recording(path)
    assert back.messages("/manus/joint_states")[0] == (1_000, js)
    assert back.messages("/c")[0][1].contacts[0].finger == "ring"
    # An independent decoder (the one Foxglove-style tools use) reads the schemas we wrote.
    decoded = {m.channel.topic: m.ros_msg for m in read_ros2_messages(str(rec.path))}
    assert list(decoded["/manus/joint_states"].position) == [0.1, -0.2]
    assert decoded["/c"].contacts[0].normal_force == 1.5


def _synthetic(duration: float = 1.2) -> TrialData:
    """A hand that follows its cubic exactly, and an arm at rest at the planned CMC."""
    arm = load_arm()
    names = list(JOINT_NAMES)
    target = {n: (0.6 if n.endswith(("mcp", "pip", "dip")) and not n.startswith("thumb") else 0.0) for n in names}
    t = np.arange(0.0, 10.0 + 1e-9, 0.002)
    tau = np.clip((t - 5.0) / duration, 0.0, 1.0)
    s = 3 * tau**2 - 2 * tau**3
    q0 = np.zeros(len(names))
    qf = np.array([target[n] for n in names])
    pos = q0 + s[:, None] * (qf - q0)
    q_arm = arm.ik(arm.cmc_to_ee(np.array([-0.1, -0.15, arm.cmc_height])))
    arm_series = Series(t, list(arm.joint_names), np.tile(q_arm, (t.size, 1)), np.zeros((t.size, 2)))
    hand_series = Series(t, names, pos, np.zeros_like(pos))
    cmc = list(arm.ee_to_cmc(arm.fk(q_arm)))
    events = {
        "trial": {"config": {"name": "S", "radius": 0.02, "object_position": [0, 0, 0], "fingers": [],
                             "paper_reference": {"mcp_deg": [1, 2, 3, 4]}}, "run": {"mode": "test"}},
        "plan": {"success": True, "cmc_m": cmc, "joints": target, "objective_m": 0.25, "alpha_rad": 0.0,
                 "axis_distance_m": 0.1, "palm_offset_m": 0.05, "solve_time_s": 1e-3, "warnings": [],
                 "fingers": {f: {"tip_clearance_m": -0.01, "dip_geometric_rad": 0.3}
                             for f in ("index", "middle", "ring", "little")}},
        "reach_goal": {"start_s": 2.0, "duration_s": 2.0, "settle_s": 1.0, "target": cmc, "start_cmc": cmc},
        "reach_result": {"success": True, "message": "ok", "final_error": 1e-4, "max_error": 2e-3, "elapsed": 3.0,
                         "end_s": 5.0, "saturated": False},
        "grasp_goal": {"start_s": 5.0, "duration_s": duration, "target": target},
        "grasp_result": {"success": True, "message": "ok", "stopped_on_contact": ["ring"], "elapsed": 1.3, "end_s": 6.3,
                         "joint_names": names, "final_error": [0.0] * len(names)},
        "end": {"status": "success", "failed_phase": None, "message": "every phase succeeded"},
    }
    return TrialData(events, arm_series, hand_series, [(5.5, [{"finger": "ring", "link": "distal", "normal_force": 2.0}])])


def test_a_trial_cut_short_before_its_grasp_states_still_gets_a_report() -> None:
    """Hand states that stop before the grasp's start (a bridge silent from then on: the grasp failed on
    its state timeout) leave nothing to compare: no tracking figures, no exception (seen on a loaded
    machine: the trial wrote no report)."""
    data = _synthetic()
    keep = data.hand.t < 4.0
    data = TrialData(data.events, data.arm, Series(data.hand.t[keep], data.hand.names, data.hand.position[keep],
                                                   data.hand.velocity[keep]), data.contacts)
    data.events["grasp_result"] = {"success": False, "message": "safe stop: no joint state for 2.002 s",
                                   "elapsed": 2.0, "end_s": 7.0}
    assert hand_tracking(data) == {}
    report = build_report(data, load_arm())
    assert "hand_tracking_max_error_deg" not in report
    assert "safe stop" in render_markdown(report)


def test_report_from_synthetic_trial() -> None:
    data = _synthetic()
    report = build_report(data, load_arm())
    assert report["status"] == "success"
    assert report["cmc"]["error_mm"] == pytest.approx(0.0, abs=1e-9)
    for f in ("index", "middle", "ring", "little"):
        assert report["fingers"][f]["planned_deg"]["mcp"] == pytest.approx(math.degrees(0.6))
        assert report["fingers"][f]["difference_deg"]["pip"] == pytest.approx(0.0, abs=1e-9)
    assert report["fingers"]["ring"]["stopped_on_contact"] and not report["fingers"]["index"]["stopped_on_contact"]
    assert report["phases_s"] == pytest.approx({"reach": 2.0, "settle": 1.0, "grasp": 1.2, "hold": 0.1,
                                                "grasp_start": 3.0, "total": 4.2})
    assert report["contacts"]["ring_distal"]["max_normal_force_n"] == 2.0
    # The hand follows the cubic exactly: the tracking error is zero.
    assert max(report["hand_tracking_max_error_deg"].values()) == pytest.approx(0.0, abs=1e-9)
    assert any("penetrate" in w for w in report["warnings"])
    md = render_markdown(report)
    assert "| MCP planned |" in md and "| MCP paper Table I, predicted |" in md and "SUCCESS" in md
    assert json.loads(report_json(report))["status"] == "success"


def test_tracking_error_sign() -> None:
    """Error = desired - measured: a hand lagging its cubic has positive errors while closing."""
    data = _synthetic()
    data.hand.position[:] = np.roll(data.hand.position, 10, axis=0)  # 20 ms late
    tr = hand_tracking(data)
    i = data.hand.names.index("index_mcp")
    assert tr["error"][:, i].max() > 0 and tr["error"][:, i].min() >= -1e-12


def test_command_gaps_within_the_window() -> None:
    from grasp_trial.report import command_gaps

    t = np.concatenate([np.arange(0.0, 1.0, 0.002), [1.2, 1.202]])
    g = command_gaps(t, 0.0, 1.1)
    assert g["commands"] == 500 and g["max_gap_ms"] == pytest.approx(2.0) and g["median_gap_ms"] == pytest.approx(2.0)
    assert command_gaps(t, 0.0, 2.0)["max_gap_ms"] == pytest.approx(1200.0 - 998.0)
    assert math.isnan(command_gaps(t, 5.0, 6.0)["max_gap_ms"])
    # a state re-sent by the lockstep backend is answered twice: one control cycle
    again = np.concatenate([t, t[100:103]])
    assert command_gaps(again, 0.0, 1.1) == g


def test_resent_states_count_once_in_a_series() -> None:
    from grasp_trial.report import series_from_messages
    from sensor_msgs.msg import JointState

    def state(stamp_ms: int, q: float) -> JointState:
        m = JointState(name=["shoulder", "elbow"], position=[q, -q], velocity=[0.0, 0.0])
        m.header.stamp.nanosec = stamp_ms * 1_000_000
        return m

    msgs = [(0, state(0, 0.0)), (1, state(2, 0.1)), (2, state(2, 0.1)), (3, state(4, 0.2))]
    s = series_from_messages(msgs, ["shoulder", "elbow"])
    np.testing.assert_allclose(s.t, [0.0, 0.002, 0.004])
    np.testing.assert_allclose(s.position[:, 0], [0.0, 0.1, 0.2])


def test_a_paused_controller_is_a_report_warning() -> None:
    data = _synthetic()
    steady = np.arange(2.0, 6.3, 0.002)
    data.command_times = {"arm": steady, "hand": steady}
    report = build_report(data, load_arm(), command_gap_warning=0.01)
    assert report["control"]["hand"]["max_gap_ms"] == pytest.approx(2.0)
    assert not any("paused" in w for w in report["warnings"])
    data.command_times["hand"] = steady[(steady < 5.5) | (steady > 5.7)]   # 0.2 s without a hand command
    report = build_report(data, load_arm(), command_gap_warning=0.01)
    assert report["control"]["hand"]["max_gap_ms"] == pytest.approx(202.0, abs=0.5)
    assert any("hand driver's commands paused for up to 202" in w for w in report["warnings"])
    assert "| hand |" in render_markdown(report)


def test_a_driver_is_ready_once_it_answers_a_state_not_on_its_first_command(ros_context: object) -> None:
    """On its timer a driver commands zero torque before its first state, stamped with its clock; the trial
    must not send goals then (the reach was refused: "no joint state received yet"). Fed to the
    executive's recorder callbacks directly, no DDS."""
    from grasp_common.ros import ns_to_stamp
    from grasp_trial.executive import TrialExecutive
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    x = TrialExecutive(load_trial(case_path("A")), load_arm(), None, simulation=False, context=ros_context)
    try:
        topics = {t: x._recorder_cb(t, "sensor_msgs/msg/JointState") for t in
                  ("/manus/joint_states", "/dlr_hand/joint_states", "/manus/joint_commands", "/dlr_hand/joint_commands")}

        def send(topic: str, stamp_ns: int) -> None:
            msg = JointState()
            msg.header.stamp = ns_to_stamp(stamp_ns)
            topics[topic](serialize_message(msg))

        send("/manus/joint_commands", 5_000)          # zero torque before any state, stamped with the clock
        send("/dlr_hand/joint_commands", 5_001)
        send("/manus/joint_states", 7_000)
        send("/dlr_hand/joint_states", 7_000)
        send("/manus/joint_commands", 7_500)          # still the driver's clock: it has not seen the state
        assert x.have_states() and not x.drivers_commanding()
        send("/manus/joint_commands", 7_000)          # the arm answered a state
        assert not x.drivers_commanding()
        send("/dlr_hand/joint_commands", 7_000)
        assert x.drivers_commanding()
    finally:
        x.destroy_node()

"""Reading a trial back from its MCAP recording into :class:`grasp_trial.report.TrialData`."""

from __future__ import annotations

import json
import os

import numpy as np
from grasp_common.arm_model import load_arm
from grasp_common.config import node_parameters
from grasp_common.hand_model import JOINT_NAMES
from grasp_common.ros import stamp_to_ns

from grasp_trial.recording import read_recording
from grasp_trial.report import NS, TrialData, series_from_messages


def load_trial_data(path: str | os.PathLike[str]) -> TrialData:
    """The events, joint-state series and contacts of a recorded trial."""
    settings = node_parameters("trial.yaml", "trial_executive")
    topics = dict(entry.partition(":")[::2] for entry in settings["record_topics"])
    arm_topic = next(t for t in topics if t.endswith("manus/joint_states"))
    hand_topic = next(t for t in topics if t.endswith("dlr_hand/joint_states"))
    contact_topic = next((t for t, ty in topics.items() if ty.endswith("ContactArray")), None)
    command_topics = {name: t for name, suffix in (("arm", "manus/joint_commands"), ("hand", "dlr_hand/joint_commands"))
                      for t in topics if t.endswith(suffix)}
    events_topic = settings["events_topic"]
    wanted = {arm_topic, hand_topic, events_topic, *command_topics.values()} | ({contact_topic} if contact_topic else set())
    rec = read_recording(path, wanted)
    events = {}
    for _, msg in rec.messages(events_topic):
        ev = json.loads(msg.data)
        events[ev["event"]] = ev
    # Trial time zero = the reach's start (integer ns), so that the report does not depend on when,
    # in sim time, the trial began.
    origin = int(events["reach_goal"]["start_ns"]) if "reach_goal" in events else 0
    for ev in events.values():
        for key in ("start", "end"):
            if f"{key}_ns" in ev:
                ev[f"{key}_s"] = (int(ev[f"{key}_ns"]) - origin) / NS
    arm = load_arm()
    contacts = []
    if contact_topic:
        for t_ns, msg in rec.messages(contact_topic):
            if msg.contacts:
                contacts.append(((t_ns - origin) / NS, [{"finger": c.finger, "link": c.link, "joint": c.joint,
                                              "normal_force": c.normal_force,
                                              "point": [c.point.x, c.point.y, c.point.z]} for c in msg.contacts]))
    command_times = {name: np.array([(stamp_to_ns(m.header.stamp) - origin) / NS for _, m in rec.messages(t)])
                     for name, t in command_topics.items()}
    return TrialData(events=events, command_times=command_times,
                     arm=series_from_messages(rec.messages(arm_topic), list(arm.joint_names), origin),
                     hand=series_from_messages(rec.messages(hand_topic), list(JOINT_NAMES), origin),
                     contacts=contacts)

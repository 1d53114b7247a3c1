"""The trial's recording as a rosbag2 bag, read by a third party (the ``rosbags`` library).

A bag written here with the QoS the suite's publishers offer; ``test_grasp_trial_e2e`` runs the
same checks on a real trial's bag (:func:`check_bag`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml
from grasp_common.ros import LATCHED_QOS, STREAM_WRITER_QOS
from grasp_trial.recording import METADATA_FILE, Recorder, mcap_of, offered_qos, read_recording, run_folder


def check_bag(bag: Path, latched: tuple[str, ...]) -> dict[str, int]:
    """Read ``bag`` with rosbags: every message decodes, counts match metadata.yaml, QoS as offered.

    Returns the message count per topic.
    """
    from mcap.reader import make_reader
    from rosbags.highlevel import AnyReader
    from rosbags.interfaces import QosDurability

    meta = yaml.safe_load((bag / METADATA_FILE).read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap" and meta["ros_distro"] == "jazzy"
    assert meta["relative_file_paths"] == [mcap_of(bag).name] and meta["files"][0]["path"] == mcap_of(bag).name
    declared = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    for t in declared.values():
        tm = t["topic_metadata"]
        assert tm["serialization_format"] == "cdr" and tm["type_description_hash"].startswith("RIHS01_")
        assert isinstance(tm["offered_qos_profiles"], list) and tm["offered_qos_profiles"], tm["name"]
    counts: dict[str, int] = {}
    first, last = None, None
    with AnyReader([bag]) as reader:  # also checks every type hash against the schemas' definitions
        by_topic = {c.topic: c for c in reader.connections}
        assert set(by_topic) == set(declared)
        for conn, t, raw in reader.messages():
            reader.deserialize(raw, conn.msgtype)  # every message of every topic decodes
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            first = t if first is None else min(first, t)
            last = t if last is None else max(last, t)
        for topic in latched:
            qos = by_topic[topic].ext.offered_qos_profiles  # type: ignore[union-attr]
            assert qos and all(q.durability == QosDurability.TRANSIENT_LOCAL for q in qos), (topic, qos)
    assert counts == {name: t["message_count"] for name, t in declared.items()}
    assert sum(counts.values()) == meta["message_count"] > 0
    assert meta["starting_time"]["nanoseconds_since_epoch"] == first
    assert meta["duration"]["nanoseconds"] == last - first  # type: ignore[operator]
    with open(mcap_of(bag), "rb") as fh:  # the channels carry rosbag2's metadata too
        summary = make_reader(fh).get_summary()
        assert summary is not None
        for ch in summary.channels.values():
            assert yaml.safe_load(ch.metadata["offered_qos_profiles"]) == \
                declared[ch.topic]["topic_metadata"]["offered_qos_profiles"]
            assert ch.metadata["topic_type_hash"] == declared[ch.topic]["topic_metadata"]["type_description_hash"]
    return counts


def test_a_bag_written_here_reads_with_rosbags(tmp_path: Path) -> None:
    from sensor_msgs.msg import JointState
    from visualization_msgs.msg import Marker, MarkerArray

    from grasp_interfaces.msg import Contact, ContactArray

    bag = tmp_path / "run" / "trial"
    rec = Recorder(bag)
    rec.set_offered_qos("/manus/joint_states", [offered_qos(STREAM_WRITER_QOS)])
    rec.set_offered_qos("/markers", [offered_qos(LATCHED_QOS)])
    rec.set_offered_qos("/c", [offered_qos(STREAM_WRITER_QOS)])
    for k in range(5):
        rec.write_message("/manus/joint_states", JointState(name=["shoulder"], position=[0.1 * k]), 1_000 + k)
    rec.write_message("/markers", MarkerArray(markers=[Marker(ns="plan", id=3)]), 1_002)
    rec.write_message("/c", ContactArray(contacts=[Contact(finger="ring", link="distal")]), 1_010)
    rec.close()
    assert check_bag(bag, latched=("/markers",)) == {"/manus/joint_states": 5, "/markers": 1, "/c": 1}
    qos: Any = yaml.safe_load((bag / METADATA_FILE).read_text())["rosbag2_bagfile_information"][
        "topics_with_message_count"][1]["topic_metadata"]["offered_qos_profiles"][0]
    assert qos["durability"] == "transient_local" and qos["reliability"] == "reliable" and qos["depth"] == 1
    assert qos["history"] == "keep_last"
    # our own reader takes the folder or its file, and knows the run's folder
    assert read_recording(bag).messages("/markers")[0][1].markers[0].id == 3
    assert read_recording(mcap_of(bag)).messages("/c")[0][0] == 1_010
    assert run_folder(bag) == tmp_path / "run" == run_folder(mcap_of(bag))

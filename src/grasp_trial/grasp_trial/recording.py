"""A trial's recording: a rosbag2 bag (a folder: ``metadata.yaml`` and one MCAP file), as Jazzy writes it.

``metadata.yaml`` is rosbag2's format version 9 (``storage_identifier: mcap``; per topic its type,
``offered_qos_profiles`` and ``type_description_hash``, and its message count; the bag's start,
duration and files). The MCAP file is in the ``ros2`` profile (``ros2msg`` schemas, CDR messages),
each channel carrying ``offered_qos_profiles`` and ``topic_type_hash`` metadata, and a ``rosbag2``
metadata record, as rosbag2's MCAP storage plugin writes them: ``ros2 bag`` on a full install,
Foxglove, PlotJuggler and the ``rosbags`` library read it, and a replay keeps the latched topics
transient local. Messages are written as received (serialized CDR bytes), stamped with simulation
time when the trial runs in simulation. :func:`read_recording` reads a bag (its folder or its MCAP
file) back into ROS message objects.
"""

from __future__ import annotations

import importlib
import json
import os
import re
import sys
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import yaml
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

_PRIMITIVES = {
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
    "uint32", "int64", "uint64", "string", "wstring",
}
_SEPARATOR = "=" * 80
BAG_VERSION = 9
"""rosbag2's metadata format version of ROS 2 Jazzy."""
ROS_DISTRO = "jazzy"
METADATA_FILE = "metadata.yaml"


def _share_dirs() -> list[Path]:
    dirs = [Path(p) / "share" for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    dirs.append(Path(sys.prefix) / "share")
    return dirs


def _definition_file(pkg: str, kind: str, name: str) -> Path:
    for share in _share_dirs():
        path = share / pkg / kind / f"{name}.msg"
        if path.is_file():
            return path
    raise FileNotFoundError(f"no message definition {pkg}/{kind}/{name}.msg in {[str(d) for d in _share_dirs()]}")


def _field_types(text: str, pkg: str) -> list[str]:
    """Complex field types of a .msg text, as ``pkg/Type``."""
    out = []
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if not line or "=" in line.split()[0] or len(line.split()) < 2:
            continue
        typ = re.sub(r"\[.*?\]$", "", line.split()[0])
        typ = re.sub(r"<=\d+$", "", typ)
        if typ in _PRIMITIVES or typ.startswith(("string<=", "wstring<=")):
            continue
        if typ == "Header":
            typ = "std_msgs/Header"
        elif "/" not in typ:
            typ = f"{pkg}/{typ}"
        out.append(typ.replace("/msg/", "/"))
    return out


def message_definition(type_name: str) -> str:
    """The full ``ros2msg`` definition of a type (``pkg/msg/Type``), dependencies appended as rosbag2 does."""
    pkg, kind, name = type_name.split("/")
    main = _definition_file(pkg, kind, name).read_text()
    parts = [main.rstrip("\n")]
    seen: set[str] = set()
    stack = list(reversed(_field_types(main, pkg)))
    while stack:
        dep = stack.pop()
        if dep in seen:
            continue
        seen.add(dep)
        dpkg, dname = dep.split("/")
        text = _definition_file(dpkg, "msg", dname).read_text()
        parts.append(f"{_SEPARATOR}\nMSG: {dep}\n{text.rstrip()}")
        stack.extend(reversed(_field_types(text, dpkg)))
    return "\n".join(parts) + "\n"


def type_description_hash(type_name: str) -> str:
    """The type's ``RIHS01_...`` hash, from the ``.json`` type description its package installs ("" if none)."""
    pkg, kind, name = type_name.split("/")
    for share in _share_dirs():
        path = share / pkg / kind / f"{name}.json"
        if path.is_file():
            for entry in json.loads(path.read_text()).get("type_hashes", []):
                if entry.get("type_name") == type_name:
                    return str(entry["hash_string"])
    return ""


def _duration(ns: int) -> dict[str, int]:
    sec, nsec = divmod(int(ns), 1_000_000_000)
    return {"sec": sec, "nsec": nsec}


def offered_qos(profile: Any) -> dict[str, Any]:
    """One entry of rosbag2's ``offered_qos_profiles`` (format 9: policies by name) from an rclpy QoS profile.

    ``profile`` is what ``get_publishers_info_by_topic`` reports (or a publisher's ``qos_profile``);
    an infinite duration is written as rosbag2 writes it (``sec: 9223372036, nsec: 854775807``).
    """
    return {
        "history": profile.history.name.lower(),
        "depth": int(profile.depth),
        "reliability": profile.reliability.name.lower(),
        "durability": profile.durability.name.lower(),
        "deadline": _duration(profile.deadline.nanoseconds),
        "lifespan": _duration(profile.lifespan.nanoseconds),
        "liveliness": profile.liveliness.name.lower(),
        "liveliness_lease_duration": _duration(profile.liveliness_lease_duration.nanoseconds),
        "avoid_ros_namespace_conventions": bool(profile.avoid_ros_namespace_conventions),
    }


def _dump(data: Any) -> str:
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=False, width=1 << 16)


@dataclass
class _Topic:
    type_name: str
    count: int = 0


class Recorder:
    """Writes serialized ROS messages into a rosbag2 bag: the folder ``path`` (created), holding
    ``<folder name>_0.mcap`` and, once closed, ``metadata.yaml``.

    Give each topic the QoS its publishers offer (:meth:`set_offered_qos`) before its first message
    is written (or, ``deferred``, before :meth:`close`). With ``deferred=True`` messages are kept in
    memory and written when the recorder closes, so that recording costs the trial's control loops
    nothing but a list append.
    """

    def __init__(self, path: str | os.PathLike[str], deferred: bool = False) -> None:
        self.bag = Path(path)
        self.bag.mkdir(parents=True, exist_ok=True)
        self.path = self.bag / f"{self.bag.name}_0.mcap"
        (self.bag / METADATA_FILE).unlink(missing_ok=True)  # written again on close
        self._file: IO[bytes] = open(self.path, "wb")
        self._writer = Writer(self._file, compression=CompressionType.ZSTD)
        self._writer.start(profile="ros2", library="grasp_trial")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._seq: dict[str, int] = {}
        self._qos: dict[str, list[dict[str, Any]]] = {}
        self._topics: dict[str, _Topic] = {}
        self._first_ns: int | None = None
        self._last_ns: int | None = None
        self.count = 0
        self._closed = False
        self._deferred = deferred
        self._pending: list[tuple[str, str, bytes, int]] = []

    def set_offered_qos(self, topic: str, profiles: list[dict[str, Any]]) -> None:
        """The QoS profiles offered on ``topic`` (:func:`offered_qos` of each publisher)."""
        self._qos[topic] = list(profiles)

    def _channel(self, topic: str, type_name: str) -> int:
        cid = self._channels.get(topic)
        if cid is None:
            sid = self._schemas.get(type_name)
            if sid is None:
                sid = self._writer.register_schema(name=type_name, encoding="ros2msg",
                                                   data=message_definition(type_name).encode())
                self._schemas[type_name] = sid
            metadata = {"offered_qos_profiles": _dump(self._qos.get(topic, [])) if self._qos.get(topic) else "",
                        "topic_type_hash": type_description_hash(type_name)}
            cid = self._writer.register_channel(topic=topic, message_encoding="cdr", schema_id=sid,
                                                metadata=metadata)
            self._channels[topic] = cid
            self._seq[topic] = 0
            self._topics[topic] = _Topic(type_name)
        return cid

    def write(self, topic: str, type_name: str, data: bytes, log_time_ns: int) -> None:
        """Record one serialized message on ``topic`` at ``log_time_ns``."""
        if self._closed:
            return
        if self._deferred:
            self._pending.append((topic, type_name, data, log_time_ns))
            return
        self._add(topic, type_name, data, log_time_ns)

    def _add(self, topic: str, type_name: str, data: bytes, log_time_ns: int) -> None:
        cid = self._channel(topic, type_name)
        self._seq[topic] += 1
        self._writer.add_message(channel_id=cid, log_time=int(log_time_ns), data=bytes(data),
                                 publish_time=int(log_time_ns), sequence=self._seq[topic])
        self._topics[topic].count += 1
        self.count += 1
        t = int(log_time_ns)
        self._first_ns = t if self._first_ns is None else min(self._first_ns, t)
        self._last_ns = t if self._last_ns is None else max(self._last_ns, t)

    def metadata(self) -> dict[str, Any]:
        """The bag's ``rosbag2_bagfile_information`` (what ``metadata.yaml`` holds), format 9."""
        start = self._first_ns or 0
        duration = (self._last_ns - start) if self._last_ns is not None else 0
        topics = [{"topic_metadata": {"name": name, "type": t.type_name, "serialization_format": "cdr",
                                      "offered_qos_profiles": self._qos.get(name, []),
                                      "type_description_hash": type_description_hash(t.type_name)},
                   "message_count": t.count} for name, t in self._topics.items()]
        return {
            "version": BAG_VERSION,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": self.count,
            "topics_with_message_count": topics,
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [self.path.name],
            "files": [{"path": self.path.name, "starting_time": {"nanoseconds_since_epoch": start},
                       "duration": {"nanoseconds": duration}, "message_count": self.count}],
            "custom_data": None,
            "ros_distro": ROS_DISTRO,
        }

    def write_message(self, topic: str, msg: Any, log_time_ns: int) -> None:
        """Record a ROS message object (serialized here)."""
        self.write(topic, type_name_of(msg), serialize_exact(msg), log_time_ns)

    def close(self) -> None:
        """Finish the file (idempotent)."""
        if not self._closed:
            self._closed = True
            pending, self._pending = self._pending, []
            for item in sorted(pending, key=lambda m: m[3]):  # stable: arrival order within one time
                self._add(*item)
            meta = self.metadata()
            self._writer.add_metadata("rosbag2", {"serialized_metadata": _dump(meta)})
            self._writer.finish()
            self._file.close()
            (self.bag / METADATA_FILE).write_text(_dump({"rosbag2_bagfile_information": meta}))


def serialize_exact(msg: Any) -> bytes:
    """The CDR bytes of a message, without the trailing bytes rclpy's ``serialize_message`` adds.

    Jazzy's Fast DDS rmw returns its size estimate as the length (seen: 8 bytes of garbage after a
    JointState), which strict readers (rosbags) refuse. The message is the shortest prefix that
    deserializes: Fast CDR refuses a buffer one byte short, so the search is exact.
    """
    from rclpy.serialization import deserialize_message, serialize_message

    data = bytes(serialize_message(msg))
    cls = type(msg)
    lo, hi = 4, len(data)  # the shortest prefix that deserializes lies in (lo, hi]
    while hi - lo > 1:
        mid = (lo + hi) // 2
        try:
            deserialize_message(data[:mid], cls)
            hi = mid
        except Exception:  # rclpy raises its RMWError: too short
            lo = mid
    return data[:hi]


def type_name_of(msg_or_cls: Any) -> str:
    """``pkg/msg/Type`` of a generated message instance or class."""
    cls = msg_or_cls if isinstance(msg_or_cls, type) else type(msg_or_cls)
    parts = cls.__module__.split(".")
    return f"{parts[0]}/{parts[1]}/{cls.__name__}"


def message_class(type_name: str) -> Any:
    """The generated class of ``pkg/msg/Type``."""
    pkg, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


@dataclass
class Recording:
    """A recording read back: per topic, the (log time ns, message) pairs in time order."""

    path: Path
    topics: dict[str, list[tuple[int, Any]]] = field(default_factory=dict)
    types: dict[str, str] = field(default_factory=dict)

    def messages(self, topic: str) -> list[tuple[int, Any]]:
        """The messages of one topic (empty when it was not recorded)."""
        return self.topics.get(topic, [])


def mcap_of(path: str | os.PathLike[str]) -> Path:
    """The MCAP file of a recording given as a bag folder (its ``metadata.yaml``'s file) or as the file."""
    p = Path(path)
    if not p.is_dir():
        return p
    meta = p / METADATA_FILE
    if meta.is_file():
        try:
            files = yaml.safe_load(meta.read_text())["rosbag2_bagfile_information"]["relative_file_paths"]
            return p / Path(files[0]).name
        except (yaml.YAMLError, KeyError, IndexError, TypeError):
            raise ValueError(f"{meta}: not a rosbag2 metadata file") from None
    found = sorted(p.glob("*.mcap"))
    if not found:
        raise FileNotFoundError(f"{p}: neither a metadata.yaml nor an .mcap file in this folder")
    return found[0]


def run_folder(path: str | os.PathLike[str]) -> Path:
    """The trial's output folder of a recording (the bag folder's parent)."""
    p = Path(path)
    return p.parent if p.is_dir() else p.parent.parent if (p.parent / METADATA_FILE).is_file() else p.parent


def iter_raw(path: str | os.PathLike[str], topics: set[str] | None = None,
             log_time_order: bool = True) -> Iterator[tuple[str, str, int, bytes]]:
    """(topic, type name, log time ns, CDR bytes) for every message of a bag (folder or MCAP file).

    In log-time order (ties in file order), or in file order with ``log_time_order=False`` (cheaper:
    no merge of the chunks); only the given topics when ``topics`` is not None.
    """
    with open(mcap_of(path), "rb") as fh:
        reader = make_reader(fh)
        wanted = None if topics is None else sorted(topics)
        for schema, channel, message in reader.iter_messages(topics=wanted, log_time_order=log_time_order):
            yield channel.topic, (schema.name if schema else ""), message.log_time, message.data


def _log_time(item: tuple[int, Any]) -> int:
    return item[0]


def read_recording(path: str | os.PathLike[str], topics: set[str] | None = None) -> Recording:
    """Read (a subset of the topics of) an MCAP recording into ROS message objects."""
    from rclpy.serialization import deserialize_message

    rec = Recording(Path(path))
    classes: dict[str, Any] = {}
    for topic, type_name, t, data in iter_raw(path, topics, log_time_order=False):
        cls = classes.get(type_name)
        if cls is None:
            cls = classes[type_name] = message_class(type_name)
        rec.topics.setdefault(topic, []).append((t, deserialize_message(data, cls)))
        rec.types[topic] = type_name
    for series in rec.topics.values():   # per topic in log-time order, ties in file order (a stable sort)
        series.sort(key=_log_time)
    return rec

"""MCAP recordings of a trial, in the ``ros2`` profile (``ros2msg`` schemas, CDR messages).

The files open in Foxglove and PlotJuggler, and with ``ros2 bag`` on a full ROS 2 install. Messages
are written as received (serialized CDR bytes), stamped with simulation time when the trial runs in
simulation. :func:`read_recording` reads one back into ROS message objects.
"""

from __future__ import annotations

import importlib
import os
import re
import sys
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

_PRIMITIVES = {
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
    "uint32", "int64", "uint64", "string", "wstring",
}
_SEPARATOR = "=" * 80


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


class Recorder:
    """Writes serialized ROS messages into an MCAP file.

    With ``deferred=True`` messages are kept in memory and written when the recorder closes, so
    that recording costs the trial's control loops nothing but a list append.
    """

    def __init__(self, path: str | os.PathLike[str], deferred: bool = False) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file: IO[bytes] = open(self.path, "wb")
        self._writer = Writer(self._file, compression=CompressionType.ZSTD)
        self._writer.start(profile="ros2", library="grasp_trial")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._seq: dict[str, int] = {}
        self.count = 0
        self._closed = False
        self._deferred = deferred
        self._pending: list[tuple[str, str, bytes, int]] = []

    def _channel(self, topic: str, type_name: str) -> int:
        cid = self._channels.get(topic)
        if cid is None:
            sid = self._schemas.get(type_name)
            if sid is None:
                sid = self._writer.register_schema(name=type_name, encoding="ros2msg",
                                                   data=message_definition(type_name).encode())
                self._schemas[type_name] = sid
            cid = self._writer.register_channel(topic=topic, message_encoding="cdr", schema_id=sid)
            self._channels[topic] = cid
            self._seq[topic] = 0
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
        self.count += 1

    def write_message(self, topic: str, msg: Any, log_time_ns: int) -> None:
        """Record a ROS message object (serialized here)."""
        from rclpy.serialization import serialize_message

        self.write(topic, type_name_of(msg), serialize_message(msg), log_time_ns)

    def close(self) -> None:
        """Finish the file (idempotent)."""
        if not self._closed:
            self._closed = True
            pending, self._pending = self._pending, []
            for item in sorted(pending, key=lambda m: m[3]):  # stable: arrival order within one time
                self._add(*item)
            self._writer.finish()
            self._file.close()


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


def iter_raw(path: str | os.PathLike[str]) -> Iterator[tuple[str, str, int, bytes]]:
    """(topic, type name, log time ns, CDR bytes) for every message of an MCAP file, in log-time order."""
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        for schema, channel, message in reader.iter_messages(log_time_order=True):
            yield channel.topic, (schema.name if schema else ""), message.log_time, message.data


def read_recording(path: str | os.PathLike[str], topics: set[str] | None = None) -> Recording:
    """Read (a subset of the topics of) an MCAP recording into ROS message objects."""
    from rclpy.serialization import deserialize_message

    rec = Recording(Path(path))
    classes: dict[str, Any] = {}
    for topic, type_name, t, data in iter_raw(path):
        if topics is not None and topic not in topics:
            continue
        cls = classes.get(type_name)
        if cls is None:
            cls = classes[type_name] = message_class(type_name)
        rec.topics.setdefault(topic, []).append((t, deserialize_message(data, cls)))
        rec.types[topic] = type_name
    return rec

"""Fill any generated ROS message with pseudo-random values, deterministically from a seed.

Used by the interface round-trip tests: every field of every message, service and action type gets a
value, so a field dropped or altered on the way shows up as an inequality.
"""

from __future__ import annotations

import importlib
import random
import zlib
from typing import Any

from rosidl_parser import definition as d

_INT_RANGES = {
    "int8": (-128, 127), "uint8": (0, 255), "int16": (-2**15, 2**15 - 1), "uint16": (0, 2**16 - 1),
    "int32": (-2**31, 2**31 - 1), "uint32": (0, 2**32 - 1), "int64": (-2**63, 2**63 - 1),
    "uint64": (0, 2**64 - 1), "octet": (0, 255), "char": (0, 255),
}


def _msg_class(t: d.NamespacedType) -> Any:
    module = importlib.import_module(".".join(t.namespaces))
    return getattr(module, t.name)


def _value(t: Any, rng: random.Random) -> Any:
    if isinstance(t, d.AbstractNestedType):  # arrays and sequences
        n = t.size if isinstance(t, d.Array) else rng.randint(1, 4)
        if isinstance(t, d.BoundedSequence):
            n = min(n, t.maximum_size)
        return [_value(t.value_type, rng) for _ in range(n)]
    if isinstance(t, (d.AbstractString, d.AbstractWString)):
        n = rng.randint(1, 12)
        if isinstance(t, (d.BoundedString, d.BoundedWString)):
            n = min(n, t.maximum_size)
        return "".join(rng.choice("abcdefghijklmnopqrstuvwxyz_0123456789") for _ in range(n))
    if isinstance(t, d.NamespacedType):
        return fill(_msg_class(t), rng)
    name = t.typename
    if name == "boolean":
        return rng.random() < 0.5
    if name in ("float", "double", "long double"):
        v = rng.uniform(-1e3, 1e3)
        if name == "float":  # exactly representable in float32
            import struct
            v = struct.unpack("f", struct.pack("f", v))[0]
        return v
    if name in _INT_RANGES:
        lo, hi = _INT_RANGES[name]
        return rng.randint(lo, hi)
    raise TypeError(f"unsupported field type {name}")


def fill(cls: Any, rng: random.Random | int) -> Any:
    """Return an instance of message class ``cls`` with every field set from ``rng`` (or a seed)."""
    if not isinstance(rng, random.Random):
        rng = random.Random(rng)
    msg = cls()
    for name, t in zip(cls.get_fields_and_field_types().keys(), cls.SLOT_TYPES, strict=True):
        value = _value(t, rng)
        if isinstance(t, d.Array) and isinstance(t.value_type, d.BasicType):
            import numpy as np
            value = np.array(value, dtype=getattr(msg, name).dtype)
        setattr(msg, name, value)
    return msg


def canonical(msg: Any) -> Any:
    """A nested tuple of every field value (exact float reprs), comparable and hashable."""
    if hasattr(msg, "get_fields_and_field_types"):
        return tuple((name, canonical(getattr(msg, name))) for name in msg.get_fields_and_field_types())
    if isinstance(msg, (list, tuple)) or hasattr(msg, "tolist"):
        seq = msg.tolist() if hasattr(msg, "tolist") else msg
        return tuple(canonical(v) for v in seq)
    return msg


def seed_of(msg: Any) -> int:
    """A seed derived from every field of a message (any change to any field changes it).

    Not from the serialized bytes: CDR alignment padding is not guaranteed to be zeroed.
    """
    return zlib.crc32(repr(canonical(msg)).encode())

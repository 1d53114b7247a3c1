"""ROS messages <-> YAML, the way ros2cli reads and prints them (the PyPI wheels have no rosidl_runtime_py).

- :func:`import_type`: a message, service or action class from its name (``pkg/msg/T``, ``pkg/srv/T``,
  ``pkg/action/T``; ``pkg/T`` means a message).
- :func:`parse_values` and :func:`set_fields`: YAML text (``"{a: 1, b: {c: x}}"``) into a message,
  with every field name and value type checked (a :class:`MessageValueError` names the field).
- :func:`to_dict`, :func:`to_yaml`: a message as an ordered mapping and as block YAML, as
  ``ros2 topic echo`` prints it; :func:`field_of` picks a dotted field (``--field``).

Pure: generated message classes and PyYAML only, no rclpy.
"""

from __future__ import annotations

import array
import importlib
import math
import re
import sys
from typing import Any

import yaml

KINDS = ("msg", "srv", "action")
_IDENT = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")
_FLOATS = {"float", "double", "long double"}
_INT_BITS = {"int8": (8, True), "uint8": (8, False), "int16": (16, True), "uint16": (16, False), "int32": (32, True),
             "uint32": (32, False), "int64": (64, True), "uint64": (64, False), "octet": (8, False),
             "char": (8, False)}


class MessageValueError(ValueError):
    """A type name, YAML text or field value that does not fit; the message is one line naming the field."""


def split_type(name: str, default_kind: str = "msg") -> tuple[str, str, str]:
    """``(package, kind, type)`` of ``pkg/kind/Type`` or ``pkg/Type``; raise :class:`MessageValueError`."""
    parts = name.strip("/").split("/")
    if len(parts) == 2:
        parts = [parts[0], default_kind, parts[1]]
    if len(parts) != 3 or parts[1] not in KINDS or not all(_IDENT.match(p) for p in parts):
        raise MessageValueError(f"'{name}' is not a type name: expected package/msg/Type, package/srv/Type or "
                                "package/action/Type")
    return parts[0], parts[1], parts[2]


def import_type(name: str, kind: str | None = None) -> Any:
    """The generated class of a type name; ``kind`` (msg, srv, action) if given must match the name's."""
    pkg, k, typ = split_type(name, kind or "msg")
    if kind is not None and k != kind:
        raise MessageValueError(f"'{name}' is a {k} type, expected a {kind} type (package/{kind}/Type)")
    try:
        module = importlib.import_module(f"{pkg}.{k}")
    except ImportError:
        raise MessageValueError(f"unknown type '{name}': no package '{pkg}' with {k} types is installed") from None
    cls = getattr(module, typ, None)
    if cls is None or not isinstance(cls, type):
        raise MessageValueError(f"unknown type '{name}': package '{pkg}' has no {k} '{typ}'")
    return cls


def type_name(cls_or_msg: Any) -> str:
    """``pkg/kind/Type`` of a generated class or message (``PlanGrasp_Request`` for a request)."""
    cls = cls_or_msg if isinstance(cls_or_msg, type) else type(cls_or_msg)
    parts = cls.__module__.split(".")
    return f"{parts[0]}/{parts[1]}/{cls.__name__}" if len(parts) >= 2 else cls.__name__


def parse_values(text: str | None) -> dict[str, Any]:
    """The mapping of a YAML request or message text (empty or None: no field set)."""
    if text is None or not text.strip():
        return {}
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        first = " ".join(str(exc).split())
        raise MessageValueError(f"not valid YAML: {first}") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise MessageValueError(f"expected a YAML mapping of field names to values, got {text!r}")
    return data


def _is_message(value: Any) -> bool:
    return hasattr(type(value), "get_fields_and_field_types") and hasattr(type(value), "SLOT_TYPES")


def _fields(msg: Any) -> dict[str, Any]:
    """Field name -> its rosidl_parser type definition, in declaration order."""
    names = list(msg.get_fields_and_field_types())
    return dict(zip(names, msg.SLOT_TYPES, strict=True))


def _class_of(nested: Any) -> Any:
    """The generated class of a rosidl_parser NamespacedType (``pkg/msg/Type``)."""
    return import_type("/".join([*nested.namespaces, nested.name]))


def _scalar(slot: Any, value: Any, where: str) -> Any:
    """Check and convert one YAML value for a basic or string rosidl type."""
    kind = type(slot).__name__
    if kind in ("UnboundedString", "BoundedString", "UnboundedWString", "BoundedWString"):
        if not isinstance(value, str):
            raise MessageValueError(f"field '{where}': expected a string, got {value!r}")
        limit = getattr(slot, "maximum_size", None)
        if limit is not None and len(value) > limit:
            raise MessageValueError(f"field '{where}': at most {limit} characters, got {len(value)}")
        return value
    typename = getattr(slot, "typename", None)
    if typename == "boolean":
        if not isinstance(value, bool):
            raise MessageValueError(f"field '{where}': expected true or false, got {value!r}")
        return value
    if typename in _FLOATS:
        if isinstance(value, bool) or not isinstance(value, (int, float)):  # YAML's .nan / .inf are floats
            raise MessageValueError(f"field '{where}': expected a number, got {value!r}")
        return float(value)
    if typename in _INT_BITS:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or (
                isinstance(value, float) and not (math.isfinite(value) and value.is_integer())):
            raise MessageValueError(f"field '{where}': expected an integer, got {value!r}")
        bits, signed = _INT_BITS[typename]
        lo, hi = (-(2 ** (bits - 1)), 2 ** (bits - 1) - 1) if signed else (0, 2 ** bits - 1)
        if not lo <= value <= hi:
            raise MessageValueError(f"field '{where}': {typename} must lie in [{lo}, {hi}], got {value!r}")
        return int(value)
    raise MessageValueError(f"field '{where}': values of type {typename or kind} cannot be set from YAML")


def set_fields(msg: Any, values: dict[str, Any], prefix: str = "") -> Any:
    """Set ``msg``'s fields from a mapping (nested mappings for nested messages); return ``msg``.

    Raises
    ------
    MessageValueError
        For an unknown field name or a value that does not fit the field's type (the message
        names the dotted field and what it expected).
    """
    fields = _fields(msg)
    for key, value in values.items():
        where = f"{prefix}{key}"
        if key not in fields:
            raise MessageValueError(f"{type_name(msg)} has no field '{where}' (fields: {', '.join(fields) or 'none'})")
        slot = fields[key]
        current = getattr(msg, key)
        if _is_message(current):
            if not isinstance(value, dict):
                raise MessageValueError(f"field '{where}': expected a mapping for {type_name(current)}, got {value!r}")
            set_fields(current, value, where + ".")
            continue
        value_type = getattr(slot, "value_type", None)
        if value_type is not None:  # array or sequence
            if not isinstance(value, (list, tuple)):
                raise MessageValueError(f"field '{where}': expected a list, got {value!r}")
            size, limit = getattr(slot, "size", None), getattr(slot, "maximum_size", None)
            if size is not None and len(value) != size:
                raise MessageValueError(f"field '{where}': expected a list of exactly {size}, got {len(value)}")
            if limit is not None and len(value) > limit:
                raise MessageValueError(f"field '{where}': expected a list of at most {limit}, got {len(value)}")
            if type(value_type).__name__ == "NamespacedType":
                cls = _class_of(value_type)
                items = []
                for i, item in enumerate(value):
                    if not isinstance(item, dict):
                        raise MessageValueError(f"field '{where}[{i}]': expected a mapping, got {item!r}")
                    items.append(set_fields(cls(), item, f"{where}[{i}]."))
                converted: Any = items
            else:
                converted = [_scalar(value_type, v, f"{where}[{i}]") for i, v in enumerate(value)]
        else:
            converted = _scalar(slot, value, where)
        try:
            setattr(msg, key, converted)
        except (AssertionError, TypeError, ValueError, OverflowError) as exc:
            detail = " ".join(str(exc).split()) or "out of range or wrong length"
            raise MessageValueError(f"field '{where}': {value!r} does not fit ({detail[:160]})") from None
    return msg


def message_from_yaml(cls: Any, text: str | None) -> Any:
    """A new ``cls`` message with the fields of the YAML ``text`` set."""
    return set_fields(cls(), parse_values(text))


def _plain(value: Any) -> Any:
    if _is_message(value):
        return to_dict(value)
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, array.array):
        return value.tolist()
    if hasattr(value, "tolist") and not isinstance(value, (int, float, bool, str)):  # numpy array or scalar
        return value.tolist()
    if isinstance(value, bytes):
        return list(value)
    return value


def to_dict(msg: Any) -> dict[str, Any]:
    """The message's fields as a mapping in declaration order (lists for arrays)."""
    return {name: _plain(getattr(msg, name)) for name in msg.get_fields_and_field_types()}


class _Dumper(yaml.SafeDumper):
    """Block YAML, keys in message order."""


def to_yaml(msg_or_value: Any, flow_style: bool = False) -> str:
    """A message (or a plain value) as YAML, the layout of ``ros2 topic echo`` (no trailing ``---``)."""
    data = to_dict(msg_or_value) if _is_message(msg_or_value) else _plain(msg_or_value)
    return yaml.dump(data, Dumper=_Dumper, sort_keys=False, allow_unicode=True, width=sys.maxsize,
                     default_flow_style=flow_style)


def field_of(msg: Any, dotted: str) -> Any:
    """The value of a dotted field (``header.stamp.sec``); :class:`MessageValueError` if there is none."""
    value = msg
    for part in dotted.split("."):
        if not _is_message(value) or part not in value.get_fields_and_field_types():
            raise MessageValueError(f"{type_name(msg)} has no field '{dotted}'")
        value = getattr(value, part)
    return value

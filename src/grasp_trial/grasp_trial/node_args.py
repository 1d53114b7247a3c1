"""The ROS arguments a trial hands to its nodes (``--ros-args ...``, ``--params-file FILE``), checked first.

``reach-and-grasp ... --ros-args -p state_timeout:=0.3`` and ``--params-file FILE`` reach every
node the trial starts, in its process or in their own, with ROS's usual scoping: ``-p NAME:=VALUE``
sets NAME on every node that has it, ``-p NODE:NAME:=VALUE`` on NODE only, and a parameter file's
sections (``manus_driver: ros__parameters: ...``, or ``/**`` for all) apply by node name.

Before any node starts, :func:`check_parameters` compares each value with the node's defaults in
``config/`` (name known, same type) and raises :class:`~grasp_common.config.ConfigError` with a
one-line message naming the parameter; whether a value is acceptable (a positive timeout, ...)
is the node's to say when it starts. Pure: PyYAML only.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from grasp_common.config import SAFE_LOADER, ConfigError, flatten

ALL_NODES = ("/**", "/*", "**")
"""Parameter-file sections that apply to every node."""
STANDARD = {"use_sim_time": False}
"""Parameters every ROS node has without declaring them (name: a value of their type)."""
_WITH_VALUE = {"-p", "--param", "--params-file", "-r", "--remap", "--log-level", "-e", "--enclave"}
_FLAGS = {"--enable-rosout-logs", "--disable-rosout-logs", "--enable-stdout-logs", "--disable-stdout-logs",
          "--enable-external-lib-logs", "--disable-external-lib-logs"}


@dataclass(frozen=True)
class Assignment:
    """One parameter value given to the trial: ``node`` None means every node that has it."""

    node: str | None
    name: str
    value: Any
    source: str


@dataclass
class NodeArgs:
    """The trial's ROS arguments (what follows ``--ros-args``), and the parameters they set."""

    ros_args: list[str] = field(default_factory=list)
    assignments: list[Assignment] = field(default_factory=list)


def split_ros_args(argv: list[str]) -> tuple[list[str], list[str]]:
    """``argv`` as (the command's own arguments, the ROS arguments after ``--ros-args``).

    The ROS arguments end at ``--`` (the ROS convention) or at the end; several ``--ros-args``
    blocks are joined.
    """
    own: list[str] = []
    ros: list[str] = []
    inside = False
    for a in argv:
        if a == "--ros-args":
            inside = True
        elif inside and a == "--":
            inside = False
        elif inside:
            ros.append(a)
        else:
            own.append(a)
    return own, ros


def _value_of(text: str) -> Any:
    """A ``-p`` value typed as rcl types it (YAML: 1 integer, 1.0 double, true bool, [..] array)."""
    try:
        return yaml.safe_load(text) if text != "" else ""
    except yaml.YAMLError:
        return text  # rcl takes what YAML cannot read as a string


def read_params_file(path: str | os.PathLike[str]) -> list[Assignment]:
    """The assignments of a ROS parameter file; :class:`ConfigError` when it is missing or not one."""
    p = Path(path)
    try:
        data = yaml.load(p.read_text(encoding="utf-8"), Loader=SAFE_LOADER)
    except FileNotFoundError:
        raise ConfigError(f"--params-file {p}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"--params-file {p}: cannot read it: {exc}") from None
    except yaml.YAMLError as exc:
        first = str(exc).splitlines()[0] if str(exc) else "syntax error"
        raise ConfigError(f"--params-file {p}: not valid YAML ({first})") from None
    if not isinstance(data, dict):
        raise ConfigError(f"--params-file {p}: expected sections 'NODE_NAME: ros__parameters: ...', "
                          f"got a {type(data).__name__}")
    out: list[Assignment] = []
    for section, body in data.items():
        if not isinstance(body, dict) or not isinstance(body.get("ros__parameters"), dict):
            raise ConfigError(f"--params-file {p}: section '{section}' has no 'ros__parameters:' mapping")
        key = str(section)
        node = None if key in ALL_NODES else key.lstrip("/")
        out += [Assignment(node, name, value, f"{p} ({section})")
                for name, value in flatten(body["ros__parameters"]).items()]
    return out


def parse_node_args(ros_args: list[str], params_files: list[str] | None = None) -> NodeArgs:
    """Read the trial's ROS arguments and parameter files (``--params-file`` of the command first).

    Raises :class:`ConfigError` for an argument ROS would refuse, a missing or malformed file.
    """
    args: list[str] = []
    assignments: list[Assignment] = []
    for f in params_files or []:
        assignments += read_params_file(f)
        args += ["--params-file", str(Path(f).resolve())]
    i = 0
    while i < len(ros_args):
        a = ros_args[i]
        if a in _FLAGS:
            args.append(a)
            i += 1
            continue
        if a not in _WITH_VALUE:
            raise ConfigError(f"--ros-args: unsupported argument {a!r} (use -p NAME:=VALUE, -p NODE:NAME:=VALUE, "
                              "--params-file FILE, -r FROM:=TO, --log-level LEVEL)")
        if i + 1 >= len(ros_args):
            raise ConfigError(f"--ros-args: {a} needs a value")
        value = ros_args[i + 1]
        if a in ("-p", "--param"):
            name, sep, text = value.partition(":=")
            if not sep or not name:
                raise ConfigError(f"--ros-args: {a} {value!r}: expected NAME:=VALUE or NODE:NAME:=VALUE")
            node, _, pname = name.rpartition(":")
            assignments.append(Assignment(node or None, pname, _value_of(text), f"-p {value}"))
        elif a == "--params-file":
            assignments += read_params_file(value)
            value = str(Path(value).resolve())
        args += [a, value]
        i += 2
    return NodeArgs(args, assignments)


def _kind(v: Any) -> str:
    if isinstance(v, bool):
        return "bool"
    if isinstance(v, int):
        return "integer"
    if isinstance(v, float):
        return "double"
    if isinstance(v, str):
        return "string"
    if isinstance(v, (list, tuple)):
        kinds = {_kind(x) for x in v}
        if kinds == {"integer", "double"}:
            kinds = {"double"}
        return f"{kinds.pop()} array" if len(kinds) == 1 else ("array" if not kinds else "mixed array")
    return type(v).__name__


def check_parameters(node_args: NodeArgs, defaults: dict[str, dict[str, Any]]) -> None:
    """Check every assignment against the nodes' declared parameters (``defaults``: node -> name -> default).

    A parameter must exist on the node it names (or, unscoped, on at least one node) and have its
    default's type (an integer for a double parameter is refused, as ROS refuses it: write 0.3 or
    1.0). Raises :class:`ConfigError` naming the first offending parameter.
    """
    nodes = sorted(defaults)
    for a in node_args.assignments:
        targets = [a.node] if a.node is not None else nodes
        if a.node is not None and a.node not in defaults:
            raise ConfigError(f"{a.source}: no node '{a.node}' in this trial (its nodes: {', '.join(nodes)})")
        having = [n for n in targets if a.name in defaults[n] or a.name in STANDARD]
        if not having:
            where = f"node '{a.node}'" if a.node is not None else "any node of this trial"
            raise ConfigError(f"{a.source}: parameter '{a.name}' is not a parameter of {where}")
        for n in having:
            default = defaults[n].get(a.name, STANDARD.get(a.name))
            want, got = _kind(default), _kind(a.value)
            if want == got or (want == "array" and got.endswith("array")) or (want.endswith("array") and got == "array"):
                continue
            hint = f" (write {float(a.value)!r})" if want == "double" and got == "integer" else ""
            raise ConfigError(f"{a.source}: parameter '{a.name}' of {n} must be a {want} like its default "
                              f"{default!r}, got {a.value!r} ({got}){hint}")

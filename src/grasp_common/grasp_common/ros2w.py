"""``ros2w``: the ``ros2`` command-line verbs a lab needs, for the PyPI wheels (which have no ros2cli).

Same verbs and argument syntax as ``ros2`` (named ``ros2w`` so that it never shadows a real
install): ``node list|info``, ``topic list|echo|hz|info``, ``service list|call``,
``param list|get|set|dump``, ``action list|send_goal``. Any message, service or action type is
found by name (``pkg/srv/Type``); requests and goals are YAML as for ``ros2``; messages and
responses print as YAML. Every wait has a ``--timeout`` with a default; bad input (an unknown type,
YAML that does not fit the type, a missing topic, service or node, no answer) prints one line on
stderr and exits 1 (2 for usage errors). Only the modules a verb needs are imported. The ``param``
verbs send a request again when it is unanswered after :data:`PARAM_RESEND_S` (their services are
idempotent): a node that has not yet discovered this new process's response reader drops its answer.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

PROG = "ros2w"
EXIT_OK, EXIT_FAIL, EXIT_USAGE = 0, 1, 2
DEFAULT_TIMEOUT = 10.0
DEFAULT_SPIN_TIME = 1.0
#: s after which a parameter request is sent again: a node drops its answer while it has not yet discovered
#: the new process's response reader (Fast DDS waits 100 ms; seen as a 10 s timeout on a quiet machine).
PARAM_RESEND_S = 1.0


class CliError(Exception):
    """A failure reported as one line on stderr with exit status 1."""


# ---------------------------------------------------------------- the ROS side
class Graph:
    """A short-lived node of its own (no parameter services, no rosout) and an executor spun here."""

    def __init__(self) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor

        self.rclpy = rclpy
        self.context = Context()
        rclpy.init(args=[], context=self.context)
        self.node = rclpy.create_node(f"_ros2w_{os.getpid()}", context=self.context,
                                      start_parameter_services=False, enable_rosout=False)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)

    def spin_for(self, seconds: float) -> None:
        """Spin (for discovery and callbacks) for ``seconds``."""
        end = time.monotonic() + seconds
        while (left := end - time.monotonic()) > 0:
            self.executor.spin_once(timeout_sec=min(left, 0.05))

    def wait(self, predicate: Callable[[], Any], timeout: float, poll: float = 0.01) -> Any:
        """Spin until ``predicate()`` is truthy (returned) or ``timeout`` s pass (None); 0 = no limit."""
        end = time.monotonic() + timeout if timeout > 0 else math.inf
        while True:
            value = predicate()
            if value:
                return value
            left = end - time.monotonic()
            if left <= 0:
                return None
            self.executor.spin_once(timeout_sec=min(left, poll))

    def call(self, srv_type: Any, name: str, request: Any, timeout: float, resend_after: float = 0.0) -> Any:
        """Call a service; :class:`CliError` if it is not there or does not answer within ``timeout`` s."""
        from grasp_common.calls import await_response

        client = self.node.create_client(srv_type, name)
        try:
            if not self.wait(client.service_is_ready, timeout):
                raise CliError(f"service {name} not available within {timeout:g} s "
                               "(is the node running, with the same ROS_DOMAIN_ID?)")
            response = await_response(client, self.executor, request, time.monotonic() + timeout,
                                      resend_after if resend_after > 0 else math.inf)
            if response is None:
                raise CliError(f"service {name} did not answer within {timeout:g} s")
            return response
        finally:
            self.node.destroy_client(client)

    # graph queries ------------------------------------------------------------------------
    def node_names(self) -> list[str]:
        return sorted({_join(ns, n) for n, ns in self.node.get_node_names_and_namespaces()} - {self.own_name})

    @property
    def own_name(self) -> str:
        return self.node.get_fully_qualified_name()

    def topics(self) -> dict[str, list[str]]:
        return {n: t for n, t in self.node.get_topic_names_and_types()}

    def services(self) -> dict[str, list[str]]:
        return {n: t for n, t in self.node.get_service_names_and_types()}

    def actions(self) -> dict[str, list[str]]:
        from rclpy.action import get_action_names_and_types

        return {n: t for n, t in get_action_names_and_types(self.node)}


def _join(ns: str, name: str) -> str:
    return ns.rstrip("/") + "/" + name if ns else "/" + name


def _split_node(fqn: str) -> tuple[str, str]:
    """(name, namespace) of a fully qualified node name."""
    fqn = "/" + fqn.lstrip("/")
    ns, _, name = fqn.rpartition("/")
    return name, ns or "/"


def _hidden(name: str) -> bool:
    return any(part.startswith("_") for part in name.split("/") if part)


def _timeout_arg(p: argparse.ArgumentParser, default: float = DEFAULT_TIMEOUT, what: str = "the graph") -> None:
    p.add_argument("--timeout", type=float, default=default, metavar="S",
                   help=f"seconds to wait for {what} (default %(default)s; 0 = no limit)")


def _spin_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--spin-time", type=float, default=DEFAULT_SPIN_TIME, metavar="S",
                   help="seconds to discover the graph before listing (default %(default)s)")


def _types(types: list[str]) -> str:
    return ", ".join(types)


def _print_names(items: dict[str, list[str]], count: bool, show_types: bool, hidden: bool = True) -> int:
    """A sorted listing, as ``ros2 topic|service|action list [-t] [-c]`` prints it."""
    names = sorted(n for n in items if hidden or not _hidden(n))
    if count:
        print(len(names))
    for name in [] if count else names:
        print(f"{name} [{_types(items[name])}]" if show_types else name)
    return EXIT_OK


def _msg_type(name: str, kind: str) -> Any:
    from grasp_common.message_yaml import MessageValueError, import_type

    try:
        return import_type(name, kind)
    except MessageValueError as exc:
        raise CliError(str(exc)) from None


def _fill(cls: Any, text: str | None) -> Any:
    from grasp_common.message_yaml import MessageValueError, message_from_yaml

    try:
        return message_from_yaml(cls, text)
    except MessageValueError as exc:
        raise CliError(str(exc)) from None


def _yaml(msg: Any) -> str:
    from grasp_common.message_yaml import to_yaml

    return to_yaml(msg)


# ---------------------------------------------------------------- node
def node_list(g: Graph, args: argparse.Namespace) -> int:
    g.spin_for(args.spin_time)
    names = [n for n in g.node_names() if args.all or not _hidden(n)]
    if args.count_nodes:
        print(len(names))
    else:
        for n in names:
            print(n)
    return EXIT_OK


def _require_node(g: Graph, node: str, timeout: float) -> str:
    fqn = "/" + node.lstrip("/")
    if not g.wait(lambda: fqn in g.node_names(), timeout, poll=0.05):
        raise CliError(f"node {fqn} not found within {timeout:g} s (ros2w node list shows the running nodes)")
    return fqn


def node_info(g: Graph, args: argparse.Namespace) -> int:
    from rclpy.action.graph import (
        get_action_client_names_and_types_by_node,
        get_action_server_names_and_types_by_node,
    )

    fqn = _require_node(g, args.node, args.timeout)
    g.spin_for(args.spin_time)  # the node's endpoints come in after the node itself
    name, ns = _split_node(fqn)
    n = g.node
    sections = [
        ("Subscribers", n.get_subscriber_names_and_types_by_node(name, ns)),
        ("Publishers", n.get_publisher_names_and_types_by_node(name, ns)),
        ("Service Servers", n.get_service_names_and_types_by_node(name, ns)),
        ("Service Clients", n.get_client_names_and_types_by_node(name, ns)),
        ("Action Servers", get_action_server_names_and_types_by_node(n, name, ns)),
        ("Action Clients", get_action_client_names_and_types_by_node(n, name, ns)),
    ]
    print(fqn)
    for title, items in sections:
        print(f"  {title}:")
        for topic, types in sorted(items):
            if args.include_hidden or not _hidden(topic):
                print(f"    {topic}: {_types(types)}")
    return EXIT_OK


# ---------------------------------------------------------------- topic
def topic_list(g: Graph, args: argparse.Namespace) -> int:
    g.spin_for(args.spin_time)
    return _print_names(g.topics(), args.count_topics, args.show_types, args.include_hidden_topics)


def _topic_types(g: Graph, topic: str, timeout: float) -> list[str]:
    types = g.wait(lambda: g.topics().get(topic), timeout, poll=0.05)
    if not types:
        raise CliError(f"topic {topic} not found within {timeout:g} s (ros2w topic list shows the topics)")
    return list(types)


def _one_type(topic: str, types: list[str], given: str | None) -> str:
    if given:
        return given
    if len(types) != 1:
        raise CliError(f"topic {topic} has several types ({_types(types)}): give the type after the topic name")
    return types[0]


def topic_info(g: Graph, args: argparse.Namespace) -> int:
    types = _topic_types(g, args.topic_name, args.timeout)
    g.spin_for(args.spin_time)
    pubs = g.node.get_publishers_info_by_topic(args.topic_name)
    subs = g.node.get_subscriptions_info_by_topic(args.topic_name)
    print(f"Type: {_types(types)}")
    for title, infos in (("Publisher count", pubs), ("Subscription count", subs)):
        infos = [i for i in infos if _join(i.node_namespace, i.node_name) != g.own_name]
        print(f"{title}: {len(infos)}")
        if args.verbose:
            print()
            for i in infos:
                q = i.qos_profile
                print(f"Node name: {i.node_name}\nNode namespace: {i.node_namespace}\nTopic type: {i.topic_type}\n"
                      f"Endpoint type: {i.endpoint_type.name}\nQoS profile:\n  Reliability: {q.reliability.name}\n"
                      f"  History (Depth): {q.history.name} ({q.depth})\n  Durability: {q.durability.name}\n")
    return EXIT_OK


def _subscriber_qos(g: Graph, topic: str, depth: int) -> Any:
    """Reliable and transient local when every publisher is (latched topics), as ros2cli adapts."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    pubs = g.node.get_publishers_info_by_topic(topic)
    reliable = bool(pubs) and all(p.qos_profile.reliability == ReliabilityPolicy.RELIABLE for p in pubs)
    latched = bool(pubs) and all(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in pubs)
    return QoSProfile(depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def topic_echo(g: Graph, args: argparse.Namespace) -> int:
    from grasp_common.message_yaml import MessageValueError, field_of, to_yaml

    type_name = args.message_type or _one_type(args.topic_name, _topic_types(g, args.topic_name, args.timeout), None)
    cls = _msg_type(type_name, "msg")
    g.wait(lambda: g.node.get_publishers_info_by_topic(args.topic_name), min(args.timeout, 2.0) or 2.0)
    if args.field:
        try:
            field_of(cls(), args.field)
        except MessageValueError as exc:
            raise CliError(str(exc)) from None
    received: list[Any] = []
    g.node.create_subscription(cls, args.topic_name, received.append, _subscriber_qos(g, args.topic_name, 100))
    shown = 0
    end_first = time.monotonic() + args.timeout if args.timeout > 0 else math.inf
    while True:
        if not received:
            if shown == 0 and time.monotonic() >= end_first:
                raise CliError(f"no message on {args.topic_name} within {args.timeout:g} s")
            g.executor.spin_once(timeout_sec=0.05)
            continue
        msg = received.pop(0)
        value = field_of(msg, args.field) if args.field else msg
        text = to_yaml(value).rstrip("\n")
        if text.endswith("\n..."):  # a scalar field: PyYAML's document end marker
            text = text[:-4].rstrip("\n")
        print(text, flush=False)
        print("---", flush=True)
        shown += 1
        if args.once:
            return EXIT_OK


def topic_hz(g: Graph, args: argparse.Namespace) -> int:
    type_name = _one_type(args.topic_name, _topic_types(g, args.topic_name, args.timeout), None)
    cls = _msg_type(type_name, "msg")
    stamps: list[float] = []
    g.node.create_subscription(cls, args.topic_name, lambda _m: stamps.append(time.monotonic()),
                               _subscriber_qos(g, args.topic_name, 1000), raw=True)
    start = time.monotonic()
    if not g.wait(lambda: stamps, args.timeout):
        raise CliError(f"no message on {args.topic_name} within {args.timeout:g} s")
    next_print = time.monotonic() + 1.0
    end = start + args.duration if args.duration > 0 else math.inf
    while time.monotonic() < end:
        g.executor.spin_once(timeout_sec=0.01)
        if time.monotonic() >= next_print:
            next_print += 1.0
            window = stamps[-(args.window + 1):] if args.window > 0 else stamps
            if len(window) < 2:
                continue
            gaps = [b - a for a, b in zip(window[:-1], window[1:], strict=True)]
            mean = sum(gaps) / len(gaps)
            std = math.sqrt(sum((d - mean) ** 2 for d in gaps) / len(gaps))
            print(f"average rate: {1.0 / mean:.3f}\n\tmin: {min(gaps):.3f}s max: {max(gaps):.3f}s "
                  f"std dev: {std:.5f}s window: {len(gaps) + 1}", flush=True)
    return EXIT_OK


# ---------------------------------------------------------------- service
def service_list(g: Graph, args: argparse.Namespace) -> int:
    g.spin_for(args.spin_time)
    return _print_names(g.services(), args.count_services, args.show_types, args.include_hidden_services)


def service_call(g: Graph, args: argparse.Namespace) -> int:
    srv = _msg_type(args.service_type, "srv")
    request = _fill(srv.Request, args.values)
    print(f"requester: making request: {request!r}\n", flush=True)
    response = g.call(srv, args.service_name, request, args.timeout, args.resend_after)
    print("response:")
    print(_yaml(response), flush=True)
    return EXIT_OK


# ---------------------------------------------------------------- param
def _param_srv(g: Graph, node: str, verb: str, srv_type: Any, request: Any, timeout: float) -> Any:
    fqn = "/" + node.lstrip("/")
    try:
        return g.call(srv_type, f"{fqn}/{verb}", request, timeout, PARAM_RESEND_S)
    except CliError:
        raise CliError(f"node {fqn} did not answer on {fqn}/{verb} within {timeout:g} s "
                       "(is it running, with the same ROS_DOMAIN_ID?)") from None


def _list_names(g: Graph, node: str, timeout: float) -> list[str]:
    from rcl_interfaces.srv import ListParameters

    resp = _param_srv(g, node, "list_parameters", ListParameters, ListParameters.Request(), timeout)
    return sorted(resp.result.names)


def _get_values(g: Graph, node: str, names: list[str], timeout: float) -> list[Any]:
    from rcl_interfaces.srv import GetParameters

    resp = _param_srv(g, node, "get_parameters", GetParameters, GetParameters.Request(names=names), timeout)
    return list(resp.values)


def _python_value(pv: Any) -> Any:
    """The Python value of an ``rcl_interfaces/ParameterValue`` (None when not set)."""
    from rcl_interfaces.msg import ParameterType as T

    fields = {T.PARAMETER_BOOL: "bool_value", T.PARAMETER_INTEGER: "integer_value",
              T.PARAMETER_DOUBLE: "double_value", T.PARAMETER_STRING: "string_value",
              T.PARAMETER_BYTE_ARRAY: "byte_array_value", T.PARAMETER_BOOL_ARRAY: "bool_array_value",
              T.PARAMETER_INTEGER_ARRAY: "integer_array_value", T.PARAMETER_DOUBLE_ARRAY: "double_array_value",
              T.PARAMETER_STRING_ARRAY: "string_array_value"}
    if pv.type not in fields:
        return None
    value = getattr(pv, fields[pv.type])
    return list(value) if not isinstance(value, (bool, int, float, str)) else value


_LABELS = {1: "Boolean value is", 2: "Integer value is", 3: "Double value is", 4: "String value is",
           5: "Byte values are", 6: "Boolean values are", 7: "Integer values are", 8: "Double values are",
           9: "String values are"}


def param_list(g: Graph, args: argparse.Namespace) -> int:
    if args.node_name:
        nodes = ["/" + args.node_name.lstrip("/")]
    else:
        g.spin_for(args.spin_time)
        nodes = [n for n in g.node_names() if f"{n}/list_parameters" in g.services()]
    for node in nodes:
        names = _list_names(g, node, args.timeout)
        print(f"{node}:")
        for n in names:
            print(f"  {n}")
    return EXIT_OK


def param_get(g: Graph, args: argparse.Namespace) -> int:
    values = _get_values(g, args.node_name, [args.parameter_name], args.timeout)
    if not values or values[0].type not in _LABELS:
        raise CliError(f"parameter '{args.parameter_name}' is not set on /{args.node_name.lstrip('/')}")
    value = _python_value(values[0])
    print(value if args.hide_type else f"{_LABELS[values[0].type]}: {value}")
    return EXIT_OK


def parameter_value(text: str) -> Any:
    """An ``rcl_interfaces/ParameterValue`` from a command-line value, read as YAML as ``ros2 param set`` does."""
    import yaml
    from rcl_interfaces.msg import ParameterType as T
    from rcl_interfaces.msg import ParameterValue

    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        value = text
    pv = ParameterValue()
    scalars = ((bool, T.PARAMETER_BOOL, "bool_value"), (int, T.PARAMETER_INTEGER, "integer_value"),
               (float, T.PARAMETER_DOUBLE, "double_value"), (str, T.PARAMETER_STRING, "string_value"))
    if value is None:
        value = text
    for py, code, field in scalars:
        if type(value) is py:
            pv.type = code
            setattr(pv, field, value)
            return pv
    if isinstance(value, list) and value:
        arrays = ((bool, T.PARAMETER_BOOL_ARRAY, "bool_array_value"),
                  (int, T.PARAMETER_INTEGER_ARRAY, "integer_array_value"),
                  (float, T.PARAMETER_DOUBLE_ARRAY, "double_array_value"),
                  (str, T.PARAMETER_STRING_ARRAY, "string_array_value"))
        for py, code, field in arrays:
            if all(type(v) is py for v in value):
                pv.type = code
                setattr(pv, field, value)
                return pv
        if all(type(v) in (int, float) for v in value):
            pv.type = T.PARAMETER_DOUBLE_ARRAY
            pv.double_array_value = [float(v) for v in value]
            return pv
    raise CliError(f"cannot use {text!r} as a parameter value: expected a bool, integer, double, string or a "
                   "non-empty list of one of them")


def param_set(g: Graph, args: argparse.Namespace) -> int:
    from rcl_interfaces.msg import Parameter
    from rcl_interfaces.srv import SetParameters

    request = SetParameters.Request(parameters=[Parameter(name=args.parameter_name,
                                                          value=parameter_value(args.value))])
    resp = _param_srv(g, args.node_name, "set_parameters", SetParameters, request, args.timeout)
    result = resp.results[0] if resp.results else None
    if result is None or not result.successful:
        reason = f": {result.reason}" if result is not None and result.reason else ""
        print(f"Set parameter failed{reason}", file=sys.stderr)
        return EXIT_FAIL
    print("Set parameter successful")
    return EXIT_OK


def _nest(flat: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in flat.items():
        parts = key.split(".")
        d = out
        for p in parts[:-1]:
            d = d.setdefault(p, {})
        d[parts[-1]] = value
    return out


def param_dump(g: Graph, args: argparse.Namespace) -> int:
    import yaml

    node = "/" + args.node_name.lstrip("/")
    names = _list_names(g, node, args.timeout)
    values = _get_values(g, node, names, args.timeout)
    flat = {n: _python_value(v) for n, v in zip(names, values, strict=False) if v.type in _LABELS}
    print(yaml.safe_dump({node: {"ros__parameters": _nest(flat)}}, sort_keys=True, default_flow_style=False,
                         width=sys.maxsize), end="", flush=True)
    return EXIT_OK


# ---------------------------------------------------------------- action
def action_list(g: Graph, args: argparse.Namespace) -> int:
    g.spin_for(args.spin_time)
    return _print_names(g.actions(), args.count_actions, args.show_types)


def _indented(text: str) -> str:
    return "\n".join("    " + line for line in text.rstrip("\n").splitlines())


def action_send_goal(g: Graph, args: argparse.Namespace) -> int:
    from action_msgs.msg import GoalStatus
    from rclpy.action import ActionClient

    action = _msg_type(args.action_type, "action")
    goal = _fill(action.Goal, args.goal)

    def feedback(msg: Any) -> None:
        print(f"Feedback:\n{_indented(_yaml(msg.feedback))}\n", flush=True)

    client = ActionClient(g.node, action, args.action_name)
    print("Waiting for an action server to become available...", flush=True)
    if not g.wait(client.server_is_ready, args.timeout):
        raise CliError(f"action server {args.action_name} not available within {args.timeout:g} s")
    print(f"Sending goal:\n{_indented(_yaml(goal))}\n", flush=True)
    future = client.send_goal_async(goal, feedback_callback=feedback if args.feedback else None)
    if not g.wait(future.done, args.timeout):
        raise CliError(f"action server {args.action_name} did not answer the goal within {args.timeout:g} s")
    handle = future.result()
    if not handle.accepted:
        print("Goal was rejected.", flush=True)
        return EXIT_FAIL
    print(f"Goal accepted with ID: {bytes(handle.goal_id.uuid).hex()}\n", flush=True)
    result_future = handle.get_result_async()
    if not g.wait(result_future.done, args.result_timeout):
        handle.cancel_goal_async()
        g.spin_for(0.2)
        raise CliError(f"no result from {args.action_name} within {args.result_timeout:g} s (goal canceled)")
    result = result_future.result()
    print(f"Result:\n{_indented(_yaml(result.result))}\n")
    names = {v: k[len("STATUS_"):] for k, v in vars(GoalStatus).items() if k.startswith("STATUS_")}
    print(f"Goal finished with status: {names.get(result.status, result.status)}", flush=True)
    return EXIT_OK if result.status == GoalStatus.STATUS_SUCCEEDED else EXIT_FAIL


# ---------------------------------------------------------------- command line
def _list_parser(verbs: Any, what: str, func: Callable[..., int], hidden: bool = True) -> None:
    """``<what> list [-t] [-c] [--include-hidden-<what>s]``."""
    v = verbs.add_parser("list", help=f"output a list of available {what}s")
    v.add_argument("-t", "--show-types", action="store_true", help=f"additionally show the {what} type")
    v.add_argument("-c", f"--count-{what}s", action="store_true", help=f"only print the number of {what}s")
    if hidden:
        v.add_argument(f"--include-hidden-{what}s", action="store_true", help=f"include hidden {what}s")
    _spin_arg(v)
    v.set_defaults(func=func)


def build_parser() -> argparse.ArgumentParser:
    """``ros2w`` with ros2cli's verbs and arguments."""
    p = argparse.ArgumentParser(prog=PROG, description="The ros2 command-line verbs for ROS 2 from PyPI wheels "
                                "(same syntax as ros2; never shadows a real ros2).",
                                epilog="exit status: 0 success, 1 failure (one line on stderr), 2 usage error")
    cmds = p.add_subparsers(dest="command", metavar="{node,topic,service,param,action}", required=True)

    def verbs(name: str, help_: str) -> Any:
        sp = cmds.add_parser(name, help=help_)
        return sp.add_subparsers(dest="verb", required=True, metavar="verb")

    node = verbs("node", "nodes of the graph")
    v = node.add_parser("list", help="output a list of available nodes")
    v.add_argument("-a", "--all", action="store_true", help="include hidden nodes")
    v.add_argument("-c", "--count-nodes", action="store_true", help="only print the number of nodes")
    _spin_arg(v)
    v.set_defaults(func=node_list)
    v = node.add_parser("info", help="output information about a node")
    v.add_argument("node", help="node name, e.g. /grasp_planner")
    v.add_argument("--include-hidden", action="store_true", help="show hidden topics, services and actions")
    _timeout_arg(v, what="the node to appear")
    _spin_arg(v)
    v.set_defaults(func=node_info)

    topic = verbs("topic", "topics of the graph")
    _list_parser(topic, "topic", topic_list)
    v = topic.add_parser("echo", help="output messages from a topic (YAML, each followed by ---)")
    v.add_argument("topic_name")
    v.add_argument("message_type", nargs="?", default=None, help="type of the messages (default: from the graph)")
    v.add_argument("--once", action="store_true", help="print the first message received and exit")
    v.add_argument("--field", default=None, metavar="FIELD", help="print only this dotted field, e.g. header.stamp")
    _timeout_arg(v, what="the topic and its first message")
    v.set_defaults(func=topic_echo)
    v = topic.add_parser("hz", help="print the average publishing rate once a second")
    v.add_argument("topic_name")
    v.add_argument("-w", "--window", type=int, default=10000, metavar="N",
                   help="messages in the rolling window (default %(default)s)")
    v.add_argument("--duration", type=float, default=0.0, metavar="S",
                   help="stop after S seconds (default 0: until Ctrl-C)")
    _timeout_arg(v, what="the topic and its first message")
    v.set_defaults(func=topic_hz)
    v = topic.add_parser("info", help="print the type and the publishers and subscriptions of a topic")
    v.add_argument("topic_name")
    v.add_argument("-v", "--verbose", action="store_true", help="list every endpoint with its QoS")
    _timeout_arg(v, what="the topic to appear")
    _spin_arg(v)
    v.set_defaults(func=topic_info)

    service = verbs("service", "services of the graph")
    _list_parser(service, "service", service_list)
    v = service.add_parser("call", help="call a service and print its response as YAML")
    v.add_argument("service_name", help="e.g. /grasp_planner/plan_grasp")
    v.add_argument("service_type", help="e.g. grasp_interfaces/srv/PlanGrasp")
    v.add_argument("values", nargs="?", default="{}", help="the request in YAML (default {})")
    v.add_argument("--resend-after", type=float, default=0.0, metavar="S",
                   help="send the request again when unanswered after S s (idempotent services only; default 0: "
                        "never)")
    _timeout_arg(v, what="the service and its answer")
    v.set_defaults(func=service_call)

    param = verbs("param", "parameters of the nodes")
    v = param.add_parser("list", help="output a list of available parameters")
    v.add_argument("node_name", nargs="?", default=None, help="the node (default: every node)")
    _timeout_arg(v, what="each node's answer")
    _spin_arg(v)
    v.set_defaults(func=param_list)
    v = param.add_parser("get", help="get a parameter")
    v.add_argument("node_name")
    v.add_argument("parameter_name")
    v.add_argument("--hide-type", action="store_true", help="print the value only")
    _timeout_arg(v, what="the node's answer")
    v.set_defaults(func=param_get)
    v = param.add_parser("set", help="set a parameter (the value is read as YAML)")
    v.add_argument("node_name")
    v.add_argument("parameter_name")
    v.add_argument("value")
    _timeout_arg(v, what="the node's answer")
    v.set_defaults(func=param_set)
    v = param.add_parser("dump", help="print a node's parameters as a ROS parameter file (YAML)")
    v.add_argument("node_name")
    _timeout_arg(v, what="the node's answer")
    v.set_defaults(func=param_dump)

    action = verbs("action", "actions of the graph")
    _list_parser(action, "action", action_list, hidden=False)
    v = action.add_parser("send_goal", help="send an action goal and print its result")
    v.add_argument("action_name")
    v.add_argument("action_type")
    v.add_argument("goal", help="the goal in YAML")
    v.add_argument("-f", "--feedback", action="store_true", help="echo the feedback messages")
    v.add_argument("--result-timeout", type=float, default=120.0, metavar="S",
                   help="seconds to wait for the result (default %(default)s; then the goal is canceled)")
    _timeout_arg(v, what="the action server and its goal response")
    v.set_defaults(func=action_send_goal)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Console script ``ros2w``; returns the exit status."""
    parser = build_parser()
    try:
        args = parser.parse_args(list(argv) if argv is not None else None)
    except SystemExit as exc:  # --help (0) or a usage error (2)
        return int(exc.code) if isinstance(exc.code, int) else EXIT_USAGE
    for key in ("timeout", "spin_time", "duration", "result_timeout", "resend_after"):
        value = getattr(args, key, 0.0)
        if not (math.isfinite(value) and value >= 0.0):
            print(f"{PROG}: error: --{key.replace('_', '-')} must be a number of seconds >= 0, got {value}",
                  file=sys.stderr)
            return EXIT_USAGE
    graph = None
    try:
        graph = Graph()
        return int(args.func(graph, args))
    except CliError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return EXIT_FAIL
    except KeyboardInterrupt:
        return EXIT_OK
    except BrokenPipeError:  # the reader went away (| head): stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK
    except Exception as exc:  # rclpy's own errors (invalid names, shutdown): one line, never a traceback
        from rclpy.executors import ExternalShutdownException

        if isinstance(exc, ExternalShutdownException):
            return EXIT_OK
        print(f"{PROG}: error: {type(exc).__name__}: {' '.join(str(exc).split())}", file=sys.stderr)
        return EXIT_FAIL
    finally:
        if graph is not None:
            try:
                graph.close()
            except Exception:
                pass


if __name__ == "__main__":
    sys.exit(main())

"""rclpy helpers shared by every node of the suite (the only module of grasp_common using rclpy).

- QoS profiles for the hardware topics and latched topics.
- :func:`declare_from_yaml`: declare a node's parameters with the defaults of its file in config/.
- :func:`run_node`: a ``main()`` body that spins a node and shuts down cleanly on SIGINT/SIGTERM
  (a node's ``on_shutdown()`` runs first, with the context still valid: the drivers' zero torque).
- Conversions between ``builtin_interfaces/Time`` and integer nanoseconds.
"""

from __future__ import annotations

import faulthandler
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

import rclpy
from builtin_interfaces.msg import Time
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.action import ActionClient
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.context import Context
from rclpy.duration import Duration
from rclpy.event_handler import EventHandler, QoSSubscriptionEventType
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from grasp_common.calls import await_response
from grasp_common.config import ConfigError, node_parameters, resolve

STATE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE)
"""Joint states from the hardware or the backend."""

COMMAND_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE)
"""Joint commands (torques) to the hardware or the backend."""

STREAM_WRITER_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5000, reliability=ReliabilityPolicy.RELIABLE)
"""Publishers of the sampled streams (joint states, commands, ``/clock`` at 500 Hz, the backend's
contacts): 10 s of the 500 Hz streams' history, so that a reliable reader that lags (the trial's
recorder with one process per node, on a loaded machine, while a lockstep run goes faster than
real time) loses no sample: a writer's depth 10 dropped some (the contacts kept 10 until a full run
missed one of their samples). Readers choose their own depth: the control
loops keep STATE_QOS / COMMAND_QOS (10: a late loop takes the newest), the recorder a deep one."""

LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""Last-value topics (markers, scene): late subscribers get the last message."""



def command_writer_qos(lease_s: float) -> QoSProfile:
    """:data:`STREAM_WRITER_QOS` with AUTOMATIC liveliness asserted within ``lease_s``: the drivers'
    command publishers. A bridge can then tell a live commander from one whose process died (and
    whose DDS participant stays matched until its participant lease expires): see
    :class:`LivelinessWatch`. Compatible with every reader that requests no lease (the default)."""
    if not (isinstance(lease_s, (int, float)) and 0 < lease_s < float("inf")):
        raise ValueError(f"a liveliness lease must be a positive number of seconds, got {lease_s!r}")
    qos = QoSProfile(history=STREAM_WRITER_QOS.history, depth=STREAM_WRITER_QOS.depth,
                     reliability=STREAM_WRITER_QOS.reliability)
    qos.liveliness = LivelinessPolicy.AUTOMATIC
    qos.liveliness_lease_duration = Duration(nanoseconds=round(lease_s * 1e9))
    return qos


class LivelinessWatch:
    """How many publishers of a topic are matched but not known alive (their liveliness lease ran
    out, or they have not asserted it since this watch began).

    A passive reader on ``node``, a node no executor spins (its samples are never taken: depth 1,
    best effort), requesting AUTOMATIC liveliness within ``lease_s``: it matches the publishers that
    offer a lease up to ``lease_s`` (a driver's :func:`command_writer_qos`) and DDS tracks their
    liveliness. :meth:`not_alive` reads the reader's liveliness-changed status on demand (no event,
    no executor: no race with the data reader it complements). Publishers that offer no lease are
    not tracked (counted alive while matched).

    The reader exists only while it is asked: the first :meth:`not_alive` creates it and
    :meth:`release` removes it. A reader that tracks liveliness costs every message it matches a
    wake-up of the DDS event thread (Fast DDS restarts the writer's lease timer per sample: about
    a fifth of a lockstep trial's CPU), so a caller releases it while one publisher alone cannot be
    in conflict. A new reader knows nothing of liveliness yet: for ``lease_s`` after it began, within
    which every live publisher asserts its own, :meth:`not_alive` counts none (every matched
    publisher counts, the safe side); then it counts those that have not asserted within the lease.
    """

    def __init__(self, node: Node, msg_type: Any, topic: str, lease_s: float) -> None:
        qos = command_writer_qos(lease_s)   # validates the lease
        self._qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.BEST_EFFORT,
                               liveliness=qos.liveliness, liveliness_lease_duration=qos.liveliness_lease_duration)
        self._node, self._msg_type, self._topic = node, msg_type, topic
        self._lease_ns = round(lease_s * 1e9)
        self._sub: Any = None
        self._status: _StatusReader | None = None
        self._since_ns = 0

    @property
    def active(self) -> bool:
        """Whether the passive reader exists (between the first :meth:`not_alive` and :meth:`release`)."""
        return self._sub is not None

    def not_alive(self) -> int:
        """The tracked publishers currently matched but not known alive (about 25 us a call; the
        first call after a :meth:`release` creates the reader, and answers 0 for ``lease_s``)."""
        if self._sub is None:
            self._sub = self._node.create_subscription(self._msg_type, self._topic, lambda _msg: None, self._qos)
            self._status = _StatusReader(self._sub.handle, QoSSubscriptionEventType.RCL_SUBSCRIPTION_LIVELINESS_CHANGED)
            self._since_ns = time.monotonic_ns()
        if time.monotonic_ns() - self._since_ns < self._lease_ns:
            return 0
        assert self._status is not None
        status = self._status.read()
        alive = int(status.alive_count) if status is not None else 0
        return max(0, self._sub.get_publisher_count() - alive)

    def release(self) -> None:
        """Remove the passive reader (if any): no cost until the next :meth:`not_alive`."""
        if self._status is not None:
            self._status.destroy()
            self._status = None
        if self._sub is not None:
            self._node.destroy_subscription(self._sub)
            self._sub = None


class _StatusReader(EventHandler):
    """A QoS event's status, read on demand rather than dispatched by an executor."""

    def __init__(self, parent_impl: Any, event_type: Any) -> None:
        super().__init__(callback_group=MutuallyExclusiveCallbackGroup(), callback=lambda _status: None,
                         event_type=event_type, parent_impl=parent_impl)

    def read(self) -> Any:
        self._ready_to_take_data = True   # take the current status now, as the executor would once signalled
        return self.take_data()


NS_PER_S = 1_000_000_000


def stamp_to_ns(stamp: Time) -> int:
    """Convert a ``builtin_interfaces/Time`` to integer nanoseconds."""
    return int(stamp.sec) * NS_PER_S + int(stamp.nanosec)


def ns_to_stamp(ns: int) -> Time:
    """Convert integer nanoseconds to a ``builtin_interfaces/Time``."""
    sec, nanosec = divmod(int(ns), NS_PER_S)
    return Time(sec=sec, nanosec=nanosec)


def _ros_value(value: Any) -> Any:
    """Make a YAML value acceptable to ``declare_parameter`` (homogeneous lists of float, etc.)."""
    if isinstance(value, list):
        if value and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
            if any(isinstance(v, float) for v in value):
                return [float(v) for v in value]
        return value
    return value


def declare_from_yaml(node: Node, default_file: str | os.PathLike[str], *, node_name: str | None = None,
                      descriptions: dict[str, str] | None = None,
                      read_only: Sequence[str] = ()) -> dict[str, Any]:
    """Declare every parameter of ``config/<default_file>`` on ``node``, with the file's values as defaults.

    Values given on the command line (``--ros-args -p``, ``--params-file``) or as
    ``parameter_overrides`` take precedence, as usual for ``declare_parameter``.

    Parameters
    ----------
    node : rclpy.node.Node
        The node to declare on.
    default_file : path
        ROS parameter file (resolved in config/ when it has no folder).
    node_name : str, optional
        Section to read; default: the node's name.
    descriptions : dict, optional
        Parameter name to description, shown by ``ros2 param describe``.
    read_only : sequence of str
        Names that cannot change at run time.

    Returns
    -------
    dict
        Parameter name to its effective value.
    """
    name = node_name or node.get_name()
    try:
        defaults = node_parameters(default_file, name)
    except ConfigError:
        # A renamed node (``__node:=other``) still reads the section of its original file.
        defaults = node_parameters(default_file, os.path.splitext(os.path.basename(str(default_file)))[0])
    descriptions = descriptions or {}
    values: dict[str, Any] = {}
    for key, default in defaults.items():
        desc = ParameterDescriptor(description=descriptions.get(key, f"default from {resolve(default_file).name}"),
                                   read_only=key in read_only)
        if node.has_parameter(key):
            param = node.get_parameter(key)
        else:
            param = node.declare_parameter(key, _ros_value(default), desc)
        values[key] = param.value
    return values


def _print_help(prog: str, description: str, params_file: str | os.PathLike[str] | None, node_name: str) -> None:
    print(f"usage: {prog} [-h] [--executor {{{','.join(EXECUTORS)}}}] "
          "[--ros-args [-p NAME:=VALUE ...] [--params-file FILE] [-r __node:=NAME]]")
    if description:
        print(f"\n{description}")
    print(f"\n  --executor KIND   rclpy executor: {', '.join(EXECUTORS)} (default: ${EXECUTOR_ENV}, else "
          f"{DEFAULT_EXECUTOR}; events is the fastest, see the README)")
    if params_file is not None:
        path = resolve(params_file)
        print(f"\nparameters (defaults from {path}):")
        try:
            for key, value in node_parameters(path, node_name).items():
                print(f"  {key} = {value!r}")
        except ConfigError as exc:
            print(f"  (cannot read: {exc})")


def call_with_resend(client: Any, executor: Any, request: Any, timeout: float, resend_after: float) -> Any | None:
    """Call a service, spinning ``executor`` (which holds the client's node) in this thread.

    Returns the response, or None when none came within ``timeout`` s (waiting for the service
    included). A request still unanswered after ``resend_after`` s is sent again: a response is
    lost when the server has not yet discovered the client's response reader (Fast DDS gives up
    after 100 ms; seen right after start-up on a loaded machine). Only for idempotent services.
    """
    if not resend_after > 0.0:
        raise ValueError(f"resend_after must be > 0 s, got {resend_after!r}")
    deadline = time.monotonic() + timeout
    while not client.service_is_ready():  # polled faster than Client.wait_for_service's 0.25 s
        if time.monotonic() >= deadline:
            return None
        time.sleep(0.02)
    return await_response(client, executor, request, deadline, resend_after)


class ThreadSafeActionClient(ActionClient):
    """An rclpy ``ActionClient`` whose requests may be sent from any thread.

    Jazzy's ``ActionClient`` registers a request's future only after sending the request; when the
    executor's thread handles the response in between, the response is dropped ("Ignoring
    unexpected goal response") and the future never completes. That happens when a goal is sent
    from another thread than the one spinning the node (a test, a GUI, a lab's own thread), rarely,
    more often on a loaded machine. Here sending and registering a request, and starting to handle
    a response, exclude each other. Use it exactly like ``ActionClient``.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._request_lock = threading.RLock()

    def send_goal_async(self, *args: Any, **kwargs: Any) -> Any:
        with self._request_lock:
            return super().send_goal_async(*args, **kwargs)

    def _cancel_goal_async(self, goal_handle: Any) -> Any:
        with self._request_lock:
            return super()._cancel_goal_async(goal_handle)

    def _get_result_async(self, goal_handle: Any) -> Any:
        with self._request_lock:
            return super()._get_result_async(goal_handle)

    async def execute(self, taken_data: Any) -> None:
        with self._request_lock:  # a request being sent is registered first
            pass
        await super().execute(taken_data)


class DeferredGoals:
    """Action goals that run outside their execute callback (in a driver's control cycles).

    The action server's ``handle_accepted_callback`` starts a goal; when its outcome is known,
    :meth:`conclude` stores the result and calls ``handle.execute()``; :meth:`finish`, the server's
    ``execute_callback``, then runs once: it sets the terminal state and returns the result. No
    coroutine waits meanwhile (an rclpy coroutine awaiting a ``Future`` busy-yields, which on the
    EventsExecutor kept a driver at a full core). The goal shows ACCEPTED while it runs.
    """

    def __init__(self) -> None:
        self._results: dict[bytes, tuple[str, Any]] = {}

    def conclude(self, handle: Any, status: str, result: Any) -> None:
        """A goal's end: ``status`` ``succeeded``, ``canceled`` (honoured when a cancel was
        requested, else aborted) or anything else = aborted; ``result`` its Result message."""
        self._results[bytes(handle.goal_id.uuid)] = (status, result)
        handle.execute()

    def finish(self, handle: Any) -> Any:
        """Execute callback: put the goal in its terminal state and return its result."""
        status, result = self._results.pop(bytes(handle.goal_id.uuid))
        if status == "succeeded":
            handle.succeed()
        elif status == "canceled" and handle.is_cancel_requested:
            handle.canceled()
        else:
            handle.abort()
        return result


EXECUTORS = ("events", "single", "multi")
"""Executor names of :func:`make_executor` (and of the nodes' ``--executor`` flag)."""
EXECUTOR_ENV = "GRASP_EXECUTOR"
"""Environment variable with the default ``--executor`` of every node entry point."""
DEFAULT_EXECUTOR = "events"
EXIT_DEADLINE_S = 10.0
"""Wall seconds a node process may take from the end of its spin loop to its exit (the node's
``on_shutdown``, which waits at most its ``shutdown_ack_timeout``, the teardown and the interpreter's
exit). Past it the process prints every thread's stack and exits with status 1 (``faulthandler``'s
watchdog, a C thread that needs no GIL): a stuck teardown never leaves a hung process. A driver has
published its zero-torque command by then, or it stops commanding, and the device's command watchdog
(``command_timeout``, the hardware contract) gives zero torque."""


def make_executor(kind: str, context: Context) -> Any:
    """An executor by name: ``events`` (rclpy's EventsExecutor, the fastest), ``single`` or ``multi``.

    Drive an EventsExecutor with :func:`spin_until_shutdown` (a ``spin_once`` loop): its ``spin``
    does not fire timers reliably in Jazzy's rclpy.
    """
    if kind == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor(context=context)
    if kind == "single":
        return SingleThreadedExecutor(context=context)
    if kind == "multi":
        return MultiThreadedExecutor(context=context)
    raise ValueError(f"unknown executor {kind!r}; expected one of {', '.join(EXECUTORS)}")


def spin_until_shutdown(executor: Any, context: Context, stop: Callable[[], bool] = lambda: False,
                        period: float = 0.05) -> None:
    """Spin ``executor`` one event at a time until ``context`` shuts down or ``stop()`` is true."""
    spin_once, ok = executor.spin_once, context.ok
    while ok() and not stop():
        spin_once(timeout_sec=period)


def guard_callbacks(node: Node, failed: list[Exception]) -> None:
    """Wrap the callbacks of ``node``'s timers and subscriptions: an exception is appended to
    ``failed`` instead of reaching the executor (rclpy's EventsExecutor logs it as ``[FATAL]
    Exception in ... callback`` with its traceback before it re-raises), so that :func:`run_node`
    reports it in one line after the node's safe shutdown."""
    def guarded(fn: Callable[..., Any]) -> Callable[..., Any]:
        def call(*args: Any) -> Any:
            try:
                return fn(*args)
            except Exception as exc:  # noqa: BLE001 - kept for run_node, which stops and reports it
                failed.append(exc)
                return None
        return call

    for tmr in node.timers:
        tmr.callback = guarded(tmr.callback)
    for sub in node.subscriptions:
        fn = guarded(sub.callback)
        if sub._callback_type == sub.CallbackType.WithMessageInfo:
            sub.callback = lambda msg, info, _fn=fn: _fn(msg, info)
        else:
            sub.callback = lambda msg, _fn=fn: _fn(msg)


def run_node(factory: Callable[..., Node], args: Sequence[str] | None = None, *,
             description: str = "", params_file: str | os.PathLike[str] | None = None,
             node_name: str = "") -> int:
    """Run one node until SIGINT/SIGTERM, then shut down cleanly; return a process exit code.

    On SIGINT, SIGTERM or an exception out of a callback (exit code 1, one line on stderr) the
    node's ``on_shutdown()``, when it has one, runs while the context is still valid (the drivers
    publish their zero-torque command there), then the node is destroyed. From the end of the spin
    loop the process has :data:`EXIT_DEADLINE_S` to exit, else it dumps its stacks and exits with
    status 1: run it in a process of its own (a node's console script), never inside another program.

    The command line is ``NAME [-h] [--executor events|single|multi] [--ros-args ...]``; the
    executor defaults to ``$GRASP_EXECUTOR``, else ``events`` (rclpy's EventsExecutor: a driver's
    500 Hz loop at about half the CPU and jitter of the SingleThreadedExecutor; see the README).

    Parameters
    ----------
    factory : callable
        Builds the node; called as ``factory(context=ctx)`` (pass it on to ``Node.__init__``).
    args : sequence of str, optional
        Command-line arguments (default: ``sys.argv``), including ``--ros-args ...``.
    description, params_file, node_name : str
        What ``--help`` prints: a description and the parameters with their defaults.
    """
    argv = list(args) if args is not None else list(sys.argv)
    own = argv[1:argv.index("--ros-args")] if "--ros-args" in argv else argv[1:]
    prog = os.path.basename(argv[0]) if argv else "node"
    if "-h" in own or "--help" in own:
        _print_help(prog, description, params_file, node_name)
        return 0
    kind = os.environ.get(EXECUTOR_ENV) or DEFAULT_EXECUTOR
    rest = list(own)
    if "--executor" in rest:
        i = rest.index("--executor")
        kind = rest[i + 1] if i + 1 < len(rest) else ""
        del rest[i:i + 2]
    if kind not in EXECUTORS or rest:
        what = f"unknown executor {kind!r}" if kind not in EXECUTORS else f"unknown arguments {rest}"
        print(f"{prog}: error: {what} (see --help; executors: {', '.join(EXECUTORS)})", file=sys.stderr)
        return 2
    context = Context()
    # The signals only ask the spin loop to stop: the context stays valid until the node's
    # on_shutdown() has run (a driver then still publishes its zero-torque command), and no
    # callback meets a context shut down under it (rclpy's own handlers shut it down at once:
    # "[FATAL] Exception in callback", a pybind11 RuntimeError at exit).
    rclpy.init(args=argv, context=context, signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()
    signals = (signal.SIGINT, signal.SIGTERM)
    previous = {sig: signal.signal(sig, lambda _sig, _frame: stop.set()) for sig in signals}
    node: Node | None = None
    executor = make_executor(kind, context)
    code = 0
    failed: list[Exception] = []
    try:
        node = factory(context=context)
        guard_callbacks(node, failed)
        executor.add_node(node)
        spin_until_shutdown(executor, context, lambda: stop.is_set() or bool(failed))
        if failed:
            raise failed[0]
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ConfigError, ValueError, ParameterException) as exc:  # e.g. -p kp:=abc: one line naming it
        print(f"error: {exc}", file=sys.stderr)
        code = 2
    except Exception as exc:  # a callback failed: one line, then the same safe shutdown
        print(f"error: {type(exc).__name__}: {exc}", file=sys.stderr)
        code = 1
    finally:
        # bounded from here on, through the interpreter's exit (a process of its own: see EXIT_DEADLINE_S)
        faulthandler.dump_traceback_later(EXIT_DEADLINE_S, exit=True)
        if node is not None and hasattr(node, "on_shutdown"):
            try:
                node.on_shutdown()
            except Exception as exc:  # noqa: BLE001 - reported in one line; the shutdown goes on
                print(f"error at shutdown: {type(exc).__name__}: {exc}", file=sys.stderr)
                code = code or 1
        executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=context)
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return code

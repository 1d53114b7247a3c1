"""DlrHandDriverNode against the simulation backend, both in process, in lockstep (state trigger).

The planner's angles for the paper's case A (four-finger objective) go into the Grasp goal
unchanged. Without an object they are reached within 0.5 deg on every actuated joint in 1.2 s plus
a short settle; with the cylinder placed where the planner put it relative to the hand, the fingers
stop on its surface and are reported as stopped on contact, with final errors equal to the
backend's joint positions against the target.
"""

from __future__ import annotations

import math
import threading
from typing import Any

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from dlr_hand_driver.node import DlrHandDriverNode
from grasp_common.config import node_parameters
from grasp_common.hand_model import JOINT_NAMES, LONG_FINGERS, load_hand
from grasp_common.ros import COMMAND_QOS, STATE_QOS, ThreadSafeActionClient, stamp_to_ns
from grasp_planner.planner import GraspPlan, plan_grasp
from rclpy.executors import MultiThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from sim_backend.node import SimBackendNode
from support.waiting import wait_for, wait_future

from grasp_interfaces.action import Grasp
from grasp_interfaces.msg import ContactArray

HALF_DEG = math.radians(0.5)
CASE_A = {"center": (-0.051, -0.257, 0.0), "radius": 0.0224}  # design note: object centre in W, r
CASE_C = {"center": (-0.051, -0.257, 0.0), "radius": 0.0158}
DRIVER = node_parameters("dlr_hand_driver.yaml", "dlr_hand_driver")
ACTUATED = [i for i, n in enumerate(JOINT_NAMES) if not n.endswith("_dip")]


def plan(case: dict[str, Any]) -> GraspPlan:
    return plan_grasp(load_hand("hand_dlr_hit_ii.yaml"), case["center"], (0.0, 0.0, 1.0), case["radius"])


class Client(Node):
    """Action client plus recorders of the hand's topics."""

    def __init__(self, context: Any) -> None:
        super().__init__("hand_test_client", context=context)
        self.grasp = ThreadSafeActionClient(self, Grasp, "/dlr_hand_driver/grasp")
        self.lock = threading.Lock()
        self.feedback: list[Any] = []
        self.states: list[JointState] = []
        self.commands: list[JointState] = []
        self.contacts: list[ContactArray] = []
        self.diagnostics: list[DiagnosticStatus] = []
        self.create_subscription(JointState, "/dlr_hand/joint_states", self._keep(self.states), STATE_QOS)
        self.create_subscription(JointState, "/dlr_hand/joint_commands", self._keep(self.commands), COMMAND_QOS)
        self.create_subscription(ContactArray, "/sim_backend/contacts", self._keep(self.contacts), 10)
        self.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, 50)

    def _keep(self, store: list[Any]) -> Any:
        def cb(msg: Any) -> None:
            with self.lock:
                store.append(msg)
                del store[:-2000]
        return cb

    def _on_diag(self, msg: DiagnosticArray) -> None:
        with self.lock:
            self.diagnostics.extend(s for s in msg.status if s.name.startswith("dlr_hand_driver"))

    def send(self, names: list[str], positions: list[float], *, duration: float = 0.0, clamp: bool = False) -> Any:
        goal = Grasp.Goal()
        goal.target.name = list(names)
        goal.target.position = [float(v) for v in positions]
        goal.duration = duration
        goal.clamp_to_limits = clamp
        handle = wait_future(self.grasp.send_goal_async(goal, feedback_callback=lambda f: self.feedback.append(
            f.feedback)), 10.0)
        assert handle.accepted
        return handle


def result_of(handle: Any, timeout: float = 60.0) -> Any:
    return wait_future(handle.get_result_async(), timeout)


def start(ros_context: Any, spin: Any, executor_cls: Any = None, object_present: bool = False,
          paused: bool = False, **driver_params: Any) -> tuple[SimBackendNode, DlrHandDriverNode, Client]:
    sim = SimBackendNode(context=ros_context, parameter_overrides=[
        Parameter("lockstep_wait_for", value=["hand"]), Parameter("object.present", value=object_present),
        Parameter("paused", value=paused)])
    overrides = {"trigger": "state", "use_sim_time": True, **driver_params}
    driver = DlrHandDriverNode(context=ros_context,
                               parameter_overrides=[Parameter(k, value=v) for k, v in overrides.items()])
    client = Client(ros_context)
    # The backend on its own single-threaded executor (it is the system under test's environment);
    # the driver and the client on the executor under test.
    spinners = [spin(sim), spin(driver, client, executor_cls=executor_cls)]
    assert client.grasp.wait_for_server(timeout_sec=120.0)
    assert wait_for(lambda: driver.controller.mode == "holding", 30.0), "the driver gets no state from the backend"
    client.spinners = spinners
    return sim, driver, client


def place_object_for(sim: SimBackendNode, p: GraspPlan) -> None:
    """Put the plan's cylinder where the planner put it relative to the hand's CMC (hand at rest)."""
    center = sim.sim.cmc_world() + (p.center_world - p.cmc_world)
    res = sim.set_parameters([Parameter("object.position", value=[float(v) for v in center]),
                              Parameter("object.radius", value=float(p.radius)),
                              Parameter("object.present", value=True)])
    assert all(r.successful for r in res)


@pytest.mark.parametrize("executor_cls", [None, EventsExecutor])
def test_case_a_reached_within_half_a_degree_without_object(ros_context: Any, spin: Any, executor_cls: Any) -> None:
    sim, driver, client = start(ros_context, spin, executor_cls)
    p = plan(CASE_A)
    assert p.limit_violations == []
    handle = client.send(list(JOINT_NAMES), p.joint_positions())
    res = result_of(handle)
    assert res.status == 4, res.result.message  # SUCCEEDED
    r = res.result
    assert r.success and r.stopped_on_contact == [] and r.clamped_joints == []
    assert list(r.joint_names) == list(JOINT_NAMES)
    np.testing.assert_array_equal(r.target, p.joint_positions())  # the planner's angles, unchanged
    err = np.asarray(r.final_error)
    assert np.max(np.abs(err[ACTUATED])) < HALF_DEG
    assert 1.2 <= r.elapsed <= 1.2 + DRIVER["settle_timeout"]
    np.testing.assert_allclose(err, np.asarray(r.target) - np.asarray(r.final_position), atol=1e-15)
    # the backend's own joint positions agree (the hand is at rest on the target)
    q_sim = sim.sim.hand_arrays()[0]
    assert np.max(np.abs(np.asarray(r.target)[ACTUATED] - q_sim[ACTUATED])) < HALF_DEG
    # feedback: elapsed and desired - measured per joint
    assert client.feedback
    fb = client.feedback[-1]
    assert list(fb.joint_names) == list(JOINT_NAMES) and len(fb.error) == 20
    assert 0.0 <= client.feedback[0].elapsed < fb.elapsed <= r.elapsed
    # commands: DIP efforts are 0, torques stamped with the state they answer
    with client.lock:
        cmds = list(client.commands)
        stamps = {stamp_to_ns(s.header.stamp) for s in client.states}
    dips = [i for i, n in enumerate(JOINT_NAMES) if n.endswith("_dip")]
    assert cmds and all(all(c.effort[i] == 0.0 for i in dips) for c in cmds)
    assert all(stamp_to_ns(c.header.stamp) in stamps for c in cmds[-50:])


def test_works_on_a_multithreaded_executor(ros_context: Any, spin: Any) -> None:
    """A short closing of the index finger with the driver on a MultiThreadedExecutor.

    (Short, as the arm's: this rclpy's MultiThreadedExecutor wakes up slowly for lockstep ping-pong
    on an idle machine, about ten cycles per second here; upstream rclpy issue #1452.)
    """
    sim, driver, client = start(ros_context, spin, MultiThreadedExecutor)
    target = np.array(sim.sim.hand_arrays()[0], dtype=float)
    for k in ("mcp", "pip", "dip"):
        target[JOINT_NAMES.index(f"index_{k}")] += math.radians(5.0)
    res = result_of(client.send(list(JOINT_NAMES), list(target), duration=0.1), timeout=120.0)
    assert res.status == 4 and res.result.success, res.result.message
    err = np.asarray(res.result.final_error)
    assert np.max(np.abs(err[ACTUATED])) < HALF_DEG
    q_sim = sim.sim.hand_arrays()[0]
    assert abs(q_sim[JOINT_NAMES.index("index_mcp")] - target[JOINT_NAMES.index("index_mcp")]) < HALF_DEG


def test_cylinder_stops_the_fingers_on_its_surface(ros_context: Any, spin: Any) -> None:
    sim, driver, client = start(ros_context, spin, object_present=False)
    p = plan(CASE_A)
    place_object_for(sim, p)
    res = result_of(client.send(list(JOINT_NAMES), p.joint_positions()))
    r = res.result
    assert res.status == 4 and r.success, r.message
    # the planned DIP = PIP penetrates the object (design note): every long finger stops on it
    assert list(r.stopped_on_contact) == list(LONG_FINGERS)
    assert "stopped on contact" in r.message
    # the backend reports those fingers touching the object
    assert wait_for(lambda: len(client.contacts) > 0 and client.contacts[-1].contacts, 5.0)
    with client.lock:
        touching = {c.finger for c in client.contacts[-1].contacts}
    assert touching == set(r.stopped_on_contact)
    # they stopped short of the target, and the reported errors are the backend's positions vs the target
    target = np.asarray(r.target)
    q_sim = sim.sim.hand_arrays()[0]
    # (the lockstep run goes on while the contacts are awaited: fingers pressed sideways creep a little)
    np.testing.assert_allclose(np.asarray(r.final_position), q_sim, atol=5e-4)
    np.testing.assert_allclose(np.asarray(r.final_error), target - q_sim, atol=5e-4)
    for f in LONG_FINGERS:
        assert target[JOINT_NAMES.index(f"{f}_pip")] - q_sim[JOINT_NAMES.index(f"{f}_pip")] > math.radians(2.0)
    # the fingers keep pressing on the object after the goal: the flexion torque of the PD on the
    # remaining error (at rest), within its saturation
    with client.lock:
        last = client.commands[-1]
    i = JOINT_NAMES.index("middle_pip")
    pressing = min(DRIVER["gains.pip.kp"] * (target[i] - sim.sim.hand_arrays()[0][i]), DRIVER["gains.pip.tau_max"])
    assert pressing > 0.25 * DRIVER["gains.pip.tau_max"]
    assert last.effort[i] == pytest.approx(pressing, rel=0.05)


def test_a_hand_held_at_zero_torque_by_a_second_commander_has_not_stopped_on_contact(ros_context: Any,
                                                                                   spin: Any) -> None:
    """A second publisher on the hand's command topic: the backend holds the hand at zero torque and its
    states say so (efforts 0). With no object the fingers stand still far short of the plan's angles;
    that is no grasp "stopped on contact" (seen before: success, all four fingers on contact) but an
    aborted goal naming the joints."""
    sim, driver, client = start(ros_context, spin)
    intruder = Node("intruder", context=ros_context)    # never spun: it only has to be matched
    try:
        intruder.create_publisher(JointState, "/dlr_hand/joint_commands", COMMAND_QOS)
        assert wait_for(lambda: sim.arbiters["hand"].conflict, 30.0)
        res = result_of(client.send(list(JOINT_NAMES), plan(CASE_A).joint_positions()))
        r = res.result
        assert res.status == 6 and not r.success and list(r.stopped_on_contact) == [], r.message  # ABORTED
        assert "index_mcp" in r.message, r.message
        with client.lock:
            efforts = [s.effort for s in client.states[-20:]]
        assert efforts and all(not any(e) for e in efforts)       # the states said: no torque applied
    finally:
        intruder.destroy_node()


def test_clamping_mode_reaches_the_clamped_targets(ros_context: Any, spin: Any) -> None:
    sim, driver, client = start(ros_context, spin)
    p = plan(CASE_C)  # r = 15.8 mm: the planner's PIPs exceed the 65 deg limit (design note, erratum 10)
    over = sorted(p.limit_violations)
    assert over, "case C should violate the PIP limit"
    refused = result_of(client.send(list(JOINT_NAMES), p.joint_positions(), clamp=False))
    assert refused.status == 6 and not refused.result.success  # ABORTED
    assert over[0] in refused.result.message and "65.00 deg" in refused.result.message
    res = result_of(client.send(list(JOINT_NAMES), p.joint_positions(), clamp=True))
    r = res.result
    assert res.status == 4 and r.success, r.message
    assert sorted(r.clamped_joints) == over
    target = np.asarray(r.target)
    for n in over:
        assert target[JOINT_NAMES.index(n)] == pytest.approx(math.radians(65.0))
    assert np.max(np.abs(np.asarray(r.final_error)[ACTUATED])) < HALF_DEG


def test_lockstep_runs_are_deterministic(ros_context: Any, spin: Any) -> None:
    """Two goals with the same start_time on two fresh backend/driver pairs give identical torques."""
    runs = []
    p = plan(CASE_A)
    for _ in range(2):
        # the backend starts paused at sim time 0 (as a trial's): the goal is placed before time runs,
        # so its start does not depend on when it arrives
        sim, driver, client = start(ros_context, spin, paused=True)
        goal = Grasp.Goal()
        goal.target.name = list(JOINT_NAMES)
        goal.target.position = p.joint_positions()
        goal.start_time.nanosec = 200_000_000  # sim time 0.2 s
        handle = wait_future(client.grasp.send_goal_async(goal), 10.0)
        assert handle.accepted and sim.sim.time_ns == 0
        assert all(r.successful for r in sim.set_parameters([Parameter("paused", value=False)]))
        r = result_of(handle).result
        assert r.success, r.message
        runs.append((r.elapsed, list(r.final_position), list(r.final_error)))
        for s in client.spinners:
            s.close()  # destroys the nodes before the next pair starts
    assert runs[0] == runs[1]

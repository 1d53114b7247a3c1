"""Both drivers under faults, as their console scripts against the backend (separate processes, DDS on
loopback): the backend killed mid-motion, states stamped in the future, and exits by signal.

Each fault must give zero torque (and nothing else until recovery), the goal aborted with the
reason, an ERROR on /diagnostics and diagnostics that go on while faulted; the drivers recover when
fresh states return. On SIGINT / SIGTERM each driver's last command is a zero effort for every
joint, with no FATAL or traceback in its log.
"""

from __future__ import annotations

import math
import os
import random
import signal
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from grasp_common.arm_model import load_arm
from grasp_common.hand_model import JOINT_NAMES
from grasp_common.isolation import PROFILE_VARIABLES, loopback_profile
from grasp_common.ros import STATE_QOS, ns_to_stamp
from rclpy.node import Node
from sensor_msgs.msg import JointState
from support.driver_rig import DRIVERS, Observer, grasp_goal, reach_goal, start_driver
from support.driver_rig import start_backend as rig_backend
from support.waiting import wait_for, wait_future

ARM = load_arm()
START_CMC = tuple(ARM.ee_to_cmc(ARM.start_point))
TARGET_CMC = tuple(ARM.ee_to_cmc([-0.1, -0.1]))      # the paper's reach
ERROR = 2
ABORTED = 6
#: The motions a fault interrupts: long enough to be under way at the fault however far this observer
#: lags behind the raised node processes (beside two CPU burners: an 8 s motion had ended when it saw it
#: move, and a 30 s grasp had reached its target before the forged states came). The fault ends them.
FAULTED_MOTION_S = 120.0
#: The killed driver's participant lease in the SIGKILL test (s): longer than its restart can take.
LINGER_S = 300
HAND_CLOSE = (["index_mcp", "index_pip", "index_dip", "middle_mcp"], [math.radians(v) for v in (50, 40, 40, 45)])


#: The rig's loops at 250 Hz (the backend's states and the drivers' timers) and the drivers' diagnostics at
#: 10 Hz: these tests are about what a fault or an exit does, not about the loop's rate (the 500 Hz loops
#: have tests and benches of their own). Half the CPU of 500 Hz loops, beside the suite's other worker,
#: and a driver's first OK diagnostic within 0.1 s of its first state.
LOOP_HZ = 250
BACKEND_RATES = {"lockstep": [f"state_rate:={LOOP_HZ}"],
                 "realtime": [f"arm_state_rate:={LOOP_HZ}", f"hand_state_rate:={LOOP_HZ}"]}
DRIVER_RATES = [f"control_rate:={float(LOOP_HZ)}", "diagnostics_rate:=10.0"]


def start_backend(node_process: Any, mode: str) -> Any:
    return rig_backend(node_process, mode, BACKEND_RATES["lockstep" if mode == "lockstep" else "realtime"])


def zero(cmd: tuple[float, list[str], list[float], int] | None) -> bool:
    return cmd is not None and bool(cmd[2]) and all(e == 0.0 for e in cmd[2])


def up(obs: Observer, procs: list[Any], since: float = 0.0) -> None:
    """Wait until both action servers answer and both drivers command with valid states (an OK
    diagnostic; since ``since``, monotonic). A goal sent before a driver's first state is refused."""
    def out() -> str:
        return "\n".join(p.output()[-1500:] for p in procs)
    assert obs.reach.wait_for_server(timeout_sec=60.0), out()
    assert obs.grasp.wait_for_server(timeout_sec=60.0), out()
    for which in DRIVERS:
        assert wait_for(lambda w=which: obs.commands_since(w, since), 60.0), out()
        assert wait_for(lambda w=which: any(d[1] == 0 for d in obs.diagnostics_since(w, since)), 60.0), out()


def send_both(obs: Observer, reach_to: tuple[float, ...], hand_to: tuple[list[str], list[float]],
              duration: float = 2.0, resend: bool = False) -> tuple[Any, Any]:
    """Both goals, accepted. With ``resend``, a goal unanswered for 10 s is sent again (3 times at
    most): a driver just started may take the request before its response writer has matched this
    client's reader, and the response is lost (seen once under load). Only for tests that do not
    read the results: a goal whose response was lost runs, and the one sent again is refused."""
    def send(client: Any, goal: Any) -> Any:
        for _ in range(3 if resend else 1):
            sent = client.send_goal_async(goal)
            if wait_for(sent.done, 10.0 if resend else 30.0):
                return sent.result()
        raise TimeoutError("a goal was not answered")
    reach = send(obs.reach, reach_goal(reach_to, duration))
    grasp = send(obs.grasp, grasp_goal(*hand_to, duration))
    assert reach.accepted and grasp.accepted
    return reach, grasp


def moving(obs: Observer, since: float) -> bool:
    """Both drivers said "moving" (an OK diagnostic) since ``since``: their motions are under way.

    Read from the diagnostics (10 Hz), not from the commands: in lockstep on a loaded machine this
    observer can take the commands tens of seconds after they were published (gate s8d: no
    non-zero command within 60 s of both goals' acceptance), while it keeps up with the diagnostics.
    """
    return all(any(d[1] == 0 and d[2] == "moving" for d in obs.diagnostics_since(w, since)) for w in DRIVERS)


def not_moving(obs: Observer, since: float, *procs: Any) -> str:
    """Why :func:`moving` is false: per driver the commands since ``since`` and the last diagnostics,
    and the tail of each process's output."""
    lines = [f"{w}: {len(obs.commands_since(w, since))} commands since, last {obs.last_command(w)}, "
             f"diagnostics {obs.diagnostics_since(w, since)[-3:]}" for w in DRIVERS]
    return "\n".join(lines + [p.output()[-1500:] for p in procs])


def drivers(node_process: Any, mode: str) -> tuple[Any, Any]:
    """Both drivers; on a timer with a watchdog timeout of 1 s and wide tracking tolerances: at a load
    of 10-18 on the 2 shared cores the backend in real time stalled for 0.27 s, and the hand's loop,
    delayed, overshot by 39 deg (tracking supervision is tested in test_driver_tracking.py)."""
    if mode == "lockstep":
        return start_driver(node_process, "arm", mode, DRIVER_RATES), start_driver(node_process, "hand", mode, DRIVER_RATES)
    loose = [*DRIVER_RATES, "state_timeout:=1.0", "max_saturation_time:=10.0"]
    return (start_driver(node_process, "arm", mode, [*loose, "path_tolerance:=0.5"]),
            start_driver(node_process, "hand", mode, [*loose, "path_tolerance:=3.14"]))


def assert_safe_after(obs: Observer, which: str, t_fault_ns: int) -> None:
    """Of the commands published after ``t_fault_ns`` (system clock), once the first all-zero one
    came, every later one is zero. By publication, not arrival: a lagging observer takes commands
    published before the fault after it (seen in gate s8f: the idle zeros before the goals, then the
    motion's torques)."""
    assert wait_for(lambda: any(zero(c) for c in obs.published_since(which, t_fault_ns)), 60.0), which
    cmds = obs.published_since(which, t_fault_ns)
    first = next(i for i, c in enumerate(cmds) if zero(c))
    names = cmds[first][1]
    assert len(names) == len(cmds[first][2]) and len(names) in (2, 20)
    assert all(zero(c) for c in cmds[first:]), f"{which}: a non-zero command after the zero torque"


def assert_error(obs: Observer, which: str, t_fault: float, text: str) -> float:
    """An ERROR naming ``text`` on /diagnostics since ``t_fault``; returns its arrival time."""
    assert wait_for(lambda: any(d[1] == ERROR and text in d[2] for d in obs.diagnostics_since(which, t_fault)),
                    30.0), (which, obs.diagnostics_since(which, t_fault))
    return next(d[0] for d in obs.diagnostics_since(which, t_fault) if d[1] == ERROR and text in d[2])


def assert_error_and_ongoing_diagnostics(obs: Observer, which: str, t_fault: float, text: str) -> None:
    t_err = assert_error(obs, which, t_fault, text)
    # diagnostics go on while faulted (a wall-clock timer: sim time has stopped)
    assert wait_for(lambda: sum(1 for d in obs.diagnostics_since(which, t_err) if d[1] == ERROR) >= 4, 30.0)


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_backend_killed_mid_motion_zero_torque_abort_error_then_recovery(
        mode: str, ros_context: Any, spin: Any, node_process: Any) -> None:
    backend = start_backend(node_process, mode)
    arm, hand = drivers(node_process, mode)
    obs = Observer(ros_context)
    spin(obs)
    up(obs, [backend, arm, hand])
    t_goals = time.monotonic()
    # long motions: the kill must land while both goals run, however late a loaded machine sees them move
    reach, grasp = send_both(obs, TARGET_CMC, HAND_CLOSE, duration=FAULTED_MOTION_S)
    assert wait_for(lambda: moving(obs, t_goals), 60.0), not_moving(obs, t_goals, backend, arm, hand)
    t_kill, t_kill_ns = time.monotonic(), time.time_ns()
    backend.proc.kill()
    backend.stop()
    results = [wait_future(h.get_result_async(), 60.0) for h in (reach, grasp)]
    for res in results:
        assert res.status == ABORTED and not res.result.success
        assert "no joint state" in res.result.message and "wall time" in res.result.message, res.result.message
    for which in DRIVERS:
        assert_safe_after(obs, which, t_kill_ns)
        assert_error_and_ongoing_diagnostics(obs, which, t_kill, "no joint state")
    assert arm.alive() and hand.alive()
    # fresh states (a new backend, its clock restarted): both drivers recover and take goals again
    start_backend(node_process, mode)
    t_back = time.monotonic()
    for which in DRIVERS:
        assert wait_for(lambda w=which: any(d[1] == 0 for d in obs.diagnostics_since(w, t_back)), 60.0), \
            obs.diagnostics_since(which, t_back)[-3:]
    reach, grasp = send_both(obs, START_CMC, HAND_CLOSE)
    for h in (reach, grasp):
        res = wait_future(h.get_result_async(), 120.0)
        assert res.status == 4, (res.result.message, arm.output()[-1500:], hand.output()[-1500:])


def forged_answers(obs: Observer, which: str, since_ns: int, future: int) -> str:
    """What ``which`` published since ``since_ns`` (a failure's account)."""
    cmds = obs.published_since(which, since_ns)
    return (f"{len(cmds)} commands published since the forgery, {sum(zero(c) for c in cmds)} zero; "
            f"latest stamp seen {obs.last_stamp[which]} ns, forged from {future} ns")


class Forger(Node):
    """Publishes states stamped in the future on both state topics (a glitching bridge)."""

    def __init__(self, context: Any) -> None:
        super().__init__("stamp_forger", context=context)
        self.arm = self.create_publisher(JointState, "/manus/joint_states", STATE_QOS)
        self.hand = self.create_publisher(JointState, "/dlr_hand/joint_states", STATE_QOS)

    def forge(self, stamp_ns: int, devices: tuple[str, ...] = ("arm", "hand")) -> None:
        q = ARM.ik(ARM.cmc_to_ee(np.array(TARGET_CMC)))     # the reach's target, as if arrived
        arm = JointState(name=["shoulder", "elbow"], position=[float(v) for v in q], velocity=[0.0, 0.0])
        hand = JointState(name=list(JOINT_NAMES), position=[0.3] * 20, velocity=[0.0] * 20)
        for device, msg, pub in (("arm", arm, self.arm), ("hand", hand, self.hand)):
            if device in devices:
                msg.header.stamp = ns_to_stamp(stamp_ns)
                pub.publish(msg)


@pytest.mark.parametrize("mode", ["lockstep", "wall"])
def test_states_stamped_in_the_future_stop_both_drivers_and_never_skip_ahead(
        mode: str, ros_context: Any, spin: Any, node_process: Any) -> None:
    backend = start_backend(node_process, mode)
    arm, hand = drivers(node_process, mode)
    obs = Observer(ros_context)
    forger = Forger(ros_context)
    spin(obs, forger)
    up(obs, [backend, arm, hand])
    assert wait_for(lambda: forger.arm.get_subscription_count() > 0 and forger.hand.get_subscription_count() > 0, 30.0)
    t_goals = time.monotonic()
    reach, grasp = send_both(obs, TARGET_CMC, HAND_CLOSE, duration=FAULTED_MOTION_S)
    assert wait_for(lambda: moving(obs, t_goals), 60.0), not_moving(obs, t_goals, backend, arm, hand)
    t_forge = time.monotonic()
    t_forge_ns = time.time_ns()
    # 10 s ahead of the wall clock; in lockstep 600 s ahead of the latest state a command here answered
    # (its header stamp): sim time runs on while this observer lags, and a driver whose process stalled
    # for D s takes a stamp up to D s ahead of its last state as the wall time elapsed (grasp_common.safety)
    with obs.lock:
        latest = max(obs.last_stamp.values())
    future = time.time_ns() + 10 * 1_000_000_000 if mode == "wall" else latest + 600 * 1_000_000_000
    for k in range(5):                                   # five of them, 2 ms apart
        forger.forge(future + k * 2_000_000)
    for h, proc in ((reach, arm), (grasp, hand)):
        res = wait_future(h.get_result_async(), 60.0)
        assert res.status == ABORTED, res.result.message
        assert "ahead" in res.result.message or "jumped" in res.result.message, \
            (res.result.message, future, proc.output()[-4000:])
    # the trajectories did not skip to their ends: the arm stopped short of the target, unsaturated
    r = wait_future(reach.get_result_async(), 10.0).result
    assert not r.saturated
    assert r.final_position.y > TARGET_CMC[1] + 0.05, r.final_position
    g = wait_future(grasp.get_result_async(), 10.0).result
    i = JOINT_NAMES.index("index_mcp")
    assert abs(g.final_error[i]) > math.radians(5.0)
    for which, proc in zip(DRIVERS, (arm, hand), strict=True):
        assert_error(obs, which, t_forge, "stamp")
        # every forged state was answered by a zero torque: among the commands published since the
        # forgery, once this observer has taken those published a second after it (it may lag seconds
        # behind the drivers, and their ERROR diagnostics pass their commands in its queue)
        assert wait_for(lambda w=which: obs.published_since(w, t_forge_ns + 1_000_000_000), 120.0), which
        assert any(zero(c) for c in obs.published_since(which, t_forge_ns)), \
            (which, forged_answers(obs, which, t_forge_ns, future), proc.output()[-3000:])
    # the genuine states recover both drivers (an OK diagnostic published after the zero torque)
    t_rec = time.time_ns()
    for which in DRIVERS:
        assert wait_for(lambda w=which: any(d[1] == 0 for d in obs.diagnostics_published_since(w, t_rec)), 60.0)


@pytest.mark.parametrize("which", ["arm", "hand"])
def test_a_stamp_forged_while_a_driver_stalled_is_a_jump_not_the_wall_time_elapsed(
        which: str, ros_context: Any, spin: Any, node_process: Any) -> None:
    """Lockstep: the backend, then one driver's process, stopped (SIGSTOP: an exact stall of about 4.6 s).
    A state stamped 2 s past the driver's last one comes first when it resumes: the backend waited for
    it, so a genuine state goes on by one period, and this one is a jump (once taken as the wall time
    elapsed: the arm took the forged position as measured, a tracking error of 200 mm). Zero torque,
    the goal aborted with the reason, then recovery when the backend resumes."""
    backend = start_backend(node_process, "lockstep")
    # the stalled driver's watchdog does not trip over the stall (the range's largest timeout, one check per
    # timeout: it trips at the second check, 10 s after the resume): the stall ends with the forged state,
    # whenever DDS delivers it after the resume (seconds, beside a loaded suite)
    patient = [*DRIVER_RATES, "lockstep_state_timeout:=10.0", "watchdog_checks:=1"]
    procs = {w: start_driver(node_process, w, "lockstep", patient if w == which else DRIVER_RATES) for w in DRIVERS}
    driver = procs[which]
    obs = Observer(ros_context)
    forger = Forger(ros_context)
    spin(obs, forger)
    up(obs, [backend, *procs.values()])
    assert wait_for(lambda: getattr(forger, which).get_subscription_count() > 0, 30.0)
    t_goals = time.monotonic()
    goals = dict(zip(DRIVERS, send_both(obs, TARGET_CMC, HAND_CLOSE, duration=FAULTED_MOTION_S), strict=True))
    assert wait_for(lambda: moving(obs, t_goals), 60.0), not_moving(obs, t_goals, backend, *procs.values())
    stopped = []
    try:
        for p in (backend, driver):         # the backend first: the driver takes every state it sent
            os.killpg(p.proc.pid, signal.SIGSTOP)
            stopped.append(p)
            time.sleep(0.3)
        # this observer has taken every command the stopped driver published: its last stamp is the last state's
        assert wait_for(lambda: obs.quiet_for(1.0, which), 60.0)
        with obs.lock:
            last = obs.last_stamp[which]
        t_forge_ns = time.time_ns()
        forged = last + 2 * 1_000_000_000
        forger.forge(forged, devices=(which,))
        time.sleep(4.0)
        os.killpg(driver.proc.pid, signal.SIGCONT)  # the driver first: the forged state is the first it takes,
        stopped.remove(driver)                      # and it answers every state with the state's stamp
        assert wait_for(lambda: obs.last_stamp[which] == forged, 60.0), obs.last_stamp
    finally:
        for p in stopped:
            os.killpg(p.proc.pid, signal.SIGCONT)
    res = wait_future(goals[which].get_result_async(), 60.0)
    message = res.result.message
    assert res.status == ABORTED and "jumped" in message, (message, driver.output()[-3000:])
    assert "none in the last stamp_window" in message, message
    if which == "arm":                                                   # no skip ahead
        assert res.result.final_position.y > TARGET_CMC[1] + 0.05, res.result.final_position
    else:
        assert abs(res.result.final_error[JOINT_NAMES.index("index_mcp")]) > math.radians(5.0)
    assert wait_for(lambda: obs.published_since(which, t_forge_ns + 1_000_000_000), 120.0)
    assert any(zero(c) for c in obs.published_since(which, t_forge_ns)), forged_answers(obs, which, t_forge_ns, forged)
    t_rec = time.time_ns()
    assert wait_for(lambda: any(d[1] == 0 for d in obs.diagnostics_published_since(which, t_rec)), 60.0)


def test_zero_torque_is_the_last_command_on_every_exit(ros_context: Any, spin: Any, node_process: Any) -> None:
    """Ten rounds of both drivers (20 signals), SIGINT or SIGTERM at a random moment of a motion."""
    rng = random.Random(14)
    backend = start_backend(node_process, "realtime")
    obs = Observer(ros_context)
    spin(obs)
    targets = [TARGET_CMC, START_CMC]
    hand_targets = [HAND_CLOSE, (HAND_CLOSE[0], [math.radians(10.0)] * 4)]
    signals = 0
    for round_ in range(10):
        t_start = time.monotonic()
        procs = dict(zip(DRIVERS, drivers(node_process, "realtime"), strict=True))
        up(obs, [backend, *procs.values()], since=t_start)
        send_both(obs, targets[round_ % 2], hand_targets[round_ % 2], resend=True)
        time.sleep(rng.uniform(0.0, 1.5))   # the random phase: start-up of the motion to its middle
        sig = (signal.SIGINT, signal.SIGTERM)[rng.randrange(2)]
        for p in procs.values():
            os.killpg(p.proc.pid, sig)
        for p in procs.values():
            p.proc.wait(timeout=60)
        # this observer has taken every command: the zero torque it expects, or the others within 30 s (it
        # may lag seconds behind the raised node processes: a second of quiet alone came before the last)
        wait_for(lambda t0=t_start, ws=tuple(procs): all((c := obs.last_command(w)) is not None and c[0] >= t0
                                                         and zero(c) for w in ws), 30.0)
        assert wait_for(lambda: obs.quiet_for(1.0), 60.0)
        for which, p in procs.items():
            code = p.proc.wait(timeout=60)
            signals += 1
            log = p.output()
            assert code == 0, f"{which} exit {code} after {sig.name}:\n{log[-2000:]}"
            assert "FATAL" not in log and "Traceback" not in log, log[-3000:]
            last = obs.last_command(which)
            assert last is not None and last[0] >= t_start
            assert zero(last), f"{which}: last command {last} after {sig.name}"
            assert last[1] == (["shoulder", "elbow"] if which == "arm" else list(JOINT_NAMES))
            p.stop()
    assert signals == 20


def _lingering_env(ros_env: dict[str, str], tmp_path: Path, lease_s: int) -> dict[str, str]:
    """``ros_env`` with the loopback profile and a participant lease of ``lease_s``: a process killed
    with it stays matched that long (Fast DDS's default lease is 20 s)."""
    xml = loopback_profile().read_text()
    builtin = "<builtin>"
    assert xml.count(builtin) == 1
    xml = xml.replace(builtin, f"{builtin}<discovery_config><leaseDuration><sec>{lease_s}</sec></leaseDuration>"
                               "</discovery_config>")
    profile = tmp_path / "lingering_participant.xml"
    profile.write_text(xml)
    return {**ros_env, **dict.fromkeys(PROFILE_VARIABLES, str(profile))}


def test_a_driver_restarted_after_sigkill_commands_before_its_dead_predecessor_times_out(
        ros_context: Any, spin: Any, node_process: Any, ros_env: dict[str, str], tmp_path: Path) -> None:
    """SIGKILL leaves the dead driver's DDS participant matched until its participant lease ends (20 s by
    default; 300 s here, so that the window outlasts a slow restart on a loaded machine): the backend's
    arbitration must not count it once its command writer's liveliness lease (0.5 s) ran out, so a
    driver restarted meanwhile drives the arm again, without waiting for the participant lease."""
    backend = start_backend(node_process, "realtime")
    obs = Observer(ros_context, backend=True)
    spin(obs)
    loose = [*DRIVER_RATES, "state_timeout:=1.0", "max_saturation_time:=10.0", "path_tolerance:=0.5"]   # see drivers()
    first = start_driver(node_process, "arm", "wall", loose, env=_lingering_env(ros_env, tmp_path, LINGER_S))
    assert obs.reach.wait_for_server(timeout_sec=60.0), first.output()[-1500:]
    assert wait_for(lambda: obs.commands_since("arm", 0.0), 60.0)
    assert wait_for(lambda: any(d[1] == 0 for d in obs.diagnostics_since("arm", 0.0)), 60.0), first.output()[-1500:]
    # the backend has matched the first driver (it applies its torques) before the kill; the goal again
    # if the driver refused it anyway
    for _ in range(5):
        wait_future(obs.reach.send_goal_async(reach_goal(TARGET_CMC, 4.0)), 30.0)
        if wait_for(lambda: any(not zero(c) for c in obs.states["arm"]), 15.0):
            break
    assert any(not zero(c) for c in obs.states["arm"]), (backend.output()[-1500:], first.output()[-1500:])
    os.killpg(first.proc.pid, signal.SIGKILL)                        # no clean exit: the participant lingers
    first.proc.wait(timeout=30)
    t_kill = time.monotonic()
    second = start_driver(node_process, "arm", "wall", loose)
    assert wait_for(lambda: obs.commands_since("arm", t_kill), 60.0), second.output()[-1500:]
    # torques, not zero. The client still matches the dead driver's goal server (its participant lingers),
    # so it took the new server for ready before the new server had matched this client: a goal sent in
    # that window goes unanswered (seen once on a quiet machine). Sent again after 15 s, at most 5 times.
    reach = None
    for _ in range(5):
        sent = obs.reach.send_goal_async(reach_goal(START_CMC, 4.0))
        if wait_for(sent.done, 15.0) and sent.result().accepted:
            reach = sent.result()
            break
    assert reach is not None, second.output()[-1500:]

    def applied_with_the_dead_one_matched() -> bool:
        """A backend diagnostic below ERROR counting one live and one dead publisher on the arm's topic,
        and the arm's torque applied (non-zero) after it."""
        with obs.lock:
            diags = [(d, v) for d, v in zip(obs.backend_diagnostics, obs.backend_values, strict=True)
                     if d[0] >= t_kill]
            states = [c for c in obs.states["arm"] if c[0] >= t_kill]
        for d, v in diags:
            if d[1] < ERROR and v.get("arm_command_publishers") == "1" and \
                    v.get("arm_command_publishers_not_alive") == "1":
                return any(not zero(c) for c in states if c[0] > d[0])
        return False
    assert wait_for(applied_with_the_dead_one_matched, 60.0), (
        [(d[1], d[2][:80], v.get("arm_command_publishers"), v.get("arm_command_publishers_not_alive"))
         for d, v in zip(obs.backend_diagnostics[-8:], obs.backend_values[-8:], strict=True)],
        backend.output()[-1500:], second.output()[-800:])
    # and the arm follows the new driver: its next reach succeeds
    wait_future(reach.get_result_async(), 120.0)
    res = wait_future(wait_future(obs.reach.send_goal_async(reach_goal(TARGET_CMC, 2.0)), 30.0).get_result_async(),
                      120.0)
    assert res.status == 4, (res.result.message, second.output()[-1500:])


# A driver whose control cycle raises: the exception is injected from outside (the node's module run
# by `python -c`, its controller's step replaced once a goal runs), no test path in the driver itself.
RAISE_IN_STEP = """
import sys
from {module} import {cls} as C
step = C.step
calls = [0]
def failing(self, *a, **k):
    calls[0] += self.{busy}
    if calls[0] > 100:                  # 0.2 s into the goal at 500 Hz
        raise RuntimeError("injected fault in the control cycle")
    return step(self, *a, **k)
C.step = failing
from {node} import main
sys.exit(main(["{script}", "--ros-args", {params}]))
"""
STEP_OF = {"arm": ("manus_driver.reach", "ReachController", "busy", "manus_driver.node"),
           "hand": ("dlr_hand_driver.controller", "GraspController", "busy", "dlr_hand_driver.node")}


@pytest.mark.parametrize("which", ["arm", "hand"])
def test_an_exception_in_the_control_cycle_ends_with_zero_torque_one_line_and_a_failure_exit(
        which: str, ros_context: Any, spin: Any, node_process: Any) -> None:
    backend = start_backend(node_process, "realtime")
    obs = Observer(ros_context)
    spin(obs)
    module, cls, busy, node = STEP_OF[which]
    params = ", ".join(repr(x) for x in ["-p", "trigger:=timer", "-p", "use_sim_time:=true",
                                         "-p", "state_timeout:=1.0", "-p", "max_saturation_time:=10.0"])
    code = RAISE_IN_STEP.format(module=module, cls=cls, busy=busy, node=node, script=DRIVERS[which][0],
                                params=params)
    proc = node_process(sys.executable, "-c", code)
    client = obs.reach if which == "arm" else obs.grasp
    assert client.wait_for_server(timeout_sec=60.0), proc.output()[-1500:]
    assert wait_for(lambda: obs.commands_since(which, 0.0), 60.0), proc.output()[-1500:]
    # valid states first (an OK diagnostic): a goal sent before the driver's first state is refused
    assert wait_for(lambda: any(d[1] == 0 for d in obs.diagnostics_since(which, 0.0)), 60.0), proc.output()[-1500:]
    goal = reach_goal(TARGET_CMC, 4.0) if which == "arm" else grasp_goal(*HAND_CLOSE, duration=4.0)
    # On a loaded machine a goal can end (a stall: the state watchdog aborts it) before the fault's 100 busy
    # cycles: the driver then still runs, and the next goal carries on counting (at most 3 goals).
    for _attempt in range(3):
        handle = wait_future(client.send_goal_async(goal), 30.0)
        assert handle.accepted
        result = handle.get_result_async()
        assert wait_for(lambda r=result: not proc.alive() or r.done(), 120.0), proc.output()[-2000:]
        if not proc.alive():
            break
    assert wait_for(lambda: not proc.alive(), 30.0), "3 goals ended before the fault's 100 busy cycles:\n" + \
        proc.output()[-2000:]
    exit_code = proc.proc.wait(timeout=120)
    assert wait_for(lambda: obs.quiet_for(1.0), 60.0)
    log = proc.output()
    assert exit_code != 0, log[-2000:]
    assert "Traceback" not in log and "FATAL" not in log, log[-3000:]
    errors = [line for line in log.splitlines() if line.startswith("error:")]
    assert errors == ["error: RuntimeError: injected fault in the control cycle"], log[-2000:]
    last = obs.last_command(which)
    assert zero(last), last
    assert last is not None and last[1] == (["shoulder", "elbow"] if which == "arm" else list(JOINT_NAMES))
    assert any(not zero(c) for c in obs.commands_since(which, 0.0)), "the goal never moved: nothing was tested"
    assert backend.alive()


TRACKING_REASONS = ("path tolerance", "max_saturation_time", "saturated")


def test_noisy_encoders_abort_both_goals_by_tracking_supervision_then_new_goals_succeed(
        ros_context: Any, spin: Any, node_process: Any) -> None:
    """Measured positions off by 0.3 rad (std; the backend's fault injection, as a failing encoder):
    neither joint can follow its trajectory as measured, so both goals abort with the tracking reason,
    ERROR on /diagnostics, and the drivers hold the measured position; with the noise off, new goals
    succeed."""
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    backend = start_backend(node_process, "lockstep")
    arm, hand = drivers(node_process, "lockstep")          # lockstep: the drivers' default tolerances
    obs = Observer(ros_context)
    params = AsyncParameterClient(obs, "/sim_backend")
    spin(obs)
    up(obs, [backend, arm, hand])
    assert params.wait_for_services(timeout_sec=60.0)
    t_goals = time.monotonic()
    # the noise comes mid-motion however far this observer lags (seen with two CPU burners: a 4 s reach
    # had ended, successfully, before the noise was set)
    reach, grasp = send_both(obs, TARGET_CMC, HAND_CLOSE, duration=FAULTED_MOTION_S)
    assert wait_for(lambda: moving(obs, t_goals), 60.0), not_moving(obs, t_goals, backend, arm, hand)
    t_fault = time.monotonic()
    res = wait_future(params.set_parameters([Parameter("fault_noise_position_std", value=0.3)]), 30.0).results[0]
    assert res.successful, res.reason
    for h, which in ((reach, "arm"), (grasp, "hand")):
        r = wait_future(h.get_result_async(), 120.0)
        assert r.status == ABORTED and any(k in r.result.message for k in TRACKING_REASONS), (which, r.result.message)
        assert_error(obs, which, t_fault, "tracking supervision")
    # the safe state: holding (bounded, finite torques), not zero torque and not the trajectory
    t_hold = time.monotonic()
    assert wait_for(lambda: all(len(obs.commands_since(w, t_hold)) > 20 for w in DRIVERS), 60.0)
    limits = {"arm": ARM.dynamics.torque_limits, "hand": None}
    for which in DRIVERS:
        for c in obs.commands_since(which, t_hold):
            assert all(math.isfinite(e) for e in c[2]), c
            if limits[which] is not None:
                assert all(abs(e) <= lim + 1e-9 for e, lim in zip(c[2], limits[which], strict=True)), c
    res = wait_future(params.set_parameters([Parameter("fault_noise_position_std", value=0.0)]), 30.0).results[0]
    assert res.successful, res.reason
    # every finger named: a joint a goal leaves out keeps its hold target, here a noisy sample (seen, with a
    # goal naming four joints: middle_pip, left out, ended 1.1 deg short, ring and little stopped on contact)
    hand_open = ([f"{f}_{j}" for f in ("index", "middle", "ring", "little") for j in ("mcp", "pip", "dip")],
                 [math.radians(10.0)] * 12)
    reach, grasp = send_both(obs, START_CMC, hand_open)
    for h in (reach, grasp):
        r = wait_future(h.get_result_async(), 120.0)
        assert r.status == 4, r.result.message

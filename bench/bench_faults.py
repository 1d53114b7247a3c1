"""Benchmark: how fast both drivers reach zero torque and an ERROR diagnostic after a fault.

Per clock mode (``lockstep``: backend lockstep, drivers on each state and sim time; ``realtime``:
backend on the wall clock, drivers on timers and its ``/clock``; ``wall``: drivers on wall-clock
timers, the hardware setting) and per fault, a fresh set of processes on loopback in a ROS domain
of its own (the backend and both drivers, as their console scripts) runs a reach and a grasp; mid
motion the fault is injected and this observer measures, per driver, the wall time from the fault
to the first all-zero command and to the first ERROR on ``/diagnostics`` (the times the drivers
published them: the DDS samples' source timestamps, on this machine's clock), and whether any non-zero command came after that zero torque before the
driver recovered (``violations``).

Faults: ``killed`` (SIGKILL to the backend), ``frozen`` (SIGSTOP to the backend, then SIGCONT:
2 s on a timer; in lockstep 2 x ``lockstep_state_timeout`` + 0.5 s, see below), ``future`` (five
states stamped 10 s ahead, on both state topics), ``nan`` (one state of NaN positions), ``sigint``
(SIGINT to both drivers: their last command); the forged states are sent while the backend is
held (SIGSTOP) for 60 ms, see ``FORGE_HOLD_S``; ``commander`` (a second commander: a node of its
own DDS participant publishes torques on both command topics until 3 s after the backend reported
it, then leaves; the backend's
arbitration must apply zero torque to both devices and report an ERROR naming both nodes). For
``commander`` the times are those of the backend: its first state whose applied torque
(``effort``) is zero and its first ERROR naming both nodes, each from the start of the conflict
(the backend's first ERROR on the topic, published as it matches the intruder's publisher and
clears the commands). The discovery of the new participant before it (shown in the message
column, with the time the intruder's writer saw the backend's reader, which DDS reports later
than the backend sees it) is no delay of the reaction: until then DDS delivers none of the
intruder's commands, and the backend checks the publisher count at every command, so that none
can be applied (the ``violations`` count any state with the intruder's torque); violations are states with a non-zero torque after that
until the intruder left, or with the intruder's torque at any time; recovered = the driver's
torque applied again after it left.

Target: <= 2 x the applicable timeout (the watchdog's: ``state_timeout``, lockstep
``lockstep_state_timeout``; for malformed states, exits and the second commander, which need no
timeout, the same bound is shown) in every cell, and no violation. A freeze shorter than the
watchdog's reaction (lockstep: 1.8-2.1 s, the timeout plus one or two of its ``watchdog_checks``)
is not a silence the watchdog must catch (in lockstep the backend stops sim time with it: nothing
is applied meanwhile); the lockstep freeze therefore lasts longer than the target, so that the
cell measures a reaction.
Run: ``.venv/bin/python bench/bench_faults.py [--quick] [--modes M ...] [--faults F ...] [--logs DIR]``.
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import signal
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "test"))   # the tests' process rig (support.driver_rig)

FAULTS = ("killed", "frozen", "future", "nan", "sigint", "commander")
MODES = ("lockstep", "realtime", "wall")
FREEZE_S = 2.0
OBSERVE_S = 3.0
DISCOVERY_S = 30.0          # bound on the wait for the backend to see the second commander
RECOVERY_S = 30.0           # bound on the wait for a recovery after the second commander left
INTRUDER_TORQUE = {"arm": 3.0, "hand": 0.5}   # N m on every joint, within the actuators' limits
ERROR = 2
MOTION_S = 4.0              # s: the goals' duration (the fault lands within their first second)
MOTION_ATTEMPTS = 5         # goals sent at most this often before a cell gives up
MOTION_WAIT_S = 15.0        # wall s to wait for both drivers to move after sending the goals
FORGE_HOLD_S = 0.06         # wall s the backend is held (SIGSTOP) around a forgery: < state_timeout
REASONS = {"killed": ("no joint state", "stale"), "frozen": ("no joint state", "stale"), "future": ("stamp",),
           "nan": ("not finite",), "sigint": ("shutting down",)}
"""Words of the ERROR each fault must cause (not, e.g., a tracking abort of a loaded machine before it)."""
LOOSE = {"arm": ["max_saturation_time:=10.0", "path_tolerance:=0.5"],
         "hand": ["max_saturation_time:=10.0", "path_tolerance:=3.14"]}
"""Timer modes: the drivers' tracking tolerances wide (their watchdog as configured): on a loaded
machine a real-time loop lags, and a tracking abort before the fault is not what is measured."""


def freeze_s(mode: str, limits: dict[str, float]) -> float:
    """How long the backend is frozen: 2 s, in lockstep longer than the watchdog's target (see above)."""
    return max(FREEZE_S, 2.0 * limits["lockstep_state_timeout"] + 0.5) if mode == "lockstep" else FREEZE_S


class _Proc:
    """Minimal stand-in for the tests' ``node_process`` fixture (start, output, stop)."""

    def __init__(self, logdir: Path, env: dict[str, str]) -> None:
        self.logdir, self.env, self.procs = logdir, env, []

    def __call__(self, *cmd: str) -> Any:
        from support.processes import NodeProcess

        argv = list(cmd)
        exe = Path(sys.executable).parent / argv[0]
        if exe.exists():
            argv[0] = str(exe)
        p = NodeProcess(argv, self.env, self.logdir / f"proc{len(self.procs)}.log")
        self.procs.append(p)
        return p

    def stop_all(self) -> None:
        for p in self.procs:
            p.stop()


def run_cell(mode: str, fault: str, logdir: Path, env: dict[str, str], limits: dict[str, float]) -> dict[str, Any]:
    import rclpy
    from grasp_common.arm_model import load_arm
    from grasp_common.hand_model import JOINT_NAMES
    from grasp_common.ros import STATE_QOS, ns_to_stamp
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import JointState
    from support.driver_rig import DRIVERS, Observer, grasp_goal, reach_goal, start_backend, start_driver

    arm_model = load_arm()
    ctx = Context()
    rclpy.init(context=ctx)
    # the second commander's cell counts the readers of its commands: this observer takes none
    obs = Observer(ctx, backend=fault == "commander", commands=fault != "commander")
    forge_pub = {"arm": obs.create_publisher(JointState, "/manus/joint_states", STATE_QOS),
                 "hand": obs.create_publisher(JointState, "/dlr_hand/joint_states", STATE_QOS)}
    last_stamp = obs.last_stamp
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(obs)

    intruder: dict[str, Any] = {}    # the second commander: its context, node, publishers

    def spin_until(pred: Any, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if pred():
                return True
            executor.spin_once(timeout_sec=0.005)
            if intruder.get("pubs"):
                intrude()
        return bool(pred())

    def intrude() -> None:
        for which, pub in intruder["pubs"].items():
            if which not in intruder["matched"] and pub.get_subscription_count() >= 1:   # the backend's reader
                intruder["matched"][which] = time.time_ns()
            names = ["shoulder", "elbow"] if which == "arm" else list(JOINT_NAMES)
            msg = JointState(name=names, effort=[INTRUDER_TORQUE[which]] * len(names))
            msg.header.stamp = ns_to_stamp(last_stamp[which])     # as fresh as the driver's own
            pub.publish(msg)

    procs = _Proc(logdir, env)
    out: dict[str, Any] = {}
    try:
        backend = start_backend(procs, mode)
        drivers = {w: start_driver(procs, w, mode, None if mode == "lockstep" else LOOSE[w]) for w in DRIVERS}
        def ready() -> bool:   # both servers up, and both drivers on states (a finite state age, no ERROR)
            with obs.lock:
                diags = [obs.diagnostics[w][-1] if obs.diagnostics[w] else None for w in DRIVERS]
                ages = [obs.latest_values.get(w, {}).get("state_age_wall_s", "inf") for w in DRIVERS]
            return obs.reach.server_is_ready() and obs.grasp.server_is_ready() and \
                all(d is not None and d[1] < ERROR for d in diags) and all(math.isfinite(float(a)) for a in ages)
        if not spin_until(ready, 60.0):
            raise RuntimeError(f"{mode}/{fault}: the drivers did not come up")
        def moving() -> bool:   # both drivers' latest commands (or the torques the backend applied) non-zero
            with obs.lock:
                latest = [(obs.states if fault == "commander" else obs.commands)[w][-1:] for w in DRIVERS]
            return all(c and any(e != 0.0 for e in c[0][2]) for c in latest)
        # the goals, again if a loaded machine aborted them before they moved (a stalled real-time
        # backend trips the 0.2 s watchdog now and then): the fault must land mid-motion
        def send_goals(ee: list[float], hand_deg: tuple[float, ...]) -> None:   # a reach and a grasp
            obs.reach.send_goal_async(reach_goal(arm_model.ee_to_cmc(ee), duration=MOTION_S))
            obs.grasp.send_goal_async(grasp_goal(["index_mcp", "index_pip", "index_dip", "middle_mcp"],
                                                 [math.radians(v) for v in hand_deg], duration=MOTION_S))
        for _attempt in range(MOTION_ATTEMPTS):
            send_goals([-0.1, -0.1], (50, 40, 40, 45))
            if spin_until(moving, MOTION_WAIT_S):
                break
        else:
            raise RuntimeError(f"{mode}/{fault}: no motion")
        if fault in ("future", "nan") and not spin_until(
                lambda: all(pub.get_subscription_count() >= 1 for pub in forge_pub.values()), 60.0):
            raise RuntimeError(f"{mode}/{fault}: the drivers never matched the forged states' publishers")
        spin_until(lambda: False, 0.3)
        t_mono = time.monotonic()
        t0 = time.time_ns()          # the drivers' publication times are on this clock (DDS source_timestamp)
        end_of_fault = t0
        if fault == "killed":
            os.killpg(backend.proc.pid, signal.SIGKILL)
        elif fault == "frozen":
            os.killpg(backend.proc.pid, signal.SIGSTOP)
            spin_until(lambda: False, freeze_s(mode, limits))
            end_of_fault = time.time_ns()   # before SIGCONT: the driver may recover before killpg returns
            os.killpg(backend.proc.pid, signal.SIGCONT)
        elif fault in ("future", "nan"):
            # The backend held for FORGE_HOLD_S around the forgery: else on a loaded machine a lagging
            # driver's reader (KEEP_LAST 10, "the newest state") may drop the forged states unseen
            # under newer genuine ones (never used: nothing to react to, nothing measured).
            os.killpg(backend.proc.pid, signal.SIGSTOP)
            spin_until(lambda: False, FORGE_HOLD_S / 2)
            t_mono, t0 = time.monotonic(), time.time_ns()
            for which, pub in forge_pub.items():
                names = ["shoulder", "elbow"] if which == "arm" else list(JOINT_NAMES)
                n = len(names)
                for k in range(5 if fault == "future" else 1):
                    if fault == "future":   # 10 s ahead of the drivers' clock (wall, or the backend's sim time)
                        stamp = (time.time_ns() if mode == "wall" else last_stamp[which]) + 10_000_000_000 + k * 2_000_000
                        pos = [0.3] * n
                    else:
                        stamp, pos = last_stamp[which] + 1, [math.nan] * n
                    msg = JointState(name=names, position=pos, velocity=[0.0] * n)
                    msg.header.stamp = ns_to_stamp(stamp)
                    pub.publish(msg)
            spin_until(lambda: False, FORGE_HOLD_S / 2)
            end_of_fault = time.time_ns()
            os.killpg(backend.proc.pid, signal.SIGCONT)
        elif fault == "sigint":
            for p in drivers.values():
                os.killpg(p.proc.pid, signal.SIGINT)
        elif fault == "commander":   # a participant of its own, as another process would be
            from grasp_common.ros import COMMAND_QOS
            from rclpy.node import Node

            intruder["ctx"] = Context()
            rclpy.init(context=intruder["ctx"])
            intruder["node"] = Node("intruder", context=intruder["ctx"])
            pubs = {w: intruder["node"].create_publisher(JointState, DRIVERS[w][1], COMMAND_QOS) for w in DRIVERS}
            t_mono, t0 = time.monotonic(), time.time_ns()   # the fault: its first commands, sent now
            intruder["pubs"], intruder["matched"] = pubs, {}

            def seen() -> bool:   # the backend reported the conflict on both topics
                with obs.lock:
                    return all(any(d[1] == ERROR and DRIVERS[w][1] in d[2] for d in obs.backend_diagnostics
                                   if d[0] >= t_mono) for w in DRIVERS)
            spin_until(seen, DISCOVERY_S)       # the discovery of a new participant: 0.5-2.7 s seen here
            spin_until(lambda: False, OBSERVE_S)
            for pub in intruder.pop("pubs").values():
                intruder["node"].destroy_publisher(pub)
            end_of_fault = time.time_ns()
            t_left = time.monotonic()
            # new goals: a driver whose goal ended meanwhile holds at rest, at exactly zero torque, which
            # would tell nothing of its commands being applied again
            send_goals([-0.1, 0.0], (10, 10, 10, 10))
            def applied_again() -> bool:   # each device's latest state, 0.5 s after, with a torque
                with obs.lock:
                    last = [obs.states[w][-1] if obs.states[w] else None for w in DRIVERS]
                return all(c is not None and c[0] > t_left + 0.5 and any(e != 0.0 for e in c[2]) for c in last)
            spin_until(applied_again, RECOVERY_S)
        # observe OBSERVE_S of the drivers' output: until this observer has taken what they published
        # until then (it may lag on a loaded machine), or they exited
        def caught_up() -> bool:
            return all(not p.alive() or (obs.last_command(w) or (0, [], [], 0))[3] >= t0 + OBSERVE_S * 1e9
                       for w, p in drivers.items())
        spin_until(lambda: time.monotonic() > t_mono + OBSERVE_S and caught_up(), OBSERVE_S + 60.0)
        spin_until(lambda: False, 0.5)
        if fault == "commander":
            out.update(_commander_results(obs, mode, t_mono, t0, intruder["matched"], end_of_fault, limits))
            return out
        for which in DRIVERS:
            cmds = sorted(obs.commands_since(which, t_mono), key=lambda c: c[3])      # in publication order
            diags = sorted(obs.diagnostics_since(which, t_mono), key=lambda d: d[3])
            cmds = [c for c in cmds if c[3] >= t0]
            diags = [d for d in diags if d[3] >= t0]
            zero_i = next((i for i, c in enumerate(cmds) if c[2] and all(e == 0.0 for e in c[2])), None)
            t_zero = (cmds[zero_i][3] - t0) / 1e9 if zero_i is not None else math.nan
            reason = [d for d in diags if d[1] == ERROR and any(k in d[2] for k in REASONS[fault])]
            t_err = (reason[0][3] - t0) / 1e9 if reason else math.nan
            # recovery: the driver's first diagnostic below ERROR after the fault ended (its recovery
            # announcement, published before its first command after the recovery; OK, or WARN when
            # the cycles since its previous diagnostic saturated; none after killed and sigint)
            t_zero_ns = cmds[zero_i][3] if zero_i is not None else 0
            t_ok = next((d[3] for d in diags if d[1] < ERROR and d[3] >= max(end_of_fault, t_zero_ns)), math.inf)
            violations = 0 if zero_i is None else sum(
                1 for c in cmds[zero_i:] if c[3] < t_ok and any(e != 0.0 for e in c[2]))
            timeout = limits["lockstep_state_timeout" if mode == "lockstep" else "state_timeout"]
            bad = [c[3] for c in cmds[zero_i:] if c[3] < t_ok and any(e != 0.0 for e in c[2])] if zero_i is not None else []
            trace = [f"  {which} diag {(d[3] - t0) / 1e9:+.3f} s level {d[1]}: {d[2][:100]}" for d in diags] + \
                ([f"  {which} non-zero after the zero: {len(bad)} from {(bad[0] - t0) / 1e9:+.3f} to "
                  f"{(bad[-1] - t0) / 1e9:+.3f} s; end of fault {(end_of_fault - t0) / 1e9:+.3f} s"] if bad else [])
            out[which] = {"zero": t_zero, "error": t_err, "violations": violations, "timeout": timeout,
                          "recovered": math.isfinite(t_ok), "trace": trace,
                          "message": reason[0][2] if reason else next((d[2] for d in diags if d[1] == ERROR), "")}
    finally:
        executor.shutdown()
        obs.destroy_node()
        rclpy.try_shutdown(context=ctx)
        if "node" in intruder:
            intruder["node"].destroy_node()
            rclpy.try_shutdown(context=intruder["ctx"])
        procs.stop_all()
    return out


def _commander_results(obs: Any, mode: str, t_mono: float, t0: int, matched: dict[str, int], t_left: int,
                       limits: dict[str, float]) -> dict[str, Any]:
    """Per device, the backend's reaction to the second commander (see the module docstring): times
    from the conflict's start, the backend's first ERROR on the topic."""
    from support.driver_rig import DRIVERS

    timeout = limits["lockstep_state_timeout" if mode == "lockstep" else "state_timeout"]
    with obs.lock:
        diags = sorted((d for d in obs.backend_diagnostics if d[0] >= t_mono and d[3] >= t0), key=lambda d: d[3])
        states = {w: sorted((c for c in obs.states[w] if c[0] >= t_mono and c[3] >= t0), key=lambda c: c[3])
                  for w in DRIVERS}
    out: dict[str, Any] = {}
    for which, (_, topic, node) in DRIVERS.items():
        seq = states[which]
        t_match = matched.get(which)
        if t_match is None:
            raise RuntimeError(f"{mode}/commander: the intruder's {which} publisher never matched the backend")
        # the conflict begins with the backend's first ERROR on the topic (published as it clears the
        # commands); zero torque is the first state at zero after it (a stale command before it may
        # give zero torque too: the backend's command watchdog, not the arbitration)
        errors = [d for d in diags if d[1] == ERROR and topic in d[2]]
        named = [d for d in errors if f"/{node}" in d[2] and "/intruder" in d[2]]
        t_conflict = errors[0][3] if errors else math.inf
        zero_i = next((i for i, c in enumerate(seq) if c[3] >= t_conflict and c[2] and all(e == 0.0 for e in c[2])),
                      None)
        t_zero = (seq[zero_i][3] - t_conflict) / 1e9 if zero_i is not None else math.nan
        t_err = (named[0][3] - t_conflict) / 1e9 if named else math.nan
        text = next((part for part in (named or errors)[0][2].split("; ") if topic in part), "") if errors else ""
        # the names arrive with the intruder's ros_discovery_info, which its participant can send only once
        # it has discovered the backend: about when its command writer matched (then its commands can
        # arrive too); shown against that moment as well
        named_after = (f"; named {(named[0][3] - t_match) / 1e9:+.3f} s from its writer's match" if named else "")
        message = (f"(seen {(t_conflict - t0) / 1e9:.3f} s after its first command, its publisher matched "
                   f"{(t_match - t0) / 1e9:.3f} s{named_after}) {text}")
        intruder_applied = sum(1 for c in seq if c[2] and all(e == INTRUDER_TORQUE[which] for e in c[2]))
        violations = intruder_applied + (0 if zero_i is None else sum(
            1 for c in seq[zero_i:] if c[3] < t_left and any(e != 0.0 for e in c[2])))
        recovered = any(any(e != 0.0 for e in c[2]) for c in seq if c[3] > t_left) and \
            any(d[1] < ERROR for d in diags if d[3] > t_left)
        out[which] = {"zero": t_zero, "error": t_err, "violations": violations,
                      "timeout": timeout, "recovered": recovered, "message": message}
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else "")
    parser.add_argument("--quick", action="store_true", help="one clock mode (wall) and the lockstep watchdog")
    parser.add_argument("--modes", nargs="*", default=None, choices=MODES)
    parser.add_argument("--faults", nargs="*", default=None, choices=FAULTS)
    parser.add_argument("--logs", type=Path, default=None,
                        help="keep the processes' logs in this folder (one subfolder per cell)")
    parser.add_argument("--trace", action="store_true",
                        help="print each cell's diagnostics after the fault and its violating commands")
    args = parser.parse_args(argv)
    from grasp_common.config import node_parameters
    from grasp_common.isolation import isolate

    env = dict(os.environ)
    isolate(env)
    os.environ.update({k: env[k] for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE") if k in env})
    env["PYTHONUNBUFFERED"] = "1"
    limits = {k: float(node_parameters("manus_driver.yaml", "manus_driver")[k])
              for k in ("state_timeout", "lockstep_state_timeout")}
    hand = node_parameters("dlr_hand_driver.yaml", "dlr_hand_driver")
    assert all(float(hand[k]) == limits[k] for k in limits), "the drivers' timeouts differ"
    cells = [(m, f) for m in (args.modes or (("wall",) if args.quick else MODES))
             for f in (args.faults or FAULTS)]
    if args.quick and not args.modes and not args.faults:
        cells.append(("lockstep", "killed"))
    load = os.getloadavg()
    print(f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}; {len(cells)} cells, a fresh rig each",
          flush=True)
    rows = []
    failures = 0
    with tempfile.TemporaryDirectory(prefix="bench_faults_") as tmp:
        for k, (mode, fault) in enumerate(cells):
            print(f"[{k + 1}/{len(cells)}] {mode} / {fault} ...", flush=True)
            celldir = Path(tmp) / f"{mode}_{fault}"
            celldir.mkdir()
            try:
                res = run_cell(mode, fault, celldir, env, limits)
            except RuntimeError as exc:
                print(f"  failed: {exc}", flush=True)
                failures += 1
                continue
            finally:
                if args.logs is not None:
                    shutil.copytree(celldir, args.logs / celldir.name, dirs_exist_ok=True)
            if args.trace:
                print("\n".join(line for w in ("arm", "hand") for line in res[w].get("trace", [])), flush=True)
            label = f"frozen {freeze_s(mode, limits):g} s" if fault == "frozen" else fault
            for which in ("arm", "hand"):
                r = res[which]
                bound = 2.0 * r["timeout"]
                ok = (r["zero"] <= bound and (fault == "sigint" or r["error"] <= bound) and r["violations"] == 0
                      and (fault != "commander" or r["recovered"]))
                failures += not ok
                rows.append((mode, label, which, r["zero"], r["error"], bound, r["violations"], ok, r["message"]))
    print("\n| mode | fault | driver | to zero torque (s) | to ERROR (s) | target (s) | violations | ok | first ERROR |")
    print("|---|---|---|---|---|---|---|---|---|")
    for mode, fault, which, tz, te, bound, v, ok, msg in rows:
        print(f"| {mode} | {fault} | {which} | {tz:.3f} | {te:.3f} | <= {bound:.2f} | {v} | {'yes' if ok else 'NO'} "
              f"| {msg[:110]} |")
    print("\nTimes are from the fault to the publication of the message (DDS source timestamps): the drivers' "
          "zero command and ERROR; for the second commander, from the backend's first ERROR on the topic (the "
          "conflict's start), its first state with zero applied torque and its ERROR naming both nodes (ok also "
          "needs the driver's torque applied again after the "
          "intruder left). SIGINT: the driver's last command is the zero torque; its ERROR is its shutdown "
          "diagnostic.")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())

"""Benchmark: how fast both drivers reach zero torque and an ERROR diagnostic after a fault.

Per clock mode (``lockstep``: backend lockstep, drivers on each state and sim time; ``realtime``:
backend on the wall clock, drivers on timers and its ``/clock``; ``wall``: drivers on wall-clock
timers, the hardware setting) and per fault, a fresh set of processes on loopback in a ROS domain
of its own (the backend and both drivers, as their console scripts) runs a reach and a grasp; mid
motion the fault is injected and this observer measures, per driver, the wall time from the fault
to the first all-zero command and to the first ERROR on ``/diagnostics`` (the times the drivers
published them: the DDS samples' source timestamps, on this machine's clock), and whether any non-zero command came after that zero torque before the
driver recovered (``violations``).

Faults: ``killed`` (SIGKILL to the backend), ``frozen`` (SIGSTOP to the backend for 2 s, then
SIGCONT), ``future`` (five states stamped 10 s ahead, on both state topics), ``nan`` (one state of
NaN positions), ``sigint`` (SIGINT to both drivers: their last command). The second commander is
the backend's command arbitration (issue 14b), not the drivers': it is not measured here.

Target: <= 2 x the applicable timeout (the watchdog's: ``state_timeout``, lockstep
``lockstep_state_timeout``; for malformed states and exits, which need no timeout, the same bound
is shown) in every cell, and no violation.
Run: ``.venv/bin/python bench/bench_faults.py [--quick] [--modes M ...] [--faults F ...]``.
"""

from __future__ import annotations

import argparse
import math
import os
import signal
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "test"))   # the tests' process rig (support.driver_rig)

FAULTS = ("killed", "frozen", "future", "nan", "sigint")
MODES = ("lockstep", "realtime", "wall")
FREEZE_S = 2.0
OBSERVE_S = 3.0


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
    obs = Observer(ctx)
    forge_pub = {"arm": obs.create_publisher(JointState, "/manus/joint_states", STATE_QOS),
                 "hand": obs.create_publisher(JointState, "/dlr_hand/joint_states", STATE_QOS)}
    last_stamp = obs.last_stamp
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(obs)

    def spin_until(pred: Any, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if pred():
                return True
            executor.spin_once(timeout_sec=0.005)
        return bool(pred())

    procs = _Proc(logdir, env)
    out: dict[str, Any] = {}
    try:
        backend = start_backend(procs, mode)
        drivers = {w: start_driver(procs, w, mode) for w in DRIVERS}
        if not spin_until(lambda: obs.reach.server_is_ready() and obs.grasp.server_is_ready()
                          and all(obs.last_command(w) for w in DRIVERS), 60.0):
            raise RuntimeError(f"{mode}/{fault}: the drivers did not come up")
        obs.reach.send_goal_async(reach_goal(arm_model.ee_to_cmc([-0.1, -0.1])))
        obs.grasp.send_goal_async(grasp_goal(["index_mcp", "index_pip", "index_dip", "middle_mcp"],
                                             [math.radians(v) for v in (50, 40, 40, 45)]))
        if not spin_until(lambda: all(any(e != 0.0 for e in (obs.last_command(w) or (0, [], []))[2])
                                      for w in DRIVERS), 60.0):
            raise RuntimeError(f"{mode}/{fault}: no motion")
        spin_until(lambda: False, 0.3)
        t_mono = time.monotonic()
        t0 = time.time_ns()          # the drivers' publication times are on this clock (DDS source_timestamp)
        end_of_fault = t0
        if fault == "killed":
            os.killpg(backend.proc.pid, signal.SIGKILL)
        elif fault == "frozen":
            os.killpg(backend.proc.pid, signal.SIGSTOP)
            spin_until(lambda: False, FREEZE_S)
            os.killpg(backend.proc.pid, signal.SIGCONT)
            end_of_fault = time.time_ns()
        elif fault in ("future", "nan"):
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
        elif fault == "sigint":
            for p in drivers.values():
                os.killpg(p.proc.pid, signal.SIGINT)
        # observe OBSERVE_S of the drivers' output: until this observer has taken what they published
        # until then (it may lag on a loaded machine), or they exited
        def caught_up() -> bool:
            return all(not p.alive() or (obs.last_command(w) or (0, [], [], 0))[3] >= t0 + OBSERVE_S * 1e9
                       for w, p in drivers.items())
        spin_until(lambda: time.monotonic() > t_mono + OBSERVE_S and caught_up(), OBSERVE_S + 60.0)
        spin_until(lambda: False, 0.5)
        for which in DRIVERS:
            cmds = sorted(obs.commands_since(which, t_mono), key=lambda c: c[3])      # in publication order
            diags = sorted(obs.diagnostics_since(which, t_mono), key=lambda d: d[3])
            cmds = [c for c in cmds if c[3] >= t0]
            diags = [d for d in diags if d[3] >= t0]
            zero_i = next((i for i, c in enumerate(cmds) if c[2] and all(e == 0.0 for e in c[2])), None)
            t_zero = (cmds[zero_i][3] - t0) / 1e9 if zero_i is not None else math.nan
            t_err = next(((d[3] - t0) / 1e9 for d in diags if d[1] == 2), math.nan)
            # recovery: the driver's first OK diagnostic after the fault ended (published before its
            # first command after the recovery; none after killed and sigint)
            t_zero_ns = cmds[zero_i][3] if zero_i is not None else 0
            t_ok = next((d[3] for d in diags if d[1] == 0 and d[3] >= max(end_of_fault, t_zero_ns)), math.inf)
            violations = 0 if zero_i is None else sum(
                1 for c in cmds[zero_i:] if c[3] < t_ok and any(e != 0.0 for e in c[2]))
            timeout = limits["lockstep_state_timeout" if mode == "lockstep" else "state_timeout"]
            out[which] = {"zero": t_zero, "error": t_err, "violations": violations, "timeout": timeout,
                          "recovered": math.isfinite(t_ok),
                          "message": next((d[2] for d in diags if d[1] == 2), "")}
    finally:
        executor.shutdown()
        obs.destroy_node()
        rclpy.try_shutdown(context=ctx)
        procs.stop_all()
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else "")
    parser.add_argument("--quick", action="store_true", help="one clock mode (wall) and the lockstep watchdog")
    parser.add_argument("--modes", nargs="*", default=None, choices=MODES)
    parser.add_argument("--faults", nargs="*", default=None, choices=FAULTS)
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
            try:
                res = run_cell(mode, fault, Path(tmp), env, limits)
            except RuntimeError as exc:
                print(f"  failed: {exc}", flush=True)
                failures += 1
                continue
            for which in ("arm", "hand"):
                r = res[which]
                bound = 2.0 * r["timeout"]
                ok = (r["zero"] <= bound and (fault == "sigint" or r["error"] <= bound) and r["violations"] == 0)
                failures += not ok
                rows.append((mode, fault, which, r["zero"], r["error"], bound, r["violations"], ok, r["message"]))
    print("\n| mode | fault | driver | to zero torque (s) | to ERROR (s) | target (s) | violations | ok | first ERROR |")
    print("|---|---|---|---|---|---|---|---|---|")
    for mode, fault, which, tz, te, bound, v, ok, msg in rows:
        print(f"| {mode} | {fault} | {which} | {tz:.3f} | {te:.3f} | <= {bound:.2f} | {v} | {'yes' if ok else 'NO'} "
              f"| {msg[:70]} |")
    print("\nTimes are from the fault to the drivers' publication of the message (DDS source timestamps). "
          "SIGINT: the driver's last command is the zero torque; its ERROR is its shutdown diagnostic. "
          "The second commander is the backend's arbitration (not measured here).")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())

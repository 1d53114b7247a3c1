"""Benchmark: the manus driver's control loop in real-time mode against the backend in another process.

Three processes on loopback, in a ROS domain of their own: the simulation backend
(``clock_mode: realtime``, arm states at 500 Hz), the driver (``trigger: timer``, 500 Hz on the
wall clock as on the hardware; also on the backend's ``/clock``, and ``trigger: state``) and this observer, which sends the paper's reach back and forth
while it measures

- the commands' arrival rate and inter-arrival periods at the observer (includes DDS delivery:
  an upper bound on the loop's own jitter),
- the driver's own timer periods (steady clock, from its ``/diagnostics``),
- the CPU share of the driver process (and of the backend) from ``/proc``,
- the reach results (final and maximum tracking error) in real time.

Target (issue 6): >= 99 % of 500 Hz, p99 period error under 1 ms.
Run: ``.venv/bin/python bench/bench_manus_driver.py [--quick] [--mode M] [--seconds S] [--domain N]``.
The machine's own scheduling jitter (a plain 500 Hz sleep loop) is measured before each run:
compare against it, the 2 cores are shared.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from grasp_common.isolation import loopback, reserve_domain
from grasp_common.processes import stop_process
from loop_figures import own_clock_rows

RATE_HZ = 500.0
MODES = {   # bench name: (driver trigger, use_sim_time)
    "timer": ("timer", False),          # the hardware setting: wall-clock timer
    "timer_sim": ("timer", True),       # the suite's real-time simulation mode: timer on the backend's /clock
    "state": ("state", False),          # one cycle per state
}


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process (s), from /proc."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def start(cmd: list[str], env: dict[str, str], log: Path) -> subprocess.Popen[bytes]:
    exe = Path(sys.executable).parent / cmd[0]
    argv = [str(exe) if exe.exists() else cmd[0], *cmd[1:]]
    return subprocess.Popen(argv, env=env, stdout=open(log, "wb"), stderr=subprocess.STDOUT, start_new_session=True)




def percentiles(x: np.ndarray) -> tuple[float, float, float]:
    if x.size == 0:
        return (float("nan"),) * 3
    return float(np.percentile(x, 50)), float(np.percentile(x, 99)), float(np.max(x))


def baseline(seconds: float) -> np.ndarray:
    """Periods (ms) of a plain 500 Hz sleep loop: the machine's own scheduling jitter, for comparison."""
    stamps = []
    nxt = time.perf_counter()
    end = nxt + seconds
    while nxt < end:
        nxt += 1.0 / RATE_HZ
        delay = nxt - time.perf_counter()
        if delay > 0:
            time.sleep(delay)
        stamps.append(time.perf_counter())
    return np.diff(stamps) * 1e3


def measure(seconds: float, driver_pid: int, backend_pid: int) -> dict[str, Any]:
    """Observe the running driver for ``seconds`` while reaching back and forth; return the figures."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from grasp_common.arm_model import load_arm
    from grasp_common.ros import COMMAND_QOS, ThreadSafeActionClient
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from sensor_msgs.msg import JointState

    from grasp_interfaces.action import Reach

    arm = load_arm()
    ctx = Context()
    rclpy.init(context=ctx)
    node = Node("bench_manus_observer", context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    arrivals: list[int] = []
    efforts: list[list[float]] = []
    diags: list[dict[str, str]] = []
    recording = [False]

    def on_command(msg: JointState) -> None:
        if recording[0]:
            arrivals.append(time.perf_counter_ns())
        else:
            efforts.append(list(msg.effort))

    def on_diag(msg: DiagnosticArray) -> None:
        for st in msg.status:
            if st.name.startswith("manus_driver"):
                d = {kv.key: kv.value for kv in st.values}
                d["level"], d["message"] = str(int.from_bytes(st.level, "little")
                                                if isinstance(st.level, bytes) else st.level), st.message
                d["recording"] = str(recording[0])
                diags.append(d)

    node.create_subscription(JointState, "/manus/joint_commands", on_command, COMMAND_QOS)
    node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 50)
    client = ThreadSafeActionClient(node, Reach, "/manus_driver/reach")

    def spin_until(pred: Any, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if pred():
                return True
            executor.spin_once(timeout_sec=0.01)
        return bool(pred())

    try:
        if not spin_until(lambda: client.server_is_ready() and len(efforts) > 200
                          and diags and diags[-1]["level"] == "0", 30.0):
            raise RuntimeError("the driver did not come up (no commands, action server or OK diagnostics in 30 s)")
        results: list[Any] = []
        targets = [arm.ee_to_cmc([-0.1, -0.1]), arm.ee_to_cmc(arm.start_point)]
        pending: list[Any] = []

        def send(k: int) -> None:
            goal = Reach.Goal()
            goal.target.header.frame_id = "world"
            goal.target.point.x, goal.target.point.y, goal.target.point.z = (float(v) for v in targets[k % 2])
            goal.duration, goal.settle_time = 2.0, 1.0
            fut = client.send_goal_async(goal)
            pending.append(fut)

        cpu0 = {"driver": cpu_seconds(driver_pid), "backend": cpu_seconds(backend_pid)}
        t0 = time.perf_counter()
        recording[0] = True
        send(0)
        k = 0
        result_futs: list[Any] = []
        next_send: float | None = None
        while time.perf_counter() - t0 < seconds:
            executor.spin_once(timeout_sec=0.01)
            if next_send is not None and time.perf_counter() >= next_send:
                next_send = None
                send(k)
            for fut in list(pending):
                if fut.done():
                    pending.remove(fut)
                    result_futs.append(fut.result().get_result_async())
            for rf in list(result_futs):
                if rf.done():
                    result_futs.remove(rf)
                    results.append(rf.result().result)
                    if results[-1].success:
                        k += 1       # back the other way
                        send(k)
                    else:            # refused or aborted: try again from where the arm is, a little later
                        next_send = time.perf_counter() + 0.5
        recording[0] = False
        wall = time.perf_counter() - t0
        cpu1 = {"driver": cpu_seconds(driver_pid), "backend": cpu_seconds(backend_pid)}
        spin_until(lambda: False, 0.8)    # one more diagnostics period
        return {"arrivals": np.asarray(arrivals, dtype=np.int64), "wall": wall,
                "cpu": {k2: (cpu1[k2] - cpu0[k2]) / wall for k2 in cpu0}, "diags": diags, "results": results}
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)


def table(fig: dict[str, Any], base: np.ndarray) -> str:
    arr = fig["arrivals"]
    periods = np.diff(arr) / 1e6
    span = (arr[-1] - arr[0]) / 1e9 if arr.size > 1 else float("nan")
    rate = (arr.size - 1) / span if arr.size > 1 else float("nan")
    err = np.abs(periods - 1e3 / RATE_HZ)
    p50, p99, pmax = percentiles(periods)
    e50, e99, emax = percentiles(err)
    rec = [d for d in fig["diags"] if d.get("recording") == "True" or d is fig["diags"][-1]]
    faults = [d["message"] for d in rec if d["level"] == "2"]
    res = fig["results"]
    ok = [r for r in res if r.success]
    refused = [r for r in res if r.message.startswith("refused")]
    aborted = [r for r in res if not r.success and not r.message.startswith("refused")]
    rows = [
        ("command rate at the observer", f"{rate:.1f} Hz ({100 * rate / RATE_HZ:.2f} % of {RATE_HZ:.0f})",
         ">= 99 %", "yes" if rate >= 0.99 * RATE_HZ else "NO"),
        ("period at the observer p50 / p99 / max", f"{p50:.3f} / {p99:.3f} / {pmax:.3f} ms", "", ""),
        ("period error at the observer p50 / p99 / max", f"{e50:.3f} / {e99:.3f} / {emax:.3f} ms", "p99 < 1 ms",
         "yes" if e99 < 1.0 else "NO"),
        *own_clock_rows(fig["diags"], RATE_HZ),
        ("backend: sim time slipped behind wall time (machine too slow)", f"{fig['slip_ms']:.0f} ms", "0", ""),
        ("CPU share, driver process", f"{100 * fig['cpu']['driver']:.1f} % of one core", "", ""),
        ("CPU share, backend process", f"{100 * fig['cpu']['backend']:.1f} % of one core", "", ""),
        ("reach goals (2 s + 1 s settle): succeeded / aborted / refused",
         f"{len(ok)} / {len(aborted)} / {len(refused)}", "", ""),
        ("reach final error, worst of the succeeded",
         f"{max((r.final_error for r in ok), default=float('nan')) * 1e3:.3f} mm",
         "< 1 mm", ""),
        ("reach max tracking error, worst of the succeeded",
         f"{max((r.max_error for r in ok), default=float('nan')) * 1e3:.3f} mm",
         "< 5 mm", ""),
        ("faults reported on /diagnostics", str(len(faults)), "0", "yes" if not faults else "NO"),
        ("machine baseline: plain 500 Hz sleep loop, period error p50 / p99 / max",
         "{:.3f} / {:.3f} / {:.3f} ms".format(*percentiles(np.abs(base - 1e3 / RATE_HZ))), "", ""),
        ("samples / window", f"{arr.size} commands / {fig['wall']:.1f} s", "", ""),
    ]
    lines = ["| metric | value | target | met |", "|---|---|---|---|"]
    lines += [f"| {a} | {b} | {c} | {d} |" for a, b, c, d in rows]
    return "\n".join(lines)


def run_once(trigger: str, seconds: float, env: dict[str, str], logs: Path) -> dict[str, Any] | None:
    """Start backend and driver (``trigger``), measure, stop them; None (and logs on stderr) on failure."""
    backend = start(["sim_backend_node", "--ros-args", "-p", "clock_mode:=realtime", "-p", "object.present:=false",
                     "-p", "arm_state_rate:=500"], env, logs / f"backend-{trigger}.log")
    mode, sim_time = MODES[trigger]
    driver = start(["manus_driver_node", "--ros-args", "-p", f"trigger:={mode}", "-p", "control_rate:=500.0",
                    "-p", f"use_sim_time:={'true' if sim_time else 'false'}"], env, logs / f"driver-{trigger}.log")
    try:
        fig = measure(seconds, driver.pid, backend.pid)
        slips = re.findall(r"slipped ([0-9.]+) ms", (logs / f"backend-{trigger}.log").read_text(errors="replace"))
        fig["slip_ms"] = float(slips[-1]) if slips else 0.0
        return fig
    except Exception as exc:   # report, with the processes' logs
        print(f"benchmark ({trigger}) failed: {exc}", file=sys.stderr)
        for name in ("backend", "driver"):
            text = (logs / f"{name}-{trigger}.log").read_text(errors="replace")
            print(f"--- {name} log (tail) ---\n{text[-3000:]}", file=sys.stderr)
        return None
    finally:
        stop_process(driver)
        stop_process(backend)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a short window (5 s instead of 20 s), timer trigger only")
    ap.add_argument("--seconds", type=float, default=None, help="measurement window per run (s)")
    ap.add_argument("--mode", choices=(*MODES, "all"), default=None,
                    help="driver mode(s): timer (wall clock, as on the hardware), timer_sim (timer on /clock), "
                         "state (one cycle per state); default: timer with --quick, else all")
    ap.add_argument("--domain", type=int, default=None, help="ROS domain id (default: a free one)")
    ap.add_argument("--executors", default="single,events",
                    help="comma-separated node executors to compare in this run (default: single,events)")
    args = ap.parse_args(argv)
    seconds = args.seconds if args.seconds is not None else (5.0 if args.quick else 20.0)
    mode = args.mode or ("timer" if args.quick else "all")
    triggers = tuple(MODES) if mode == "all" else (mode,)
    domain = reserve_domain(args.domain)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), PYTHONUNBUFFERED="1")
    loopback(env)
    env.setdefault("ROS_LOG_DIR", tempfile.mkdtemp(prefix="grasp-roslog-"))
    os.environ.update({k: env[k] for k in ("ROS_DOMAIN_ID", "ROS_LOG_DIR")})
    loopback()
    logs = Path(tempfile.mkdtemp(prefix="bench-manus-"))
    code = 0
    runs = [(e, t) for e in args.executors.split(",") for t in triggers]
    for executor, trig in runs:
        env["GRASP_EXECUTOR"] = executor      # both nodes' executor (grasp_common.ros.run_node)
        load = os.getloadavg()[0]
        base = baseline(min(seconds, 5.0))
        fig = run_once(trig, seconds, env, logs)
        if fig is None:
            code = 1
            continue
        trigger, sim_time = MODES[trig]
        print(f"## manus driver control loop: real time, backend in another process, trigger {trigger}, "
              f"use_sim_time {str(sim_time).lower()}, nodes on the {executor} executor\n")
        print(f"(domain {domain}; 2-core machine, load average {load:.2f} before the run)\n")
        print(table(fig, base))
        print()
    return code


if __name__ == "__main__":
    raise SystemExit(main())

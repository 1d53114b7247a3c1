"""Benchmark: the hand driver's control loop in real-time mode against the backend in another process.

Three processes on loopback, in a ROS domain of their own: the simulation backend
(``clock_mode: realtime``, hand states at 500 Hz, no object), the driver (``trigger: timer``,
500 Hz on the wall clock, as on the hardware) and this observer, which closes the hand to the
planner's case A angles and opens it again (1.2 s cubic moves) while it measures

- the commands' arrival rate and inter-arrival periods at the observer (includes DDS delivery:
  an upper bound on the loop's own jitter),
- the driver's own loop periods (steady clock, from its ``/diagnostics``, one figure per second),
- the CPU share of the driver process (and of the backend) from ``/proc``,
- the grasp results (success, worst final joint error) in real time.

Target (issue 7): >= 99 % of 500 Hz, p99 period error under 1 ms.
Run: ``.venv/bin/python bench/bench_dlr_hand_driver.py [--quick] [--seconds S] [--domain N]``.
"""

from __future__ import annotations

import argparse
import math
import os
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
CASE_A = ((-0.051, -0.257, 0.0), (0.0, 0.0, 1.0), 0.0224)       # design note: object centre, axis, r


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


def goals() -> tuple[tuple[list[str], list[float]], tuple[list[str], list[float]]]:
    """Close to the planner's case A, and open again (MCP, PIP 5 deg; the thumb stays in opposition)."""
    from grasp_common.hand_model import JOINT_NAMES, LONG_FINGERS, load_hand
    from grasp_planner.planner import plan_grasp

    plan = plan_grasp(load_hand(), *CASE_A)
    close = (list(JOINT_NAMES), plan.joint_positions())
    names = [f"{f}_{k}" for f in LONG_FINGERS for k in ("abd", "mcp", "pip", "dip")]
    open_ = (names, [0.0 if n.endswith("_abd") else math.radians(5.0) for n in names])
    return close, open_


def measure(seconds: float, driver_pid: int, backend_pid: int) -> dict[str, Any]:
    """Observe the running driver for ``seconds`` while closing and opening the hand; return the figures."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from grasp_common.ros import COMMAND_QOS, ThreadSafeActionClient
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from sensor_msgs.msg import JointState

    from grasp_interfaces.action import Grasp

    targets = goals()
    ctx = Context()
    rclpy.init(context=ctx)
    node = Node("bench_hand_observer", context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    arrivals: list[int] = []
    warmup: list[int] = []
    diags: list[dict[str, str]] = []
    recording = [False]

    def on_command(msg: JointState) -> None:
        (arrivals if recording[0] else warmup).append(time.perf_counter_ns())

    def on_diag(msg: DiagnosticArray) -> None:
        for st in msg.status:
            if st.name.startswith("dlr_hand_driver"):
                d = {kv.key: kv.value for kv in st.values}
                level = st.level
                d["level"] = str(int.from_bytes(level, "little") if isinstance(level, bytes) else level)
                d["message"] = st.message
                d["recording"] = str(recording[0])
                diags.append(d)

    node.create_subscription(JointState, "/dlr_hand/joint_commands", on_command, COMMAND_QOS)
    node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 50)
    client = ThreadSafeActionClient(node, Grasp, "/dlr_hand_driver/grasp")

    def spin_until(pred: Any, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if pred():
                return True
            executor.spin_once(timeout_sec=0.01)
        return bool(pred())

    try:
        if not spin_until(lambda: client.server_is_ready() and len(warmup) > 200
                          and diags and diags[-1]["level"] == "0", 30.0):
            raise RuntimeError("the driver did not come up (no commands, action server or OK diagnostics in 30 s)")
        results: list[Any] = []
        pending: list[Any] = []

        def send(k: int) -> None:
            names, pos = targets[k % 2]
            goal = Grasp.Goal()
            goal.target.name, goal.target.position = names, pos
            goal.duration = 1.2
            pending.append(client.send_goal_async(goal))

        cpu0 = {"driver": cpu_seconds(driver_pid), "backend": cpu_seconds(backend_pid)}
        t0 = time.perf_counter()
        recording[0] = True
        send(0)
        k = 0
        result_futs: list[Any] = []
        while time.perf_counter() - t0 < seconds:
            executor.spin_once(timeout_sec=0.01)
            for fut in list(pending):
                if fut.done():
                    pending.remove(fut)
                    result_futs.append(fut.result().get_result_async())
            for rf in list(result_futs):
                if rf.done():
                    result_futs.remove(rf)
                    results.append((rf.result().status, rf.result().result))
                    k += 1
                    send(k)
        recording[0] = False
        wall = time.perf_counter() - t0
        cpu1 = {"driver": cpu_seconds(driver_pid), "backend": cpu_seconds(backend_pid)}
        spin_until(lambda: False, 1.2)    # one more diagnostics period
        return {"arrivals": np.asarray(arrivals, dtype=np.int64), "wall": wall,
                "cpu": {k2: (cpu1[k2] - cpu0[k2]) / wall for k2 in cpu0}, "diags": diags, "results": results}
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)


def table(fig: dict[str, Any]) -> str:
    arr = fig["arrivals"]
    periods = np.diff(arr) / 1e6
    span = (arr[-1] - arr[0]) / 1e9 if arr.size > 1 else float("nan")
    rate = (arr.size - 1) / span if arr.size > 1 else float("nan")
    err = np.abs(periods - 1e3 / RATE_HZ)
    p50, p99, pmax = percentiles(periods)
    e50, e99, emax = percentiles(err)
    # the diagnostics published during the window, plus the first one after it (covers its end)
    diags = fig["diags"]
    after = [i for i, d in enumerate(diags) if d["recording"] == "False"]
    rec = [d for i, d in enumerate(diags) if d["recording"] == "True" or (after and i == after[-1])]
    faults = [d["message"] for d in rec if d["level"] == "2"]
    res = fig["results"]
    ok = [r for _, r in res if r.success]
    worst = max((abs(e) for _, r in res for n, e in zip(r.joint_names, r.final_error, strict=True)
                 if not n.endswith("_dip")), default=math.nan)
    counts: dict[str, int] = {}
    for status, r in res:
        if not r.success:
            key = f"status {status}: {r.message[:90]}"
            counts[key] = counts.get(key, 0) + 1
    failed = [f"{n} x {k}" for k, n in sorted(counts.items(), key=lambda kv: -kv[1])][:4]
    rows = [
        ("command rate at the observer", f"{rate:.1f} Hz ({100 * rate / RATE_HZ:.2f} % of {RATE_HZ:.0f})",
         ">= 99 %", "yes" if rate >= 0.99 * RATE_HZ else "NO"),
        ("period at the observer p50 / p99 / max", f"{p50:.3f} / {p99:.3f} / {pmax:.3f} ms", "", ""),
        ("period error at the observer p50 / p99 / max", f"{e50:.3f} / {e99:.3f} / {emax:.3f} ms", "p99 < 1 ms",
         "yes" if e99 < 1.0 else "NO"),
        *own_clock_rows(diags, RATE_HZ),
        ("CPU share, driver process", f"{100 * fig['cpu']['driver']:.1f} % of one core", "", ""),
        ("CPU share, backend process", f"{100 * fig['cpu']['backend']:.1f} % of one core", "", ""),
        ("grasp goals (1.2 s, close / open) succeeded", f"{len(ok)} / {len(res)}", "all", ""),
        ("final joint error, worst actuated joint", f"{math.degrees(worst):.3f} deg", "< 0.5 deg",
         "yes" if worst < math.radians(0.5) else "NO"),
        ("failed goals' messages", "; ".join(failed) or "-", "", ""),
        ("faults reported on /diagnostics", f"{len(faults)} (first: {faults[0][:90]})" if faults else "0", "0",
         "yes" if not faults else "NO"),
        ("samples / window", f"{arr.size} commands / {fig['wall']:.1f} s", "", ""),
    ]
    lines = ["| metric | value | target | met |", "|---|---|---|---|"]
    lines += [f"| {a} | {b} | {c} | {d} |" for a, b, c, d in rows]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a short window (about 6 s instead of 20 s)")
    ap.add_argument("--seconds", type=float, default=None, help="measurement window (s)")
    ap.add_argument("--domain", type=int, default=None, help="ROS domain id (default: a free one)")
    ap.add_argument("--executors", default="single,events",
                    help="comma-separated node executors to compare in this run (default: single,events)")
    args = ap.parse_args(argv)
    seconds = args.seconds if args.seconds is not None else (6.0 if args.quick else 20.0)
    domain = reserve_domain(args.domain)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), PYTHONUNBUFFERED="1")
    loopback(env)
    env.setdefault("ROS_LOG_DIR", tempfile.mkdtemp(prefix="grasp-roslog-"))
    os.environ.update({k: env[k] for k in ("ROS_DOMAIN_ID", "ROS_LOG_DIR")})
    loopback()
    code = 0
    for executor in args.executors.split(","):
        env["GRASP_EXECUTOR"] = executor      # both nodes' executor (grasp_common.ros.run_node)
        load = os.getloadavg()[0]
        logs = Path(tempfile.mkdtemp(prefix="bench-hand-"))
        backend = start(["sim_backend_node", "--ros-args", "-p", "clock_mode:=realtime", "-p", "object.present:=false",
                         "-p", "hand_state_rate:=500"], env, logs / "backend.log")
        driver = start(["dlr_hand_driver_node", "--ros-args", "-p", "trigger:=timer", "-p", "control_rate:=500.0"],
                       env, logs / "driver.log")
        try:
            fig = measure(seconds, driver.pid, backend.pid)
        except Exception as exc:   # report, with the processes' logs
            print(f"benchmark failed ({executor}): {exc}", file=sys.stderr)
            for name in ("backend", "driver"):
                print(f"--- {name} log (tail) ---\n{(logs / f'{name}.log').read_text(errors='replace')[-3000:]}",
                      file=sys.stderr)
            code = 1
            continue
        finally:
            stop_process(driver)
            stop_process(backend)
        if os.environ.get("BENCH_SHOW_LOGS"):
            print((logs / "driver.log").read_text(errors="replace")[-6000:], file=sys.stderr)
        print(f"## DLR-HIT-Hand II driver control loop (real time, backend in another process, nodes on the "
              f"{executor} executor, domain {domain})\n")
        print(f"({os.cpu_count()}-core machine, load average {load:.2f} before the run; figures are only meaningful "
              "on a machine that is otherwise idle)\n")
        print(table(fig))
        print()
    return code

if __name__ == "__main__":
    raise SystemExit(main())

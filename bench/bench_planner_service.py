"""Benchmark: PlanGrasp service round trip across processes, beside the library's own solve time.

The planner node runs as a subprocess (``grasp_planner_node``, with ``refuse_unreachable:=false``
so that alpha-free plans, which rotate the hand off the planar arm's CMC height, are answered as
successes too); the client is this process, on loopback, with a ``spin_once`` loop (not
``spin_until_future_complete``, which busy-spins). The same random objects (radii 12-40 mm, centres
in the MIT-Manus workspace, upright axes) are planned, in the same run, by the library in this
process (``plan_grasp``: the time a caller would pay without ROS) and through the service (the
round trip: request serialization, DDS both ways, the node's parsing, planning and response
building); every service answer must equal the library's plan of its object (exit 1 otherwise).

Figures per alpha mode: library time per plan (median, p90), the node's own ``solve_time``, the
service round trip (median, p90) and the overhead (round-trip median minus library median).
Target (issue 4): overhead <= 1 ms at the median. Wall-clock figures depend on the machine and its
load (2 shared cores here): compare within one run.

Run: ``.venv/bin/python bench/bench_planner_service.py [--quick] [--objects N] [--seed S]``.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SERVICE = "/grasp_planner/plan_grasp"
TARGET_MS = 1.0


def _objects(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    centers = np.column_stack([rng.uniform(-0.08, 0.12, n), rng.uniform(-0.33, -0.12, n), np.zeros(n)])
    radii = rng.uniform(0.012, 0.040, n)
    return centers, radii


def _stats(x: list[float]) -> tuple[float, float]:
    a = np.asarray(x) * 1000.0
    return float(np.median(a)), float(np.percentile(a, 90))


BASELINE_SERVER = """
import sys
from rclpy.node import Node
from std_srvs.srv import Trigger
from grasp_common.ros import run_node


class Baseline(Node):
    def __init__(self, **kwargs):
        super().__init__("bench_trigger_server", **kwargs)
        self.create_service(Trigger, "/bench/trigger", lambda request, response: response)


sys.exit(run_node(Baseline, sys.argv))
"""


def _start(cmd: list[str], log: Any) -> subprocess.Popen[bytes]:
    return subprocess.Popen(cmd, env=dict(os.environ), stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True, cwd=str(ROOT))


def _stop(proc: subprocess.Popen[bytes]) -> None:
    try:
        os.killpg(proc.pid, signal.SIGINT)
        proc.wait(timeout=10)
    except (ProcessLookupError, subprocess.TimeoutExpired):
        proc.kill()
        proc.wait(timeout=5)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer objects (a smoke run)")
    parser.add_argument("--objects", type=int, default=None, help="objects per alpha mode (default 400, quick 60)")
    parser.add_argument("--seed", type=int, default=4)
    args = parser.parse_args(argv)
    n = args.objects or (60 if args.quick else 400)

    from grasp_common.isolation import isolate

    isolate()  # loopback discovery and a ROS domain of this run's own
    import rclpy
    from grasp_planner.conversions import make_request
    from grasp_planner.node import service_qos
    from grasp_planner.planner import plan_grasp
    from grasp_planner.service import PlannerService
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from std_srvs.srv import Trigger

    from grasp_interfaces.srv import PlanGrasp

    local = PlannerService.from_defaults()  # the library with the node's default settings
    hand, cfg = local.settings.hand, local.settings.config
    centers, radii = _objects(n, args.seed)
    up = np.array([0.0, 0.0, 1.0])
    modes = ("fixed", "free")
    reqs = {m: [make_request(centers[i], float(radii[i]), alpha_mode=m) for i in range(n)] for m in modes}
    refused = make_request(centers[0], float(radii[0]), frame_id="no_such_frame")

    log = open(Path(os.environ.get("ROS_LOG_DIR", "/tmp")) / "bench_planner_service.log", "wb")
    bindir = Path(sys.executable).parent
    procs = [_start([str(bindir / "grasp_planner_node"), "--ros-args", "-p", "refuse_unreachable:=false"], log),
             _start([sys.executable, "-c", BASELINE_SERVER], log)]
    context = Context()
    rclpy.init(context=context, domain_id=int(os.environ["ROS_DOMAIN_ID"]))
    node = rclpy.create_node("bench_planner_client", context=context, start_parameter_services=False)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    client = node.create_client(PlanGrasp, SERVICE, qos_profile=service_qos())
    trigger = node.create_client(Trigger, "/bench/trigger")
    times: dict[str, list[float]] = {}
    failures = 0
    try:
        deadline = time.monotonic() + 60.0
        while not (client.service_is_ready() and trigger.service_is_ready()):
            if time.monotonic() > deadline or any(p.poll() is not None for p in procs):
                print(f"the servers did not come up (log: {log.name})", file=sys.stderr)
                return 1
            time.sleep(0.02)

        def call(c: Any, req: Any) -> tuple[Any, float]:
            t0 = time.perf_counter()
            fut = c.call_async(req)
            while not fut.done():
                executor.spin_once(timeout_sec=1.0)
                if time.perf_counter() - t0 > 30.0:
                    raise TimeoutError("no answer within 30 s")
            return fut.result(), time.perf_counter() - t0

        def record(key: str, value: float) -> None:
            times.setdefault(key, []).append(value)

        warmup = min(20, n)
        for i in range(-warmup, n):  # interleaved: every figure sees the same machine load
            j = i % n
            for m in modes:
                t0 = time.perf_counter()
                ref = plan_grasp(hand, centers[j], up, float(radii[j]), config=cfg, alpha_mode=m)
                t_lib = time.perf_counter() - t0
                resp, t_rtt = call(client, reqs[m][j])
                p = resp.cmc_pose.pose.position
                if i < 0:
                    continue
                record(f"lib {m}", t_lib)
                record(f"rtt {m}", t_rtt)
                record(f"solve {m}", resp.solve_time)
                if not resp.success or [p.x, p.y, p.z] != ref.cmc_world.tolist() or \
                        list(resp.joint_state.position) != ref.joint_positions():
                    failures += 1
            resp, t_ref = call(client, refused)
            _, t_trig = call(trigger, Trigger.Request())
            if i >= 0:
                record("refused", t_ref)
                record("trigger", t_trig)
                failures += bool(resp.success)
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        for p in procs:
            _stop(p)
        log.close()

    def cell(key: str) -> str:
        med, p90 = _stats(times[key])
        return f"{med:.3f} / {p90:.3f}"

    over = {m: _stats(times[f"rtt {m}"])[0] - _stats(times[f"lib {m}"])[0] for m in modes}
    print(f"PlanGrasp service across processes (loopback), {n} objects per mode, seed {args.seed}; "
          "median / p90 in ms\n")
    print("| measurement | alpha fixed | alpha free |")
    print("|---|---|---|")
    print(f"| library `plan_grasp`, in this process | {cell('lib fixed')} | {cell('lib free')} |")
    print(f"| node's reported `solve_time` | {cell('solve fixed')} | {cell('solve free')} |")
    print(f"| service round trip, client and node in separate processes | {cell('rtt fixed')} | {cell('rtt free')} |")
    print("| **overhead**: round trip minus library, at the median (target <= 1 ms) | "
          + " | ".join(f"**{over[m]:.3f}** ({'met' if over[m] <= TARGET_MS else 'missed'})" for m in modes) + " |")
    print(f"| refused request (unknown frame: no planning), round trip | {cell('refused')} | |")
    print(f"| empty service (std_srvs/Trigger, trivial server) round trip: the platform's floor | {cell('trigger')} | |")
    if failures:
        print(f"\n{failures} service answer(s) differ from the library's plan", file=sys.stderr)
        return 1
    print("\nEvery service answer equals the library's plan of its object.")
    return 0


if __name__ == "__main__":
    sys.exit(main())

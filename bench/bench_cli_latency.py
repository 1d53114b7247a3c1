"""Benchmark: a PlanGrasp call from the shell, ``grasp-plan`` and ``ros2w service call``, beside a bare rclpy client.

The planner node runs as a subprocess; each round starts, in turn and in one minute, three commands
that each plan case A once through the service and exit:

- the bare client: a script doing only what any rclpy client must (import rclpy and the service
  type, init, create a node and a client, ``wait_for_service``, one call, shut down);
- ``grasp-plan --radius 0.0224 --position -0.051 -0.257 0 --json``;
- ``ros2w service call /grasp_planner/plan_grasp grasp_interfaces/srv/PlanGrasp "<the README's request>"``.

Figures: wall time per command (median, p90) and its CPU time (user + system, median), and the
ratio of each median to the bare client's in the same run. Target (issue 16): <= 1.3x. Also the
import time of ``scipy.optimize`` alone, what ``grasp-plan`` used to load on the service path.
Every command's answer must be a success (exit 1 otherwise).

Run: ``.venv/bin/python bench/bench_cli_latency.py [--quick] [--rounds N]``.
"""

from __future__ import annotations

import argparse
import os
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
TARGET = 1.3
REQUEST = ("{object_pose: {header: {frame_id: world}, pose: {position: {x: -0.051, y: -0.257, z: 0.0}, "
           "orientation: {x: 0.0, y: 0.0, z: 0.0, w: 1.0}}}, radius: 0.0224, alpha_mode: fixed, "
           "fingers: [index, middle, ring, little]}")

BARE_CLIENT = """
import sys
import rclpy
from geometry_msgs.msg import PoseStamped
from grasp_interfaces.srv import PlanGrasp

rclpy.init()
node = rclpy.create_node("bare_client")
client = node.create_client(PlanGrasp, "/grasp_planner/plan_grasp")
if not client.wait_for_service(timeout_sec=30.0):
    sys.exit(3)
request = PlanGrasp.Request(radius=0.0224)
request.object_pose.pose.position.x, request.object_pose.pose.position.y = -0.051, -0.257
request.object_pose.pose.orientation.w = 1.0
future = client.call_async(request)
rclpy.spin_until_future_complete(node, future, timeout_sec=30.0)
ok = future.done() and future.result().success
node.destroy_node()
rclpy.shutdown()
sys.exit(0 if ok else 1)
"""

COMMANDS = {
    "bare rclpy client": [sys.executable, "-c", BARE_CLIENT],
    "grasp-plan (service)": [str(BIN / "grasp-plan"), "--radius", "0.0224", "--position", "-0.051", "-0.257", "0",
                             "--json", "--timeout", "30"],
    "ros2w service call": [str(BIN / "ros2w"), "service", "call", "/grasp_planner/plan_grasp",
                           "grasp_interfaces/srv/PlanGrasp", REQUEST, "--timeout", "30"],
}


def _run(cmd: list[str]) -> tuple[float, float, int, str]:
    """Wall and CPU seconds of one command, its exit status and output."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    res = subprocess.run(cmd, capture_output=True, text=True, cwd=str(ROOT), timeout=120)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, res.returncode, res.stdout + res.stderr


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="5 rounds")
    parser.add_argument("--rounds", type=int, default=None, metavar="N", help="rounds (default 15, quick 5)")
    args = parser.parse_args(argv)
    rounds = args.rounds or (5 if args.quick else 15)
    from grasp_common.isolation import isolate

    print(f"ROS_DOMAIN_ID={isolate()} (isolated: DDS on loopback, a domain of its own)")

    node = subprocess.Popen([str(BIN / "grasp_planner_node")], cwd=str(ROOT), stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        wall, _, rc, out = _run(COMMANDS["grasp-plan (service)"])  # the node answers: then measure
        if rc != 0:
            print(f"the planner node did not answer: {out}", file=sys.stderr)
            return 1
        walls: dict[str, list[float]] = {k: [] for k in COMMANDS}
        cpus: dict[str, list[float]] = {k: [] for k in COMMANDS}
        for i in range(rounds):
            order = list(COMMANDS) if i % 2 == 0 else list(reversed(COMMANDS))  # no command always first
            for name in order:
                wall, cpu, rc, out = _run(COMMANDS[name])
                if rc != 0:
                    print(f"{name} failed (exit {rc}): {out.strip()[-300:]}", file=sys.stderr)
                    return 1
                walls[name].append(wall)
                cpus[name].append(cpu)
        scipy_wall, _, _, _ = _run([sys.executable, "-c", "import scipy.optimize"])
        python_wall, _, _, _ = _run([sys.executable, "-c", "pass"])
    finally:
        os.killpg(node.pid, signal.SIGINT)
        node.wait(timeout=30)

    base = float(np.median(walls["bare rclpy client"]))
    load = os.getloadavg()[0]
    print(f"{rounds} rounds, load average {load:.1f} at the end\n")
    print("| command | wall median (s) | wall p90 (s) | CPU median (s) | wall / bare client | target |")
    print("|---|---|---|---|---|---|")
    worst = 0.0
    for name in COMMANDS:
        med = float(np.median(walls[name]))
        ratio = med / base
        if name != "bare rclpy client":
            worst = max(worst, ratio)
        print(f"| {name} | {med:.3f} | {float(np.percentile(walls[name], 90)):.3f} | "
              f"{float(np.median(cpus[name])):.3f} | {ratio:.2f}x | "
              f"{'-' if name == 'bare rclpy client' else f'<= {TARGET}x'} |")
    print(f"\nfor reference: `python -c pass` {python_wall:.3f} s, `python -c 'import scipy.optimize'` "
          f"{scipy_wall:.3f} s (neither is on the service path now)")
    print(f"\nworst ratio {worst:.2f}x: {'meets' if worst <= TARGET else 'MISSES'} the target <= {TARGET}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())

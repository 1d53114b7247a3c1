#!/usr/bin/env python3
"""Benchmark: wall time of a whole case-A reach-and-grasp trial in lockstep, and its real-time factor.

Runs the trial (plan, 2 s reach, 1 s settle, 1.2 s grasp = 4.2 s of sim time) in this process on
each executor, and with one process per node, and prints a markdown table. The trial time counts
from the moment every node is ready to the grasp's result (start-up and the report excluded; they
are listed apart). Target: the 4.2 s trial in under 1.5 s wall in-process.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _run(args: list[str], out: Path) -> tuple[dict, float]:
    t0 = time.monotonic()
    res = subprocess.run([str(Path(sys.executable).parent / "reach-and-grasp"), "--case", "A", "--quiet",
                          "--no-plots", "--output", str(out), *args], capture_output=True, text=True, timeout=600)
    total = time.monotonic() - t0
    if res.returncode != 0:
        raise RuntimeError(f"trial {args} failed: {res.stderr[-2000:]}")
    return json.loads((out / "report.json").read_text()), total


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="one repetition per configuration")
    parser.add_argument("--repeat", type=int, default=3, help="repetitions per configuration (default 3)")
    args = parser.parse_args(argv)
    repeat = 1 if args.quick else args.repeat
    configs = [("in-process, EventsExecutor", ["--executor", "events"]),
               ("in-process, SingleThreadedExecutor", ["--executor", "single"]),
               ("one process per node", ["--processes"])]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for label, extra in configs:
            walls, totals, rtfs = [], [], []
            for k in range(repeat):
                report, total = _run(extra, Path(tmp) / f"{len(rows)}-{k}")
                run = report["run"]
                walls.append(run["wall_s"])
                rtfs.append(run["real_time_factor"])
                totals.append(total)
            sim = report["run"]["trial_time_s"]
            rows.append((label, sim, statistics.median(walls), min(walls), statistics.median(rtfs),
                         statistics.median(totals)))
            print(f"  {label}: {statistics.median(walls):.2f} s", file=sys.stderr, flush=True)
    print("| configuration | sim time (s) | trial wall, median (s) | best (s) | real-time factor | whole command (s) |")
    print("|---|---|---|---|---|---|")
    for label, sim, wall, best, rtf, total in rows:
        print(f"| {label} | {sim:.2f} | {wall:.2f} | {best:.2f} | {rtf:.2f} | {total:.1f} |")
    base = rows[0][2]
    print(f"\nTarget: a 4.2 s trial in < 1.5 s wall in-process: {'met' if base < 1.5 else 'NOT met'} "
          f"({base:.2f} s with the EventsExecutor). Sim time includes the wait for the reach's start on the "
          "1 s start grid. Whole command = start-up, trial, shutdown and report.")
    return 0


if __name__ == "__main__":
    sys.exit(main())

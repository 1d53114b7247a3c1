#!/usr/bin/env python3
"""Benchmark: wall time of a whole case-A reach-and-grasp trial in lockstep, and its real-time factor.

Runs the trial (plan, 2 s reach, 1 s settle, 1.2 s grasp = 4.2 s of sim time) in this process on
each executor, and with one process per node, and prints a markdown table. The motion (the 4.2 s
trial proper: from the reach's start to the grasp's result, ~4.29 s of sim time with the hand's
settle) is what the target is about; the whole trial adds the scene, the plan and the wait for the
reach's start on the start grid; start-up and the report are listed apart, in the whole command.
Target: the 4.2 s trial in under 1.5 s wall in-process. The engine is a dimension (issue 13): the
builtin engine and MuJoCo without the hold phase, and MuJoCo with it (the main job's default); targets:
the case-A motion on MuJoCo not more than 10 % slower than on the builtin engine, the hold phase adds
at most 3 s of wall time (the whole trial's wall time with it minus without it).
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

from ratios import bounds_text, verdict


def _run(args: list[str], out: Path) -> tuple[dict, float]:
    t0 = time.monotonic()
    res = subprocess.run([str(Path(sys.executable).parent / "reach-and-grasp"), "--case", "A", "--quiet",
                          "--no-plots", "--isolated", "--output", str(out), *args], capture_output=True, text=True, timeout=600)
    total = time.monotonic() - t0
    if res.returncode != 0:
        raise RuntimeError(f"trial {args} failed: {res.stderr[-2000:]}")
    return json.loads((out / "report.json").read_text()), total


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="one repetition per configuration")
    parser.add_argument("--repeat", type=int, default=5, help="repetitions per configuration; the engines' verdict "
                                                              "needs 5 at least (default 5)")
    parser.add_argument("--engines", action="store_true",
                        help="only the engine rows (EventsExecutor: builtin, mujoco, mujoco + hold)")
    args = parser.parse_args(argv)
    repeat = 1 if args.quick else args.repeat
    configs = [("in-process, EventsExecutor, builtin", ["--executor", "events", "--engine", "builtin", "--no-hold"]),
               ("in-process, EventsExecutor, mujoco", ["--executor", "events", "--engine", "mujoco", "--no-hold"]),
               ("in-process, EventsExecutor, mujoco + hold", ["--executor", "events", "--engine", "mujoco"]),
               ("in-process, SingleThreadedExecutor, builtin", ["--executor", "single", "--engine", "builtin",
                                                                "--no-hold"]),
               ("one process per node, builtin", ["--processes", "--engine", "builtin", "--no-hold"])]
    if args.engines:
        configs = configs[:3]
    rows = []
    results: dict[str, list[tuple[dict, float]]] = {label: [] for label, _ in configs}
    with tempfile.TemporaryDirectory() as tmp:
        # Round robin over the configurations, the order reversed every other round: a load that drifts
        # during the run touches every row alike, and no configuration always runs right after another.
        for k in range(repeat):
            order = list(enumerate(configs))
            for i, (label, extra) in (order if k % 2 == 0 else order[::-1]):
                results[label].append(_run(extra, Path(tmp) / f"{i}-{k}"))
        for label, _ in configs:
            runs = [r["run"] for r, _ in results[label]]
            motion = [r["motion_wall_s"] for r in runs]
            run = runs[-1]
            m = statistics.median(motion)
            rows.append((label, run["motion_sim_s"], m, min(motion), run["motion_sim_s"] / m, run["trial_time_s"],
                         statistics.median(r["wall_s"] for r in runs),
                         statistics.median(t for _, t in results[label])))
            print(f"  {label}: motion {m:.2f} s wall", file=sys.stderr, flush=True)
    print("| configuration | motion sim (s) | motion wall, median (s) | best (s) | real-time factor "
          "| whole trial sim (s) | whole trial wall (s) | whole command (s) |")
    print("|---|---|---|---|---|---|---|---|")
    for label, msim, mwall, best, rtf, tsim, twall, total in rows:
        print(f"| {label} | {msim:.2f} | {mwall:.2f} | {best:.2f} | {rtf:.2f} | {tsim:.2f} | {twall:.2f} | {total:.1f} |")
    base = rows[0][2]
    mujoco, hold = rows[1][2] / base, rows[2][6] - rows[1][6]
    labels = [label for label, _ in configs]
    # round by round (the two runs of a round are next to each other in time): mujoco / builtin motion
    rounds = sorted(m[0]["run"]["motion_wall_s"] / b[0]["run"]["motion_wall_s"]
                    for b, m in zip(results[labels[0]], results[labels[1]], strict=True))
    engines = verdict(rounds, 1.10, at_most=True)   # on the median ratio, at 95 % (bench/ratios.py)
    print(f"\nTarget: a 4.2 s trial in < 1.5 s wall in-process: {'met' if base < 1.5 else 'NOT met'} "
          f"(motion {base:.2f} s median with the EventsExecutor, {rows[0][4]:.2f}x real time). "
          + (f"Ratios in this run: SingleThreadedExecutor {rows[3][2] / base:.2f}x, one process per node "
             f"{rows[4][2] / base:.2f}x the EventsExecutor's motion wall time. " if len(rows) > 3 else "")
          + "Whole command = start-up, trial, shutdown and report.\n"
          f"Engines: the motion on mujoco takes {mujoco:.2f}x the builtin engine's wall time (medians; rounds "
          f"{rounds[0]:.2f}-{rounds[-1]:.2f}x, {bounds_text(rounds)}; median target <= 1.10 at 95 %: {engines}); the hold phase adds {hold:.2f} s of wall time to the "
          f"whole trial (target <= 3 s: {'met' if hold <= 3.0 else 'NOT met'}).")
    return 0


if __name__ == "__main__":
    sys.exit(main())

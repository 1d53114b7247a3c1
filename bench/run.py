#!/usr/bin/env python3
"""Run every benchmark in bench/ (each bench_*.py) and print their tables and a summary.

Usage: .venv/bin/python bench/run.py [--quick] [--only NAME ...]
Each benchmark runs in its own process with DDS on loopback and a ROS domain of its own, and
prints a markdown table of figures measured in that one run (ratios, not absolute times, are what
compare across machines).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="short runs (fewer repetitions)")
    parser.add_argument("--only", nargs="*", default=None, metavar="NAME",
                        help="run only these benchmarks (e.g. planner sim_backend)")
    args = parser.parse_args(argv)
    sys.path.insert(0, str(HERE.parent / "src" / "grasp_common"))
    from grasp_common.isolation import domain_description, isolate

    env = dict(os.environ)
    benches = sorted(HERE.glob("bench_*.py"))
    if args.only:
        benches = [b for b in benches if b.stem.removeprefix("bench_") in args.only]
    if not benches:
        print("no benchmark matched", file=sys.stderr)
        return 2
    summary = []
    failed = 0
    for path in benches:
        domain = isolate(env)  # a fresh domain for each benchmark
        cmd = [sys.executable, str(path)] + (["--quick"] if args.quick else [])
        print(f"\n## {path.stem}  ({' '.join(cmd[1:])}; {domain_description(domain)})\n", flush=True)
        t0 = time.monotonic()
        rc = subprocess.call(cmd, env=env, cwd=str(HERE.parent))
        dt = time.monotonic() - t0
        summary.append((path.stem, "ok" if rc == 0 else f"exit {rc}", dt))
        failed += rc != 0
    print("\n## summary\n\n| benchmark | status | wall (s) |\n|---|---|---|")
    for name, status, dt in summary:
        print(f"| {name} | {status} | {dt:.1f} |")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())

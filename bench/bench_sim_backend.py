"""Benchmark: the simulation backend's physics rate and its lockstep real-time factor.

1. Physics steps per second of the whole simulated system alone (arm RK4 + fingers + contact), no
   ROS: with the object out of reach, and with all four fingers in contact with the paper's object.
2. Lockstep real-time factor (sim seconds per wall second) of the backend node with two trivial PD
   responders (:class:`sim_backend.responder.PdResponder`) in the same process over DDS on loopback,
   1 kHz physics and 500 Hz control, on rclpy's SingleThreadedExecutor and on the experimental
   EventsExecutor; also with the fingers closing on the object (contact every step), and with the
   real drivers (manus_driver, dlr_hand_driver, ``trigger: state``) holding still, when importable.

Each on both engines (``engine``: builtin, mujoco), side by side in one run.

Targets: lockstep real-time factor >= 4 at 1 kHz physics with 500 Hz control (issue 5); the MuJoCo
engine's lockstep real-time factor with two PD responders at least the builtin engine's (issue 13).
Run: ``.venv/bin/python bench/bench_sim_backend.py [--quick] [--domain N] [--repeat N]``. Noisy shared machines:
compare the rows of one run with each other, not with another run.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from grasp_common.isolation import loopback, reserve_domain
from ratios import bounds_text, verdict

MS = 1_000_000
ENGINES = ("builtin", "mujoco")




# -- 1. physics alone -------------------------------------------------------------------------
def physics_rates(sim_seconds: float, engine: str = "builtin") -> dict[str, float]:
    """Steps per second of the engine's step (2 steps per call, as one lockstep cycle)."""
    from grasp_common.hand_model import JOINT_NAMES, LONG_FINGERS
    from sim_backend.engine import build_engine
    from sim_backend.simulator import default_parameters

    p = {**default_parameters(), "engine": engine}

    def build_simulator(p: dict[str, Any]) -> Any:
        return build_engine(p)

    steps = int(sim_seconds * 1000)
    out: dict[str, float] = {}

    sim = build_simulator(p)                    # arm at its start point: the object is out of reach
    swing = np.zeros(20)
    for f in LONG_FINGERS:                      # the fingers open and close, the arm swings a little
        swing[JOINT_NAMES.index(f"{f}_mcp")] = swing[JOINT_NAMES.index(f"{f}_pip")] = 0.05
    t0 = time.perf_counter()
    for k in range(steps // 2):
        sign = 1.0 if (k // 100) % 2 == 0 else -1.0
        sim.step(2, (sign * 0.5, -sign * 0.5), sign * swing)
    out["free"] = steps / (time.perf_counter() - t0)
    assert not sim.world_contacts()

    # the paper's case A: the object placed in the hand at its start point (as the planned CMC puts it)
    cmc = sim.arm_model.start_cmc
    o_h = np.array([0.0224 + sim.hand.t[0], sim.hand.y_ref, 0.1087])
    sim = build_simulator({**p, "object.position": [float(v) for v in cmc + sim.hand.R_WH @ o_h]})
    tau = np.zeros(20)
    for f in LONG_FINGERS:
        tau[JOINT_NAMES.index(f"{f}_mcp")] = 0.1
        tau[JOINT_NAMES.index(f"{f}_pip")] = 0.05
    sim.step(600, (0.0, 0.0), tau)              # close until every finger touches
    n_contacts = len(sim.world_contacts())
    t0 = time.perf_counter()
    for _ in range(steps // 2):
        sim.step(2, (0.0, 0.0), tau)
    out["contact"] = steps / (time.perf_counter() - t0)
    out["contacts"] = float(n_contacts)
    return out


# -- 1b. what the node's lockstep cycle asks of the engine ------------------------------------------
def engine_cycle_us(engine: str, scenario: str, cycles: int) -> float:
    """CPU microseconds per 500 Hz lockstep cycle of the engine-dependent work of the backend node:
    two physics steps with PD torques (as the two responders give), the arm's and the hand's states
    as the node reads them (``arm_snapshot``, ``hand_arrays`` + ``tolist``), and the contacts and
    the object's pose at the node's contact and marker rates (every 10th / 50th cycle). No ROS."""
    from grasp_common.arm_model import load_arm
    from grasp_common.hand_model import load_hand
    from sim_backend.engine import build_engine
    from sim_backend.simulator import default_parameters

    p = {**default_parameters(), "engine": engine}
    hand = load_hand()
    if scenario == "contact":
        o_h = np.array([0.0224 + hand.t[0], hand.y_ref, 0.1087])
        p["object.position"] = [float(v) for v in load_arm().start_cmc + hand.R_WH @ o_h]
    sim = build_engine(p)
    q_arm = np.array(sim.arm_snapshot().position)
    target = np.array(sim.hand_arrays()[0])
    if scenario == "contact":   # the responder's closing target of lockstep_rtf's contact scenario
        for f in range(1, 5):
            target[4 * f + 1:4 * f + 4] = (math.radians(80.0), math.radians(60.0), math.radians(60.0))

    def cycle(k: int) -> None:
        a = sim.arm_snapshot()
        pos, vel, eff = sim.hand_arrays()
        pos.tolist(), vel.tolist(), eff.tolist()
        arm_tau = 20.0 * (q_arm - np.asarray(a.position)) - 2.0 * np.asarray(a.velocity)
        sim.step(2, arm_tau, 2.0 * (target - pos) - 0.05 * vel)
        if k % 10 == 0:
            sim.world_contacts()
        if k % 50 == 0:
            sim.object_world_pose()

    for k in range(300 if scenario == "contact" else 50):   # warm up (contact: the fingers close first)
        cycle(k)
    t0 = time.process_time()
    for k in range(cycles):
        cycle(k)
    return (time.process_time() - t0) / cycles * 1e6


def _time_engine_calls(engine: Any) -> list[float]:
    """Wrap the engine's per-cycle calls (step, states, contacts, pose) of a running node so that their
    thread CPU time adds up in the returned one-element list: the engine's share of the node's cycle,
    as it costs inside the ROS loop (with the caches the rest of the cycle leaves), not in a tight loop."""
    total = [0.0]
    for name in ("step", "arm_snapshot", "hand_arrays", "hand_snapshot", "world_contacts", "object_world_pose"):
        call = getattr(engine, name)

        def timed(*args: Any, _call: Callable[..., Any] = call) -> Any:
            t0 = time.thread_time()
            try:
                return _call(*args)
            finally:
                total[0] += time.thread_time() - t0

        setattr(engine, name, timed)
    return total


# -- realtime pacing (moved here from the tests: a wall-clock figure) -----------------------------
def realtime_tracking(domain: int, wall_seconds: float) -> tuple[float, str]:
    """``clock_mode: realtime`` in one process: sim time advanced per wall second over ``wall_seconds``."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from sim_backend.node import SimBackendNode

    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    ex = SingleThreadedExecutor(context=ctx)
    try:
        sim = SimBackendNode(context=ctx, parameter_overrides=[Parameter("clock_mode", value="realtime"),
                                                               Parameter("hand_state_rate", value=250)])
        ex.add_node(sim)
        end = time.monotonic() + 0.5
        while time.monotonic() < end:  # warm up (the pacer anchors at the first tick)
            ex.spin_once(timeout_sec=0.01)
        w0, s0 = time.monotonic(), sim.sim.time_ns
        while time.monotonic() < w0 + wall_seconds:
            ex.spin_once(timeout_sec=0.01)
        w1, s1 = time.monotonic(), sim.sim.time_ns
        return (s1 - s0) / 1e9 / (w1 - w0), f"backlog dropped {sim.pacer.slipped_ns / 1e6:.1f} ms"
    finally:
        ex.shutdown()
        rclpy.try_shutdown(context=ctx)


# -- 2. lockstep over DDS -----------------------------------------------------------------------
def lockstep_rtf(domain: int, executor: str, scenario: str, sim_seconds: float,
                 engine: str = "builtin") -> tuple[float, str]:
    """Real-time factor of a lockstep run in one process; returns (rtf, note)."""
    import rclpy
    from grasp_common.arm_model import load_arm
    from grasp_common.hand_model import load_hand
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from sim_backend.node import SimBackendNode
    from sim_backend.responder import PdResponder

    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    nodes: list[Any] = []
    ex: Any = None
    try:
        if executor == "events":
            from rclpy.experimental import EventsExecutor
            ex = EventsExecutor(context=ctx)
        else:
            ex = SingleThreadedExecutor(context=ctx)
        overrides = [Parameter("lockstep_resend_timeout", value=0.2), Parameter("engine", value=engine)]
        arm_model, hand = load_arm(), load_hand()
        if scenario == "contact":
            o_h = np.array([0.0224 + hand.t[0], hand.y_ref, 0.1087])
            pos = arm_model.start_cmc + hand.R_WH @ o_h
            overrides.append(Parameter("object.position", value=[float(v) for v in pos]))
        sim = SimBackendNode(context=ctx, parameter_overrides=overrides)
        nodes.append(sim)
        engine_cpu = _time_engine_calls(sim.sim)
        if scenario == "drivers":
            from dlr_hand_driver.node import DlrHandDriverNode
            from manus_driver.node import ManusDriverNode
            state = [Parameter("trigger", value="state")]
            nodes += [ManusDriverNode(context=ctx, parameter_overrides=state),
                      DlrHandDriverNode(context=ctx, parameter_overrides=state)]
        else:
            target: Callable[[int], list[float]] | None = None
            if scenario == "contact":
                lo, mcp, pip = math.radians(5.0), math.radians(80.0), math.radians(60.0)
                thumb = [hand.thumb_posture[k] for k in ("abd", "mcp", "pip", "dip")]

                def target(t_ns: int) -> list[float]:
                    s = min(t_ns / 0.3e9, 1.0)
                    finger = [0.0, lo + s * (mcp - lo), lo + s * (pip - lo), lo + s * (pip - lo)]
                    return thumb + finger * 4
            nodes += [PdResponder("arm_pd", "/manus/joint_states", "/manus/joint_commands", 20.0, 2.0,
                                  context=ctx),
                      PdResponder("hand_pd", "/dlr_hand/joint_states", "/dlr_hand/joint_commands", 2.0, 0.05,
                                  target=target, context=ctx)]
        for n in nodes:
            ex.add_node(n)
        warm = 0.4e9 if scenario == "contact" else 0.2e9
        deadline = time.monotonic() + 60.0
        while sim.sim.time_ns < warm and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        w0, c0, s0 = time.perf_counter(), time.process_time(), sim.sim.time_ns
        engine_cpu[0] = 0.0
        while sim.sim.time_ns < s0 + sim_seconds * 1e9 and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        w1, c1, s1 = time.perf_counter(), time.process_time(), sim.sim.time_ns
        rtf = (s1 - s0) / 1e9 / (w1 - w0)
        # CPU time of the whole process (backend and responders) per sim second: less sensitive to the
        # machine's load than the wall-clock factor
        cycles = (s1 - s0) / sim.sim.step_ns / sim._cycle_steps
        note = (f"CPU {(c1 - c0) / ((s1 - s0) / 1e9):.2f} s per sim s, of which the engine's calls "
                f"{engine_cpu[0] / cycles * 1e6:.0f} us per cycle")
        if scenario == "contact":
            note += f"; {len(sim.sim.world_contacts())} contacts"
        if sim.resends:
            note = (note + "; " if note else "") + f"{sim.resends} resends"
        return rtf, note
    finally:
        if ex is not None:
            ex.shutdown()
        for n in nodes:
            n.destroy_node()
        rclpy.try_shutdown(context=ctx)


def _order(k: int) -> tuple[str, ...]:
    """The engines' order in round ``k``: ABBA, so that neither engine always runs after the other
    (later runs in one process are not always as fast as the first)."""
    return ENGINES if k % 2 == 0 else ENGINES[::-1]


def _cpu(note: str) -> float:
    """The CPU s per sim s of a :func:`lockstep_rtf` note."""
    return float(note.split("CPU ", 1)[1].split(" ", 1)[0])


def _ratio_note(b_rtf: list[float], m_rtf: list[float], b_cpu: list[float], m_cpu: list[float], target: bool) -> str:
    """MuJoCo against builtin: the median and the range of the round-by-round real-time factor ratios,
    the CPU ratio (builtin's CPU / MuJoCo's per sim s), and with ``target`` the verdict on the median
    ratio >= 1 at 95 % (:func:`ratios.verdict`: distribution-free bounds; 5 rounds at least)."""
    ratios = sorted(m / b for b, m in zip(b_rtf, m_rtf, strict=False))
    cpu = sorted(b / m for b, m in zip(b_cpu, m_cpu, strict=False))
    text = (f"{statistics.median(ratios):.2f}x builtin's (rounds {ratios[0]:.2f}-{ratios[-1]:.2f}, {bounds_text(ratios)}; "
            f"CPU {statistics.median(cpu):.2f}x)")
    if target:
        text += f" (target >= 1: {verdict(ratios, 1.0, at_most=False)})"
    return text


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print a markdown table; return 0."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="short runs (about 15 s in all)")
    ap.add_argument("--domain", type=int, default=None, help="ROS domain id (default: a free one)")
    ap.add_argument("--repeat", type=int, default=15, help="lockstep runs per engine and configuration, alternating "
                                                           "between the engines; the row gives the median, and the "
                                                           "engines' verdict needs 5 at least (default 15: the engines "
                                                           "differ by a few per cent, which 5 rounds on a shared "
                                                           "machine seldom tell apart; about 10 minutes)")
    args = ap.parse_args(argv)
    loopback()
    os.environ.setdefault("ROS_LOG_DIR", tempfile.mkdtemp(prefix="grasp-roslog-"))
    domain = reserve_domain(args.domain)
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    seconds = 1.0 if args.quick else 4.0

    rows = []
    for engine in ENGINES:
        phys = physics_rates(seconds, engine)
        rows += [
            (f"{engine}: physics steps/s, arm and fingers moving, object out of reach", f"{phys['free']:,.0f}",
             f"= real-time factor {phys['free'] / 1000:.0f} at 1 kHz"),
            (f"{engine}: physics steps/s, {phys['contacts']:.0f} links in contact (case A grasp)",
             f"{phys['contact']:,.0f}", f"= real-time factor {phys['contact'] / 1000:.1f} at 1 kHz"),
        ]
    cycles = 500 if args.quick else 2000
    for scenario, label in (("idle", "fingers free"), ("contact", "fingers closing on the object")):
        us: dict[str, list[float]] = {e: [] for e in ENGINES}
        for k in range(max(args.repeat, 5)):
            for engine in _order(k):
                us[engine].append(engine_cycle_us(engine, scenario, cycles))
        med = {e: sorted(v)[len(v) // 2] for e, v in us.items()}
        for engine in ENGINES:
            note = "step x2 + states (+ contacts, pose at their rates), CPU, no ROS"
            if engine == "mujoco":
                cheaper = sorted(b / m for b, m in zip(us["builtin"], us["mujoco"], strict=True))
                note += (f"; {med['builtin'] / med['mujoco']:.2f}x cheaper than builtin's "
                         f"(rounds {cheaper[0]:.2f}-{cheaper[-1]:.2f})")
            rows.append((f"{engine}: engine work per 500 Hz lockstep cycle (us), {label}", f"{med[engine]:.1f}",
                         f"median of {len(us[engine])}; {note}"))
    ratio, note = realtime_tracking(domain, 2.0)
    rows.append(("realtime mode: sim s per wall s over 2 s (builtin, SingleThreadedExecutor)", f"{ratio:.4f}",
                 f"target 1 +- 0.01; {note}"))
    runs = [("single", "idle"), ("events", "idle"), ("single", "contact"), ("events", "contact")]
    try:
        import dlr_hand_driver.node  # noqa: F401
        import manus_driver.node  # noqa: F401
        runs += [("single", "drivers"), ("events", "drivers")]
    except ImportError as exc:
        rows.append(("lockstep with the real drivers", "n/a", f"not importable: {exc}"))
    labels = {"idle": "two PD responders, fingers free", "contact": "two PD responders, fingers closing on the object",
              "drivers": "manus_driver + dlr_hand_driver (trigger: state, idle)"}
    execs = {"single": "SingleThreadedExecutor", "events": "EventsExecutor"}
    measured: dict[tuple[str, str, str], float] = {}
    for executor, scenario in runs:
        # side by side: the engines' runs of one configuration alternate, args.repeat times each (the
        # load of a shared machine drifts by more than the engines differ); the row gives the median
        results: dict[str, list[tuple[float, str]]] = {e: [] for e in ENGINES}
        failed: dict[str, str] = {}
        for k in range(args.repeat):
            for engine in _order(k):
                try:
                    results[engine].append(lockstep_rtf(domain, executor, scenario, seconds, engine))
                except Exception as exc:  # report, do not hide: one failing row must not lose the others
                    failed[engine] = repr(exc)[:120]
        for engine in ENGINES:
            name = f"{engine}: lockstep RTF, {labels[scenario]}, {execs[executor]}"
            if not results[engine]:
                rows.append((name, "failed", failed.get(engine, "")))
                continue
            ordered = sorted(results[engine])
            rtf, note = ordered[len(ordered) // 2]
            measured[(engine, executor, scenario)] = rtf
            target = "target >= 4" if scenario == "idle" else ""
            if engine == "mujoco" and ("builtin", executor, scenario) in measured:
                target = (target + "; " if target else "") + _ratio_note(
                    [r for r, _ in results["builtin"]], [r for r, _ in results["mujoco"]],
                    [_cpu(n) for _, n in results["builtin"]], [_cpu(n) for _, n in results["mujoco"]],
                    scenario == "idle")
            runs_note = f"median of {', '.join(f'{r:.2f}' for r, _ in results[engine])}" if args.repeat > 1 else ""
            rows.append((name, f"{rtf:.2f}", "; ".join(x for x in (target, note, runs_note) if x)))

    print(f"\n### sim_backend ({'quick, ' if args.quick else ''}{seconds:g} sim s per row, 1 kHz physics, "
          f"500 Hz lockstep, ROS domain {domain})\n")
    print("| measurement | value | note |")
    print("|---|---|---|")
    for name, value, note in rows:
        print(f"| {name} | {value} | {note} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())

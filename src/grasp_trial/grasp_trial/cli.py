"""``reach-and-grasp``: the paper's experiment in one command, and its report from a recording.

    reach-and-grasp [--case A | --trial FILE] [--realtime | --hardware] [--processes] [--output DIR]
                    [--params-file FILE] [--ros-args -p NAME:=VALUE ...]
    reach-and-grasp report RUN/trial [--output DIR]     (the bag folder, or its .mcap)

Exit status: 0 when every phase succeeded, 1 when a phase failed (the phase and the reason are
printed), 2 on usage or configuration errors.
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime as _dt
import math
import os
import sys
import time
from pathlib import Path
from typing import Any

from grasp_common.config import ConfigError, node_parameters

from grasp_trial.node_args import split_ros_args
from grasp_trial.trial_config import TrialConfig, case_path, load_trial

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="reach-and-grasp",
        description="Run a reach-and-grasp trial (Cordella et al.): plan the grasp, reach along a quintic "
                    "for 2 s, settle 1 s, close the hand along cubics for 1.2 s, then report planned against "
                    "reached values with plots and a recording (a rosbag2 bag). "
                    "'reach-and-grasp report RUN/trial' rebuilds the report from a recording (the bag or its .mcap).",
        epilog="Trials are YAML files in config/trials/ (case_A, case_B, case_C, case_A_little); copy one to "
               "make your own. Node parameters: --ros-args -p NAME:=VALUE (every node that has it), "
               "-p NODE:NAME:=VALUE, --params-file FILE (sections by node name: manus_driver, dlr_hand_driver, "
               "sim_backend, grasp_planner, trial_executive, or /** for all), checked before any node starts. "
               "Exit status: 0 success, 1 a phase failed, 2 usage or configuration error.")
    which = p.add_mutually_exclusive_group()
    which.add_argument("--case", default=None, help="a named case from config/trials/ (default: A)")
    which.add_argument("--trial", type=Path, default=None, help="a trial YAML file")
    clock = p.add_mutually_exclusive_group()
    clock.add_argument("--realtime", action="store_true", help="simulate on the wall clock instead of in lockstep")
    clock.add_argument("--hardware", action="store_true",
                       help="no simulation backend: drive the lab's hardware topics (/manus/*, /dlr_hand/*)")
    p.add_argument("--processes", action="store_true", help="one process per node (plain entry points)")
    p.add_argument("--executor", choices=("events", "single", "multi"),
                   default=os.environ.get("GRASP_TRIAL_EXECUTOR", "events"),
                   help="executor of the nodes in this process (default: events, the fastest; see README)")
    p.add_argument("--output", type=Path, default=None,
                   help="folder for report.json, report.md, plots, robot.urdf and the bag trial/ (default: "
                        "results/<time>-<case>)")
    p.add_argument("--isolated", action="store_true",
                   help="keep DDS on loopback in a ROS domain of its own (reserved), so that the trial neither "
                        "sees nor disturbs other graphs; scripts/trial sets it for simulated runs")
    p.add_argument("--params-file", action="append", default=[], metavar="FILE",
                   help="a ROS parameter file for the trial's nodes (sections by node name, /** for all); repeatable")
    p.add_argument("--formulation", choices=("paper", "coupled"), default=None,
                   help="the planner's formulation: paper (the paper's chain) or coupled (DIP = PIP, no link inside "
                        "the object); default: the trial file's planner.formulation, else the planner's")
    p.add_argument("--engine", choices=("mujoco", "builtin"), default=None,
                   help="the simulation backend's physics engine (default: the trial file's engine:, else "
                        "trial.yaml's, mujoco); builtin is the reference engine of the tests (object fixed, "
                        "frictionless finger contact)")
    p.add_argument("--no-hold", action="store_true",
                   help="skip the hold phase after the grasp (gravity and six pulls on the object, mujoco)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.add_argument("-q", "--quiet", action="store_true", help="only the report: no progress lines, node logs from warnings up")
    return p


def _default_output(trial: TrialConfig) -> Path:
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    base = Path("results") / f"{stamp}-case_{trial.name}"
    out, k = base, 1
    while out.exists():
        k += 1
        out = base.with_name(f"{base.name}-{k}")
    return out


def write_report(recording: Path, output: Path, *, plots: bool = True, quiet: bool = False) -> dict[str, Any]:
    """Build the report from a recording; write report.json, report.md and the plots into ``output``."""
    from grasp_common.arm_model import load_arm
    from grasp_common.hand_model import load_hand
    from grasp_planner.settings import load_planner_config

    from grasp_trial.analysis import load_trial_data
    from grasp_trial.report import build_report, render_markdown, report_json

    arm = load_arm()
    data = load_trial_data(recording)
    settings = node_parameters("trial.yaml", "trial_executive")
    planner = load_planner_config()
    report = build_report(data, arm, settings["command_gap_warning"],
                          {"tolerance_deg": settings["grasp_tolerance_deg"],
                           "contact_tolerance": planner.contact_tolerance, "friction_edges": planner.friction_edges,
                           "contact_window": settings["grasp_contact_window"]})
    output.mkdir(parents=True, exist_ok=True)
    files = []
    if plots:
        from grasp_trial.plots import make_plots

        files = [p.name for p in make_plots(data, load_hand(), arm, output)]
    report["files"] = {"recording": str(recording), "plots": files}
    (output / "report.json").write_text(report_json(report) + "\n")
    md = render_markdown(report)
    if files:
        md += "\n## Plots\n\n" + "\n".join(f"![{f}]({f})" for f in files) + "\n"
    (output / "report.md").write_text(md)
    if not quiet:
        print(md)
    return report


def _run(args: argparse.Namespace, ros_args: list[str]) -> int:
    from grasp_common.arm_model import load_arm
    from grasp_common.isolation import domain_description
    from rclpy.exceptions import ParameterException
    from rclpy.task import Future

    from grasp_trial.bringup import Bringup, node_names, node_parameter_defaults
    from grasp_trial.executive import TrialExecutive, TrialFailure
    from grasp_trial.node_args import check_parameters, parse_node_args
    from grasp_trial.recording import Recorder

    trial = load_trial(args.trial if args.trial else case_path(args.case or "A"))
    if args.formulation:
        trial = dataclasses.replace(trial, formulation=args.formulation)
    mode = "hardware" if args.hardware else ("realtime" if args.realtime else "lockstep")
    node_args = parse_node_args(ros_args, args.params_file)  # checked before any node starts (ConfigError: exit 2)
    check_parameters(node_args, node_parameter_defaults([*node_names(mode), "trial_executive"]))
    domain = None
    if args.isolated:
        from grasp_common.isolation import isolate

        domain = isolate()
    arm = load_arm()
    output = args.output or _default_output(trial)
    output.mkdir(parents=True, exist_ok=True)
    from grasp_common.urdf import load_description

    (output / "robot.urdf").write_text(load_description())  # the robot of this run, for RViz / Foxglove
    settings = node_parameters("trial.yaml", "trial_executive")
    recorder = Recorder(output / "trial", deferred=True)  # a rosbag2 bag: trial/metadata.yaml, trial/trial_0.mcap
    run_info = {"mode": mode, "processes": bool(args.processes), "executor": args.executor}
    # lockstep: /clock every Nth cycle only (the state-triggered drivers take their time from the states)
    overrides: dict[str, dict[str, Any]] = (
        {"sim_backend": {"lockstep_clock_every": int(settings["lockstep_clock_every"])}} if mode == "lockstep" else {})
    engine = args.engine or trial.engine or str(settings["engine"])
    if mode != "hardware":
        overrides.setdefault("sim_backend", {})["engine"] = engine
        run_info["engine"] = engine
    # The backend starts paused in lockstep: the executive resumes it once its goals are placed.
    bringup = Bringup(mode=mode, processes=args.processes, executor=args.executor,
                      log_dir=output / "logs" if args.processes else None, log_level="warn" if args.quiet else None,
                      overrides=overrides, paused=mode == "lockstep", ros_args=node_args.ros_args)
    holder: dict[str, TrialExecutive] = {}

    def make_executive(ctx: Any) -> TrialExecutive:
        holder["x"] = TrialExecutive(trial, arm, recorder, simulation=mode != "hardware", run_info=run_info,
                                     quiet=args.quiet, paused_start=mode == "lockstep", hold=not args.no_hold,
                                     context=ctx)
        return holder["x"]

    say = (lambda s: None) if args.quiet else (lambda s: print(s, file=sys.stderr, flush=True))
    status, failed_phase, message = "failed", None, ""
    wall0 = time.monotonic()
    sim0: int | None = None
    try:
        say(f"[start] trial {trial.name} ({mode}{', one process per node' if args.processes else ''}); "
            f"{domain_description(domain)}; output {output}")
        try:
            bringup.start([make_executive])
        except (ValueError, ConfigError, ParameterException) as exc:  # a node refused its parameters
            raise TrialFailure("ready", f"a node could not start: {exc}") from exc
        exe = holder["x"]
        deadline = time.monotonic() + settings["ready_timeout"]
        failed_phase = "ready"
        missing = ["the planner service", "the reach action", "the grasp action", "joint states"]
        while time.monotonic() < deadline:
            missing = [what for what, ok in (
                (f"the planner service {settings['planner_service']}", exe.plan_client.service_is_ready()),
                (f"the reach action {settings['reach_action']}", exe.reach_client.server_is_ready()),
                (f"the grasp action {settings['grasp_action']}", exe.grasp_client.server_is_ready()),
                (f"the scene service {settings['set_object_service']}",
                 mode == "hardware" or exe.scene_client.service_is_ready()),
                (f"the backend's parameter service {settings['sim_parameters_service']}",
                 mode != "lockstep" or exe.sim_params_client.service_is_ready()),
                ("joint states on /manus/joint_states and /dlr_hand/joint_states", exe.have_states()),
                ("the drivers' first commands (each driver's own joint states)", exe.drivers_commanding())) if not ok]
            dead = bringup.dead_processes()
            if dead:
                raise TrialFailure("ready", f"node process(es) exited: {', '.join(dead)} (logs in {output / 'logs'})")
            if not missing:
                break
            time.sleep(0.02)
        if missing:
            raise TrialFailure("ready", f"not ready within {settings['ready_timeout']:.0f} s: waiting for "
                               + "; ".join(missing))
        startup = time.monotonic() - wall0
        say(f"[ready] all nodes up after {startup:.1f} s")
        wall0 = time.monotonic()
        run_info["startup_s"] = round(startup, 3)
        sim0 = exe.now_ns()
        task: Future = bringup.executor_obj.create_task(exe.run_trial_task)
        while not task.done():
            time.sleep(0.005)
            if time.monotonic() > exe.phase.deadline:
                raise TrialFailure(exe.phase.name, "timed out (no answer from the node in charge of this phase)")
            dead = bringup.dead_processes()
            if dead:
                raise TrialFailure(exe.phase.name, f"node process(es) exited: {', '.join(dead)}")
            if bringup.error is not None:
                raise TrialFailure(exe.phase.name, f"executor error: {bringup.error!r}")
            if exe.sim_failure is not None:   # the backend stopped the simulation (ERROR on /diagnostics)
                raise TrialFailure(exe.phase.name, exe.sim_failure)
        outcome = task.result()
        if isinstance(outcome, BaseException):
            raise outcome
        # The grasp result can overtake the last states and commands (one process per node): let
        # the recording catch up with the trial's end, so that the report holds all of it.
        drain = time.monotonic() + settings["drain_timeout"]
        while exe.end_ns is not None and not exe.recorded_through(exe.end_ns) and time.monotonic() < drain:
            time.sleep(0.005)
        status, failed_phase, message = "success", None, "every phase succeeded"
    except TrialFailure as f:
        failed_phase, message = f.phase, f.message
    except KeyboardInterrupt:
        message = "interrupted"
        failed_phase = holder["x"].phase.name if "x" in holder else "ready"
    finally:
        wall = time.monotonic() - wall0
        bringup.halt()
        exe_node = holder.get("x")
        if exe_node is not None and status == "success" and mode != "hardware" and engine == "mujoco":
            # after the trial's wall time: the MuJoCo model as MJCF and, where EGL renders, grasp.png
            from grasp_trial.scene_model import scene_files

            exe_node.event("scene_model", **scene_files(output, overrides.get("sim_backend", {}), trial,
                                                        exe_node.events.get("hold", {}).get("grasp_state")),
                           publish=False)
        if exe_node is not None:
            sim = (exe_node.now_ns() - sim0) / 1e9 if sim0 is not None else float("nan")
            run_info.update({"wall_s": round(wall, 3), "trial_time_s": round(sim, 3),
                             "real_time_factor": round(sim / wall, 2) if wall > 0 and math.isfinite(sim) else None})
            exe_node.event("end", status=status, failed_phase=failed_phase, message=message, run=run_info,
                           publish=False)
        bringup.stop()
        recorder.close()
    if failed_phase:
        print(f"reach-and-grasp: FAILED in phase '{failed_phase}': {message}", file=sys.stderr)
    say(f"[report] from {recorder.bag}")
    write_report(recorder.bag, output, plots=not args.no_plots, quiet=False)  # -q: the report, without progress lines
    motion = (f" (reach to grasp: {run_info['motion_sim_s']} s sim in {run_info['motion_wall_s']} s wall)"
              if run_info.get("motion_wall_s") is not None and run_info.get("motion_sim_s") is not None else "")
    say(f"[done] {status}; wall {run_info.get('wall_s')} s, sim {run_info.get('trial_time_s')} s{motion}; "
        f"files in {output}")
    return EXIT_OK if status == "success" else EXIT_FAILED


def _report(argv: list[str]) -> int:
    p = argparse.ArgumentParser(prog="reach-and-grasp report",
                                description="Rebuild a trial's report (JSON, Markdown, plots) from its recording.")
    p.add_argument("recording", type=Path, help="the run's bag (RUN/trial) or its MCAP file (RUN/trial/trial_0.mcap)")
    p.add_argument("--output", type=Path, default=None, help="folder to write into (default: the recording's folder)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.add_argument("--json", action="store_true", help="print the report as JSON instead of Markdown")
    args = p.parse_args(argv)
    from grasp_trial.recording import mcap_of, run_folder

    try:
        recording = mcap_of(args.recording)
    except (OSError, ValueError) as exc:
        print(f"reach-and-grasp report: {exc}", file=sys.stderr)
        return EXIT_USAGE
    if not recording.is_file():
        print(f"reach-and-grasp report: no such file: {recording}", file=sys.stderr)
        return EXIT_USAGE
    report = write_report(recording, args.output or run_folder(args.recording), plots=not args.no_plots,
                          quiet=args.json)
    if args.json:
        from grasp_trial.report import report_json

        print(report_json(report))
    return EXIT_OK if report.get("status") == "success" else EXIT_FAILED


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        if argv and argv[0] == "report":
            return _report(argv[1:])
        if argv and argv[0] == "run":
            argv = argv[1:]
        own, ros_args = split_ros_args(argv)
        args = _parser().parse_args(own)
        return _run(args, ros_args)
    except ConfigError as exc:
        print(f"reach-and-grasp: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except SystemExit as exc:  # argparse
        return int(exc.code) if isinstance(exc.code, int) else EXIT_USAGE


if __name__ == "__main__":
    sys.exit(main())


"""``grasp-plan``: plan a cylindrical grasp from the command line.

By default it calls the running planner node's PlanGrasp service (what ``ros2 service call`` does on
a full ROS 2 install); with ``--local`` it runs the same code in-process, with no ROS graph, from
the same ``config/`` defaults, so both give identical numbers (both print
:func:`grasp_planner.conversions.response_to_dict` of the response).

Exit status: 0 success, 1 the planner answered ``success: false``, 2 usage or configuration error,
3 no service answered within the timeout.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections.abc import Sequence
from typing import Any

from grasp_common.config import ConfigError, node_parameters
from grasp_common.hand_model import LONG_FINGERS

from grasp_planner.client import PARAMS_FILE

CLI_NAME = "grasp_plan"
EXIT_OK, EXIT_REFUSED, EXIT_USAGE, EXIT_NO_SERVICE = 0, 1, 2, 3


def build_parser(defaults: dict[str, Any]) -> argparse.ArgumentParser:
    """The command line; ``defaults`` are the ``grasp_plan`` parameters of ``config/planner.yaml``."""
    p = argparse.ArgumentParser(
        prog="grasp-plan",
        description="Plan a cylindrical power grasp (Cordella et al.) with the grasp planner: calls the node's "
                    "PlanGrasp service, or runs the planner in-process with --local.",
        epilog="exit status: 0 success, 1 the planner refused (success false), 2 usage error, "
               "3 no service answered within the timeout",
    )
    p.add_argument("--radius", type=float, required=True, metavar="R", help="cylinder radius, m")
    p.add_argument("--position", type=float, nargs=3, required=True, metavar=("X", "Y", "Z"),
                   help="the cylinder's centre: the axis point at the middle finger's closing height, m")
    p.add_argument("--axis", type=float, nargs=3, default=[0.0, 0.0, 1.0], metavar=("UX", "UY", "UZ"),
                   help="the cylinder's axis direction (default 0 0 1: upright)")
    p.add_argument("--height", type=float, default=0.0, metavar="H",
                   help="cylinder height, m (markers only; default 0 = unknown)")
    p.add_argument("--frame", default="", metavar="ID", help="frame of the position and axis (default: the "
                   "planner's world frame)")
    p.add_argument("--alpha", choices=("fixed", "free"), default="",
                   help="alpha fixed by the object's axis, or optimized (default: the planner's setting)")
    p.add_argument("--fingers", default=None, metavar="LIST",
                   help=f"comma-separated fingers of the objective's sum, among {','.join(LONG_FINGERS)} "
                        "(default: the planner's setting)")
    p.add_argument("--formulation", choices=("paper", "coupled"), default="",
                   help="paper: the paper's chain (links tangent, DIP = PIP afterwards); coupled: DIP = PIP and no "
                        "link inside the object in the optimization (default: the planner's setting)")
    p.add_argument("--mu", type=float, default=None, metavar="MU",
                   help="friction coefficient of the grasp quality, >= 0 (default: the planner's quality.mu)")
    p.add_argument("--json", action="store_true", help="print one JSON object (SI units, radians)")
    p.add_argument("--local", action="store_true",
                   help="plan in this process with the config/ defaults, without ROS")
    p.add_argument("--timeout", type=float, default=float(defaults["timeout"]), metavar="S",
                   help="seconds to wait for the service and its answer (default %(default)s)")
    p.add_argument("--service", default=str(defaults["service"]), metavar="NAME",
                   help="the PlanGrasp service to call (default %(default)s)")
    return p


def call_service(request: Any, service: str, timeout: float, qos_depth: int, resend_after: float) -> Any | None:
    """Call a PlanGrasp service; return its response, or None when none came within ``timeout`` s.

    ``qos_depth``: history depth of the client (see :func:`grasp_planner.client.service_qos`);
    ``resend_after``: s after which an unanswered request is sent again (planning is idempotent).
    """
    import rclpy
    from grasp_common.ros import call_with_resend
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    from grasp_interfaces.srv import PlanGrasp
    from grasp_planner.client import service_qos

    context = Context()
    rclpy.init(args=[], context=context)
    node = rclpy.create_node(f"{CLI_NAME}_{os.getpid()}", context=context, start_parameter_services=False)
    executor = SingleThreadedExecutor(context=context)
    try:
        executor.add_node(node)
        client = node.create_client(PlanGrasp, service, qos_profile=service_qos(qos_depth))
        return call_with_resend(client, executor, request, timeout, resend_after)
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def _deg(x: float | None, fmt: str = "7.2f") -> str:
    return "-" if x is None else format(math.degrees(x), fmt)


def _mm(x: float | None, fmt: str = "8.2f") -> str:
    return "-" if x is None else format(x * 1000.0, fmt)


def format_table(result: dict[str, Any]) -> str:
    """Human-readable summary of :func:`~grasp_planner.conversions.response_to_dict`'s output."""
    lines = [("plan: success" if result["success"] else "plan: FAILED") + f" - {result['message']}"]
    if result["cmc_m"] is not None:
        x, y, z = result["cmc_m"]
        margin = result["reach_margin_m"]
        lines += [
            f"CMC in {result['frame_id']} (mm): x {_mm(x, '.2f')}  y {_mm(y, '.2f')}  z {_mm(z, '.2f')}",
            f"alpha {_deg(result['alpha_rad'], '.2f')} deg   d {_mm(result['axis_distance_m'], '.2f')} mm   "
            f"objective {_mm(result['objective_m'], '.3f')} mm   "
            f"reachable {'yes' if result['reachable'] else 'NO'} (margin {_mm(margin, '.1f')} mm)",
            "",
            f"formulation {result['formulation']}   feasible {'yes' if result['feasible'] else 'NO'}",
            "",
            "finger      MCP     PIP     DIP   tip clearance   DIP tangent   link clearance (prox, mid, dist)",
            "            deg     deg     deg              mm           deg                                mm",
        ]
        joints = result["joints"]
        for f in LONG_FINGERS:
            fg = result["fingers"].get(f, {})
            lines.append(
                f"{f:<8}{_deg(joints.get(f'{f}_mcp'))} {_deg(joints.get(f'{f}_pip'))} {_deg(joints.get(f'{f}_dip'))}"
                f"  {_mm(fg.get('tip_clearance_m'), '14.1f')}  {_deg(fg.get('dip_geometric_rad'), '12.1f')}"
                f"   {' '.join(_mm(v, '7.2f') for v in fg.get('link_clearance_m', []))}")
        lines.append("")
        lines.append("contacts (point in mm, normal out of the object):")
        for c in result["contacts"]:
            px, py, pz = c["point_m"]
            nx, ny, nz = c["normal"]
            lines.append(f"  - {c['finger']:<7} {c['link']:<9} ({_mm(px, '.2f')}, {_mm(py, '.2f')}, {_mm(pz, '.2f')})  "
                         f"n ({nx:.3f}, {ny:.3f}, {nz:.3f})")
        q = result["quality"]
        lines.append(f"quality (mu {q['mu']:g}, torque scale {_mm(q['torque_scale_m'], '.1f')} mm): epsilon "
                     f"{q['epsilon']:.4f}, volume {q['volume']:.4g}, force closure {'yes' if q['force_closure'] else 'no'}")
        lines.append("")
        lines.append("limit violations: " + (", ".join(result["limit_violations"]) or "none"))
        lines.append("warnings:" + ("" if result["warnings"] else " none"))
        lines += [f"  - {w}" for w in result["warnings"]]
        lines.append(f"solve time {_mm(result['solve_time_s'], '.2f')} ms "
                     f"({result['iterations']} iterations, {result['evaluations']} evaluations)")
    return "\n".join(lines)


def _print(result: dict[str, Any], as_json: bool) -> None:
    print(json.dumps(result) if as_json else format_table(result), flush=True)


def main(argv: Sequence[str] | None = None) -> int:
    """Console script ``grasp-plan``; returns the exit status."""
    try:
        defaults = node_parameters(PARAMS_FILE, CLI_NAME)
    except ConfigError as exc:
        print(f"grasp-plan: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    parser = build_parser(defaults)
    try:
        args = parser.parse_args(list(argv) if argv is not None else None)
    except SystemExit as exc:  # argparse: --help (0) or a usage error (2)
        return int(exc.code) if isinstance(exc.code, int) else EXIT_USAGE
    if not (math.isfinite(args.timeout) and args.timeout >= 0.0):
        print(f"grasp-plan: error: --timeout must be a number of seconds >= 0, got {args.timeout}", file=sys.stderr)
        return EXIT_USAGE
    fingers = [] if args.fingers is None else [f.strip() for f in args.fingers.split(",")]

    from grasp_planner.conversions import make_request, response_to_dict

    try:
        request = make_request(args.position, args.radius, axis=args.axis, frame_id=args.frame,
                               alpha_mode=args.alpha, fingers=fingers, height=args.height,
                               formulation=args.formulation, mu=args.mu)
    except ValueError as exc:
        print(f"grasp-plan: error: --axis: {exc}", file=sys.stderr)
        return EXIT_USAGE

    if args.local:
        from grasp_planner.service import PlannerService

        try:
            service = PlannerService.from_defaults()
        except (ConfigError, ValueError) as exc:
            print(f"grasp-plan: error: {exc}", file=sys.stderr)
            return EXIT_USAGE
        response = service.handle(request).response
    else:
        response = call_service(request, args.service, args.timeout, int(defaults["qos_depth"]),
                                float(defaults["resend_after"]))
        if response is None:
            msg = (f"no answer from the service {args.service} (grasp_interfaces/srv/PlanGrasp) within "
                   f"{args.timeout:g} s: is grasp_planner_node running with the same ROS_DOMAIN_ID "
                   f"({os.environ.get('ROS_DOMAIN_ID', 'unset: 0')})? Or plan with --local.")
            print(f"grasp-plan: {msg}", file=sys.stderr)
            if args.json:
                from grasp_planner.conversions import failure_response

                _print(response_to_dict(failure_response(msg)), True)
            return EXIT_NO_SERVICE
    result = response_to_dict(response)
    _print(result, args.json)
    return EXIT_OK if result["success"] else EXIT_REFUSED


if __name__ == "__main__":
    sys.exit(main())

"""``grasp-plan`` and the planner node across processes (one node subprocess for this module)."""

from __future__ import annotations

import json
import math
import os
import subprocess
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from grasp_common.hand_model import JOINT_NAMES, LONG_FINGERS, load_hand
from grasp_planner.contacts import analyse
from grasp_planner.conversions import make_request
from grasp_planner.planner import plan_grasp
from grasp_planner.settings import load_planner_config
from support.planner_ros import CASE_A_CENTER, CASE_A_RADIUS, PlanClient, PlannerProcess, run_cli
from support.processes import run_main as in_process

from grasp_planner import cli

HAND = load_hand()
CFG = load_planner_config()
CASE_A = ["--radius", str(CASE_A_RADIUS), "--position", *map(str, CASE_A_CENTER)]


@pytest.fixture(scope="module")
def context() -> Iterator[Any]:
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(context=ctx, domain_id=int(os.environ["ROS_DOMAIN_ID"]))
    try:
        yield ctx
    finally:
        rclpy.try_shutdown(context=ctx)


@pytest.fixture(scope="module")
def node(context: Any, tmp_path_factory: pytest.TempPathFactory) -> Iterator[PlannerProcess]:
    """``grasp_planner_node`` as a subprocess, answering (checked) before the tests start."""
    proc = PlannerProcess(tmp_path_factory.mktemp("planner") / "node.log")
    client = PlanClient(context, name="readiness_probe")
    try:
        client.wait(timeout=60.0)
        assert client.call(make_request(CASE_A_CENTER, CASE_A_RADIUS)).success
        yield proc
    finally:
        client.close()
        code = proc.stop()
        assert code == 0, f"node exited with {code}:\n{proc.output()}"


def run_main(*args: str) -> subprocess.CompletedProcess[str]:
    """``grasp-plan``'s ``main`` in this process (each test still runs the console script itself at
    least once)."""
    return in_process(cli.main, "grasp-plan", args)


def json_of(out: str) -> dict[str, Any]:
    data = json.loads(out)
    assert isinstance(data, dict)
    return data


def test_case_a_through_grasp_plan_equals_the_library(node: PlannerProcess) -> None:
    res = run_cli(*CASE_A, "--json")
    assert res.returncode == 0, res.stderr
    d = json_of(res.stdout)
    ref = plan_grasp(HAND, CASE_A_CENTER, (0.0, 0.0, 1.0), CASE_A_RADIUS, config=CFG)
    assert d["success"] is True and d["reachable"] is True
    assert d["cmc_m"] == ref.cmc_world.tolist()
    assert d["hand_orientation_xyzw"] == ref.orientation_xyzw.tolist()
    assert (d["alpha_rad"], d["objective_m"]) == (ref.alpha, ref.objective)
    assert list(d["joints"]) == list(JOINT_NAMES) and list(d["joints"].values()) == ref.joint_positions()
    clear = analyse(HAND, ref, CFG.contact_tolerance, 0.0, CFG.mu, CFG.friction_edges).clearance
    for k, f in enumerate(LONG_FINGERS):
        assert d["fingers"][f] == {"tip_clearance_m": ref.fingers[f].tip_clearance,
                                   "dip_geometric_rad": ref.fingers[f].dip_geometric,
                                   "link_clearance_m": clear[k].tolist()}
    assert d["limit_violations"] == [] and (d["iterations"], d["evaluations"]) == (ref.iterations, ref.evaluations)
    assert d["solve_time_s"] > 0
    assert d["cmc_m"] == pytest.approx([-0.1059, -0.1483, -0.0100], abs=5e-5)  # design note, case A


def _without_time(out: str) -> str:
    d = json_of(out)
    d.pop("solve_time_s")
    return json.dumps(d)


CASES = [
    CASE_A,
    # case C: limit violations reported
    ["--radius", "0.0158", "--position", "-0.051", "-0.257", "0"],
    # tilted axis in the palm plane, Table I's finger set, the world frame's alias
    ["--radius", "0.03", "--position", "0.02", "-0.2", "0.001", "--axis", "0", "-0.3", "1",
     "--fingers", "little", "--frame", "manus_base"],
    # alpha free: out of the planar arm's reach (exit 1 both ways)
    [*CASE_A, "--alpha", "free", "--fingers", "index,middle"],
    # refused outright
    ["--radius", "0.02", "--position", "-0.051", "-0.257", "0", "--fingers", "index,thumb"],
]


def test_local_and_service_agree_to_the_last_digit(node: PlannerProcess, capsys: pytest.CaptureFixture[str]) -> None:
    local_process = run_cli(*CASES[0], "--json", "--local")
    for k, args in enumerate(CASES):
        service = run_cli(*args, "--json") if k == 0 else run_main(*args, "--json")
        assert service.returncode in (0, 1), service.stderr
        code = cli.main([*args, "--json", "--local"])
        local = capsys.readouterr().out
        assert code == service.returncode, args
        assert _without_time(local) == _without_time(service.stdout), args
        if k == 0:
            assert local_process.returncode == 0
            assert _without_time(local_process.stdout) == _without_time(service.stdout)
    assert json_of(local)["limit_violations"] == [] and "thumb" in json_of(local)["message"]


def test_exit_status_and_messages(node: PlannerProcess, capsys: pytest.CaptureFixture[str]) -> None:
    refused = run_cli("--radius", "-0.01", "--position", *map(str, CASE_A_CENTER))
    assert refused.returncode == 1 and "radius must be > 0" in refused.stdout
    far = run_main("--radius", "0.02", "--position", "-0.6", "-0.257", "0", "--json")
    assert far.returncode == 1 and "out of reach by" in json_of(far.stdout)["message"]
    nobody = run_cli(*CASE_A, "--service", "/nobody/plan_grasp", "--timeout", "0.5", "--json")
    assert nobody.returncode == 3
    assert "/nobody/plan_grasp" in nobody.stderr and "0.5 s" in nobody.stderr
    assert json_of(nobody.stdout)["success"] is False
    for args in (["--position", "0", "0", "0"], [*CASE_A, "--alpha", "sideways"], [*CASE_A, "--axis", "0", "0", "0"],
                 [*CASE_A, "--timeout", "-1"], ["--radius", "x", "--position", "0", "0", "0"]):
        assert cli.main([*args, "--local"]) == 2, args
        assert "error" in capsys.readouterr().err
    assert cli.main(["--help"]) == 0 and "--local" in capsys.readouterr().out


def test_human_output(node: PlannerProcess) -> None:
    res = run_cli(*CASE_A)
    assert res.returncode == 0, res.stderr
    out = res.stdout
    assert "CMC in world (mm): x -105.90  y -148.30  z -10.00" in out
    assert "alpha 0.00 deg" in out and "d 108.70 mm" in out and "reachable yes" in out
    rows = {line.split()[0]: line.split() for line in out.splitlines() if line.split()[:1] in [[f] for f in LONG_FINGERS]}
    ref = plan_grasp(HAND, CASE_A_CENTER, (0.0, 0.0, 1.0), CASE_A_RADIUS, config=CFG)
    for f in LONG_FINGERS:
        mcp, pip, dip, tip = (float(v) for v in rows[f][1:5])
        assert mcp == pytest.approx(math.degrees(ref.joints[f"{f}_mcp"]), abs=0.006)
        assert pip == pytest.approx(math.degrees(ref.joints[f"{f}_pip"]), abs=0.006) and dip == pip
        assert tip == pytest.approx(ref.fingers[f].tip_clearance * 1000, abs=0.06)
    assert "limit violations: none" in out and "penetrate" in out and "solve time" in out


def test_concurrent_clients_each_get_their_own_answer(node: PlannerProcess, context: Any) -> None:
    """8 clients at once, 25 requests each, alternating objects: none is lost and every response is
    its own request's plan. Each answer carries its grasp quality (a 6-D convex hull, ~20 ms), so
    1,600 full plans would take minutes on 2 cores; that 8 x 200 requests sent at once lose none is
    test_grasp_planner_safety's flood (requests the planner refuses at once: the queue is under test)."""
    n_clients, n_requests = 8, 25
    radii = (0.015, 0.02, 0.025, 0.03)

    def obj(k: int, i: int) -> tuple[tuple[float, float, float], float]:
        return (-0.05 + 0.004 * k, -0.26 + 0.0002 * i, 0.0), radii[(k + i) % len(radii)]

    expected = {(k, i): plan_grasp(HAND, obj(k, i)[0], (0.0, 0.0, 1.0), obj(k, i)[1], config=CFG)
                for k in range(n_clients) for i in range(n_requests)}
    clients = [PlanClient(context, name=f"concurrent_{k}") for k in range(n_clients)]
    answers: dict[tuple[int, int], Any] = {}
    errors: list[BaseException] = []
    start = threading.Barrier(n_clients)

    def run(k: int) -> None:
        try:
            clients[k].wait()
            start.wait(timeout=30.0)
            for i in range(n_requests):
                pos, r = obj(k, i)
                req = make_request(pos, r)
                req.object_pose.header.stamp.sec, req.object_pose.header.stamp.nanosec = k, i
                answers[(k, i)] = clients[k].call(req, timeout=30.0)
        except BaseException as exc:  # reported below
            errors.append(exc)

    threads = [threading.Thread(target=run, args=(k,)) for k in range(n_clients)]
    try:
        for t in threads:
            t.start()
        for t in threads:
            t.join(timeout=900.0)
    finally:
        for c in clients:
            c.close()
    assert not errors, errors[0]
    assert len(answers) == n_clients * n_requests  # none lost
    for (k, i), resp in answers.items():
        ref = expected[(k, i)]
        assert resp.success, resp.message
        assert (resp.cmc_pose.header.stamp.sec, resp.cmc_pose.header.stamp.nanosec) == (k, i)
        p = resp.cmc_pose.pose.position
        assert [p.x, p.y, p.z] == ref.cmc_world.tolist(), (k, i)
        assert list(resp.joint_state.position) == ref.joint_positions(), (k, i)
    assert node.alive()


def test_node_help_and_bad_parameters(tmp_path: Path) -> None:
    from support.planner_ros import BIN
    from support.processes import ros_environment

    out = subprocess.run([str(BIN / "grasp_planner_node"), "--help"], capture_output=True, text=True, timeout=60,
                         env=ros_environment())
    assert out.returncode == 0 and "alpha_mode" in out.stdout
    bad = subprocess.run([str(BIN / "grasp_planner_node"), "--ros-args", "-p", "alpha_mode:=sideways"],
                         capture_output=True, text=True, timeout=60, env=ros_environment())
    assert bad.returncode == 2 and "alpha_mode" in bad.stderr


def test_coupled_json_local_and_service_agree(node: PlannerProcess) -> None:
    args = [*CASE_A, "--formulation", "coupled", "--mu", "0.4", "--json"]
    served = json_of(run_cli(*args).stdout)
    local = json_of(run_main(*args, "--local").stdout)
    for d in (served, local):
        d.pop("solve_time_s")
    assert served == local
    d = served
    assert d["success"] is True and d["formulation"] == "coupled" and d["feasible"] is True
    assert d["contacts"][0]["finger"] == "palm" and d["contacts"][0]["link"] == "palm"
    links = {(c["finger"], c["link"]) for c in d["contacts"]}
    for f in LONG_FINGERS:
        assert len(d["fingers"][f]["link_clearance_m"]) == 3
        assert min(d["fingers"][f]["link_clearance_m"]) >= -1e-9
        assert any((f, link) in links for link in ("proximal", "middle", "distal"))
    for c in d["contacts"]:
        assert math.isclose(math.hypot(*c["normal"]), 1.0, abs_tol=1e-12)
    q = d["quality"]
    assert q["mu"] == 0.4 and q["torque_scale_m"] == CASE_A_RADIUS and q["force_closure"] is True
    assert q["epsilon"] > 0.0 and q["volume"] > 0.0
    paper = json_of(run_main(*CASE_A, "--json", "--local").stdout)
    assert paper["formulation"] == "paper" and paper["feasible"] is False  # its fingertips overlap the object
    assert min(paper["fingers"]["index"]["link_clearance_m"]) < -0.005


@pytest.mark.parametrize("extra, message", [(["--mu", "-0.5"], "mu"), (["--mu", "nan"], "mu")])
def test_bad_mu_is_refused_by_the_planner(node: PlannerProcess, extra: list[str], message: str) -> None:
    for where in ([], ["--local"]):
        res = (run_cli if extra[-1] == "nan" and not where else run_main)(*CASE_A, *extra, "--json", *where)
        assert res.returncode == 1, res.stderr
        d = json_of(res.stdout)
        assert d["success"] is False and message in d["message"]


def test_unknown_formulation_in_a_request_is_refused() -> None:
    from grasp_planner.conversions import response_to_dict
    from grasp_planner.service import PlannerService

    service = PlannerService.from_defaults()
    d = response_to_dict(service.handle(make_request(CASE_A_CENTER, CASE_A_RADIUS, formulation="wrapped")).response)
    assert d["success"] is False and "unknown formulation 'wrapped'" in d["message"]
    assert response_to_dict(service.handle(make_request(CASE_A_CENTER, CASE_A_RADIUS)).response)["success"] is True

"""A service call from the shell loads only what it uses: neither the planner library nor scipy.

``grasp-plan`` (without ``--local``) and ``ros2w service call`` are run in a fresh interpreter up to
their "no service answered" exit, which takes every import of the calling path (request building,
rclpy, the service type, the client); the answer's printing imports nothing more.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from support.processes import ros_environment

HEAVY = ("scipy", "grasp_planner.planner", "grasp_planner.optimizer", "grasp_planner.service", "matplotlib")
CALLS = {
    "grasp-plan": "from grasp_planner.cli import main; code = main(['--radius', '0.0224', '--position', '-0.051', "
                  "'-0.257', '0', '--json', '--timeout', '0.5', '--service', '/no_such_planner'])",
    "ros2w": "from grasp_common.ros2w import main; code = main(['service', 'call', '/no_such_planner', "
             "'grasp_interfaces/srv/PlanGrasp', '{radius: 0.0224}', '--timeout', '0.5'])",
}


@pytest.mark.parametrize("name", list(CALLS))
def test_a_service_call_imports_no_planner_and_no_scipy(name: str) -> None:
    code = ("import io, json, sys, contextlib\n"
            "with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):\n"
            f"    {CALLS[name]}\n"
            f"print(json.dumps([code, sorted(m for m in sys.modules if m.startswith({HEAVY!r}))]))\n")
    res = subprocess.run([sys.executable, "-c", code], env=ros_environment(), capture_output=True, text=True,
                         timeout=120)
    assert res.returncode == 0, res.stderr
    exit_code, heavy = json.loads(res.stdout.strip().splitlines()[-1])
    assert exit_code in (1, 3), exit_code  # no service answered: the whole calling path ran
    assert heavy == [], f"{name} imported {heavy}"

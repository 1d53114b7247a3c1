"""``grasp_trial.testing``: a lab's own pytest file, outside the repository, plans, reaches and grasps with its fixtures alone."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

LAB_CONFTEST = 'pytest_plugins = ["grasp_trial.testing"]\n'
LAB_TEST = '''
def test_plan_reach_and_grasp_case_a(sim_graph):
    plan = sim_graph.plan(radius=0.0224, position=(-0.051, -0.257, 0.0))
    assert plan.success, plan.message
    reach = sim_graph.reach(plan.cmc_pose.pose.position)
    assert reach.success, reach.message
    assert reach.final_error < 0.001
    grasp = sim_graph.grasp(plan.joint_state)
    assert grasp.success, grasp.message
    assert set(grasp.stopped_on_contact) == {"index", "middle", "ring", "little"}


def test_the_planner_alone(planner, ros_domain):
    plan = planner.plan(radius=0.0224, position=(-0.051, -0.257, 0.0), fingers=["little"])
    assert plan.success, plan.message
    assert [f.finger for f in plan.fingers if f.in_objective] == ["little"]
    assert 1 <= ros_domain <= 101
'''


def test_a_lab_test_file_outside_the_repository_runs_with_the_fixtures(tmp_path: Path) -> None:
    lab = tmp_path / "lab_tests"
    lab.mkdir()
    assert ROOT not in lab.resolve().parents
    (lab / "conftest.py").write_text(LAB_CONFTEST)
    (lab / "test_lab.py").write_text(LAB_TEST)
    env = {k: v for k, v in os.environ.items() if k not in ("ROS_DOMAIN_ID", "PYTEST_ADDOPTS", "PYTEST_XDIST_WORKER")}
    res = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-p", "no:xdist", str(lab)], cwd=lab, env=env, capture_output=True, text=True,
                         timeout=600)
    assert res.returncode == 0, res.stdout[-4000:] + res.stderr[-2000:]
    assert "2 passed" in res.stdout

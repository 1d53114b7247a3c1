"""``colcon build`` of ``src/`` as on a full ROS 2 install, and the installed planner node answering.

colcon (``colcon-common-extensions``, pinned in ``tools/colcon-requirements.lock``) lives in a
tools environment of its own, ``.venv-tools`` (made here when missing or out of date), never in
the suite's ``.venv``. It runs on the suite's interpreter with the tools on ``PYTHONPATH``, so that
the installed console scripts start that interpreter (the wheel venv is the underlay: ROS 2 and
the Python packages the nodes need). The build goes into a temporary workspace; the planner node
is started from its install tree the way ``ros2 run grasp_planner grasp_planner_node`` does (after
sourcing ``install/setup.sh``), finds ``config/`` through the ament index, and plans case A.

About 3-5 minutes: run by CI (``CI`` set) or with ``GRASP_COLCON_TEST=1``; a quick local
``scripts/test`` skips it.
"""

from __future__ import annotations

import hashlib
import os
import shlex
import subprocess
import sys
from pathlib import Path

import pytest
from grasp_planner.conversions import make_request
from grasp_planner.service import PlannerService
from support.planner_ros import CASE_A_CENTER, CASE_A_RADIUS, PlanClient
from support.processes import NodeProcess, ros_environment

ROOT = Path(__file__).resolve().parents[1]
VENV = Path(sys.prefix)
TOOLS = ROOT / ".venv-tools"
LOCK = ROOT / "tools" / "colcon-requirements.lock"

pytestmark = [
    pytest.mark.skipif(not (os.environ.get("CI") or os.environ.get("GRASP_COLCON_TEST")),
                       reason="the colcon build takes minutes: CI runs it, or set GRASP_COLCON_TEST=1"),
    pytest.mark.xdist_group("colcon"),
]


def _tools_site() -> Path:
    """The site-packages of ``.venv-tools``, installed from the lock (again when the lock changed)."""
    stamp = TOOLS / ".lock-sha256"
    digest = hashlib.sha256(LOCK.read_bytes()).hexdigest()
    if not (stamp.is_file() and stamp.read_text() == digest):
        subprocess.run(["python3", "-m", "venv", "--clear",
                        str(TOOLS)], check=True, timeout=600)
        subprocess.run([str(TOOLS / "bin" / "pip"), "install", "--disable-pip-version-check", "-q", "-r", str(LOCK)],
                       check=True, timeout=1200)
        stamp.write_text(digest)
    (site,) = (TOOLS / "lib").glob("python3*/site-packages")
    return site


def _sourced(install: Path, command: str) -> list[str]:
    """``command`` in a shell that sourced the install tree's setup script, as a ROS user runs things."""
    return ["bash", "-c", f". {shlex.quote(str(install / 'setup.sh'))} && {command}"]


def test_colcon_builds_src_and_the_installed_planner_plans_case_a(tmp_path: Path, module_ros_context: object) -> None:
    ws = tmp_path / "ws"
    env = dict(os.environ)
    env.update(AMENT_PREFIX_PATH=str(VENV), CMAKE_PREFIX_PATH=str(VENV), PYTHONPATH=str(_tools_site()),
               PATH=f"{VENV / 'bin'}{os.pathsep}{env.get('PATH', '')}")
    # colcon-cmake runs make with -jN -lN (N = CPUs): with the suite's other worker beside it the
    # load average stays above N, so -l made make compile one file at a time. -jN alone keeps the
    # same parallelism a developer's build has (a MAKEFLAGS of the user's own wins).
    env.setdefault("MAKEFLAGS", f"-j{len(os.sched_getaffinity(0))}")
    colcon = [sys.executable, "-c", "import sys; from colcon_core.command import main; sys.argv[0] = 'colcon'; "
              "sys.exit(main())"]
    build = subprocess.run(
        [*colcon, "--log-base", str(ws / "log"), "build", "--base-paths", str(ROOT / "src"),
         "--build-base", str(ws / "build"), "--install-base", str(ws / "install"),
         "--event-handlers", "console_direct-", "desktop_notification-",
         "--cmake-args", f"-DPython3_EXECUTABLE={sys.executable}", "-DBUILD_TESTING=OFF"],
        env=env, cwd=str(tmp_path), capture_output=True, text=True, timeout=2400)
    assert build.returncode == 0, build.stdout[-4000:] + build.stderr[-4000:]
    install = ws / "install"
    packages = ("grasp_interfaces", "grasp_common", "grasp_planner", "manus_driver", "dlr_hand_driver", "sim_backend",
                "grasp_trial")
    for pkg in packages:
        assert (install / pkg / "share" / pkg / "package.xml").is_file(), pkg
    assert (install / "grasp_common" / "share" / "grasp_common" / "config" / "planner.yaml").is_file()

    run_env = ros_environment()
    run_env.pop("GRASP_CONFIG_DIR", None)
    run_env["AMENT_PREFIX_PATH"] = str(VENV)
    run_env["PATH"] = f"{VENV / 'bin'}{os.pathsep}{run_env.get('PATH', '')}"
    # the installed code, and the config/ folder found through the ament index, not the source tree
    probe = subprocess.run(_sourced(install, "python -c 'import grasp_common.config as c, grasp_planner; "
                                    "print(c.config_dir()); print(c.__file__); print(grasp_planner.__file__)'"),
                           env=run_env, cwd=str(tmp_path), capture_output=True, text=True, timeout=300)
    assert probe.returncode == 0, probe.stderr
    lines = probe.stdout.split()
    assert lines[0] == str(install / "grasp_common" / "share" / "grasp_common" / "config"), probe.stdout
    assert all(line.startswith(str(install)) for line in lines), probe.stdout

    node = install / "grasp_planner" / "lib" / "grasp_planner" / "grasp_planner_node"  # where ros2 run looks
    assert node.is_file()
    proc = NodeProcess(_sourced(install, f"exec {shlex.quote(str(node))}"), run_env, tmp_path / "node.log")
    client = PlanClient(module_ros_context, name="colcon_probe")
    try:
        client.wait(timeout=120.0)
        request = make_request(CASE_A_CENTER, CASE_A_RADIUS)
        answer = client.call(request, timeout=120.0)
    finally:
        client.close()
        code = proc.stop()
    assert code == 0, proc.output()
    expected = PlannerService.from_defaults().handle(request).response
    assert answer.success and answer.message == expected.message
    assert list(answer.joint_state.position) == list(expected.joint_state.position)
    p, q = answer.cmc_pose.pose.position, expected.cmc_pose.pose.position
    assert (p.x, p.y, p.z) == (q.x, q.y, q.z)

"""Every package.xml declares what its package imports, under rosdep keys (what a rosdep user installs).

Run dependencies: every module a package's code imports (``import`` statements anywhere in it; a
``testing.py`` module of test helpers counts as test code), and
the message packages of the types its config names (the trial's recorded topics). Test
dependencies: the third-party and ROS packages the package's tests (``test/test_<package>_*.py``)
import. The suite's own Python packages are left out of the test dependencies: the tests at the
repository root run against all of them (declaring them would make cycles).
"""

from __future__ import annotations

import ast
import re
import sys
from pathlib import Path

import pytest
from grasp_common.config import node_parameters

ROOT = Path(__file__).resolve().parents[1]
SHARE = Path(sys.prefix) / "share"
PACKAGES = ("grasp_common", "grasp_planner", "manus_driver", "dlr_hand_driver", "sim_backend", "grasp_trial")
ROSDEP = {  # Python module -> rosdep key (rosdistro's rosdep/python.yaml)
    "numpy": "python3-numpy", "scipy": "python3-scipy", "yaml": "python3-yaml", "matplotlib": "python3-matplotlib",
    "mcap": "mcap-ros2-support", "mcap_ros2": "mcap-ros2-support", "pytest": "python3-pytest",
    "hypothesis": "python3-hypothesis", "rosbags": "python3-rosbags-pip", "yourdfpy": "python3-yourdfpy-pip",
    "mujoco": "python3-mujoco-pip", "OpenGL": "python3-opengl",
}


def _imports(paths: list[Path]) -> set[str]:
    mods: set[str] = set()
    for path in paths:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                mods |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                mods.add(node.module.split(".")[0])
    return mods - set(sys.stdlib_module_names)


def _keys(mods: set[str], exclude: set[str]) -> set[str]:
    """rosdep keys of imported modules; an import that is neither a ROS package nor mapped fails here."""
    keys = set()
    for m in sorted(mods - exclude):
        if m in ROSDEP:
            keys.add(ROSDEP[m])
        elif (SHARE / m / "package.xml").is_file() or (ROOT / "src" / m / "package.xml").is_file():
            keys.add(m)  # a ROS package: its name is its key
        else:
            pytest.fail(f"import of {m!r}: no rosdep key known (add it to ROSDEP with rosdistro's key)")
    return keys


def _declared(pkg: str) -> tuple[set[str], set[str]]:
    xml = (ROOT / "src" / pkg / "package.xml").read_text()
    run = set(re.findall(r"<(?:exec_depend|depend)>([^<]+)</", xml))
    test = set(re.findall(r"<test_depend>([^<]+)</", xml))
    return run, test


@pytest.mark.parametrize("pkg", PACKAGES)
def test_run_dependencies_are_declared(pkg: str) -> None:
    run, _ = _declared(pkg)
    code = [p for p in sorted((ROOT / "src" / pkg / pkg).glob("*.py")) if p.stem != "testing"]
    needed = _keys(_imports(code), {pkg})
    assert needed <= run, f"{pkg}/package.xml misses exec_depend {sorted(needed - run)}"


def test_the_recorded_types_packages_are_declared() -> None:
    run, _ = _declared("grasp_trial")
    topics = node_parameters("trial.yaml", "trial_executive")["record_topics"]
    needed = {entry.partition(":")[2].split("/")[0] for entry in topics} | {"std_msgs"}  # /trial/events
    assert needed <= run, f"grasp_trial/package.xml misses exec_depend {sorted(needed - run)}"


@pytest.mark.parametrize("pkg", PACKAGES)
def test_test_dependencies_are_declared(pkg: str) -> None:
    run, test = _declared(pkg)
    tests = sorted((ROOT / "test").glob(f"test_{pkg}_*.py"))
    assert tests, f"no tests of {pkg}"
    tests += sorted((ROOT / "src" / pkg / pkg).glob("testing.py"))  # helpers for tests, shipped in the package
    local = {p.stem for p in (ROOT / "test").glob("*.py")} | {"support", *PACKAGES}
    needed = _keys(_imports(tests), local)
    assert needed <= run | test, f"{pkg}/package.xml misses test_depend {sorted(needed - run - test)}"

"""Pure algorithm modules import no rclpy; every package keeps the layout colcon expects."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("grasp_common", "grasp_planner", "manus_driver", "dlr_hand_driver", "sim_backend", "grasp_trial")
# Modules that translate between ROS and the pure code (allowed to import rclpy or generated messages).
ROS_FACING = {"node", "ros", "cli", "service", "markers", "conversions", "executive", "bringup", "recording",
              "analysis", "responder", "__init__"}


def _modules() -> list[str]:
    out = []
    for pkg in PACKAGES:
        for path in sorted((ROOT / "src" / pkg / pkg).glob("*.py")):
            if path.stem not in ROS_FACING:
                out.append(f"{pkg}.{path.stem}")
    return out


def test_there_are_pure_modules_in_every_algorithm_package() -> None:
    mods = _modules()
    for pkg in ("grasp_common", "grasp_planner", "manus_driver", "dlr_hand_driver", "sim_backend", "grasp_trial"):
        assert any(m.startswith(pkg + ".") for m in mods), pkg


def test_pure_modules_do_not_import_rclpy() -> None:
    code = (
        "import importlib, sys, json\n"
        f"mods = {_modules()!r}\n"
        "for m in mods:\n"
        "    importlib.import_module(m)\n"
        "loaded = [m for m in ('rclpy', 'rclpy.node') if m in sys.modules]\n"
        "print(json.dumps(loaded))\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "[]", f"a pure module pulled in rclpy: {res.stdout}"


@pytest.mark.parametrize("pkg", PACKAGES)
def test_ament_python_layout(pkg: str) -> None:
    base = ROOT / "src" / pkg
    assert (base / "package.xml").is_file() and (base / "setup.py").is_file() and (base / "setup.cfg").is_file()
    assert (base / "resource" / pkg).is_file()
    xml = (base / "package.xml").read_text()
    assert "<build_type>ament_python</build_type>" in xml and 'format="3"' in xml


def test_interface_package_is_a_rosidl_package() -> None:
    xml = (ROOT / "src" / "grasp_interfaces" / "package.xml").read_text()
    assert "<member_of_group>rosidl_interface_packages</member_of_group>" in xml
    assert "rosidl_default_generators" in xml and "rosidl_default_runtime" in xml
    assert "rosidl_generate_interfaces" in (ROOT / "src" / "grasp_interfaces" / "CMakeLists.txt").read_text()


def test_lock_pins_only_ros_jazzy_names_exactly() -> None:
    for line in (ROOT / "requirements.lock").read_text().splitlines():
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        assert "==" in line, f"not an exact pin: {line}"
        name = line.split("==")[0].lower()
        assert not (name.startswith("ros-") and not name.startswith("ros-jazzy-")), f"bare ros-* name: {line}"

"""The URDF generated from config/, read back with a maintained URDF library (yourdfpy).

Its forward kinematics must be the project's own (the arm model's FK and flange, the fingers'
chains with abduction of the simulation's contact model) to 1e-9 m at random configurations.
"""

from __future__ import annotations

import io
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yourdfpy
from grasp_common.arm_model import load_arm
from grasp_common.config import node_parameters
from grasp_common.hand_model import FINGERS, JOINTS, LONG_FINGERS, load_hand
from grasp_common.urdf import JOINT_CONTRACT, load_description, load_settings, thumb_direction
from sim_backend.contact import ContactModel, ContactParameters

ARM, HAND = load_arm(), load_hand()
TEXT = load_description()
TOL = 1e-9  # m


def _robot(text: str = TEXT) -> yourdfpy.URDF:
    return yourdfpy.URDF.load(io.StringIO(text), build_scene_graph=True, load_meshes=False,
                              build_collision_scene_graph=False, load_collision_meshes=False)


ROBOT = _robot()


def test_every_contract_joint_under_its_name_with_the_hand_files_limits() -> None:
    joints = ROBOT.joint_map
    assert set(JOINT_CONTRACT) <= set(joints)
    assert len(JOINT_CONTRACT) == 22
    for name in ARM.joint_names:
        assert joints[name].type == "continuous"
    for f in FINGERS:
        for kind in JOINTS:
            j = joints[f"{f}_{kind}"]
            assert j.type == "revolute"
            lo, hi = HAND.joint_limits[kind]
            assert (j.limit.lower, j.limit.upper) == (lo, hi)
        dip = joints[f"{f}_dip"]
        assert dip.mimic is not None and dip.mimic.joint == f"{f}_pip"
        assert dip.mimic.multiplier == 1.0 and dip.mimic.offset == 0.0
    # the actuated joints are the contract's less the coupled DIPs
    assert set(ROBOT.actuated_joint_names) == set(JOINT_CONTRACT) - {f"{f}_dip" for f in FINGERS}


def test_link_collision_cylinders_are_the_thicknesses() -> None:
    for f in FINGERS:
        for link, length, radius in zip(("proximal", "middle", "distal"), HAND.a, HAND.t[1:], strict=True):
            (col,) = ROBOT.link_map[f"{f}_{link}"].collisions
            assert col.geometry.cylinder.radius == radius and col.geometry.cylinder.length == length
            assert np.allclose(col.origin[:3, 3], [0.0, 0.0, length / 2], atol=1e-15)
    (palm,) = ROBOT.link_map["hand_base"].collisions
    assert palm.geometry.box.size[0] == pytest.approx(2 * HAND.t[0], abs=1e-15)


def _world(p_h: np.ndarray, cmc: np.ndarray) -> np.ndarray:
    return cmc + p_h @ np.asarray(HAND.R_WH).T


def test_forward_kinematics_equals_the_projects_at_random_configurations() -> None:
    rng = np.random.default_rng(20261217)
    contact = ContactModel(HAND, _contact_parameters())
    lim = HAND.joint_limits
    worst = 0.0
    for _ in range(60):
        q_arm = rng.uniform(-math.pi, math.pi, 2)
        dof = np.stack([rng.uniform(*lim["abd"], 4), rng.uniform(*lim["mcp"], 4), rng.uniform(*lim["pip"], 4)], 1)
        cfg = {ARM.joint_names[0]: q_arm[0], ARM.joint_names[1]: q_arm[1]}
        for k, f in enumerate(LONG_FINGERS):
            cfg.update({f"{f}_abd": dof[k, 0], f"{f}_mcp": dof[k, 1], f"{f}_pip": dof[k, 2]})
        cfg.update({f"thumb_{j}": rng.uniform(*lim[j]) for j in ("abd", "mcp", "pip")})
        ROBOT.update_cfg(cfg)
        cmc = ARM.ee_to_cmc(ARM.fk(q_arm))
        hand_pose = ROBOT.get_transform("hand_base", "world")
        worst = max(worst, float(np.abs(hand_pose[:3, 3] - cmc).max()))
        assert np.allclose(hand_pose[:3, :3], HAND.R_WH, atol=1e-12, rtol=0.0)  # the five-bar keeps R_WH
        chains = contact.chains(dof)  # (4 fingers, MCP/PIP/DIP/TIP, 3) in H
        for k, f in enumerate(LONG_FINGERS):
            for i, link in enumerate(("base", "middle", "distal", "tip")):
                got = ROBOT.get_transform(f"{f}_{link}", "world")[:3, 3]
                worst = max(worst, float(np.abs(got - _world(chains[k, i], cmc)).max()))
    assert worst <= TOL, f"largest difference {worst:.3e} m"


def _contact_parameters() -> ContactParameters:
    """The backend's contact settings (the chains do not depend on them)."""
    p = node_parameters("sim_backend.yaml", "sim_backend")
    return ContactParameters(float(p["contact.margin"]), float(p["contact.erp"]), float(p["contact.report_distance"]))


def test_dip_follows_pip_and_abduction_zero_is_the_planners_plane() -> None:
    cfg = {j: 0.0 for j in ROBOT.actuated_joint_names}
    cfg.update(index_mcp=0.6, index_pip=0.9)
    ROBOT.update_cfg(cfg)
    assert ROBOT.cfg[ROBOT.actuated_joint_names.index("index_pip")] == 0.9
    tip = ROBOT.get_transform("index_tip", "hand_base")[:3, 3]
    assert np.allclose(tip, HAND.finger_fk("index", 0.6, 0.9, 0.9)[3], atol=TOL, rtol=0.0)


def test_the_thumb_is_mounted_as_the_hand_file_says() -> None:
    ROBOT.update_cfg({j: 0.0 for j in ROBOT.actuated_joint_names})
    base = ROBOT.get_transform("thumb_base", "hand_base")[:3, 3]
    tip = ROBOT.get_transform("thumb_tip", "hand_base")[:3, 3]
    assert np.allclose(base, load_settings().thumb_base, atol=1e-15)
    d = (tip - base) / np.linalg.norm(tip - base)
    assert np.allclose(d, thumb_direction(HAND), atol=1e-12)
    assert math.degrees(math.acos(d[2])) == pytest.approx(27.91, abs=1e-9)  # inclination to z_H
    assert math.degrees(math.atan2(d[1], d[0])) == pytest.approx(23.57, abs=1e-9)  # opposition in the xy-plane


def test_grasp_urdf_prints_it_and_refuses_a_bad_hand_file(tmp_path: Path) -> None:
    exe = str(Path(sys.executable).parent / "grasp-urdf")
    res = subprocess.run([exe], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0 and res.stdout == TEXT
    out = tmp_path / "robot.urdf"
    assert subprocess.run([exe, "-o", str(out)], capture_output=True, text=True, timeout=120).returncode == 0
    assert out.read_text() == TEXT
    bad = tmp_path / "hand.yaml"
    bad.write_text("name: x\n")
    res = subprocess.run([exe, "--hand-file", str(bad)], capture_output=True, text=True, timeout=120)
    assert res.returncode == 2 and res.stderr.startswith("grasp-urdf: error: ") and len(res.stderr.splitlines()) == 1


def test_the_backend_latches_it_on_robot_description(ros_context: Any, spin: Any) -> None:
    """A subscriber that comes late (transient local, as RViz's RobotModel subscribes) gets the same URDF."""
    from grasp_common.ros import LATCHED_QOS
    from rclpy.node import Node
    from sim_backend.node import SimBackendNode
    from std_msgs.msg import String
    from support.waiting import wait_for

    backend = SimBackendNode(context=ros_context)
    spin(backend)
    listener = Node("robot_description_listener", context=ros_context)
    got: list[str] = []
    listener.create_subscription(String, "/robot_description", lambda m: got.append(m.data), LATCHED_QOS)
    spin(listener)
    assert wait_for(lambda: got, 30.0)
    assert got[0] == TEXT
    assert _robot(got[0]).joint_map.keys() >= set(JOINT_CONTRACT)

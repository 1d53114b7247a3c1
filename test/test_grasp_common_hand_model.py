"""The hand model: loading and validating the YAML, forward kinematics, mirroring."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from grasp_common.config import ConfigError, resolve
from grasp_common.hand_model import FINGERS, JOINT_NAMES, JOINTS, LONG_FINGERS, load_hand

HAND = load_hand()


def test_joint_names_are_finger_major() -> None:
    assert len(JOINT_NAMES) == 20
    assert JOINT_NAMES[:4] == ("thumb_abd", "thumb_mcp", "thumb_pip", "thumb_dip")
    assert JOINT_NAMES[-1] == "little_dip"
    assert list(JOINT_NAMES) == [f"{f}_{j}" for f in FINGERS for j in JOINTS]


def test_default_hand_has_the_design_note_parameters() -> None:
    assert HAND.name == "DLR-HIT-Hand II"
    assert np.allclose(HAND.a, [0.055, 0.025, 0.025])
    assert np.allclose(HAND.t, [0.0325, 0.0169, 0.0136, 0.0136])
    assert HAND.finger_names == LONG_FINGERS
    expect = {"index": (0.0368, 0.108744, -5.0), "middle": (0.0100, 0.119044, 0.0),
              "ring": (-0.0168, 0.114044, 9.0), "little": (-0.043396, 0.095044, 9.0)}
    for name, (y, z, rho) in expect.items():
        f = HAND.fingers[name]
        assert np.allclose(f.mcp, [0.0, y, z])
        assert f.rho == pytest.approx(math.radians(rho))
    assert HAND.reference_finger == "middle" and HAND.y_ref == pytest.approx(0.010)
    assert HAND.limits_of("index_mcp") == pytest.approx((math.radians(5), math.radians(85)))
    assert HAND.limits_of("little_pip") == pytest.approx((math.radians(5), math.radians(65)))
    assert HAND.limits_of("thumb_abd") == pytest.approx((math.radians(-15), math.radians(15)))
    assert HAND.thumb_opposition == pytest.approx(math.radians(23.57))
    assert HAND.thumb_inclination == pytest.approx(math.radians(27.91))
    assert set(HAND.thumb_posture) == set(JOINTS)
    # R_WH: x_H = +x_W (palm faces +x_W), y_H = +z_W (index up), z_H = -y_W (fingers along -y_W).
    assert np.allclose(HAND.R_WH[:, 0], [1, 0, 0])
    assert np.allclose(HAND.R_WH[:, 1], [0, 0, 1])
    assert np.allclose(HAND.R_WH[:, 2], [0, -1, 0])


def test_unknown_joint_name_is_rejected() -> None:
    with pytest.raises(KeyError, match="unknown joint"):
        HAND.limits_of("index_knuckle")


def test_arrays_are_read_only() -> None:
    with pytest.raises(ValueError):
        HAND.a[0] = 1.0
    with pytest.raises(ValueError):
        HAND.fingers["index"].mcp[0] = 1.0


def test_finger_fk_straight_and_flexed() -> None:
    pts = HAND.finger_fk("middle", 0.0, 0.0, 0.0)
    assert pts.shape == (4, 3)
    mcp = HAND.fingers["middle"].mcp
    assert np.allclose(pts[:, 2] - mcp[2], [0.0, 0.055, 0.080, 0.105])
    assert np.allclose(pts[:, :2], mcp[:2])
    # MCP flexed 90 deg: the proximal link points along +x_H (toward the palmar side).
    pts = HAND.finger_fk("middle", math.pi / 2, 0.0, 0.0)
    assert np.allclose(pts[1] - pts[0], [0.055, 0.0, 0.0], atol=1e-15)
    # An inclined finger moves across the palm as it flexes: index (rho = -5 deg) toward -y.
    pts = HAND.finger_fk("index", math.pi / 2, 0.0, 0.0)
    d = pts[1] - pts[0]
    assert d[1] < 0 and math.atan2(d[1], d[0]) == pytest.approx(math.radians(-5.0))


def test_finger_fk_is_vectorized_planar_and_rigid() -> None:
    rng = np.random.default_rng(3)
    q = rng.uniform(0.0, 1.5, size=(5, 7, 3))
    for name in LONG_FINGERS:
        pts = HAND.finger_fk(name, q[..., 0], q[..., 1], q[..., 2])
        assert pts.shape == (5, 7, 4, 3)
        lengths = np.linalg.norm(np.diff(pts, axis=-2), axis=-1)
        assert np.allclose(lengths, HAND.a)
        rho = HAND.fingers[name].rho
        normal = np.array([-math.sin(rho), math.cos(rho), 0.0])  # z_H x h
        assert np.allclose((pts - HAND.fingers[name].mcp) @ normal, 0.0, atol=1e-15)
        single = HAND.finger_fk(HAND.fingers[name], q[2, 3, 0], q[2, 3, 1], q[2, 3, 2])
        assert np.allclose(single, pts[2, 3])


def test_mirrored_flips_y_and_inclinations() -> None:
    m = HAND.mirrored()
    for name in LONG_FINGERS:
        assert np.allclose(m.fingers[name].mcp, HAND.fingers[name].mcp * [1, -1, 1])
        assert m.fingers[name].rho == -HAND.fingers[name].rho
    assert m.y_ref == -HAND.y_ref
    assert m.thumb_opposition == -HAND.thumb_opposition
    q = (0.7, 0.5, 0.5)
    assert np.allclose(m.finger_fk("ring", *q), HAND.finger_fk("ring", *q) * [1, -1, 1])
    assert np.allclose(m.mirrored().fingers["index"].mcp, HAND.fingers["index"].mcp)


# -- validation -------------------------------------------------------------------------------
def _raw() -> dict:
    with open(resolve("hand_dlr_hit_ii.yaml"), encoding="utf-8") as fh:
        return yaml.safe_load(fh)


def _write(tmp_path: Path, data: dict) -> Path:
    p = tmp_path / "hand.yaml"
    p.write_text(yaml.safe_dump(data), encoding="utf-8")
    return p


@pytest.mark.parametrize(
    ("mutate", "field"),
    [
        (lambda d: d["links"].__setitem__("a2", -0.025), "links.a2"),
        (lambda d: d["links"].__setitem__("a1", 0.0), "links.a1"),
        (lambda d: d["links"].pop("a3"), "a3"),
        (lambda d: d["thickness"].__setitem__("t1", -0.001), "thickness.t1"),
        (lambda d: d["thickness"].__setitem__("t2", "thick"), "thickness.t2"),
        (lambda d: d["fingers"].pop("ring"), "ring"),
        (lambda d: d["fingers"].__setitem__("pinky", d["fingers"]["little"]), "pinky"),
        (lambda d: d["fingers"]["index"].__setitem__("mcp", [0.0, 0.03]), "fingers.index.mcp"),
        (lambda d: d["fingers"]["middle"].__setitem__("rho_deg", 60.0), "fingers.middle.rho_deg"),
        (lambda d: d["fingers"]["little"].__setitem__("rho_deg", float("nan")), "fingers.little.rho_deg"),
        (lambda d: d.__setitem__("reference_finger", "thumb"), "reference_finger"),
        (lambda d: d["joint_limits_deg"].__setitem__("pip", [65.0, 5.0]), "joint_limits_deg.pip"),
        (lambda d: d["joint_limits_deg"].pop("mcp"), "mcp"),
        (lambda d: d["thumb"]["posture_deg"].pop("dip"), "dip"),
        (lambda d: d.__setitem__("R_WH", [[1, 0, 0], [0, 0, 1], [0, 1, 0]]), "R_WH"),
        (lambda d: d.__setitem__("R_WH", [[1, 0], [0, 1]]), "R_WH"),
        (lambda d: d.__setitem__("colour", "grey"), "colour"),
    ],
)
def test_invalid_geometry_is_rejected_naming_the_field(tmp_path: Path, mutate, field: str) -> None:
    data = _raw()
    mutate(data)
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        load_hand(_write(tmp_path, data))


def test_missing_file_is_a_config_error(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="not found"):
        load_hand(tmp_path / "nope.yaml")


def test_another_hand_is_another_file(tmp_path: Path) -> None:
    data = _raw()
    data["name"] = "Bigger hand"
    data["links"]["a1"] = 0.065
    h = load_hand(_write(tmp_path, data))
    assert h.name == "Bigger hand" and h.a[0] == pytest.approx(0.065)

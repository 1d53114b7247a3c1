"""ArmModel: loading and validation, FK/IK/Jacobian, singularity distance, workspace, flange offset."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
from grasp_common.arm_model import ArmModel, UnreachableError, load_arm
from grasp_common.config import ConfigError, load_yaml
from hypothesis import given, settings
from hypothesis import strategies as st

ARM = load_arm()
RAW = load_yaml("arm_mit_manus.yaml")

inside_x = st.floats(ARM.workspace_x[0], ARM.workspace_x[1])
inside_y = st.floats(ARM.workspace_y[0], ARM.workspace_y[1])


def test_loads_the_configured_values():
    assert ARM.joint_names == ("shoulder", "elbow")
    assert ARM.links == (0.40, 0.40)
    assert ARM.workspace_x[1] - ARM.workspace_x[0] == pytest.approx(0.40)
    assert ARM.workspace_y[1] - ARM.workspace_y[0] == pytest.approx(0.40)
    assert ARM.dynamics.torque_limits == (30.0, 20.0)
    assert len(ARM.dynamics.masses) == 2


@settings(max_examples=200, deadline=None)
@given(inside_x, inside_y, st.sampled_from([1, -1]))
def test_fk_of_ik_is_identity_over_the_workspace(x, y, elbow):
    q = ARM.ik([x, y], elbow=elbow)
    np.testing.assert_allclose(ARM.fk(q), [x, y], atol=1e-12)
    assert np.sign(q[1]) == elbow


def test_ik_uses_the_configured_branch_and_both_branches_differ():
    p = np.array(ARM.start_point)
    q_default, q_other = ARM.ik(p), ARM.ik(p, elbow=-ARM.elbow)
    assert np.sign(q_default[1]) == ARM.elbow
    assert not np.allclose(q_default, q_other)
    np.testing.assert_allclose(ARM.fk(q_other), p, atol=1e-12)


@settings(max_examples=100, deadline=None)
@given(st.floats(-math.pi, math.pi), st.floats(-3.0, 3.0))
def test_jacobian_equals_finite_differences(q1, q2):
    q = np.array([q1, q2])
    h = 1e-6
    num = np.column_stack([(ARM.fk(q + h * e) - ARM.fk(q - h * e)) / (2 * h) for e in np.eye(2)])
    np.testing.assert_allclose(ARM.jacobian(q), num, atol=1e-8)


def test_fk_and_jacobian_vectorize_over_leading_dims():
    rng = np.random.default_rng(0)
    q = rng.uniform(-3, 3, size=(4, 3, 2))
    p, jac = ARM.fk(q), ARM.jacobian(q)
    assert p.shape == (4, 3, 2) and jac.shape == (4, 3, 2, 2)
    np.testing.assert_allclose(p[2, 1], ARM.fk(q[2, 1]))
    np.testing.assert_allclose(jac[3, 0], ARM.jacobian(q[3, 0]))


def test_ik_out_of_reach_says_by_how_much():
    far = np.array(ARM.base) + np.array([0.0, -(sum(ARM.links) + 0.05)])
    with pytest.raises(UnreachableError) as info:
        ARM.ik(far)
    assert info.value.distance == pytest.approx(0.05)
    assert "0.0500" in str(info.value)
    assert isinstance(info.value, ValueError)
    with pytest.raises(UnreachableError):
        ARM.ik([math.nan, 0.0])


def test_ik_inside_inner_reach_raises_for_unequal_links():
    data = copy.deepcopy(RAW)
    data["links"] = [0.45, 0.35]
    data["base"] = [0.0, 0.45]
    arm = ArmModel.from_dict(data)
    with pytest.raises(UnreachableError) as info:
        arm.ik([0.0, 0.45 - 0.04])
    assert info.value.distance == pytest.approx(0.06)


def test_singularity_distance():
    l1, l2 = ARM.links
    bx, by = ARM.base
    assert ARM.singularity_distance([bx, by - (l1 + l2) + 0.03]) == pytest.approx(0.03)
    r = 0.3
    assert ARM.singularity_distance([bx + r, by]) == pytest.approx(min(abs(r - l1 - l2), abs(r - abs(l1 - l2))))
    # At the singular circle the Jacobian is singular.
    q = ARM.ik([bx, by - (l1 + l2)])
    assert abs(np.linalg.det(ARM.jacobian(q))) < 1e-9
    d = ARM.singularity_distance(np.zeros((5, 2)))
    assert isinstance(d, np.ndarray) and d.shape == (5,)


def test_workspace_margin_is_signed():
    assert ARM.workspace_margin([0.0, 0.0]) == pytest.approx(0.2)
    assert ARM.workspace_margin([0.19, 0.0]) == pytest.approx(0.01)
    assert ARM.workspace_margin([0.25, 0.0]) == pytest.approx(-0.05)
    assert ARM.workspace_margin([0.23, 0.24]) == pytest.approx(-0.05)   # corner: 3-4-5
    m = ARM.workspace_margin([[0.0, 0.0], [0.0, -0.3]])
    np.testing.assert_allclose(m, [0.2, -0.1])
    assert math.isnan(ARM.workspace_margin([math.nan, 0.0]))


def test_flange_offset_maps_the_paper_reach_point_to_its_cmc():
    cmc = ARM.ee_to_cmc([-0.1, -0.1])
    # paper: CMC (-0.055, -0.1602) with x measured from the object axis at x_W = -0.051 (design note)
    np.testing.assert_allclose(cmc[:2], [-0.051 - 0.055, -0.1602], atol=0.0025)
    assert cmc[2] == ARM.cmc_height
    np.testing.assert_allclose(ARM.cmc_to_ee(cmc), [-0.1, -0.1])
    np.testing.assert_allclose(ARM.cmc_to_ee(cmc[:2]), [-0.1, -0.1])
    assert ARM.ee_to_cmc(np.zeros((3, 2))).shape == (3, 3)


def test_cmc_problem():
    assert ARM.cmc_problem([-0.1059, -0.1483, -0.0100]) is None       # design note case A
    msg = ARM.cmc_problem([0.5, 0.0, ARM.cmc_height])
    assert msg is not None and "outside the arm's workspace" in msg
    msg = ARM.cmc_problem([0.0, 0.0, ARM.cmc_height + 0.02])
    assert msg is not None and "0.0200" in msg
    assert ARM.cmc_problem([0.0, math.nan, 0.0]) is not None


@pytest.mark.parametrize("path, value, field", [
    (("links",), [0.4, -0.1], "links"),
    (("links",), [0.4], "links"),
    (("elbow",), 0, "elbow"),
    (("joint_names",), ["a", "a"], "joint_names"),
    (("workspace", "x"), [0.2, -0.2], "workspace.x"),
    (("dynamics", "masses"), [0.0, 1.0], "dynamics.masses"),
    (("dynamics", "damping"), [-1.0, 0.0], "dynamics.damping"),
    (("dynamics", "torque_limits"), "big", "dynamics.torque_limits"),
    (("flange_offset",), [0.0, math.nan], "flange_offset"),
    (("workspace", "y"), [-0.5, 0.2], "workspace"),   # beyond the arm's reach
])
def test_invalid_fields_are_named(path, value, field):
    data = copy.deepcopy(RAW)
    where = data
    for key in path[:-1]:
        where = where[key]
    where[path[-1]] = value
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        ArmModel.from_dict(data)


def test_missing_field_is_named():
    data = copy.deepcopy(RAW)
    del data["dynamics"]["coulomb"]
    with pytest.raises(ConfigError, match=r"dynamics\.coulomb"):
        ArmModel.from_dict(data)
    with pytest.raises(ConfigError, match="not found"):
        load_arm("no_such_arm.yaml")


def test_module_is_pure():
    import subprocess
    import sys
    code = "import sys, grasp_common.arm_model; print('rclpy' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"


def test_cmc_margin_is_negative_exactly_when_cmc_problem_has_one() -> None:
    arm = load_arm()
    rng = np.random.default_rng(3)
    pts = np.column_stack([rng.uniform(-0.4, 0.4, 400), rng.uniform(-0.4, 0.4, 400),
                           arm.cmc_height + rng.uniform(-3, 3, 400) * arm.height_tolerance])
    for c in pts:
        assert (arm.cmc_margin(c) < 0.0) == (arm.cmc_problem(c) is not None)
    inside = arm.ee_to_cmc(np.array([0.0, 0.0]))
    assert arm.cmc_margin(inside) == pytest.approx(0.2)      # the workspace centre: 0.2 m from each edge


def test_single_configuration_paths_equal_the_vectorized_ones_exactly() -> None:
    """fk / jacobian / ee_to_cmc take a one-point fast path (every control cycle); same numbers."""
    arm = load_arm()
    rng = np.random.default_rng(7)
    q = rng.uniform(-2.5, 2.5, size=(200, 2))
    fk, jac, cmc = arm.fk(q), arm.jacobian(q), arm.ee_to_cmc(arm.fk(q))
    for i in range(q.shape[0]):
        np.testing.assert_array_equal(arm.fk(q[i]), fk[i])
        np.testing.assert_array_equal(arm.jacobian(q[i]), jac[i])
        np.testing.assert_array_equal(arm.ee_to_cmc(fk[i]), cmc[i])
    assert arm.fk(q[0]).shape == (2,) and arm.jacobian(q[0]).shape == (2, 2) and arm.ee_to_cmc(fk[0]).shape == (3,)

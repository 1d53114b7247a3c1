"""Hand driver: the hand's structure from the hand YAML, and goal validation (limits, coupling, clamping)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from dlr_hand_driver.goal import GoalError, GoalTolerances, make_goal, resolve_duration, resolve_target
from dlr_hand_driver.structure import HandStructure
from grasp_common.hand_model import JOINT_NAMES, load_hand

TOL = GoalTolerances(coupling=math.radians(0.1), fixed=math.radians(0.1), limit=1e-6)
D = math.radians

# The planner's case A (four-finger objective), design note's reference table, index..little.
CASE_A_MCP = (44.4, 56.0, 50.5, 32.4)
CASE_A_PIP = (55.1, 52.7, 53.4, 50.0)
LONG = ("index", "middle", "ring", "little")


@pytest.fixture(scope="module")
def hand() -> HandStructure:
    return HandStructure.from_model(load_hand("hand_dlr_hit_ii.yaml"))


def case_a(extra: dict[str, float] | None = None) -> tuple[list[str], list[float]]:
    """A planner-like JointState for case A: all 20 joints, DIP = PIP, thumb at its posture."""
    vals = {"thumb_abd": 0.0, "thumb_mcp": D(20), "thumb_pip": D(20), "thumb_dip": D(20)}
    for f, m, p in zip(LONG, CASE_A_MCP, CASE_A_PIP, strict=True):
        vals.update({f"{f}_abd": 0.0, f"{f}_mcp": D(m), f"{f}_pip": D(p), f"{f}_dip": D(p)})
    vals.update(extra or {})
    return list(vals), list(vals.values())


def test_structure_from_the_hand_yaml(hand: HandStructure) -> None:
    assert hand.joint_names == JOINT_NAMES and hand.size == 20
    assert hand.fingers == ("thumb", "index", "middle", "ring", "little")
    act = hand.actuated
    for i, n in enumerate(hand.joint_names):
        assert act[i] == (not n.endswith("_dip"))
        if n.endswith("_dip"):
            assert hand.leader(n) == n.replace("_dip", "_pip")
    assert act.sum() == 15
    lo, hi = hand.lower[hand.index("index_mcp")], hand.upper[hand.index("index_mcp")]
    assert (math.degrees(lo), math.degrees(hi)) == pytest.approx((5.0, 85.0))
    assert math.degrees(hand.upper[hand.index("ring_pip")]) == pytest.approx(65.0)
    assert math.degrees(hand.lower[hand.index("little_abd")]) == pytest.approx(-15.0)
    assert {n: round(math.degrees(v), 9) for n, v in hand.fixed_posture.items()} == {
        "thumb_abd": 0.0, "thumb_mcp": 20.0, "thumb_pip": 20.0, "thumb_dip": 20.0}
    v = np.arange(20.0)
    c = hand.couple(v)
    assert c[hand.index("middle_dip")] == v[hand.index("middle_pip")]
    assert c[hand.index("middle_mcp")] == v[hand.index("middle_mcp")]


def test_planner_output_goes_in_unchanged(hand: HandStructure) -> None:
    names, pos = case_a()
    g = make_goal(hand, names, pos, np.zeros(20), duration=0.0, default_duration=1.2, clamp=False, tolerances=TOL)
    assert g.duration == 1.2 and g.clamped == ()
    for n, v in zip(names, pos, strict=True):
        assert g.target[hand.index(n)] == v


def test_unnamed_joints_keep_their_current_target_and_dip_follows_pip(hand: HandStructure) -> None:
    current = hand.couple(np.full(20, D(30)))
    target, clamped = resolve_target(hand, ["index_mcp", "index_pip"], [D(40), D(50)], current, clamp=False,
                                     tolerances=TOL)
    assert target[hand.index("index_mcp")] == D(40)
    assert target[hand.index("index_dip")] == D(50)  # the DIP follows its PIP
    assert target[hand.index("middle_mcp")] == D(30)  # unnamed: unchanged
    assert target[hand.index("thumb_mcp")] == pytest.approx(D(20))  # the thumb always at its posture
    assert clamped == ()


def test_out_of_limit_target_is_refused_with_joint_and_limit(hand: HandStructure) -> None:
    names, pos = case_a({"ring_mcp": D(90.0)})
    with pytest.raises(GoalError) as exc:
        resolve_target(hand, names, pos, np.zeros(20), clamp=False, tolerances=TOL)
    msg = str(exc.value)
    assert "ring_mcp" in msg and "90.00 deg" in msg and "85.00 deg" in msg and "upper limit" in msg
    with pytest.raises(GoalError, match=r"index_abd.*-20.00 deg.*lower limit -15.00 deg"):
        resolve_target(hand, ["index_abd"], [D(-20)], np.zeros(20), clamp=False, tolerances=TOL)


def test_clamping_says_which_joints_were_clamped(hand: HandStructure) -> None:
    # case C's little finger PIP of 69.7 deg is past the 65 deg limit; DIP = PIP is clamped with it
    names, pos = case_a({"little_pip": D(69.7), "little_dip": D(69.7), "index_mcp": D(2.0)})
    target, clamped = resolve_target(hand, names, pos, np.zeros(20), clamp=True, tolerances=TOL)
    assert set(clamped) == {"little_pip", "little_dip", "index_mcp"}
    assert target[hand.index("little_pip")] == pytest.approx(D(65))
    assert target[hand.index("little_dip")] == pytest.approx(D(65))
    assert target[hand.index("index_mcp")] == pytest.approx(D(5))
    assert target[hand.index("middle_mcp")] == D(56.0)  # inside: untouched
    # a target just past the limit by rounding is accepted as is
    t2, c2 = resolve_target(hand, ["ring_pip", "ring_dip"], [D(65) + 1e-9, D(65) + 1e-9], np.zeros(20), clamp=False,
                            tolerances=TOL)
    assert c2 == () and t2[hand.index("ring_pip")] == D(65) + 1e-9


def test_dip_differing_from_pip_is_unreachable_by_the_coupling(hand: HandStructure) -> None:
    names, pos = case_a({"middle_dip": D(30.0)})
    with pytest.raises(GoalError, match=r"middle_dip.*30.00 deg.*middle_pip.*52.70 deg.*unreachable by the coupling"):
        resolve_target(hand, names, pos, np.zeros(20), clamp=True, tolerances=TOL)
    # a DIP named alone is compared with its PIP's current target
    current = hand.couple(np.full(20, D(40)))
    with pytest.raises(GoalError, match=r"index_dip.*current target 40.00 deg"):
        resolve_target(hand, ["index_dip"], [D(45)], current, clamp=False, tolerances=TOL)
    # within the coupling tolerance it is accepted, and commanded equal to the PIP
    t, _ = resolve_target(hand, ["index_pip", "index_dip"], [D(40), D(40.05)], current, clamp=False, tolerances=TOL)
    assert t[hand.index("index_dip")] == D(40)


def test_thumb_is_held_in_its_fixed_opposition(hand: HandStructure) -> None:
    with pytest.raises(GoalError, match=r"thumb_mcp.*fixed posture 20.00 deg.*fixed opposition"):
        resolve_target(hand, ["thumb_mcp"], [D(40)], np.zeros(20), clamp=True, tolerances=TOL)


@pytest.mark.parametrize(("names", "pos", "pattern"), [
    (["index_mcp"], [0.1, 0.2], "1 joint names but 2 positions"),
    (["index_mcp", "index_mcp"], [0.1, 0.2], "more than once: index_mcp"),
    (["index_mcp", "pinky_mcp", "elbow"], [0.1, 0.2, 0.3], "unknown joints: pinky_mcp, elbow"),
    (["index_mcp", "ring_pip"], [math.nan, 0.3], "not a finite number for: index_mcp"),
])
def test_malformed_goals_are_refused_with_a_message(hand: HandStructure, names: list[str], pos: list[float],
                                                   pattern: str) -> None:
    with pytest.raises(GoalError, match=pattern):
        resolve_target(hand, names, pos, np.zeros(20), clamp=False, tolerances=TOL)


def test_duration() -> None:
    assert resolve_duration(0.0, 1.2) == 1.2
    assert resolve_duration(0.8, 1.2) == 0.8
    for bad in (-1.0, math.nan, math.inf):
        with pytest.raises(GoalError, match="duration"):
            resolve_duration(bad, 1.2)

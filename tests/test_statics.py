"""The static leg loads of the nominal patterns (cosim/analysis/statics.py): equilibrium, the
tripod's unloaded diagonal, the stances the unloading rule cuts, the command."""

import math
import random

import pytest

from cosim.analysis import statics
from cosim.cli import main
from cosim.robot import load_robot
from cosim.robot.design import robot_values, urdf_for
from cosim.scenario.model import Scenario
from lc_core.interface import LEGS

ROBOT = load_robot()
# The seed-values robot: its trunk's CoM is centred between the hips, where the tripod
# statics has the closed forms tested below (the default robot's CoM is 4 mm aft).
SEED_ROBOT = load_robot(urdf_for(Scenario.load("seed-values", []).robot))
W = 40.0


def moments(loads, feet):
    return (sum(loads[k] for k in feet), sum(loads[k] * feet[k][0] for k in feet),
            sum(loads[k] * feet[k][1] for k in feet))


@pytest.mark.parametrize("n", [3, 4])
def test_loads_balance_the_weight_and_its_moments(n):
    rng = random.Random(n)
    for _ in range(50):
        feet = {LEGS[i]: (rng.uniform(-0.3, 0.3), rng.uniform(-0.2, 0.2)) for i in range(n)}
        com = (rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05))
        try:
            loads = statics.support_loads(feet, com, W)
        except statics.StaticsError:
            continue
        total, mx, my = moments(loads, feet)
        assert total == pytest.approx(W)
        assert mx == pytest.approx(W * com[0], abs=1e-9) and my == pytest.approx(W * com[1], abs=1e-9)


def test_four_feet_are_equal_springs_and_the_tripods_diagonal_carries_nothing():
    a, b = 0.19, 0.12
    rect = {"LF": (a, b), "RF": (a, -b), "LH": (-a, b), "RH": (-a, -b)}
    assert statics.support_loads(rect, (0.0, 0.0), W) == pytest.approx({k: W / 4 for k in rect})
    # the CoM forward: the fore feet share more, linearly in x (equal springs under a rigid body)
    fwd = statics.support_loads(rect, (0.02, 0.0), W)
    assert fwd["LF"] == pytest.approx(fwd["RF"]) and fwd["LF"] - W / 4 == pytest.approx(W / 4 * 0.02 / a)
    # LF lifted: the CoM lies on the RF-LH diagonal, RH carries nothing, the others W/2
    tri = {k: rect[k] for k in ("RF", "LH", "RH")}
    loads = statics.support_loads(tri, (0.0, 0.0), W)
    assert loads["RH"] == pytest.approx(0.0, abs=1e-9)
    assert loads["RF"] == pytest.approx(W / 2) and loads["LH"] == pytest.approx(W / 2)
    # two feet: the lever rule at the CoM's projection onto their line
    two = statics.support_loads({"LF": (a, b), "RH": (-a, -b)}, (a / 2, b / 2), W)
    assert two == pytest.approx({"LF": 0.75 * W, "RH": 0.25 * W})


def test_supports_without_static_solution_are_clear_errors():
    with pytest.raises(statics.StaticsError, match="one line"):
        statics.support_loads({"LF": (0.1, 0.0), "RF": (0.0, 0.0), "LH": (-0.1, 0.0)}, (0, 0), W)
    with pytest.raises(statics.StaticsError, match="1 foot"):
        statics.support_loads({"LF": (0.1, 0.0)}, (0, 0), W)
    with pytest.raises(statics.StaticsError, match="one point"):
        statics.support_loads({"LF": (0.1, 0.0), "RF": (0.1, 0.0)}, (0, 0), W)


def test_the_robots_com_comes_from_the_urdf():
    assert statics.robot_com(SEED_ROBOT) == pytest.approx((0.0, 0.0), abs=1e-9)
    default = ROBOT.trunk_mass / ROBOT.total_mass * robot_values()["com_x"]
    assert statics.robot_com(ROBOT) == pytest.approx((default, 0.0), rel=1e-6)
    moved = load_robot(urdf_for({"com_x": 0.02}))
    share = moved.trunk_mass / moved.total_mass
    assert statics.robot_com(moved)[0] == pytest.approx(share * 0.02, rel=1e-6)


@pytest.mark.parametrize("beta", [0.76, 0.8])
def test_sequence_walks_lose_the_leg_diagonal_to_the_one_swinging_before_it(beta):
    """In a single-swing walk the leg that lifts after a diagonal one is in a tripod whose
    CoM lies on the other diagonal: its load falls far below chi_hat ~ W/4 when its
    predecessor lifts, a quarter cycle before its own lift-off: cut = 1 - 1/(4 beta)."""
    chi = 0.97 * SEED_ROBOT.weight / 4
    expected = 1.0 - 1.0 / (4.0 * beta)
    for pattern, cut_legs in (("lateral-sequence walk", ("LH", "RH")), ("diagonal-sequence walk", ("LF", "RF"))):
        legs, dynamic = statics.stance_report(pattern, beta, 0.064, SEED_ROBOT, chi)
        assert dynamic == 0.0
        for leg in LEGS:
            if leg in cut_legs:
                assert legs[leg]["cut"] == pytest.approx(expected, abs=2.0 / statics.SAMPLES)
                assert legs[leg]["min_load_gate_open_N"] < 0.1 * chi
            else:
                assert legs[leg]["cut"] == 1.0 and legs[leg]["min_load_gate_open_N"] >= chi


def test_the_threshold_ratio_decides_whether_a_trot_keeps_its_stances():
    """Four-leg support spreads the load around W/4: at chi_hat = 0.97 W/4 a trot's hind
    legs fall below it as their gates open; at 0.90 W/4 no stance is cut."""
    for ratio, cut in ((0.97, lambda c: c < 0.5), (0.90, lambda c: c == 1.0)):
        legs, dynamic = statics.stance_report("trot", 0.76, 0.064, SEED_ROBOT, ratio * SEED_ROBOT.weight / 4)
        assert cut(min(legs[leg]["cut"] for leg in LEGS)), (ratio, legs)
        assert dynamic == pytest.approx(2 * 0.24, abs=2.0 / statics.SAMPLES)
    assert math.isclose(statics.GATE_CYCLES, 0.25)


def test_cli_prints_every_pattern_and_rejects_unknown_ones(capsys):
    assert main(["statics", "--set", "beta=0.8"]) == 0
    out = capsys.readouterr().out
    assert "beta = 0.800" in out and all(p in out for p in statics.PATTERNS)
    assert main(["statics", "--pattern", "lateral-sequence-walk"]) == 0
    out = capsys.readouterr().out
    assert "lateral-sequence walk" in out and "trot" not in out
    assert main(["statics", "--pattern", "gallop"]) == 3
    assert "gallop" in capsys.readouterr().err
    assert main(["statics", "--set", "beta=2"]) == 3
    assert "beta" in capsys.readouterr().err

"""Known answers of cosim/analysis/statics.py worked by hand (issue 26) on a robot of stated geometry:
hips at (+-a, +-b), the trunk's CoM where stated, the legs' masses at the hips, and
feet under the hips (L_str = 0) so that every support is a fixed rectangle, tripod or pair.

Hand results used below (W the weight, CoM at (cx, cy); F_i = a0 + b1 x_i + c1 y_i):
- four feet at (+-a, +-b): P^T P = diag(4, 4 a^2, 4 b^2), so F_i = W/4 (1 + cx x_i / a^2 + cy y_i / b^2);
- LF up (RF, LH, RH down), cy = 0: the moment about y gives F_RH = -W cx / (2 a), the one
  about x F_LH = F_RF + F_RH, so F_LH = W/2, F_RF = W/2 + W cx / (2 a);
- two diagonal feet LF, RH: the lever at the CoM's projection, F_LF = W/2 + W (a cx + b cy) / (2 (a^2 + b^2)).
"""

import dataclasses
import math

import pytest

from cosim.analysis import statics
from cosim.robot import load_robot
from lc_core.interface import LEGS

A, B = 0.2, 0.1
HIPS = {"LF": (A, B, 0.0), "RF": (A, -B, 0.0), "LH": (-A, B, 0.0), "RH": (-A, -B, 0.0)}
EXACT = 1e-9


def robot(trunk_com=(0.0, 0.0, 0.0), hips=None, trunk_mass=8.0, leg_mass=0.5):
    """The URDF's RobotSpec with the geometry and masses replaced by the stated ones."""
    return dataclasses.replace(load_robot(), trunk_com=trunk_com, hip_positions=hips or HIPS,
                               trunk_mass=trunk_mass, leg_mass=leg_mass, total_mass=trunk_mass + 4 * leg_mass)


R = robot()
W = R.weight


def test_the_weight_and_the_com_of_the_stated_robot():
    assert W == pytest.approx(10.0 * 9.81)
    assert statics.robot_com(R) == pytest.approx((0.0, 0.0), abs=EXACT)
    hips = dict(HIPS, LH=(-0.18, B, 0.0), RH=(-0.18, -B, 0.0))
    # (8 kg x 0.01 m + 0.5 kg x (0.2 + 0.2 - 0.18 - 0.18) m) / 10 kg; y: 8 x (-0.004) / 10
    assert statics.robot_com(robot((0.01, -0.004, 0.03), hips)) == pytest.approx((0.01, -0.0032), abs=EXACT)


@pytest.mark.parametrize("com", [(0.0, 0.0), (0.02, 0.0), (0.0, -0.01), (0.015, 0.008)])
def test_four_feet_and_the_tripod_and_the_lever(com):
    cx, cy = com
    feet = {leg: HIPS[leg][:2] for leg in LEGS}
    four = statics.support_loads(feet, com, W)
    for leg, (x, y) in feet.items():
        assert four[leg] == pytest.approx(W / 4 * (1 + cx * x / A**2 + cy * y / B**2), abs=EXACT)
    pair = statics.support_loads({"LF": feet["LF"], "RH": feet["RH"]}, com, W)
    lf = W / 2 + W * (A * cx + B * cy) / (2 * (A**2 + B**2))
    assert pair == pytest.approx({"LF": lf, "RH": W - lf}, abs=EXACT)
    if cy == 0.0:
        tri = statics.support_loads({leg: feet[leg] for leg in ("RF", "LH", "RH")}, com, W)
        assert tri == pytest.approx({"RF": W / 2 + W * cx / (2 * A), "LH": W / 2, "RH": -W * cx / (2 * A)},
                                    abs=EXACT)


def test_the_lever_off_the_diagonal():
    # feet (0.1, 0.1) and (-0.1, -0.1), CoM (0.02, 0): s = (0.016 + 0.02) / 0.08 = 0.45
    loads = statics.support_loads({"LF": (0.1, 0.1), "RH": (-0.1, -0.1)}, (0.02, 0.0), 100.0)
    assert loads == pytest.approx({"LF": 55.0, "RH": 45.0}, abs=EXACT)
    with pytest.raises(statics.StaticsError, match="0 foot on the ground"):
        statics.support_loads({}, (0.0, 0.0), W)


@pytest.mark.parametrize("s, beta, expected", [
    (0.1, 0.75, (False, None)), (0.25, 0.75, (True, 0.0)), (0.625, 0.75, (True, 0.5)),
    (1.25, 0.75, (True, 0.0)), (-0.1, 0.75, (True, (0.9 - 0.25) / 0.75)), (0.0, 0.75, (False, None)),
    (0.49, 0.5, (False, None)), (0.5, 0.5, (True, 0.0)), (0.999, 0.5, (True, 0.998)),
])
def test_leg_state(s, beta, expected):
    down, u = statics.leg_state(s, beta)
    assert down is expected[0]
    assert u == (None if expected[1] is None else pytest.approx(expected[1], abs=EXACT))


def test_liftoff_offsets_are_the_templates():
    for name, (rf, lh, rh) in statics.GAIT_TEMPLATES.items():
        assert statics.liftoff_offsets(name) == {"LF": 0.0, "RF": rf, "LH": lh, "RH": rh}
    with pytest.raises(KeyError, match="unknown pattern 'gallop' .known: lateral-sequence walk, "):
        statics.liftoff_offsets("gallop")


def test_the_lateral_sequence_walk_on_feet_under_the_hips():
    """beta = 0.75: one leg up at a time (lift-offs at 0, 0.5, 0.75, 0.25 of the cycle); a
    leg carries nothing while its diagonal swings, W/2 otherwise: min 0, mean W/3.  The fore
    legs' diagonals swing over the first third of their stances (before the gate opens at
    u = 1/3: W/2 after it), the hind legs' over the last third (u >= 2/3: cut there)."""
    rows = statics.pattern_loads("lateral-sequence walk", 0.75, 0.0, R, samples=400)
    assert [t for t, *_ in rows] == [k / 400 for k in range(400)]
    for _t, loads, dynamic, done in rows:
        up = [leg for leg in LEGS if loads[leg] is None]
        assert len(up) == 1 and not dynamic and set(done) == set(LEGS) - set(up)
        diag = {"LF": "RH", "RH": "LF", "RF": "LH", "LH": "RF"}[up[0]]
        assert loads[diag] == pytest.approx(0.0, abs=EXACT)
        assert all(loads[leg] == pytest.approx(W / 2) for leg in LEGS if leg not in (diag, up[0]))
    for chi, cut_fore, cut_hind in ((0.4 * W, 1.0, 2 / 3), (0.6 * W, 1 / 3, 1 / 3)):
        legs, dynamic = statics.stance_report("lateral-sequence walk", 0.75, 0.0, R, chi)
        assert dynamic == 0.0
        for leg in LEGS:
            r = legs[leg]
            fore = leg[1] == "F"
            assert r["min_load_N"] == pytest.approx(0.0, abs=EXACT) and r["mean_load_N"] == pytest.approx(W / 3)
            assert r["min_load_gate_open_N"] == pytest.approx(W / 2 if fore else 0.0, abs=EXACT)
            assert r["cut"] == pytest.approx(cut_fore if fore else cut_hind)


def test_the_trot_the_pronk_and_a_forward_com():
    """Trot at beta = 0.5: always a diagonal pair (dynamic all the cycle), each foot W/2, or
    with the CoM 20 mm forward the lever's share; pronk at 0.75: four feet W/4 over the
    stance, none a quarter of the cycle (dynamic 0.25, no loads)."""
    legs, dynamic = statics.stance_report("trot", 0.5, 0.0, R, 0.3 * W)
    assert dynamic == 1.0
    for leg in LEGS:
        assert legs[leg] == pytest.approx({"min_load_N": W / 2, "mean_load_N": W / 2,
                                           "min_load_gate_open_N": W / 2, "cut": 1.0})
    fwd = robot((0.025, 0.0, 0.0))             # whole-robot CoM 8 / 10 x 25 mm = 20 mm forward
    lf = W / 2 + W * A * 0.02 / (2 * (A**2 + B**2))
    legs, _ = statics.stance_report("trot", 0.5, 0.0, fwd, 0.3 * W)
    for leg in LEGS:
        assert legs[leg]["mean_load_N"] == pytest.approx(lf if leg[1] == "F" else W - lf)
    legs, _ = statics.stance_report("trot", 0.5, 0.0, fwd, W - lf + 1e-6)   # the hind feet fall short
    assert [legs[leg]["cut"] for leg in LEGS] == pytest.approx([1.0, 1.0, 0.5, 0.5])   # at the gate (u = 0.25 / 0.5)

    rows = statics.pattern_loads("pronk", 0.75, 0.0, R, samples=8)
    assert [(d, sorted(done)) for _, _, d, done in rows[:2]] == [(True, []), (True, [])]
    assert all(v is None for v in rows[0][1].values())
    legs, dynamic = statics.stance_report("pronk", 0.75, 0.0, R, 0.2 * W, samples=8)
    assert dynamic == 0.25
    assert legs["LF"] == pytest.approx({"min_load_N": W / 4, "mean_load_N": W / 4,
                                        "min_load_gate_open_N": W / 4, "cut": 1.0})
    legs, _ = statics.stance_report("pronk", 0.75, 0.0, R, 0.3 * W, samples=8)
    # samples at u = 0, 1/6, 2/6, ...: the first at or past the gate (1/3) is u = 2/6
    assert legs["RH"]["cut"] == pytest.approx(1 / 3)


def test_the_stroke_moves_the_feet_and_the_loads():
    """With a stroke the feet run from +L/2 to -L/2 about their hips: at the sample where
    LF lands in the pronk all feet sit at x_hip + L/2, the rectangle shifted forward by L/2,
    which is the CoM moved back by L/2: F_fore = W/4 (1 - (L/2) a / a^2)."""
    L = 0.04
    rows = statics.pattern_loads("pronk", 0.75, L, R, samples=8)
    t, loads, dynamic, done = rows[2]                 # t = 0.25: touchdown, u = 0
    assert t == 0.25 and not dynamic and done == dict.fromkeys(LEGS, 0.0)
    assert loads["LF"] == pytest.approx(W / 4 * (1 - (L / 2) / A), abs=EXACT)
    assert loads["LH"] == pytest.approx(W / 4 * (1 + (L / 2) / A), abs=EXACT)
    t, loads, _, done = rows[7]                       # u = (0.875 - 0.25) / 0.75 = 5/6: x = hx - L/3
    assert done["RF"] == pytest.approx(5 / 6)
    assert loads["RF"] == pytest.approx(W / 4 * (1 + (L / 3) / A), abs=EXACT)
    assert math.fsum(loads.values()) == pytest.approx(W)


def test_the_com_of_hips_off_the_centre_line():
    hips = dict(HIPS, LF=(A, 0.12, 0.0), LH=(-A, 0.13, 0.0))
    # y: (8 kg x 0.002 m + 0.5 kg x (0.12 - 0.1 + 0.13 - 0.1) m) / 10 kg
    assert statics.robot_com(robot((0.0, 0.002, 0.0), hips)) == pytest.approx((0.0, 0.0041), abs=EXACT)


def test_a_lever_at_the_coincidence_threshold_and_a_load_at_the_threshold():
    # feet 1 um apart: n2 = 1e-12 exactly, not below it: still a lever
    assert statics.support_loads({"LF": (0.0, 0.0), "RF": (1e-6, 0.0)}, (0.5e-6, 0.0), W) == pytest.approx(
        {"LF": W / 2, "RF": W / 2})
    # the trot's feet carry W/2 exactly: a load equal to chi is not below it (f_n < chi)
    legs, _ = statics.stance_report("trot", 0.5, 0.0, R, W / 2)
    assert min(legs[leg]["min_load_N"] for leg in LEGS) == W / 2
    assert [legs[leg]["cut"] for leg in LEGS] == [1.0] * 4


def test_single_feet_have_no_static_loads():
    """The lateral sequence at beta = 0.25: one foot down at a time, all the cycle dynamic,
    no load known, no sample past the gate (u >= 0.25 / 0.25 = 1)."""
    legs, dynamic = statics.stance_report("lateral-sequence walk", 0.25, 0.0, R, 0.2 * W)
    assert dynamic == 1.0
    for leg in LEGS:
        assert legs[leg] == {"min_load_N": None, "mean_load_N": None, "min_load_gate_open_N": None, "cut": 1.0}


def test_the_samples_reach_the_report():
    """Pronk with a 40 mm stroke on 8 samples: the stance samples at u = 0, 1/6, ..., 5/6
    (mean 5/12), the feet at x_hip + L (1/2 - u): mean fore load W/4 (1 - L (1/2 - 5/12) / a)."""
    L = 0.04
    legs, _ = statics.stance_report("pronk", 0.75, L, R, 0.1 * W, samples=8)
    assert legs["LF"]["mean_load_N"] == pytest.approx(W / 4 * (1 - L * (0.5 - 5 / 12) / A), abs=EXACT)
    legs, _ = statics.stance_report("pronk", 0.75, L, R, 0.1 * W)
    assert legs["LF"]["mean_load_N"] == pytest.approx(W / 4 * (1 - L * (0.5 - 149.5 / 300) / A), abs=EXACT)

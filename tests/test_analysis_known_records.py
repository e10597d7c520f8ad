"""Known answers of the gait figures (issue 26; stated patterns, analysis_known_support.py): the
figures of sampled records: support, trunk, cosim.masters.native.summarize.
"""

import math

import numpy as np
import pytest
from analysis_known_support import FOLLOWERS, Pattern, approx, lsw, records

from cosim.analysis import schema as summary_schema
from cosim.analysis.gait import (
    GAIT_TEMPLATES,
    support_figures,
    trunk_figures,
)
from lc_core.interface import LEGS


@pytest.mark.parametrize("name, duty, shares, during", [
    # swings of 0.2 spaced 0.25 apart: never two legs up; the others carry their loads
    ("lateral-sequence walk", 0.8, {"4": 0.2, "3": 0.8, "2": 0.0, "1_or_0": 0.0},
     {"LF": (40.0, 30.0, 20.0, 0.0)}),
    # the lateral sequence at duty 0.75: always three feet
    ("lateral-sequence walk", 0.75, {"4": 0.0, "3": 1.0, "2": 0.0, "1_or_0": 0.0},
     {"LF": (40.0, 30.0, 20.0, 0.0), "RH": (10.0, 20.0, 30.0, 0.0)}),
    # the diagonal pairs swing together over 0.4 of the cycle
    ("trot", 0.6, {"4": 0.2, "3": 0.0, "2": 0.8, "1_or_0": 0.0},
     {"LF": (0.0, 30.0, 20.0, 1.0), "RF": (0.0, 40.0, 10.0, 1.0)}),
    # pronk at duty 0.4: all four up over 0.6
    ("pronk", 0.4, {"4": 0.4, "3": 0.0, "2": 0.0, "1_or_0": 0.6}, {"LH": (0.0, 0.0, 0.0, 1.0)}),
])
def test_support_figures_of_a_stated_pattern(name, duty, shares, during):
    """(diagonal, ipsilateral, contralateral load [N], diagonal lifts share) over each leg's
    swings; the speed is 0.1 m/s per foot down (two or more), so speed_by_support is known."""
    p = Pattern({"LF": 0.0, **dict(zip(FOLLOWERS, GAIT_TEMPLATES[name]))}, duty=duty, n=10)
    rec = records(p)
    f = support_figures(rec, 1.0)
    assert f["support_shares"] == {k: approx(v) for k, v in shares.items()}
    speeds = {"4": 0.4, "3": 0.3, "2": 0.2, "1_or_0": 0.0}
    assert f["speed_by_support"] == {k: (approx(v) if shares[k] else None) for k, v in speeds.items()}
    for leg, (diag, ipsi, contra, lifts) in during.items():
        d = f["during_swing"][leg]
        assert d["diagonal_load_N"] == approx(diag) and d["ipsilateral_load_N"] == approx(ipsi)
        assert d["contralateral_load_N"] == approx(contra) and d["diagonal_lifts_share"] == lifts
    # complete swings after the warm-up (1 s): of cycles 1..8 (cycle 9's swing runs to the
    # record's end, which cuts it)
    assert f["during_swing"]["LF"]["swings"] == 8
    no_speed = support_figures(rec[["time"] + [f"{leg}_{q}" for leg in LEGS for q in ("stance", "f_n")]], 1.0)
    assert no_speed["speed_by_support"] is None and no_speed["support_shares"] == f["support_shares"]


def test_support_figures_of_a_leg_that_never_swings_and_of_short_records():
    p = lsw(duty=0.8, n=6)
    rec = records(p)
    rec["RF_stance"] = 1
    f = support_figures(rec, 0.0)
    assert f["during_swing"]["RF"] is None and f["during_swing"]["LF"]["swings"] == 5
    assert support_figures(rec[:1], 0.0)["support_shares"] is None
    assert support_figures(rec, 100.0)["during_swing"] == dict.fromkeys(LEGS)


def test_trunk_figures_of_a_stated_pattern():
    """The lateral-sequence walk at duty 0.8: four feet 0.05 of every quarter cycle (speed
    0.4 m/s), three the rest (0.3 m/s): every 0.5 s window holds 0.1 s at 0.4, 0.4 s at 0.3:
    min moving mean 0.32 m/s; yaw at 1 mrad/s: 0.06 rad per 60 s."""
    rec = records(lsw(duty=0.8, n=10), yaw_rate=1e-3)
    f = trunk_figures(rec, 1.0)
    assert f["min_speed_moving_mean_mps"] == approx(0.32)
    assert f["heading_change_deg_per_60s"] == approx(math.degrees(0.06))
    assert trunk_figures(rec[:0], 1.0) == {"min_speed_moving_mean_mps": None, "heading_change_deg_per_60s": None}
    assert trunk_figures(rec, 100.0)["heading_change_deg_per_60s"] is None


def test_summarize_recovers_the_stated_walk():
    """The whole summary (cosim.masters.native.summarize) of the stated walk: a straight line at
    0.08 m per 1 s cycle along yaw 0.3 rad, 12 mm to its left, the transitions and records
    of the lateral-sequence walk at duty 0.8, the default scenario at beta = 0.75."""
    from cosim.analysis.summary import WalkEnd, summarize
    from cosim.robot import load_robot
    from cosim.scenario.model import Scenario

    robot = load_robot()
    sc = Scenario.load(None, ["beta=0.75", "sim.warmup=1.0", "sim.duration=10"])
    p = lsw(duty=0.8, n=10)
    yaw0, v, off = 0.3, 0.08, 0.012
    t_end = 10.0 - 1e-3
    rec = records(p, z=0.15, roll=np.radians(2.0), pitch=-np.radians(3.0))
    t = rec["time"]
    rec["yaw"] = yaw0
    rec["x"] = v * t * math.cos(yaw0) - off * math.sin(yaw0)
    rec["y"] = v * t * math.sin(yaw0) + off * math.cos(yaw0)
    rec["z"][500] = 0.11
    s = summarize(rec, p.transitions(), sc, WalkEnd(t_end, 2.0, False, "ok", (0.0, 0.0, yaw0)))
    assert s["duration_s"] == t_end and s["comm_step_s"] == sc.comm_step
    assert s["distance_m"] == approx(v * t[-1]) and s["lateral_displacement_m"] == approx(off)
    assert s["lateral_drift_m"] == approx(off) and s["heading_change_deg"] == approx(0.0)
    assert s["mean_speed_mps"] == approx(v * t[-1] / t_end)
    c = sc.controller
    assert s["nominal_speed_mps"] == approx(c.L_str * (1 - c.beta) / (c.beta * c.T_sw))
    assert s["min_trunk_height_m"] == approx(0.11)
    assert s["max_abs_roll_deg"] == approx(2.0) and s["max_abs_pitch_deg"] == approx(3.0)
    assert s["wall_time_s"] == 2.0 and s["realtime_factor"] == approx(t_end / 2.0)
    assert s["fell"] is False and s["status"] == "ok"
    assert s["gait"] == "lateral-sequence walk" and s["gait_template_distance"] == approx(0.0)
    assert s["footfall_order"] == ["LF", "RH", "RF", "LH"]
    assert s["legs"]["LH"]["duty_factor"] == approx(0.8) and s["legs"]["RF"]["phase_offset"] == approx(0.5)
    assert s["limb_phase"] == approx(0.25) and s["hildebrand_gait"] == "lateral-sequence walk"
    assert s["support_shares"]["3"] == approx(0.8)
    assert s["min_speed_moving_mean_mps"] == approx(0.32) and s["heading_change_deg_per_60s"] == approx(0.0)
    assert s["weight_N"] == robot.weight
    assert s["chi_hat_over_quarter_weight"] == approx(c.chi_hat / (robot.weight / 4))
    assert "offset_drift" not in s                 # a 10 s walk: no drift windows
    assert s["parameters"]["beta"] == 0.75
    assert s["schema_version"] == summary_schema.VERSION
    summary_schema.validate(s)

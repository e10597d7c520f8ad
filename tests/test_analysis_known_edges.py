"""Known answers of the gait figures (issue 26; stated patterns, analysis_known_support.py): the edges
of the definitions: gates, bands, windows, empty and short records, the transitions table.
"""

import math

import numpy as np
import pytest
from analysis_known_support import AEP, BETA, CAUSES, CHI, GATE_LO, GATE_TD, Pattern, approx, lsw, records

from cosim.analysis import gait as analysis
from cosim.analysis.gait import (
    gait_figures,
    hildebrand_figures,
    hildebrand_region,
    support_figures,
    trunk_figures,
)
from lc_core.interface import LEGS


# ------------------------------------------------------------------ edges of the definitions
def test_unrecorded_lift_offs_and_a_walk_ending_on_a_touchdown():
    """RF's lift-off of step 3 unrecorded: the touchdown pair (3, 4) has no lift-off between
    and is skipped (the cycles after it count); a walk whose last transition is a touchdown
    counts every touchdown (12), not the lift-offs (11)."""
    tr = [e for e in lsw().transitions() if not (e[1] == "RF" and e[2] == "liftoff" and e[0] in (4.25, 12.25))]
    legs, *_ = gait_figures(tr, 0.0, 12.0, beta=BETA)
    assert legs["RF"]["touchdowns"] == 12 and legs["RF"]["cycles"] == 10
    assert legs["RF"]["duty_factor"] == approx(0.75) and legs["RF"]["cycle_duration_s"] == approx(1.0)
    assert legs["RF"]["liftoff_trigger"]["n"] == 10


def test_an_unsteady_leg_makes_the_walk_irregular():
    """RH lands alternately 0.2 before and after 0.25 of LF's cycle: mean offset 0.25 (the
    lateral-sequence walk's), coherence cos(2 pi 0.2) = 0.309 < COHERENCE_MIN."""
    p = lsw(jitter={"RH": (-0.2, 0.2)}, duty=0.5, n=13)
    legs, _, gait, dist = gait_figures(p.transitions(), 0.0, 12.0, beta=BETA)
    assert legs["RH"]["phase_offset"] == approx(0.25) and dist == approx(0.0)
    assert legs["RH"]["phase_coherence"] == approx(math.cos(2 * math.pi * 0.2))
    assert gait == "irregular"


def test_two_touchdowns_of_lf_make_one_reference_cycle():
    legs, order, gait, _ = gait_figures(lsw(n=2).transitions(), 0.0, 3.0, beta=BETA)
    assert legs["LF"]["phase_offset"] == 0.0 and legs["LF"]["phase_coherence"] == 1.0
    assert legs["RF"]["phase_offset"] == approx(0.5) and legs["RF"]["phase_coherence"] == approx(1.0)
    assert order == ["LF", "RH", "RF", "LH"] and gait == "lateral-sequence walk"


def test_relative_phases_at_the_reference_times():
    """A time at a reference event starts that cycle (fraction 0); at the last one it has no
    cycle; before the first none either."""
    assert analysis.relative_phases([0.0, 1.0, 2.0], [0.0]) == [0.0]
    assert analysis.relative_phases([0.0, 1.0, 2.0], [1.0, 2.0, -0.5]) == [0.0]
    assert analysis.relative_phases([0.0, 1.0, 2.0], [0.5, 1.75]) == [0.5, 0.75]


def test_circular_distance_of_phases_beyond_one_cycle():
    assert analysis.circular_distance(1.3, 0.2) == approx(0.1)
    assert analysis.circular_distance(2.3, 0.2) == approx(0.1)
    assert analysis.circular_distance(-0.45, 0.45) == approx(0.1)


def test_pooled_limb_phase_of_two_sides():
    """Left limb phase 0.25, right 0.35: pooled 0.30, coherence cos(2 pi 0.05); a side at
    coherence 0.8 exactly (9 footfalls at 0, one at 0.5) is locked."""
    p = Pattern({"LF": 0.0, "RF": 0.5, "LH": 0.75, "RH": 0.15})
    h = hildebrand_figures(p.transitions(), 0.0, {leg: {"duty_factor": 0.75} for leg in LEGS})
    assert h["limb_phase_sides"]["left"]["limb_phase"] == approx(0.25)
    assert h["limb_phase_sides"]["right"]["limb_phase"] == approx(0.35)
    assert h["limb_phase"] == approx(0.30) and h["limb_phase_coherence"] == approx(math.cos(2 * math.pi * 0.05))
    tr = []
    for k in range(11):
        tr += [(float(k), "LH", "touchdown", (0, 0), 0.0), (k + 0.5, "RH", "touchdown", (0, 0), 0.0),
               (k + (0.5 if k == 5 else 0.0), "LF", "touchdown", (0, 0), 0.0),
               (k + 0.5, "RF", "touchdown", (0, 0), 0.0)]
    h = hildebrand_figures(sorted(tr), 0.0, {leg: {"duty_factor": 0.75} for leg in LEGS})
    assert h["limb_phase_sides"]["left"]["coherence"] == 0.8 and h["limb_phase_sides"]["left"]["n"] == 10
    assert h["hildebrand_gait"] == "pace" and h["hildebrand_couplets"] == "lateral"


def test_pace_band_boundary():
    assert analysis.circular_distance(0.05, 0.0) == 0.05          # exact in floats
    assert hildebrand_region(0.05, 0.6) == "pace"                 # <= TROT_PACE_BAND


@pytest.mark.parametrize("kind, gate", [("touchdown", GATE_TD), ("liftoff", GATE_LO)])
def test_the_gates_are_strict(kind, gate):
    """phi == the gate is closed (phi > gate, Section 4.4.3): an earlier step exactly at
    the gate with the load condition held leaves the gate as what ended the phase."""
    load = 1.0 if kind == "touchdown" else CHI - 1
    at = (load, gate + 0.01, CHI)
    assert analysis.transition_trigger(kind, at, (load, gate, CHI), AEP) == "phase"
    assert analysis.transition_conditions(kind, load, gate, CHI, AEP) == (True, False)


def test_trigger_shares_go_on_past_unknown_and_unexplained_ones():
    known = CAUSES["liftoff"]["load"]
    unexplained = ((CHI - 1, GATE_LO + 0.2, CHI), (CHI - 1, GATE_LO + 0.1, CHI))
    pairs = [(known[0], None), unexplained, unexplained, known, known]
    s = analysis.trigger_shares(pairs, "liftoff", AEP)
    assert s["n"] == 2 and s["unexplained"] == 2 and s["load"] == 1.0


def test_drift_windows_include_their_start_and_the_walks_end():
    """Windows of 10 s from the warm-up's end at LF's touchdown 1.0: the first is [1, 11) (LF
    cycles 1..9, RH's offsets 0.5 + k d), the last [t_end - 10, t_end] with t_end at LF's
    touchdown 200 (cycles 190..199)."""
    d = 0.001
    p = Pattern({"LF": 0.0, "RF": 0.5, "LH": 0.75, "RH": 0.5}, n=203, drift={"RH": d})
    f = analysis.drift_figures(p.transitions(), 1.0, 200.0, window=10.0)
    assert f["offsets_first_window"]["RH"] == approx(0.5 + 5 * d)
    assert f["offsets_last_window"]["RH"] == approx(0.5 + 194.5 * d)
    assert f["offset_drift"] == approx(189.5 * d)


def test_mechanism_figures_of_a_long_walk_and_of_no_records():
    """130 s of the stated walk with RH drifting (0.001 per cycle), records at 10 ms up to
    LF's touchdown at 129 s: the drift figures over the default 60 s windows (first: LF
    cycles 1..59 after the 0.5 s warm-up, last: 69..128)."""
    from cosim.robot import load_robot
    from cosim.scenario.model import Scenario

    robot = load_robot()
    sc = Scenario.load(None, ["beta=0.75", "sim.warmup=0.5"])
    d = 0.001
    p = Pattern({"LF": 0.0, "RF": 0.5, "LH": 0.75, "RH": 0.5}, n=131, drift={"RH": d})
    rec = records(p, dt_per_cycle=100)[:12901]
    assert rec["time"][-1] == 129.0
    tr = p.transitions()
    legs, *_ = gait_figures(tr, 0.5, 129.0, beta=BETA)
    m = analysis.mechanism_figures(rec, tr, sc, legs, robot)
    assert m["offsets_first_window"]["RH"] == approx(0.5 + 30 * d)
    assert m["offsets_last_window"]["RH"] == approx(0.5 + 98.5 * d)
    assert m["offset_drift"] == approx(68.5 * d) and m["drift_window_s"] == analysis.DRIFT_WINDOW_S
    assert m["weight_N"] == robot.weight and m["limb_phase_sides"]["left"]["limb_phase"] == approx(0.25)
    empty = analysis.mechanism_figures(rec[:0], tr, sc, legs, robot)
    assert "offset_drift" not in empty and empty["support_shares"] is None
    assert empty["min_speed_moving_mean_mps"] is None and empty["limb_phase"] == m["limb_phase"]


def test_moving_mean_at_its_edges():
    t = np.arange(1001) * 0.01
    v = np.ones_like(t)
    v[300] = -100.0                                   # at the warm-up's end: counted
    assert analysis.moving_mean_min(t, v, t[300]) == approx((49 - 100) / 50)
    assert analysis.moving_mean_min([0.0, 0.5], [1.0, 2.0], 0.0) == 1.0      # one-sample window
    assert analysis.moving_mean_min(t[:50], np.arange(50.0), 0.0) == approx(24.5)   # exactly one window
    assert analysis.moving_mean_min(t[:49], np.arange(49.0), 0.0) is None
    assert analysis.moving_mean_min([0.0], [1.0], 0.0) is None


def test_trunk_figures_at_their_edges():
    rec = np.zeros(4, dtype=[("time", "f8"), ("speed", "f8"), ("yaw", "f8")])
    rec["time"] = (0.0, 1.0, 2.0, 3.0)
    rec["yaw"] = (0.0, 0.1, 0.2, 0.5)
    assert trunk_figures(rec, 1.0)["heading_change_deg_per_60s"] == approx(math.degrees(0.4) * 30)
    assert trunk_figures(rec, 2.0)["heading_change_deg_per_60s"] == approx(math.degrees(0.3) * 60)
    assert trunk_figures(rec, 2.5)["heading_change_deg_per_60s"] is None


def test_support_figures_at_their_edges():
    p = lsw(duty=0.8, n=3)
    rec = records(p)
    two = support_figures(rec[-2:], 0.0)
    assert two["support_shares"] == {"4": 0.0, "3": 1.0, "2": 0.0, "1_or_0": 0.0}
    assert support_figures(rec[:0], 0.0) == {"support_shares": None, "speed_by_support": None,
                                             "during_swing": dict.fromkeys(LEGS)}
    # one foot down: the lateral sequence at duty 0.3 (stances of 0.3 every 0.25 cycle)
    f = support_figures(records(lsw(duty=0.3, n=6), speed_by_feet=(0.0, 0.1, 0.2, 0.3, 0.4)), 1.0)
    assert f["support_shares"] == {"4": 0.0, "3": 0.0, "2": approx(0.2), "1_or_0": approx(0.8)}
    assert f["speed_by_support"]["1_or_0"] == approx(0.1)
    lf = f["during_swing"]["LF"]                       # LF swings over [0.3, 1)
    assert lf["diagonal_load_N"] == approx(40.0 * 0.25 / 0.7) and lf["ipsilateral_load_N"] == approx(30.0 * 0.25 / 0.7)
    assert lf["contralateral_load_N"] == approx(20.0 * 0.3 / 0.7) and lf["diagonal_lifts_share"] == 1.0


def test_runs_of_a_flag():
    assert analysis._runs([0, 1, 1, 0, 0, 1, 0, 1]) == [(1, 3), (5, 6)]
    assert analysis._runs([True, True, False, True]) == []
    assert analysis._runs(np.array([1.0, 0.0, 1.0, 1.0, 0.0]) > 0.5) == [(2, 4)]


def test_the_transitions_table_and_the_parameters_of_a_leg():
    """classify_transitions: one row per transition with its cause; leg_parameter: a leg's own
    value over the common one; hildebrand_point: a summary's point with the lower coherence."""
    p = lsw(n=2, liftoff_by={"LF": ("phase",)}, touchdown_by={"RF": ("end",)})
    tr = p.transitions()
    rows = analysis.classify_transitions(tr + [(9.0, "LH", "touchdown", (0, 0), 0.0)],
                                         {leg: BETA for leg in LEGS})
    assert [r["time"] for r in rows[:-1]] == [e[0] for e in tr] and all(set(r) == set(analysis.TRANSITION_FIELDS)
                                                                      for r in rows)
    by = {(r["leg"], r["kind"], r["time"]): r for r in rows}
    lf = by["LF", "liftoff", 0.75]
    assert lf["trigger"] == "phase" and lf["at_phase_end"] is False
    assert (lf["f_n"], lf["phi"], lf["chi"]) == CAUSES["liftoff"]["phase"][0]
    assert (lf["f_n_before"], lf["phi_before"], lf["chi_before"]) == CAUSES["liftoff"]["phase"][1]
    rf = by["RF", "touchdown", 0.5]
    assert rf["trigger"] == "load" and rf["at_phase_end"] is True and rf["kind"] == "touchdown"
    last = rows[-1]
    assert last["trigger"] is None and last["at_phase_end"] is None and last["f_n"] is None
    assert last["phi_before"] is None
    assert analysis.classify_transitions(tr, BETA) == rows[:-1]
    other = analysis.classify_transitions(tr, {leg: (0.6 if leg == "LF" else BETA) for leg in LEGS})
    assert {r["trigger"] for r in other if r["leg"] == "LF" and r["kind"] == "liftoff"} == {"unexplained"}
    params = {"beta": 0.76, "controller.RH.beta": 0.8}
    assert analysis.leg_parameter(params, "RH", "beta") == 0.8 and analysis.leg_parameter(params, "LF", "beta") == 0.76
    with pytest.raises(KeyError):
        analysis.leg_parameter(params, "LF", "T_sw")
    s = {"limb_phase": 0.3, "duty_factor_hind": 0.7,
         "limb_phase_sides": {"left": {"coherence": 0.9}, "right": {"coherence": 0.85}}}
    assert analysis.hildebrand_point(s) == {"limb_phase": 0.3, "duty_factor": 0.7, "coherence": 0.85}
    assert analysis.hildebrand_point(s, "a")["label"] == "a"
    assert analysis.hildebrand_point({"limb_phase_sides": {"left": {"coherence": None}}}) == {
        "limb_phase": None, "duty_factor": None, "coherence": None}
    assert analysis.hildebrand_point({})["coherence"] is None

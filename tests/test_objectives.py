"""Known answers of cosim/analysis/objectives.py (issue 26): the fidelity shortfalls and the pattern
distances of constructed summaries, each term set to a stated shortfall (0.5 where it is
not met) so the sum is known."""

import math

import numpy as np
import pytest

from cosim.analysis import objectives as O
from cosim.analysis.objectives import Objective, ObjectiveError, fidelity, fidelity_terms, pattern_distance
from lc_core.interface import LEGS

BETA, L_STR, V_NOM = 0.76, 0.064, 0.05
EXACT = 1e-12


def summary(**legs_over):
    """A walk meeting every target: coherence 1, every lift-off by unloading, stroke L_str,
    duty beta, speed nominal, no heading change, never backwards; legs_over: {leg: {field: v}}."""
    legs = {leg: {"phase_coherence": 1.0, "liftoff_trigger": {"load": 1.0}, "stride_length_m": L_STR,
                  "duty_factor": BETA, "phase_offset": off}
            for leg, off in zip(LEGS, (0.0, 0.5, 0.5, 0.0))}
    for leg, over in legs_over.items():
        legs[leg].update(over)
    return {"status": "ok", "fell": False, "legs": legs, "nominal_speed_mps": V_NOM, "mean_speed_mps": V_NOM,
            "heading_change_deg_per_60s": 0.0, "min_speed_moving_mean_mps": 0.01,
            "parameters": {"beta": BETA, "L_str": L_STR, "sim.warmup": 1.0}}


def test_a_walk_meeting_every_target_scores_zero():
    terms, missing = fidelity_terms(summary())
    assert terms == dict.fromkeys(O.TARGETS, 0.0) and missing == []
    assert fidelity(summary()) == 0.0


def test_each_target_at_a_stated_shortfall():
    s = summary(RF={"phase_coherence": 0.475},                       # (0.95 - 0.475) / 0.95 = 0.5
                LF={"liftoff_trigger": {"load": 0.4}},                # (0.8 - 0.4) / 0.8 = 0.5
                LH={"stride_length_m": L_STR * 1.65},                 # |1.65 - 1| - 0.15 = 0.5
                RH={"duty_factor": 0.8 + 0.05 + 0.5 * 0.8})           # against RH's own beta 0.8
    s["parameters"]["controller.RH.beta"] = 0.8
    s.update(mean_speed_mps=V_NOM * 1.6,                              # |1.6 - 1| - 0.1 = 0.5
             heading_change_deg_per_60s=-50.0,                        # (50 - 5) / 90 = 0.5
             min_speed_moving_mean_mps=-0.5 * V_NOM)                  # 0.5 v_nom backwards
    terms, missing = fidelity_terms(s)
    assert missing == []
    assert terms == pytest.approx({"coherence": 0.5 / 3, "unloading": 0.5 / 4, "stroke": 0.5 / 4,
                                   "duty": 0.5 / 4, "speed": 0.5, "heading": 0.5, "backwards": 0.5}, abs=EXACT)
    assert fidelity(s) == pytest.approx(0.5 / 3 + 3 * 0.5 / 4 + 3 * 0.5, abs=EXACT)


def test_shortfalls_are_clipped_and_tolerances_are_inclusive():
    far = summary(RF={"phase_coherence": -0.2}, LF={"liftoff_trigger": {"load": 0.0}},
                  LH={"stride_length_m": L_STR * 5}, RH={"duty_factor": 0.0})
    far.update(mean_speed_mps=V_NOM * 10, heading_change_deg_per_60s=1000.0, min_speed_moving_mean_mps=-V_NOM * 3)
    t, _ = fidelity_terms(far)
    assert t == pytest.approx({"coherence": 1 / 3, "unloading": 1 / 4, "stroke": 1 / 4,
                               "duty": (0.76 - 0.05) / 0.76 / 4, "speed": 1.0, "heading": 1.0, "backwards": 1.0},
                              abs=EXACT)
    edge = summary(LH={"stride_length_m": L_STR * 1.15 * (1 - 1e-12)}, RH={"duty_factor": BETA - 0.05 + 1e-12})
    edge.update(mean_speed_mps=V_NOM * 0.9 * (1 + 1e-12), heading_change_deg_per_60s=5.0,
                min_speed_moving_mean_mps=0.0)
    t, _ = fidelity_terms(edge)
    assert t == dict.fromkeys(O.TARGETS, 0.0)
    above = summary(RF={"phase_coherence": 0.99}, LF={"liftoff_trigger": {"load": 0.9}})
    assert fidelity(above) == 0.0


def test_missing_figures_count_as_not_met_and_are_named():
    s = summary(RF={"phase_coherence": None}, LF={"liftoff_trigger": None}, LH={"stride_length_m": float("nan")},
                RH={"duty_factor": True})
    del s["mean_speed_mps"], s["heading_change_deg_per_60s"], s["min_speed_moving_mean_mps"]
    terms, missing = fidelity_terms(s)
    assert missing == ["RF.phase_coherence", "LF.liftoff_trigger[load]", "LH.stride_length_m", "RH.duty_factor",
                       "mean_speed_mps", "heading_change_deg_per_60s", "min_speed_moving_mean_mps"]
    assert terms == pytest.approx({"coherence": 1 / 3, "unloading": 1 / 4, "stroke": 1 / 4, "duty": 1 / 4,
                                   "speed": 1.0, "heading": 1.0, "backwards": 1.0}, abs=EXACT)
    assert fidelity_terms({"status": "ok"})[0] == dict.fromkeys(O.TARGETS, 1.0)
    no_nominal = summary()
    no_nominal["nominal_speed_mps"] = 0.0
    terms, missing = fidelity_terms(no_nominal)
    assert terms["speed"] == 1.0 and terms["backwards"] == 1.0
    assert missing == ["mean_speed_mps", "min_speed_moving_mean_mps"]


def test_an_older_summary_takes_the_heading_over_the_walk_and_the_speed_from_the_records():
    s = summary()
    del s["heading_change_deg_per_60s"], s["min_speed_moving_mean_mps"]
    s.update(heading_change_deg=25.0, duration_s=20.0)            # 75 deg per 60 s: (75 - 5) / 90
    t = np.arange(0.0, 4.0, 0.01)
    rec = np.zeros(len(t), dtype=[("time", "f8"), ("speed", "f8")])
    rec["time"], rec["speed"] = t, np.where(t < 2.0, -1.0, -0.5 * V_NOM)   # -1 m/s in the warm-up only
    s["parameters"]["sim.warmup"] = 2.0
    terms, missing = fidelity_terms(s, rec)
    assert missing == []
    assert terms["heading"] == pytest.approx(70 / 90, abs=EXACT)
    assert terms["backwards"] == pytest.approx(0.5, abs=EXACT)
    assert fidelity_terms(s)[1] == ["min_speed_moving_mean_mps"]       # without the records


def test_a_fall_or_a_failure_is_the_worst_value():
    for bad in ({"fell": True}, {"status": "controller error: LF"}):
        s = {**summary(), **bad}
        assert fidelity(s) == O.FALL_VALUE == 7.0
        assert Objective("pattern=trot")(s) == (8.0, {}, [])
        assert O.offsets(s) is None
    assert O.failed({"status": "ok"}) is False and O.failed({}) is False


@pytest.mark.parametrize("name, offsets, distance", [
    ("trot", (0.5, 0.5, 0.0), 0.0),
    ("trot", (0.25, 0.5, 0.0), 2 * 0.25 / 3),                 # RF a quarter off
    ("trot", (0.5, 0.0, 0.5), (0 + 1 + 1) / 3),               # the pace: half a cycle off twice
    ("lateral-sequence walk", (0.5, 0.75, 0.25), 0.0),
    ("lateral-sequence walk", (0.45, 0.85, 0.2), 2 * (0.05 + 0.1 + 0.05) / 3),
    ("pronk", (0.9, 0.1, 0.95), 2 * (0.1 + 0.1 + 0.05) / 3),   # across 0 = 1
])
def test_pattern_distance(name, offsets, distance):
    s = summary(**{leg: {"phase_offset": o} for leg, o in zip(O.FOLLOWERS, offsets)})
    assert pattern_distance(s, name) == pytest.approx(distance, abs=EXACT)
    value, terms, missing = Objective(f"pattern={name.replace(' ', '-')}")(s)
    assert terms["pattern"] == pytest.approx(distance, abs=EXACT) and value == pytest.approx(distance + 0.0)
    assert list(terms) == ["pattern", *O.TARGETS] and missing == []


def test_pattern_distance_without_an_offset_is_one():
    assert pattern_distance(summary(LH={"phase_offset": None}), "trot") == 1.0
    assert pattern_distance({"legs": {}}, "trot") == 1.0


def test_objective_names():
    assert O.template_key("lateral-sequence-walk") == "lateral-sequence walk"
    assert O.template_key(" diagonal-sequence walk ") == "diagonal-sequence walk"
    assert O.template_key("trot") == "trot"
    with pytest.raises(ObjectiveError, match=r"pattern=gallop: unknown gait template \(known: bound, "):
        O.template_key("gallop")
    assert Objective(" fidelity ").spec == "fidelity" and Objective("fidelity").worst == 7.0
    ob = Objective("pattern=lateral-sequence-walk")
    assert ob.spec == "pattern=lateral-sequence walk" and ob.template == "lateral-sequence walk" and ob.worst == 8.0
    for bad in ("speed", "", None, "pattern"):
        with pytest.raises(ObjectiveError, match="unknown objective .known: fidelity, pattern=NAME"):
            Objective(bad)


def test_over_starts_adds_the_same_pattern_shortfall():
    """Three starts: the reference at the trot, one with RF 0.275 off (the largest: (0.275 -
    0.05) / 0.45 = 0.5), one 0.05 off (inside the tolerance)."""
    a = summary()
    b = summary(RF={"phase_offset": 0.775}, LF={"liftoff_trigger": {"load": 0.4}})
    c = summary(RH={"phase_offset": 0.95})
    ob = Objective("fidelity")
    value, terms, missing = ob.over_starts([a, b, c])
    assert terms["same_pattern"] == pytest.approx(0.5, abs=EXACT)
    assert terms["unloading"] == pytest.approx(0.125 / 3, abs=EXACT)
    assert value == pytest.approx(0.125 / 3 + 0.5, abs=EXACT)
    assert O.same_pattern_shortfall([a, c]) == pytest.approx(0.0, abs=EXACT) and O.same_pattern_shortfall([a]) == 0.0
    assert O.same_pattern_shortfall([a, summary(RF={"phase_offset": 0.0})]) == 1.0
    fell = {**summary(), "fell": True}
    assert O.same_pattern_shortfall([a, fell]) == 1.0
    value, terms, missing = ob.over_starts([a, fell])
    assert value == pytest.approx((0.0 + 7.0) / 2 + 1.0) and terms["coherence"] == pytest.approx(0.5)
    _, _, missing = ob.over_starts([a, summary(RF={"phase_coherence": None})])
    assert missing == ["start 1: RF.phase_coherence"]
    assert O.offsets(summary(LH={"phase_offset": None})) is None
    assert O.offsets(a) == (0.5, 0.5, 0.0)
    assert math.isclose(O.SAME_PATTERN_TOL, 0.05)


def test_the_records_reach_the_backwards_term_through_every_entry_point():
    """Without min_speed_moving_mean_mps in the summary and without sim.warmup in its
    parameters (warm-up 0 s): the records' 0.5 s moving mean from t = 0, here -0.5 v_nom."""
    s = summary()
    del s["min_speed_moving_mean_mps"]
    del s["parameters"]["sim.warmup"]
    t = np.arange(0.0, 3.0, 0.01)
    rec = np.zeros(len(t), dtype=[("time", "f8"), ("speed", "f8")])
    rec["time"], rec["speed"] = t, np.where(t < 1.0, -0.5 * V_NOM, V_NOM)
    assert fidelity_terms(s, rec)[0]["backwards"] == pytest.approx(0.5, abs=EXACT)
    assert fidelity(s, rec) == pytest.approx(0.5, abs=EXACT)
    assert fidelity(s) == 1.0                                    # missing without the records
    value, terms, missing = Objective("pattern=trot")(s, rec)
    assert value == pytest.approx(0.5, abs=EXACT) and missing == []


def test_the_rate_per_minute_wins_over_the_whole_walks_heading():
    s = summary()
    s.update(heading_change_deg=25.0, duration_s=20.0)          # 75 deg / 60 s over the walk
    assert fidelity_terms(s)[0]["heading"] == 0.0               # the rate after the warm-up: 0


def test_stroke_against_each_legs_own_l_str():
    s = summary(LH={"stride_length_m": 0.08})
    s["parameters"]["controller.LH.L_str"] = 0.08
    assert fidelity_terms(s)[0]["stroke"] == 0.0
    del s["parameters"]["controller.LH.L_str"]                  # the common L_str: 25 % long
    assert fidelity_terms(s)[0]["stroke"] == pytest.approx((0.08 / 0.064 - 1 - 0.15) / 4, abs=EXACT)


def test_objective_specs_in_full():
    assert Objective("fidelity").template is None
    for bad in ("pattern=trot=x", "pattern==trot"):
        with pytest.raises(ObjectiveError, match="unknown gait template"):
            Objective(bad)
    with pytest.raises(ObjectiveError) as e:
        Objective(None)
    assert str(e.value) == ("--objective '': unknown objective (known: fidelity, pattern=NAME with NAME one of "
                            "lateral-sequence-walk, diagonal-sequence-walk, trot, pace, bound, pronk)")

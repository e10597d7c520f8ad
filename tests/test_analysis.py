"""cosim.analysis.gait: what ended each stance and swing (the seed's transition rules, Section
4.4.3, re-evaluated on the controller's inputs), Hildebrand's limb phase, the trunk's speed
and heading figures; on constructed sequences with known answers and on one short real walk
(the cores in-process) re-evaluated independently from its records."""

import math

import numpy as np
import pytest

from cosim.analysis import gait as analysis
from cosim.analysis.gait import (
    at_phase_end,
    gait_figures,
    hildebrand_figures,
    hildebrand_region,
    moving_mean_min,
    phase_at_AEP,
    transition_trigger,
    trigger_shares,
    trunk_figures,
)
from lc_core.interface import LEGS, PARAMETER_DEFAULTS
from lc_core.oscillator import TWO_PI

BETA = 0.76
AEP = phase_at_AEP(BETA)            # 2 pi (1 - beta), eq. 4.2
GATE_LO = AEP + math.pi / 2.0       # lift-off phase gate
GATE_TD = AEP / 2.0                 # touchdown phase gate
CHI = 10.0


# ------------------------------------------------------------------ triggers
@pytest.mark.parametrize("before, expected", [
    ((11.0, GATE_LO + 0.5, CHI), "load"),     # gate open, still loaded: unloading ended it
    ((4.0, GATE_LO - 0.01, CHI), "phase"),    # unloaded already, gate closed: the gate ended it
    ((11.0, GATE_LO - 0.01, CHI), "both"),
    ((4.0, GATE_LO, CHI), "phase"),           # phi == gate is closed (phi > gate is the rule)
    ((CHI, GATE_LO + 0.5, CHI), "load"),      # f_n == chi is not unloaded (f_n < chi)
    ((4.0, GATE_LO + 0.5, CHI), "unexplained"),   # both held: it would have switched then
    (None, None),
])
def test_liftoff_trigger(before, expected):
    at = (5.0, GATE_LO + 0.51, CHI)
    assert transition_trigger("liftoff", at, before, AEP) == expected


@pytest.mark.parametrize("before, expected", [
    ((0.0, GATE_TD + 0.2, CHI), "load"),      # gate open, foot not loaded: ground contact ended it
    ((3.0, GATE_TD - 0.01, CHI), "phase"),    # foot loaded early in the swing: the gate ended it
    ((0.0, GATE_TD - 0.01, CHI), "both"),
    ((3.0, GATE_TD + 0.2, CHI), "unexplained"),
])
def test_touchdown_trigger(before, expected):
    at = (3.0, GATE_TD + 0.21, CHI)
    assert transition_trigger("touchdown", at, before, AEP) == expected


def test_trigger_uses_chi_of_each_step_and_rejects_a_switch_the_rule_does_not_make():
    # chi_mod = +2 N at the switching step makes 11 N an unloaded foot; one step earlier
    # chi was 10 N and 11 N was loaded: the unloading (threshold raised) ended the stance
    at, before = (11.0, 4.0, 12.0), (11.0, 3.99, 10.0)
    assert transition_trigger("liftoff", at, before, AEP) == "load"
    assert transition_trigger("liftoff", (11.0, 4.0, 10.0), before, AEP) == "unexplained"
    assert transition_trigger("touchdown", (0.0, 1.0, CHI), (0.0, 0.9, CHI), AEP) == "unexplained"
    with pytest.raises(ValueError, match="transition kind 'stance'"):
        transition_trigger("stance", at, before, AEP)


def test_end_of_phase_is_the_held_phase():
    assert at_phase_end("liftoff", (5.0, TWO_PI, CHI), AEP)
    assert not at_phase_end("liftoff", (5.0, TWO_PI - 1e-9, CHI), AEP)
    assert at_phase_end("touchdown", (2.0, AEP, CHI), AEP)
    assert not at_phase_end("touchdown", (2.0, AEP - 1e-3, CHI), AEP)


def test_trigger_shares_of_a_constructed_sequence():
    held = (5.0, TWO_PI, CHI)
    pairs = [((5.0, 4.0, CHI), (11.0, 3.9, CHI)),        # load, mid-stance
             (held, (11.0, TWO_PI, CHI)),                 # load, at the stance's end
             (held, (11.0, TWO_PI, CHI)),                 # load, at the stance's end
             ((5.0, 3.2, CHI), (5.0, 3.0, CHI)),          # phase
             ((5.0, 3.2, CHI), (11.0, 3.0, CHI)),         # both
             ((5.0, 4.0, CHI), (5.0, 3.9, CHI)),          # unexplained: not counted in n
             ((5.0, 4.0, CHI), None)]                     # unknown: not counted
    s = trigger_shares(pairs, "liftoff", AEP)
    assert s["n"] == 5 and s["unexplained"] == 1
    assert s["load"] == pytest.approx(3 / 5) and s["phase"] == pytest.approx(1 / 5)
    assert s["both"] == pytest.approx(1 / 5) and s["load_at_phase_end"] == pytest.approx(2 / 5)
    empty = trigger_shares([], "touchdown", AEP)
    assert empty["n"] == 0 and empty["load"] is None


def test_gait_figures_carry_the_triggers_after_the_warm_up():
    # one leg cycling with period 1 s; its first lift-off (in the warm-up) by the gate,
    # the others by unloading; the other legs silent
    tr = []
    for k in range(5):
        t_td, t_lo = float(k), k + 0.75
        tr.append((t_td, "LF", "touchdown", (0.05 * k, 0.1), 0.032, (3.0, 1.0, CHI), (0.0, 0.99, CHI)))
        before = (5.0, 3.0, CHI) if k == 0 else (11.0, 4.0, CHI)
        tr.append((t_lo, "LF", "liftoff", (0.05 * k, 0.1), -0.030, (5.0, 4.01, CHI), before))
    legs, _, _, _ = gait_figures(sorted(tr), 0.8, 5.0, beta={leg: BETA for leg in LEGS})
    lf = legs["LF"]
    assert lf["liftoff_trigger"]["n"] == 4 and lf["liftoff_trigger"]["load"] == 1.0
    assert lf["touchdown_trigger"]["n"] == 4 and lf["touchdown_trigger"]["load"] == 1.0
    assert lf["duty_factor"] == pytest.approx(0.75)
    assert lf["stride_length_m_min"] == pytest.approx(0.062) == lf["stride_length_m_max"]
    assert legs["RF"]["liftoff_trigger"]["n"] == 0
    legs5, *_ = gait_figures([t[:5] for t in tr], 0.8, 5.0)      # the old 5-tuples: no triggers
    assert "liftoff_trigger" not in legs5["LF"] and legs5["LF"]["duty_factor"] == lf["duty_factor"]


# ------------------------------------------------------------------ Hildebrand
def footfalls(offsets, n=8, period=1.0, periods=None):
    """Touchdown transitions of the four legs at t = (k + offset) * period."""
    out = []
    for leg, off in offsets.items():
        T = (periods or {}).get(leg, period)
        for k in range(n):
            out.append(((k + off) * T, leg, "touchdown", (0.0, 0.0), 0.0))
    return sorted(out)


@pytest.mark.parametrize("offsets, limb_phase, hildebrand, couplets, template", [
    # footfall times vs LH; the classic name from the LF-referenced templates too
    ({"LH": 0.0, "LF": 0.3, "RH": 0.5, "RF": 0.8}, 0.3, "lateral-sequence walk", "diagonal", "lateral-sequence walk"),
    ({"LH": 0.0, "LF": 0.7, "RH": 0.5, "RF": 0.2}, 0.7, "diagonal-sequence walk", "diagonal",
     "diagonal-sequence walk"),
    ({"LH": 0.0, "LF": 0.8, "RH": 0.5, "RF": 0.3}, 0.8, "diagonal-sequence walk", "lateral", "diagonal-sequence walk"),
    ({"LH": 0.0, "LF": 0.5, "RH": 0.5, "RF": 0.0}, 0.5, "trot", "diagonal", "trot"),
    ({"LH": 0.02, "LF": 0.0, "RH": 0.52, "RF": 0.5}, 0.98, "pace", "lateral", "pace"),
])
def test_limb_phase_of_the_classic_patterns(offsets, limb_phase, hildebrand, couplets, template):
    tr = footfalls(offsets)
    legs = {leg: {"duty_factor": 0.75} for leg in LEGS}
    h = hildebrand_figures(tr, 0.0, legs)
    assert h["limb_phase"] == pytest.approx(limb_phase, abs=1e-9)
    for side in ("left", "right"):
        assert h["limb_phase_sides"][side]["limb_phase"] == pytest.approx(limb_phase, abs=1e-9)
        assert h["limb_phase_sides"][side]["coherence"] == pytest.approx(1.0)
        assert h["limb_phase_sides"][side]["n"] >= 6
    assert h["duty_factor_hind"] == 0.75
    assert h["hildebrand_gait"] == hildebrand and h["hildebrand_couplets"] == couplets
    assert gait_figures(tr, 0.0, 8.0)[2] == template


def test_limb_phase_on_the_circle_and_a_drifting_fore_leg():
    # fore footfalls alternately just before and just after the hind ones: mean 0, not 0.5
    tr = []
    for k in range(11):                 # fore footfalls of k = 0..9 have a hind cycle
        for hind, fore in (("LH", "LF"), ("RH", "RF")):
            tr.append((float(k), hind, "touchdown", (0, 0), 0.0))
            tr.append((k + (0.03 if k % 2 else 0.97), fore, "touchdown", (0, 0), 0.0))
    h = hildebrand_figures(sorted(tr), 0.0, {leg: {"duty_factor": 0.7} for leg in LEGS})
    assert min(h["limb_phase"], 1 - h["limb_phase"]) < 1e-9
    assert h["limb_phase_coherence"] == pytest.approx(math.cos(2 * math.pi * 0.03), abs=1e-9)
    # a fore leg at a 10 % longer period drifts through the hind cycle: no name
    drift = footfalls({"LH": 0.0, "LF": 0.25, "RH": 0.5, "RF": 0.75}, n=20, periods={"LF": 1.1})
    h = hildebrand_figures(drift, 0.0, {leg: {"duty_factor": 0.7} for leg in LEGS})
    assert h["limb_phase_sides"]["left"]["coherence"] < 0.5
    assert h["limb_phase_sides"]["right"]["coherence"] == pytest.approx(1.0)
    assert h["hildebrand_gait"] == "irregular" and h["hildebrand_couplets"] is None


def test_hildebrand_regions():
    assert hildebrand_region(0.3, 0.7) == "lateral-sequence walk"
    assert hildebrand_region(0.3, 0.4) == "lateral-sequence run"
    assert hildebrand_region(0.7, 0.6) == "diagonal-sequence walk"
    assert hildebrand_region(0.46, 0.6) == "trot" and hildebrand_region(0.03, 0.6) == "pace"
    assert hildebrand_region(0.44, 0.6) == "lateral-sequence walk"
    assert analysis.hildebrand_couplets(0.25) == "singlefoot" and analysis.hildebrand_couplets(0.9) == "lateral"
    assert hildebrand_region(None, 0.6) is None


def test_hildebrand_plot_writes_the_points(tmp_path):
    from cosim.output.plots import hildebrand_plot

    rows = [{"limb_phase": 0.3, "duty_factor": 0.75, "label": "a", "coherence": 0.99},
            {"limb_phase": 0.6, "duty_factor": 0.62, "coherence": 0.3},
            {"limb_phase": None, "duty_factor": 0.7}]
    hildebrand_plot(rows, tmp_path / "h.png")
    import matplotlib.image as mpimg
    img = mpimg.imread(tmp_path / "h.png")
    assert img.shape[0] > 300 and img.std() > 0.05


# ------------------------------------------------------------------ the trunk
def trunk_records(t, speed, yaw):
    rec = np.zeros(len(t), dtype=[("time", "f8"), ("speed", "f8"), ("yaw", "f8")])
    rec["time"], rec["speed"], rec["yaw"] = t, speed, yaw
    return rec


def test_speed_moving_mean_and_heading_rate():
    t = np.arange(0, 10.0 + 1e-9, 0.005)
    v = 0.05 + 0.1 * np.sin(2 * math.pi * t)        # period 1 s: a 0.5 s mean dips to 0.05 - 0.2 / pi
    v[t < 1.0] = -1.0                               # the warm-up's lurch is not counted
    yaw = (3.0 + 0.01 * t + math.pi) % (2 * math.pi) - math.pi     # wraps through pi
    rec = trunk_records(t, v, yaw)
    f = trunk_figures(rec, 1.0)
    assert f["min_speed_moving_mean_mps"] == pytest.approx(0.05 - 0.2 / math.pi, abs=2e-4)
    assert f["heading_change_deg_per_60s"] == pytest.approx(math.degrees(0.6), rel=1e-9)
    assert moving_mean_min(t, v, 0.0) < -0.5
    assert moving_mean_min(t[:50], v[:50], 0.0) is None            # shorter than one window


def test_support_figures_of_constructed_records():
    """A 1 s cycle sampled at 10 ms: LF swings over [0.0, 0.2), RH (its diagonal) over
    [0.1, 0.3) in every cycle, RF and LH never; loads 2 N on RH, 20 N on the rest."""
    t = np.arange(0.0, 5.0, 0.01)
    ph = t % 1.0
    names = ["time", "speed"] + [f"{leg}_{n}" for leg in LEGS for n in ("stance", "f_n")]
    rec = np.zeros(len(t), dtype=[(n, float) for n in names])
    rec["time"] = t
    rec["speed"] = 0.3 * (ph < 0.2 - 1e-9)       # 0.3 m/s while LF swings, at rest otherwise
    for leg in LEGS:
        rec[f"{leg}_stance"] = 1.0
        rec[f"{leg}_f_n"] = 2.0 if leg == "RH" else 20.0
    rec["LF_stance"][ph < 0.2 - 1e-9] = 0.0
    rec["RH_stance"][(ph >= 0.1 - 1e-9) & (ph < 0.3 - 1e-9)] = 0.0
    rec["LF_f_n"][rec["LF_stance"] == 0] = 0.0
    f = analysis.support_figures(rec, 0.95)
    # after the warm-up (t >= 0.95): complete LF swings start at 1, 2, 3, 4 s
    lf = f["during_swing"]["LF"]
    assert lf["swings"] == 4 and lf["diagonal_lifts_share"] == 1.0
    assert lf["diagonal_load_N"] == pytest.approx(2.0)
    assert lf["ipsilateral_load_N"] == pytest.approx(20.0) and lf["contralateral_load_N"] == pytest.approx(20.0)
    rh = f["during_swing"]["RH"]
    assert rh["swings"] == 4 and rh["diagonal_lifts_share"] == 1.0
    assert rh["diagonal_load_N"] == pytest.approx(20.0 * 0.5)        # LF swings over half of RH's swing
    assert f["during_swing"]["RF"] is None and f["during_swing"]["LH"] is None
    sh = f["support_shares"]
    assert sh["4"] == pytest.approx(0.7, abs=0.01) and sh["3"] == pytest.approx(0.2, abs=0.01)
    assert sh["2"] == pytest.approx(0.1, abs=0.01) and sh["1_or_0"] == 0.0
    # [0, 0.1): LF alone up (3 feet, moving), [0.1, 0.2): LF and RH up (2 feet, moving)
    v = f["speed_by_support"]
    assert v["4"] == 0.0 and v["3"] == pytest.approx(0.3 * 0.5, abs=0.02) and v["2"] == pytest.approx(0.3)
    assert v["1_or_0"] is None
    assert analysis.support_figures(rec[:0], 0.95)["support_shares"] is None


def test_drift_figures_compare_the_first_and_the_last_minute():
    """Touchdowns every 1 s for 300 s: RF half a cycle after LF throughout, LH at 0.25
    for the first 150 s and at 0.40 after; the walk's first and last minutes say so."""
    def walk(lh_late):
        tr = []
        for k in range(300):
            for leg, off in (("LF", 0.0), ("RF", 0.5), ("RH", 0.75), ("LH", 0.25 if k < 150 else lh_late)):
                tr.append((k + off, leg, "touchdown"))
        return sorted(tr)
    d = analysis.drift_figures(walk(0.40), 3.0, 300.0)
    assert d["offsets_first_window"]["LH"] == pytest.approx(0.25)
    assert d["offsets_last_window"]["LH"] == pytest.approx(0.40)
    assert d["offsets_last_window"]["RF"] == pytest.approx(0.5)
    assert d["offset_drift"] == pytest.approx(0.15) and d["drift_window_s"] == 60.0
    assert analysis.drift_figures(walk(0.25), 3.0, 300.0)["offset_drift"] == pytest.approx(0.0, abs=1e-9)
    assert analysis.drift_figures(walk(0.40), 3.0, 100.0) == {}       # shorter than two windows
    assert analysis.circular_distance(0.95, 0.05) == pytest.approx(0.1)


# ------------------------------------------------------------------ one real walk
def run_recorded_walk(*overrides):
    """4 s at the default scenario, the cores in-process, recorded at every communication step."""
    from cosim.masters.native import run_walk
    from cosim.scenario.model import Scenario

    sc = Scenario.load(None, ["sim.duration=4", "sim.warmup=1", "sim.output_interval=0.001", *overrides])
    return sc, run_walk(sc, backend="direct")


@pytest.fixture(scope="module")
def walk():
    return run_recorded_walk("inhibition.enabled=false")        # the seed's uncoupled legs: chi = chi_hat


@pytest.fixture(scope="module")
def coordinated_walk():
    """The same with the coordination mechanism driving chi_mod (the threshold moves per step)."""
    return run_recorded_walk("coordination.enabled=true")


def conditions(stance, f_n, phi, chi, aep):
    """Section 4.4.3, written out again: both conditions of the transition out of the phase."""
    if stance:
        return f_n < chi, phi > aep + math.pi / 2.0
    return f_n > 0.0, phi > aep / 2.0


@pytest.mark.parametrize("which", ["walk", "coordinated_walk"])
def test_walk_transitions_follow_the_seed_rule_at_every_step(which, request):
    """Every step's (f_n, phi, chi) in the records, re-evaluated with the rule: the controller
    switched exactly where both conditions held, so the recorded values are the ones it used
    (chi = chi_hat without coordination, moving with chi_mod with it)."""
    sc, res = request.getfixturevalue(which)
    rec = res.records
    assert res.summary["status"] == "ok" and len(rec) == 4001
    assert all(sc.controllers[leg].beta == PARAMETER_DEFAULTS["beta"] for leg in LEGS)
    aep = phase_at_AEP(PARAMETER_DEFAULTS["beta"])
    moving = [leg for leg in LEGS if len(np.unique(rec[f"{leg}_chi"])) > 1]
    assert (moving != []) == (which == "coordinated_walk")
    for leg in LEGS:
        st, fn, phi, chi = (rec[f"{leg}_{n}"] for n in ("stance", "f_n", "phi", "chi"))
        if leg not in moving:
            assert (chi == sc.controllers[leg].chi_hat).all()
        switched = st[1:] != st[:-1]
        predicted = np.array([all(conditions(bool(s), f, p, c, aep)) for s, f, p, c in
                              zip(st[:-1], fn[:-1], phi[:-1], chi[:-1])])
        assert switched.sum() >= 4, leg
        assert np.array_equal(switched, predicted), leg
        t_sw = rec["time"][:-1][switched]
        t_tr = [tr[0] for tr in res.transitions if tr[1] == leg]
        assert np.allclose(t_sw, t_tr, atol=1e-12), leg


@pytest.mark.parametrize("which", ["walk", "coordinated_walk"])
def test_walk_summary_trigger_shares_match_the_records(which, request):
    sc, res = request.getfixturevalue(which)
    rec, s = res.records, res.summary
    t = rec["time"]
    aep = phase_at_AEP(PARAMETER_DEFAULTS["beta"])
    for leg in LEGS:
        st, fn, phi, chi = (rec[f"{leg}_{n}"] for n in ("stance", "f_n", "phi", "chi"))
        counts = {"liftoff": {"load": 0, "phase": 0, "both": 0}, "touchdown": {"load": 0, "phase": 0, "both": 0}}
        for k in np.flatnonzero(st[1:] != st[:-1]):
            if t[k] < sc.sim.warmup or k == 0:
                continue
            kind = "liftoff" if st[k] else "touchdown"
            load0, gate0 = conditions(bool(st[k]), fn[k - 1], phi[k - 1], chi[k - 1], aep)
            counts[kind]["load" if gate0 else "phase" if load0 else "both"] += 1
        for kind, c in counts.items():
            got = s["legs"][leg][f"{kind}_trigger"]
            n = sum(c.values())
            assert got["n"] == n > 0 and got["unexplained"] == 0, (leg, kind)
            assert sum(got[k] for k in analysis.TRIGGERS) == pytest.approx(1.0)
            for k in analysis.TRIGGERS:
                assert got[k] == pytest.approx(c[k] / n), (leg, kind, k)


def test_walk_summary_has_the_mechanism_figures(walk, tmp_path):
    from cosim.output.results import write_all
    from cosim.robot import load_robot

    sc, res = walk
    s = res.summary
    W = load_robot().weight
    assert s["weight_N"] == pytest.approx(W)
    assert s["chi_hat_over_quarter_weight"] == pytest.approx(sc.controller.chi_hat / (W / 4))
    assert 0.0 <= s["limb_phase"] < 1.0 and 0.0 <= s["limb_phase_coherence"] <= 1.0
    assert set(s["limb_phase_sides"]) == {"left", "right"}
    assert s["hildebrand_gait"] is not None and 0.3 < s["duty_factor_hind"] < 1.0
    rec = res.records
    after = rec["speed"][rec["time"] >= sc.sim.warmup]
    k = int(round(0.5 / 0.001))
    c = np.cumsum(np.r_[0.0, after])
    assert s["min_speed_moving_mean_mps"] == pytest.approx(((c[k:] - c[:-k]) / k).min(), abs=1e-9)
    dyaw = math.degrees(np.unwrap(rec["yaw"][rec["time"] >= sc.sim.warmup])[[0, -1]] @ [-1, 1])
    assert s["heading_change_deg_per_60s"] == pytest.approx(dyaw * 60 / (4.0 - sc.sim.warmup))
    for leg in LEGS:
        L = s["legs"][leg]
        assert L["stride_length_m_min"] <= L["stride_length_m"] <= L["stride_length_m_max"]
    assert s["support_shares"] == analysis.support_figures(rec, sc.sim.warmup)["support_shares"]
    assert sum(s["support_shares"].values()) == pytest.approx(1.0)
    for leg in LEGS:
        d = s["during_swing"][leg]
        assert d["swings"] >= 1 and 0.0 <= d["diagonal_lifts_share"] <= 1.0
    out = write_all(tmp_path / "w", res)
    assert (out / "loads.png").is_file()
    lines = (out / "transitions.csv").read_text().splitlines()
    assert lines[0].startswith("time,leg,kind,trigger") and len(lines) == len(res.transitions) + 1

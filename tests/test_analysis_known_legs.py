"""Known answers of the gait figures (issue 26; stated patterns, analysis_known_support.py): per leg:
offsets, duty factors, drift, missing and extra steps, random patterns.
"""

import math

import numpy as np
from analysis_known_support import BETA, EXACT, FOLLOWERS, Pattern, approx, circ, lsw
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_properties import SCALE

from cosim.analysis import gait as analysis
from cosim.analysis.gait import (
    GAIT_TEMPLATES,
    gait_figures,
    hildebrand_figures,
)
from lc_core.interface import LEGS


# ------------------------------------------------------------------ per leg
def test_the_stated_walk_is_recovered_leg_by_leg():
    """12 cycles of 1.2 s at duty 0.7, stroke 60 mm, advance 80 mm and 6 mm sideways per
    cycle, warm-up 2 s; LF's lift-offs by load, phase, both, end in turn; RH's touchdowns all
    by the gate."""
    p = lsw(duty=0.7, cycle=1.2, liftoff_by={"LF": ("load", "phase", "both", "end")},
            touchdown_by={"RH": ("phase",)}, sideways=0.006)
    legs, order, gait, dist = gait_figures(p.transitions(), 2.0, 14.4, beta=BETA)
    for leg in LEGS:
        L = legs[leg]
        after = [k for k in range(12) if p.td(leg, k) >= 2.0]
        assert L["touchdowns"] == 12                       # the warm-up's count too
        assert L["cycles"] == len(after) - 1
        assert L["duty_factor"] == approx(0.7)
        assert L["stance_duration_s"] == approx(0.84) and L["swing_duration_s"] == approx(0.36)
        assert L["cycle_duration_s"] == approx(1.2)
        assert L["stride_length_m"] == approx(0.06)
        assert L["stride_length_m_min"] == approx(0.06) and L["stride_length_m_max"] == approx(0.06)
        assert L["footprint_stride_m"] == approx(math.hypot(0.08, 0.006))
        assert L["phase_coherence"] == approx(1.0)
    # LF's touchdowns after 2 s: k = 2..11; lift-offs at k * 1.2 + 0.84 >= 2: k = 1..11, causes
    # k % 4 -> load, phase, both, end (end counts as load)
    causes = [("load", "phase", "both", "end")[k % 4] for k in range(1, 12)]
    lf = legs["LF"]["liftoff_trigger"]
    assert lf["n"] == 11 and lf["unexplained"] == 0
    assert lf["load"] == approx(sum(c in ("load", "end") for c in causes) / 11)
    assert lf["phase"] == approx(causes.count("phase") / 11) and lf["both"] == approx(causes.count("both") / 11)
    assert lf["load_at_phase_end"] == approx(causes.count("end") / 11)
    rh = legs["RH"]["touchdown_trigger"]
    assert rh["phase"] == 1.0 and rh["load"] == 0.0 and rh["both"] == 0.0 and rh["load_at_phase_end"] == 0.0
    for leg in ("RF", "LH"):
        assert legs[leg]["liftoff_trigger"]["load"] == 1.0 and legs[leg]["liftoff_trigger"]["load_at_phase_end"] == 0
    assert {leg: legs[leg]["phase_offset"] for leg in LEGS} == {
        "LF": 0.0, "RF": approx(0.5), "LH": approx(0.75), "RH": approx(0.25)}
    assert order == ["LF", "RH", "RF", "LH"]
    assert gait == "lateral-sequence walk" and dist == approx(0.0)


def test_a_missing_step():
    """RF's step 5 unrecorded: the pair of touchdowns around it spans two cycles (duty
    0.75 / 2 for it, one stance, a swing of 2 - 0.75 cycles, two advances); LF's step 6
    unrecorded: RF's touchdowns in LF's double cycle fall at 0.25 and 0.75 of it, which
    cancel on the circle: offset 0.5, coherence (n - 2) / n."""
    p = lsw(missing=(("RF", 5),))
    legs, *_ = gait_figures(p.transitions(), 0.0, 12.0, beta=BETA)
    rf = legs["RF"]
    assert rf["touchdowns"] == 11 and rf["cycles"] == 10
    assert rf["duty_factor"] == approx((9 * 0.75 + 0.375) / 10)
    assert rf["stance_duration_s"] == approx(0.75)
    assert rf["swing_duration_s"] == approx((9 * 0.25 + 1.25) / 10)
    assert rf["cycle_duration_s"] == approx(11 / 10)
    assert rf["footprint_stride_m"] == approx(0.08 * 11 / 10)
    assert rf["stride_length_m"] == approx(0.06)
    assert rf["phase_offset"] == approx(0.5) and rf["phase_coherence"] == approx(1.0)

    q = lsw(missing=(("LF", 6),))
    legs, *_ = gait_figures(q.transitions(), 0.0, 12.0, beta=BETA)
    # LF's cycles: 9 single ones and the double [5, 7): RF's touchdowns at 0.5 of the
    # single ones (k = 0..4, 7..10: 9 of them), at 5.5 and 6.5 in the double one
    assert legs["RF"]["phase_offset"] == approx(0.5)
    assert legs["RF"]["phase_coherence"] == approx(9 / 11)
    assert legs["LF"]["cycle_duration_s"] == approx(11 / 10)


def test_an_extra_step():
    """LH bounces in its step 4: up 0.2 s after touchdown, down 0.1 s later (stroke then
    10 mm short of +stroke/2): two short cycles instead of one."""
    p = lsw(extra={("LH", 4): (0.2, 0.1)})
    legs, *_ = gait_figures(p.transitions(), 0.0, 12.0, beta=BETA)
    lh = legs["LH"]
    duty = [0.75] * 10 + [0.2 / 0.3, (0.75 - 0.3) / 0.7]
    stance = [0.75] * 10 + [0.2, 0.45]
    swing = [0.25] * 10 + [0.1, 0.25]
    stride = [0.06] * 10 + [0.01, 0.05]
    assert lh["touchdowns"] == 13 and lh["cycles"] == 12
    assert lh["duty_factor"] == approx(np.mean(duty))
    assert lh["stance_duration_s"] == approx(np.mean(stance)) and lh["swing_duration_s"] == approx(np.mean(swing))
    assert lh["cycle_duration_s"] == approx(11 / 12)
    assert lh["stride_length_m"] == approx(np.mean(stride))
    assert lh["stride_length_m_min"] == approx(0.01) and lh["stride_length_m_max"] == approx(0.06)
    assert lh["footprint_stride_m"] == approx(0.08 * 11 / 12)
    # the extra touchdown at 4.75 + 0.3 lies at 0.05 of LF's cycle [5, 6): offsets 0.75 (x 11) and 0.05
    a = 2 * math.pi * np.array([0.75] * 11 + [0.05])
    z = np.exp(1j * a).mean()
    assert lh["phase_coherence"] == approx(abs(z))
    assert lh["phase_offset"] == approx((np.angle(z) / (2 * math.pi)) % 1.0)


def test_a_drifting_leg():
    """RH's offset grows by d = 0.004 per cycle from 0.2 (k = 0..49): the mean offset is
    the middle one, and the coherence is the Dirichlet kernel |sin(pi n d) / (n sin(pi d))|
    of the n offsets (RH's touchdowns in LF's 49 cycles: k = 0..48)."""
    d, n = 0.004, 49
    p = Pattern({"LF": 0.0, "RF": 0.5, "LH": 0.75, "RH": 0.2}, n=50, drift={"RH": d})
    legs, _, gait, dist = gait_figures(p.transitions(), 0.0, 50.0, beta=BETA)
    assert legs["RH"]["phase_offset"] == approx(0.2 + d * (n - 1) / 2)
    assert legs["RH"]["phase_coherence"] == approx(abs(math.sin(math.pi * n * d) / (n * math.sin(math.pi * d))))
    assert legs["RH"]["cycle_duration_s"] == approx(1 + d)
    # mean RH offset 0.296: 0.046 from the lateral-sequence walk's 0.25; the coherence
    # (0.938) is above COHERENCE_MIN, so the pattern is still claimed
    assert gait == "lateral-sequence walk" and dist == approx(0.2 + d * 24 - 0.25)


def test_drift_figures_of_a_drifting_leg():
    """The same drift over 200 cycles, windows of 10 s after a 0.5 s warm-up: LF's cycles
    k = 1..9 in the first window, k = 191..199 in the last (t_end = 200.5)."""
    d = 0.001
    p = Pattern({"LF": 0.0, "RF": 0.5, "LH": 0.75, "RH": 0.5}, n=201, drift={"RH": d})
    f = analysis.drift_figures(p.transitions(), 0.5, 200.5, window=10.0)
    assert f["offsets_first_window"]["RH"] == approx(0.5 + 5 * d)
    assert f["offsets_last_window"]["RH"] == approx(0.5 + 195 * d)
    assert f["offsets_first_window"]["LH"] == approx(0.75) and f["offsets_last_window"]["RF"] == approx(0.5)
    assert f["offset_drift"] == approx(190 * d) and f["drift_window_s"] == 10.0
    assert analysis.drift_figures(p.transitions(), 0.5, 20.49, window=10.0) == {}   # < two windows
    assert analysis.drift_figures(p.transitions(), 0.5, 20.5, window=10.0) != {}
    silent = [tr for tr in p.transitions() if tr[1] != "LH" or tr[0] < 100]      # LH stops
    assert analysis.drift_figures(silent, 0.5, 200.5, window=10.0)["offset_drift"] is None


def test_too_few_steps_give_none():
    p = lsw(n=1)
    legs, order, gait, dist = gait_figures(p.transitions(), 0.0, 2.0, beta=BETA)
    for leg in LEGS:
        L = legs[leg]
        assert L["touchdowns"] == 1 and L["cycles"] == 0
        assert all(L[k] is None for k in ("duty_factor", "swing_duration_s", "stance_duration_s",
                                          "cycle_duration_s", "stride_length_m", "footprint_stride_m",
                                          "phase_offset", "phase_coherence"))
    assert order == [] and (gait, dist) == ("none", None)
    h = hildebrand_figures(p.transitions(), 0.0, legs)
    assert h["limb_phase"] is None and h["hildebrand_gait"] is None and h["duty_factor_hind"] is None


@settings(max_examples=max(10, int(60 * SCALE)), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(offs=st.tuples(*[st.floats(0.02, 0.98)] * 3), duty=st.floats(0.3, 0.9), cycle=st.floats(0.4, 2.0),
       n=st.integers(3, 14), stroke=st.floats(0.01, 0.1), advance=st.floats(0.0, 0.2),
       causes=st.lists(st.sampled_from(("load", "phase", "both", "end")), min_size=1, max_size=5),
       warm=st.floats(0.0, 1.5))
def test_random_patterns_are_recovered(offs, duty, cycle, n, stroke, advance, causes, warm):
    p = Pattern({"LF": 0.0, **dict(zip(FOLLOWERS, offs))}, duty=duty, cycle=cycle, n=n, stroke=stroke,
                advance=advance, liftoff_by={leg: tuple(causes) for leg in LEGS},
                touchdown_by={"LF": tuple(reversed(causes))})
    warmup = warm * cycle
    legs, order, gait, dist = gait_figures(p.transitions(), warmup, (n + 1) * cycle, beta=BETA)
    for leg in LEGS:
        L = legs[leg]
        tds = [k for k in range(n) if p.td(leg, k) >= warmup]
        assert L["touchdowns"] == n and L["cycles"] == max(0, len(tds) - 1)
        if len(tds) > 1:
            assert L["duty_factor"] == approx(duty) and L["cycle_duration_s"] == approx(cycle)
            assert L["stance_duration_s"] == approx(duty * cycle)
            assert L["swing_duration_s"] == approx((1 - duty) * cycle)
            assert L["stride_length_m"] == approx(stroke) and L["footprint_stride_m"] == approx(advance)
        los = [k for k in range(n) if p.td(leg, k) + duty * cycle >= warmup]
        got = [causes[k % len(causes)] for k in los]
        lo = L["liftoff_trigger"]
        assert lo["n"] == len(got)
        if got:
            assert lo["load"] == approx(sum(c in ("load", "end") for c in got) / len(got))
            assert lo["load_at_phase_end"] == approx(got.count("end") / len(got))
            assert lo["phase"] == approx(got.count("phase") / len(got))
    td_causes = tuple(reversed(causes))
    got = [td_causes[k % len(td_causes)] for k in range(n) if p.td("LF", k) >= warmup]
    td = legs["LF"]["touchdown_trigger"]
    assert td["n"] == len(got) and td["unexplained"] == 0
    if got:
        assert td["load"] == approx(sum(c in ("load", "end") for c in got) / len(got))
        assert td["both"] == approx(got.count("both") / len(got))
        assert td["load_at_phase_end"] == approx(got.count("end") / len(got))
    known = [leg for leg in LEGS if legs[leg]["phase_offset"] is not None]
    assert order == sorted(known, key=lambda leg: legs[leg]["phase_offset"])
    for leg, o in zip(FOLLOWERS, offs):
        if legs[leg]["phase_offset"] is not None:
            assert circ(legs[leg]["phase_offset"], o) < EXACT
            assert legs[leg]["phase_coherence"] == approx(1.0)
    if gait not in ("none", "irregular"):
        assert dist <= 0.125
        assert max(circ(o, t) for o, t in zip(offs, GAIT_TEMPLATES[gait])) == approx(dist)
    # the limb phase: LF's touchdown in LH's cycle, RF's in RH's
    h = hildebrand_figures(p.transitions(), warmup, legs)
    for side, (hind, fore) in analysis.SIDES.items():
        s = h["limb_phase_sides"][side]
        if s["limb_phase"] is not None:
            expect = p.offsets[fore] - p.offsets[hind]
            assert circ(s["limb_phase"], expect) < EXACT and s["coherence"] == approx(1.0)

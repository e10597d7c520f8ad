"""Known answers for every gait figure of summary.json (issue 26).

The records are synthetic, built from a stated pattern (class Pattern): per leg a touchdown
offset vs LF, a duty factor, a cycle time, a stance stroke (the foot's x in the hip frame
from +stroke/2 at touchdown to -stroke/2 at lift-off), the body's advance per cycle (the
footprint stride), what triggered each lift-off and touchdown (the (f_n, phi, chi) at the
switching step and one step before, as cosim.master.run_walk records them), an optional
drift of an offset, a missing step and an extra one (a bounce).  From these the figures of
cosim.analysis (gait_figures, hildebrand_figures, trunk_figures, support_figures,
drift_figures, trigger_shares, classify) and of cosim.master.summarize must come back
exactly (to 1e-9, float rounding) or within the tolerance stated at the assertion.
"""

import math
from dataclasses import dataclass, field

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_properties import SCALE

from cosim import analysis, summary_schema
from cosim.analysis import (
    COHERENCE_MIN,
    GAIT_TEMPLATES,
    classify,
    gait_figures,
    hildebrand_couplets,
    hildebrand_figures,
    hildebrand_region,
    phase_at_AEP,
    support_figures,
    trunk_figures,
)
from lc_core.interface import LEGS
from lc_core.oscillator import TWO_PI

EXACT = 1e-9
BETA = 0.75
CHI = 12.0
AEP = phase_at_AEP(BETA)            # 2 pi (1 - beta), eq. 4.2
GATE_LO = AEP + math.pi / 2.0       # lift-off gate (Section 4.4.3)
GATE_TD = AEP / 2.0                 # touchdown gate
FOLLOWERS = ("RF", "LH", "RH")
Y_FOOT = {"LF": 0.1, "RF": -0.1, "LH": 0.1, "RH": -0.1}

# (at, before): (f_n, phi, chi) at the switching step and one step before, for each cause;
# "end" is a lift-off (touchdown) by load with the phase held at 2 pi (phi_AEP)
CAUSES = {
    "liftoff": {"load": ((CHI - 1, GATE_LO + 0.2, CHI), (CHI + 1, GATE_LO + 0.1, CHI)),
                "phase": ((CHI - 1, GATE_LO + 0.01, CHI), (CHI - 1, GATE_LO - 0.01, CHI)),
                "both": ((CHI - 1, GATE_LO + 0.01, CHI), (CHI + 1, GATE_LO - 0.01, CHI)),
                "end": ((CHI - 1, TWO_PI, CHI), (CHI + 1, TWO_PI, CHI))},
    "touchdown": {"load": ((1.0, GATE_TD + 0.2, CHI), (0.0, GATE_TD + 0.1, CHI)),
                  "phase": ((1.0, GATE_TD + 0.01, CHI), (1.0, GATE_TD - 0.01, CHI)),
                  "both": ((1.0, GATE_TD + 0.01, CHI), (0.0, GATE_TD - 0.01, CHI)),
                  "end": ((1.0, AEP, CHI), (0.0, AEP, CHI))},
}


@dataclass
class Pattern:
    offsets: dict                       # leg: touchdown offset vs LF [cycle]
    duty: float = 0.75
    cycle: float = 1.0                  # s
    n: int = 12                         # cycles
    stroke: float = 0.06                # m
    advance: float = 0.08               # m per cycle
    liftoff_by: dict = field(default_factory=dict)      # leg: causes, cycled over the steps
    touchdown_by: dict = field(default_factory=dict)
    drift: dict = field(default_factory=dict)           # leg: offset change per cycle
    jitter: dict = field(default_factory=dict)          # leg: offset additions, cycled over the steps
    sideways: float = 0.0               # m per cycle: the feet's world y moves too
    missing: tuple = ()                 # (leg, k): step k's touchdown and lift-off not recorded
    extra: dict = field(default_factory=dict)           # (leg, k): (a, b) lift-off a s after
    #                                     step k's touchdown, down again b s later

    def td(self, leg, k):
        jit = self.jitter.get(leg, (0.0,))
        return (k + self.offsets[leg] + self.drift.get(leg, 0.0) * k + jit[k % len(jit)]) * self.cycle

    def transitions(self):
        tr = []
        for leg in LEGS:
            for k in range(self.n):
                if (leg, k) in self.missing:
                    continue
                t0 = self.td(leg, k)
                xy = (k * self.advance, Y_FOOT[leg] + k * self.sideways)
                lo = self.liftoff_by.get(leg, ("load",))
                tdc = self.touchdown_by.get(leg, ("load",))
                tr.append((t0, leg, "touchdown", xy, self.stroke / 2) + CAUSES["touchdown"][tdc[k % len(tdc)]])
                tr.append((t0 + self.duty * self.cycle, leg, "liftoff", xy, -self.stroke / 2)
                          + CAUSES["liftoff"][lo[k % len(lo)]])
                if (leg, k) in self.extra:
                    a, b = self.extra[leg, k]
                    tr.append((t0 + a, leg, "liftoff", xy, self.stroke / 2 - 0.01) + CAUSES["liftoff"]["load"])
                    tr.append((t0 + a + b, leg, "touchdown", xy, self.stroke / 2 - 0.01)
                              + CAUSES["touchdown"]["load"])
        return sorted(tr, key=lambda e: (e[0], LEGS.index(e[1])))


def lsw(**kw):
    """The lateral-sequence walk (touchdowns of RF, LH, RH at 0.5, 0.75, 0.25 of LF's cycle)."""
    return Pattern({"LF": 0.0, **dict(zip(FOLLOWERS, GAIT_TEMPLATES["lateral-sequence walk"]))}, **kw)


def approx(x, tol=EXACT):
    return pytest.approx(x, abs=tol)


def circ(a, b):
    return analysis.circular_distance(a % 1.0, b % 1.0)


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


# ------------------------------------------------------------------ the classifier
@pytest.mark.parametrize("name", list(GAIT_TEMPLATES))
def test_every_template_is_named_and_its_boundary_is_0_125(name):
    tpl = GAIT_TEMPLATES[name]
    offsets = {"LF": 0.0, **dict(zip(FOLLOWERS, tpl))}
    assert classify(offsets) == (name, 0.0)
    assert classify(offsets, dict.fromkeys(LEGS, 1.0)) == (name, 0.0)
    for i, leg in enumerate(FOLLOWERS):
        for sign in (1, -1):
            at = dict(offsets, **{leg: (tpl[i] + sign * 0.125) % 1.0})
            got, d = classify(at)
            # 0.125 (exact in binary) from this template, 0.25 or more from every other one
            assert d == 0.125 and got == name, (leg, sign)
            beyond = dict(offsets, **{leg: (tpl[i] + sign * (0.125 + 1e-9)) % 1.0})
            assert classify(beyond)[0] == "irregular", (leg, sign)
    # coherence: COHERENCE_MIN exactly keeps the pattern, just below it makes it irregular;
    # LF's own coherence and an unknown one do not count
    for leg in FOLLOWERS:
        coh = dict.fromkeys(LEGS, 1.0)
        coh[leg] = COHERENCE_MIN
        assert classify(offsets, coh) == (name, 0.0)
        coh[leg] = COHERENCE_MIN - 1e-12
        assert classify(offsets, coh) == ("irregular", 0.0)
        coh[leg] = None
        assert classify(offsets, coh) == (name, 0.0)
    assert classify(offsets, dict.fromkeys(LEGS, 1.0) | {"LF": 0.0}) == (name, 0.0)


def test_classifier_without_offsets_and_between_templates():
    for leg in FOLLOWERS:
        assert classify({"LF": 0.0, "RF": 0.5, "LH": 0.5, "RH": 0.0, leg: None}) == ("none", None)
    # midway between trot and the lateral-sequence walk (LH 0.625, RH 0.125): 0.125 from both;
    # the first template in GAIT_TEMPLATES' order is kept
    got = classify({"LF": 0.0, "RF": 0.5, "LH": 0.625, "RH": 0.125})
    assert got == ("lateral-sequence walk", 0.125)
    assert classify({"LF": 0.0, "RF": 0.25, "LH": 0.25, "RH": 0.25}) == ("irregular", 0.25)


def test_hildebrand_boundaries():
    assert hildebrand_region(0.549, 0.6) == "trot" and hildebrand_region(0.551, 0.6) == "diagonal-sequence walk"
    assert hildebrand_region(0.451, 0.6) == "trot" and hildebrand_region(0.449, 0.6) == "lateral-sequence walk"
    assert hildebrand_region(0.049, 0.6) == "pace" and hildebrand_region(0.951, 0.6) == "pace"
    assert hildebrand_region(0.051, 0.6) == "lateral-sequence walk"
    assert hildebrand_region(0.949, 0.6) == "diagonal-sequence walk"
    assert hildebrand_region(1.3, 0.5) == "lateral-sequence walk"          # taken mod 1; duty 0.5 walks
    assert hildebrand_region(0.3, 0.4999) == "lateral-sequence run"
    assert hildebrand_region(0.3, None) is None
    assert hildebrand_couplets(0.25) == "singlefoot" == hildebrand_couplets(0.75)
    assert hildebrand_couplets(0.2499) == "lateral" and hildebrand_couplets(0.2501) == "diagonal"
    assert hildebrand_couplets(0.7499) == "diagonal" and hildebrand_couplets(0.7501) == "lateral"
    assert hildebrand_couplets(1.5) == "diagonal" and hildebrand_couplets(None) is None


@pytest.mark.parametrize("name, limb_phase, region, couplets", [
    ("lateral-sequence walk", 0.25, "lateral-sequence walk", "singlefoot"),
    ("diagonal-sequence walk", 0.75, "diagonal-sequence walk", "singlefoot"),
    ("trot", 0.5, "trot", "diagonal"),
    ("pace", 0.0, "pace", "lateral"),
])
def test_hildebrand_figures_of_the_templates(name, limb_phase, region, couplets):
    p = Pattern({"LF": 0.0, **dict(zip(FOLLOWERS, GAIT_TEMPLATES[name]))}, duty=0.7)
    tr = p.transitions()
    legs, *_ = gait_figures(tr, 0.0, 12.0, beta=BETA)
    h = hildebrand_figures(tr, 0.0, legs)
    assert circ(h["limb_phase"], limb_phase) < EXACT and h["limb_phase_coherence"] == approx(1.0)
    assert h["duty_factor_hind"] == approx(0.7)
    assert h["hildebrand_gait"] == region and h["hildebrand_couplets"] == couplets
    # each side: the fore leg's touchdowns in the hind leg's 11 cycles
    assert [s["n"] for s in h["limb_phase_sides"].values()] == [11, 11]
    run = hildebrand_figures(tr, 0.0, {leg: {"duty_factor": 0.4} for leg in LEGS})
    assert run["duty_factor_hind"] == approx(0.4)


# ------------------------------------------------------------------ the records
def records(p, dt_per_cycle=1000, speed_by_feet=(0.0, 0.0, 0.2, 0.3, 0.4), loads=None, yaw_rate=0.0, **extra):
    """Records (cosim.master.record_dtype) sampled dt_per_cycle times per cycle from pattern p
    (offsets on that grid): the stance flags, f_n = the leg's load in stance (0 in swing),
    the forward speed by the number of feet down, the yaw at yaw_rate [rad/s]."""
    from cosim.master import record_dtype

    loads = loads or {"LF": 10.0, "RF": 20.0, "LH": 30.0, "RH": 40.0}
    N = p.n * dt_per_cycle
    i = np.arange(N)
    rec = np.zeros(N, dtype=record_dtype())
    rec["time"] = i * p.cycle / dt_per_cycle
    stance_len = round(p.duty * dt_per_cycle)
    for leg in LEGS:
        down = (i - round(p.offsets[leg] * dt_per_cycle)) % dt_per_cycle < stance_len
        rec[f"{leg}_stance"] = down
        rec[f"{leg}_f_n"] = np.where(down, loads[leg], 0.0)
    feet = sum(rec[f"{leg}_stance"].astype(int) for leg in LEGS)
    rec["speed"] = np.asarray(speed_by_feet)[feet]
    rec["yaw"] = yaw_rate * rec["time"]
    for k, v in extra.items():
        rec[k] = v
    return rec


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
    """The whole summary (cosim.master.summarize) of the stated walk: a straight line at
    0.08 m per 1 s cycle along yaw 0.3 rad, 12 mm to its left, the transitions and records
    of the lateral-sequence walk at duty 0.8, the default scenario at beta = 0.75."""
    from cosim.master import summarize
    from cosim.robot import load_robot
    from cosim.scenario import Scenario

    robot = load_robot()
    sc = Scenario.load(None, ["beta=0.75", "sim.warmup=1.0", "sim.duration=10"], robot.l)
    p = lsw(duty=0.8, n=10)
    yaw0, v, off = 0.3, 0.08, 0.012
    t_end = 10.0 - 1e-3
    rec = records(p, z=0.15, roll=np.radians(2.0), pitch=-np.radians(3.0))
    t = rec["time"]
    rec["yaw"] = yaw0
    rec["x"] = v * t * math.cos(yaw0) - off * math.sin(yaw0)
    rec["y"] = v * t * math.sin(yaw0) + off * math.cos(yaw0)
    rec["z"][500] = 0.11
    s = summarize(rec, p.transitions(), sc, t_end, 2.0, False, "ok", 0.0, 0.0, yaw0, robot=robot)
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
    from cosim.scenario import Scenario

    robot = load_robot()
    sc = Scenario.load(None, ["beta=0.75", "sim.warmup=0.5"], robot.l)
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

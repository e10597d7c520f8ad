"""Known answers of the gait figures (issue 26; stated patterns, analysis_known_support.py): the gait
classifier and the Hildebrand figures of the templates.
"""

import pytest
from analysis_known_support import BETA, EXACT, FOLLOWERS, Pattern, approx, circ

from cosim.analysis.gait import (
    COHERENCE_MIN,
    GAIT_TEMPLATES,
    classify,
    gait_figures,
    hildebrand_couplets,
    hildebrand_figures,
    hildebrand_region,
)
from lc_core.interface import LEGS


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

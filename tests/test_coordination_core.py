"""The coordination rules (lc_core/coordination.py), outside any FMU."""

import math

import pytest

from lc_core.coordination import DEFAULTS, PARAMETERS, Coordination, InputError
from lc_core.interface import LEGS
from lc_core.params import ParameterError

BETA = DEFAULTS["beta"]
PHI_AEP = 2 * math.pi * (1 - BETA)


def outputs(stance, phi, **params):
    c = Coordination(params)
    c.set_inputs(stance=stance, phi=phi)
    return c.outputs()


def test_all_in_stance_late_gives_no_modulation():
    omega, chi = outputs((True,) * 4, (2 * math.pi,) * 4)
    assert omega == dict.fromkeys(LEGS, 0.0) and chi == dict.fromkeys(LEGS, 0.0)


def test_rule1_hind_swing_suppresses_ipsilateral_fore_liftoff_only():
    # LH swings: LF's threshold is lowered by chi_swing; RF, LH, RH untouched
    _, chi = outputs((True, True, False, True), (5.0, 5.0, 1.0, 5.0), chi_swing=3.5)
    assert chi == {"LF": -3.5, "RF": 0.0, "LH": 0.0, "RH": 0.0}
    _, chi = outputs((True, True, True, False), (5.0, 5.0, 5.0, 1.0), chi_swing=3.5)
    assert chi == {"LF": 0.0, "RF": -3.5, "LH": 0.0, "RH": 0.0}


@pytest.mark.parametrize("s_frac, expected", [(0.0, 1.0), (0.25, 0.75), (0.999, 0.001), (1.0, 0.0), (2.0, 0.0)])
def test_rule2_favours_fore_liftoff_after_hind_touchdown_fading_linearly(s_frac, expected):
    w = 1.2
    phi_hind = PHI_AEP + s_frac * w
    _, chi = outputs((True, True, True, True), (5.0, 5.0, phi_hind, 2 * math.pi),
                     chi_touchdown=8.0, window_touchdown=w)
    assert chi["LF"] == pytest.approx(8.0 * expected, abs=1e-12)
    assert chi["RF"] == chi["LH"] == chi["RH"] == 0.0


def test_rule3_speeds_up_fore_swing_only_while_both_swing():
    omega, _ = outputs((False, True, False, True), (1.0, 5.0, 1.0, 5.0), omega_swing=2.0)
    assert omega == {"LF": 2.0, "RF": 0.0, "LH": 0.0, "RH": 0.0}
    omega, _ = outputs((True, True, False, True), (5.0, 5.0, 1.0, 5.0), omega_swing=2.0)
    assert omega == dict.fromkeys(LEGS, 0.0)


def test_contralateral_term_lowers_threshold_while_the_pair_partner_swings():
    _, chi = outputs((True, False, True, True), (5.0, 1.0, 5.0, 5.0), chi_contra=2.0, chi_swing=0.0,
                     chi_touchdown=0.0)
    assert chi == {"LF": -2.0, "RF": 0.0, "LH": 0.0, "RH": 0.0}


def swing_inhibition(stance, chi_contra, chi_descend):
    """The swing inhibition's chi_mod as docs/robustness.md states it: every leg's lowered by
    chi_contra while the other leg of its pair swings, a hind leg's by chi_descend while the
    fore leg of its side swings."""
    swings = dict(zip(LEGS, (not s for s in stance)))
    pair = {"LF": "RF", "RF": "LF", "LH": "RH", "RH": "LH"}
    fore_of = {"LH": "LF", "RH": "RF"}
    return {leg: -chi_contra * swings[pair[leg]] - chi_descend * (leg in fore_of and swings[fore_of[leg]])
            for leg in LEGS}


INHIBITION_ONLY = dict(chi_swing=0.0, chi_touchdown=0.0, omega_swing=0.0)


@pytest.mark.parametrize("gains", [(10.0, 10.0), (2.0, 7.0), (0.0, 7.0), (2.0, 0.0)])
@pytest.mark.parametrize("k", range(16))
def test_swing_inhibition_of_every_stance_pattern(k, gains):
    """The contralateral and the descending terms, alone and together, for each of the 16
    stance patterns: chi_mod is exactly their sum, omega_mod stays 0."""
    stance = tuple(bool(k >> j & 1) for j in range(4))
    omega, chi = outputs(stance, (1.0, 2.0, 3.0, 4.0), chi_contra=gains[0], chi_descend=gains[1], **INHIBITION_ONLY)
    assert chi == swing_inhibition(stance, *gains)
    assert omega == dict.fromkeys(LEGS, 0.0)


def test_descending_term_lowers_only_the_hind_leg_of_the_swinging_fore_legs_side():
    _, chi = outputs((False, True, True, True), (1.0, 5.0, 5.0, 5.0), chi_descend=3.0, chi_contra=0.0,
                     **INHIBITION_ONLY)
    assert chi == {"LF": 0.0, "RF": 0.0, "LH": -3.0, "RH": 0.0}
    _, chi = outputs((True, False, True, True), (5.0, 1.0, 5.0, 5.0), chi_descend=3.0, chi_contra=0.0,
                     **INHIBITION_ONLY)
    assert chi == {"LF": 0.0, "RF": 0.0, "LH": 0.0, "RH": -3.0}
    # a swinging hind leg does not act on its fore leg through this term
    _, chi = outputs((True, True, False, True), (5.0, 5.0, 1.0, 5.0), chi_descend=3.0, chi_contra=0.0,
                     **INHIBITION_ONLY)
    assert chi == dict.fromkeys(LEGS, 0.0)


def test_inhibition_adds_to_rule1():
    """Rule 1 and the inhibition's terms add up on a leg (LF: its hind and its contralateral swing)."""
    _, chi = outputs((True, False, False, True), (5.0, 1.0, 1.0, 5.0), chi_swing=1.5, chi_touchdown=0.0,
                     omega_swing=0.0, chi_contra=2.0, chi_descend=7.0)
    assert chi == {"LF": -3.5, "RF": 0.0, "LH": 0.0, "RH": -9.0}


def test_disabled_outputs_zero_whatever_the_inputs():
    omega, chi = outputs((False, False, False, False), (1.0, 1.0, 1.0, 1.0), enabled=False, omega_swing=3.0,
                         chi_contra=5.0)
    assert set(omega.values()) == {0.0} and set(chi.values()) == {0.0}


def test_each_gain_at_zero_switches_its_term_off():
    zero = dict(chi_swing=0.0, chi_touchdown=0.0, omega_swing=0.0, chi_contra=0.0)
    for stance in [(True, True, False, True), (False, True, False, False), (True, True, True, True)]:
        omega, chi = outputs(stance, (1.0, 1.0, PHI_AEP + 0.1, PHI_AEP + 0.1), **zero)
        assert set(omega.values()) == {0.0} and set(chi.values()) == {0.0}


def test_non_finite_input_is_refused_and_nothing_changes():
    c = Coordination()
    c.set_inputs(stance=(True, True, False, True), phi=(5.0, 5.0, 1.0, 5.0))
    before = c.outputs()
    with pytest.raises(InputError, match=r"RF\.phi = nan"):
        c.set_inputs(stance=(False,) * 4, phi=(5.0, float("nan"), 1.0, 5.0))
    assert c.outputs() == before


@pytest.mark.parametrize("p", [p for p in PARAMETERS if p.kind == "Real"], ids=lambda p: p.name)
def test_every_parameter_range_is_enforced_at_both_ends(p):
    for end, is_open in ((p.lo, p.lo_open), (p.hi, p.hi_open)):
        if is_open:
            with pytest.raises(ParameterError, match=p.name):
                Coordination({p.name: end})
        else:
            Coordination({p.name: end})
        step = 1e-6 * max(1.0, abs(end))
        outside = end - step if end == p.lo else end + step
        with pytest.raises(ParameterError, match=p.name):
            Coordination({p.name: outside})


def test_several_bad_parameters_are_reported_together():
    with pytest.raises(ParameterError) as e:
        Coordination({"chi_swing": -1.0, "beta": 2.0, "enabled": 1})
    msg = str(e.value)
    assert "chi_swing" in msg and "beta" in msg and "enabled" in msg


def test_fresh_coordination_sees_every_leg_at_the_end_of_its_stance():
    """Before any input the legs are in stance at phi = 2 pi (the controllers' default
    start): rule 1 is off, and rule 2 sees s = 2 pi - phi_AEP, inside a full-cycle window."""
    c = Coordination({"window_touchdown": 2 * math.pi, "chi_touchdown": 8.0})
    omega, chi = c.outputs()
    assert omega == dict.fromkeys(LEGS, 0.0)
    s = 2 * math.pi - PHI_AEP
    expected = 8.0 * (1.0 - s / (2 * math.pi))
    assert chi == {"LF": expected, "RF": expected, "LH": 0.0, "RH": 0.0}
    assert expected > 1.0


def test_rule2_window_shorter_than_one_radian():
    w = 0.5
    _, chi = outputs((True,) * 4, (5.0, 5.0, PHI_AEP + 0.25 * w, PHI_AEP + 0.5 * w),
                     chi_touchdown=4.0, window_touchdown=w)
    assert chi["LF"] == pytest.approx(3.0, abs=1e-12) and chi["RF"] == pytest.approx(2.0, abs=1e-12)


def test_inputs_by_leg_dicts_change_only_the_named_legs():
    c = Coordination({"chi_swing": 3.0})
    c.set_inputs(stance={"LH": False}, phi={"LH": 1.0})
    assert c.stance == {"LF": True, "RF": True, "LH": False, "RH": True}
    assert c.phi == {"LF": 2 * math.pi, "RF": 2 * math.pi, "LH": 1.0, "RH": 2 * math.pi}
    assert c.outputs()[1] == {"LF": -3.0, "RF": 0.0, "LH": 0.0, "RH": 0.0}


@pytest.mark.parametrize("kw", [{"stance": {"XX": False}}, {"phi": {"XX": 1.0}}], ids=["stance", "phi"])
def test_unknown_leg_is_named(kw):
    c = Coordination()
    with pytest.raises(InputError, match=r"^unknown leg XX$"):
        c.set_inputs(**kw)
    assert c.stance == dict.fromkeys(LEGS, True) and c.phi == dict.fromkeys(LEGS, 2 * math.pi)


@pytest.mark.parametrize("value", [float("nan"), float("inf"), True, "4"], ids=repr)
def test_a_gain_that_is_not_a_finite_number_is_named(value):
    with pytest.raises(ParameterError, match=rf"^parameter chi_swing = {value!r} is not a finite number$"):
        Coordination({"chi_swing": value})


def test_every_problem_in_one_message_missing_ones_too():
    from lc_core.coordination import validate

    values = {k: v for k, v in DEFAULTS.items() if k != "enabled"}
    values.update(beta=0.25, chi_contra=-1.0)
    with pytest.raises(ParameterError) as e:
        validate(values)
    assert str(e.value) == ("parameter enabled is missing; parameter beta = 0.25 is outside its range (0.25, 1); "
                            "parameter chi_contra = -1.0 is outside its range [0, 100]")

"""The leg controller core (fmu_src/lc_core), equation by equation, without FMI: the oscillator (4.1-4.3, 4.7)
and the stance/swing transitions (4.4.3).

References: the seed (Section 4.4, Appendix C) and the readings in docs/controller.md; the
parameter set is core_support.SEED (the seed's own trajectory values), not the FMU's defaults.
"""

import math

import pytest
from core_support import BETA, PHI_AEP, R_AEP, T_SW, TWO_PI, V_ST_X, W_HAT, lift_off, make_leg, run_until, theta_at

from lc_core import kinematics as K
from lc_core import oscillator as O
from lc_core import trajectory as T

# ------------------------------------------------------------------ oscillator (4.1-4.3, 4.7)

def test_nominal_frequency_and_phases():
    assert O.omega_hat(BETA, T_SW) == pytest.approx(2 * math.pi * 0.25 / 0.25, rel=1e-15)
    assert O.omega_hat(0.6, 0.3) == pytest.approx(2 * math.pi * 0.4 / 0.3, rel=1e-15)
    assert O.phi_AEP(0.6) == pytest.approx(2 * math.pi * 0.4, rel=1e-15)
    assert O.PHI_PEP == 0.0


def test_stance_phase_rate_is_omega_hat_and_freezes_at_two_pi():
    lc = make_leg(beta=0.7, T_sw=0.3)
    w = 2 * math.pi * 0.3 / 0.3
    phi0 = lc.phi
    for _ in range(5):
        before = lc.phi
        lc.step(lc.t, 0.01)
        assert lc.phi == pytest.approx(before + w * 0.01, abs=1e-13)
    assert lc.phi == pytest.approx(phi0 + 5 * w * 0.01, abs=1e-12)
    # the modulation does not act in stance (eq. 4.7)
    lc.set_inputs(omega_mod=3.0)
    before = lc.phi
    lc.step(lc.t, 0.01)
    assert lc.phi == pytest.approx(before + w * 0.01, abs=1e-13)
    # loaded (f_n >= chi_hat): the phase runs to 2 pi and stays there
    run_until(lc, lambda c: c.phi >= TWO_PI, 0.01)
    for _ in range(20):
        lc.step(lc.t, 0.01)
        assert lc.stance and lc.phi == TWO_PI
    assert lc.v_ref == (0.0, 0.0)  # frozen: the foot holds r_PEP


@pytest.mark.parametrize("omega_mod", [0.0, 2.5, -3.0])
def test_swing_phase_rate_is_omega_hat_plus_omega_mod_and_freezes_at_phi_AEP(omega_mod):
    lc = make_leg(stance=False, phi_start=0.0, f_n=0.0)
    lc.set_inputs(omega_mod=omega_mod)
    for _ in range(5):
        before = lc.phi
        lc.step(lc.t, 0.004)
        assert lc.phi == pytest.approx(before + (W_HAT + omega_mod) * 0.004, abs=1e-13)
    run_until(lc, lambda c: c.phi >= PHI_AEP, 0.004)
    for _ in range(20):
        lc.step(lc.t, 0.004)
        assert not lc.stance and lc.phi == PHI_AEP
    assert lc.r_ref == pytest.approx(R_AEP, abs=1e-15)
    assert lc.v_ref == (0.0, 0.0)


def test_swing_rate_is_clipped_at_zero():
    lc = make_leg(stance=False, phi_start=0.3, f_n=0.0)
    lc.set_inputs(omega_mod=-2.0 * W_HAT)
    lc.step(0.0, 0.01)
    assert lc.phi == 0.3


# ------------------------------------------------------------------ transitions (4.4.3)

def test_touchdown_needs_load():
    lc = make_leg(stance=False, phi_start=0.6 * PHI_AEP, f_n=0.0)
    for _ in range(30):                        # f_n = 0: no touchdown, even when frozen
        lc.step(lc.t, 0.01)
    assert not lc.stance and lc.phi == PHI_AEP
    lc.set_inputs(f_n=1e-9)                    # any f_n > 0
    lc.step(lc.t, 0.01)
    assert lc.stance
    assert lc.phi == PHI_AEP + W_HAT * 0.01    # reset to phi_AEP, then one stance step


def test_touchdown_needs_phase_past_half_phi_AEP():
    lc = make_leg(stance=False, phi_start=0.5 * PHI_AEP, f_n=50.0)
    lc.step(0.0, 1e-3)                          # phi = phi_AEP/2 exactly: not > phi_AEP/2
    assert not lc.stance
    assert lc.phi == 0.5 * PHI_AEP + W_HAT * 1e-3
    lc.step(lc.t, 1e-3)                         # now phi > phi_AEP/2
    assert lc.stance and lc.n_transitions == 1
    assert lc.phi == PHI_AEP + W_HAT * 1e-3
    # well below: loaded early in the swing (just after lift-off) does nothing
    lc = make_leg(stance=False, phi_start=0.1, f_n=50.0)
    for _ in range(20):
        lc.step(lc.t, 1e-3)
    assert not lc.stance


def test_lift_off_needs_unloading_below_chi_hat():
    lc = make_leg(phi_start=TWO_PI - 0.5, f_n=10.0)   # f_n = chi_hat: not < chi
    for _ in range(50):
        lc.step(lc.t, 0.01)
    assert lc.stance and lc.phi == TWO_PI
    lc.set_inputs(f_n=9.999)
    lc.step(lc.t, 0.01)
    assert not lc.stance
    assert lc.phi == W_HAT * 0.01                       # reset to 0, then one swing step


@pytest.mark.parametrize("chi_mod, f_below, f_above", [(5.0, 14.99, 15.0), (-4.0, 5.99, 6.0),
                                                       (0.0, 9.99, 10.0)])
def test_lift_off_threshold_is_chi_hat_plus_chi_mod(chi_mod, f_below, f_above):
    lc = make_leg(phi_start=5.0, f_n=f_above)
    lc.set_inputs(chi_mod=chi_mod)
    lc.step(0.0, 1e-3)
    assert lc.stance
    lc.set_inputs(f_n=f_below)
    lc.step(lc.t, 1e-3)
    assert not lc.stance


def test_lift_off_needs_phase_past_phi_AEP_plus_half_pi():
    thr = PHI_AEP + math.pi / 2
    lc = make_leg(phi_start=thr, f_n=0.0)
    lc.step(0.0, 1e-3)                                   # phi = threshold exactly: not >
    assert lc.stance and lc.phi == thr + W_HAT * 1e-3
    lc.step(lc.t, 1e-3)
    assert not lc.stance and lc.phi == W_HAT * 1e-3
    # just after touchdown, unloaded: no lift-off
    lc = make_leg(f_n=0.0)
    for _ in range(int((math.pi / 2) / (W_HAT * 1e-3)) - 1):
        lc.step(lc.t, 1e-3)
        assert lc.stance
    assert lc.phi <= thr


def test_phase_resets_only_at_transitions():
    """Over several cycles the phase only decreases at a transition, and then to the
    reset value (0 at lift-off, phi_AEP at touchdown, before the step's advance)."""
    lc = make_leg(f_n=20.0)
    h = 1e-3
    n_td = n_lo = 0
    for _ in range(3000):
        stance_before, phi_before = lc.stance, lc.phi
        # load on the foot: unload late in stance, load late in swing
        if lc.stance:
            lc.set_inputs(f_n=20.0 if lc.phi < 5.5 else 0.0)
        else:
            lc.set_inputs(f_n=20.0 if lc.phi >= PHI_AEP else 0.0)
        lc.step(lc.t, h)
        if lc.stance != stance_before:
            if lc.stance:
                n_td += 1
                assert lc.phi == PHI_AEP + W_HAT * h
            else:
                n_lo += 1
                assert lc.phi == W_HAT * h
        else:
            assert lc.phi >= phi_before
    assert n_td >= 3 and n_lo >= 3 and lc.n_transitions == n_td + n_lo


def test_r_TD_is_the_measured_foot_position():
    lc = make_leg(stance=False, phi_start=0.0, f_n=0.0)
    run_until(lc, lambda c: c.phi >= 0.9 * PHI_AEP, 1e-3)
    # the foot hits the ground 4 mm behind and 3 mm below its desired position
    r_meas = (lc.r_ref[0] - 0.004, lc.r_ref[1] + 0.003)
    th = theta_at(r_meas, lc.l)
    lc.set_inputs(f_n=15.0, theta=th)
    lc.step(lc.t, 1e-3)
    assert lc.stance
    fk = K.forward(th[0], th[1], *lc.l)
    assert lc.plan.r_TD == fk
    assert fk == pytest.approx(r_meas, abs=1e-14)
    # the stance starts from there: one step later, at most v h away
    assert lc.r_ref == pytest.approx(r_meas, abs=1e-6)


def test_r_LO_v_LO_are_the_desired_values_and_references_are_continuous():
    h = 1e-5
    lc = make_leg()
    run_until(lc, lambda c: c.phi >= 4.0, 1e-3)
    r_d, v_d = lc.r_ref, lc.v_ref
    # the measured foot lags 5 mm behind: it must not be used
    lc.set_inputs(f_n=0.0, theta=theta_at((r_d[0] + 0.005, r_d[1] - 0.002), lc.l))
    lc.step(lc.t, h)
    assert not lc.stance
    assert lc.r_LO == r_d and lc.v_LO == v_d
    assert v_d[0] == pytest.approx(V_ST_X, rel=1e-12) and v_d[1] > 1e-4
    # continuity: one step into the swing the references moved by v_LO h, to O(h^2)
    # (the toe-clearance term accelerates the foot at ~ 2 pi^2 h_tc dtau^2 = 6.3 m/s^2)
    assert lc.r_ref[0] == pytest.approx(r_d[0] + v_d[0] * h, abs=1e-9)
    assert lc.r_ref[1] == pytest.approx(r_d[1] + v_d[1] * h, abs=1e-9)
    assert lc.v_ref == pytest.approx(v_d, abs=1e-4)
    # and the swing's own speed at phi = 0 is v_LO (evaluate the swing reference there)
    r0, v0 = T.swing_reference(0.0, W_HAT, (0.0, 0.0), lc.r_LO, lc.v_LO, lc.r_AEP, PHI_AEP, 0.25, 0.02)
    assert r0 == pytest.approx(r_d, abs=1e-16) and v0 == pytest.approx(v_d, abs=1e-16)


def test_full_swing_from_lift_off_reaches_r_AEP():
    lc, _, _ = lift_off(h=1e-3)
    run_until(lc, lambda c: c.phi >= PHI_AEP, 1e-3)
    assert lc.r_ref == pytest.approx(R_AEP, abs=1e-15)
    assert lc.v_ref == (0.0, 0.0)

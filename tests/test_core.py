"""The leg controller core (fmu_src/lc_core), equation by equation, without FMI.

References: the seed (Section 4.4, Appendix C) and the readings in docs/controller.md.  The tests use
a fixed parameter set (SEED below, the seed's own trajectory values where it gives them),
not the FMU's defaults, which are tuned for the robot and may change:
beta = 0.75, T_sw = 0.25 s, L_str = 0.06 m, H = 0.16 m, dy_AEP = 5 mm, h_tc = 2 cm,
l = (70, 80, 50) mm.
"""

import json
import math
import re

import pytest

from lc_core import DEFAULTS, InputError, LegController, ParameterError, StepError
from lc_core import kinematics as K
from lc_core import oscillator as O
from lc_core import params as PR
from lc_core import trajectory as T

SEED = {"beta": 0.75, "T_sw": 0.25, "L_str": 0.06, "H": 0.16, "dy_AEP": 0.005, "h_tc": 0.02,
        "a1": 0.25, "a_td": 0.1, "a_m": 0.2, "a_d": 0.7, "kappa": 0.01, "chi_hat": 10.0,
        "l[1]": 0.07, "l[2]": 0.08, "l[3]": 0.05, "Kp[1]": 6.0, "Kp[2]": 6.0, "Kp[3]": 6.0,
        "Kd[1]": 0.08, "Kd[2]": 0.08, "Kd[3]": 0.08}
P = {**DEFAULTS, **SEED}
L = (P["l[1]"], P["l[2]"], P["l[3]"])
A = L[0] + L[2]
BETA, T_SW, L_STR, H, DY = P["beta"], P["T_sw"], P["L_str"], P["H"], P["dy_AEP"]
PHI_AEP = 2.0 * math.pi * (1.0 - BETA)            # eq. 4.2
W_HAT = 2.0 * math.pi * (1.0 - BETA) / T_SW       # eq. 4.1
PH_ST = 2.0 * math.pi - PHI_AEP                   # C.20
R_AEP = (L_STR / 2.0, H - DY)                     # eqs. 4.5, 4.6
V_ST_X = -L_STR * (1.0 - BETA) / (BETA * T_SW)    # eq. 4.11
TWO_PI = 2.0 * math.pi


# ------------------------------------------------------------------ helpers

def theta_at(r, l=L):
    """Joint angles whose FK is r (IK at rest)."""
    return K.inverse(r, (0.0, 0.0), *l)[0]


def make_leg(r_foot=R_AEP, stance=True, phi_start=None, f_n=20.0, **params):
    """A controller reset at t = 0 with the measured foot at r_foot."""
    p = {**SEED, **params}
    p["stance_start"] = stance
    p["phi_start"] = ((O.phi_AEP(p.get("beta", BETA)) if stance else 0.0) if phi_start is None
                      else phi_start)
    lc = LegController(p)
    lc.set_inputs(f_n=f_n, theta=theta_at(r_foot, lc.l), dtheta=(0.0, 0.0, 0.0))
    lc.reset(0.0)
    return lc


def run_until(lc, cond, h, max_steps=10 ** 6):
    n = 0
    while not cond(lc):
        lc.step(lc.t, h)
        n += 1
        assert n < max_steps, "condition never reached"
    return n


def lift_off(h=1e-4, phi_lo=4.0, h_stance=1e-3):
    """A leg that touched down at the AEP, stanced to phi_lo (steps h_stance) and just
    lifted off (a step h).

    Returns (lc, r_before, v_before): the desired position and speed just before the
    lift-off step.  At phi_lo = 4.0 rad the stance foot moves at (v_st,x, v_y > 0).
    """
    lc = make_leg()
    run_until(lc, lambda c: c.phi >= phi_lo, h_stance)
    r_before, v_before = lc.r_ref, lc.v_ref
    lc.set_inputs(f_n=0.0)
    lc.step(lc.t, h)
    assert not lc.stance
    return lc, r_before, v_before


def central_difference(xs, h):
    return [(xs[k + 1] - xs[k - 1]) / (2.0 * h) for k in range(1, len(xs) - 1)]


def check_speed_against_fd(rs, vs, phis, corners, h, dphi, smooth_tol, corner_tol):
    """Central differences of rs[k] equal vs[k] (both components).  Where the speed
    profile has a corner (a jump of the acceleration) the central difference is only
    first order: points within 3 phase steps dphi of a corner get corner_tol."""
    for i in range(2):
        fd = central_difference([r[i] for r in rs], h)
        for k, d in enumerate(fd, start=1):
            near = any(abs(phis[k] - c) <= 3 * dphi for c in corners)
            tol = corner_tol if near else smooth_tol
            assert abs(d - vs[k][i]) < tol, (i, k, phis[k], d, vs[k][i])
        assert max(abs(v[i]) for v in vs) > 0.004  # not a trivial comparison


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


# ------------------------------------------------------------------ swing trajectory (C.1-C.18)

R_LO = (-0.027, 0.16)       # a lift-off at the nominal PEP
V_LO = (V_ST_X, 0.004)      # the stance speed at lift-off, with some vertical speed


def swing_at(phi, r_LO=R_LO, v_LO=V_LO, omega=W_HAT, a1=0.25, h_tc=0.02):
    """Swing reference at phi, with p integrated exactly from lift-off (C.10, C.15)."""
    p = T.swing_p_increment(0.0, phi, omega, a1 * PHI_AEP, v_LO)
    return T.swing_reference(phi, omega, p, r_LO, v_LO, R_AEP, PHI_AEP, a1, h_tc)


def test_swing_boundary_conditions_C1():
    r0, v0 = swing_at(0.0)
    assert r0 == pytest.approx(R_LO, abs=1e-15)        # r_sw(0) = r_LO
    assert v0 == pytest.approx(V_LO, abs=1e-15)        # v_sw(0) = v_LO (the C.9/C.14 reading)
    r1, _ = swing_at(PHI_AEP)
    assert r1 == pytest.approx(R_AEP, abs=1e-15)       # r_sw(phi_AEP) = r_AEP
    # v_sw -> 0 as phi -> phi_AEP while the phase still runs (v_AEP = 0): near the end only
    # the toe-clearance term of C.18 is left, -pi h_tc dtau sin(2 pi tau) ~ 2 pi^2 h_tc dtau eps
    dtau = W_HAT / PHI_AEP
    for eps in (1e-4, 1e-7):
        _, v1 = swing_at(PHI_AEP * (1.0 - eps))
        assert v1[1] == pytest.approx(2 * math.pi ** 2 * 0.02 * dtau * eps, rel=1e-3)
        assert abs(v1[0]) < 1e-3 * abs(v1[1])
    # and not trivially: halfway the foot moves fast
    _, vm = swing_at(0.5 * PHI_AEP)
    assert vm[0] == pytest.approx(2.0 * (R_AEP[0] - R_LO[0] - swing_p(0.5 * PHI_AEP)[0])
                                  * W_HAT / PHI_AEP, rel=1e-12)


def swing_p(phi):
    return T.swing_p_increment(0.0, phi, W_HAT, 0.25 * PHI_AEP, V_LO)


def test_swing_lift_off_speed_fades_linearly_until_phi1():
    phi1 = 0.25 * PHI_AEP
    assert T.fade(0.0, phi1) == 1.0
    assert T.fade(0.5 * phi1, phi1) == 0.5
    assert T.fade(phi1, phi1) == 0.0
    assert T.fade(2.0 * phi1, phi1) == 0.0  # clipped (corrected C.9)
    # p beyond phi1 is the full integral v_LO * phi1 / (2 omega)
    px, py = swing_p(PHI_AEP)
    assert px == pytest.approx(V_LO[0] * phi1 / (2.0 * W_HAT), rel=1e-14)
    assert py == pytest.approx(V_LO[1] * phi1 / (2.0 * W_HAT), rel=1e-14)


def test_toe_clearance():
    r_LO = (-0.027, 0.16)
    for h_tc in (0.02, 0.035):
        r, _ = swing_at(0.5 * PHI_AEP, r_LO=r_LO, v_LO=(0.0, 0.0), h_tc=h_tc)
        mid = (0.5 * (r_LO[0] + R_AEP[0]), 0.5 * (r_LO[1] + R_AEP[1]))
        assert r[0] == pytest.approx(mid[0], abs=1e-15)
        assert r[1] == pytest.approx(mid[1] - h_tc, abs=1e-15)   # y is down: rises by h_tc
    # the highest point of the swing is at tau = 1/2 when r_LO,y = r_AEP,y
    r_LO = (-0.027, R_AEP[1])
    ys = [swing_at(PHI_AEP * k / 1000, r_LO=r_LO, v_LO=(0.0, 0.0))[0][1] for k in range(1001)]
    k_min = min(range(1001), key=ys.__getitem__)
    assert k_min == 500
    assert ys[500] == pytest.approx(R_AEP[1] - 0.02, abs=1e-15)


def test_swing_speed_equals_finite_difference_of_position():
    h = 2e-5
    lc, _, _ = lift_off(h=h)
    assert lc.v_LO[0] == pytest.approx(V_ST_X, rel=1e-12) and lc.v_LO[1] > 1e-4
    lc.set_inputs(omega_mod=1.5)
    rs, vs, phis = [lc.r_ref], [lc.v_ref], [lc.phi]
    while lc.phi < PHI_AEP:
        lc.step(lc.t, h)
        rs.append(lc.r_ref)
        vs.append(lc.v_ref)
        phis.append(lc.phi)
    assert len(rs) > 1000
    # the last sample is the clipped step onto phi_AEP: leave it out
    check_speed_against_fd(rs[:-1], vs[:-1], phis[:-1], corners=[0.25 * PHI_AEP], h=h,
                           dphi=(W_HAT + 1.5) * h, smooth_tol=5e-8, corner_tol=1e-5)


# ------------------------------------------------------------------ stance trajectory (C.19-C.34)

def plan_at(r_TD, ph0=0.0, **kw):
    p = dict(P, **kw)
    beta = p["beta"]
    return T.StancePlan(r_TD, ph0, O.phi_AEP(beta), p["L_str"], p["H"], p["a_td"], p["a_m"],
                        p["a_d"], p["kappa"])


@pytest.mark.parametrize("r_TD", [R_AEP, (0.041, 0.149), (0.012, 0.17), (-0.01, 0.152), (0.0015, 0.158)])
def test_stance_boundary_conditions_C22(r_TD):
    plan = plan_at(r_TD)
    r0, v0 = plan.reference(0.0, W_HAT)
    assert r0 == r_TD                                         # r_st(0) = r_TD
    assert v0 == (0.0, 0.0)                                   # v_st(0) = v_TD = 0
    r1, _ = plan.reference(PH_ST, W_HAT)
    assert r1[1] == pytest.approx(H, abs=1e-15)               # r_st,y(end) = H
    assert r1[0] == pytest.approx(r_TD[0] - (1.0 - 0.1 / 2) * L_STR, abs=1e-15)  # reading of b_x
    _, v_end = plan.reference(PH_ST * (1.0 - 1e-12), W_HAT)
    assert v_end[0] == pytest.approx(V_ST_X, rel=1e-13)       # eq. 4.11 / C.23
    assert v_end[0] == pytest.approx(-0.08, rel=1e-13)
    # y speed decays by kappa over [phi_d, phi_st] (C.33)
    _, v_d = plan.reference(plan.ph_d, W_HAT)
    assert v_end[1] == pytest.approx(0.01 * v_d[1], rel=1e-9)


def test_stance_x_speed_ramps_over_phi_td():
    plan = plan_at(R_AEP)
    ph_td = 0.1 * PH_ST
    assert plan.ph_td == pytest.approx(ph_td, rel=1e-15)
    _, v = plan.reference(0.5 * ph_td, W_HAT)
    assert v[0] == pytest.approx(0.5 * V_ST_X, rel=1e-13)
    _, v = plan.reference(ph_td, W_HAT)
    assert v[0] == pytest.approx(V_ST_X, rel=1e-13)


def test_stance_through_controller_ends_at_r_PEP_y_with_eq_4_11_speed():
    lc = make_leg()
    r_TD = lc.plan.r_TD
    assert r_TD == pytest.approx(R_AEP, abs=1e-15)
    rs = []
    while lc.phi < TWO_PI:
        v_prev = lc.v_ref
        lc.step(lc.t, 1e-3)
        rs.append(lc.r_ref)
    assert v_prev[0] == pytest.approx(V_ST_X, rel=1e-12)
    assert lc.r_ref[1] == pytest.approx(H, abs=1e-15)
    assert lc.r_ref[0] == pytest.approx(R_AEP[0] - 0.95 * L_STR, abs=1e-15)
    assert lc.v_ref == (0.0, 0.0)
    # the stance lasts T_st = beta T_sw / (1 - beta)
    assert lc.t == pytest.approx(BETA * T_SW / (1 - BETA), abs=1.001e-3)
    # the foot never goes below H (y profile is monotone towards H for r_TD,y < H)
    assert all(r[1] <= H + 1e-15 for r in rs)
    assert all(b[1] >= a[1] for a, b in zip(rs, rs[1:]))


def test_stance_speed_equals_finite_difference_of_position():
    # central differences err O(h^2) on the smooth parts (6e-9 m/s at this h), O(h) at the corners
    h = 1e-4
    lc = make_leg(r_foot=(0.034, 0.148))
    rs, vs, phis = [lc.r_ref], [lc.v_ref], [0.0]
    while lc.phi < TWO_PI:
        lc.step(lc.t, h)
        rs.append(lc.r_ref)
        vs.append(lc.v_ref)
        phis.append(lc.phi - PHI_AEP)
    pl = lc.plan
    assert 0 < pl.ph_td < pl.ph_m < pl.ph_d < PH_ST
    check_speed_against_fd(rs[:-1], vs[:-1], phis[:-1], corners=[pl.ph_td, pl.ph_m, pl.ph_d], h=h,
                           dphi=W_HAT * h, smooth_tol=1.25e-7, corner_tol=5e-5)


def test_C32_denominator_with_the_seeds_k():
    """The integral of nu_y / b_y over the stance is C.32's printed denominator
    phi_n (a_d (1 - k) - a_m / 2) + k phi_st, with k = (1 - kappa) / (-ln kappa) (the
    seed's 0.215 for kappa = 0.01, docs/controller.md), so b_y is C.32's and r_st,y ends at H."""
    for r_TD, a_m, a_d, kappa in [(R_AEP, 0.2, 0.7, 0.01), ((0.02, 0.15), 0.3, 0.6, 0.05),
                                  ((0.045, 0.152), 0.1, 0.8, 0.002)]:
        plan = plan_at(r_TD, a_m=a_m, a_d=a_d, kappa=kappa)
        k = (1.0 - kappa) / -math.log(kappa)
        ph_n = plan.ph_n
        denom = ph_n * (a_d * (1 - k) - a_m / 2) + k * PH_ST
        got = T.nu_y_shape_integral(PH_ST, plan.ph_m, plan.ph_d, PH_ST, kappa)
        assert got == pytest.approx(denom, rel=1e-13)
        assert plan.b_y == pytest.approx((H - r_TD[1]) / denom, rel=1e-13)   # C.31, C.32
        # and the y end point is exactly H
        assert plan.reference(PH_ST, W_HAT)[0][1] == pytest.approx(H, abs=1e-15)


def test_C28_first_branch():
    b_x = L_STR / PH_ST
    ph_td = 0.1 * PH_ST
    for r_x in (0.03, 0.02, 0.0035):
        assert 2 * r_x > b_x * ph_td
        ph_n, clamped = T.phi_n(r_x, 0.0, b_x, ph_td, PH_ST)
        assert not clamped
        assert ph_n == pytest.approx((2 * r_x + b_x * ph_td) / (2 * b_x), rel=1e-14)
        # the foot passes under the hip at ph_n
        assert r_x + T.nu_x_integral(ph_n, b_x, ph_td) == pytest.approx(0.0, abs=1e-16)
        plan = plan_at((r_x, 0.155))
        assert plan.reference(plan.ph_n, W_HAT)[0][0] == pytest.approx(0.0, abs=1e-16)


def test_C28_second_branch():
    b_x = L_STR / PH_ST
    ph_td = 0.1 * PH_ST
    for r_x in (0.0025, 0.001, 1e-5):
        assert 2 * r_x <= b_x * ph_td
        ph_n, clamped = T.phi_n(r_x, 0.0, b_x, ph_td, PH_ST)
        assert not clamped
        assert ph_n == pytest.approx(math.sqrt(2 * ph_td * r_x / b_x), rel=1e-14)
        assert ph_n < ph_td
        assert r_x + T.nu_x_integral(ph_n, b_x, ph_td) == pytest.approx(0.0, abs=1e-17)
        plan = plan_at((r_x, 0.156))
        assert not plan.clamped
        assert plan.reference(plan.ph_n, W_HAT)[0][0] == pytest.approx(0.0, abs=1e-17)
        assert plan.reference(PH_ST, W_HAT)[0] == pytest.approx((r_x - 0.95 * L_STR, H), abs=1e-15)
    # a touchdown 2 mm ahead of the hip uses it: no fallback, no warning
    lc = make_leg(r_foot=(0.002, 0.156))
    assert lc.plan.ph_n == pytest.approx(math.sqrt(2 * ph_td * 0.002 / b_x), rel=1e-9)
    assert not lc.plan.clamped and not [m for kind, m in lc.events if kind == "warning"]
    # the two branches meet at 2 r_x = b_x ph_td
    r_x = b_x * ph_td / 2
    assert T.solve_nu_x_integral(-r_x * (1 + 1e-12), b_x, ph_td) == pytest.approx(ph_td, rel=1e-9)
    assert T.solve_nu_x_integral(-r_x * (1 - 1e-12), b_x, ph_td) == pytest.approx(ph_td, rel=1e-9)


def test_C28_fallback_clamps_phi_n():
    b_x = L_STR / PH_ST
    ph_td = 0.1 * PH_ST
    # no real solution: touchdown at or behind the hip -> phi_n = a_td phi_st
    for r_x in (0.0, -1e-9, -0.015):
        ph_n, clamped = T.phi_n(r_x, 0.0, b_x, ph_td, PH_ST)
        assert clamped and ph_n == ph_td
    # very late crossing (r_TD,x beyond the stroke) -> phi_n = phi_st
    for r_x in (0.058, 0.09):
        ph_n, clamped = T.phi_n(r_x, 0.0, b_x, ph_td, PH_ST)
        assert clamped and ph_n == PH_ST
    # just inside: not clamped
    ph_n, clamped = T.phi_n(0.056, 0.0, b_x, ph_td, PH_ST)
    assert not clamped and ph_n < PH_ST
    # at the edge, r_TD,x = X(phi_st) = L_str (1 - a_td / 2): the crossing is the stance end itself,
    # a solution (not clamped); a nanometre further it is clamped
    r_edge = b_x * (PH_ST - 0.5 * ph_td)
    assert r_edge == pytest.approx(0.95 * L_STR, rel=1e-15)
    assert T.phi_n(r_edge, 0.0, b_x, ph_td, PH_ST) == (PH_ST, False)
    assert T.phi_n(r_edge + 1e-9, 0.0, b_x, ph_td, PH_ST) == (PH_ST, True)
    # a clamped plan still satisfies C.22 (r_y(end) = H) and has 0 < phi_m < phi_d < phi_st
    for r_TD in ((-0.015, 0.15), (0.09, 0.15)):
        plan = plan_at(r_TD)
        assert plan.clamped
        assert 0.0 < plan.ph_m < plan.ph_d < plan.ph_st
        r1, _ = plan.reference(PH_ST, W_HAT)
        assert r1[1] == pytest.approx(H, abs=1e-15)
        assert r1[0] == pytest.approx(r_TD[0] - 0.95 * L_STR, abs=1e-15)
    # the controller emits a warning event for a clamped plan
    lc = make_leg(r_foot=(-0.015, 0.15))
    assert lc.plan.clamped
    assert any(kind == "warning" and "C.28" in msg for kind, msg in lc.events)


def test_stance_started_mid_phase_still_ends_at_H():
    # a controller initialised mid-stance integrates C.28/C.32 from phi~_0
    ph0 = 1.0
    lc = make_leg(r_foot=(0.015, 0.152), phi_start=PHI_AEP + ph0)
    assert lc.r_ref == pytest.approx((0.015, 0.152), abs=1e-15)
    run_until(lc, lambda c: c.phi >= TWO_PI, 1e-3)
    assert lc.r_ref[1] == pytest.approx(H, abs=1e-15)
    assert lc.r_ref[0] == pytest.approx(0.015 - L_STR / PH_ST * (PH_ST - ph0), abs=1e-15)


@pytest.mark.parametrize("left", [0.0, 1e-13])
def test_stance_started_at_its_end_has_no_y_motion_left(left):
    """Started (or frozen) with no stance phase left to speak of, C.32's denominator is ~0:
    b_y = 0, the foot stays at r_TD with no y speed (not dy / denominator)."""
    lc = make_leg(r_foot=(0.015, 0.152), phi_start=TWO_PI - left)
    assert lc.plan.b_y == 0.0
    assert lc.r_ref == pytest.approx((0.015, 0.152), abs=1e-15) and lc.v_ref[1] == 0.0
    if left:
        assert lc.v_ref[0] == pytest.approx(V_ST_X, rel=1e-12)    # still moving in x


def test_plan_r_PEP_is_C23_and_the_stance_ends_there_in_y():
    """C.23: r_PEP = (r_TD,x - L_str, H); the stance reaches its y exactly and its x to
    within a_td L_str / 2 (the b_x reading, module docstring of trajectory.py)."""
    for r_TD in ((0.03, 0.152), (0.012, 0.17)):
        plan = plan_at(r_TD)
        assert plan.r_PEP == (r_TD[0] - L_STR, H)
        r_end, _ = plan.reference(PH_ST, W_HAT)
        assert r_end[1] == pytest.approx(plan.r_PEP[1], abs=1e-15)
        assert r_end[0] == pytest.approx(plan.r_PEP[0] + 0.5 * P["a_td"] * L_STR, abs=1e-15)


def test_nu_y_shape_computes_ln_kappa_when_not_given():
    kappa, ph_m, ph_d = 0.01, 0.4, 2.5
    lk = math.log(kappa)
    for ph in (0.2, 1.0, 3.0, PH_ST):
        assert T.nu_y_shape(ph, ph_m, ph_d, PH_ST, kappa) == T.nu_y_shape(ph, ph_m, ph_d, PH_ST, kappa, lk)
        assert (T.nu_y_shape_integral(ph, ph_m, ph_d, PH_ST, kappa)
                == T.nu_y_shape_integral(ph, ph_m, ph_d, PH_ST, kappa, lk))
    assert T.nu_y_shape(PH_ST, ph_m, ph_d, PH_ST, kappa) == pytest.approx(kappa, rel=1e-14)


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


# ------------------------------------------------------------------ kinematics (C.35-C.44)

def test_forward_kinematics_convention():
    # straight leg down: theta1 = 0, theta2 = pi -> (0, l1 + l2 + l3)
    assert K.forward(0.0, math.pi, *L) == pytest.approx((0.0, 0.2), abs=1e-16)
    # theta1 = pi/6, theta2 = 2pi/3 (the default inputs)
    assert K.forward(math.pi / 6, 2 * math.pi / 3, *L) == pytest.approx(
        (0.12 * 0.5 - 0.08 * 0.5, 0.2 * math.sqrt(3) / 2), abs=1e-16)


def test_fk_of_ik_over_the_workspace_annulus():
    L_min, L_max = K.workspace(*L)
    assert L_min == pytest.approx(math.sqrt(A * A + 0.0064 - 2 * A * 0.08 * math.cos(0.5)), rel=1e-15)
    assert L_max == pytest.approx(math.sqrt(A * A + 0.0064 + 2 * A * 0.08 * math.cos(0.15)), rel=1e-15)
    worst = 0.0
    n = 0
    for i in range(41):
        rad = L_min + (L_max - L_min) * i / 40
        for j in range(72):
            alpha = -math.pi + 2 * math.pi * j / 72
            r = (rad * math.sin(alpha), rad * math.cos(alpha))
            (t1, t2, t3), _ = K.inverse(r, (0.0, 0.0), *L)
            assert t3 == t2
            assert K.THETA2_MIN - 1e-9 <= t2 <= K.THETA2_MAX + 1e-9
            fk = K.forward(t1, t2, *L)
            worst = max(worst, math.hypot(fk[0] - r[0], fk[1] - r[1]))
            n += 1
    assert n == 41 * 72
    assert worst < 1e-15 * 100


def test_ik_speeds_equal_finite_difference_of_ik():
    """C.40-C.44 with the corrected C.41 sign, along a curve with v_x, v_y both nonzero."""
    def curve(t):
        return (0.03 * math.sin(3.0 * t), 0.14 + 0.025 * math.cos(2.0 * t))

    def dcurve(t):
        return (0.09 * math.cos(3.0 * t), -0.05 * math.sin(2.0 * t))

    h = 1e-6
    worst = 0.0
    for k in range(200):
        t = 0.0317 * k
        r, v = curve(t), dcurve(t)
        _, dth = K.inverse(r, v, *L)
        th_p = K.inverse(curve(t + h), (0.0, 0.0), *L)[0]
        th_m = K.inverse(curve(t - h), (0.0, 0.0), *L)[0]
        for j in range(3):
            fd = (th_p[j] - th_m[j]) / (2 * h)
            worst = max(worst, abs(fd - dth[j]))
    assert worst < 1e-6


def test_controller_joint_speeds_equal_finite_difference_of_joint_references():
    h = 2e-5
    lc, _, _ = lift_off(h=h)
    ths, dths = [lc.theta_ref], [lc.dtheta_ref]
    while lc.phi < PHI_AEP:
        lc.step(lc.t, h)
        ths.append(lc.theta_ref)
        dths.append(lc.dtheta_ref)
    for j in range(3):
        fd = central_difference([t[j] for t in ths[:-1]], h)
        err = max(abs(a - b[j]) for a, b in zip(fd, dths[1:-2]))
        assert err < 1e-4, (j, err)
        assert max(abs(b[j]) for b in dths) > 0.5


def test_pd_law_eq_4_12():
    tau = K.pd_torque((6.0, 4.0, 2.0), (0.1, 0.2, 0.3), (0.5, 1.8, 1.9), (1.0, -2.0, 0.5),
                      (0.4, 2.0, 1.7), (0.0, 1.0, -0.5))
    assert tau == pytest.approx((6 * 0.1 + 0.1 * 1.0, 4 * -0.2 + 0.2 * -3.0, 2 * 0.2 + 0.3 * 1.0), abs=1e-15)
    # through the controller, with per-joint gains, direct feedthrough of theta/dtheta
    lc = make_leg(**{"Kp[1]": 6.0, "Kp[2]": 3.0, "Kp[3]": 1.5, "Kd[1]": 0.08, "Kd[2]": 0.05, "Kd[3]": 0.02})
    lc.step(0.0, 1e-3)
    th = (lc.theta_ref[0] - 0.05, lc.theta_ref[1] + 0.1, lc.theta_ref[2] - 0.02)
    dth = (0.3, -0.7, 1.1)
    lc.set_inputs(theta=th, dtheta=dth)
    expect = tuple(kp * (tr - t) + kd * (dr - d) for kp, kd, tr, t, dr, d in
                   zip((6.0, 3.0, 1.5), (0.08, 0.05, 0.02), lc.theta_ref, th, lc.dtheta_ref, dth))
    assert lc.get_action() == pytest.approx(expect, abs=1e-15)
    assert lc.get_action()[0] == pytest.approx(6.0 * 0.05 + 0.08 * (lc.dtheta_ref[0] - 0.3), abs=1e-15)
    # get_action writes pd_torque out (the per-step path): the same floats
    assert lc.get_action() == K.pd_torque(lc.Kp, lc.Kd, lc.theta_ref, lc.dtheta_ref, th, dth)


def test_stance_reference_at_its_branch_edges_is_the_functions_composed():
    """StancePlan.reference (the per-step form) equals nu_x_integral, nu_x, nu_y_shape_integral
    and nu_y_shape composed, bit for bit, exactly at the phases where their branches change
    (phi~_td, phi~_m, phi~_d, phi~_st, phi~0) and next to them, over plans with arbitrary
    (not round) values: at an edge the two branches of a function may differ in the last bit."""
    import random

    from test_properties import stance_by_the_functions
    rng = random.Random(11)
    for _ in range(300):
        a_m = rng.uniform(0.02, 0.8)
        beta = rng.uniform(0.3, 0.95)
        pl = T.StancePlan((rng.uniform(0.0, 0.05), rng.uniform(0.12, 0.19)), rng.choice([0.0, rng.uniform(0.0, 1.0)]),
                          O.phi_AEP(beta), rng.uniform(0.01, 0.1), rng.uniform(0.12, 0.19), rng.uniform(0.02, 0.9),
                          a_m, rng.uniform(a_m + 0.01, 0.99), rng.uniform(0.001, 0.5))
        omega = O.omega_hat(beta, rng.uniform(0.1, 1.0))
        for e in (pl.ph0, pl.ph_td, pl.ph_m, pl.ph_d, pl.ph_st):
            for x in (e, math.nextafter(e, -math.inf), math.nextafter(e, math.inf)):
                assert pl.reference(x, omega) == stance_by_the_functions(pl, x, omega), x


def test_the_leg_with_its_length_terms_once_is_inverse_bit_for_bit():
    """kinematics.Leg (the controller's per-step IK) against C.35-C.44 written with the
    lengths, over targets across the workspace and speeds (inverse() itself is Leg's)."""
    l1, l2, l3 = 0.071, 0.083, 0.049
    leg = K.Leg(l1, l2, l3)
    L_min, L_max = K.workspace(l1, l2, l3)
    for k in range(40):
        rad = L_min + (L_max - L_min) * (k + 0.5) / 40
        a = -0.9 + 1.8 * k / 39
        r, v = (rad * math.sin(a), rad * math.cos(a)), (0.3 * math.cos(k), -0.2 * math.sin(3 * k))
        rx, ry = r
        Al = l1 + l3
        L2 = rx * rx + ry * ry
        c2 = (l1 * l1 + l2 * l2 + l3 * l3 + 2.0 * l1 * l3 - L2) / (2.0 * l2 * Al)
        t2 = math.acos(c2)
        s2 = math.sqrt(1.0 - c2 * c2)
        t1 = math.pi + math.atan2(rx, ry) - t2 - math.atan2(Al * s2, l2 - Al * c2)
        dt2 = (v[0] * rx + v[1] * ry) / (l2 * Al * s2)
        dt1 = (v[0] * ry - v[1] * rx) / L2 - dt2 - Al * (l2 * c2 - Al) * dt2 / L2
        assert leg.inverse(r, v) == ((t1, t2, t2), (dt1, dt2, dt2)), k


def test_inverse_refuses_a_target_the_leg_cannot_take_by_name():
    """At |r| = l2 + A (stretched) or |l2 - A| (folded) C.42 divides by sin(theta2) = 0:
    the IK says which target it was given, beyond and at both edges; just inside works."""
    reach_max, reach_min = 0.08 + A, abs(0.08 - A)
    for rad in (reach_max, reach_max * 1.01, reach_min, reach_min * 0.99):
        with pytest.raises(ValueError, match=r"out of the leg's reach: \|r\| = "):
            K.inverse((0.0, rad), (0.01, 0.0), *L)
    for rad in (reach_max * (1 - 1e-9), reach_min * (1 + 1e-6)):
        (_, t2, _), dth = K.inverse((0.0, rad), (0.01, 0.0), *L)
        assert 0.0 < t2 < math.pi and all(math.isfinite(d) for d in dth)
    # lengths where the edges are exact in floating point (cos theta2 = -1 and +1 exactly)
    l1, l2, l3 = 0.125, 0.5, 0.125
    for r in ((0.0, 0.75), (0.45, 0.6), (0.0, 0.25), (0.25 * 0.6, 0.25 * 0.8), (0.0, 0.9)):
        rad = math.hypot(*r)
        with pytest.raises(ValueError) as e:
            K.inverse(r, (0.01, 0.02), l1, l2, l3)
        assert str(e.value) == (f"foot target ({r[0]:.6g}, {r[1]:.6g}) m is out of the leg's reach: |r| = "
                                f"{rad:.6g} m, the leg reaches {abs(l2 - l1 - l3):.6g} < |r| < {l2 + l1 + l3:.6g} m")


def test_unreachable_target_is_clamped():
    L_min, L_max = K.workspace(*L)
    for r, v, bound in [((0.0, 0.5), (0.1, 0.2), L_max), ((0.3, 0.3), (0.0, 1.0), L_max),
                        ((0.01, 0.01), (0.05, 0.0), L_min), ((0.0, 0.0), (0.1, 0.1), L_min)]:
        rc, vc, clamped = K.clamp_to_workspace(r, v, *L)
        assert clamped
        assert math.hypot(*rc) == pytest.approx(bound, rel=1e-14)
        if math.hypot(*r) > 0:
            # same direction, radial speed removed
            assert math.atan2(*rc) == pytest.approx(math.atan2(*r), abs=1e-14)
            assert vc[0] * rc[0] + vc[1] * rc[1] == pytest.approx(0.0, abs=1e-15)
        (t1, t2, _), dth = K.inverse(rc, vc, *L)
        assert all(math.isfinite(x) for x in (t1, t2, *dth))
        assert K.forward(t1, t2, *L) == pytest.approx(rc, abs=1e-14)
    # reachable targets are left alone
    assert K.clamp_to_workspace((0.02, 0.15), (0.1, 0.2), *L) == ((0.02, 0.15), (0.1, 0.2), False)
    # a swing whose toe clearance lifts the foot into the hip: warning event, finite output
    lc = make_leg(stance=False, phi_start=0.0, f_n=0.0, r_foot=(-0.027, 0.16), h_tc=0.15)
    lc.events.clear()
    n_clamped, first = 0, None
    while lc.phi < PHI_AEP:
        lc.step(lc.t, 2e-3)
        assert all(math.isfinite(x) for x in (*lc.theta_ref, *lc.dtheta_ref, *lc.get_action()))
        if lc.clamped:
            n_clamped += 1
            first = first or (lc.t, lc.r_ref)
            fk = K.forward(lc.theta_ref[0], lc.theta_ref[1], *lc.l)
            assert math.hypot(*fk) == pytest.approx(L_min, rel=1e-12)
    assert n_clamped > 5
    warnings = [m for kind, m in lc.events if kind == "warning"]
    t, r = first
    assert abs(r[0] - r[1]) > 1e-3
    assert warnings == [f"t = {t:.6f} s: foot target ({r[0]:.6g}, {r[1]:.6g}) m is out of the leg's reach; "
                        "clamped to the workspace"]


def test_clamp_leaves_the_annulus_edges_and_moves_the_hip_straight_down():
    L_min, L_max = K.workspace(*L)
    for r in ((0.0, L_min), (0.0, L_max)):
        assert K.clamp_to_annulus(r, (0.1, 0.2), L_min, L_max) == (r, (0.1, 0.2), False)
    # a target at the hip: straight down to L_min, the vertical (now radial) speed removed
    assert K.clamp_to_annulus((0.0, 0.0), (0.1, 0.2), L_min, L_max) == ((0.0, L_min), (0.1, 0.0), True)


# ------------------------------------------------------------------ parameters, inputs, steps

BAD_PARAMS = [
    ("beta", 0.0), ("beta", 1.0), ("beta", -0.2), ("beta", 1.5), ("beta", 0.25), ("beta", 0.2),
    ("T_sw", 0.0), ("T_sw", -0.25), ("H", 0.0), ("H", -0.16), ("L_str", 0.0), ("L_str", -0.06),
    ("l[1]", 0.0), ("l[2]", -0.08), ("l[3]", 0.0),
    ("Kp[1]", -1.0), ("Kp[2]", -1e-9), ("Kp[3]", -6.0), ("Kd[1]", -0.08), ("Kd[2]", -1.0), ("Kd[3]", -1e-3),
    ("H", 1.0), ("H", 0.05), ("beta", float("nan")), ("T_sw", float("inf")),
]


@pytest.mark.parametrize("name, value", BAD_PARAMS)
def test_invalid_parameter_raises_naming_it(name, value):
    with pytest.raises(ParameterError) as e:
        LegController({**SEED, name: value})
    assert f"parameter {name} = " in str(e.value)


@pytest.mark.parametrize("stance, phi", [(True, 0.5), (True, 7.0), (False, PHI_AEP), (False, -0.1),
                                         (False, 4.0)])
def test_bad_phi_start_raises(stance, phi):
    with pytest.raises(ParameterError) as e:
        LegController({**SEED, "stance_start": stance, "phi_start": phi})
    assert "parameter phi_start = " in str(e.value)


def test_valid_parameter_edges_and_unknown_parameter():
    LegController({**SEED, "stance_start": True, "phi_start": PHI_AEP})
    LegController({**SEED, "stance_start": False, "phi_start": 0.0})
    LegController({"Kp[1]": 0.0, "Kd[3]": 0.0, "beta": 0.6})
    with pytest.raises(ParameterError) as e:
        LegController({"betta": 0.7})
    assert "betta" in str(e.value)
    # validate() on a full dict names the first bad parameter
    with pytest.raises(ParameterError, match=r"parameter T_sw = 0\.0"):
        PR.validate(dict(P, T_sw=0.0))


@pytest.mark.parametrize("name", ["f_n", "theta[1]", "theta[2]", "theta[3]", "dtheta[1]", "dtheta[2]",
                                  "dtheta[3]", "omega_mod", "chi_mod"])
@pytest.mark.parametrize("bad", [float("nan"), float("inf"), float("-inf")])
def test_non_finite_input_raises_and_keeps_previous_value(name, bad):
    lc = make_leg()
    lc.set_input(name, 0.321)
    before = lc.to_state()
    with pytest.raises(InputError) as e:
        lc.set_input(name, bad)
    assert f"input {name} = " in str(e.value)
    assert lc.to_state() == before
    assert before["inputs"][["f_n", "theta[1]", "theta[2]", "theta[3]", "dtheta[1]", "dtheta[2]",
                              "dtheta[3]", "omega_mod", "chi_mod"].index(name)] == 0.321


def test_set_inputs_is_all_or_nothing():
    lc = make_leg()
    before = lc.to_state()
    with pytest.raises(InputError, match=r"input dtheta\[2\] = nan"):
        lc.set_inputs(f_n=3.0, theta=(0.1, 1.5, 1.5), dtheta=(0.0, float("nan"), 0.0))
    assert lc.to_state() == before


@pytest.mark.parametrize("h", [0.0, -1e-3, float("nan"), float("inf")])
def test_bad_step_size_raises_step_error(h):
    lc = make_leg()
    before = lc.to_state()
    with pytest.raises(StepError):
        lc.step(0.0, h)
    assert lc.to_state() == before
    with pytest.raises(StepError):
        lc.update(lc.t)      # h = 0


def test_to_state_from_state_round_trip_bit_for_bit():
    def drive(lc, n):
        out = []
        for k in range(n):
            if lc.stance:
                lc.set_inputs(f_n=20.0 if lc.phi < 5.6 else 3.0)
            else:
                lc.set_inputs(f_n=15.0 if lc.phi >= 0.97 * PHI_AEP else 0.0)
            th = tuple(x + 0.001 * math.sin(0.01 * k + j) for j, x in enumerate(lc.theta_ref))
            lc.set_inputs(theta=th, dtheta=lc.dtheta_ref, omega_mod=0.3 * math.sin(0.002 * k),
                          chi_mod=0.5)
            lc.step(lc.t, 1e-3)
            out.append((lc.t, lc.stance, lc.phi, lc.r_ref, lc.v_ref, lc.theta_ref, lc.dtheta_ref,
                        lc.get_action()))
        return out

    lc = make_leg(beta=0.7, dy_AEP=0.008)
    for n_first in (250, 130, 410):        # lands in different phases each time
        drive(lc, n_first)
        s = json.loads(json.dumps(lc.to_state()))
        other = LegController(s["params"])
        other.from_state(s)
        assert other.to_state() == lc.to_state()
        a, b = drive(lc, 900), drive(other, 900)
        assert a == b                       # bit-for-bit, transitions included
        assert sum(1 for x, y in zip(a, a[1:]) if x[1] != y[1]) >= 2


def test_update_advances_to_the_given_time_like_step():
    """update(t) is doStep(current time, t - current time) (the clock contract)."""
    a, b = make_leg(stance=False, f_n=0.0), make_leg(stance=False, f_n=0.0)
    for k in range(1, 40):
        a.update(k * 2e-3)
        b.step(b.t, k * 2e-3 - b.t)
        assert a.t == pytest.approx(k * 2e-3, abs=1e-15)
        assert a.to_state() == b.to_state()
    assert a.phi == pytest.approx(min(W_HAT * 39 * 2e-3, PHI_AEP), rel=1e-12)


def test_state_before_any_stance_round_trips():
    """A controller started in swing has no stance plan yet: its state says so, and the
    restored controller's state is the same (and goes on the same way)."""
    lc = make_leg(stance=False, f_n=0.0)
    lc.step(0.0, 1e-3)
    s = json.loads(json.dumps(lc.to_state()))
    assert s["plan"] is None
    other = LegController(s["params"])
    other.from_state(s)
    assert other.to_state() == lc.to_state()
    for lc_ in (lc, other):
        lc_.step(lc_.t, 1e-3)
    assert other.to_state() == lc.to_state()


def test_transitions_are_reported_as_events():
    lc = make_leg(stance=False, f_n=0.0)
    lc.events.clear()
    run_until(lc, lambda c: c.phi > PHI_AEP / 2.0, 1e-3)
    lc.set_inputs(f_n=5.0)
    lc.step(lc.t, 1e-3)
    assert lc.stance and lc.n_transitions == 1
    (kind, msg), = lc.events
    assert kind == "events" and "touchdown (swing -> stance)" in msg and "f_n = 5 N" in msg
    lc.events.clear()
    run_until(lc, lambda c: c.phi > PHI_AEP + math.pi / 2.0, 1e-3)
    lc.step(lc.t, 1e-3)                   # f_n = 5 N < chi_hat: lift-off
    assert not lc.stance and lc.n_transitions == 2
    (kind, msg), = lc.events
    assert kind == "events" and "liftoff (stance -> swing)" in msg and "at phi = " in msg


@pytest.mark.parametrize("phi_start", [0.5, 0.9, 1.1])
def test_a_start_out_of_reach_is_reported_at_reset_and_nothing_before(phi_start):
    """Before reset() the references come from no measured foot (a swing from r_LO = (0, 0),
    out of reach at some phases): nothing is reported; reset() at a swing start whose target
    is out of reach reports it, whatever the construction computed."""
    lc = LegController({**SEED, "stance_start": False, "phi_start": phi_start, "h_tc": 0.15})
    assert lc.events == []
    lc.set_inputs(f_n=0.0, theta=theta_at((-0.027, 0.16), lc.l), dtheta=(0.0, 0.0, 0.0))
    lc.reset(0.0)
    r = lc.r_ref
    assert lc.clamped and math.hypot(*r) < lc.L_min
    assert lc.events == [("warning", f"t = 0.000000 s: foot target ({r[0]:.6g}, {r[1]:.6g}) m is out of the "
                                     "leg's reach; clamped to the workspace")]


def test_restoring_a_clamped_state_repeats_no_warning():
    """The warning that a target is out of reach is given once, when it starts; a state
    taken while clamped restores as clamped, without a second warning."""
    lc = make_leg(stance=False, phi_start=0.0, f_n=0.0, r_foot=(-0.027, 0.16), h_tc=0.15)
    run_until(lc, lambda c: c.clamped, 2e-3)
    s = json.loads(json.dumps(lc.to_state()))
    assert s["clamped"] is True
    other = LegController(s["params"])
    other.from_state(s)
    other.events.clear()
    other.from_state(s)
    assert other.clamped is True and other.events == []


def test_error_messages_name_the_bad_value():
    lc = make_leg()
    with pytest.raises(InputError, match=r"unknown input f_x"):
        lc.set_input("f_x", 1.0)
    with pytest.raises(StepError, match=r"communication step size -0\.001 s is not > 0"):
        lc.step(0.0, -1e-3)
    with pytest.raises(StepError, match=r"communication point nan s is not finite"):
        lc.step(math.nan, 1e-3)


def test_swing_start_is_at_rest_at_the_measured_foot():
    lc = make_leg(stance=False, f_n=0.0, r_foot=(-0.02, 0.158))
    assert lc.v_LO == (0.0, 0.0) and lc.v_ref == (0.0, 0.0)
    assert lc.r_ref == pytest.approx((-0.02, 0.158), abs=1e-12)


def test_touchdown_behind_the_hip_plans_from_phase_zero_and_warns():
    """A real touchdown starts its stance plan at phi~ = 0 (C.19); behind the hip C.28 has
    no solution and the warning names r_TD,x."""
    lc = make_leg(stance=False, f_n=0.0)
    run_until(lc, lambda c: c.phi > PHI_AEP / 2.0, 1e-3)
    lc.events.clear()
    lc.set_inputs(f_n=5.0, theta=theta_at((-0.01, 0.16)))
    lc.step(lc.t, 1e-3)
    assert lc.stance and lc.plan.ph0 == 0.0 and lc.plan.clamped
    warnings = [m for kind, m in lc.events if kind == "warning"]
    assert len(warnings) == 1
    assert "touchdown at r_TD,x = -0.01 m: C.28 has no admissible solution, phi~_n clamped to" in warnings[0]


def test_reset_defaults_to_time_zero():
    lc = LegController(SEED)
    lc.t = 5.0
    lc.reset()
    assert lc.t == 0.0 and lc.initialized


def test_measured_foot_reads_theta1_and_the_knee_theta2():
    """The FK of the pantograph leg (C.37) uses theta1 and theta2; theta3 (= theta2 by the
    pantograph) is not read, so a different theta3 does not move the measured foot."""
    lc = make_leg(stance=False, f_n=0.0)
    t1, t2, _ = theta_at((0.01, 0.15))
    lc.set_inputs(theta=(t1, t2, t2 - 0.3))
    assert lc.measured_foot() == K.forward(t1, t2, *L)
    assert lc.measured_foot() == pytest.approx((0.01, 0.15), abs=1e-12)


@pytest.mark.parametrize("phi_start", [PHI_AEP + 1.0, TWO_PI])
def test_stance_references_before_reset_are_those_of_reset(phi_start):
    """A new controller starting in stance already has references (an FMU's outputs before
    initialization): the ones reset() gives for the same inputs, planned from phi~ = phi - phi_AEP."""
    lc = LegController({**SEED, "stance_start": True, "phi_start": phi_start})
    before = (lc.r_ref, lc.v_ref, lc.theta_ref, lc.dtheta_ref)
    assert lc.plan.ph0 == phi_start - PHI_AEP
    lc.reset(0.0)
    assert (lc.r_ref, lc.v_ref, lc.theta_ref, lc.dtheta_ref) == before


def test_a_frozen_swing_phase_holds_the_foot_still():
    """omega_mod = -omega_hat stops the swing phase (eq. 4.3 clipped at 0): early in the
    swing, where the lift-off speed has not faded yet (phi < phi1), the reference stops too."""
    lc, _, _ = lift_off()
    lc.step(lc.t, 1e-3)
    assert 0.0 < lc.phi < 0.25 * PHI_AEP and lc.v_ref != (0.0, 0.0)
    lc.set_inputs(omega_mod=-W_HAT)
    lc.step(lc.t, 1e-3)
    r, phi = lc.r_ref, lc.phi
    assert lc.omega_sw == 0.0 and lc.v_ref == (0.0, 0.0) and lc.dtheta_ref == (0.0, 0.0, 0.0)
    lc.step(lc.t, 1e-3)
    assert lc.phi == phi and lc.r_ref == r


def test_swing_p_increment_at_a_slow_or_zero_rate():
    """C.10/C.15's increment is v_LO times the fade's integral over the phase moved, divided
    by the rate (any rate > 0, however slow); at rate 0 or with no phase moved it is 0."""
    phi1 = 0.25 * PHI_AEP
    g = (T.fade_integral(0.2, phi1) - T.fade_integral(0.1, phi1)) / 0.5
    assert T.swing_p_increment(0.1, 0.2, 0.5, phi1, V_LO) == (V_LO[0] * g, V_LO[1] * g)
    assert g > 0.1
    assert T.swing_p_increment(0.1, 0.2, 0.0, phi1, V_LO) == (0.0, 0.0)
    assert T.swing_p_increment(0.2, 0.2, W_HAT, phi1, V_LO) == (0.0, 0.0)


def test_swing_reference_past_phi_AEP_holds_r_AEP():
    """tau is clipped at 1 (C.2): past phi_AEP the swing target stays at r_AEP, at rest."""
    p = T.swing_p_increment(0.0, PHI_AEP, W_HAT, 0.25 * PHI_AEP, V_LO)
    for phi in (PHI_AEP, 1.5 * PHI_AEP):
        r, v = T.swing_reference(phi, 0.0, p, R_LO, V_LO, R_AEP, PHI_AEP, 0.25, 0.02)
        assert r == pytest.approx(R_AEP, abs=1e-15) and v == (0.0, 0.0)


def test_initial_inputs_are_a_leg_at_rest_unloaded_and_unmodulated():
    """The inputs before any is set (the FMU's start values): no load, the pantograph pose
    theta = (pi/6, 2 pi/3, 2 pi/3) at rest, omega_mod = chi_mod = 0; its foot is reachable."""
    lc = LegController(SEED)
    assert lc.u == [0.0, math.pi / 6.0, 2.0 * math.pi / 3.0, 2.0 * math.pi / 3.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    assert (lc.f_n, lc.dtheta, lc.omega_mod, lc.chi_mod) == (0.0, (0.0, 0.0, 0.0), 0.0, 0.0)
    L_min, L_max = K.workspace(*L)
    assert L_min < math.hypot(*lc.measured_foot()) < L_max


def test_state_before_initialization():
    """A new controller's state (an FMU state may be taken right after instantiation): at
    t = 0, in its start phase, nothing integrated, no lift-off yet, not initialized; a
    stance start has its plan from the measured foot, unclamped."""
    lc = LegController({**SEED, "phi_start": PHI_AEP + 1.0})
    s = lc.to_state()
    assert s == {"params": {**DEFAULTS, **SEED, "phi_start": PHI_AEP + 1.0}, "t": 0.0, "stance": True,
                 "phi": PHI_AEP + 1.0, "p_sw": [0.0, 0.0], "r_LO": [0.0, 0.0], "v_LO": [0.0, 0.0],
                 "omega_sw": W_HAT, "plan": {"r_TD": list(lc.measured_foot()), "ph0": 1.0},
                 "clamped": False, "initialized": False, "n_transitions": 0, "inputs": lc.u}
    assert lc.events == []


def test_set_leg_inputs_sets_the_seven_leg_inputs_all_or_nothing():
    """f_n, theta[1..3], dtheta[1..3] in INPUT_NAMES order (the native bank's fast path);
    omega_mod and chi_mod are left as they are; one non-finite value sets none."""
    lc = make_leg()
    lc.set_inputs(omega_mod=0.5, chi_mod=-1.0)
    values = (12.0, 0.4, 2.1, 2.2, 0.1, -0.2, 0.3)
    lc.set_leg_inputs(values + (99.0,))
    assert lc.u == [12.0, 0.4, 2.1, 2.2, 0.1, -0.2, 0.3, 0.5, -1.0]
    assert all(type(x) is float for x in lc.u)
    lc.set_leg_inputs([1, 1, 2, 2, 0, 0, 0])
    assert lc.u[:7] == [1.0, 1.0, 2.0, 2.0, 0.0, 0.0, 0.0] and type(lc.u[0]) is float
    for i, name in enumerate(("f_n", "theta[1]", "theta[2]", "theta[3]", "dtheta[1]", "dtheta[2]", "dtheta[3]")):
        bad = list(values)
        bad[i] = math.inf
        with pytest.raises(InputError,
                           match=rf"^input {re.escape(name)} = inf is not finite; the previous value is kept$"):
            lc.set_leg_inputs(bad)
        assert lc.u == [1.0, 1.0, 2.0, 2.0, 0.0, 0.0, 0.0, 0.5, -1.0]
    # finite values whose sum overflows are finite all the same (and an eighth value is not read)
    lc.set_leg_inputs([1e308, 1e308, 2.0, 2.0, 0.0, 0.0, 0.0, 99.0])
    assert lc.u == [1e308, 1e308, 2.0, 2.0, 0.0, 0.0, 0.0, 0.5, -1.0]
    lc.set_leg_inputs((1e308, 1e308, 2.0, 2.0, 0.0, 0.0, 0.0))          # exactly seven
    lc.set_leg_inputs([1.0, 1.0, 2.0, 2.0, 0.0, 0.0, 0.0])
    bad = [1.0, -math.inf, math.inf, 2.0, 0.0, 0.0, 0.0]        # inf - inf: the first one is named
    with pytest.raises(InputError, match=r"^input theta\[1\] = -inf is not finite"):
        lc.set_leg_inputs(bad)


def test_solve_nu_x_integral_inverts_the_x_displacement():
    """C.28 as the inverse of C.30's X(ph) <= 0 on both branches; no displacement (X >= 0)
    is phase 0."""
    b_x, ph_td = L_STR / PH_ST, 0.1 * PH_ST
    for ph in (0.3 * ph_td, ph_td, 1.7 * ph_td, 0.5 * PH_ST, PH_ST):
        X = T.nu_x_integral(ph, b_x, ph_td)
        assert X < 0.0
        assert T.solve_nu_x_integral(X, b_x, ph_td) == pytest.approx(ph, rel=1e-13)
    assert T.solve_nu_x_integral(0.0, b_x, ph_td) == 0.0
    assert T.solve_nu_x_integral(0.01, b_x, ph_td) == 0.0

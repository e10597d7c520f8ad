"""The leg controller core (fmu_src/lc_core), equation by equation, without FMI: the swing (C.1-C.18) and
stance (C.19-C.34) trajectories.

References: the seed (Section 4.4, Appendix C) and the readings in docs/controller.md; the
parameter set is core_support.SEED (the seed's own trajectory values), not the FMU's defaults.
"""

import math

import pytest
from core_support import (
    BETA,
    L_STR,
    PH_ST,
    PHI_AEP,
    R_AEP,
    T_SW,
    TWO_PI,
    V_ST_X,
    W_HAT,
    H,
    P,
    check_speed_against_fd,
    lift_off,
    make_leg,
    run_until,
    theta_at,
)

from lc_core import oscillator as O
from lc_core import trajectory as T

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
        for ph0 in (0.0, 0.5):               # also for a stance started mid-way (the foot at the hip)
            ph_n, clamped = T.phi_n(r_x, ph0, b_x, ph_td, PH_ST)
            assert clamped and ph_n == ph_td
    # a crossing that rounds to phase 0 (r_TD,x a few subnormals above 0): the same fallback, so
    # that phi_m > 0 (C.25, C.33 divide by it); the smallest normal float already has a root
    small_td = 0.02 * PH_ST                       # 2 ph_td D rounds to 0 for D = 5e-324
    assert T.solve_nu_x_integral(-5e-324, b_x, small_td) == 0.0
    assert T.phi_n(5e-324, 0.0, b_x, small_td, PH_ST) == (small_td, True)
    plan = T.StancePlan((5e-324, 0.15), 0.0, TWO_PI - PH_ST, L_STR, 0.15, 0.02, 0.2, 0.7, 0.01)
    assert plan.clamped and 0.0 < plan.ph_m < plan.ph_d < PH_ST
    ph_n, clamped = T.phi_n(2.2250738585072014e-308, 0.0, b_x, small_td, PH_ST)
    assert not clamped and 0.0 < ph_n < small_td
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
    # the controller emits a warning event for a clamped plan at a touchdown (its start, on the
    # nominal stance line at x > 0 ahead of the stroke's end, never needs the fallback)
    lc = make_leg(stance=False, phi_start=0.6 * PHI_AEP, f_n=0.0)
    lc.set_inputs(f_n=5.0, theta=theta_at((-0.015, 0.15), lc.l))
    lc.step(0.0, 1e-3)
    assert lc.stance and lc.plan.clamped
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

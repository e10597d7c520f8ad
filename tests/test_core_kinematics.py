"""The leg controller core (fmu_src/lc_core), equation by equation, without FMI: the leg's kinematics (C.35-C.44)
and the PD law (eq. 4.12).

References: the seed (Section 4.4, Appendix C) and the readings in docs/controller.md; the
parameter set is core_support.SEED (the seed's own trajectory values), not the FMU's defaults.
"""

import math

import pytest
from core_support import PHI_AEP, A, L, central_difference, lift_off, make_leg

from lc_core import kinematics as K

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

"""Laws that hold over a domain, checked on random points of it (hypothesis).

- IK (C.35-C.44): FK(IK(r)) = r over the reachable annulus of random legs; the IK speeds
  equal the time derivative of FK (and a finite difference of IK along r + v t).
- Swing (C.1-C.18) and stance (C.19-C.34) trajectories: the boundary conditions C.1 and
  C.22 over random valid parameters, and their speeds equal the time derivative of their
  positions.
- The FMU state (fmi2Get/SetFMUstate, fmi2(De)SerializeFMUstate) through the real
  LegController FMU: taken at a random moment after real transitions, with random
  omega_mod and chi_mod, it gives the same outputs before the first step and over the
  following steps, in the same instance and in a fresh one.

HYPOTHESIS_PROFILE=mutation (benchmarks/mutation.py) runs a fifth of the cases, derandomized
(each mutant reruns the tests that cover it: a wrong law fails within the first cases).
"""

import math
import os

import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from lc_core import kinematics as K
from lc_core import trajectory as T
from lc_core.oscillator import TWO_PI, omega_hat, phi_AEP

# (conftest's autouse fixture is function-scoped: it resets fmpy's logger proxy, which
# the examples of one test can share)
HEALTH = [HealthCheck.too_slow, HealthCheck.function_scoped_fixture]
settings.register_profile("ci", deadline=None, database=None, print_blob=True, suppress_health_check=HEALTH)
# mutation: a failure only has to be seen, not shrunk
settings.register_profile("mutation", deadline=None, database=None, derandomize=True,
                          suppress_health_check=HEALTH, phases=[Phase.explicit, Phase.generate])
PROFILE = os.environ.get("HYPOTHESIS_PROFILE", "ci")
settings.load_profile(PROFILE)
SCALE = 0.2 if PROFILE == "mutation" else 1


def examples(n):
    return settings(max_examples=max(10, round(n * SCALE)))


def finite(lo, hi):
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


# ------------------------------------------------------------------ inverse kinematics

@st.composite
def leg_and_target(draw, margin=0.0):
    """Segment lengths and a foot position in the leg's reachable annulus (any direction
    within 70 deg of the downward vertical), radius at least margin inside its edges."""
    l = (draw(finite(0.02, 0.15)), draw(finite(0.02, 0.15)), draw(finite(0.01, 0.1)))
    L_min, L_max = K.workspace(*l)
    u = draw(finite(0.0, 1.0))
    rad = L_min + margin * (L_max - L_min) + u * (1.0 - 2.0 * margin) * (L_max - L_min)
    alpha = draw(finite(-1.2, 1.2))
    return l, (rad * math.sin(alpha), rad * math.cos(alpha))


@examples(150)
@given(leg_and_target())
def test_fk_of_ik_is_the_identity_on_the_workspace(case):
    l, r = case
    (t1, t2, t3), _ = K.inverse(r, (0.0, 0.0), *l)
    assert t3 == t2
    assert K.THETA2_MIN - 1e-9 <= t2 <= K.THETA2_MAX + 1e-9
    fk = K.forward(t1, t2, *l)
    assert math.hypot(fk[0] - r[0], fk[1] - r[1]) < 1e-14


@examples(150)
@given(leg_and_target(margin=0.02), finite(-2.0, 2.0), finite(-2.0, 2.0))
def test_ik_speeds_are_the_derivative_of_the_ik(case, vx, vy):
    l, r = case
    v = (vx, vy)
    th, dth = K.inverse(r, v, *l)
    assert dth[2] == dth[1]
    # C.40-C.44 invert the derivative of the FK
    fv = K.forward_velocity(th[0], th[1], dth[0], dth[1], *l)
    assert math.hypot(fv[0] - vx, fv[1] - vy) <= 1e-9 * (1.0 + math.hypot(vx, vy))
    # and equal a central difference of the IK along r + v t
    h = 1e-7
    p = K.inverse((r[0] + vx * h, r[1] + vy * h), (0.0, 0.0), *l)[0]
    m = K.inverse((r[0] - vx * h, r[1] - vy * h), (0.0, 0.0), *l)[0]
    for j in range(3):
        fd = (p[j] - m[j]) / (2.0 * h)
        assert abs(fd - dth[j]) <= 1e-5 * (1.0 + abs(dth[j])), j


# ------------------------------------------------------------------ swing (C.1-C.18)

@st.composite
def swing_case(draw):
    beta = draw(finite(0.3, 0.95))
    T_sw = draw(finite(0.1, 1.0))
    w = omega_hat(beta, T_sw) + draw(finite(-0.5, 3.0))
    return dict(phi_AEP=phi_AEP(beta), omega=max(w, 0.1), a1=draw(finite(0.01, 1.0)),
                h_tc=draw(finite(0.0, 0.08)),
                r_LO=(draw(finite(-0.06, 0.02)), draw(finite(0.12, 0.19))),
                v_LO=(draw(finite(-0.5, 0.2)), draw(finite(-0.2, 0.2))),
                r_AEP=(draw(finite(0.0, 0.06)), draw(finite(0.12, 0.19))))


def swing(c, phi, p):
    return T.swing_reference(phi, c["omega"], p, c["r_LO"], c["v_LO"], c["r_AEP"], c["phi_AEP"],
                             c["a1"], c["h_tc"])


def p_at(c, phi):
    """The C.10/C.15 integral from lift-off to phase phi."""
    return T.swing_p_increment(0.0, phi, c["omega"], c["a1"] * c["phi_AEP"], c["v_LO"])


@examples(150)
@given(swing_case())
def test_swing_boundary_conditions_C1(c):
    r, v = swing(c, 0.0, (0.0, 0.0))
    assert r == pytest.approx(c["r_LO"], abs=1e-15)
    assert v == pytest.approx(c["v_LO"], abs=1e-15)            # speed continuous at lift-off
    end = c["phi_AEP"]
    r, v = swing(c, end, p_at(c, end))
    assert r == pytest.approx(c["r_AEP"], abs=1e-15)
    assert v == (0.0, 0.0)                                      # frozen at phi_AEP
    # and the speed tends to v_AEP = 0 as the phase reaches phi_AEP
    phi = end * (1.0 - 1e-7)
    _, v = swing(c, phi, p_at(c, phi))
    scale = c["omega"] / end * (abs(c["r_AEP"][1] - c["r_LO"][1]) + abs(c["r_AEP"][0] - c["r_LO"][0])
                                + c["h_tc"])
    assert math.hypot(*v) <= 1e-5 * (scale + 1e-3)


@examples(150)
@given(swing_case(), finite(0.0, 1.0))
def test_swing_speed_is_the_derivative_of_the_position(c, u):
    end, phi1 = c["phi_AEP"], c["a1"] * c["phi_AEP"]
    d = 1e-6 * end
    phi = d + u * (end - 2 * d)
    if abs(phi - phi1) < 2 * d:           # the kink of the fade at phi1
        phi = phi1 + 2 * d if phi1 + 2 * d < end - d else phi1 - 2 * d
    (rp, _), (rm, _) = swing(c, phi + d, p_at(c, phi + d)), swing(c, phi - d, p_at(c, phi - d))
    _, v = swing(c, phi, p_at(c, phi))
    dt = 2 * d / c["omega"]
    for j in range(2):
        fd = (rp[j] - rm[j]) / dt
        assert abs(fd - v[j]) <= 1e-5 * (1.0 + abs(v[j])), j


# ------------------------------------------------------------------ stance (C.19-C.34)

@st.composite
def stance_case(draw):
    beta = draw(finite(0.3, 0.95))
    T_sw = draw(finite(0.1, 1.0))
    a_m = draw(finite(0.01, 0.9))
    a_d = draw(finite(a_m + 0.01, 0.99))
    pa = phi_AEP(beta)
    ph0 = draw(st.one_of(st.just(0.0), finite(0.0, 0.95 * (TWO_PI - pa))))
    return dict(beta=beta, omega=omega_hat(beta, T_sw), phi_AEP=pa, ph0=ph0,
                L_str=draw(finite(0.005, 0.1)), H=draw(finite(0.12, 0.19)),
                a_td=draw(finite(0.01, 1.0)), a_m=a_m, a_d=a_d, kappa=draw(finite(0.001, 0.5)),
                r_TD=(draw(finite(-0.05, 0.06)), draw(finite(0.12, 0.19))), T_sw=T_sw)


def plan(c):
    return T.StancePlan(c["r_TD"], c["ph0"], c["phi_AEP"], c["L_str"], c["H"], c["a_td"], c["a_m"],
                        c["a_d"], c["kappa"])



# ------------------------------------------------------------------ the per-step forms
# The controller's per-step path evaluates the equations' functions written out, with their
# parameter-only subexpressions computed once (issue 11 item 3).  These tests hold it to the
# functions themselves bit for bit (==, not approx), at random points and at every branch edge.

def stance_by_the_functions(pl, ph, omega):
    """StancePlan.reference as the composition of nu_x_integral, nu_x, nu_y_shape_integral and
    nu_y_shape (C.29-C.34)."""
    ph = min(max(ph, pl.ph0), pl.ph_st)
    X = T.nu_x_integral(ph, pl.b_x, pl.ph_td) - T.nu_x_integral(pl.ph0, pl.b_x, pl.ph_td)
    I0 = T.nu_y_shape_integral(pl.ph0, pl.ph_m, pl.ph_d, pl.ph_st, pl.kappa)
    Y = pl.b_y * (T.nu_y_shape_integral(ph, pl.ph_m, pl.ph_d, pl.ph_st, pl.kappa) - I0)
    if ph >= pl.ph_st:
        omega = 0.0
    return ((pl.r_TD[0] + X, pl.r_TD[1] + Y),
            (T.nu_x(ph, pl.b_x, pl.ph_td) * omega,
             pl.b_y * T.nu_y_shape(ph, pl.ph_m, pl.ph_d, pl.ph_st, pl.kappa) * omega))


@examples(150)
@given(stance_case(), finite(-0.5, 7.0))
def test_stance_reference_is_the_functions_composed_bit_for_bit(c, ph):
    pl = plan(c)
    edges = [ph, pl.ph0, pl.ph_td, pl.ph_m, pl.ph_d, pl.ph_st, pl.ph_n, pl.ph0 - 0.1, pl.ph_st + 0.1]
    for x in edges + [math.nextafter(e, d) for e in edges for d in (-math.inf, math.inf)]:
        assert pl.reference(x, c["omega"]) == stance_by_the_functions(pl, x, c["omega"]), x


def swing_by_the_functions(phi, omega, p, r_LO, v_LO, r_AEP, phi_AEP, a1, h_tc):
    """swing_reference (C.2-C.18) with c_x, c_y and fade as functions."""
    tau = min(phi / phi_AEP, 1.0)
    dtau = omega / phi_AEP if phi < phi_AEP else 0.0
    f = T.fade(phi, a1 * phi_AEP)
    cx, cy = T.c_x(tau), T.c_y(tau)
    pdx, pdy = (f * v_LO[0], f * v_LO[1]) if dtau != 0.0 else (0.0, 0.0)
    qx, qy = r_AEP[0] - r_LO[0] - p[0], r_AEP[1] - r_LO[1] - p[1]
    return ((r_LO[0] + qx * cx + p[0], r_LO[1] - 0.5 * h_tc * cy + qy * cx + p[1]),
            (qx * dtau * cy + pdx * (1.0 - cx),
             -math.pi * h_tc * dtau * math.sin(TWO_PI * tau) + qy * dtau * cy + pdy * (1.0 - cx)))


@examples(150)
@given(swing_case(), finite(0.0, 1.2), finite(-0.02, 0.02), finite(-0.02, 0.02))
def test_swing_reference_and_p_increment_are_the_functions_composed_bit_for_bit(c, u, px, py):
    end, phi1 = c["phi_AEP"], c["a1"] * c["phi_AEP"]
    args = ((px, py), c["r_LO"], c["v_LO"], c["r_AEP"], end, c["a1"], c["h_tc"])
    for phi in (u * end, 0.0, phi1, end, math.nextafter(phi1, 0.0), math.nextafter(end, 0.0)):
        assert swing(c, phi, (px, py)) == swing_by_the_functions(phi, c["omega"], *args), phi
        for phi_b in (phi + 1e-3, phi1, end, 2.0 * end):
            got = T.swing_p_increment(phi, phi_b, c["omega"], phi1, c["v_LO"])
            g = (T.fade_integral(phi_b, phi1) - T.fade_integral(phi, phi1)) / c["omega"]
            assert got == ((c["v_LO"][0] * g, c["v_LO"][1] * g) if phi_b > phi else (0.0, 0.0))


@examples(150)
@given(stance_case())
def test_stance_boundary_conditions_C22(c):
    pl = plan(c)
    ph_st = TWO_PI - c["phi_AEP"]
    assert pl.ph_st == ph_st and 0.0 < pl.ph_m < pl.ph_d <= pl.ph_n <= ph_st
    r, v = pl.reference(c["ph0"], c["omega"])
    assert r == pytest.approx(c["r_TD"], abs=1e-15)            # r_st(0) = r_TD
    if c["ph0"] == 0.0:
        assert v == (0.0, 0.0)                                  # v_st(0) = v_TD = 0
    r, v = pl.reference(ph_st, c["omega"])
    assert r[1] == pytest.approx(c["H"], abs=1e-12)             # r_PEP,y = H
    # r_PEP,x = r_TD,x - L_str within a_td L_str / 2 (the reading b_x = L_str / phi_st, C.29)
    X = T.nu_x_integral(ph_st, pl.b_x, pl.ph_td) - T.nu_x_integral(c["ph0"], pl.b_x, pl.ph_td)
    assert r[0] == pytest.approx(c["r_TD"][0] + X, abs=1e-15)
    if c["ph0"] == 0.0:
        assert r[0] == pytest.approx(c["r_TD"][0] - c["L_str"] * (1.0 - c["a_td"] / 2.0), abs=1e-15)
    assert v == (0.0, 0.0)                                      # frozen at 2 pi
    # just before the end: v_PEP,x of C.23 (eq. 4.11), and v_y decayed to kappa b_y omega
    r, v = pl.reference(ph_st * (1.0 - 1e-12), c["omega"])
    v_pep = -c["L_str"] * (1.0 - c["beta"]) / (c["beta"] * c["T_sw"])
    if pl.ph_td < ph_st * (1.0 - 1e-12):
        assert v[0] == pytest.approx(v_pep, rel=1e-9)
    assert v[1] == pytest.approx(c["kappa"] * pl.b_y * c["omega"], rel=1e-6, abs=1e-15)


@examples(150)
@given(stance_case(), finite(0.0, 1.0))
def test_stance_speed_is_the_derivative_of_the_position(c, u):
    pl = plan(c)
    d = 1e-6 * pl.ph_st
    ph = c["ph0"] + d + u * (pl.ph_st - c["ph0"] - 2 * d)
    if any(abs(ph - k) < 2 * d for k in (pl.ph_td, pl.ph_m, pl.ph_d)):    # the corners of C.29/C.33
        return
    (rp, _), (rm, _) = pl.reference(ph + d, c["omega"]), pl.reference(ph - d, c["omega"])
    _, v = pl.reference(ph, c["omega"])
    dt = 2 * d / c["omega"]
    for j in range(2):
        assert abs((rp[j] - rm[j]) / dt - v[j]) <= 1e-5 * (1.0 + abs(v[j])), j


# ------------------------------------------------------------------ FMU state round trip


@examples(250)     # issue 15: "a few hundred random cases in CI"
@given(beta=finite(0.7, 0.8), n_transitions=st.integers(1, 4), extra=st.integers(0, 500),
       omega_mod=finite(-4.0, 6.0), chi_mod=finite(-6.0, 20.0), mod_at=finite(0.0, 1.0),
       n_after=st.integers(1, 40))
def test_fmu_state_round_trip_at_random_moments(fmu_dir, model_description, beta, n_transitions, extra,
                                                 omega_mod, chi_mod, mod_at, n_after):
    from fmu_support import SEED, Instance, drive, theta_at, thetas

    params = {**SEED, "beta": beta}
    made = []
    try:
        a = Instance(fmu_dir, model_description, "A", params=params, inputs=thetas(theta_at((0.03, 0.155))))
        made.append(a)
        # real transitions first, omega_mod/chi_mod set on the way, then a random extra time
        k, seen, stance, mods_set = 0, 0, a.stance(), False
        while seen < n_transitions and k < 4000:
            if not mods_set and (seen >= mod_at * n_transitions):
                a.set(omega_mod=omega_mod, chi_mod=chi_mod)
                mods_set = True
            drive(a, k)
            k += 1
            if a.stance() != stance:
                seen, stance = seen + 1, a.stance()
        assert seen == n_transitions, (seen, k)
        if not mods_set:
            a.set(omega_mod=omega_mod, chi_mod=chi_mod)
        for _ in range(extra):
            drive(a, k)
            k += 1
        t0, k0 = a.t, k
        state = a.fmu.getFMUstate()
        data = a.fmu.serializeFMUstate(state)
        before = a.outputs()
        after = [drive(a, k0 + i) for i in range(n_after)]

        # the same instance, from the state and from its bytes
        a.fmu.setFMUstate(state)
        a.t = t0
        assert a.outputs() == before
        assert [drive(a, k0 + i) for i in range(n_after)] == after
        s2 = a.fmu.deSerializeFMUstate(data)
        a.fmu.setFMUstate(s2)
        a.fmu.freeFMUstate(s2)
        a.t = t0
        assert a.outputs() == before
        assert [drive(a, k0 + i) for i in range(n_after)] == after
        a.fmu.freeFMUstate(state)

        # a fresh instance with other parameters and inputs takes the bytes
        b = Instance(fmu_dir, model_description, "B", params={**SEED, "beta": 0.76, "T_sw": 0.3},
                     inputs=thetas(theta_at((0.0, 0.15))))
        made.append(b)
        s3 = b.fmu.deSerializeFMUstate(data)
        b.fmu.setFMUstate(s3)
        b.fmu.freeFMUstate(s3)
        b.t = t0
        assert b.get("beta", "omega_mod", "chi_mod") == [beta, omega_mod, chi_mod]
        assert b.outputs() == before
        assert [drive(b, k0 + i) for i in range(n_after)] == after
        assert not a.errors() and not b.errors()
    finally:
        for inst in made:
            inst.close()


# ------------------------------------------------------------------ plant mappings

@examples(60)
@given(st.lists(st.tuples(finite(-3.0, 3.0), finite(0.3, 3.1), finite(0.3, 3.1), finite(-9.0, 9.0),
                          finite(-9.0, 9.0), finite(-9.0, 9.0)), min_size=1, max_size=6),
       st.sampled_from(["flat", "nested", "single"]))
def test_plant_mappings_array_forms_are_the_tuple_forms(rows, shape):
    """cosim.plant.bullet_plant's joint/torque mappings on an array of shape (..., 3) (a single leg,
    several legs, legs by robot) give, row by row, the tuple form's values."""
    import numpy as np

    from cosim.plant.bullet_plant import controller_to_joint, joint_to_controller, torque_to_joint

    data = np.array(rows, dtype=float)
    if shape == "single":
        data = data[0]
    elif shape == "nested":
        data = np.stack([data, data[::-1]])
    th, dth = data[..., :3], data[..., 3:]
    flat_th, flat_dth = th.reshape(-1, 3), dth.reshape(-1, 3)
    q = controller_to_joint(th)
    assert isinstance(q, np.ndarray) and q.shape == th.shape
    assert np.array_equal(q.reshape(-1, 3), [controller_to_joint(tuple(r)) for r in flat_th])
    dq = dth * np.array([1.0, 1.0, -1.0])
    for q_in, dq_in in ((q, dq), (q.tolist(), dq), (q, dq.tolist())):     # either one an array
        th2, dth2 = joint_to_controller(q_in, dq_in)
        assert isinstance(th2, np.ndarray) and th2.shape == th.shape and th2.dtype == float
        pairs = [joint_to_controller(tuple(a), tuple(b)) for a, b in zip(q.reshape(-1, 3), dq.reshape(-1, 3))]
        assert np.array_equal(th2.reshape(-1, 3), [p[0] for p in pairs])
        assert np.array_equal(dth2.reshape(-1, 3), [p[1] for p in pairs])
        assert np.allclose(th2, th, rtol=0, atol=1e-14) and np.array_equal(dth2, dth)
        assert dth2.dtype == float
    # integer arrays come back as float arrays
    th_i, dth_i = joint_to_controller(np.zeros(th.shape, int), np.ones(th.shape, int))
    assert th_i.dtype == float and dth_i.dtype == float
    tq = torque_to_joint(dth)
    assert isinstance(tq, np.ndarray) and tq.shape == dth.shape
    assert np.array_equal(tq.reshape(-1, 3), [torque_to_joint(tuple(r)) for r in flat_dth])


# ------------------------------------------------------------------ force sensor (cosim/plant/sensor.py)

@pytest.mark.parametrize("name", ["filter_tau", "release_floor"])
@pytest.mark.parametrize("bad", [True, -1e-9, math.inf, math.nan, "0.1"])
def test_sensor_parameter_out_of_range_is_refused_naming_it(name, bad):
    from cosim.plant.sensor import ForceSensor, SensorParams

    with pytest.raises(ValueError, match=rf"sensor parameter {name} = .* must be a finite number >= 0"):
        SensorParams(**{name: bad})
    with pytest.raises(ValueError, match=rf"sensor parameter {name} = "):
        ForceSensor(**{name: bad})


@pytest.mark.parametrize("dt", [0.0, -1e-3, math.inf, math.nan])
def test_sensor_step_must_be_positive(dt):
    from cosim.plant.sensor import ForceSensor

    with pytest.raises(ValueError, match=r"sensor step dt = .* must be a finite number > 0"):
        ForceSensor(dt=dt)


def test_sensor_default_step_is_the_default_communication_step():
    from cosim.plant.sensor import ForceSensor
    from cosim.scenario.model import Scenario

    assert ForceSensor().dt == Scenario.load(None, []).sim.comm_step


@examples(100)
@given(finite(0.0, 5.0))
def test_sensor_releases_strictly_below_the_floor(floor):
    """Without contact, f_n at or above release_floor is kept (unfiltered here), below it 0."""
    from cosim.plant.sensor import ForceSensor

    def first(x):
        return ForceSensor(filter_tau=0.0, release_floor=floor, dt=1e-3).update(x, False)

    assert first(floor) == floor
    assert first(floor * 2 + 1.0) == floor * 2 + 1.0
    if floor > 0.0:
        assert first(math.nextafter(floor, 0.0)) == 0.0

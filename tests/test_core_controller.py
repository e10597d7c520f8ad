"""The leg controller core (fmu_src/lc_core), equation by equation, without FMI: the controller as a whole:
parameters, inputs, steps, its state, its events and warnings.

References: the seed (Section 4.4, Appendix C) and the readings in docs/controller.md; the
parameter set is core_support.SEED (the seed's own trajectory values), not the FMU's defaults.
"""

import json
import math
import re

import pytest
from core_support import PHI_AEP, SEED, TWO_PI, W_HAT, L, P, lift_off, make_leg, run_until, theta_at

from lc_core import DEFAULTS, InputError, LegController, ParameterError, StepError
from lc_core import kinematics as K
from lc_core import params as PR
from lc_core import trajectory as T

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


@pytest.mark.parametrize("phi_start, steps", [(PHI_AEP + 0.4, 0), (PHI_AEP + 0.4, 120), (PHI_AEP, 60)])
def test_a_stance_state_without_a_plan_restores_the_starts_plan(phi_start, steps):
    """A stance state whose plan is None (a state written without one) restores with the
    plan of the start from the parameters: from start_foot() at phi~_0 = phi - phi_AEP, the
    current phase's, and the references it gives there."""
    lc = LegController({**SEED, "stance_start": True, "phi_start": phi_start})
    lc.set_inputs(f_n=20.0, theta=theta_at((0.0, 0.16), lc.l))
    lc.reset(0.0)
    for _ in range(steps):
        lc.step(lc.t, 1e-3)
    assert lc.stance
    s = json.loads(json.dumps(lc.to_state()))
    s["plan"] = None
    other = LegController(s["params"])
    other.from_state(s)
    assert other.plan.to_dict() == {"r_TD": list(other.start_foot()), "ph0": lc.phi - PHI_AEP}
    expected = T.StancePlan(other.start_foot(), lc.phi - PHI_AEP, PHI_AEP, SEED["L_str"], SEED["H"], SEED["a_td"],
                            SEED["a_m"], SEED["a_d"], SEED["kappa"]).reference(lc.phi - PHI_AEP, W_HAT)
    assert (other.r_ref, other.v_ref) == expected
    assert (other.theta_ref, other.dtheta_ref) == other.leg.inverse(*expected)
    if steps == 0:        # at the start the plan is the start's: the same references
        assert (other.r_ref, other.v_ref, other.theta_ref, other.dtheta_ref) == (
            lc.r_ref, lc.v_ref, lc.theta_ref, lc.dtheta_ref)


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
    """Before reset() the references are already those of the start (the construction computes
    reset()'s start, out of reach here: the toe clearance lifts the target inside the annulus),
    and nothing is reported; reset() at a swing start whose target is out of reach reports it,
    whatever the construction computed."""
    lc = LegController({**SEED, "stance_start": False, "phi_start": phi_start, "h_tc": 0.15})
    assert lc.events == [] and lc.clamped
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


def test_swing_start_is_at_rest_at_the_PEP_wherever_the_foot_is_measured():
    """A swing start at phi = 0 is at the PEP (-L_str/2, H) with zero speed, not at the
    measured foot."""
    lc = LegController({**SEED, "stance_start": False, "phi_start": 0.0})
    lc.set_inputs(f_n=0.0, theta=theta_at((-0.02, 0.158), lc.l), dtheta=(0.3, -0.2, 0.1))
    lc.reset(0.0)
    assert lc.r_LO == (-SEED["L_str"] / 2.0, SEED["H"]) == lc.start_foot()
    assert lc.v_LO == (0.0, 0.0) and lc.v_ref == (0.0, 0.0)
    assert lc.r_ref == lc.r_LO


START_INPUTS = [  # (f_n, foot measured at, dtheta, chi_mod)
    (0.0, (-0.03, 0.16), (0.0, 0.0, 0.0), 0.0),
    (30.0, (-0.02, 0.158), (0.3, -0.2, 0.1), 2.0),
    (5.0, (0.045, 0.13), (-1.0, 0.5, 0.7), -3.0),
]


@pytest.mark.parametrize("stance, phi_start", [(True, PHI_AEP), (True, PHI_AEP + 0.03), (True, PHI_AEP + 1.0),
                                               (True, TWO_PI), (False, 0.0), (False, 0.6)])
def test_the_start_depends_on_the_parameters_only(stance, phi_start):
    """reset() starts on the nominal trajectory at phi_start, from the parameters alone
    (start_foot(), trajectory.start_point): in stance the plan from the point of the nominal
    stance line (x = L_str/2 - L_str (phi_start - phi_AEP) / (2 pi - phi_AEP), y = H), in
    swing from the PEP at rest.  Whatever the inputs (load, joint states, chi_mod) the state,
    the phase and the references are the same; only the PD torques see the joint states."""
    p = {**SEED, "stance_start": stance, "phi_start": phi_start}
    starts = []
    for f_n, r, dth, chi in START_INPUTS:
        lc = LegController(p)
        lc.set_inputs(f_n=f_n, theta=theta_at(r, lc.l), dtheta=dth, chi_mod=chi)
        lc.reset(0.0)
        state = lc.to_state()
        del state["inputs"]
        starts.append((state, lc.r_ref, lc.v_ref, lc.theta_ref, lc.dtheta_ref, lc.get_action()))
    assert all(s[:5] == starts[0][:5] for s in starts)
    assert len({s[5] for s in starts}) == len(starts)            # the torques do see them
    L_str, H = SEED["L_str"], SEED["H"]
    r0 = lc.start_foot()
    assert r0 == T.start_point(stance, phi_start, SEED["beta"], L_str, H)
    if stance:
        assert lc.plan.r_TD == r0 and lc.plan.ph0 == phi_start - PHI_AEP and lc.r_ref == r0
        assert r0 == pytest.approx((L_str / 2.0 - L_str * (phi_start - PHI_AEP) / (TWO_PI - PHI_AEP), H),
                                   abs=1e-17)
        assert lc.v_ref[1] == 0.0 and lc.plan.b_y == 0.0            # on the line y = H already
    else:
        assert r0 == (-L_str / 2.0, H) and lc.r_LO == r0 and lc.v_LO == (0.0, 0.0)
    assert not lc.clamped and lc.events == []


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


@pytest.mark.parametrize("stance, phi_start", [(True, PHI_AEP + 1.0), (True, TWO_PI), (False, 0.6)])
def test_references_before_reset_are_those_of_reset(stance, phi_start):
    """A new controller already has references (an FMU's outputs before initialization): the
    ones reset() gives, in stance planned from phi~ = phi - phi_AEP, whatever inputs are set
    in between."""
    lc = LegController({**SEED, "stance_start": stance, "phi_start": phi_start})
    before = (lc.r_ref, lc.v_ref, lc.theta_ref, lc.dtheta_ref)
    if stance:
        assert lc.plan.ph0 == phi_start - PHI_AEP
    lc.set_inputs(f_n=12.0, theta=theta_at((0.01, 0.15), lc.l), dtheta=(0.2, 0.1, -0.1))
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
    stance start has its plan from its start point (the parameters'), unclamped."""
    lc = LegController({**SEED, "phi_start": PHI_AEP + 1.0})
    s = lc.to_state()
    assert s == {"params": {**DEFAULTS, **SEED, "phi_start": PHI_AEP + 1.0}, "t": 0.0, "stance": True,
                 "phi": PHI_AEP + 1.0, "p_sw": [0.0, 0.0], "r_LO": [0.0, 0.0], "v_LO": [0.0, 0.0],
                 "omega_sw": W_HAT, "plan": {"r_TD": list(lc.start_foot()), "ph0": 1.0},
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

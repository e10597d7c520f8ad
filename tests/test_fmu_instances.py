"""The LegController FMU (FMI 2.0 co-simulation, pythonfmu) through fmpy: instances (independence,
logging, outputs, feedthrough, FMU state).

The FMU is built once per session (conftest.py); the instances (fmu_support.Instance, made by
the fixture `new` of conftest.py) use the fixed parameter set fmu_support.SEED.
"""

import pytest
from fmpy.fmi1 import FMICallException
from fmu_support import ERROR, OK, SEED, drive, phi_AEP, theta_at, thetas

from lc_core import LegController

# ------------------------------------------------------------------ instances

FOUR = {
    "LF": dict(SEED),
    "RF": {**SEED, "beta": 0.7, "T_sw": 0.3, "stance_start": False, "phi_start": 1.0},
    "LH": {**SEED, "L_str": 0.05, "dy_AEP": 0.008, "phi_start": phi_AEP(0.75) + 0.5, "Kp[2]": 4.0},
    "RH": {**SEED, "H": 0.15, "chi_hat": 8.0, "phi_start": 4.0, "Kd[1]": 0.05},
}
FOUR_THETA = {"LF": (0.03, 0.155), "RF": (-0.02, 0.158), "LH": (0.018, 0.15), "RH": (0.005, 0.148)}


def test_four_instances_stay_independent(new):
    n = 1500
    insts = {name: new(name, params=p, inputs=thetas(theta_at(FOUR_THETA[name])))
             for name, p in FOUR.items()}
    together = {name: [] for name in FOUR}
    for k in range(n):
        for name, inst in insts.items():
            together[name].append(drive(inst, k))
    for name, p in FOUR.items():
        alone = new(name + "_alone", params=p, inputs=thetas(theta_at(FOUR_THETA[name])))
        trace = [drive(alone, k) for k in range(n)]
        assert trace == together[name], name          # bit-identical
        flips = sum(1 for a, b in zip(trace, trace[1:]) if a[-1] != b[-1])
        assert flips >= 3, name                       # the legs really cycle
    finals = {name: tr[-1] for name, tr in together.items()}
    assert len(set(finals.values())) == 4


def test_log_messages_go_to_their_own_instance(new):
    a = new("LF", params={**SEED, "phi_start": phi_AEP(0.75)}, inputs=thetas(theta_at((0.03, 0.155))))
    b = new("RF", params={**SEED, "phi_start": phi_AEP(0.75)}, inputs=thetas(theta_at((0.03, 0.155))))
    with pytest.raises(FMICallException) as e:
        a.set(f_n=float("nan"))
    assert e.value.status == ERROR
    with pytest.raises(FMICallException) as e:
        b.set(**{"theta[1]": float("inf")})
    assert e.value.status == ERROR
    assert a.errors() == ["setReal: input f_n = nan is not finite; the previous value is kept"]
    assert b.errors() == ["setReal: input theta[1] = inf is not finite; the previous value is kept"]
    for inst in (a, b):
        with pytest.raises(FMICallException) as e:
            inst.step()
        assert e.value.status == ERROR                # the error state
    assert len(a.errors()) == 2 and "f_n" in a.errors()[1] and "theta" not in a.errors()[1]
    assert len(b.errors()) == 2 and "theta[1]" in b.errors()[1] and "f_n" not in b.errors()[1]


def test_warnings_and_errors_are_logged_with_logging_off(new):
    on = new("on", params=SEED, inputs=thetas(theta_at((0.03, 0.155))))
    off = new("off", params=SEED, inputs=thetas(theta_at((0.03, 0.155))), logging_on=False)
    traces = {inst.name: [drive(inst, k) for k in range(400)] for inst in (on, off)}
    assert traces["on"] == traces["off"]
    assert any(s == OK and c == "logEvents" for s, c, _ in on.messages)     # the events...
    assert off.messages == []                                                # ...only with loggingOn
    with pytest.raises(FMICallException) as e:
        off.set(f_n=float("nan"))
    assert e.value.status == ERROR
    assert off.messages == [(ERROR, "logStatusError",
                             "setReal: input f_n = nan is not finite; the previous value is kept")]


def test_documented_readings_are_logged_events_with_status_ok(new):
    """The C.28 fallback and a target out of reach are documented readings of the seed, not
    faults: they are logged under logReadings with fmi2OK (a strict importer, which stops at
    any status but OK, walks on)."""
    behind = thetas(theta_at((-0.015, 0.15)))           # a foot behind the hip: C.28 has no solution

    def exit_readings(name, **values):
        inst = new(name, init=False)
        inst.fmu.setupExperiment(startTime=0.0)
        inst.fmu.enterInitializationMode()
        inst.set(**values)
        n0 = len(inst.messages)
        assert inst.fmu.exitInitializationMode() == OK
        assert not [m for m in inst.messages[n0:] if m[0] != OK]
        inst.initialized = True
        assert inst.step() == OK
        return [m for s, c, m in inst.messages[n0:] if s == OK and c == "logReadings"]

    # a start at a touchdown (phi_start = phi_AEP) plans from its start point (L_str/2, H), not
    # from the measured foot: no C.28 reading, wherever the foot is measured
    assert exit_readings("LF", **SEED, phi_start=phi_AEP(0.75), f_n=20.0, **behind) == []
    # a start whose target is out of reach (a swing start whose toe clearance lifts the target
    # inside the annulus): the reading at exitInitializationMode
    readings = exit_readings("LH", **{**SEED, "h_tc": 0.15}, stance_start=False, phi_start=0.9, f_n=0.0)
    assert len(readings) == 1 and "out of the leg's reach" in readings[0], readings
    # a touchdown there during a doStep: the reading at that doStep, status OK
    inst = new("RF", params={**SEED, "stance_start": False, "phi_start": 1.0}, inputs=dict(behind, f_n=0.0))
    assert inst.step() == OK and not inst.stance()
    inst.set(f_n=20.0)
    n0 = len(inst.messages)
    assert inst.step() == OK and inst.stance()
    assert [(s, c) for s, c, m in inst.messages[n0:] if "C.28" in m] == [(OK, "logReadings")]
    assert inst.step() == OK
    assert not inst.in_error_state()
    # with logging off the readings are not sent at all (they are debug messages)
    off = new("off", params={**SEED, "stance_start": False, "phi_start": 1.0}, inputs=dict(behind, f_n=0.0),
              logging_on=False)
    off.step()
    off.set(f_n=20.0)
    assert off.step() == OK and off.messages == []


def test_outputs_valid_right_after_exit_initialization(new):
    """The outputs after exitInitializationMode are the start's, from the parameters only: at
    a touchdown start the stance's start point (L_str/2, H) at rest, in swing at phi = 0 the
    PEP (-L_str/2, H) at rest, wherever the foot is measured (only tau sees the joint states)."""
    beta = 0.7
    start = (SEED["L_str"] / 2.0, SEED["H"])
    th = theta_at(start)
    for name, r in (("LF", start), ("LH", (0.024, 0.152))):     # the foot measured there, elsewhere
        inst = new(name, params={**SEED, "beta": beta, "phi_start": phi_AEP(beta)},
                   inputs=dict(thetas(theta_at(r)), f_n=30.0))
        rx, ry, vx, vy, phi = inst.get("r_ref[1]", "r_ref[2]", "v_ref[1]", "v_ref[2]", "phi")
        assert (rx, ry) == pytest.approx(start, abs=1e-15)
        assert (vx, vy) == (0.0, 0.0)
        assert phi == phi_AEP(beta) and inst.stance()
        assert inst.get("theta_ref[1]", "theta_ref[2]", "theta_ref[3]") == pytest.approx(th, abs=1e-12)
        tau = inst.get("tau[1]", "tau[2]", "tau[3]")
        if r == start:
            assert tau == pytest.approx((0.0, 0.0, 0.0), abs=1e-10)
        else:
            assert max(abs(x) for x in tau) > 0.01
    # swing start at phi = 0: the PEP is r_LO, at rest, not the measured foot
    th = theta_at((-0.025, 0.159))
    inst = new("RF", params={**SEED, "stance_start": False, "phi_start": 0.0},
               inputs=dict(thetas(th, (0.1, -0.2, 0.3)), f_n=0.0))
    assert inst.get("r_ref[1]", "r_ref[2]") == [-SEED["L_str"] / 2.0, SEED["H"]]
    assert inst.get("v_ref[1]", "v_ref[2]") == [0.0, 0.0]
    # swing start mid-swing: all outputs equal the core's after reset()
    inst = new("RH", params={**SEED, "stance_start": False, "phi_start": 0.2},
               inputs=dict(thetas(th, (0.1, -0.2, 0.3)), f_n=0.0))
    core = LegController({**SEED, "stance_start": False, "phi_start": 0.2})
    core.set_inputs(f_n=0.0, theta=th, dtheta=(0.1, -0.2, 0.3))
    core.reset(0.0)
    assert inst.outputs() == (*core.get_action(), core.phi, *core.r_ref, *core.v_ref, *core.theta_ref,
                              *core.dtheta_ref, core.stance)
    assert inst.get("phi") == [0.2] and not inst.stance()


def test_tau_is_direct_feedthrough(new):
    params = {**SEED, "Kp[1]": 6.0, "Kp[2]": 4.0, "Kp[3]": 2.0, "Kd[1]": 0.08, "Kd[2]": 0.05, "Kd[3]": 0.03}
    th0 = theta_at((0.03, 0.155))
    inst = new(params=dict(params, phi_start=phi_AEP(0.75)), inputs=dict(thetas(th0), f_n=20.0))
    core = LegController(dict(params, phi_start=phi_AEP(0.75)))
    core.set_inputs(f_n=20.0, theta=th0, dtheta=(0.0, 0.0, 0.0))
    core.reset(0.0)
    for k in range(40):
        inst.step(1e-3)
        core.step(k * 1e-3, 1e-3)
    before = inst.get("tau[1]", "tau[2]", "tau[3]")
    th = (th0[0] + 0.05, th0[1] - 0.08, th0[2] + 0.03)
    dth = (0.4, -0.3, 0.9)
    inst.set(**thetas(th, dth))                     # no doStep
    core.set_inputs(theta=th, dtheta=dth)
    tau = inst.get("tau[1]", "tau[2]", "tau[3]")
    assert tuple(tau) == core.get_action()
    theta_ref = inst.get("theta_ref[1]", "theta_ref[2]", "theta_ref[3]")
    dtheta_ref = inst.get("dtheta_ref[1]", "dtheta_ref[2]", "dtheta_ref[3]")
    expect = [kp * (tr - t) + kd * (dr - d) for kp, kd, tr, t, dr, d in
              zip((6.0, 4.0, 2.0), (0.08, 0.05, 0.03), theta_ref, th, dtheta_ref, dth)]
    assert tau == pytest.approx(expect, abs=1e-14)
    assert max(abs(a - b) for a, b in zip(tau, before)) > 0.1


def test_get_set_fmu_state_round_trip(new):
    inst = new(params=FOUR["LH"], inputs=thetas(theta_at(FOUR_THETA["LH"])))
    for k in range(300):
        drive(inst, k)
    t0 = inst.t
    state = inst.fmu.getFMUstate()
    first = [drive(inst, 300 + k) for k in range(700)]
    assert sum(1 for a, b in zip(first, first[1:]) if a[-1] != b[-1]) >= 1
    inst.fmu.setFMUstate(state)
    inst.t = t0
    again = [drive(inst, 300 + k) for k in range(700)]
    assert again == first                        # bit-identical
    # the same state can be set more than once
    inst.fmu.setFMUstate(state)
    inst.t = t0
    assert [drive(inst, 300 + k) for k in range(50)] == first[:50]
    inst.fmu.freeFMUstate(state)


def test_serialize_fmu_state_into_a_second_instance(new):
    inst = new(params=FOUR["RF"], inputs=thetas(theta_at(FOUR_THETA["RF"])))
    for k in range(420):
        drive(inst, k)
    t0 = inst.t
    state = inst.fmu.getFMUstate()
    data = inst.fmu.serializeFMUstate(state)
    assert isinstance(data, bytes) and len(data) > 100
    assert inst.fmu.serializeFMUstate(state) == data
    inst.fmu.freeFMUstate(state)
    first = [drive(inst, 420 + k) for k in range(600)]
    # a second instance, initialised with other parameters, takes the deserialised state
    other = new("RH", params=FOUR["RH"], inputs=thetas(theta_at(FOUR_THETA["RH"])))
    for k in range(10):
        drive(other, k)
    s2 = other.fmu.deSerializeFMUstate(data)
    other.fmu.setFMUstate(s2)
    other.fmu.freeFMUstate(s2)
    other.t = t0
    assert other.get("beta", "T_sw") == [0.7, 0.3]
    assert [drive(other, 420 + k) for k in range(600)] == first
    # and the first instance, deserialised into itself
    s3 = inst.fmu.deSerializeFMUstate(data)
    inst.fmu.setFMUstate(s3)
    inst.fmu.freeFMUstate(s3)
    inst.t = t0
    assert [drive(inst, 420 + k) for k in range(100)] == first[:100]

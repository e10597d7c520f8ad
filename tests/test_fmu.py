"""The LegController FMU (FMI 2.0 co-simulation, pythonfmu) through fmpy.

The FMU is built once per session (conftest.py).  Each instance gets its own logger
callback that collects (status, category, message); the bad-input cases check the
status of the table "FMI statuses" in docs/fmu-in-other-tools.md (the linux64 loader,
fmu_src/loader/lc_loader.c, in front of pythonfmu's binary) and the message.  Any call
that returns fmi2Error puts the instance in the FMI error state, which only fmi2Reset or
fmi2SetFMUstate leave; the teardown (Instance.close) resets such an instance instead of
terminating it.  The out-of-order and invalid-parameter cases run in a subprocess, so
that the test process survives whatever they do.

The instances use a fixed parameter set (SEED, as in tests/test_core.py) wherever a test
depends on parameter values, not the FMU's defaults, which are tuned for the robot and
may change.
"""

import ctypes
import json
import math
import subprocess
import sys
import textwrap
from pathlib import Path

import fmpy
import fmpy.validation
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    calloc,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2True,
    free,
)

from lc_core import LegController
from lc_core import kinematics as K

OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4
# The parameter set of tests/test_core.py (the seed's own trajectory values): beta = 0.75,
# T_sw = 0.25 s, L_str = 0.06 m, H = 0.16 m, dy_AEP = 5 mm, h_tc = 2 cm, l = (70, 80, 50) mm.
SEED = {"beta": 0.75, "T_sw": 0.25, "L_str": 0.06, "H": 0.16, "dy_AEP": 0.005, "h_tc": 0.02,
        "a1": 0.25, "a_td": 0.1, "a_m": 0.2, "a_d": 0.7, "kappa": 0.01, "chi_hat": 10.0,
        "l[1]": 0.07, "l[2]": 0.08, "l[3]": 0.05, "Kp[1]": 6.0, "Kp[2]": 6.0, "Kp[3]": 6.0,
        "Kd[1]": 0.08, "Kd[2]": 0.08, "Kd[3]": 0.08}
TWO_PI = 2.0 * math.pi
L = (0.07, 0.08, 0.05)
from lc_core.interface import REAL_OUTPUTS as OUT_REAL  # noqa: E402


def phi_AEP(beta):
    return TWO_PI * (1.0 - beta)


def theta_at(r):
    return K.inverse(r, (0.0, 0.0), *L)[0]


class Instance:
    """One FMU instance with a message-collecting logger."""

    def __init__(self, unzipdir, md, name="LF", params=None, inputs=None, init=True, start_time=0.0,
                 logging_on=True):
        self.md = md
        self.name = name
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.type = {v.name: v.type for v in md.modelVariables}
        self.messages = []

        def logger(component, instance, status, category, message):
            self.messages.append((status, category.decode() if category else None,
                                  message.decode() if message else ""))

        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(logger)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        # No fmpy.logging.addLoggerProxy here: its native proxy keeps ONE global target,
        # so with several instances every message would go to the last one registered.
        # pythonfmu passes each message as a plain string, so nothing needs formatting.
        self._logger = logger
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate(callbacks=cb, loggingOn=logging_on)
        self.t = start_time
        self.initialized = False     # exitInitializationMode done (and no fmi2Reset since)
        self.recovered_at = 0        # len(messages) at the last fmi2Reset / restore()
        if init:
            self.initialize(params, inputs, start_time)

    def initialize(self, params=None, inputs=None, start_time=0.0):
        self.fmu.setupExperiment(startTime=start_time)
        self.fmu.enterInitializationMode()
        self.set(**(params or {}))
        self.set(**(inputs or {}))
        self.fmu.exitInitializationMode()
        self.t = start_time
        self.initialized = True

    def reset(self):
        """fmi2Reset (fmpy raises unless it succeeds): back to Instantiated, with the start
        values; it leaves the error state."""
        self.fmu.reset()
        self.initialized = False
        self.recovered_at = len(self.messages)

    def restore(self, state, t):
        """fmi2SetFMUstate with a state taken (at time t) before any error: leaves the error state."""
        self.fmu.setFMUstate(state)
        self.t = t
        self.recovered_at = len(self.messages)

    def in_error_state(self):
        """Every fmi2Error is logged (category logStatusError) and puts the instance in the
        error state (docs/fmu-in-other-tools.md, "FMI statuses"): so the instance is in it iff an
        error was logged since it was created, reset or restored."""
        return any(s >= ERROR for s, _, _ in self.messages[self.recovered_at:])

    def set(self, **values):
        reals = [(self.vr[n], float(v)) for n, v in values.items() if self.type[n] == "Real"]
        bools = [(self.vr[n], bool(v)) for n, v in values.items() if self.type[n] == "Boolean"]
        if reals:
            self.fmu.setReal([r for r, _ in reals], [v for _, v in reals])
        if bools:
            self.fmu.setBoolean([r for r, _ in bools], [v for _, v in bools])

    def get(self, *names):
        return self.fmu.getReal([self.vr[n] for n in names])

    def stance(self):
        return self.fmu.getBoolean([self.vr["stance"]])[0]

    def outputs(self):
        return tuple(self.get(*OUT_REAL)) + (self.stance(),)

    def step(self, h=1e-3):
        """fmi2DoStep (fmpy raises above fmi2Warning); returns fmi2OK or fmi2Warning, which
        must be fmi2Warning exactly when the step logged a warning."""
        n0 = len(self.messages)
        status = self.fmu.fmi2DoStep(self.fmu.component, self.t, h, fmi2True)
        warned = any(s == WARNING for s, _, _ in self.messages[n0:])
        assert status == (WARNING if warned else OK), (status, self.messages[n0:])
        self.t += h
        return status

    def errors(self):
        return [m for s, _, m in self.messages if s >= ERROR]

    def close(self):
        assert not [m for m in self.messages if m[0] == FATAL], self.messages   # no instance call is fatal
        if self.in_error_state():
            # FMI 2.0 (2.1.3) allows neither fmi2Terminate nor the other lifecycle calls in
            # the error state (the loader returns fmi2Error for them); fmi2Reset is allowed
            # and must succeed (fmpy raises otherwise); fmi2Terminate is then out of order.
            self.reset()
        if self.initialized:
            self.fmu.terminate()
        self.fmu.freeInstance()


def thetas(th, dth=(0.0, 0.0, 0.0)):
    return {"theta[1]": th[0], "theta[2]": th[1], "theta[3]": th[2],
            "dtheta[1]": dth[0], "dtheta[2]": dth[1], "dtheta[3]": dth[2]}


def drive(inst, k):
    """One round of a deterministic closed-loop-like driver: load from the phase, joint
    state = references (from the outputs) plus a small k-dependent error."""
    out = inst.get("phi", "theta_ref[1]", "theta_ref[2]", "theta_ref[3]",
                   "dtheta_ref[1]", "dtheta_ref[2]", "dtheta_ref[3]")
    phi, th, dth = out[0], out[1:4], out[4:7]
    if inst.stance():
        f_n = 25.0 if phi < 5.6 else 2.0
    else:
        f_n = 18.0 if phi > 1.2 else 0.0
    e = [0.002 * math.sin(0.013 * k + j) for j in range(3)]
    inst.set(f_n=f_n, **thetas([a + b for a, b in zip(th, e)], [a - 5 * b for a, b in zip(dth, e)]))
    inst.step(1e-3)
    return inst.outputs()


@pytest.fixture
def new(fmu_dir, model_description):
    """Factory of FMU instances, all freed at the end of the test."""
    made = []

    def make(name="LF", **kwargs):
        inst = Instance(fmu_dir, model_description, name, **kwargs)
        made.append(inst)
        return inst

    yield make
    failures = []
    for inst in made:            # free every instance, even when closing one fails
        try:
            inst.close()
        except Exception as e:   # noqa: BLE001  (re-raised below, after the others are freed)
            failures.append(e)
    if failures:
        raise failures[0]


# ------------------------------------------------------------------ the FMU file

def test_validate_fmu_reports_no_problem(fmu_path):
    assert fmpy.validation.validate_fmu(str(fmu_path)) == []


def test_model_description_units_and_descriptions(model_description):
    md = model_description
    units = {u.name for u in md.unitDefinitions}
    assert {"m", "s", "rad", "N", "N.m", "m/s", "rad/s", "N.m/rad", "N.m.s/rad", "1"} <= units
    reals = [v for v in md.modelVariables if v.type == "Real"]
    assert len(reals) == 22 + 9 + 14
    for v in md.modelVariables:
        assert v.description and len(v.description) > 10, v.name
        if v.type == "Real":
            assert v.unit, v.name
            assert v.unit in units, (v.name, v.unit)
    by = {v.name: v for v in md.modelVariables}
    assert by["tau[2]"].unit == "N.m" and by["f_n"].unit == "N" and by["theta[1]"].unit == "rad"
    assert by["v_ref[1]"].unit == "m/s" and by["Kd[3]"].unit == "N.m.s/rad"
    n_unit = next(u for u in md.unitDefinitions if u.name == "N")
    assert (n_unit.baseUnit.kg, n_unit.baseUnit.m, n_unit.baseUnit.s) == (1, 1, -2)
    causality = [v.causality for v in md.modelVariables]
    assert causality.count("input") == 9 and causality.count("output") == 15
    assert causality.count("parameter") == 23
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    # tau_j depends directly on theta_j and dtheta_j (eq. 4.12), nothing else
    deps = {u.variable.name: sorted(d.name for d in u.dependencies) for u in md.outputs}
    assert deps["tau[1]"] == ["dtheta[1]", "theta[1]"]
    assert deps["r_ref[1]"] == []


def test_simulate_fmu_short_run(fmu_path):
    msgs = []
    res = fmpy.simulate_fmu(str(fmu_path), stop_time=0.4, step_size=1e-3, output_interval=1e-3,
                            start_values=SEED,
                            output=["phi", "stance", "r_ref[1]", "r_ref[2]", "tau[1]"],
                            logger=lambda *a: msgs.append(a))
    t = res["time"]
    assert t[0] == 0.0 and t[-1] == pytest.approx(0.4, abs=1e-9) and len(t) == 401
    w = TWO_PI * (1.0 - SEED["beta"]) / SEED["T_sw"]
    # SEED, default start: stance frozen at 2 pi, f_n = 0 -> lift-off in the first step,
    # then the swing runs at omega_hat and freezes at phi_AEP = pi/2 at T_sw = 0.25 s
    k = int(round(0.1 / 1e-3))
    assert res["phi"][k] == pytest.approx(w * t[k], abs=1e-9)
    assert not res["stance"][k]
    assert res["phi"][-1] == pytest.approx(math.pi / 2, abs=1e-12)
    assert res["r_ref[1]"][-1] == pytest.approx(0.03, abs=1e-12)
    assert res["r_ref[2]"][-1] == pytest.approx(0.155, abs=1e-12)
    assert all(math.isfinite(x) for x in res["tau[1]"])
    assert [m for m in msgs if m[2] >= WARNING] == []     # (warnings and errors reach the logger)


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
    """The C.28 fallback is a documented reading of the seed, not a fault: it is logged under
    logReadings with fmi2OK (a strict importer, which stops at any status but OK, walks on)."""
    behind = thetas(theta_at((-0.015, 0.15)))           # a foot behind the hip: C.28 has no solution
    # a start at a touchdown (phi_start = phi_AEP): the reading at exitInitializationMode
    inst = new("LF", init=False)
    inst.fmu.setupExperiment(startTime=0.0)
    inst.fmu.enterInitializationMode()
    inst.set(**SEED, phi_start=phi_AEP(0.75), f_n=20.0, **behind)
    n0 = len(inst.messages)
    assert inst.fmu.exitInitializationMode() == OK
    readings = [m for s, c, m in inst.messages[n0:] if s == OK and c == "logReadings"]
    assert len(readings) == 1 and "C.28" in readings[0], inst.messages[n0:]
    assert not [m for m in inst.messages[n0:] if m[0] != OK]
    inst.initialized = True
    assert inst.step() == OK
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
    r = (0.024, 0.152)
    th = theta_at(r)
    beta = 0.7
    inst = new(params={**SEED, "beta": beta, "phi_start": phi_AEP(beta)}, inputs=dict(thetas(th), f_n=30.0))
    rx, ry, vx, vy, phi = inst.get("r_ref[1]", "r_ref[2]", "v_ref[1]", "v_ref[2]", "phi")
    fk = K.forward(th[0], th[1], *L)
    assert (rx, ry) == pytest.approx(fk, abs=1e-15)
    assert (rx, ry) == pytest.approx(r, abs=1e-14)
    assert (vx, vy) == (0.0, 0.0)
    assert phi == phi_AEP(beta) and inst.stance()
    assert inst.get("theta_ref[1]", "theta_ref[2]", "theta_ref[3]") == pytest.approx(th, abs=1e-12)
    assert inst.get("tau[1]", "tau[2]", "tau[3]") == pytest.approx((0.0, 0.0, 0.0), abs=1e-10)
    # swing start at phi = 0: the measured foot is r_LO, at rest
    r = (-0.025, 0.159)
    th = theta_at(r)
    inst = new("RF", params={**SEED, "stance_start": False, "phi_start": 0.0},
               inputs=dict(thetas(th, (0.1, -0.2, 0.3)), f_n=0.0))
    assert inst.get("r_ref[1]", "r_ref[2]") == pytest.approx(r, abs=1e-14)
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


# ------------------------------------------------------------------ bad input

def fmt_g(x):
    """A double as the loader's messages print it (C's %.17g)."""
    return "%.17g" % x


@pytest.mark.parametrize("name", ["f_n", "theta[2]", "dtheta[3]", "omega_mod", "chi_mod"])
@pytest.mark.parametrize("bad", [float("nan"), float("inf"), float("-inf")])
def test_non_finite_input_is_rejected_with_error_until_restored(new, name, bad):
    inst = new(params={**SEED, "phi_start": phi_AEP(0.75)}, inputs=dict(thetas(theta_at((0.03, 0.155))), f_n=12.0))
    inst.step()
    inst.set(**{name: 0.25})
    out_before = inst.outputs()
    t0, state = inst.t, inst.fmu.getFMUstate()
    n0 = len(inst.messages)
    with pytest.raises(FMICallException) as e:
        inst.set(**{name: bad})
    assert e.value.status == ERROR                       # fmi2SetReal itself fails
    new_msgs = inst.messages[n0:]
    assert len(new_msgs) == 1 and new_msgs[0][0] == ERROR and new_msgs[0][1] == "logStatusError"
    assert new_msgs[0][2] == f"setReal: input {name} = {bad!r} is not finite; the previous value is kept"
    assert inst.get(name) == [0.25]                      # previous value kept
    with pytest.raises(FMICallException) as e:
        inst.fmu.doStep(currentCommunicationPoint=inst.t, communicationStepSize=1e-3)
    assert e.value.status == ERROR                       # the error state
    assert inst.messages[-1][0] == ERROR and len(inst.messages) == n0 + 2
    assert "not allowed in the error state" in inst.messages[-1][2]
    assert f"input {name} = " in inst.messages[-1][2]     # names the first error
    assert inst.outputs() == out_before                  # the refused step did nothing
    # recoverable: fmi2SetFMUstate with a state from before the error, then the steps work
    inst.restore(state, t0)
    inst.fmu.freeFMUstate(state)
    assert inst.get(name) == [0.25] and inst.outputs() == out_before
    inst.step()
    assert inst.get("phi")[0] == pytest.approx(out_before[3] + TWO_PI * 1e-3, abs=1e-14)
    assert not inst.in_error_state()


@pytest.mark.parametrize("name", ["T_sw", "beta", "Kp[2]"])
@pytest.mark.parametrize("bad", [float("nan"), float("inf")])
def test_non_finite_parameter_is_rejected_with_error(new, name, bad):
    inst = new(init=False)
    inst.fmu.setupExperiment(startTime=0.0)
    inst.fmu.enterInitializationMode()
    inst.set(**SEED)
    with pytest.raises(FMICallException) as e:
        inst.set(**{name: bad})
    assert e.value.status == ERROR
    assert inst.errors() == [f"setReal: parameter {name} = {bad!r} is not finite; ignored"]
    assert inst.get(name) == [SEED[name]]                # not applied
    with pytest.raises(FMICallException) as e:
        inst.fmu.exitInitializationMode()
    assert e.value.status == ERROR                       # the error state
    assert "not allowed in the error state" in inst.messages[-1][2] and name in inst.messages[-1][2]
    inst.reset()                                         # fmi2Reset recovers
    inst.initialize(params=SEED, inputs=thetas(theta_at((0.03, 0.155))))
    inst.step()
    assert inst.get(name) == [SEED[name]] and not inst.in_error_state()


@pytest.mark.parametrize("t, h", [(1e-3, 0.0), (1e-3, -1e-3), (1e-3, float("nan")), (1e-3, float("inf")),
                                  (1e-3, float("-inf")), (float("nan"), 1e-3)])
def test_bad_step_size_is_an_error(new, t, h):
    inputs = thetas(theta_at((0.03, 0.155)))
    inst = new(inputs=inputs)
    inst.step()
    out_before = inst.outputs()
    with pytest.raises(FMICallException) as e:
        inst.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
    assert e.value.status == ERROR
    assert inst.messages[-1][0] == ERROR
    if math.isfinite(t):
        assert inst.messages[-1][2] == (f"fmi2DoStep at t = {fmt_g(t)} s: communicationStepSize = {fmt_g(h)} s "
                                        "must be finite and > 0")
    else:
        assert inst.messages[-1][2] == f"fmi2DoStep: currentCommunicationPoint = {t!r} s is not finite"
    assert inst.outputs() == out_before                  # nothing computed
    with pytest.raises(FMICallException) as e:           # the error state: even a good step is refused
        inst.step()
    assert e.value.status == ERROR and "not allowed in the error state" in inst.messages[-1][2]
    assert inst.outputs() == out_before
    # recoverable: fmi2Reset, initialize again: the same first step as before
    inst.reset()
    inst.initialize(inputs=inputs)
    inst.step()
    assert inst.outputs() == out_before                  # bit-identical
    inst.step()
    assert inst.outputs() != out_before


def test_set_fixed_parameter_after_initialization(new):
    inputs = thetas(theta_at((0.03, 0.155)))
    inst = new(params=SEED, inputs=inputs)
    inst.step()
    out_before = inst.outputs()
    n0 = len(inst.messages)
    with pytest.raises(FMICallException) as e:
        inst.set(beta=0.6)
    assert e.value.status == ERROR
    assert inst.messages[n0][0] == ERROR and len(inst.messages) == n0 + 1
    assert inst.messages[n0][2] == ("setReal: beta is a fixed parameter and cannot be set after initialization; "
                                    "ignored")
    assert inst.get("beta") == [SEED["beta"]]            # value ignored
    with pytest.raises(FMICallException) as e:
        inst.step()
    assert e.value.status == ERROR                       # the error state
    assert "beta" in inst.messages[-1][2] and "not allowed in the error state" in inst.messages[-1][2]
    assert inst.outputs() == out_before
    # fmi2Reset recovers
    inst.reset()
    inst.initialize(params=SEED, inputs=inputs)
    inst.step()
    assert inst.outputs() == out_before
    # Boolean parameters too
    t0, state = inst.t, inst.fmu.getFMUstate()
    n0 = len(inst.messages)
    with pytest.raises(FMICallException) as e:
        inst.set(stance_start=False)
    assert e.value.status == ERROR
    assert inst.messages[n0][2] == ("setBoolean: stance_start is a fixed parameter and cannot be set after "
                                    "initialization; ignored")
    assert inst.fmu.getBoolean([inst.vr["stance_start"]]) == [True]
    with pytest.raises(FMICallException) as e:
        inst.step()
    assert e.value.status == ERROR and "stance_start" in inst.messages[-1][2]
    inst.restore(state, t0)                      # and fmi2SetFMUstate recovers
    inst.fmu.freeFMUstate(state)
    inst.step()                                  # and then it carries on
    assert inst.outputs() != out_before and not inst.in_error_state()


# The cases below call the FMU out of order or with invalid parameters: each runs in its
# own interpreter, which must survive them.  The child prints one JSON line: the statuses
# it saw (as fmpy's FMICallException, or the status returned) and the messages.
CHILD = textwrap.dedent("""
    import json, sys
    sys.path.insert(0, {tests!r})
    import fmpy
    from fmpy.fmi1 import FMICallException
    from test_fmu import SEED, Instance
    md = fmpy.read_model_description({unzipdir!r})
    case, params = {case!r}, {params!r}
    out = {{}}
    inst = Instance({unzipdir!r}, md, "child", init=False)
    f = inst.fmu
    def call(fn, *a, **k):
        try:
            return fn(*a, **k) or 0
        except FMICallException as e:
            return e.status
    def do_step(t, h):
        return call(f.fmi2DoStep, f.component, t, h, 1)
    if case == "before_init":
        out["doStep_instantiated"] = do_step(0.0, 1e-3)
        out["terminate_in_error"] = call(f.terminate)
        out["setup_in_error"] = call(f.setupExperiment, startTime=0.0)
        out["reset"] = call(f.reset)
        out["setup"] = call(f.setupExperiment, startTime=0.0)
        out["enter"] = call(f.enterInitializationMode)
        out["doStep_init_mode"] = do_step(0.0, 1e-3)
        out["exit_in_error"] = call(f.exitInitializationMode)
        out["reset2"] = call(f.reset)
        out["exit_before_enter"] = call(f.exitInitializationMode)
        out["reset3"] = call(f.reset)
        inst.initialize(params)
        out["doStep_after"] = do_step(0.0, 1e-3)
        out["terminate"] = call(f.terminate)
        out["doStep_terminated"] = do_step(1e-3, 1e-3)
        out["reset4"] = call(f.reset)
    else:
        f.setupExperiment(startTime=0.0)
        f.enterInitializationMode()
        out["set"] = call(inst.set, **params)
        out["exit"] = call(f.exitInitializationMode)
        out["doStep_in_error"] = do_step(0.0, 1e-3)
        out["reset"] = call(f.reset)
        inst.initialize(SEED)
        out["doStep_after_reset"] = do_step(0.0, 1e-3)
        out["terminate"] = call(f.terminate)
    f.freeInstance()
    out["messages"] = inst.messages
    print(json.dumps(out))
""")


def run_child(fmu_dir, case, params=None):
    code = CHILD.format(tests=str(Path(__file__).resolve().parent), unzipdir=str(fmu_dir), case=case,
                        params=params or {})
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


def illegal(fn, state, allowed):
    return (f"{fn}: illegal call sequence: called in state {state}, allowed in: {allowed} "
            "(FMI 2.0 co-simulation state machine)")


def test_do_step_before_initialization_is_an_error(fmu_dir):
    out = run_child(fmu_dir, "before_init", SEED)
    assert out["doStep_instantiated"] == ERROR
    assert out["terminate_in_error"] == ERROR and out["setup_in_error"] == ERROR
    assert out["reset"] == OK and out["setup"] == OK and out["enter"] == OK
    assert out["doStep_init_mode"] == ERROR
    assert out["exit_in_error"] == ERROR
    assert out["reset2"] == OK
    assert out["exit_before_enter"] == ERROR
    assert out["reset3"] == OK
    assert out["doStep_after"] == OK
    assert out["terminate"] == OK
    assert out["doStep_terminated"] == ERROR
    assert out["reset4"] == OK
    errors = [m for s, _, m in out["messages"] if s >= ERROR]
    assert errors == [
        illegal("fmi2DoStep", "instantiated", "stepComplete"),
        "fmi2Terminate: not allowed in the error state (entered after: "
        + illegal("fmi2DoStep", "instantiated", "stepComplete") + "); call fmi2Reset, fmi2SetFMUstate or "
        "fmi2FreeInstance",
        "fmi2SetupExperiment: not allowed in the error state (entered after: "
        + illegal("fmi2DoStep", "instantiated", "stepComplete") + "); call fmi2Reset, fmi2SetFMUstate or "
        "fmi2FreeInstance",
        illegal("fmi2DoStep", "initializationMode", "stepComplete"),
        "fmi2ExitInitializationMode: not allowed in the error state (entered after: "
        + illegal("fmi2DoStep", "initializationMode", "stepComplete") + "); call fmi2Reset, fmi2SetFMUstate or "
        "fmi2FreeInstance",
        illegal("fmi2ExitInitializationMode", "instantiated", "initializationMode"),
        illegal("fmi2DoStep", "terminated", "stepComplete"),
    ], out["messages"]
    assert all(c == "logStatusError" for s, c, _ in out["messages"] if s >= ERROR)


@pytest.mark.parametrize("params, expect", [
    ({"beta": 1.5}, "parameter beta = 1.5 is outside its range (0.25, 1)"),
    ({"beta": 0.2}, "parameter beta = 0.2 is outside its range (0.25, 1)"),
    ({"H": 1.0}, "parameter H = 1.0 m is out of the leg's reach"),
    ({"T_sw": 0.0}, "parameter T_sw = 0.0 is outside its range"),
    ({"phi_start": 0.5}, "parameter phi_start = 0.5 rad is outside the stance range"),
])
def test_invalid_parameter_fails_exit_initialization(fmu_dir, params, expect):
    out = run_child(fmu_dir, "bad_param", {**SEED, **params})
    assert out["set"] == OK                      # the values are checked together, at exit
    assert out["exit"] == ERROR                  # not fmi2Fatal: the instance survives
    logged = [m for s, _, m in out["messages"] if s == ERROR and m.startswith("exitInitializationMode")]
    assert len(logged) == 1 and logged[0].startswith("exitInitializationMode: " + expect), out["messages"]
    assert out["doStep_in_error"] == ERROR       # the error state, naming the first error
    in_error = [m for s, _, m in out["messages"] if s == ERROR and m.startswith("fmi2DoStep")]
    assert len(in_error) == 1 and "not allowed in the error state" in in_error[0] and expect in in_error[0]
    assert out["reset"] == OK                    # fmi2Reset recovers
    assert out["doStep_after_reset"] == OK and out["terminate"] == OK
    assert len([m for s, _, m in out["messages"] if s >= ERROR]) == 2, out["messages"]


# ------------------------------------------------------------------ a strict importer's walk
WALK_S = 60.0


def test_do_step_returns_ok_through_a_60s_walk(new):
    """The seed-values walk, 60 s, four LegController instances against the PyBullet plant:
    every fmi2DoStep (called on the DLL, its status counted) returns fmi2OK, as a strict
    importer (OMSimulator: anything but OK/Discard stops it) needs; the seed's documented
    readings (C.28 fallback, clamps) happen and are logged under logReadings (the default
    walk has none)."""
    from collections import Counter

    from cosim.plant import Plant
    from cosim.robot import load_robot
    from cosim.robot_model import urdf_for
    from cosim.scenario import Scenario
    from cosim.sensor import SensorParams
    from lc_core.interface import LEG_INPUTS, LEGS, TAU_NAMES

    sc = Scenario.load("seed-values", [f"sim.duration={WALK_S}"])
    robot = load_robot(urdf_for(sc.robot))
    l, h = robot.l, sc.comm_step
    theta0 = {}
    for leg in LEGS:                                     # the start pose of cosim.master.run_walk
        rc, _, _ = K.clamp_to_workspace(sc.start_foot(leg), (0.0, 0.0), *l)
        theta0[leg] = K.inverse(rc, (0.0, 0.0), *l)[0]
    statuses, readings = Counter(), Counter()
    with Plant(urdf=robot.urdf, comm_step=h, substeps=sc.plant.substeps,
               sensor=SensorParams(filter_tau=sc.plant.filter_tau, release_floor=sc.plant.release_floor)) as plant:
        plant.reset(theta0)
        start = plant.read_inputs()
        insts = [new(leg, params=sc.controller_params(leg, l), inputs=dict(zip(LEG_INPUTS, start[i])))
                 for i, leg in enumerate(LEGS)]
        # the FMI functions on prebuilt ctypes arrays (fmpy's setReal/getReal build them per call)
        in_vr = (ctypes.c_uint * 7)(*[insts[0].vr[n] for n in LEG_INPUTS])
        tau_vr = (ctypes.c_uint * 3)(*[insts[0].vr[n] for n in TAU_NAMES])
        u, tau = (ctypes.c_double * 7)(), (ctypes.c_double * 3)()
        calls = [(inst.fmu.fmi2SetReal, inst.fmu.fmi2GetReal, inst.fmu.component) for inst in insts]

        def exchange():
            taus = []
            for (set_real, get_real, c), inputs in zip(calls, plant.read_inputs()):
                u[:] = inputs
                assert set_real(c, in_vr, 7, u) == OK and get_real(c, tau_vr, 3, tau) == OK
                taus.append(tuple(tau))
            plant.set_torques(taus)

        for _ in range(sc.sim.settle_steps):              # the master's settling: no doStep
            exchange()
            plant.step()
        n = int(round(WALK_S / h))
        for k in range(n):
            exchange()
            plant.step()
            for inst in insts:
                statuses[inst.fmu.fmi2DoStep(inst.fmu.component, k * h, h, fmi2True)] += 1
            if k % 1000 == 999:
                pos, rpy, _, _ = plant.trunk()
                assert sc.fall.status(k * h, pos[2], rpy[0], rpy[1]) is None, (k * h, pos, rpy)
    for inst in insts:
        readings.update(m.split(":")[2].split("(")[0].strip() if "C.28" not in m else "C.28"
                        for s, c, m in inst.messages if c == "logReadings")
        assert not [m for m in inst.messages if m[0] != OK], inst.messages[:5]
    assert statuses == Counter({OK: 4 * n}), statuses
    assert sum(readings.values()) > 0, "no documented reading in the walk: the test would not see a warning"

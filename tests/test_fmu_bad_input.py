"""The LegController FMU (FMI 2.0 co-simulation, pythonfmu) through fmpy: bad input (non-finite inputs
and parameters, bad step sizes, calls out of order).

The FMU is built once per session (conftest.py); the instances (fmu_support.Instance, made by
the fixture `new` of conftest.py) use the fixed parameter set fmu_support.SEED.  Any call that returns fmi2Error puts
the instance in the FMI error state, which only fmi2Reset or fmi2SetFMUstate leave.  The
out-of-order and invalid-parameter cases run in a subprocess, so that the test process
survives whatever they do.
"""

import json
import math
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from fmpy.fmi1 import FMICallException
from fmu_support import ERROR, OK, SEED, TWO_PI, phi_AEP, theta_at, thetas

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
    from fmu_support import SEED, Instance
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

"""The FMU adapters (fmu_src/fmu_base.py, fmu_src/LegController/leg_controller_fmu.py) run in-process:
the variables, set and get, the variable rows and the private modules.

The adapter's methods are called as pythonfmu's binary calls them (fmu_adapter_support.py), the
outputs compared with lc_core's LegController driven directly.
"""

import math

import pytest
from fmu_adapter_support import ERROR, INF, NAN, OK, START, Driven, Fixed, Slave, core_outputs, drive, reference
from fmu_support import SEED, theta_at, thetas

from lc_core import LegController as Core
from lc_core import params as P
from lc_core.interface import INPUT_NAMES, REAL_OUTPUTS, STEP_OUTPUTS, TAU_NAMES

# ------------------------------------------------------------------ variables, set, get

def test_variables_start_values_and_value_references(fmu):
    s = Slave(fmu, init=False)
    names = [v.name for v in fmu.VARIABLES]
    assert names == [p.name for p in P.PARAMETERS] + list(INPUT_NAMES) + [n for n, *_ in fmu.OUTPUTS]
    assert s.vr == {n: i for i, n in enumerate(names)}
    reals = [p.name for p in P.PARAMETERS if p.kind == "Real"]
    assert s.get(*reals) == [P.DEFAULTS[n] for n in reals]
    assert s.m.get_boolean([s.vr["stance_start"]]) == [P.DEFAULTS["stance_start"]]
    assert s.get(*INPUT_NAMES) == Core().u
    assert s.m.parameters() == P.DEFAULTS
    assert s.m.value("beta") == P.DEFAULTS["beta"]
    assert s.m.log_categories["logEvents"] == fmu.LegController.EVENTS
    assert s.m.log_categories["logReadings"] == fmu.LegController.READINGS
    assert not s.messages()


def test_outputs_before_and_after_initialization_are_the_started_core(fmu):
    params = {**SEED, "beta": 0.72}
    s = Slave(fmu, init=False, start_time=0.5)
    s.set(**params)
    s.set(**START)
    expected = core_outputs(reference(params, START, 0.5))
    assert s.outputs() == expected                       # initial unknowns
    s.set(**{"L_str": 0.05})                             # each get call sees the current parameters
    assert s.outputs() == core_outputs(reference({**params, "L_str": 0.05}, START, 0.5))
    s.set(**{"L_str": 0.06})
    s.m.exit_initialization_mode()
    assert s.outputs() == expected
    assert s.m.core.t == 0.5 and not s.errors()


def test_initial_outputs_with_invalid_parameters_are_logged(fmu):
    s = Slave(fmu, init=False)
    s.set(**START)
    s.set(kappa=1.0)
    out = s.get("phi", "r_ref[1]")
    assert s.errors() == ["initial outputs cannot be computed: parameter kappa = 1.0 is outside its range (0, 1): "
                          + P.BY_NAME["kappa"].why]
    assert out == [s.m.core.phi, s.m.core.r_ref[0]]       # from the instance's default core


def test_steps_equal_the_core_driven_directly(fmu):
    s = Slave(fmu, params=SEED, inputs=START)
    core = Driven(reference(SEED, START))
    seen = set()
    for k in range(700):
        assert drive(s, k) == drive(core, k)
        seen.add(s.stance())
    assert seen == {True, False}                         # real transitions
    # the events: the core's, logged in order under logEvents, with status OK
    logged = [(c, msg) for st, c, msg in s.messages() if st == OK]
    assert [c for c, _ in logged] == ["logEvents"] * len(logged) and len(logged) >= 2
    assert all("swing -> stance" in m or "stance -> swing" in m for _, m in logged)
    assert not s.errors()


def test_readings_are_logged_under_log_readings(fmu):
    """The core's readings (a start whose target is out of reach, a touchdown behind the hip:
    the C.28 fallback) are logged under logReadings, its transitions under logEvents, in the
    core's order, all with status OK."""
    behind = dict(thetas(theta_at((-0.015, 0.15))), f_n=20.0)
    # a start at a touchdown plans from its start point, not the measured foot: no reading
    at_touchdown = {**SEED, "phi_start": 2 * math.pi * (1 - SEED["beta"])}
    assert not reference(at_touchdown, behind).events and not Slave(fmu, params=at_touchdown, inputs=behind).messages()
    # a swing start whose toe clearance lifts the target inside the annulus: the reading at
    # exitInitializationMode
    out_of_reach = {**SEED, "stance_start": False, "phi_start": 0.9, "h_tc": 0.15}
    core = reference(out_of_reach, behind)
    s = Slave(fmu, params=out_of_reach, inputs=behind)
    assert [k for k, _ in core.events] == ["warning"]
    assert [(st, c, m) for st, c, m in s.messages()] == [(OK, "logReadings", core.events[0][1])]
    # in a doStep: lift-off (f_n below chi_hat), the swing, a touchdown behind the hip
    s = Slave(fmu, params={**SEED, "stance_start": False, "phi_start": 1.0}, inputs=dict(behind, f_n=0.0))
    core = reference({**SEED, "stance_start": False, "phi_start": 1.0}, dict(behind, f_n=0.0))
    assert s.step()
    core.step(0.0, 1e-3)
    assert not core.events and not s.messages()
    s.set(f_n=20.0)
    core.u[0] = 20.0
    assert s.step()
    core.step(1e-3, 1e-3)
    kinds = {"events": "logEvents", "warning": "logReadings"}
    assert [k for k, _ in core.events] == ["events", "warning"]
    assert s.messages() == [(OK, kinds[k], m) for k, m in core.events]
    assert s.step() and len(s.messages()) == 2


def test_set_real_after_initialization_every_path(fmu):
    s = Slave(fmu, params=SEED, inputs=START)
    u = s.m.core.u
    n = len(u)
    # contiguous (a slice), the same list object again with new values (the loader's fast path)
    vrs = [s.vr["theta[1]"], s.vr["theta[2]"], s.vr["theta[3]"]]
    s.m.set_real(vrs, [0.1, 0.2, 0.3])
    assert u[1:4] == [0.1, 0.2, 0.3]
    s.m.set_real(vrs, [0.4, 0.5, 0.6])
    assert u[1:4] == [0.4, 0.5, 0.6]
    # another list: its own places, not the last list's
    s.m.set_real([s.vr["f_n"]], [7.0])
    assert u[0] == 7.0 and u[1:4] == [0.4, 0.5, 0.6]
    s.m.set_real([s.vr["theta[2]"], s.vr["theta[3]"]], [0.7, 0.8])
    assert u[:4] == [7.0, 0.4, 0.7, 0.8]
    # not contiguous, and not in order: a list of indices
    s.m.set_real([s.vr["chi_mod"], s.vr["f_n"], s.vr["dtheta[2]"]], [1.5, 3.0, -2.0])
    assert (u[8], u[0], u[5]) == (1.5, 3.0, -2.0)
    s.m.set_real([s.vr["omega_mod"], s.vr["chi_mod"]], [0.25, 0.5])
    assert u[7:] == [0.25, 0.5]
    # values whose sum overflows: all finite, all set
    s.m.set_real([s.vr["f_n"], s.vr["chi_mod"]], [1e308, 1e308])
    assert (u[0], u[8]) == (1e308, 1e308)
    # fewer values than references: the ones given, nothing else moves
    s.m.set_real([s.vr["dtheta[1]"], s.vr["dtheta[2]"], s.vr["dtheta[3]"]], [9.0, 8.0])
    assert u[4:7] == [9.0, 8.0, 0.0] and len(u) == n
    s.m.set_real([], [])
    assert not s.errors() and not s.m.pending
    assert s.get("f_n", "dtheta[2]", "omega_mod") == [1e308, 8.0, 0.25]
    assert s.step()
    # references beyond the last one, alone and after an input: named, the input set
    n_vars = len(fmu.VARIABLES)
    for vrs in ([999], [n_vars], [s.vr["f_n"], 999], [s.vr["f_n"], n_vars]):
        n0 = len(s.messages())
        s.m.set_real(vrs, [2.0] * len(vrs))
        assert s.errors(n0) == [f"setReal: value reference {vrs[-1]} is not a Real variable; ignored"]
        assert s.step() is False and s.step()
    assert u[0] == 2.0


@pytest.mark.parametrize("initialized", [False, True])
@pytest.mark.parametrize("bad", [NAN, INF, -INF])
def test_non_finite_input_is_rejected_and_discards_the_next_step(fmu, initialized, bad):
    s = Slave(fmu, params=SEED, inputs=START, init=initialized)
    s.set(omega_mod=0.25)
    before = list(s.m.core.u)
    # one good and one bad value in one call: the good one is set, the bad one is kept out
    s.m.set_real([s.vr["f_n"], s.vr["omega_mod"]], [5.0, bad])
    msg = f"input omega_mod = {bad!r} is not finite; the previous value is kept"
    assert s.errors() == [f"setReal: {msg}"]
    assert s.messages()[-1][:2] == (ERROR, "logStatusError")
    assert s.m.core.u == [5.0] + before[1:]
    if not initialized:
        s.m.exit_initialization_mode()
    out = s.outputs()
    assert not s.step()                                  # discarded, naming the input
    assert s.errors()[-1] == f"doStep at t = 0.0 s discarded: {msg}"
    assert s.outputs() == out and s.m.core.t == 0.0
    assert s.step() and s.m.core.t == 1e-3               # the next one is taken


def test_bad_set_calls_are_logged_and_discard_the_next_step(fmu):
    s = Slave(fmu, init=False)
    s.set(**SEED)
    s.m.set_real([s.vr["T_sw"]], [NAN])
    s.m.set_real([s.vr["tau[1]"]], [1.0])
    s.m.set_real([999, s.vr["L_str"]], [1.0, 0.05])
    assert s.get("L_str") == [0.05]
    s.m.set_real([s.vr["L_str"]], [SEED["L_str"]])
    s.m.set_real([s.vr["stance_start"]], [1.0])
    s.m.set_integer([s.vr["beta"]], [1])
    s.m.set_boolean([s.vr["beta"]], [True])
    s.m.set_string([0], ["x"])
    assert s.errors() == [
        "setReal: parameter T_sw = nan is not finite; ignored",
        "setReal: tau[1] is an output and cannot be set; ignored",
        "setReal: value reference 999 is not a Real variable; ignored",
        f"setReal: value reference {s.vr['stance_start']} is not a Real variable; ignored",
        f"setInteger: value reference {s.vr['beta']} is not an Integer variable; ignored",
        f"setBoolean: value reference {s.vr['beta']} is not a Boolean variable; ignored",
        "setString: value reference 0 is not a String variable; ignored"]
    assert s.get("T_sw", "beta") == [SEED["T_sw"], SEED["beta"]]
    s.m.set_boolean([s.vr["stance_start"]], [0])
    assert s.m.value("stance_start") is False
    s.set(**START, phi_start=1.0)
    s.m.exit_initialization_mode()
    n0 = len(s.messages())
    assert not s.step()
    assert s.errors(n0) == ["doStep at t = 0.0 s discarded: non-finite parameter T_sw; set tau[1]; "
                            "invalid value reference 999; "
                            f"invalid value reference {s.vr['stance_start']}; "
                            f"invalid value reference {s.vr['beta']}; invalid value reference {s.vr['beta']}; "
                            "invalid value reference 0"]
    assert s.step() and not s.stance()
    # after initialization: a fixed parameter (alone, and with an input), a bad reference
    for vrs, values in (([s.vr["beta"]], [0.7]), ([s.vr["f_n"], s.vr["beta"]], [2.0, 0.7]),
                        ([s.vr["f_n"], -1], [3.0, 1.0])):
        n0 = len(s.messages())
        s.m.set_real(vrs, values)
        assert not s.step()
        assert s.errors(n0)[0] == ("setReal: beta is a fixed parameter and cannot be set after initialization; "
                                   "ignored" if -1 not in vrs else
                                   "setReal: value reference -1 is not a Real variable; ignored")
        assert s.m.value("beta") == SEED["beta"] and s.m.core.p["beta"] == SEED["beta"]
    assert s.get("f_n") == [3.0]
    assert s.step()


def test_bad_get_calls_are_logged(fmu):
    for init in (False, True):
        s = Slave(fmu, params=SEED, inputs=START, init=init)
        out = s.m.get_real([s.vr["phi"], 999, s.vr["stance"]])
        assert out[0] == s.get("phi")[0] and math.isnan(out[1]) and math.isnan(out[2])
        past = s.m.get_real([len(fmu.VARIABLES)])
        assert len(past) == 1 and math.isnan(past[0])
        assert s.errors()[-1] == f"getReal: value reference {len(fmu.VARIABLES)} is not a Real variable"
        del s.m.log_queue[-1]
        alone = s.m.get_real([s.vr["stance"]])                          # (the per-step reader's path)
        assert len(alone) == 1 and math.isnan(alone[0])
        assert s.m.get_integer([s.vr["beta"]]) == [0]
        assert s.m.get_boolean([s.vr["phi"], s.vr["stance"]]) == [False, s.stance()]
        assert s.m.get_string([0]) == [""]
        assert s.errors() == ["getReal: value reference 999 is not a Real variable",
                              f"getReal: value reference {s.vr['stance']} is not a Real variable",
                              f"getReal: value reference {s.vr['stance']} is not a Real variable",
                              f"getInteger: value reference {s.vr['beta']} is not an Integer variable",
                              f"getBoolean: value reference {s.vr['phi']} is not a Boolean variable",
                              "getString: value reference 0 is not a String variable"]


def test_get_real_after_initialization_every_reader(fmu):
    s = Slave(fmu, params=SEED, inputs=START)
    driven = Driven(reference(SEED, START))
    for k in range(260):
        assert drive(s, k) == drive(driven, k)
    core = driven.core
    expected = dict(zip(REAL_OUTPUTS, core_outputs(core)))
    params_inputs = {"beta": SEED["beta"], "f_n": core.u[0], "theta[2]": core.u[2]}
    expected.update(params_inputs)
    for names in (STEP_OUTPUTS, TAU_NAMES, ("tau[2]",), ("phi", "tau[3]", "r_ref[2]", "tau[1]"),
                  ("phi",), ("v_ref[1]", "dtheta_ref[3]"), ("tau[1]", "beta"), ("f_n", "theta[2]", "phi"),
                  REAL_OUTPUTS):
        vrs = [s.vr[n] for n in names]
        assert s.m.get_real(vrs) == [expected[n] for n in names], names
        assert s.m.get_real(vrs) == [expected[n] for n in names], names     # the same list again
        assert all(type(x) is float for x in s.m.get_real(vrs))
    # the torques follow the joint inputs set after the step (direct feedthrough, eq. 4.12)
    s.set(**{"theta[1]": 0.3, "dtheta[3]": 0.2})
    core.u[1], core.u[6] = 0.3, 0.2
    assert s.get(*STEP_OUTPUTS) == [float(x) for x in core.get_action()] + [core.phi]
    assert s.get("tau[3]", "phi") == [core.get_action()[2], core.phi]
    assert s.m.get_boolean([s.vr["stance"]]) == [core.stance]
    assert not s.errors()


# ------------------------------------------------------------------ variables and private modules

# FMI 2.0 (section 2.2.7, the combinations of causality, variability and initial): the ones
# a co-simulation slave of fixed parameters may use; None = no initial attribute.
FMI2_COMBINATIONS = {
    "parameter": ({"fixed", "tunable"}, {"exact"}),
    "calculatedParameter": ({"fixed", "tunable"}, {"calculated", "approx"}),
    "input": ({"discrete", "continuous"}, {None}),
    "output": ({"discrete", "continuous"}, {"calculated", "exact", "approx"}),
}


def test_variable_rows_are_valid_fmi2_combinations(fmu):
    rows = fmu.VARIABLES + Fixed(fmu).VARIABLES
    assert {v.causality for v in rows} == set(FMI2_COMBINATIONS)
    for v in rows:
        variabilities, initials = FMI2_COMBINATIONS[v.causality]
        assert v.variability in variabilities and v.initial in initials, v
        # only a Real can be continuous (FMI 2.0, 2.2.7); a start value for parameters and inputs only
        assert (v.variability == "continuous") == (v.type == "Real" and v.causality in ("input", "output")), v
        assert (v.start is not None) == (v.causality in ("parameter", "input")), v
        if v.causality != "parameter":
            assert v.min is None and v.max is None, v
    core = Core()
    units = {p.name: p.unit for p in P.PARAMETERS}
    for v in fmu.VARIABLES:
        if v.causality == "parameter":
            p = P.BY_NAME[v.name]
            assert (v.type, v.unit, v.start, v.description) == (p.kind, units[v.name], p.start, p.description)
        elif v.causality == "input":
            assert v.start == core.u[INPUT_NAMES.index(v.name)] and v.type == "Real"
            assert (v.unit, v.description) == fmu._INPUT_TEXT[v.name]
        else:
            assert (v.type, v.unit, v.description) == next(tuple(o[1:4]) for o in fmu.OUTPUTS if o[0] == v.name)
    base = fmu.base
    made = [base.parameter("k", "Integer", "s", 3, "a count", 1), base.calculated_parameter("c", "Real", "m", "calc"),
            base.input_var("u", "Real", "N", 0.5, "an input"), base.output("y", "Real", "rad", "an output"),
            base.output("b", "Boolean", None, "a flag")]
    for v in made:
        variabilities, initials = FMI2_COMBINATIONS[v.causality]
        assert v.variability in variabilities and v.initial in initials, v
    assert [(v.name, v.type, v.unit, v.description) for v in made] == [
        ("k", "Integer", "s", "a count"), ("c", "Real", "m", "calc"), ("u", "Real", "N", "an input"),
        ("y", "Real", "rad", "an output"), ("b", "Boolean", None, "a flag")]
    assert [(v.start, v.min) for v in made] == [(3, 1), (None, None), (0.5, None), (None, None), (None, None)]
    assert [v.variability for v in made[3:]] == ["continuous", "discrete"]


def test_sources_use_the_prefix_of_the_model_and_the_hosts_pythonfmu(fmu):
    """Imported from the sources the adapter's private prefix is _LegController (an FMU's has
    the build's hash: tests/test_fmu_semantics.py) and its base runs on the host's pythonfmu."""
    import pythonfmu

    assert fmu.PREFIX == "_LegController" and fmu.MODEL_NAME == "LegController"
    assert fmu.base.PREFIX is None and fmu.base.Fmi2Slave is pythonfmu.Fmi2Slave

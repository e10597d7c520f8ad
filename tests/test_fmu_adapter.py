"""The FMU adapters (fmu_src/fmu_base.py, fmu_src/LegController/leg_controller_fmu.py) run in-process.

pythonfmu's binary creates the adapter's Fmi2Slave subclass and calls its methods
(set_real, get_real, get_boolean, do_step, exit_initialization_mode, _get_fmu_state, ...);
here the tests call the same methods on the same class, imported from the sources, with
no FMU build and no fmpy.  What the binary and the loader (fmu_src/loader/) add, the
statuses, the error state, is tested on the built FMU (tests/test_fmu.py,
tests/test_compliance_*.py).  Imported this way the adapters' functions are the ones that
benchmarks/mutation.py mutates (inside a built FMU they are bundled under private names).

The reference for the outputs is lc_core's LegController driven directly: the adapter
must hand every FMI call to it unchanged.
"""

import importlib
import json
import math
import sys
from pathlib import Path

import pytest
from pythonfmu.enums import Fmi2Status
from test_fmu import SEED, theta_at, thetas
from test_fmu import drive as fmu_drive

import lc_core
from lc_core import LegController as Core
from lc_core import params as P
from lc_core.interface import INPUT_NAMES, REAL_OUTPUTS, STEP_OUTPUTS, TAU_NAMES

ROOT = Path(__file__).resolve().parents[1]
MODEL = "LegController"
PRIVATE = (f"_{MODEL}_fmu_base", f"_{MODEL}_lc_core")        # the adapter's private module names
SOURCES = ("fmu_src", "fmu_src.fmu_base", "fmu_src.LegController", "fmu_src.LegController.leg_controller_fmu")
OK, ERROR = int(Fmi2Status.ok), int(Fmi2Status.error)
NAN, INF = float("nan"), float("inf")


def _ours(name):
    return name.split(".")[0] in PRIVATE or name in SOURCES


def _import_adapter():
    """The adapter module, imported as fmu_src.LegController.leg_controller_fmu; during its import its
    private modules are fmu_src.fmu_base and lc_core (what the FMU bundles as
    _LegController_fmu_base and _LegController_lc_core).  The sys.modules entries of an FMU
    loaded earlier in this process are put back afterwards."""
    saved = {n: sys.modules.pop(n) for n in [n for n in sys.modules if _ours(n)]}
    try:
        base = importlib.import_module("fmu_src.fmu_base")
        sys.modules[PRIVATE[0]] = base
        sys.modules[PRIVATE[1]] = lc_core
        for sub in ("controller", "interface", "params"):
            sys.modules[f"{PRIVATE[1]}.{sub}"] = importlib.import_module(f"lc_core.{sub}")
        module = importlib.import_module("fmu_src.LegController.leg_controller_fmu")
    finally:
        for n in [n for n in sys.modules if n.split(".")[0] in PRIVATE]:
            del sys.modules[n]
        sys.modules.update({n: m for n, m in saved.items() if n.split(".")[0] in PRIVATE})
    for m in (base, module):
        assert Path(m.__file__).resolve().is_relative_to(ROOT / "fmu_src"), m.__file__
    assert module.base is base and module._controller is lc_core.controller
    return module


# Imported once, with the test module: a mutation run's forked test processes inherit it
# (importing the mutated sources takes a second); what runs at import (the class bodies, the
# variable rows of the LegController) is also run inside tests below (Fixed, never_raises).
ADAPTER = _import_adapter()


@pytest.fixture
def fmu():
    return ADAPTER


START = thetas(theta_at((0.03, 0.155)))


class Slave:
    """One instance of the adapter class, called as pythonfmu's binary calls it."""

    def __init__(self, fmu, name="LF", params=None, inputs=None, init=True, start_time=0.0):
        self.m = fmu.LegController(instance_name=name, resources=str(ROOT / "fmu_src"))
        self.vr = self.m.VR
        self.t = start_time
        self.m.setup_experiment(start_time, None, None)
        self.m.enter_initialization_mode()
        if init:
            self.set(**(params or {}))
            self.set(**(inputs or {}))
            self.m.exit_initialization_mode()

    def set(self, **values):
        reals = {n: v for n, v in values.items() if not isinstance(v, bool)}
        bools = {n: v for n, v in values.items() if isinstance(v, bool)}
        if reals:
            self.m.set_real([self.vr[n] for n in reals], [float(v) for v in reals.values()])
        if bools:
            self.m.set_boolean([self.vr[n] for n in bools], list(bools.values()))

    def get(self, *names):
        return self.m.get_real([self.vr[n] for n in names])

    def stance(self):
        return self.m.get_boolean([self.vr["stance"]])[0]

    def outputs(self):
        return tuple(self.get(*REAL_OUTPUTS)) + (self.stance(),)

    def step(self, h=1e-3):
        ok = self.m.do_step(self.t, h)
        if ok:
            self.t += h
        return ok

    def messages(self, since=0):
        return [(int(m.status), m.category, m.msg) for m in self.m.log_queue[since:]]

    def errors(self, since=0):
        return [msg for s, _, msg in self.messages(since) if s == ERROR]


def reference(params=None, inputs=None, start_time=0.0):
    """lc_core's controller started as exitInitializationMode starts it."""
    core = Core(params)
    for n, v in (inputs or {}).items():
        core.u[INPUT_NAMES.index(n)] = float(v)
    core.events.clear()
    core.reset(start_time)
    return core


def core_outputs(core):
    tau = core.get_action()
    values = {"tau[1]": tau[0], "tau[2]": tau[1], "tau[3]": tau[2], "phi": core.phi,
              "r_ref[1]": core.r_ref[0], "r_ref[2]": core.r_ref[1], "v_ref[1]": core.v_ref[0],
              "v_ref[2]": core.v_ref[1]}
    for j in range(3):
        values[f"theta_ref[{j + 1}]"] = core.theta_ref[j]
        values[f"dtheta_ref[{j + 1}]"] = core.dtheta_ref[j]
    return tuple(float(values[n]) for n in REAL_OUTPUTS) + (core.stance,)


def drive(s, k):
    """tests/test_fmu.py's deterministic closed-loop-like driver, one step (taken)."""
    n0 = len(s.m.log_queue) if isinstance(s, Slave) else 0
    out = fmu_drive(s, k)
    assert not isinstance(s, Slave) or not s.errors(n0)
    return out


class Driven:
    """lc_core's controller with the calls of test_fmu.drive (get, set, stance, step, outputs)."""

    def __init__(self, core, t=0.0):
        self.core, self.t = core, t

    def get(self, *names):
        values = dict(zip(REAL_OUTPUTS, core_outputs(self.core)))
        return [values[n] if n in values else self.core.u[INPUT_NAMES.index(n)] for n in names]

    def set(self, **values):
        for n, v in values.items():
            self.core.u[INPUT_NAMES.index(n)] = float(v)

    def stance(self):
        return self.core.stance

    def step(self, h=1e-3):
        self.core.step(self.t, h)
        self.t += h

    def outputs(self):
        return core_outputs(self.core)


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
    """The core's readings (a touchdown behind the hip: the C.28 fallback) are logged under
    logReadings, its transitions under logEvents, in the core's order, all with status OK."""
    behind = dict(thetas(theta_at((-0.015, 0.15))), f_n=20.0)
    at_touchdown = {**SEED, "phi_start": 2 * math.pi * (1 - SEED["beta"])}
    core = reference(at_touchdown)
    for n, v in behind.items():
        core.u[INPUT_NAMES.index(n)] = v
    core.reset(0.0)
    s = Slave(fmu, params=at_touchdown, inputs=behind)          # the reading at exitInitializationMode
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


# ------------------------------------------------------------------ lifecycle

def param_cases():
    """(name, value outside its range, value at or just inside its end) for each finite end."""
    for p in P.PARAMETERS:
        if p.kind != "Real":
            continue
        for end, is_open, sign in ((p.lo, p.lo_open, -1), (p.hi, p.hi_open, 1)):
            if math.isfinite(end):
                out = end if is_open else end + sign * 1e-9
                inside = end - sign * 1e-9 if is_open else end
                yield p.name, out, inside


@pytest.mark.parametrize("name, out, inside", list(param_cases()))
def test_parameter_range_at_the_fmu_boundary(fmu, name, out, inside):
    s = Slave(fmu, init=False)
    base = {**SEED, "phi_start": 2 * math.pi, "stance_start": True}
    s.set(**{**base, name: out}, **START)
    s.m.exit_initialization_mode()
    errors = s.errors()
    assert len(errors) == 1 and errors[0].startswith(f"exitInitializationMode: parameter {name} = {out!r} ")
    with pytest.raises(P.ParameterError) as e:
        Core({**base, name: out})
    assert errors[0] == f"exitInitializationMode: {e.value}"
    assert not s.m.initialized and not s.step()
    assert s.errors()[-1] == "doStep called before initialization (exitInitializationMode); discarded"
    # the other end of the boundary is taken (where the parameter relations allow it)
    try:
        Core({**base, name: inside})
    except P.ParameterError:
        return
    s.set(**{name: inside})
    n0 = len(s.messages())
    s.m.exit_initialization_mode()
    assert s.m.initialized and not s.errors(n0) and s.m.core.p[name] == inside


def test_do_step_errors(fmu):
    s = Slave(fmu, params=SEED, inputs=START)
    assert s.step()
    out = s.outputs()
    for h in (0.0, -1e-3, NAN):
        assert not s.m.do_step(s.t, h)
        assert s.errors()[-1] == f"doStep at t = {s.t!r} s: communication step size {h!r} s is not > 0; discarded"
    assert s.m.do_step("x", 1e-3) is False               # an exception is logged, not raised
    assert s.errors()[-1].startswith("doStep: TypeError: ")
    assert s.outputs() == out and s.step()


def test_never_raises_wraps_a_method(fmu):
    base = fmu.base

    class Host:
        def __init__(self):
            self.logged = []

        def error(self, msg):
            self.logged.append(msg)

        @base.never_raises(lambda self, x: (self, x))
        def do_step(self, x):
            if x < 0:
                raise base.ModelError(f"x = {x} < 0")
            return 1.0 / x

        @base.never_raises(lambda self: self)
        def helper(self):
            raise KeyError("k")

        @classmethod
        @base.never_raises(lambda cls, x: (cls, x))
        def on_class(cls, x):
            raise ValueError(x)

        @base.guarded_inline
        def inline(self):
            return "inline"

    h = Host()
    assert h.do_step(4.0) == 0.25 and not h.logged
    assert h.do_step(-1.0) == (h, -1.0) and h.logged == ["doStep: x = -1.0 < 0"]
    assert h.do_step(0.0) == (h, 0.0) and h.logged[1] == "doStep: ZeroDivisionError: float division by zero"
    assert h.helper() is h and h.logged[2] == "helper: KeyError: 'k'"      # a name of no FMI call: as it is
    assert Host.on_class(3) == (Host, 3) and len(h.logged) == 3             # on the class: nothing logged
    assert Host.do_step.__name__ == "do_step" and Host.do_step.never_raises is True
    assert Host.inline.never_raises is True and h.inline() == "inline"
    # a fallback that fails too, or an error() that fails: None, nothing raised
    h.error = None
    assert h.do_step(-1.0) is None


def test_never_raises_logs_the_exception_and_returns_the_fallback(fmu):
    s = Slave(fmu, params=SEED, inputs=START)
    assert s.m.set_real([s.vr["f_n"]], None) is None
    assert s.m.set_integer([0], None) is None
    got = s.m.get_real([s.vr["phi"], None])
    assert len(got) == 2 and all(math.isnan(x) for x in got)
    assert s.m.get_integer([None]) == [0] and s.m.get_boolean([None]) == [False] and s.m.get_string([None]) == [""]
    names = ["setReal", "setInteger", "getReal", "getInteger", "getBoolean", "getString"]
    assert [e.split(":")[0] for e in s.errors()] == names
    assert all(e.split(": ")[1] == "TypeError" for e in s.errors())
    # the classmethods have no instance to log to: the fallback only
    assert fmu.LegController._fmu_state_to_bytes({"x": object()}) == b"{}"
    assert s.step()


def test_lifecycle_calls(fmu):
    s = Slave(fmu, init=False)
    s.m.setup_experiment(1.5, 4, None)
    assert (s.m.start_time, s.m.stop_time) == (1.5, 4.0) and type(s.m.stop_time) is float
    s.m.setup_experiment(0, None, None)
    assert (s.m.start_time, s.m.stop_time) == (0.0, None)
    s.set(**SEED, **START)
    s.m.exit_initialization_mode()
    assert s.m.initialized
    assert s.m.terminate() is None and not s.errors()


def test_subclass_overriding_an_entry_point_is_refused(fmu):
    with pytest.raises(TypeError, match="^Bad.do_step overrides an FMI entry point of FmuModel; implement the hook "
                                        "instead$"):
        class Bad(fmu.base.FmuModel):       # noqa: F841
            def do_step(self, current_time, step_size):
                return True


class Fixed:
    """A fixed-step model on fmu_base (as the plant is): y counts the steps, x is an input."""

    def __new__(cls, fmu, h=0.01):
        base = fmu.base

        class Counter(base.FmuModel):
            MODEL_NAME = "CounterModel"      # pythonfmu's builder names the FMU by modelName
            EVENTS = "Slivers taken"
            READINGS = "None so far"
            VARIABLES = [base.parameter("h", "Real", "s", h, "step"), base.input_var("x", "Real", None, 0.0, "x"),
                         base.output("y", "Real", None, "steps taken"),
                         base.calculated_parameter("rate", "Real", "1/s", "steps per second, 1 / h"),
                         base.parameter("n0", "Integer", None, 0, "the first count")]

            def __init__(self, **kwargs):
                super().__init__(**kwargs)
                self.n = None
                self.slivers = []

            def getter(self, vr, var):
                if var.name == "rate":
                    return lambda: 1.0 / self.value("h")
                return lambda: float(self.n)

            def fixed_step(self):
                return self.value("h")

            def initialize(self):
                self.n = self.value("n0")

            def step(self, t, h):
                if self.input_store()[1] < 0:
                    raise base.ModelError("x < 0")
                self.n += 1

            def sliver_step(self, t, h):
                self.slivers.append((t, h))

            def model_state(self):
                return {"n": self.n, "blob": b"\x00\xff"}

            def restore_model_state(self, state):
                assert state["blob"] == b"\x00\xff"
                self.n = state["n"]

        return Counter(instance_name="c")


def test_fixed_step_model(fmu):
    # without fmi2SetupExperiment: start time 0, no stop time; a sliver is a no-op all the same
    m = Fixed(fmu)
    assert m.modelName == "CounterModel"
    m.exit_initialization_mode()
    assert (m.start_time, m.stop_time, m.n) == (0.0, None, 0)
    assert m.do_step(0.0, 1e-10) and m.n == 0 and m.slivers == [(0.0, 1e-10)]
    m = Fixed(fmu)
    m.set_integer([4], [2])
    assert m.get_integer([4]) == [2] and type(m.value("n0")) is int
    cats = fmu.base.LOG_CATEGORIES
    assert list(m.log_categories) == list(cats)
    assert m.log_categories == {**cats, "logEvents": "Slivers taken", "logReadings": "None so far"}
    m.set_integer([4], [0])
    m.setup_experiment(0.0, 0.0300000001, None)
    m.exit_initialization_mode()
    errors = lambda: [x.msg for x in m.log_queue if x.status == Fmi2Status.error]  # noqa: E731
    assert m.do_step(0.0, 0.01) and m.do_step(0.01, 0.01 * (1 + 0.5e-9))
    assert not m.do_step(0.02, 0.01 * (1 + 2e-9)) and not m.do_step(0.02, 0.005)
    discards = [x for x in m.log_queue if x.status == Fmi2Status.discard]
    assert [x.category for x in discards] == ["logStatusDiscard"] * 2
    assert discards[1].msg == ("doStep at t = 0.02 s: communicationStepSize = 0.005 s is not a whole multiple "
                               "of the fixed step 0.01 s (the parameter comm_step); the step is refused, "
                               "the state is intact")
    assert m.get_real([2]) == [2.0]
    assert m.do_step(0.02, 0.01) and m.get_real([2]) == [3.0]
    # a rounding sliver: taken without a step, wherever it falls (OMSimulator's grid drifts)
    assert m.do_step(0.03, 1e-10) and m.slivers == [(0.03, 1e-10)] and m.get_real([2]) == [3.0]
    event = [x for x in m.log_queue if x.status == Fmi2Status.ok][-1]
    assert (event.category, event.msg) == ("logEvents", (
        "doStep at t = 0.03 s: a sliver step of 1e-10 s (below 1e-06 of the fixed step 0.01 s): taken as a no-op"))
    assert not m.do_step(0.03, 1e-8)                      # too big for a sliver
    assert m.slivers == [(0.03, 1e-10)] and not errors()
    # a whole multiple of the fixed step: that many steps, the inputs held
    assert m.do_step(0.03, 0.03) and m.get_real([2]) == [6.0]
    assert m.do_step(0.06, 0.02 * (1 + 0.5e-9)) and m.get_real([2]) == [8.0]
    assert not m.do_step(0.08, 0.025) and m.get_real([2]) == [8.0]
    assert not any([m.do_step(0.08, x) for x in (float("nan"), float("inf"), -0.01, 0.0)]) and not errors()
    m.set_real([1], [-1.0])
    assert not m.do_step(0.03, 0.01)
    assert errors() == ["doStep at t = 0.03 s: x < 0; discarded"]
    assert m.get_real([3]) == [100.0]
    m.set_real([3], [5.0])
    assert errors()[-1] == "setReal: rate is a calculated parameter and cannot be set; ignored"
    assert m.pending == ["set rate"] and m.get_real([3]) == [100.0]
    assert not m.do_step(0.03, 0.01)
    # bytes in the model's state survive the state and its serialization
    state = m._get_fmu_state()
    data = type(m)._fmu_state_to_bytes(state)
    assert type(m)._fmu_state_from_bytes(data) == state
    m2 = Fixed(fmu)
    m2._set_fmu_state(type(m)._fmu_state_from_bytes(data))
    assert m2.n == 8 and m2.get_real([1, 2]) == [-1.0, 8.0] and m2.initialized
    assert m2.get_integer([4]) == [0] and type(m2.value("n0")) is int


# ------------------------------------------------------------------ FMU state

def walked(fmu, n_transitions=3, extra=37, name="LF", omega_mod=0.8, chi_mod=4.0):
    """An instance after real transitions, with omega_mod and chi_mod set on the way."""
    s = Slave(fmu, name=name, params=SEED, inputs=START)
    k, seen, stance = 0, 0, s.stance()
    while seen < n_transitions:
        if seen == n_transitions - 1 and not s.get("omega_mod")[0]:
            s.set(omega_mod=omega_mod, chi_mod=chi_mod)
        drive(s, k)
        k += 1
        if s.stance() != stance:
            seen, stance = seen + 1, s.stance()
        assert k < 4000
    for _ in range(extra):
        drive(s, k)
        k += 1
    return s, k


@pytest.mark.parametrize("n_transitions, extra", [(1, 5), (2, 0), (3, 37), (4, 120)])
def test_fmu_state_round_trip_same_and_fresh_instance(fmu, n_transitions, extra):
    a, k0 = walked(fmu, n_transitions, extra)
    t0 = a.t
    state = a.m._get_fmu_state()
    data = fmu.LegController._fmu_state_to_bytes(state)
    assert isinstance(data, bytes) and fmu.LegController._fmu_state_to_bytes(state) == data
    # equal states, equal bytes, whatever the order their keys were written in
    assert fmu.LegController._fmu_state_to_bytes(dict(reversed(list(state.items())))) == data
    before = a.outputs()
    after = [drive(a, k0 + i) for i in range(60)]
    for restore in (state, state, fmu.LegController._fmu_state_from_bytes(data)):
        a.m._set_fmu_state(restore)
        a.t = t0
        assert a.outputs() == before
        assert [drive(a, k0 + i) for i in range(60)] == after
    b = Slave(fmu, "B", params={**SEED, "beta": 0.76, "T_sw": 0.3}, inputs=thetas(theta_at((0.0, 0.15))))
    drive(b, 0)
    b.m._set_fmu_state(fmu.LegController._fmu_state_from_bytes(data))
    b.t = t0
    assert b.get("beta", "omega_mod", "chi_mod") == [SEED["beta"], 0.8, 4.0]
    assert fmu.LegController._fmu_state_to_bytes(b.m._get_fmu_state()) == data     # every field restored
    assert b.outputs() == before
    assert [drive(b, k0 + i) for i in range(60)] == after
    assert not a.errors() and not b.errors()


def test_fmu_state_before_initialization_and_with_pending_problems(fmu):
    s = Slave(fmu, init=False, start_time=0.25)
    s.set(**SEED, **START)
    s.m.setup_experiment(0.25, 9.0, None)
    fresh = s.m._get_fmu_state()
    s.m.set_real([s.vr["f_n"]], [NAN])
    pending = s.m._get_fmu_state()
    assert pending["pending"] == ["input f_n = nan is not finite; the previous value is kept"]
    other, _ = walked(fmu, 2, 3, name="other")
    other.m._set_fmu_state(fresh)
    n0 = len(other.messages())
    assert not other.m.initialized and (other.m.start_time, other.m.stop_time) == (0.25, 9.0)
    assert not other.step() and other.errors(n0) == [
        "doStep called before initialization (exitInitializationMode); discarded"]
    other.m.exit_initialization_mode()
    assert other.m.core.t == 0.25 and other.outputs() == core_outputs(reference(SEED, START, 0.25))
    other.m._set_fmu_state(pending)
    other.m.exit_initialization_mode()
    n0 = len(other.messages())
    assert not other.m.do_step(0.25, 1e-3)
    assert other.errors(n0) == ["doStep at t = 0.25 s discarded: input f_n = nan is not finite; the previous "
                                "value is kept"]
    assert other.m.do_step(0.25, 1e-3)


def test_foreign_states_are_refused_and_leave_the_instance_unchanged(fmu):
    s, k = walked(fmu, 2, 11)
    good = s.m._get_fmu_state()
    data = fmu.LegController._fmu_state_to_bytes(good)
    before = fmu.LegController._fmu_state_to_bytes(s.m._get_fmu_state())
    head = "setFMUstate: not an FMU state of LegController (version 1)"
    cases = [
        ({**good, "model": "QuadrupedPlant"}, f"{head}; the instance is unchanged"),
        ({**good, "version": 2}, f"{head}; the instance is unchanged"),
        ([1, 2], f"{head}; the instance is unchanged"),
        (fmu.LegController._fmu_state_from_bytes(b"\x00 not json"),
         f"{head}: the bytes are not a serialized FMU state of LegController; the instance is unchanged"),
        (fmu.LegController._fmu_state_from_bytes(json.dumps({**good, "model": "Other"}).encode()),
         f"{head}: the bytes are not a serialized FMU state of LegController; the instance is unchanged"),
        (fmu.LegController._fmu_state_from_bytes(b"[1]"),
         f"{head}: the bytes are not a serialized FMU state of LegController; the instance is unchanged"),
        ({**good, "values": good["values"][:-1]},
         f"setFMUstate: the state has {len(good['values']) - 1} values, LegController {len(good['values'])}"),
    ]
    for state, msg in cases:
        n0 = len(s.messages())
        assert s.m._set_fmu_state(state) is None
        assert s.errors(n0) == [msg]
        assert fmu.LegController._fmu_state_to_bytes(s.m._get_fmu_state()) == before
    assert fmu.LegController._fmu_state_from_bytes(data) == json.loads(data)
    n0 = len(s.messages())
    s.m._set_fmu_state({**good, "extra": object()})
    assert s.errors(n0) == ["setFMUstate: TypeError: object is not serializable"]
    assert fmu.LegController._fmu_state_to_bytes(s.m._get_fmu_state()) == before
    # a failed getFMUstate gives a state that setFMUstate refuses, with the reason
    core, s.m.core = s.m.core, None
    failed = s.m._get_fmu_state()
    assert failed == {"model": None, "error": "getFMUstate failed"}
    assert s.errors()[-1].startswith("getFMUstate: AttributeError: ")
    s.m.core = core
    s.m._set_fmu_state(failed)
    assert s.errors()[-1] == f"{head}: getFMUstate failed; the instance is unchanged"
    drive(s, k)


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

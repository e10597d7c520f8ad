"""The helpers of the in-process tests of the FMU adapters (tests/test_fmu_adapter_*.py).

pythonfmu's binary creates the adapter's Fmi2Slave subclass and calls its methods
(set_real, get_real, get_boolean, do_step, exit_initialization_mode, _get_fmu_state, ...);
the tests call the same methods on the same class, imported from the sources, with no FMU
build and no fmpy.  What the binary and the loader (fmu_src/loader/) add, the statuses, the
error state, is tested on the built FMU (tests/test_fmu_*.py, tests/test_compliance_*.py).
Imported this way the adapters' functions are the ones that benchmarks/mutation.py mutates
(inside a built FMU they are bundled under private names).

ADAPTER is fmu_src/LegController/leg_controller_fmu.py imported so (with fmu_src/fmu_base.py
as its private base), once, with the first test module that imports this one; the fixture
`fmu` (conftest.py) hands it to the tests.  Slave calls the adapter's methods as pythonfmu's
binary calls them.  The reference for the outputs is lc_core's LegController driven directly
(reference, core_outputs, Driven): the adapter must hand every FMI call to it unchanged.
Fixed is a fixed-step model on fmu_base.
"""

import importlib
import sys
from pathlib import Path

from fmu_support import drive as fmu_drive
from fmu_support import theta_at, thetas
from pythonfmu.enums import Fmi2Status

import lc_core
from lc_core import LegController as Core
from lc_core.interface import INPUT_NAMES, REAL_OUTPUTS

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


# Imported once, with the first test module that imports this one: a mutation run's forked test
# processes inherit it (importing the mutated sources takes a second); what runs at import (the
# class bodies, the variable rows of the LegController) is also run inside tests
# (Fixed, test_fmu_adapter_lifecycle.py's never_raises).
ADAPTER = _import_adapter()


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
    """fmu_support.drive, the deterministic closed-loop-like driver of tests/test_fmu_*.py, one step (taken)."""
    n0 = len(s.m.log_queue) if isinstance(s, Slave) else 0
    out = fmu_drive(s, k)
    assert not isinstance(s, Slave) or not s.errors(n0)
    return out


class Driven:
    """lc_core's controller with the calls of fmu_support.drive (get, set, stance, step, outputs)."""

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


class Fixed:
    """A fixed-step model on fmu_base (as the plant is): y counts the steps, x is an input."""

    def __new__(cls, fmu, h=0.01, variable=False):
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
                self.calls = []          # (t, h) of each step

            def getter(self, vr, var):
                if var.name == "rate":
                    return lambda: 1.0 / self.value("h")
                return lambda: float(self.n)

            def fixed_step(self):
                return None if variable else self.value("h")

            def initialize(self):
                self.n = self.value("n0")

            def step(self, t, h):
                if self.input_store()[1] < 0:
                    raise base.ModelError("x < 0")
                self.n += 1
                self.calls.append((t, h))

            def sliver_step(self, t, h):
                self.slivers.append((t, h))

            def model_state(self):
                return {"n": self.n, "blob": b"\x00\xff"}

            def restore_model_state(self, state):
                assert state["blob"] == b"\x00\xff"
                self.n = state["n"]

        return Counter(instance_name="c")

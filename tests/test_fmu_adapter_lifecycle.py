"""The FMU adapters (fmu_src/fmu_base.py, fmu_src/LegController/leg_controller_fmu.py) run in-process:
the lifecycle (parameter ranges at the FMU boundary, doStep, never-raise, a fixed-step model).

The adapter's methods are called as pythonfmu's binary calls them (fmu_adapter_support.py), the
outputs compared with lc_core's LegController driven directly.
"""

import math

import pytest
from fmu_adapter_support import NAN, START, Fixed, Slave
from fmu_support import SEED
from pythonfmu.enums import Fmi2Status

from lc_core import LegController as Core
from lc_core import params as P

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


def test_a_whole_multiple_steps_the_model_at_each_fixed_step(fmu):
    """n fixed steps at t, t + h, ..., each of size h; late in a long run the tolerance grows
    with the rounding an accumulated t += h grid gathers (eps t^2 / h), so a step of
    h (1 + 1e-7) at t = 1000 s is h, and the same step at t = 1 s is refused."""
    m = Fixed(fmu)
    m.exit_initialization_mode()
    assert m.do_step(0.03, 0.03) and m.calls == [(0.03, 0.01), (0.04, 0.01), (0.05, 0.01)]
    assert m.do_step(1000.0, 0.01 * (1 + 1e-7)) and m.calls[-1] == (1000.0, 0.01 * (1 + 1e-7))
    assert not m.do_step(1.0, 0.01 * (1 + 1e-7))


def test_a_sliver_of_a_variable_step_model_names_the_absolute_bound(fmu):
    m = Fixed(fmu, variable=True)
    m.exit_initialization_mode()
    assert m.do_step(0.5, 1e-10) and m.slivers == [(0.5, 1e-10)] and m.calls == []
    event = [x for x in m.log_queue if x.status == Fmi2Status.ok][-1]
    assert event.msg == "doStep at t = 0.5 s: a sliver step of 1e-10 s (below 1e-09 s): taken as a no-op"
    assert m.do_step(0.5, 0.0123) and m.calls == [(0.5, 0.0123)]        # any other size: one step

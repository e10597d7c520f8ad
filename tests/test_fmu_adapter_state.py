"""The FMU adapters (fmu_src/fmu_base.py, fmu_src/LegController/leg_controller_fmu.py) run in-process:
the FMU state (round trips, before initialization, foreign states).

The adapter's methods are called as pythonfmu's binary calls them (fmu_adapter_support.py), the
outputs compared with lc_core's LegController driven directly.
"""

import json

import pytest
from fmu_adapter_support import NAN, START, Slave, core_outputs, drive, reference
from fmu_support import SEED, theta_at, thetas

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

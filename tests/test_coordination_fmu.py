"""Coordination.fmu (fmu_src/coordination_fmu.py over lc_core.coordination): what the compliance
suite (tests/test_compliance_*.py, which runs its generic checks on it as one FmuCase: schema,
fmpy validate, hosts, lifecycle, build) does not check for this model: units/ranges/
variability, the declared ModelStructure against perturbation (Outputs and InitialUnknowns),
the outputs against the rules' core over a run (with tunable changes), the FMU state (get/set,
serialized into another instance), bad inputs and parameters (fmi2Error with a logged
message), the C host under an empty environment against the core, libcosim and Ecos.

Every expected value is the core's (lc_core.coordination.Coordination) for the same inputs.
"""

import itertools
import json
import math
import subprocess
import sys
from pathlib import Path

import compliance_fmus as cs
import pytest

from lc_core.coordination import CONTRA_OF, DEFAULTS, HIND_OF, PARAMETERS, Coordination
from lc_core.interface import COORDINATION_LEG_INPUTS, COORDINATION_LEG_OUTPUTS, LEGS

ROOT = Path(__file__).resolve().parents[1]
IDENT = "Coordination"
OUTPUTS = [f"{leg}.{o}" for leg in LEGS for o in COORDINATION_LEG_OUTPUTS]
STANCES = [f"{leg}.stance" for leg in LEGS]
PHIS = [f"{leg}.phi" for leg in LEGS]
PHI_AEP = 2 * math.pi * (1 - DEFAULTS["beta"])
# every term on (the defaults leave the contralateral term and rule 3 off)
ALL_TERMS = {"chi_swing": 4.0, "chi_touchdown": 6.0, "window_touchdown": 1.2, "omega_swing": 2.0,
             "chi_contra": 3.0, "chi_descend": 5.0}


@pytest.fixture(scope="module")
def fmu(tmp_path_factory):
    """Coordination.fmu built in a fresh interpreter (`python build_fmu.py --coordination`)."""
    out = tmp_path_factory.mktemp("coordination")
    proc = subprocess.run([sys.executable, str(ROOT / "build_fmu.py"), "--coordination", "--out", str(out)],
                          capture_output=True, text=True, cwd=str(ROOT), timeout=300)
    assert proc.returncode == 0, proc.stderr
    return out / f"{IDENT}.fmu"


@pytest.fixture(scope="module")
def unzipped(fmu, tmp_path_factory):
    return cs.extract(fmu, tmp_path_factory.mktemp("coordination_x"))


@pytest.fixture(scope="module")
def md(unzipped):
    from fmpy import read_model_description
    return read_model_description(str(unzipped / "modelDescription.xml"))


@pytest.fixture(scope="module")
def vr(md):
    return {v.name: v.valueReference for v in md.modelVariables}


class Instance:
    """One fmpy instance with its own logger (cosim.masters.banks.logger_callbacks)."""

    def __init__(self, md, unzipped, name="coordination"):
        from fmpy.fmi2 import FMU2Slave

        from cosim.masters.banks import logger_callbacks

        self.messages = {}
        self._cb = logger_callbacks(self.messages)
        self.f = FMU2Slave(guid=md.guid, unzipDirectory=str(unzipped), modelIdentifier=IDENT, instanceName=name)
        self.f.instantiate(loggingOn=True, callbacks=self._cb)
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.types = {v.name: v.type for v in md.modelVariables}
        self.name = name

    def set(self, values):
        for n, v in values.items():
            (self.f.setBoolean if self.types[n] == "Boolean" else self.f.setReal)([self.vr[n]], [v])

    def outputs(self):
        return dict(zip(OUTPUTS, self.f.getReal([self.vr[n] for n in OUTPUTS])))

    def start(self, params=None, inputs=None):
        self.f.setupExperiment(startTime=0.0)
        self.f.enterInitializationMode()
        self.set({**(params or {}), **(inputs or {})})
        self.f.exitInitializationMode()

    def log(self):
        return self.messages.get(self.name, [])

    def free(self):
        self.f.freeInstance()


def core_outputs(params, inputs):
    """The core's outputs for FMU-named inputs {LF.stance: .., LF.phi: ..}, as {LF.chi_mod: ..}."""
    c = Coordination(params)
    c.set_inputs(stance={leg: inputs[f"{leg}.stance"] for leg in LEGS},
                 phi={leg: inputs[f"{leg}.phi"] for leg in LEGS})
    omega, chi = c.outputs()
    return {f"{leg}.{o}": d[leg] for leg in LEGS for o, d in zip(COORDINATION_LEG_OUTPUTS, (omega, chi))}


def inputs_at(k):
    """A deterministic input sequence: every stance pattern, hind phases inside and outside
    rule 2's window, exact doubles."""
    pattern = (k // 7) % 16
    out = {}
    for i, leg in enumerate(LEGS):
        stance = bool((pattern >> i) & 1)
        out[f"{leg}.stance"] = stance
        # in stance: phi_AEP + s, s sweeping rule 2's window and beyond; in swing: below phi_AEP
        out[f"{leg}.phi"] = PHI_AEP + 0.05 * ((k + 5 * i) % 40) if stance else 0.03 * ((k + 3 * i) % 50)
    return out


def configurations():
    """Input configurations covering every stance pattern, the hind phases inside rule 2's window."""
    for pattern in itertools.product((True, False), repeat=4):
        inputs = {}
        for leg, st in zip(LEGS, pattern):
            inputs[f"{leg}.stance"] = st
            inputs[f"{leg}.phi"] = PHI_AEP + 0.3 if st else 0.7
        yield inputs


# ------------------------------------------------------------------ the modelDescription
def test_variables_units_ranges_and_variability(md):
    by = {v.name: v for v in md.modelVariables}
    units = {u.name for u in md.unitDefinitions}
    assert all(v.description for v in md.modelVariables)
    assert [n for n, v in by.items() if v.causality == "input"] == [
        f"{leg}.{i}" for leg in LEGS for i in COORDINATION_LEG_INPUTS]
    assert [n for n, v in by.items() if v.causality == "output"] == OUTPUTS
    for leg in LEGS:
        assert by[f"{leg}.stance"].type == "Boolean" and by[f"{leg}.stance"].variability == "discrete"
        assert by[f"{leg}.phi"].unit == "rad"
        assert by[f"{leg}.omega_mod"].unit == "rad/s" and by[f"{leg}.chi_mod"].unit == "N"
    for p in PARAMETERS:
        v = by[p.name]
        assert v.causality == "parameter" and v.type == p.kind
        assert v.variability == ("fixed" if p.name == "beta" else "tunable"), p.name
        if p.kind == "Real":
            assert v.unit == p.unit and v.unit in units
            assert float(v.start) == p.start
            assert float(v.min) == p.lo and float(v.max) == p.hi, p.name
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate


def declared(md, section):
    unknowns = md.outputs if section == "Outputs" else md.initialUnknowns
    return {u.variable.name: {d.name for d in u.dependencies} for u in unknowns}


def test_declared_feedthrough_is_the_union_of_the_rules(md):
    """Stated from the rules (lc_core.coordination): ipsilateral hind -> fore (rules 1, 2, 3),
    fore -> hind (the descending term), the contralateral partner (contralateral term); a hind
    leg's omega_mod depends on nothing."""
    decl = declared(md, "Outputs")
    for fore, hind in HIND_OF.items():
        assert decl[f"{fore}.chi_mod"] == {f"{hind}.stance", f"{hind}.phi", f"{CONTRA_OF[fore]}.stance"}
        assert decl[f"{fore}.omega_mod"] == {f"{hind}.stance", f"{fore}.stance"}
        assert decl[f"{hind}.chi_mod"] == {f"{CONTRA_OF[hind]}.stance", f"{fore}.stance"}
        assert decl[f"{hind}.omega_mod"] == set()


def _observed(inst, inputs):
    """{output: inputs whose change (a Boolean flipped, phi moved by 1e-3) changes it}, no doStep."""
    found = {o: set() for o in OUTPUTS}
    inst.set(inputs)
    base = inst.outputs()
    for name, v in inputs.items():
        inst.set({name: (not v) if isinstance(v, bool) else v + 1e-3})
        pert = inst.outputs()
        inst.set({name: v})
        for o in OUTPUTS:
            if pert[o] != base[o]:
                found[o].add(name)
    assert inst.outputs() == base
    return found


@pytest.mark.parametrize("params, exact", [(ALL_TERMS, True), ({}, False)], ids=["all-terms", "defaults"])
def test_output_dependencies_match_perturbation(md, unzipped, params, exact):
    """Perturb every input over every stance pattern, without a doStep: an output that changes
    declares the input; with every term on, exactly the declared ones change (the union is
    exact); with the defaults (no contralateral term, no rule 3) a subset."""
    decl = declared(md, "Outputs")
    inst = Instance(md, unzipped)
    try:
        inst.start(params)
        observed = {o: set() for o in OUTPUTS}
        for k, inputs in enumerate(configurations()):
            for o, names in _observed(inst, inputs).items():
                observed[o] |= names
                assert names <= decl[o], (o, names - decl[o])
            inst.f.doStep(k * 1e-3, 1e-3)          # each step where the last one ended
    finally:
        inst.free()
    if exact:
        assert observed == decl
    else:
        assert all(observed[f"{leg}.omega_mod"] == set() for leg in LEGS)
        for fore, hind in HIND_OF.items():
            assert observed[f"{fore}.chi_mod"] == {f"{hind}.stance", f"{hind}.phi"}
            assert observed[f"{hind}.chi_mod"] == set()
    kinds = {u.variable.name: set(u.dependenciesKind or []) for u in md.outputs}
    assert all(k <= {"dependent"} for k in kinds.values())


def test_initial_unknown_dependencies_match_initialization(md, unzipped):
    """In Initialization Mode the outputs are computed from the current parameters and inputs;
    perturbing each known there changes exactly the declared initial unknowns (every term on)."""
    decl = declared(md, "InitialUnknowns")
    assert set(decl) == set(OUTPUTS)
    observed = {o: set() for o in OUTPUTS}
    inst = Instance(md, unzipped)
    try:
        for inputs in configurations():
            inst.f.reset()
            inst.f.setupExperiment(startTime=0.0)
            inst.f.enterInitializationMode()
            settings = {**ALL_TERMS, "beta": DEFAULTS["beta"], "enabled": True, **inputs}
            inst.set(settings)
            base = inst.outputs()
            assert base == core_outputs({k: v for k, v in settings.items() if "." not in k}, inputs)
            for name, v in settings.items():
                pert_v = (not v) if isinstance(v, bool) else v * (1 + 1e-3) + 1e-3
                inst.set({name: pert_v})
                pert = inst.outputs()
                inst.set({name: v})
                for o in OUTPUTS:
                    if pert[o] != base[o]:
                        observed[o].add(name)
                        assert name in decl[o], f"initial {o} changes with {name} but does not declare it"
            inst.f.exitInitializationMode()
            assert inst.outputs() == base
    finally:
        inst.free()
    assert observed == decl


# ------------------------------------------------------------------ behaviour
def test_outputs_follow_the_rules_over_a_run_with_tunable_changes(md, unzipped):
    """400 steps of inputs covering every stance pattern and rule 2's window: the outputs equal
    the core's for the same inputs bit for bit, also after tunable parameters change between
    steps (rule 3 and the contralateral term switched on at step 150, the coordination
    switched off at step 300)."""
    params = dict(DEFAULTS)
    inst = Instance(md, unzipped)
    seen = set()
    try:
        inst.start({}, inputs_at(0))
        for k in range(400):
            if k == 150:
                change = {"omega_swing": 1.5, "chi_contra": 2.5}
                inst.set(change)
                params.update(change)
            if k == 300:
                inst.set({"enabled": False})
                params["enabled"] = False
            inputs = inputs_at(k)
            inst.set(inputs)
            got = inst.outputs()
            assert got == core_outputs(params, inputs), k
            seen.add(tuple(got.values()))
            inst.f.doStep(k * 1e-3, 1e-3)
        assert not inst.log()
    finally:
        inst.free()
    assert len(seen) > 100, "the run should exercise the rules"


def test_fmu_state_round_trip_is_exact(md, unzipped, tmp_path):
    """The state (parameters and inputs) restored in the same instance and, serialized, in a
    fresh one with other parameters: the same inputs read back, the same outputs, the same
    outputs for the same later inputs."""
    a, b = Instance(md, unzipped, "a"), Instance(md, unzipped, "b")
    try:
        a.start(ALL_TERMS, inputs_at(3))
        b.start({"chi_swing": 9.0})
        for k in range(40):
            a.set(inputs_at(k))
            a.f.doStep(k * 1e-3, 1e-3)
        ins = [a.vr[n] for n in PHIS]
        sts = [a.vr[n] for n in STANCES]
        snapshot = (a.f.getReal(ins), a.f.getBoolean(sts), a.outputs())
        state = a.f.getFMUstate()

        def future(inst):
            rows = []
            for k in range(40, 80):
                inst.set(inputs_at(k))
                rows.append(inst.outputs())
                inst.f.doStep(k * 1e-3, 1e-3)
            return rows

        first = future(a)
        a.set({"chi_swing": 1.0, "LF.phi": 0.1})
        a.f.setFMUstate(state)
        assert (a.f.getReal(ins), a.f.getBoolean(sts), a.outputs()) == snapshot
        assert future(a) == first
        data = a.f.serializeFMUstate(state)
        b.f.setFMUstate(b.f.deSerializeFMUstate(data))
        assert (b.f.getReal(ins), b.f.getBoolean(sts), b.outputs()) == snapshot
        assert future(b) == first
        a.f.freeFMUstate(state)
    finally:
        a.free()
        b.free()


@pytest.mark.parametrize("case", ["nan phi", "inf phi in init", "bad parameter", "bad tunable", "fixed beta",
                                  "set output"])
def test_bad_inputs_and_parameters_get_fmi2Error_and_a_message(md, unzipped, case):
    from fmpy.fmi1 import FMICallException

    inst = Instance(md, unzipped)
    f, vr = inst.f, inst.vr
    calls = {  # (in Initialization Mode?, call, message)
        "nan phi": (False, lambda: f.setReal([vr["LH.phi"]], [float("nan")]),
                    "input LH.phi = nan is not finite; the previous value is kept"),
        "inf phi in init": (True, lambda: f.setReal([vr["RF.phi"]], [float("inf")]),
                            "input RF.phi = inf is not finite"),
        "bad parameter": (True, lambda: (f.setReal([vr["chi_swing"]], [-1.0]), f.exitInitializationMode()),
                          "parameter chi_swing = -1.0 is outside its range [0, 100]"),
        "bad tunable": (False, lambda: f.setReal([vr["window_touchdown"]], [7.0]),
                        "parameter window_touchdown = 7.0 is outside its range"),
        "fixed beta": (False, lambda: f.setReal([vr["beta"]], [0.7]), "beta is a fixed parameter"),
        "set output": (False, lambda: f.setReal([vr["LF.chi_mod"]], [1.0]), "LF.chi_mod is an output"),
    }
    in_init, call, text = calls[case]
    try:
        f.setupExperiment(startTime=0.0)
        f.enterInitializationMode()
        if not in_init:
            f.exitInitializationMode()
        with pytest.raises(FMICallException) as info:
            call()
        assert info.value.status == 3                      # fmi2Error
        assert any(text in m for m in inst.log()), (text, inst.log())
    finally:
        inst.free()


# ------------------------------------------------------------------ other hosts
def _c_script(md, vr, state_file):
    params = {"chi_contra": 2.0, "omega_swing": 1.0}
    lines = ["load Coordination", f"instantiate 0 coord {md.guid} 0", "setup 0 0", "enter 0",
             "set_real 0 " + " ".join(f"{vr[n]} {v!r}" for n, v in params.items()), "exit 0"]
    expected = []
    for k in range(30):
        inputs = inputs_at(k)
        lines.append("set_bool 0 " + " ".join(f"{vr[n]} {int(inputs[n])}" for n in STANCES))
        lines.append("set_real 0 " + " ".join(f"{vr[n]} {inputs[n]!r}" for n in PHIS))
        lines.append("get_real 0 " + " ".join(str(vr[n]) for n in OUTPUTS))
        lines.append(f"step 0 {k * 1e-3!r} 0.001")
        expected.append([core_outputs({**DEFAULTS, **params}, inputs)[n] for n in OUTPUTS])
    lines += ["get_state 0 0", f"serialize 0 0 {state_file}", "terminate 0", "free 0"]
    return lines, expected


def test_c_host_under_an_empty_environment(md, vr, unzipped, tmp_path):
    """A C program without Python (env -i): the loader starts the recorded interpreter; the
    outputs are the core's; the state serialized there continues in fmpy."""
    state = tmp_path / "state.bin"
    lines, expected = _c_script(md, vr, state)
    run = cs.run_c_host(lines, directory=unzipped, env={}).check()
    bad = [ln for ln in run.lines if ln[1] not in ("OK", "ok")]
    assert not bad, (bad, run.stderr)
    assert run.values() == expected
    inst = Instance(md, unzipped)
    try:
        inst.start()
        inst.f.setFMUstate(inst.f.deSerializeFMUstate(state.read_bytes()))
        last = inputs_at(29)
        assert inst.f.getReal([vr[n] for n in PHIS]) == [last[n] for n in PHIS]
        assert list(inst.outputs().values()) == expected[-1]
    finally:
        inst.free()


_ENGINE = r'''
import json, sys
fmu, engine, vr, init, outputs = sys.argv[1], sys.argv[2], json.loads(sys.argv[3]), json.loads(sys.argv[4]), \
    json.loads(sys.argv[5])
rows = []
if engine == "libcosim":
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave
    ex = CosimExecution.from_step_size(step_size=1_000_000)
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    i = ex.add_local_slave(CosimLocalSlave(fmu_path=fmu, instance_name="coordination"))
    for name, v in init.items():
        (ex.boolean_initial_value if isinstance(v, bool) else ex.real_initial_value)(i, vr[name], v)
    for k in range(5):
        assert ex.step(1), ex.status()
        rows.append(list(map(float, obs.last_real_values(i, [vr[n] for n in outputs]))))
else:
    from ecospy import EcosSimulation, EcosSimulationStructure
    ss = EcosSimulationStructure()
    ss.add_model("coordination", fmu)
    ss.add_parameter_set("initial", {f"coordination::{n}": v for n, v in init.items()})
    sim = EcosSimulation(structure=ss, step_size=0.001)
    assert sim.init(parameter_set="initial")
    for k in range(5):
        sim.step(1)
        rows.append([sim.get_real(f"coordination::{n}") for n in outputs])
    sim.terminate(); sim.free(); ss.free()
print("ROWS", json.dumps(rows))
'''


@pytest.mark.parametrize("engine", ["libcosim", "ecos"])
def test_libcosim_and_ecos_run_it(fmu, vr, engine):
    """Loaded by libcosim (FMI Library) and Ecos, each in its own process, with initial values
    that make every term act: the outputs are the core's."""
    init = {**ALL_TERMS, "LF.stance": False, "LF.phi": 0.4, "RF.stance": True, "RF.phi": PHI_AEP + 1.0,
            "LH.stance": False, "LH.phi": 0.2, "RH.stance": True, "RH.phi": PHI_AEP + 0.3}
    proc = subprocess.run([sys.executable, "-c", _ENGINE, str(fmu), engine, json.dumps(vr), json.dumps(init),
                           json.dumps(OUTPUTS)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    rows = json.loads(next(ln for ln in proc.stdout.splitlines() if ln.startswith("ROWS "))[5:])
    expected = core_outputs({**DEFAULTS, **ALL_TERMS}, init)
    # rule 1 and 3 on LF, rule 2 and the contralateral term on RF, the contralateral term on RH,
    # the descending term on LH (LF swings)
    assert {n for n, v in expected.items() if v != 0.0} == {"LF.omega_mod", "LF.chi_mod", "RF.chi_mod",
                                                            "RH.chi_mod", "LH.chi_mod"}
    assert rows == [[expected[n] for n in OUTPUTS]] * 5


# ------------------------------------------------------------------ the scenario's section
def test_scenario_coordination_keys_default_to_the_core_and_are_checked():
    """[coordination]: the rules' parameters as keys, defaults the core's (not repeated in
    default_scenario.toml), --set coordination.NAME=VALUE, every bad value reported at once,
    beta from the hind legs' controller beta (one value)."""
    from cosim.scenario.model import Scenario, ScenarioError

    sc = Scenario.load(None, ["inhibition.enabled=false", "coordination.enabled=true"])
    params = sc.coordination_params()
    assert params == {**DEFAULTS, "enabled": True, "beta": sc.controller.beta}
    assert Scenario.load(None, []).coordination.enabled is False
    sc = Scenario.load(None, ["coordination.enabled=true", "coordination.chi_swing=5", "beta=0.7"])
    assert sc.coordination_params()["chi_swing"] == 5.0 and sc.coordination_params()["beta"] == 0.7
    with pytest.raises(ScenarioError) as e:
        Scenario.load(None, ["coordination.chi_swing=-1", "coordination.window_touchdown=7",
                             "coordination.enabled=1", "coordination.nonsense=2"])
    text = str(e.value)
    for word in ("coordination.chi_swing", "coordination.window_touchdown", "coordination.enabled",
                 "coordination.nonsense"):
        assert word in text, word
    with pytest.raises(ScenarioError, match="one beta for the hind legs"):
        Scenario.load(None, ["controller.LH.beta=0.7"]).coordination_params()

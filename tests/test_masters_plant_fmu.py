"""The whole robot as FMUs: QuadrupedPlant.fmu.

- the plant FMU: its interface, the declared initial dependencies checked by perturbation, no feedthrough, private
  module names, one PyBullet client per instance (instantiate .. freeInstance), a clear
  failure without pybullet (what every FMU shares is in tests/test_compliance_*.py);
- Initialization Mode: the outputs there are the settled robot's, for the current
  parameters (prepared again after a parameter changed, as a fresh instance prepares it),
  and leaving it changes none; an FMU state taken there, fmi2Reset, an invalid parameter.


The FMUs (LegController.fmu, QuadrupedPlant.fmu, Coordination.fmu) and the 2 s walk's SSP are
built once per module by the fixture `built` (conftest.py).
"""

import math
import re
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from masters_support import _connections

from lc_core.interface import LEGS


@pytest.fixture(scope="module")
def plant_md(built):
    from fmpy import read_model_description
    return read_model_description(str(built["plant"]))


@pytest.fixture(scope="module")
def plant_dir(built, tmp_path_factory):
    from fmpy import extract
    return extract(str(built["plant"]), unzipdir=str(tmp_path_factory.mktemp("plant_x")))


def _instance(md, unzipdir, name="plant"):
    from fmpy.fmi2 import FMU2Slave

    from cosim.masters.ssp.fmpy_loop import fmpy_logger as _fmpy_logger

    _fmpy_logger()     # a logger that outlives every FMUBank (fmpy routes all messages to the last one)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier="QuadrupedPlant", instanceName=name)
    fmu.instantiate()
    return fmu


# ------------------------------------------------------------------ the plant FMU
def test_plant_fmu_describes_its_interface(built, plant_md):
    """The plant's own interface; validation, units, descriptions, the ModelStructure's
    completeness, the reproducible build and the FMU state are checked for every FMU by the
    compliance suite (tests/test_compliance_*.py)."""
    md = plant_md
    assert md.coSimulation.modelIdentifier == "QuadrupedPlant"
    assert "pybullet" in md.description
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    assert not md.coSimulation.canHandleVariableCommunicationStepSize    # a fixed step: whole multiples of comm_step
    assert float(md.defaultExperiment.stepSize) == float(next(v.start for v in md.modelVariables
                                                              if v.name == "comm_step"))
    by_causality = {}
    for v in md.modelVariables:
        by_causality.setdefault(v.causality, []).append(v.name)
    pushes = [f"push.{n}[{j}]" for n in ("force", "point") for j in (1, 2, 3)] + ["push.trunk_frame"]
    assert len(by_causality["input"]) == 12 + 7 and all(n.endswith(("tau[1]", "tau[2]", "tau[3]"))
                                                        for n in by_causality["input"][:12])
    assert by_causality["input"][12:] == pushes
    for name in ("terrain.kind", "terrain.down", "terrain.angle", "terrain.height", "payload.mass"):
        assert name in by_causality["parameter"]
    assert len(by_causality["output"]) == 4 * 12 + 12
    for name in ("comm_step", "substeps", "filter_tau", "release_floor", "settle", "LF.theta_start[1]"):
        assert name in by_causality["parameter"]
    assert by_causality["calculatedParameter"] == ["physics_step"]
    outputs = {u.variable.name for u in md.outputs}
    assert outputs == set(by_causality["output"])
    assert all(u.dependencies == [] for u in md.outputs)       # no direct feedthrough
    initial = {u.variable.name for u in md.initialUnknowns}
    assert initial == set(by_causality["output"]) | {"physics_step"}


def test_plant_fmu_bundles_the_plant_under_private_names(built):
    with zipfile.ZipFile(built["plant"]) as z:
        names = z.namelist()
        slave = z.read("resources/slavemodule.txt").decode().strip()
    prefix = slave[:-len("_quadruped_plant_fmu")]
    assert re.fullmatch(r"_QuadrupedPlant_[0-9a-f]{10}", prefix), slave
    plant_dir = Path(__file__).resolve().parents[1] / "cosim" / "plant"
    bundled = {n.rsplit("/", 1)[1] for n in names if n.startswith(f"resources/{prefix}_cosim/")}
    assert bundled == {p.name for p in plant_dir.glob("*.py")}      # the folder, as it is
    assert "resources/urdf/quadruped.urdf" in names
    # every Python file under the private prefix, none shared with the controller FMU
    assert all(n.startswith(f"resources/{prefix}_") for n in names if n.endswith(".py")), names
    with zipfile.ZipFile(built["controller"]) as z:
        controller = z.namelist()
    assert not set(n for n in names if n.endswith(".py")) & set(controller)


def test_one_physics_client_per_instance_from_instantiate_to_free(plant_md, plant_dir):
    n0 = _connections()
    fmus = [_instance(plant_md, plant_dir, f"p{i}") for i in range(3)]
    assert _connections() == n0 + 3
    fmus[0].setupExperiment(startTime=0.0)
    fmus[0].enterInitializationMode()
    fmus[0].exitInitializationMode()
    fmus[0].doStep(0.0, 0.001)
    fmus[0].reset()                              # a fresh instance, still one client
    assert _connections() == n0 + 3
    for f in fmus:
        f.freeInstance()
    assert _connections() == n0


@pytest.mark.parametrize("settle", [0.0, 0.02])
def test_initial_dependencies_and_no_feedthrough(plant_md, plant_dir, settle):
    """Every Real parameter perturbed in Initialization Mode, without and with the settling:
    the outputs that change declare it (with settle > 0 they depend on the whole preparation)."""
    md = plant_md
    vr = {v.name: v.valueReference for v in md.modelVariables}
    params = [v for v in md.modelVariables if v.causality == "parameter" and v.type == "Real" and v.name != "settle"]
    unknowns = [u.variable for u in md.initialUnknowns if u.variable.causality == "output"]
    declared = {u.variable.name: {d.name for d in u.dependencies} for u in md.initialUnknowns}
    refs = [v.valueReference for v in unknowns]
    fmu = _instance(md, plant_dir)
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.setReal([vr["settle"]], [settle])
        base = fmu.getReal(refs)
        seen = set()
        for p in params:
            start = float(p.start)
            fmu.setReal([p.valueReference], [start + (0.01 if start != 0.0 else 0.001)])
            changed = [v.name for v, a, b in zip(unknowns, base, fmu.getReal(refs)) if a != b]
            fmu.setReal([p.valueReference], [start])
            for name in changed:
                assert p.name in declared[name], f"{name} changed with {p.name}, not declared"
                seen.add((name, p.name))
        assert fmu.getReal(refs) == base            # prepared again for the start values: the same outputs
        if settle:                                  # the settling makes f_n depend on the pose and the law
            assert {("LF.f_n", "LF.theta_start[1]"), ("LF.f_n", "settle_Kp[2]"), ("RH.f_n", "filter_tau"),
                    ("trunk.r[3]", "comm_step")} <= seen
        else:                                       # placed, at rest: f_n = 0 whatever the pose
            assert not any(name.endswith("f_n") for name, _ in seen)
        fmu.exitInitializationMode()
        for k in range(20):
            fmu.setReal([vr[f"{leg}.tau[{j}]"] for leg in LEGS for j in (1, 2, 3)],
                        [0.3] * 12)
            fmu.doStep(k * 0.001, 0.001)
        out = [v.valueReference for v in md.modelVariables if v.causality == "output"]
        before = fmu.getReal(out)
        fmu.setReal([vr["LF.tau[1]"], vr["RH.tau[3]"]], [-1.0, 2.0])      # no step: outputs unchanged
        assert fmu.getReal(out) == before
    finally:
        fmu.freeInstance()


def test_bad_input_gives_fmi2Error_with_a_message(plant_md, plant_dir):
    from fmpy.fmi1 import FMICallException

    from cosim.masters.ssp.fmpy_loop import fmpy_logger as _fmpy_logger

    vr = {v.name: v.valueReference for v in plant_md.modelVariables}
    cases = [  # (in Initialization Mode?, call, message)
        (False, lambda f: f.setReal([vr["LF.tau[1]"]], [float("nan")]), "input LF.tau[1] = nan is not finite"),
        (False, lambda f: f.setReal([vr["settle"]], [1.0]), "settle is a fixed parameter"),
        (False, lambda f: f.setReal([vr["trunk.r[1]"]], [1.0]), "trunk.r[1] is an output"),
        (True, lambda f: f.setReal([vr["comm_step"]], [float("inf")]), "parameter comm_step = inf is not finite"),
        (True, lambda f: (f.setReal([vr["LF.theta_start[2]"]], [0.1]), f.exitInitializationMode()),
         "outside the joint limits"),
    ]
    messages = _fmpy_logger()
    for in_init, call, text in cases:
        fmu = _instance(plant_md, plant_dir)
        try:
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
            if not in_init:
                fmu.exitInitializationMode()
            del messages[:]
            with pytest.raises(FMICallException) as info:
                call(fmu)
            assert info.value.status == 3                  # fmi2Error
            assert any(text in m for m in messages), (text, messages)
        finally:
            fmu.freeInstance()


def test_without_pybullet_instantiation_fails_with_a_clear_message(plant_md, plant_dir):
    code = f"""
import sys
sys.modules["pybullet"] = None           # as if pybullet were not installed
from fmpy.fmi2 import FMU2Slave
fmu = FMU2Slave(guid={plant_md.guid!r}, unzipDirectory={str(plant_dir)!r}, modelIdentifier="QuadrupedPlant",
                instanceName="plant")
try:
    fmu.instantiate()
except Exception as e:
    print("FAILED", e)
"""
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    text = proc.stdout + proc.stderr
    assert "FAILED" in text
    assert "QuadrupedPlant needs the Python package pybullet" in text
    assert "pip install pybullet" in text


# ------------------------------------------------------------------ Initialization Mode
def _weight():
    from cosim.robot import DEFAULT_URDF, load_robot
    return load_robot(DEFAULT_URDF).weight


def _all_outputs(md):
    return [v.valueReference for v in md.modelVariables if v.causality == "output"]


def _names(md):
    return {v.name: v.valueReference for v in md.modelVariables}


def _steps(fmu, vr, n=20):
    """n steps under a fixed torque pattern; the outputs after them."""
    taus = [vr[f"{leg}.tau[{j}]"] for leg in LEGS for j in (1, 2, 3)]
    for k in range(n):
        fmu.setReal(taus, [0.2 * math.sin(0.05 * k + i) for i in range(12)])
        fmu.doStep(k * 0.001, 0.001)


def _prepared(md, unzipdir, settings, name="fresh"):
    """The outputs in Initialization Mode of a fresh instance given `settings` before any read,
    its outputs after the exit and after 20 steps."""
    vr = _names(md)
    fmu = _instance(md, unzipdir, name)
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        for n, v in settings.items():
            fmu.setReal([vr[n]], [v])
        init = fmu.getReal(_all_outputs(md))
        fmu.exitInitializationMode()
        after = fmu.getReal(_all_outputs(md))
        _steps(fmu, vr)
        return init, after, fmu.getReal(_all_outputs(md))
    finally:
        fmu.freeInstance()


def test_leaving_initialization_mode_with_settling_changes_no_output(plant_md, plant_dir):
    """With settle > 0 the outputs read in Initialization Mode are the settled robot's (its
    weight on the feet) and fmi2ExitInitializationMode changes none of them, bit for bit."""
    md, vr = plant_md, _names(plant_md)
    out = _all_outputs(md)
    fmu = _instance(md, plant_dir)
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.setReal([vr["settle"]], [0.5])
        before = fmu.getReal(out)
        assert fmu.getReal(out) == before               # read again: the same preparation
        fmu.exitInitializationMode()
        assert fmu.getReal(out) == before
    finally:
        fmu.freeInstance()
    value = dict(zip([v.name for v in md.modelVariables if v.causality == "output"], before))
    f_n = [value[f"{leg}.f_n"] for leg in LEGS]
    assert all(f > 0.0 for f in f_n), f_n
    assert sum(f_n) == pytest.approx(_weight(), rel=0.02), (f_n, _weight())
    assert abs(value["trunk.v[3]"]) < 1e-3                  # at rest again


def test_a_parameter_set_after_a_read_in_initialization_mode_prepares_again(plant_md, plant_dir):
    """A read, then a parameter set (allowed in Initialization Mode), then a read: the outputs
    are those of the new values, bit for bit those of an instance given them before its first
    read (a preparation made again starts from a fresh physics world), and so are its outputs
    after the exit and after 20 steps."""
    md, vr = plant_md, _names(plant_md)
    names = [v.name for v in md.modelVariables if v.causality == "output"]
    out = _all_outputs(md)
    settled = {"settle": 0.3}
    turned = {"settle": 0.3, "LF.theta_start[1]": 0.5}
    fresh_settled = _prepared(md, plant_dir, settled, "fresh1")
    fresh_turned = _prepared(md, plant_dir, turned, "fresh2")
    fmu = _instance(md, plant_dir)
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        placed = dict(zip(names, fmu.getReal(out)))               # settle = 0: placed, at rest
        assert [placed[f"{leg}.f_n"] for leg in LEGS] == [0.0] * 4
        fmu.setReal([vr["settle"]], [0.3])
        assert fmu.getReal(out) == fresh_settled[0]                # settled now
        assert sum(fresh_settled[0][names.index(f"{leg}.f_n")] for leg in LEGS) == pytest.approx(_weight(), rel=0.02)
        fmu.setReal([vr["LF.theta_start[1]"]], [0.5])              # another start pose, over a settled world
        turned_init = dict(zip(names, fmu.getReal(out)))
        assert list(turned_init.values()) == fresh_turned[0]
        assert turned_init["LF.theta[1]"] != dict(zip(names, fresh_settled[0]))["LF.theta[1]"]
        fmu.exitInitializationMode()
        assert fmu.getReal(out) == fresh_turned[0] == fresh_turned[1]
        _steps(fmu, vr)
        assert fmu.getReal(out) == fresh_turned[2]
    finally:
        fmu.freeInstance()


def test_an_fmu_state_taken_in_initialization_mode_holds_the_preparation(plant_md, plant_dir):
    """fmi2GetFMUstate after a read in Initialization Mode; a parameter changed and read; the
    state set (and one serialized and read back): the outputs are those of the state's values,
    the exit changes none, and the run after it is a fresh instance's."""
    md, vr = plant_md, _names(plant_md)
    out = _all_outputs(md)
    settled = {"settle": 0.3}
    fresh = _prepared(md, plant_dir, settled, "fresh")
    fmu = _instance(md, plant_dir)
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.setReal([vr["settle"]], [0.3])
        assert fmu.getReal(out) == fresh[0]
        state = fmu.getFMUstate()
        serialized = fmu.serializeFMUstate(state)
        fmu.setReal([vr["settle"]], [0.1])
        assert fmu.getReal(out) != fresh[0]
        fmu.setFMUstate(state)
        assert fmu.getReal([vr["settle"]]) == [0.3]
        assert fmu.getReal(out) == fresh[0]
        fmu.setReal([vr["LF.theta_start[1]"]], [0.5])
        assert fmu.getReal(out) != fresh[0]
        fmu.setFMUstate(fmu.deSerializeFMUstate(serialized))
        assert fmu.getReal(out) == fresh[0]
        fmu.exitInitializationMode()
        assert fmu.getReal(out) == fresh[1]
        _steps(fmu, vr)
        assert fmu.getReal(out) == fresh[2]
        fmu.freeFMUstate(state)
    finally:
        fmu.freeInstance()


def test_reset_and_an_invalid_parameter_in_initialization_mode(plant_md, plant_dir):
    """fmi2Reset drops the preparation with the values (the start values again: settle = 0,
    f_n = 0); an invalid parameter in Initialization Mode makes the read fail with a message
    (fmi2Error, never an exception in the FMU)."""
    from fmpy.fmi1 import FMICallException

    from cosim.masters.ssp.fmpy_loop import fmpy_logger as _fmpy_logger

    md, vr = plant_md, _names(plant_md)
    out = _all_outputs(md)
    f_n = [vr[f"{leg}.f_n"] for leg in LEGS]
    fresh = _prepared(md, plant_dir, {"settle": 0.3}, "fresh")
    messages = _fmpy_logger()
    fmu = _instance(md, plant_dir)
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.setReal([vr["settle"]], [0.3])
        assert fmu.getReal(out) == fresh[0]
        fmu.exitInitializationMode()
        _steps(fmu, vr)
        fmu.reset()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        assert fmu.getReal(f_n) == [0.0] * 4                         # no settling: the start value of settle
        fmu.setReal([vr["settle"]], [0.3])
        assert fmu.getReal(out) == fresh[0]
        fmu.setReal([vr["comm_step"]], [-1.0])
        del messages[:]
        with pytest.raises(FMICallException) as info:
            fmu.getReal(f_n)
        assert info.value.status == 3                               # fmi2Error
        assert any("initial outputs cannot be computed: parameter comm_step = -1.0 s must be > 0" in m
                   for m in messages), messages
        fmu.reset()                       # (after fmi2Error only fmi2Reset or fmi2FreeInstance)
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.setReal([vr["settle"]], [0.3])
        assert fmu.getReal(out) == fresh[0]
        fmu.exitInitializationMode()
        assert fmu.getReal(out) == fresh[1]
    finally:
        fmu.freeInstance()

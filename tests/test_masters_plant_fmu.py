"""The whole robot as FMUs: QuadrupedPlant.fmu.

- the plant FMU: its interface, the declared initial dependencies checked by perturbation, no feedthrough, private
  module names, one PyBullet client per instance (instantiate .. freeInstance), a clear
  failure without pybullet (what every FMU shares is in tests/test_compliance_*.py).


The FMUs (LegController.fmu, QuadrupedPlant.fmu, Coordination.fmu) and the 2 s walk's SSP are
built once per module by the fixture `built` (conftest.py).
"""

import re
import subprocess
import sys
import zipfile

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

    from cosim.fmpy_ssp import fmpy_logger as _fmpy_logger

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
    assert md.coSimulation.canHandleVariableCommunicationStepSize        # whole multiples of comm_step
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
    for f in ("plant.py", "sensor.py", "robot.py"):
        assert f"resources/{prefix}_cosim/{f}" in names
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


def test_initial_dependencies_and_no_feedthrough(plant_md, plant_dir):
    md = plant_md
    vr = {v.name: v.valueReference for v in md.modelVariables}
    params = [v for v in md.modelVariables if v.causality == "parameter" and v.type == "Real"]
    unknowns = [u.variable for u in md.initialUnknowns if u.variable.causality == "output"]
    declared = {u.variable.name: {d.name for d in u.dependencies} for u in md.initialUnknowns}
    refs = [v.valueReference for v in unknowns]
    fmu = _instance(md, plant_dir)
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        base = fmu.getReal(refs)
        for p in params:
            start = float(p.start)
            fmu.setReal([p.valueReference], [start + (0.01 if start != 0.0 else 0.001)])
            changed = [v.name for v, a, b in zip(unknowns, base, fmu.getReal(refs)) if a != b]
            fmu.setReal([p.valueReference], [start])
            for name in changed:
                assert p.name in declared[name], f"{name} changed with {p.name}, not declared"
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

    from cosim.fmpy_ssp import fmpy_logger as _fmpy_logger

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

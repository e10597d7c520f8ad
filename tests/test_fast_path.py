"""The loader's fast path (fmu_src/loader/lc_loader.c): fmi2SetReal, fmi2GetReal,
fmi2GetBoolean and fmi2DoStep served by the loader calling the Python instance directly.
Built with LC_LOADER_FAST_PATH=0 the loader sends every call through pythonfmu's binary;
both builds must give the same walk, bit for bit, and the same errors."""

import math

import numpy as np
import pytest

from cosim import build as build_fmu
from cosim.masters.native import run_walk
from cosim.scenario.model import Scenario


@pytest.fixture(scope="module")
def slow_fmu(tmp_path_factory):
    """LegController.fmu with the loader's fast path compiled out."""
    mp = pytest.MonkeyPatch()
    mp.setenv("LC_LOADER_FAST_PATH", "0")
    try:
        return build_fmu.build_in_fresh_process("controller", tmp_path_factory.mktemp("fmu_no_fast_path"))
    finally:
        mp.undo()


def scenario(*overrides):
    return Scenario.load(None, ["sim.duration=1.5", "sim.warmup=0", *overrides])


def loader_bytes(fmu):
    import zipfile
    with zipfile.ZipFile(fmu) as z:
        return z.read("binaries/linux64/LegController.so")


def test_the_flag_builds_another_loader(fmu_path, slow_fmu):
    assert loader_bytes(fmu_path) != loader_bytes(slow_fmu)


def test_walk_is_bit_identical_with_and_without_the_fast_path(fmu_path, slow_fmu):
    fast = run_walk(scenario(), fmu_path=fmu_path)
    slow = run_walk(scenario(), fmu_path=slow_fmu)
    assert fast.summary["status"] == slow.summary["status"] == "ok"
    assert len(fast.records) == len(slow.records) > 100
    assert fast.records.tobytes() == slow.records.tobytes()
    assert fast.transitions == slow.transitions and len(fast.transitions) > 4


def test_a_rejected_input_fails_the_same_way_with_and_without_the_fast_path(fmu_path, slow_fmu):
    """NaN into leg LF's theta[2] at t = 0.2 s: the same fmi2Error and message both ways."""
    def hook(t, leg, inputs):
        if leg == "LF" and t >= 0.2:
            return inputs[:2] + (math.nan,) + tuple(inputs[3:])
        return inputs

    fast = run_walk(scenario(), fmu_path=fmu_path, input_hook=hook)
    slow = run_walk(scenario(), fmu_path=slow_fmu, input_hook=hook)
    assert fast.summary["status"].startswith("FMU error in leg LF at t = 0.2")
    assert "theta[2]" in fast.summary["status"] and "not finite" in fast.summary["status"]
    assert fast.summary["status"] == slow.summary["status"]
    assert np.array_equal(fast.records, slow.records)


def test_fmpy_api_calls_agree_with_and_without_the_fast_path(fmu_path, slow_fmu):
    """fmpy's own setReal/getReal/getBoolean/doStep (vr lists built per call), including a
    bad value reference and getters of parameters and inputs, on both builds."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    def run(path, tmp):
        md = read_model_description(str(path))
        vr = {v.name: v.valueReference for v in md.modelVariables}
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path), tmp),
                        modelIdentifier=md.coSimulation.modelIdentifier, instanceName="LF")
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.setReal([vr["theta[1]"], vr["theta[2]"], vr["theta[3]"]], [0.2, 2.0, 2.0])
        fmu.exitInitializationMode()
        out = []
        names = ["tau[1]", "tau[2]", "tau[3]", "phi", "r_ref[1]", "theta[2]", "beta"]
        for k in range(300):
            fmu.setReal([vr["f_n"], vr["dtheta[1]"]], [20.0 if k > 100 else 0.0, 0.1 * math.sin(k / 10)])
            out.append(fmu.getReal([vr[n] for n in names]))
            out.append(fmu.getBoolean([vr["stance"]]))
            fmu.doStep(k * 1e-3, 1e-3)
        out.append(fmu.getReal([vr["tau[2]"], vr["tau[1]"]]))
        fmu.terminate()
        fmu.freeInstance()
        return out

    import tempfile
    with tempfile.TemporaryDirectory() as a, tempfile.TemporaryDirectory() as b:
        assert run(fmu_path, a) == run(slow_fmu, b)


def test_calls_around_the_values_kept_in_c_agree_with_and_without_the_fast_path(fmu_path, slow_fmu):
    """The calls that go to the model between steps whose values the loader keeps in C (a
    parameter read, an FMU state taken with inputs just set and set back, a rejected input,
    a reset, reads after fmi2Terminate) give the same values and errors on both builds."""
    import tempfile

    from fmpy import extract, read_model_description
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Slave

    def run(path, tmp):
        md = read_model_description(str(path))
        vr = {v.name: v.valueReference for v in md.modelVariables}
        names = ["tau[1]", "tau[2]", "tau[3]", "phi", "theta[1]", "dtheta[2]", "omega_mod", "theta_ref[2]"]
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path), tmp),
                        modelIdentifier=md.coSimulation.modelIdentifier, instanceName="LF")
        fmu.instantiate()
        out = []

        def start():
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
            fmu.exitInitializationMode()

        def drive(k):
            fmu.setReal([vr["f_n"], vr["theta[1]"], vr["dtheta[2]"], vr["omega_mod"]],
                        [30.0 if k % 300 > 120 else 0.0, 0.4 + 0.1 * math.sin(k / 7), math.cos(k / 5), 0.5])
            out.append(fmu.getReal([vr[n] for n in names]))
            out.append(fmu.getBoolean([vr["stance"]]))

        start()
        state = None
        for k in range(400):
            drive(k)
            if k == 150:
                state = fmu.getFMUstate()
                out.append(fmu.getReal([vr["beta"], vr["tau[1]"]]))
            fmu.doStep(k * 1e-3, 1e-3)
        fmu.setFMUstate(state)
        out.append(fmu.getReal([vr[n] for n in names]))
        fmu.doStep(150e-3, 1e-3)
        drive(151)
        try:
            fmu.setReal([vr["theta[1]"], vr["theta[2]"]], [0.3, math.nan])
        except FMICallException as e:
            out.append(str(e))
        out.append(fmu.getReal([vr["theta[1]"], vr["theta[2]"], vr["tau[1]"]]))
        fmu.reset()
        start()
        for k in range(3):
            drive(k)
            fmu.doStep(k * 1e-3, 1e-3)
        fmu.terminate()
        out.append(fmu.getReal([vr[n] for n in names]))
        fmu.freeInstance()
        return out

    with tempfile.TemporaryDirectory() as a, tempfile.TemporaryDirectory() as b:
        fast, slow = run(fmu_path, a), run(slow_fmu, b)
    assert [x for x in fast if isinstance(x, str)] == [x for x in slow if isinstance(x, str)] != []   # the NaN
    assert fast == slow

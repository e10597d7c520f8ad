"""cosim/thirdparty.py reaches into fmpy's and libcosimpy's internals: it is written for the
versions in its WRITTEN_FOR, and these tests fail, naming the package, on any other one."""

import importlib.metadata

import pytest

from cosim import thirdparty


@pytest.mark.parametrize("package", sorted(thirdparty.WRITTEN_FOR))
def test_installed_version_is_the_one_the_wrapper_was_written_for(package):
    try:
        installed = importlib.metadata.version(package)
    except importlib.metadata.PackageNotFoundError:
        pytest.skip(f"{package} is not installed (optional)")
    assert installed in thirdparty.WRITTEN_FOR[package], (
        f"{package} {installed} is installed, but cosim/thirdparty.py uses its internals as of "
        f"{', '.join(thirdparty.WRITTEN_FOR[package])}: check fmi_function / libcosim_* against "
        f"{package} {installed} and add the version to WRITTEN_FOR")
    assert package not in thirdparty.version_mismatches()


def test_a_version_mismatch_is_named(monkeypatch):
    monkeypatch.setitem(thirdparty.WRITTEN_FOR, "fmpy", ("0.0.0",))
    assert thirdparty.version_mismatches()["fmpy"] == importlib.metadata.version("fmpy")


def test_fmi_function_is_the_loaded_fmi_call(fmu_extracted):
    """fmi_function gives the ctypes function fmpy loaded, the one its wrapper calls."""
    import ctypes

    from fmpy.fmi2 import FMU2Slave

    unzipdir, md = fmu_extracted
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="LF")
    fmu.instantiate()
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        f = thirdparty.fmi_function(fmu, "fmi2GetReal")
        vr = (ctypes.c_uint * 1)(md.modelVariables[0].valueReference)
        out = (ctypes.c_double * 1)()
        assert f(fmu.component, vr, 1, out) == 0
        assert out[0] == fmu.getReal([vr[0]])[0]
    finally:
        fmu.freeInstance()


def test_libcosim_internals_are_where_the_wrapper_expects_them():
    pytest.importorskip("libcosimpy")
    from libcosimpy.CosimObserver import CosimObserver

    assert callable(thirdparty.libcosim_real_samples())
    assert isinstance(thirdparty.libcosim_last_error(), (str, bytes))
    assert thirdparty.libcosim_observer_pointer(CosimObserver.create_last_value())

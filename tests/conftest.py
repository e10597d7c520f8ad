"""Shared fixtures: the LegController FMU, built once per test session."""

import importlib
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
# The tree these tests belong to comes first (a mutation run's copy of the tree must not
# import the checkout's lc_core or cosim), then the tests' helpers (compliance_fmus, fmu_support, ...).
for _p in (ROOT / "tests", ROOT):
    if str(_p) in sys.path:
        sys.path.remove(str(_p))
    sys.path.insert(0, str(_p))
# A path entry cached before its folder existed (mutmut's mutants/ copy, on PYTHONPATH before
# mutmut writes it) would be skipped for good: forget it, and any module of ours imported
# from elsewhere in the meantime.
for _p in (ROOT / "tests", ROOT):
    sys.path_importer_cache.pop(str(_p), None)
importlib.invalidate_caches()
for _name in [m for m in sys.modules if m.split(".")[0] in ("cosim", "lc_core")]:
    _file = getattr(sys.modules[_name], "__file__", None)
    if _file and not Path(_file).resolve().is_relative_to(ROOT):
        del sys.modules[_name]

from cosim import build as build_fmu  # noqa: E402


@pytest.fixture(scope="session")
def fmu_path(tmp_path_factory):
    """Path of LegController.fmu, built once from fmu_src/ into a session tmp dir (in a fresh
    interpreter: a test that loaded an FMU first leaves pythonfmu's bundled copy imported)."""
    return build_fmu.build_in_fresh_process("controller", tmp_path_factory.mktemp("fmu"))


@pytest.fixture(scope="session")
def coordination_fmu(tmp_path_factory):
    """Path of Coordination.fmu, built once into a session tmp dir (in a fresh interpreter)."""
    return build_fmu.build_in_fresh_process("coordination", tmp_path_factory.mktemp("coord"))


@pytest.fixture(scope="session")
def fmu_extracted(fmu_path, tmp_path_factory):
    """(extracted dir, model description) of the session's FMU."""
    import fmpy

    unzipdir = fmpy.extract(str(fmu_path), unzipdir=str(tmp_path_factory.mktemp("fmu_x")))
    return unzipdir, fmpy.read_model_description(unzipdir)


@pytest.fixture(scope="session")
def fmu_dir(fmu_extracted):
    """The directory the FMU is extracted into."""
    return fmu_extracted[0]


@pytest.fixture(scope="session")
def model_description(fmu_extracted):
    """fmpy's ModelDescription of the session's FMU."""
    return fmu_extracted[1]


@pytest.fixture
def new(fmu_dir, model_description):
    """Factory of FMU instances (fmu_support.Instance), all freed at the end of the test."""
    from fmu_support import Instance

    made = []

    def make(name="LF", **kwargs):
        inst = Instance(fmu_dir, model_description, name, **kwargs)
        made.append(inst)
        return inst

    yield make
    failures = []
    for inst in made:            # free every instance, even when closing one fails
        try:
            inst.close()
        except Exception as e:   # noqa: BLE001  (re-raised below, after the others are freed)
            failures.append(e)
    if failures:
        raise failures[0]


@pytest.fixture
def fmu():
    """The LegController adapter module, imported from the sources (fmu_adapter_support.ADAPTER,
    imported once, with the first tests/test_fmu_adapter_*.py module)."""
    from fmu_adapter_support import ADAPTER

    return ADAPTER


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """LegController.fmu, QuadrupedPlant.fmu (built in a fresh interpreter: once a pythonfmu FMU
    is loaded, `pythonfmu` in a process is that FMU's bundled copy) and the 2 s walk's SSP, once
    per module of tests/test_masters_*.py."""
    from masters_support import DURATION, SEED_CONTROLLER

    from cosim.masters.ssp import pack as build_fmu
    from cosim.scenario.model import Scenario

    out = tmp_path_factory.mktemp("fmus")
    proc = subprocess.run([sys.executable, str(ROOT / "build_fmu.py"), "--plant", "--coordination", "--out", str(out)],
                          capture_output=True, text=True, cwd=str(ROOT), timeout=300)
    assert proc.returncode == 0, proc.stderr
    scenario = Scenario.load(None, [f"sim.duration={DURATION}", *SEED_CONTROLLER])
    ssp = build_fmu.build_ssp(out, scenario, controller_fmu=out / "LegController.fmu",
                              plant_fmu=out / "QuadrupedPlant.fmu")
    return {"dir": out, "controller": out / "LegController.fmu", "plant": out / "QuadrupedPlant.fmu",
            "ssp": ssp, "scenario": scenario}


# fmpy's native logger proxy (fmpy.logging.addLoggerProxy) keeps ONE process-wide pointer
# to the Python logger it was given last, and every FMU that uses fmpy's default callbacks
# logs through it.  fmpy.simulate_fmu registers a logger that dies when it returns, so a
# later FMU in the same process calls a freed callback (a segfault, seen in
# test_compliance_model after test_fmu_file's simulate_fmu).  After every test the proxy is
# pointed back at a logger that lives as long as the session.
_KEEP = {}


@pytest.fixture(autouse=True)
def _fmpy_logger_proxy_kept_alive():
    yield
    from ctypes import byref

    from fmpy.fmi1 import printLogMessage
    from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
    from fmpy.logging import addLoggerProxy

    if "cb" not in _KEEP:
        _KEEP["logger"] = fmi2CallbackLoggerTYPE(printLogMessage)
    cb = fmi2CallbackFunctions()
    cb.logger = _KEEP["logger"]
    _KEEP["cb"] = cb            # addLoggerProxy reads cb.logger, then replaces it by the proxy
    addLoggerProxy(byref(cb))


# Every summary.json a test writes follows the schema (cosim/analysis/summary.schema.json, issue 26):
# checked after each test in its tmp_path, and at the session's end in every tmp directory
# (the session fixtures' walks, the sweeps' and tuners' points).
_VALIDATED = set()


def _check_summaries(root):
    from cosim.analysis.schema import validate

    for path in sorted(Path(root).rglob("summary.json")):
        if path not in _VALIDATED:
            _VALIDATED.add(path)
            validate(json.loads(path.read_text()), source=str(path))


@pytest.fixture(autouse=True)
def _summaries_follow_the_schema(request):
    yield
    tmp = request.node.funcargs.get("tmp_path")
    if tmp is not None:
        _check_summaries(tmp)


@pytest.fixture(scope="session", autouse=True)
def _every_summary_follows_the_schema(tmp_path_factory):
    yield
    _check_summaries(tmp_path_factory.getbasetemp())

"""What a strict FMI importer relies on, on the three built FMUs through fmpy (real FMUs, the
loader in front of pythonfmu's binary): the outputs on leaving Initialization Mode, the
rounding sliver of an accumulated time grid, the calls after a refused step, the parameters'
ranges against the core's, the private module names and pythonfmu's bundled part, the
licence, and the bundled Python code under every CPython 3.9-3.13 the machine has.
"""

import json
import math
import os
import re
import subprocess
import sys
import zipfile
from pathlib import Path

import compliance_fmus as cs
import pytest

from lc_core import coordination as core_coordination
from lc_core import params as core_params

IDENTS = ("LegController", "Coordination", "QuadrupedPlant")
SLIVER = 1.09e-13             # OMSimulator's step at t = 1.9999999999999 s of a run on a 1 ms grid
OK, DISCARD = 0, 2


@pytest.fixture(scope="module", params=IDENTS)
def ident(request):
    return request.param


def _open(ident, name="i"):
    """(instance, {name: ScalarVariable}) of FMU ident, instantiated through fmpy."""
    import fmpy
    from fmpy.fmi2 import FMU2Slave

    d = cs.fmu_dir(ident)
    md = fmpy.read_model_description(str(d))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(d), modelIdentifier=ident, instanceName=name)
    fmu.instantiate()
    return fmu, {v.name: v for v in md.modelVariables}


def _outputs(fmu, variables):
    reals = [v.valueReference for v in variables.values() if v.causality == "output" and v.type == "Real"]
    bools = [v.valueReference for v in variables.values() if v.causality == "output" and v.type == "Boolean"]
    return list(fmu.getReal(reals)) + ([bool(b) for b in fmu.getBoolean(bools)] if bools else [])


def test_leaving_initialization_mode_changes_no_output(ident):
    """The outputs read in Initialization Mode are those after fmi2ExitInitializationMode (the
    plant's with its settling, which is part of Initialization: tests/test_masters_plant_fmu.py)."""
    fmu, variables = _open(ident)
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        if ident == "QuadrupedPlant":
            fmu.setReal([variables["settle"].valueReference], [0.1])
        before = _outputs(fmu, variables)
        fmu.exitInitializationMode()
        after = _outputs(fmu, variables)
        assert all(math.isfinite(x) for x in before if not isinstance(x, bool))
        assert after == before
    finally:
        fmu.terminate()
        fmu.freeInstance()


def _step_status(fmu, t, h):
    """fmi2DoStep's status (fmpy raises on Discard and worse)."""
    from fmpy.fmi1 import FMICallException
    try:
        fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        return OK
    except FMICallException as e:
        return e.status


def test_a_sliver_step_is_a_no_op_with_status_ok(ident):
    """A step of 1.09e-13 s (no stop time given, as in OMSimulator's run) returns fmi2OK and
    changes no output; the regular steps go on after it."""
    fmu, variables = _open(ident)
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        h = 0.001
        assert _step_status(fmu, 0.0, h) == OK
        before = _outputs(fmu, variables)
        assert _step_status(fmu, h, SLIVER) == OK
        assert _outputs(fmu, variables) == before
        assert _step_status(fmu, h + SLIVER, h) == OK
        assert fmu.terminate() == OK
    finally:
        fmu.freeInstance()


def test_after_a_refused_step_the_inputs_can_be_set_and_the_run_ends_cleanly():
    """The plant refuses a step that is not a whole multiple of comm_step (fmi2Discard, state
    intact); fmi2SetReal on its inputs is then accepted (fmi2OK) and fmi2Terminate too, as
    OMSimulator calls them.  A whole multiple is n steps with the inputs held."""
    fmu, variables = _open("QuadrupedPlant")
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        h = float(variables["comm_step"].start)
        assert _step_status(fmu, 0.0, 2.5 * h) == DISCARD
        tau = [v.valueReference for v in variables.values() if v.causality == "input"]
        assert fmu.setReal(tau, [0.01] * len(tau)) is None          # fmpy raises on an error status
        assert fmu.terminate() == OK
    finally:
        fmu.freeInstance()


def test_a_whole_multiple_of_the_plants_step_is_that_many_steps():
    runs = []
    for steps in ([0.002], [0.001, 0.001]):
        fmu, variables = _open("QuadrupedPlant", f"p{len(steps)}")
        try:
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
            tau = [v.valueReference for v in variables.values() if v.causality == "input" and ".tau[" in v.name]
            fmu.setReal(tau, [0.05 * (k % 3 - 1) for k in range(len(tau))])
            fmu.exitInitializationMode()
            t = 0.0
            for h in steps:
                assert _step_status(fmu, t, h) == OK
                t += h
            runs.append(_outputs(fmu, variables))
        finally:
            fmu.terminate()
            fmu.freeInstance()
    assert runs[0] == runs[1]


def _ranges(ident):
    import fmpy
    md = fmpy.read_model_description(str(cs.fmu_file(ident)))
    return {v.name: (v.min, v.max) for v in md.modelVariables if v.causality == "parameter" and v.type == "Real"}


@pytest.mark.parametrize("ident, parameters", [("LegController", core_params.PARAMETERS),
                                               ("Coordination", core_coordination.PARAMETERS)])
def test_parameter_ranges_are_the_cores(ident, parameters):
    declared = _ranges(ident)
    real = [p for p in parameters if p.kind == "Real"]
    assert set(declared) == {p.name for p in real}
    for p in real:
        want = tuple(None if not math.isfinite(x) else x for x in (p.lo, p.hi))
        got = tuple(None if x is None else float(x) for x in declared[p.name])
        assert got == want, p.name
    assert any(lo is not None for lo, _ in declared.values()) and any(hi is not None for _, hi in declared.values())


def test_licence_author_and_display_units(ident):
    import fmpy
    md = fmpy.read_model_description(str(cs.fmu_file(ident)))
    assert (md.author, md.copyright, md.license) == ("The quadruped-lc-cosim authors",
                                                      "Copyright 2026 The quadruped-lc-cosim authors", "MIT")
    units = {u.name: u for u in md.unitDefinitions}
    for v in md.modelVariables:
        if v.unit == "rad":
            assert v.displayUnit == "deg", v.name
            deg = {d.name: d for d in units["rad"].displayUnits}["deg"]
            assert deg.factor == pytest.approx(180.0 / math.pi, rel=1e-15)
    with zipfile.ZipFile(cs.fmu_file(ident)) as z:
        licence = z.read("documentation/licenses/pythonfmu-LICENSE.txt").decode()
    assert licence.startswith("MIT License") and "Permission is hereby granted" in licence


def _bundle(ident):
    with zipfile.ZipFile(cs.fmu_file(ident)) as z:
        names = z.namelist()
        slave = z.read("resources/slavemodule.txt").decode().strip()
    return names, slave


def test_bundled_modules_have_private_names_and_only_pythonfmus_run_time_part(ident):
    names, slave = _bundle(ident)
    prefix = re.fullmatch(rf"(_{ident}_[0-9a-f]{{10}})_\w+", slave).group(1)
    python = [n for n in names if n.endswith(".py")]
    assert python and all(n.startswith(f"resources/{prefix}_") for n in python), python
    runtime = sorted(n.rsplit("/", 1)[1] for n in python if n.startswith(f"resources/{prefix}_pythonfmu/"))
    assert runtime == ["__init__.py", "_version.py", "default_experiment.py", "enums.py", "fmi2slave.py",
                       "logmsg.py", "variables.py"]
    assert not any(n.startswith("resources/pythonfmu/") for n in names)
    others = {_bundle(i)[1].split("_")[2] for i in IDENTS if i != ident}
    assert prefix.split("_")[2] not in others          # each FMU its own hash


# ------------------------------------------------------------------ other CPythons
_DRIVE = r"""
import json, sys
resources = sys.argv[1]
sys.path.insert(0, resources)             # as pythonfmu's binary does
import importlib
slave = open(resources + "/slavemodule.txt").read().strip()
module = importlib.import_module(slave)
cls = [c for c in vars(module).values() if isinstance(c, type) and c.__module__ == slave][-1]
m = cls(instance_name="x", resources=resources)
m.setup_experiment(0.0, None, None)
m.enter_initialization_mode()
m.exit_initialization_mode()
outs = [i for i, v in enumerate(m.VARIABLES) if v.causality == "output" and v.type == "Real"]
t = 0.0
for k in range(300):
    assert m.do_step(t, 1e-3)
    t += 1e-3
print(json.dumps({"version": list(sys.version_info[:2]), "outputs": m.get_real(outs),
                  "pythonfmu": sorted(n for n in sys.modules if n.endswith("pythonfmu"))}))
"""


def _pythons():
    """{(3, minor): a python executable} for 3.9-3.13: pyenv's versions and pythonX.Y on PATH."""
    import shutil
    found = {}
    roots = [Path(os.environ.get("PYENV_ROOT") or Path.home() / ".pyenv") / "versions"]
    for minor in range(9, 14):
        candidates = [p / "bin" / "python3" for r in roots if r.is_dir() for p in sorted(r.glob(f"3.{minor}.*"))]
        which = shutil.which(f"python3.{minor}")
        candidates += [Path(which)] if which else []
        for exe in candidates:
            if exe.is_file():
                found[(3, minor)] = exe
                break
    return found


@pytest.mark.parametrize("ident", ["LegController", "Coordination"])
@pytest.mark.parametrize("minor", range(9, 14))
def test_the_bundled_python_runs_unchanged_on_cpython_3_9_to_3_13(ident, minor):
    """The controller's and the coordination's bundled modules, imported as pythonfmu's binary
    imports them, in an isolated interpreter (-I: no site-packages, so no pythonfmu but the
    FMU's own): the same outputs after 300 steps as under the interpreter running the tests."""
    exe = _pythons().get((3, minor))
    if exe is None:
        pytest.skip(f"no CPython 3.{minor} on this machine (pyenv or python3.{minor} on PATH)")
    resources = cs.fmu_dir(ident) / "resources"

    def run(python):
        proc = subprocess.run([str(python), "-I", "-c", _DRIVE, str(resources)], capture_output=True, text=True,
                              timeout=300)
        assert proc.returncode == 0, proc.stderr
        return json.loads(proc.stdout)

    got, ref = run(exe), run(sys.executable)
    assert got["version"] == [3, minor]
    assert got["outputs"] == ref["outputs"]
    assert len(got["pythonfmu"]) == 1 and got["pythonfmu"][0].startswith(f"_{ident}_")


def test_the_prefix_is_the_hash_of_what_is_bundled():
    from cosim.build import fmus

    fmu = fmus.model("LegController")
    bundle, runtime = fmus._bundle(fmu), fmus._pythonfmu_runtime()
    prefix = fmus.private_prefix(fmu, bundle, runtime)
    assert re.fullmatch(r"_LegController_[0-9a-f]{10}", prefix)
    assert fmus.private_prefix(fmu, dict(bundle), dict(runtime)) == prefix
    changed = {**bundle, "{P}_lc_core/params.py": bundle["{P}_lc_core/params.py"] + b"\n"}
    assert fmus.private_prefix(fmu, changed, runtime) != prefix          # another build, other names


_HOST = r"""
import sys
import fmpy
for path in sys.argv[1:]:
    fmpy.simulate_fmu(path, stop_time=0.01, step_size=0.001)
plain = sorted(n for n in sys.modules if n.split(".")[0] in ("pythonfmu", "lc_core", "fmu_base", "cosim")
               or n.endswith(("leg_controller_fmu", "coordination_fmu")) and not n.startswith("_"))
print(plain)
"""


def test_a_host_loading_the_fmus_gets_no_module_under_a_plain_name():
    """After running LegController.fmu and Coordination.fmu, a fresh fmpy host has imported no
    pythonfmu, lc_core, fmu_base or adapter under its plain name (so its own, or another
    FMU's, is never replaced)."""
    proc = subprocess.run([sys.executable, "-c", _HOST, str(cs.fmu_file("LegController")),
                           str(cs.fmu_file("Coordination"))], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]", proc.stdout

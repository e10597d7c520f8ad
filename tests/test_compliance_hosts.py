"""The project's FMUs (compliance_fmus.FMUS) in importers other than the Python process
that built them.

- a C host (tests/c_host/fmi2_host.c, compiled here against the official FMI 2.0 headers that
  fmpy ships) under an empty environment: no PYTHONHOME, no PYTHONPATH, no LD_PRELOAD, no
  PATH; its outputs are bit-identical to the same run through fmpy;
- no interpreter recorded in the FMU (only the build's version): the loader's search finds one
  and logs it; an unusable interpreter named by QUADRUPED_FMU_PYTHON: instantiation fails with
  what was tried;
- a strict importer's time grid (accumulated t += h, then a sliver step onto the stop time):
  fmi2OK throughout; a changed step size: fmi2Discard with the state intact for a fixed-step
  model, fmi2OK for one that handles variable steps;
- a host that exits with its instances alive exits normally; a host whose own interpreter is
  finalized before its last FMI calls gets statuses, not a crash;
- the plant FMU built from a venv runs in a host without Python on that venv's pybullet, found
  by the run-time search (the venv's python on PATH);
- libcosim (libcosimpy; FMI Library) and Ecos (ecospy), four LegController instances with a fixed step,
  in-process and, for Ecos, through its proxyfmu process as well: bit-identical to fmpy on
  the communication points each engine uses (tolerance 0).
"""

import json
import os
import re
import shutil
import stat
import subprocess
import sys
from pathlib import Path

import compliance_fmus as cs
import compliance_importers as ci
import pytest


@pytest.fixture(scope="module", params=cs.IDENTS)
def m(request):
    return cs.model(request.param)


@pytest.fixture(scope="module")
def lc():
    return cs.model(cs.MODEL_IDENTIFIER)


def test_c_host_under_empty_environment_matches_fmpy(m):
    lines = cs.nominal_script(m)
    c = cs.run_c_host(lines, env={}).check()          # env -i
    py = cs.run_fmpy(lines).check()
    assert c.statuses("instantiate") == ["ok"]
    bad = [ln for ln in c.lines if ln[1] not in ("OK", "ok")]
    assert not bad, (bad, c.stderr)
    assert "[Error]" not in c.stderr and "[Fatal]" not in c.stderr, c.stderr
    cv, pv = c.values(), py.values()
    assert len(cv) == len(cs.get_lines(m, 0)) * (cs.N_STEPS + 1)
    assert cv == pv  # bit-identical: %.17g round-trips doubles
    assert len({tuple(row) for row in cv}) > 10, "the outputs should move"
    if "stance" in m.bool_outputs:
        stance = [row[0] for row in cv[1::2]]
        assert 0.0 in stance and 1.0 in stance, "the run should cover stance and swing"


def test_host_environment_does_not_leak_into_the_fmu(m):
    """The embedded interpreter is isolated: a host environment with a wrong PYTHONHOME or
    PYTHONPATH (another Python's) and a foreign locale changes nothing."""
    lines = cs.nominal_script(m, n=40)
    clean = cs.run_c_host(lines).check()
    hostile = cs.run_c_host(lines, env={"PYTHONHOME": "/nonexistent", "PYTHONPATH": "/nonexistent/lib",
                                        "PYTHONSTARTUP": "/nonexistent/s.py", "PYTHONSAFEPATH": "",
                                        "LC_ALL": "tr_TR.ISO-8859-9", "LD_LIBRARY_PATH": "/nonexistent"}).check()
    assert hostile.values() == clean.values()
    assert "[Error]" not in hostile.stderr


STATIC_PYTHON = Path("/usr/bin/python3")


def test_python_host_with_a_static_interpreter_gets_no_second_libpython(lc):
    """A host that is itself a Python with a statically linked interpreter (Debian's
    /usr/bin/python3, here possibly another patch version than the one recorded): the FMU runs
    in that interpreter, and no libpython is loaded into the process."""
    if not STATIC_PYTHON.exists():
        pytest.skip(f"{STATIC_PYTHON} not installed")
    libs = subprocess.run(["ldd", str(STATIC_PYTHON.resolve())], capture_output=True, text=True).stdout
    if "libpython" in libs:
        pytest.skip(f"{STATIC_PYTHON} links libpython dynamically")
    m = lc
    lines = cs.nominal_script(m)
    script = cs.write_script(lines, "static")
    proc = subprocess.run([str(STATIC_PYTHON), "-I", str(Path(ci.__file__).resolve()), "ctypes", str(m.dir),
                           str(script)], capture_output=True, text=True, timeout=120, env={})
    run = cs.Run(proc).check()
    assert run.lines[-1] == ["maps", "no-libpython"], run.stdout[-500:]
    assert set(run.statuses()[:-1]) <= {"ok", "OK"}, run.stderr
    assert run.values() == cs.run_c_host(lines).check().values()


def test_c_host_is_not_python(m):
    """The host really has never heard of Python: no libpython among its dependencies, and the
    interpreter comes from the loader's run-time search; the FMU records only the version of
    the CPython that built it (its minor version is searched first), no path."""
    exe = cs.c_host()
    out = subprocess.run(["ldd", str(exe)], capture_output=True, text=True).stdout
    assert "libpython" not in out
    rt = runtime(m.dir)
    assert rt == {"implementation": "CPython", "version": ".".join(map(str, sys.version_info[:3]))}
    run = cs.run_c_host(cs.header(m, logging=1)).check()
    assert run.statuses("instantiate") == ["ok"], run.stderr
    assert re.search(r"fmi2Instantiate: Python: CPython 3\.\d+\.\d+ from \S+ \(home \S+\), found as: ", run.stderr), \
        run.stderr


def runtime(directory):
    return dict(line.split("=", 1) for line in
                (Path(directory) / "resources" / "python_runtime.txt").read_text().splitlines()
                if line and not line.startswith("#"))


def test_logging_categories_and_events(lc):
    """Debug messages (status OK, logEvents) follow loggingOn and fmi2SetDebugLogging;
    warnings and errors are always passed on."""
    m = lc
    body = [*cs.init_lines(m), *cs.step_lines(m, 0, 0, 200)]
    quiet = cs.run_c_host([*cs.header(m, logging=0), *body]).check()
    loud = cs.run_c_host([*cs.header(m, logging=1), *body]).check()
    assert "logEvents" not in quiet.stderr
    assert re.search(r"\[OK\] leg logEvents: t = .*(liftoff|touchdown)", loud.stderr), loud.stderr
    only_errors = cs.run_c_host([*cs.header(m, logging=1), "debug_logging 0 1 logStatusError", *body,
                                 "step 0 1 0"]).check()
    assert "logEvents" not in only_errors.stderr
    assert "[Error] leg logStatusError: fmi2DoStep" in only_errors.stderr
    unknown = cs.run_c_host([*cs.header(m, logging=1), "debug_logging 0 1 noSuchCategory"]).check()
    assert unknown.statuses("debug_logging") == ["Warning"]


def copy_fmu_dir(tmp_path, m):
    dest = tmp_path / "fmu"
    shutil.copytree(m.dir, dest, symlinks=True)
    return dest


def test_the_search_finds_an_interpreter_with_no_record_at_all(m, tmp_path):
    """Without resources/python_runtime.txt (or with it: it names no interpreter) the loader
    searches the host (here Debian's python3 on the default path, or a pyenv one) and logs
    what it took; the plant takes only one in which pybullet imports, and says what it tried
    when there is none (QUADRUPED_FMU_PYTHON set empty, no PATH: this venv is not found)."""
    d = copy_fmu_dir(tmp_path, m)
    (d / "resources" / "python_runtime.txt").unlink()
    run = cs.run_c_host(cs.header(m, logging=1), directory=d).check()
    assert re.search(r"\[OK\] leg logAll: fmi2Instantiate: Python: CPython 3\.\d+\.\d+.* from \S+libpython3\.\d+"
                     r"\.so\.1\.0 \(home \S+\), found as: ", run.stderr), run.stderr
    assert run.statuses("instantiate") == ["ok"], run.stderr
    if cs.needs_packages(d):
        bare = cs.run_c_host(cs.header(m, logging=1), directory=d, env={"QUADRUPED_FMU_PYTHON": ""}).check()
        if bare.statuses("instantiate") == ["ok"]:
            pytest.skip("an interpreter of this machine's search has pybullet: the refusal cannot be shown")
        assert ("no usable CPython 3.9+ found in which pybullet and numpy import. Set the environment variable "
                "QUADRUPED_FMU_PYTHON to ") in bare.stderr
        assert "has no pybullet in its site-packages" in bare.stderr


def test_an_unusable_named_interpreter_fails_instantiation_with_what_was_tried(m, tmp_path):
    missing = tmp_path / "nowhere" / "python3"
    run = cs.run_c_host([*cs.header(m), "instantiate 1 again " + m.guid + " 0"],
                        env={"QUADRUPED_FMU_PYTHON": str(missing)}).check()
    assert run.statuses("instantiate") == ["null", "null"]
    assert re.search(r"\[Error\] leg logStatusError: fmi2Instantiate: no usable CPython named by "
                     r"QUADRUPED_FMU_PYTHON( in which pybullet and numpy import)?\. "
                     r"Set the environment variable QUADRUPED_FMU_PYTHON to a python executable "
                     r"or a libpython file .*\. Tried: QUADRUPED_FMU_PYTHON: " + re.escape(str(missing)) +
                     r" does not exist$", run.stderr, re.M), run.stderr
    not_python = tmp_path / "libpython3.12.so.1.0"
    not_python.write_bytes(b"not a library")
    run = cs.run_c_host(cs.header(m), env={"QUADRUPED_FMU_PYTHON": str(not_python)}).check()
    assert run.statuses("instantiate") == ["null"]
    assert "no standard library (lib/python3.12/os.py) above " + str(not_python) in run.stderr, run.stderr


def test_instantiation_checks_guid_and_type(m):
    run = cs.run_c_host([f"load {m.ident}", "instantiate 0 leg {0badc0de-0000-4000-8000-000000000000} 0",
                         f"instantiate 1 - {m.guid} 0", f"instantiate 2 me {m.guid} 0 me",
                         f"instantiate 3 fine {m.guid} 0", "free 3"]).check()
    assert run.statuses("instantiate") == ["null", "null", "null", "ok"]
    assert "does not match the guid" in run.stderr
    assert "instanceName must be a non-empty string" in run.stderr
    assert "supports FMI for Co-Simulation only" in run.stderr


# ------------------------------------------------------------------ strict importers
GRID_STOP = 2.0   # with h = 1 ms, t += h ends 1.09e-13 s short of 2 s: the grid's last step is a sliver


def host_grid(h, stop):
    """The steps of a host with an accumulated grid (t += h_k, h_k = min(h, stop - t))."""
    t, steps = 0.0, []
    while t < stop:
        steps.append(stop - t if t + h > stop else h)
        t += steps[-1]
    return steps


@pytest.mark.parametrize("host", ["c", "fmpy"])
def test_accumulated_time_grid_ending_on_a_sliver_step_is_ok_throughout(m, host):
    """As OMSimulator steps (its accumulated grid, the stop time set in fmi2SetupExperiment):
    2000 steps of h (each within rounding of h), then a 1.1e-13 s sliver onto the stop time;
    every fmi2DoStep returns fmi2OK, and fmi2Terminate too."""
    h = m.case.step
    steps = host_grid(h, GRID_STOP)
    assert len(steps) == 2001 and 0.0 < steps[-1] < 1e-12       # the case this test is about
    lines = [*cs.header(m), f"setup 0 0 {cs.fmt(GRID_STOP)}", "enter 0",
             *cs.set_lines(m, 0, {**m.case.parameters, **m.inputs_at(0)}), "exit 0",
             f"grid 0 0 {cs.fmt(h)} {cs.fmt(GRID_STOP)}", "terminate 0", "free 0"]
    run = (cs.run_c_host(lines) if host == "c" else cs.run_fmpy(lines)).check()
    grid = next(ln for ln in run.lines if ln[0] == "grid")
    assert grid[1:11] == ["steps", "2001", "ok", "2001", "warning", "0", "discard", "0", "error", "0"], run.stderr
    assert float(grid[12]) == steps[-1]
    assert run.statuses("terminate") == ["OK"] and "[Warning]" not in run.stderr, run.stderr


def test_a_changed_step_size_is_refused_with_discard_and_the_state_intact(m):
    """A fixed-step model (the plant: whole multiples of its comm_step only) refuses a step of
    another size with fmi2Discard and keeps its state: the outputs are unchanged, and after
    fmi2SetFMUstate the run goes on as if the refused step had never been asked for.  A
    variable-step model takes it with fmi2OK."""
    h = m.case.step
    init = [*cs.header(m), "setup 0 0", "enter 0", *cs.set_lines(m, 0, {**m.case.parameters, **m.inputs_at(0)}),
            "exit 0"]
    probe = cs.run_c_host([*init, *cs.get_lines(m, 0), *cs.step_lines(m, 0, 0, 4), "get_state 0 0",
                           *cs.get_lines(m, 0), f"step 0 {cs.fmt(4 * h)} {cs.fmt(2.5 * h)}", *cs.get_lines(m, 0),
                           "set_state 0 0", *cs.step_lines(m, 0, 4, 8), "free 0"]).check()
    plain = cs.run_c_host([*init, *cs.get_lines(m, 0), *cs.step_lines(m, 0, 0, 8), "free 0"]).check()
    n = len(cs.get_lines(m, 0))
    steps = probe.statuses("step")
    if not m.case.fixed_step:
        assert steps == ["OK"] * 9, probe.stderr
        return
    assert steps == ["OK"] * 4 + ["Discard"] + ["OK"] * 4, probe.stderr
    assert re.search(r"\[Discard\] leg logStatusDiscard: doStep at t = .*: communicationStepSize = .* is not a "
                     r"whole multiple of the fixed step .* the state is intact", probe.stderr), probe.stderr
    v, ref = probe.values(), plain.values()
    before, after_discard = v[5 * n:6 * n], v[6 * n:7 * n]
    assert before == ref[4 * n:5 * n]
    assert after_discard == before                          # the refused step changed nothing
    assert v[7 * n:] == ref[5 * n:]                         # and the run continues exactly


# ------------------------------------------------------------------ hosts that end abruptly
@pytest.mark.parametrize("host", ["c", "fmpy"])
def test_host_exiting_with_its_instances_alive_exits_normally(m, host):
    """Instances instantiated, initialized, stepped, one of them in the error state, none
    freed: the host process ends with status 0 (no crash in the loader's or pythonfmu's exit
    handlers, nor in the interpreter's finalization)."""
    lines = [*cs.header(m), *cs.init_lines(m, params=m.case.parameters), *cs.step_lines(m, 0, 0, 5),
             f"instantiate 1 second {m.guid} 0", *cs.init_lines(m, 1), "step 1 0 0"]
    run = (cs.run_c_host(lines) if host == "c" else cs.run_fmpy(lines))
    assert run.returncode == 0, (run.returncode, run.stdout[-2000:], run.stderr[-2000:])
    assert run.statuses("step")[-1] == "Error" and set(run.statuses("step")[:-1]) == {"OK"}


def test_no_fmi_call_reaches_python_after_the_hosts_interpreter_is_finalized(m):
    """A host with its own interpreter (as OMSimulator's Python API) finalizes it before its
    last FMI calls: those return statuses without reaching Python (fmi2Terminate fmi2OK, the
    others fmi2Error), fmi2FreeInstance frees what it can, a new fmi2Instantiate fails, and
    the process exits with status 0 (with pythonfmu reached after Py_FinalizeEx it crashed)."""
    rt = cs.build_interpreter()
    lines = [f"python_init {rt['libpython']}", *cs.header(m), *cs.init_lines(m, params=m.case.parameters),
             *cs.step_lines(m, 0, 0, 5), "get_state 0 0", f"instantiate 1 alive {m.guid} 0", "python_finalize",
             f"step 0 {cs.fmt(5 * m.case.step)} {cs.fmt(m.case.step)}", *cs.get_lines(m, 0), "set_state 0 0",
             "free_state 0 0", "terminate 0", "free 0", f"instantiate 2 late {m.guid} 0"]
    # the host's interpreter finds the environment's packages as a Python host's would
    run = cs.run_c_host(lines, env={"PYTHONPATH": rt["site"]})
    assert run.returncode == 0, (run.returncode, run.stdout[-2000:], run.stderr[-2000:])
    assert run.statuses("python_finalize") == ["ok"]
    after = run.lines[[ln[0] for ln in run.lines].index("python_finalize") + 1:]
    assert [ln[:2] for ln in after] == [["step", "Error"], *[[g.split()[0], "Error"] for g in cs.get_lines(m, 0)],
                                        ["set_state", "Error"], ["free_state", "OK"], ["terminate", "OK"],
                                        ["free", "ok"], ["instantiate", "null"]], run.stdout


def run_engine(mode, tmp_path, env=None):
    out = tmp_path / f"{mode}.json"
    proc = subprocess.run([sys.executable, str(Path(ci.__file__).resolve()), mode, str(cs.fmu_file()),
                           str(cs.fmu_dir()), str(out)], capture_output=True, text=True, timeout=300,
                          env=env, cwd=str(tmp_path))
    assert proc.returncode == 0, f"{mode} failed ({proc.returncode}):\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return json.loads(out.read_text())


def assert_rows_equal(rows, ref, what):
    assert len(rows) == len(ref), (what, len(rows), len(ref))
    worst = 0.0
    for r, e in zip(rows, ref):
        for a, b in zip(r, e):
            for x, y in zip(a, b):
                worst = max(worst, abs(x - y))
    assert rows == ref, f"{what}: largest difference {worst:g} to fmpy"


def engine_available(module):
    try:
        __import__(module)
    except Exception as e:  # e.g. ecospy's engine needs libtbb.so.12 (apt-get install libtbb12)
        pytest.skip(f"{module} cannot be imported here: {type(e).__name__}: {e}")


def test_libcosim_four_instances_match_fmpy(tmp_path):
    engine_available("libcosimpy.CosimExecution")
    rows = run_engine("libcosim", tmp_path)
    ref = cs.fmpy_engine_reference(cs.fmu_dir(), "libcosim")[1:]  # libcosim observes after each step
    assert_rows_equal(rows, ref, "libcosim")


def test_ecos_four_instances_match_fmpy(tmp_path):
    engine_available("ecospy")
    rows = run_engine("ecos", tmp_path)
    ref = cs.fmpy_engine_reference(cs.fmu_dir(), "ecos")
    assert_rows_equal(rows, ref, "ecos")


def test_ecos_proxyfmu_process_matches_fmpy(tmp_path):
    """Ecos' proxyfmu runs each instance in a separate (C++, Python-free) process.  The wheel
    installs the proxyfmu executable without its executable bit, so a copy with it is put
    first on PATH (where Ecos looks for it)."""
    engine_available("ecospy")
    import ecospy
    src = Path(ecospy.__file__).resolve().parent / "binaries" / "proxyfmu"
    if not src.is_file():
        pytest.skip(f"ecospy ships no {src}")
    bindir = tmp_path / "bin"
    bindir.mkdir()
    shutil.copy2(src, bindir / "proxyfmu")
    os.chmod(bindir / "proxyfmu", os.stat(src).st_mode | stat.S_IXUSR | stat.S_IXGRP | stat.S_IXOTH)
    env = {**os.environ, "PATH": f"{bindir}{os.pathsep}{os.environ.get('PATH', '')}", "TMPDIR": str(tmp_path)}
    rows = run_engine("ecos-proxy", tmp_path, env=env)
    ref = cs.fmpy_engine_reference(cs.fmu_dir(), "ecos")
    assert_rows_equal(rows, ref, "ecos via proxyfmu")


# ------------------------------------------------------------------ an FMU built from a venv
def test_plant_fmu_built_in_a_venv_runs_in_a_c_host_on_the_venvs_packages(tmp_path):
    """The path most users take: a venv (not --system-site-packages) with pybullet, numpy and
    pythonfmu installed, the FMUs built there.  QuadrupedPlant.fmu records no path of it, and a
    host without Python whose only setting is the venv on PATH (as after `. venv/bin/activate`)
    runs it on the venv's pybullet, found by the loader's search (python3 on PATH)."""
    from cosim import build as build_fmu

    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    py = venv / "bin" / "python"
    pip = subprocess.run([str(py), "-m", "pip", "install", "-q", "pybullet", "numpy",
                          f"pythonfmu=={build_fmu.PYTHONFMU_VERSION}"], capture_output=True, text=True, timeout=900)
    if pip.returncode != 0:
        pytest.skip(f"pip cannot install pybullet/numpy/pythonfmu into a venv here: {pip.stderr[-500:]}")
    site_dir = subprocess.run([str(py), "-c", "import pybullet, os; print(os.path.dirname(pybullet.__file__))"],
                              capture_output=True, text=True, check=True).stdout.strip()
    assert site_dir.startswith(str(venv))
    out = tmp_path / "fmus"
    env = {**os.environ, "PYTHONPATH": f"{cs.ROOT / 'fmu_src'}{os.pathsep}{cs.ROOT}"}
    env.pop("VIRTUAL_ENV", None)
    # the builders alone (build_fmu.py's command line imports the masters and their packages)
    code = "import sys; from cosim.build import build_plant; build_plant(sys.argv[1])"
    build = subprocess.run([str(py), "-c", code, str(out)], env=env,
                           capture_output=True, text=True, timeout=300, cwd=str(tmp_path))
    assert build.returncode == 0, build.stderr
    d = cs.extract(out / "QuadrupedPlant.fmu", tmp_path / "x")
    assert str(venv).encode() not in (d / "resources" / "python_runtime.txt").read_bytes()
    m = cs.Model(d)
    lines = [*cs.header(m, name="plant", logging=1), *cs.init_lines(m), *cs.step_lines(m, 0, 0, 20), "terminate 0",
             "free 0"]
    run = cs.run_c_host(lines, directory=d, env={"QUADRUPED_FMU_PYTHON": "", "PATH": f"{venv / 'bin'}"}).check()
    assert "found as: python3 on PATH" in run.stderr, run.stderr[-2000:]
    assert set(run.statuses()) == {"ok", "OK"}, run.stderr[-2000:]
    assert f"physics: pybullet {site_dir}/pybullet" in run.stderr, run.stderr[-2000:]

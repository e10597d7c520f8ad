"""The FMUs as a strict FMI host vendor uses them: several of them in one process, on several
threads, under any environment, stepped and restored by the rules.

- one interpreter per process: LegController then QuadrupedPlant, and the reverse, in one C
  host (tests/c_host/multi_host.c) under an environment holding only PATH; a plant after an
  interpreter that cannot give it pybullet is refused with a message naming both;
- two FMUs, and one FMU twice, instantiated at the same moment on two threads: 12 of 12 runs;
- the host's PYTHON* variables (PYTHONIOENCODING=bogus, a PYTHONPATH shadowing the standard
  library) change nothing; no .pyc is written into the unpacked FMU;
- a host that ignores SIGCHLD still gets its interpreter from a python executable;
- fmi2DoStep refuses a step that does not start where the last one ended, and absurd step
  sizes; the plant declares the fixed step it has;
- FMU states: a non-finite field is refused at fmi2SetFMUstate, a changed byte of a
  serialized state at fmi2DeSerializeFMUstate, a larger serialize buffer is fine;
- value references logged unsigned; a resource URI that is not file: is named in a warning.
"""

import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import compliance_fmus as cs
import pytest

MULTI_HOST_SRC = cs.ROOT / "tests" / "c_host" / "multi_host.c"
PLANT, LC, COORDINATION = "QuadrupedPlant", "LegController", "Coordination"
RUNS = 12


@pytest.fixture(scope="module", params=cs.IDENTS)
def m(request):
    return cs.model(request.param)


def venv_path() -> str:
    """PATH holding this venv's python first (as after `. venv/bin/activate`), then the system's."""
    return f"{Path(sys.executable).parent}{os.pathsep}/usr/bin{os.pathsep}/bin"


def base_pybullet() -> list:
    """pybullet's extension in the site-packages of the base interpreter of this venv, if any:
    hidden (see multi) so that an interpreter started from that base has no pybullet, as on a
    machine where only the venv has it."""
    base = Path(sys.base_prefix) / "lib" / f"python3.{sys.version_info[1]}" / "site-packages"
    return sorted(str(p) for p in base.glob("pybullet.*.so"))


def can_hide() -> bool:
    return (os.geteuid() == 0 and shutil.which("unshare") is not None
            and subprocess.run(["unshare", "-m", "true"], capture_output=True).returncode == 0)


def multi(mode, idents, env, steps=20, hide=()):
    """multi_host MODE STEPS over the FMUs `idents` under exactly `env`; with `hide`, in a
    mount namespace where each of those files reads as empty (needs root and unshare)."""
    argv = [str(cs.c_host(MULTI_HOST_SRC)), mode, str(steps), *(str(cs.fmu_dir(i)) for i in idents)]
    if hide:
        mounts = "".join(f"mount --bind /dev/null {shlex.quote(f)} && " for f in hide)
        assign = " ".join(shlex.quote(f"{k}={v}") for k, v in env.items())
        argv = ["unshare", "-m", "sh", "-c", f"{mounts}exec env -i {assign} {' '.join(map(shlex.quote, argv))}"]
        env = None
    proc = subprocess.run(argv, capture_output=True, text=True, timeout=180, env=env)
    lines = [ln.split() for ln in proc.stdout.splitlines() if ln.strip()]
    return proc, lines


# ------------------------------------------------------------------ one interpreter per process
@pytest.mark.parametrize("path", ["venv-first", "system-first"])
@pytest.mark.parametrize("order", [(LC, PLANT), (PLANT, LC)], ids=["controller-first", "plant-first"])
def test_two_fmus_share_the_interpreter_in_either_order(order, path):
    """The first FMU starts the interpreter, the second takes it with what it needs on its
    path: with the system's python3 first on PATH (no pybullet) and the controller first, the
    plant adds the site-packages of the venv's CPython of the same minor version.  The base
    interpreter's own pybullet, if it has one, is hidden (where a mount namespace can)."""
    dirs = venv_path().split(os.pathsep)
    env = {"PATH": os.pathsep.join(dirs if path == "venv-first" else dirs[1:] + dirs[:1])}
    proc, lines = multi("seq+log", order, env, hide=base_pybullet() if can_hide() else ())
    assert proc.returncode == 0, (proc.stdout, proc.stderr[-3000:])
    assert [ln[1:] for ln in lines] == [[i, "instantiate", "ok", "steps", "20", "worst", "OK"] for i in order]
    if order[0] == LC and "found as: python3 on PATH (/usr/bin/python3)" in proc.stderr:
        # the controller took the system's python3: the plant added the venv's site-packages
        assert re.search(r"\[OK\] QuadrupedPlant1 logAll: fmi2Instantiate: Python: CPython \S+ from \S+ \(home \S+\), "
                         r"started by LegController's fmi2Instantiate in this process; with the site-packages \S+",
                         proc.stderr), proc.stderr[-3000:]


def test_a_later_fmu_the_running_interpreter_cannot_serve_is_refused_naming_both():
    """No interpreter of this machine's search has pybullet (no PATH, no QUADRUPED_FMU_PYTHON):
    the controller starts one, and the plant's fmi2Instantiate says which FMU started which
    interpreter, what is missing, and what to do."""
    hide = base_pybullet() if can_hide() else ()
    alone, _ = multi("seq", [PLANT], {}, hide=hide)
    if alone.returncode == 0:
        pytest.skip("an interpreter of this machine's search has pybullet: the refusal cannot be shown")
    proc, lines = multi("seq", [LC, PLANT], {}, hide=hide)
    assert [ln[1:4] for ln in lines] == [[LC, "instantiate", "ok"], [PLANT, "instantiate", "null"]]
    assert re.search(r"fmi2Instantiate: QuadrupedPlant needs pybullet and numpy, and the Python interpreter already "
                     r"running in this process cannot import them: CPython 3\.\d+\.\d+ from \S+ \(home \S+\), "
                     r"started by LegController's fmi2Instantiate in this process; pybullet does not import",
                     proc.stderr), proc.stderr
    assert "set QUADRUPED_FMU_PYTHON (for the whole process)" in proc.stderr


@pytest.mark.parametrize("pair", [(LC, COORDINATION), (LC, LC)], ids=["two-fmus", "one-fmu-twice"])
def test_instantiation_at_the_same_moment_on_two_threads(pair):
    """Each run a new process whose two threads are released into fmi2Instantiate together
    (a barrier), each then stepping its instance: every run succeeds."""
    good, failures = 0, []
    for _ in range(RUNS):
        proc, lines = multi("threads", pair, {}, steps=5)
        if proc.returncode == 0 and len(lines) == 2:
            good += 1
        else:
            failures.append((proc.returncode, proc.stdout, proc.stderr[-1500:]))
    assert good == RUNS, f"{good} of {RUNS} runs succeeded; the first failure: {failures[:1]}"


def test_the_plant_and_two_others_at_the_same_moment_on_three_threads():
    for _ in range(3):
        proc, lines = multi("threads", [PLANT, LC, COORDINATION], {"PATH": venv_path()}, steps=5)
        assert proc.returncode == 0, (proc.stdout, proc.stderr[-3000:])


# ------------------------------------------------------------------ the host's environment
def shadowing_path(tmp_path) -> Path:
    """A PYTHONPATH folder whose site.py and encodings/ would break any interpreter that read it."""
    d = tmp_path / "foreign"
    (d / "encodings").mkdir(parents=True)
    (d / "site.py").write_text("raise ImportError('a foreign site.py from PYTHONPATH was imported')\n")
    (d / "encodings" / "__init__.py").write_text("raise ImportError('foreign encodings from PYTHONPATH')\n")
    return d


def test_the_hosts_python_variables_change_nothing(m, tmp_path):
    lines = cs.nominal_script(m, n=40)
    clean = cs.run_c_host(lines).check()
    pyenv = Path(os.environ.get("PYENV_ROOT") or Path.home() / ".pyenv") / "versions"
    other = next((str(p) for p in sorted(pyenv.glob("3.*/lib/python3.*"))   # another CPython's stdlib
                  if not p.name.endswith(f"3.{sys.version_info[1]}")), "")
    foreign = os.pathsep.join(filter(None, [str(shadowing_path(tmp_path)), other]))
    hostile = cs.run_c_host(lines, env={"PYTHONIOENCODING": "bogus", "PYTHONPATH": foreign,
                                        "PYTHONNOUSERSITE": "", "PYTHONVERBOSE": "1", "PYTHONDEVMODE": "1",
                                        "PYTHONWARNINGS": "error"})
    assert hostile.returncode == 0, (hostile.returncode, hostile.stderr[-2000:])
    assert hostile.values() == clean.values() and "[Error]" not in hostile.stderr
    assert "import " not in hostile.stderr          # PYTHONVERBOSE would print every import


@pytest.mark.parametrize("host", ["c", "fmpy"])
def test_no_pyc_is_written_into_the_unpacked_fmu(m, host, tmp_path):
    d = tmp_path / "fmu"
    # the unpacked FMU as an importer leaves it (without what other tests' own imports of its
    # modules left in the shared extraction)
    shutil.copytree(m.dir, d, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    lines = cs.nominal_script(m, n=5)
    run = (cs.run_c_host(lines, directory=d) if host == "c" else cs.run_fmpy(lines, directory=d)).check()
    assert set(run.statuses()) <= {"ok", "OK"}, run.stderr[-2000:]
    written = [str(p.relative_to(d)) for p in d.rglob("*") if p.name == "__pycache__" or p.suffix == ".pyc"]
    assert not written


def test_a_host_that_ignores_sigchld_finds_its_interpreter():
    """The python executable named by QUADRUPED_FMU_PYTHON is asked for its libpython: its
    exit status is lost when the host ignores SIGCHLD, its answer is not."""
    m = cs.model(LC)
    run = cs.run_c_host(["ignore_sigchld", *cs.header(m, logging=1), "free 0"],
                        env={"QUADRUPED_FMU_PYTHON": sys.executable}).check()
    assert run.statuses("instantiate") == ["ok"], run.stderr
    assert f"found as: QUADRUPED_FMU_PYTHON ({sys.executable})" in run.stderr


# ------------------------------------------------------------------ time and steps
def started(m):
    return [*cs.header(m), *cs.init_lines(m, params=m.case.parameters), *cs.step_lines(m, 0, 0, 2)]


def test_a_step_that_does_not_start_where_the_last_ended_is_refused(m):
    h = m.case.step
    run = cs.run_c_host([*started(m), f"step 0 5.0 {cs.fmt(h)}", "reset 0",
                         *cs.init_lines(m, params=m.case.parameters), *cs.step_lines(m, 0, 0, 2),
                         f"step 0 {cs.fmt(h)} {cs.fmt(h)}", "free 0"]).check()
    assert run.statuses("step") == ["OK", "OK", "Error", "OK", "OK", "Error"], run.stderr
    assert re.search(r"\[Error\] leg logStatusError: fmi2DoStep: currentCommunicationPoint = 5 s, but the last step "
                     r"ended at 0\.002 s", run.stderr), run.stderr
    assert "currentCommunicationPoint = 0.001 s, but the last step ended at 0.002 s" in run.stderr


def test_a_step_after_a_restored_state_starts_at_the_states_time(m):
    h = m.case.step
    run = cs.run_c_host([*started(m), "get_state 0 0", *cs.step_lines(m, 0, 2, 4), "set_state 0 0",
                         f"step 0 {cs.fmt(2 * h)} {cs.fmt(h)}", "last_successful_time 0", "free 0"]).check()
    assert run.statuses("step") == ["OK"] * 5, run.stderr
    assert float(run.lines[-2][2]) == 3 * h


@pytest.mark.parametrize("h", ["1e30", "3601"])
def test_an_absurd_step_size_is_refused(m, h):
    run = cs.run_c_host([*started(m), f"step 0 0.002 {h}", "free 0"], timeout=60).check()
    assert run.statuses("step") == ["OK", "OK", "Error"], run.stderr
    assert re.search(r"fmi2DoStep at t = 0\.002 s: communicationStepSize = \S+ s is longer than the longest step "
                     r"taken \(3600 s\)", run.stderr), run.stderr


def test_the_variable_step_flag_is_honest(m):
    """A model that refuses any step but whole multiples of its own (the plant) declares
    canHandleVariableCommunicationStepSize="false"."""
    assert m.variable_step == (not m.case.fixed_step)


# ------------------------------------------------------------------ FMU states
SER_HEADER = cs.SER_HEADER
with_checksum = cs.with_checksum


def test_a_non_finite_field_of_a_state_is_refused(tmp_path):
    m = cs.model(LC)
    f = tmp_path / "state.bin"
    run = cs.run_c_host([*started(m), "get_state 0 0", f"serialize 0 0 {f}", "free 0"]).check()
    blob = f.read_bytes()
    payload = blob[SER_HEADER:]
    assert b'"omega_sw": ' in payload
    bad = tmp_path / "nan.bin"
    bad.write_bytes(with_checksum(blob[:SER_HEADER] + re.sub(rb'"omega_sw": [^,}]+', b'"omega_sw": NaN', payload)))
    run = cs.run_c_host([*started(m), f"deserialize 0 1 {bad}", "set_state 0 1", *cs.get_lines(m, 0),
                         "free 0"]).check()
    assert run.statuses("deserialize") == ["OK"] and run.statuses("set_state") == ["Error"], run.stderr
    assert re.search(r"setFMUstate: the FMU state's state\.model_state\.core\..*omega_sw is not finite; the instance "
                     r"is unchanged", run.stderr), run.stderr


def test_a_changed_byte_of_a_serialized_state_is_refused_at_deserialization(m, tmp_path):
    f = tmp_path / "state.bin"
    cs.run_c_host([*started(m), "get_state 0 0", f"serialize 0 0 {f}", "free 0"]).check()
    blob = bytearray(f.read_bytes())
    i = blob.index(b"0.", SER_HEADER)           # a digit of a number: still a JSON object
    blob[i] = ord("1")
    bad = tmp_path / "flipped.bin"
    bad.write_bytes(bytes(blob))
    run = cs.run_c_host([*started(m), f"deserialize 0 1 {bad}", "free 0"]).check()
    assert run.statuses("deserialize") == ["Error"], run.stderr
    assert f"serialized FMU state of {m.ident} fail their checksum" in run.stderr


def test_a_larger_serialize_buffer_is_fine(m, tmp_path):
    f = tmp_path / "state.bin"
    run = cs.run_c_host([*started(m), "get_state 0 0", f"serialize 0 0 {f} 100", f"deserialize 0 1 {f}",
                         "set_state 0 1", *cs.step_lines(m, 0, 2, 4), "free 0"]).check()
    assert run.statuses("serialize") == ["OK"] and run.statuses("deserialize") == ["OK"], run.stderr
    assert run.statuses("set_state") == ["OK"] and set(run.statuses("step")) == {"OK"}, run.stderr
    plain = cs.run_c_host([*started(m), *cs.step_lines(m, 0, 2, 4), "free 0"]).check()
    assert run.values() == plain.values()


# ------------------------------------------------------------------ messages
def test_value_references_are_logged_unsigned():
    m = cs.model(LC)
    run = cs.run_c_host([*started(m), "set_real 0 4294967295 1.0", "free 0"]).check()
    assert run.statuses("set_real")[-1] == "Error"
    assert "value reference 4294967295 is not a Real variable" in run.stderr, run.stderr


def test_a_resource_uri_that_is_not_file_is_named_in_a_warning():
    m = cs.model(LC)
    run = cs.run_c_host([f"load {m.ident}", "resource_uri http://example.org/resources",
                         f"instantiate 0 leg {m.guid} 0", "free 0"]).check()
    assert run.statuses("instantiate") == ["ok"], run.stderr
    assert re.search(r"\[Warning\] leg logStatusWarning: fmi2Instantiate: fmuResourceLocation "
                     r"http://example\.org/resources is not a file: URI of an existing folder; using the resources "
                     r"folder beside the binary, /\S+/resources", run.stderr), run.stderr


# ------------------------------------------------------------------ what stays in the host
SIMULATE_TWICE = """
import os, sys
from fmpy import simulate_fmu
for fmu in sys.argv[1:]:
    for _ in range(2):
        simulate_fmu(fmu, stop_time=0.01, output_interval=0.001)
print("dead", [p for p in sys.path if p.endswith("resources") and not os.path.exists(p)])
"""


def test_sys_path_keeps_no_dead_folder_after_simulate_fmu(tmp_path):
    """fmpy's simulate_fmu unpacks each FMU into a temporary folder and removes it after the
    run: the FMU's resources folder is on sys.path only while an instance of it is alive, so
    nothing of it is left; and the plant's pybullet prints nothing on the host's output."""
    proc = subprocess.run([sys.executable, "-c", SIMULATE_TWICE, str(cs.fmu_file(LC)), str(cs.fmu_file(PLANT))],
                          capture_output=True, text=True, timeout=300, cwd=str(tmp_path))
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stdout.splitlines()[-1] == "dead []", proc.stdout
    assert "build time" not in proc.stdout + proc.stderr


def test_the_plant_prints_nothing_on_the_hosts_outputs():
    m = cs.model(PLANT)
    run = cs.run_c_host(cs.nominal_script(m, n=3)).check()
    assert "build time" not in run.stdout + run.stderr, (run.stdout[:500], run.stderr[:500])
    assert set(run.statuses()) <= {"ok", "OK"}, run.stderr[-2000:]


def test_the_users_file_names_the_interpreter(tmp_path):
    """`cosim build --remember-python` writes this python into the user's file, outside the
    FMU; a host without Python then takes it, with its venv's pybullet, with no variable set
    but where the file is (XDG_CONFIG_HOME)."""
    config = tmp_path / "config"
    proc = subprocess.run([sys.executable, str(cs.ROOT / "build_fmu.py"), "--remember-python", "--out",
                           str(tmp_path / "fmus")], capture_output=True, text=True, timeout=300,
                          env={**os.environ, "XDG_CONFIG_HOME": str(config)}, cwd=str(tmp_path))
    assert proc.returncode == 0, proc.stderr
    named = config / "quadruped-fmu" / "python"
    assert named.read_text() == sys.executable + "\n"
    m = cs.model(PLANT)
    run = cs.run_c_host(cs.header(m, logging=1) + ["free 0"],
                        env={"QUADRUPED_FMU_PYTHON": "", "XDG_CONFIG_HOME": str(config)}).check()
    assert run.statuses("instantiate") == ["ok"], run.stderr[-2000:]
    assert f"found as: the interpreter named in {named} ({sys.executable})" in run.stderr, run.stderr[-2000:]

"""LegController3.fmu, the leg controller as an FMI 3.0 co-simulation FMU (cosim/build/fmi3.py,
fmu_src/loader/lc_fmi3.c), against LegController.fmu (FMI 2.0) built from the same tree:

- fmpy's validation (no problems) and the FMI 3.0 XSD (fmpy's copy, with lxml);
- the modelDescription: the FMI 2.0 scalars x[1..n] as FMI 3.0 arrays with a Dimension, with
  the same units, start values, causality/variability/initial and element descriptions; the
  same parameter names; ModelStructure complete (every output an Output and an
  InitialUnknown), its dependencies those of the FMI 2.0 ModelStructure per array;
- a C host (tests/c_host/fmi3_host.c, compiled against fmpy's copy of the official FMI 3.0
  headers) under an empty environment (env -i: no Python in the process, no PYTHON*
  variables): the nominal run bit-identical to the same script through fmpy's FMI 3 API in
  another process; the FMU state got, set and serialized (round trip); every bad input an
  fmi3Error with a message naming it, recovered by fmi3Reset; a wrong instantiationToken
  refused; 500 instantiate/free cycles with bounded memory;
- two builds give the same bytes; `build --fmi 3 --ssp` is refused;
- the walk (cosim.masters.native.run_walk, fmi=3: four instances through fmpy's FMI 3 API) equals the
  FMI 2.0 walk bit for bit (tolerance 0), records, transitions and summary figures, with both
  FMUs loaded in one interpreter.

    python tests/test_fmi3.py fmpy FMU_DIR < SCRIPT     # the fmpy side of the C host's script
"""

import math
import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import compliance_fmus as cs
import pytest

IDENT = "LegController3"
N_STEPS = 200
CYCLES, WARMUP, MAX_GROWTH_KB = 500, 50, 4096   # as the FMI 2.0 suite (test_compliance_lifecycle)
C_HOST_SRC = cs.ROOT / "tests" / "c_host" / "fmi3_host.c"


# ------------------------------------------------------------------ building and hosts
def build_fmu3(out: Path) -> Path:
    """LegController3.fmu built from the working tree in a fresh interpreter."""
    from cosim import build

    out.mkdir(parents=True, exist_ok=True)
    return build.build_in_fresh_process("controller3", out)


@pytest.fixture(scope="module")
def fmu3():
    return build_fmu3(cs.work_dir() / "fmu" / IDENT)


@pytest.fixture(scope="module")
def dir3(fmu3):
    return cs.extract(fmu3, cs.work_dir() / "extracted" / IDENT)


@pytest.fixture(scope="module")
def md3(dir3):
    from fmpy import read_model_description
    return read_model_description(str(dir3))


@pytest.fixture(scope="module")
def md2():
    from fmpy import read_model_description
    return read_model_description(str(cs.fmu_dir("LegController")))


@pytest.fixture(scope="module", name="host3")
def host3_fixture():
    exe = cs.work_dir() / "fmi3_host"
    cc = os.environ.get("CC") or shutil.which("gcc") or shutil.which("cc")
    cmd = [cc, "-std=gnu11", "-O1", "-Wall", "-Wextra", "-Werror", f"-I{cs.fmpy_c_code()}", str(C_HOST_SRC),
           "-o", str(exe), "-ldl"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0, f"compiling the C host failed: {' '.join(cmd)}\n{proc.stderr}"
    return exe


def run_c(host, directory, lines, env=None):
    proc = subprocess.run([str(host), str(directory), IDENT], input="\n".join(lines) + "\n", capture_output=True,
                          text=True, timeout=300, env={} if env is None else env)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout.splitlines(), proc.stderr


def run_fmpy(directory, lines):
    proc = subprocess.run([sys.executable, __file__, "fmpy", str(directory)], input="\n".join(lines) + "\n",
                          capture_output=True, text=True, timeout=300, cwd=str(cs.ROOT))
    assert proc.returncode == 0, proc.stderr
    return proc.stdout.splitlines(), proc.stderr


# ------------------------------------------------------------------ scripts
class Vars:
    """FMI 3.0 value references and sizes of the built FMU."""

    def __init__(self, md):
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.size = {v.name: (int(v.dimensions[0].start) if v.dimensions else 1) for v in md.modelVariables}
        self.type = {v.name: v.type for v in md.modelVariables}
        self.token = md.guid


def arrays(values: dict) -> dict:
    """{FMI 3.0 variable: [values]} of {FMI 2.0 scalar name: value}."""
    out = {}
    for name, x in values.items():
        m = re.fullmatch(r"(.+)\[(\d+)\]", name)
        base, j = (m.group(1), int(m.group(2))) if m else (name, 1)
        out.setdefault(base, {})[j] = x
    return {k: [d[j] for j in sorted(d)] for k, d in out.items()}


def set_lines(v: Vars, values: dict):
    lines = []
    for name, xs in arrays(values).items():
        if v.type[name] == "Boolean":
            lines.append(f"set_bool {v.vr[name]} {int(bool(xs[0]))}")
        else:
            lines.append(f"set_f64 {v.vr[name]} " + " ".join(repr(float(x)) for x in xs))
    return lines


OUTPUTS = ("tau", "phi", "r_ref", "v_ref", "theta_ref", "dtheta_ref")


def get_lines(v: Vars):
    return [f"get_f64 {v.vr[n]} {v.size[n]}" for n in OUTPUTS] + [f"get_bool {v.vr['stance']}"]


def params_at_full(v: Vars):
    """The nominal parameters, arrays completed from the defaults (an FMI 3.0 array is set whole)."""
    from lc_core.params import DEFAULTS
    p = dict(cs.NOMINAL_PARAMETERS)
    for name in list(p):
        m = re.fullmatch(r"(.+)\[(\d+)\]", name)
        if m:
            for j in range(1, v.size[m.group(1)] + 1):
                p.setdefault(f"{m.group(1)}[{j}]", DEFAULTS[f"{m.group(1)}[{j}]"])
    return p


def nominal_script(v: Vars, n=N_STEPS, h=cs.STEP):
    lines = [f"instantiate leg {v.token} 0", "enter 0"] + set_lines(v, params_at_full(v))
    lines += set_lines(v, cs.inputs_at(0)) + get_lines(v) + ["exit"] + get_lines(v)
    for k in range(n):
        lines += set_lines(v, cs.inputs_at(k)) + get_lines(v) + [f"step {k * h!r} {h!r}"]
    return lines + get_lines(v) + ["terminate", "free"]


def statuses(lines):
    return [ln.split()[1] for ln in lines if len(ln.split()) > 1 and ln.split()[0] not in ("instantiate", "free")]


# ------------------------------------------------------------------ the modelDescription
def test_fmpy_validation_and_the_fmi3_schema(fmu3, dir3):
    import fmpy
    from fmpy.validation import validate_fmu
    from lxml import etree

    assert validate_fmu(str(fmu3)) == []
    xsd = Path(fmpy.__file__).resolve().parent / "schema" / "fmi3" / "fmi3ModelDescription.xsd"
    schema = etree.XMLSchema(etree.parse(str(xsd)))
    doc = etree.parse(str(dir3 / "modelDescription.xml"))
    assert schema.validate(doc), "\n".join(str(e) for e in schema.error_log)
    assert doc.getroot().get("fmiVersion") == "3.0"


def test_variables_are_the_fmi2_scalars_as_arrays(md2, md3):
    by2 = {v.name: v for v in md2.modelVariables}
    seen = set()
    for v in md3.modelVariables:
        if v.causality == "independent":
            assert v.name == "time" and v.type == "Float64"
            continue
        n = int(v.dimensions[0].start) if v.dimensions else 1
        names = [f"{v.name}[{j}]" for j in range(1, n + 1)] if v.dimensions else [v.name]
        scalars = [by2[s] for s in names]
        seen.update(names)
        assert v.type == {"Real": "Float64", "Boolean": "Boolean"}[scalars[0].type]
        for s in scalars:
            assert (s.causality, s.variability, s.initial) == (v.causality, v.variability, v.initial), s.name
            assert s.unit == v.unit, s.name
            assert s.description in v.description, s.name
        if scalars[0].start is not None:
            assert v.start.split() == [s.start for s in scalars] if v.dimensions else v.start == scalars[0].start
    assert seen == set(by2), "every FMI 2.0 variable is an FMI 3.0 variable or an element of one"
    arrays3 = {v.name for v in md3.modelVariables if v.dimensions}
    assert {"theta", "dtheta", "tau", "r_ref", "v_ref", "theta_ref", "dtheta_ref", "l", "Kp", "Kd"} <= arrays3
    units = {u.name for u in md3.unitDefinitions}
    assert {v.unit for v in md3.modelVariables if v.unit} <= units


def test_model_structure_complete_with_the_fmi2_dependencies(md2, md3):
    base = {v: re.sub(r"\[\d+\]$", "", v.name) for v in md2.modelVariables}
    outputs3 = {v.name for v in md3.modelVariables if v.causality == "output"}
    for kind2, kind3 in (("outputs", "outputs"), ("initialUnknowns", "initialUnknowns")):
        got = {u.variable.name: {d.name for d in u.dependencies} for u in getattr(md3, kind3)}
        assert set(got) == outputs3, kind3
        want = {}
        for u in getattr(md2, kind2):
            want.setdefault(base[u.variable], set()).update(base[d] for d in u.dependencies)
        assert got == want, kind3
    tau = next(u for u in md3.outputs if u.variable.name == "tau")
    assert {d.name for d in tau.dependencies} == {"theta", "dtheta"}          # eq. 4.12, direct feedthrough


def test_same_parameters_and_capabilities(md2, md3):
    def params(md):
        return {re.sub(r"\[\d+\]$", "", v.name) for v in md.modelVariables if v.causality == "parameter"}

    assert params(md3) == params(md2)
    cs3 = md3.coSimulation
    assert cs3.modelIdentifier == IDENT
    assert cs3.canGetAndSetFMUstate and cs3.canSerializeFMUstate and cs3.canHandleVariableCommunicationStepSize
    assert not cs3.hasEventMode and not cs3.providesIntermediateUpdate


def test_fmpy_simulates_it(fmu3):
    import numpy as np
    from fmpy import simulate_fmu

    r = simulate_fmu(str(fmu3), stop_time=0.3, output_interval=1e-3, output=["tau", "phi", "stance", "r_ref"])
    assert len(r) == 301 and r["time"][-1] == pytest.approx(0.3)
    assert np.isfinite(r["tau"]).all() and r["tau"].shape == (301, 3) and r["r_ref"].shape == (301, 2)
    assert r["phi"][0] == pytest.approx(2 * math.pi) and len(set(r["phi"])) > 200      # the oscillator runs
    assert r["stance"][0] and not r["stance"][-1]      # a lift-off at t = 0 (stance_start, no load)


# ------------------------------------------------------------------ hosts
def test_c_host_without_python_bit_identical_to_fmpy(dir3, md3, host3):
    v = Vars(md3)
    script = nominal_script(v)
    c, c_log = run_c(host3, dir3, script)               # env -i
    f, _ = run_fmpy(dir3, script)
    assert c[0] == "instantiate ok"
    assert set(statuses(c)) == {"OK"}, c_log
    assert c == f, "the C host (no Python in the process) and fmpy give different lines"
    gets = [ln for ln in c if ln.startswith("get_f64")]
    assert len(set(gets)) > N_STEPS, "the outputs should change over the run"
    stance = [ln.split()[2] for ln in c if ln.startswith("get_bool")]
    assert {"0", "1"} <= set(stance), "the run should see swing and stance"


def test_fmu_state_round_trip(dir3, md3, host3):
    v = Vars(md3)
    head = [f"instantiate leg {v.token} 0", "enter 0"] + set_lines(v, cs.inputs_at(0)) + ["exit"]

    def steps(k0, k1):
        return sum((set_lines(v, cs.inputs_at(k)) + [f"step {k * 1e-3!r} 0.001"] for k in range(k0, k1)), [])

    lines = head + steps(0, 50) + ["get_state 0"] + steps(50, 120) + get_lines(v)
    lines += ["set_state 0"] + steps(50, 120) + get_lines(v)
    lines += ["reserialize 0 1", "set_state 1"] + steps(50, 120) + get_lines(v)
    out, log = run_c(host3, dir3, lines)
    assert set(statuses(out)) == {"OK"}, log
    gets = [ln for ln in out if ln.startswith(("get_f64", "get_bool"))]
    k = len(get_lines(v))
    first, again, deserialized = gets[:k], gets[k:2 * k], gets[2 * k:]
    assert first == again == deserialized
    steps_out = [ln for ln in out if ln.startswith("step")]
    assert steps_out[50:120] == steps_out[120:190] == steps_out[190:260], "lastSuccessfulTime restored"
    f, _ = run_fmpy(dir3, lines)
    assert f == out


def test_state_serialized_in_the_c_host_restores_in_fmpy(dir3, md3, host3, tmp_path):
    """A state serialized where the loader started Python itself (env -i) is set in fmpy's
    process: the futures are the same bits."""
    v = Vars(md3)
    state = tmp_path / "state.bin"
    future = sum((set_lines(v, cs.inputs_at(k)) + [f"step {k * 1e-3!r} 0.001"] + get_lines(v)
                  for k in range(60, 100)), [])
    head = [f"instantiate leg {v.token} 0", "enter 0"] + set_lines(v, params_at_full(v)) + ["exit"]
    c_lines = head + sum((set_lines(v, cs.inputs_at(k)) + [f"step {k * 1e-3!r} 0.001"] for k in range(60)), [])
    c, c_log = run_c(host3, dir3, c_lines + ["get_state 0", f"serialize 0 {state}"] + future)
    f, f_log = run_fmpy(dir3, head + [f"deserialize 0 {state}", "set_state 0"] + future)
    assert set(statuses(c)) == {"OK"} and set(statuses(f)) == {"OK"}, c_log + f_log
    assert c[-len(future):] == f[-len(future):]


def test_c_host_in_a_hostile_environment_gives_the_same_bits(dir3, md3, host3):
    v = Vars(md3)
    script = nominal_script(v, n=50)
    clean, _ = run_c(host3, dir3, script)
    hostile, log = run_c(host3, dir3, script, env={"PYTHONHOME": "/nonexistent", "PYTHONPATH": "/nonexistent/lib",
                                                   "PYTHONSTARTUP": "/nonexistent/x.py", "LC_ALL": "de_DE.UTF-8"})
    assert hostile == clean, log


def bad_cases(v: Vars):
    """(name, lines after instantiation, status line expected, message excerpt)."""
    init = ["enter 0", "exit"]
    nan = float("nan")
    return [
        ("non-finite input", init + [f"set_f64 {v.vr['f_n']} nan"], "set_f64 Error", "input f_n = nan is not finite"),
        ("non-finite array element", init + [f"set_f64 {v.vr['theta']} 0.5 {nan!r} 2.0"], "set_f64 Error",
         "input theta[2] = nan is not finite"),
        ("nValues not the array's size", init + [f"set_f64 {v.vr['theta']} 0.5"], "set_f64 Error",
         "nValues = 1, but the 1 value references hold 3 values"),
        ("unknown value reference", init + ["get_f64 999 1"], "get_f64 Error",
         "value reference 999 is not a Float64 variable"),
        ("Boolean read as Float64", init + [f"get_f64 {v.vr['stance']} 1"], "get_f64 Error",
         f"value reference {v.vr['stance']} is not a Float64 variable"),
        ("the independent variable set", init + [f"set_f64 {v.vr['time']} 1.0"], "set_f64 Error",
         "time is the independent variable and cannot be set"),
        ("an output set", init + [f"set_f64 {v.vr['phi']} 1.0"], "set_f64 Error", "phi is an output and cannot be set"),
        ("fixed parameter after initialization", init + [f"set_f64 {v.vr['beta']} 0.7"], "set_f64 Error",
         "beta is a fixed parameter and cannot be set after initialization"),
        ("parameter out of range", ["enter 0", f"set_f64 {v.vr['beta']} 2.0", "exit"], "exit Error",
         "parameter beta = 2.0 is outside its range"),
        ("step size 0", init + ["step 0 0"], "step Error", "communicationStepSize = 0 s must be finite and > 0"),
        ("doStep before initialization", ["step 0 0.001"], "step Error",
         "fmi3DoStep: illegal call sequence: called in state instantiated"),
        ("calls after an error", init + [f"set_f64 {v.vr['f_n']} nan", "step 0 0.001"], "step Error",
         "fmi3DoStep: not allowed in the error state"),
    ]


@pytest.mark.parametrize("case", range(12))
def test_bad_input_gives_fmi3_error_with_a_message_and_reset_recovers(dir3, md3, host3, case):
    v = Vars(md3)
    cases = bad_cases(v)
    assert len(cases) == 12
    name, lines, expected, excerpt = cases[case]
    out, log = run_c(host3, dir3, [f"instantiate leg {v.token} 1"] + lines + ["reset", "enter 0", "exit",
                                                                            "step 0 0.001", "free"])
    assert any(o.startswith(expected) for o in out[1:1 + len(lines)]), f"{name}: {out}"
    errors = [ln for ln in log.splitlines() if ln.startswith("[Error]")]
    assert any(excerpt in e for e in errors), f"{name}: {errors}"
    assert not any("fmi2" in e for e in errors), f"{name}: an FMI 2.0 name in an FMI 3.0 message: {errors}"
    assert out[-5:] == ["reset OK", "enter OK", "exit OK", "step OK 0.001", "free ok"], \
        f"{name}: fmi3Reset makes the instance usable: {out}"


def test_wrong_instantiation_token_is_refused(dir3, md3, host3):
    out, log = run_c(host3, dir3, ["instantiate leg {00000000-0000-0000-0000-000000000001} 0"])
    assert out == ["instantiate null"]
    assert "instantiationToken {00000000-0000-0000-0000-000000000001} does not match" in log


def test_500_instantiate_free_cycles_bounded_memory(dir3, md3, host3):
    out, log = run_c(host3, dir3, [f"cycles {CYCLES} {WARMUP} {md3.guid}"])
    m = re.fullmatch(r"cycles (\d+) worst (\w+) rss_kb_after_warmup (\d+) rss_kb_end (\d+)", out[-1])
    assert m and m.group(2) == "OK", (out, log)
    growth = int(m.group(4)) - int(m.group(3))
    print(f"{CYCLES} instantiate/free cycles (C host, env -i): RSS +{growth} kB after {WARMUP}")
    assert growth < MAX_GROWTH_KB


# ------------------------------------------------------------------ the build
def test_build_is_reproducible(fmu3, tmp_path):
    """Two builds at the same time (two processes, so two hash seeds) give the same bytes."""
    code = "import pathlib, sys; from cosim import build; build.build_controller3(pathlib.Path(sys.argv[1]))"
    procs = [subprocess.Popen([sys.executable, "-c", code, str(tmp_path / d)], cwd=str(cs.ROOT), text=True,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE) for d in "ab"]
    for proc in procs:
        _, err = proc.communicate(timeout=300)
        assert proc.returncode == 0, err
    assert (tmp_path / "a" / f"{IDENT}.fmu").read_bytes() == (tmp_path / "b" / f"{IDENT}.fmu").read_bytes()
    names = zipfile.ZipFile(fmu3).namelist()
    assert "binaries/x86_64-linux/LegController3.so" in names and not any("linux64" in n for n in names)
    prefix = zipfile.ZipFile(fmu3).read("resources/slavemodule.txt").decode().strip()[:-len("_leg_controller3_fmu")]
    assert re.fullmatch(rf"_{IDENT}_[0-9a-f]{{10}}", prefix), prefix
    assert f"resources/{prefix}_leg_controller_fmu.py" in names and f"resources/{prefix}_fmu_base.py" in names
    with zipfile.ZipFile(fmu3) as z:        # no path of the build machine but the runtime record's
        leaks = [n for n in names if n != "resources/python_runtime.txt"
                 and any(p in z.read(n) for p in (str(cs.ROOT).encode(), b"lc_build_", b"lc_fmi3_stage_"))]
    assert not leaks


def test_build_fmi3_with_ssp_is_refused(tmp_path):
    proc = subprocess.run([sys.executable, str(cs.ROOT / "build_fmu.py"), "--fmi", "3", "--ssp", "--out",
                           str(tmp_path)], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 3 and "--ssp" in proc.stderr
    assert not list(tmp_path.iterdir())


# ------------------------------------------------------------------ the walk
@pytest.mark.parametrize("coordinated", [False, True], ids=["plain", "coordinated"])
def test_fmi3_walk_equals_fmi2_walk_bit_for_bit(fmu3, coordinated):
    """The default walk (1 s), and with the coordination (0.5 s; Coordination.fmu, FMI 2.0,
    sets the controllers' omega_mod and chi_mod at every step)."""
    import numpy as np

    from cosim.masters.native import run_walk
    from cosim.scenario.model import Scenario

    overrides = ["sim.duration=0.5", "coordination.enabled=true"] if coordinated else ["sim.duration=1.0"]
    coordination = cs.fmu_file("Coordination") if coordinated else None
    walks = {}
    for fmi, path in ((2, cs.fmu_file("LegController")), (3, fmu3)):
        scenario = Scenario.load(None, overrides)
        walks[fmi] = run_walk(scenario, fmu_path=path, fmi=fmi, coordination_fmu=coordination)
    a, b = walks[2], walks[3]
    assert a.summary["status"] == b.summary["status"] == "ok"
    assert a.records.dtype == b.records.dtype and len(a.records) == len(b.records)
    for name in a.records.dtype.names:
        assert np.array_equal(a.records[name], b.records[name]), name        # tolerance 0
    assert a.transitions == b.transitions and len(a.transitions) > 0
    if coordinated:      # the coordination acted on the controllers' inputs (chi_mod)
        assert any((a.records[f"{leg}_chi"] != a.records[f"{leg}_chi"][0]).any() for leg in ("LF", "RF", "LH", "RH"))
    timing = {"wall_time_s", "realtime_factor"}
    assert {k: v for k, v in a.summary.items() if k not in timing} == \
        {k: v for k, v in b.summary.items() if k not in timing}


# ------------------------------------------------------------------ the fmpy side of the scripts
def fmpy_interpret(directory: str, script):
    """Run a fmi3_host script through fmpy's FMI 3 API (FMU3Slave), printing the same lines."""
    from fmpy import read_model_description
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi3 import FMU3Slave

    md = read_model_description(directory)
    names = ["OK", "Warning", "Discard", "Error", "Fatal"]
    fmu, states = None, {}

    def log(env, status, category, message):
        print(f"[{names[status]}] {category.decode()}: {message.decode()}", file=sys.stderr)

    def call(fn, *args):
        try:
            r = fn(*args)
            return "OK", r
        except FMICallException as e:
            return names[e.status], None

    for line in script:
        w = line.split()
        if not w:
            continue
        cmd = w[0]
        if cmd == "instantiate":
            fmu = FMU3Slave(guid=w[2], unzipDirectory=directory, modelIdentifier=md.coSimulation.modelIdentifier,
                            instanceName=w[1])
            try:
                fmu.instantiate(loggingOn=w[3] == "1", logMessage=log)
                print("instantiate ok")
            except Exception:  # noqa: BLE001  (fmpy raises a bare Exception for NULL)
                print("instantiate null")
        elif cmd == "enter":
            print("enter", call(fmu.enterInitializationMode, None, float(w[1]))[0])
        elif cmd in ("exit", "terminate", "reset"):
            fn = {"exit": fmu.exitInitializationMode, "terminate": fmu.terminate, "reset": fmu.reset}[cmd]
            print(cmd, call(fn)[0])
        elif cmd == "free":
            fmu.freeInstance()
            print("free ok")
        elif cmd == "set_f64":
            print("set_f64", call(fmu.setFloat64, [int(w[1])], [float(x) for x in w[2:]])[0])
        elif cmd == "get_f64":
            st, vals = call(fmu.getFloat64, [int(w[1])], int(w[2]))
            print(" ".join(["get_f64", st] + [f"{x:.17g}" if math.isfinite(x) else repr(x) for x in
                                              (vals or [0.0] * int(w[2]))]))
        elif cmd == "set_bool":
            print("set_bool", call(fmu.setBoolean, [int(w[1])], [w[2] == "1"])[0])
        elif cmd == "get_bool":
            st, vals = call(fmu.getBoolean, [int(w[1])])
            print(f"get_bool {st} {int(bool(vals[0])) if vals else 0}")
        elif cmd == "step":
            st, r = call(fmu.doStep, float(w[1]), float(w[2]))
            print(f"step {st} {r[3] if r else -1.0:.17g}")
        elif cmd == "get_state":
            st, s = call(fmu.getFMUState)
            states[int(w[1])] = s
            print("get_state", st)
        elif cmd == "set_state":
            print("set_state", call(fmu.setFMUState, states[int(w[1])])[0])
        elif cmd == "reserialize":
            st, data = call(fmu.serializeFMUState, states[int(w[1])])
            if st == "OK":
                st, states[int(w[2])] = call(fmu.deserializeFMUState, data)
            print(f"reserialize {st} {len(data) if data else 0}")
        elif cmd == "serialize":
            st, data = call(fmu.serializeFMUState, states[int(w[1])])
            Path(w[2]).write_bytes(data or b"")
            print(f"serialize {st} {len(data) if data else 0}")
        elif cmd == "deserialize":
            data = Path(w[2]).read_bytes()
            st, states[int(w[1])] = call(fmu.deserializeFMUState, data)
            print(f"deserialize {st} {len(data)}")
        else:
            raise ValueError(f"bad command {line!r}")
        sys.stdout.flush()


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "fmpy":
        fmpy_interpret(os.path.abspath(sys.argv[2]), sys.stdin.read().splitlines())
    else:
        sys.exit("usage: python tests/test_fmi3.py fmpy FMU_DIR < SCRIPT")

"""The FMUs of the FMI compliance suite (tests/test_compliance_*.py) and what runs them.

The suite runs over every FMU of the project, as the Reference-FMUs run one test over every
model: FMUS lists them (adding an FMU is one entry: its identifier, its builder in
cosim.build, a deterministic input sequence and the parameters of the nominal run); a test
module parametrizes its fixture `m` over IDENTS, and uses LegController alone (`lc`) only
where a check is about that model's own behaviour.

- builds each FMU once per test session (cosim.build.<builder> in a fresh process, into a
  temporary folder) and extracts it; compiles the C host tests/c_host/fmi2_host.c once;
- writes host scripts (the small command language of fmi2_host, see its header comment) and
  runs them in a subprocess through the C host (under an empty environment, like `env -i`)
  or through fmpy (tests/compliance_importers.py run as a script interprets the same commands
  with fmpy.fmi2.FMU2Slave and prints the same lines);
- runs the four-instance fixed-step co-simulation through libcosimpy and ecospy, and the same
  arrangement through fmpy, with the exact communication points each engine uses.
"""

import atexit
import os
import platform
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import compliance_importers

ROOT = Path(__file__).resolve().parents[1]

C_HOST_SRC = ROOT / "tests" / "c_host" / "fmi2_host.c"
MODEL_IDENTIFIER = "LegController"   # the model of the checks that are about the controller's behaviour
STEP = 1e-3          # communication step of the runs [s]
N_STEPS = 300        # a few hundred doSteps

_cache = {}


def work_dir() -> Path:
    """A private temporary folder for this process, removed at exit."""
    if "work" not in _cache:
        d = Path(tempfile.mkdtemp(prefix="lc_compliance_"))
        atexit.register(shutil.rmtree, d, ignore_errors=True)
        _cache["work"] = d
    return _cache["work"]


def fmu_file(ident: str = MODEL_IDENTIFIER) -> Path:
    """<ident>.fmu, built once per process from the working tree, in a fresh interpreter (once
    a pythonfmu FMU is loaded, `pythonfmu` in a process is that FMU's bundled copy)."""
    key = ("fmu", ident)
    if key not in _cache:
        out = work_dir() / "fmu" / ident
        out.mkdir(parents=True, exist_ok=True)
        code = f"import pathlib, sys; from cosim import build; build.{CASES[ident].builder}(pathlib.Path(sys.argv[1]))"
        proc = subprocess.run([sys.executable, "-c", code, str(out)], capture_output=True, text=True,
                              cwd=str(ROOT), timeout=300)
        if proc.returncode != 0:
            raise RuntimeError(f"building {ident}.fmu failed:\n{proc.stdout}{proc.stderr}")
        _cache[key] = out / f"{ident}.fmu"
    return _cache[key]


def extract(fmu: Path, dest: Path) -> Path:
    """Unzip an FMU, keeping the executable bit of the binaries."""
    dest = Path(dest)
    with zipfile.ZipFile(fmu) as z:
        for info in z.infolist():
            z.extract(info, dest)
            mode = (info.external_attr >> 16) & 0o777
            if mode:
                os.chmod(dest / info.filename, mode)
    return dest


def fmu_dir(ident: str = MODEL_IDENTIFIER) -> Path:
    key = ("dir", ident)
    if key not in _cache:
        _cache[key] = extract(fmu_file(ident), work_dir() / "extracted" / ident)
    return _cache[key]


def fmpy_c_code() -> Path:
    import fmpy
    return Path(fmpy.__file__).resolve().parent / "c-code"


def c_host(source: Path = C_HOST_SRC) -> Path:
    """A C host of tests/c_host/ (fmi2_host.c by default), compiled once with the system's C
    compiler against fmpy's FMI 2.0 headers."""
    key = ("host", Path(source).name)
    if key not in _cache:
        exe = work_dir() / Path(source).stem
        cc = os.environ.get("CC") or shutil.which("gcc") or shutil.which("cc")
        cmd = [cc, "-std=gnu11", "-O1", "-Wall", "-Wextra", "-Werror", f"-I{fmpy_c_code()}",
               str(source), "-o", str(exe), "-ldl", "-pthread"]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            raise RuntimeError(f"compiling the C host failed: {' '.join(cmd)}\n{proc.stderr}")
        _cache[key] = exe
    return _cache[key]


# ---------------------------------------------------------------- the model
class Model:
    """What the scripts need from modelDescription.xml."""

    def __init__(self, directory: Path):
        from fmpy import read_model_description
        self.dir = Path(directory)
        self.md = read_model_description(str(Path(directory) / "modelDescription.xml"))
        self.ident = self.md.coSimulation.modelIdentifier
        self.case = CASES[self.ident]
        self.variable_step = bool(self.md.coSimulation.canHandleVariableCommunicationStepSize)
        self.guid = self.md.guid
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.inputs = [v.name for v in self.md.modelVariables if v.causality == "input"]
        self.parameters = [v.name for v in self.md.modelVariables if v.causality == "parameter"]
        self.outputs = [v.name for v in self.md.modelVariables if v.causality == "output"]
        self.real_outputs = [n for n in self.outputs if self.vars[n].type == "Real"]
        self.bool_outputs = [n for n in self.outputs if self.vars[n].type == "Boolean"]

    def start(self, name):
        v = self.vars[name]
        if v.type == "Boolean":
            return str(v.start).lower() in ("true", "1")
        return float(v.start) if v.type == "Real" else v.start

    def inputs_at(self, k: int) -> dict:
        return self.case.inputs_at(k)


def model(ident: str = MODEL_IDENTIFIER) -> Model:
    key = ("model", ident)
    if key not in _cache:
        _cache[key] = Model(fmu_dir(ident))
    return _cache[key]


def inputs_at(k: int) -> dict:
    """A deterministic input sequence (exact double arithmetic, so every host gets the same
    bits): a load profile that makes the leg cycle through stance and swing, and joint
    measurements wandering around the nominal posture."""
    f_n = float((k * 7) % 23) if (k // 40) % 3 else 0.0
    return {
        "f_n": f_n,
        "theta[1]": 0.5235987755982988 + 0.002 * ((k % 50) - 25),
        "theta[2]": 2.0943951023931957 - 0.001 * (k % 40),
        "theta[3]": 2.0943951023931957 + 0.0005 * ((k % 7) - 3),
        "dtheta[1]": 0.01 * ((k % 11) - 5),
        "dtheta[2]": -0.02 * ((k % 13) - 6),
        "dtheta[3]": 0.015 * ((k % 5) - 2),
        "omega_mod": 0.5 if k % 90 < 30 else 0.0,
        "chi_mod": 1.0 if k % 70 < 10 else 0.0,
    }


NOMINAL_PARAMETERS = {"Kp[1]": 7.0, "Kd[2]": 0.09, "h_tc": 0.025}


def plant_inputs_at(k: int) -> dict:
    """QuadrupedPlant: joint torques (exact doubles) that move every joint both ways."""
    from lc_core.interface import LEGS
    return {f"{leg}.tau[{j}]": 0.0625 * (((k + 7 * i + 3 * j) % 17) - 8) / 8.0
            for i, leg in enumerate(LEGS) for j in (1, 2, 3)}


def coordination_inputs_at(k: int) -> dict:
    """Coordination: the legs' stance and phase as four leg controllers would give them (exact
    doubles), each leg with its own cycle (100, 97, 99, 89 steps) so that their relative phases
    drift over the run: every rule acts (rule 3 on both sides), and with the nominal run's long
    window_touchdown the outputs change at most steps (the hosts' tests want them to move)."""
    from lc_core.interface import LEGS
    out = {}
    for i, leg in enumerate(LEGS):
        phi = 0.0625 * ((k + (0, 50, 10, 60)[i]) % (100, 97, 99, 89)[i])      # [0, 6.1875] rad
        out[f"{leg}.stance"] = phi > 1.5
        out[f"{leg}.phi"] = phi
    return out


@dataclass(frozen=True)
class FmuCase:
    """One FMU of the project, as the compliance suite runs it."""
    ident: str                            # modelIdentifier
    builder: str                          # the function of cosim.build that builds it into a folder
    inputs_at: Callable[[int], dict]      # the inputs at step k of the nominal run
    parameters: dict = field(default_factory=dict)   # the nominal run's parameter values
    step: float = STEP                    # its communication step [s]
    pooled: bool = True                   # its loader keeps freed instances, reset, for reuse
    fixed_step: bool = False              # it takes whole multiples of its step only (others: fmi2Discard)


FMUS = [
    FmuCase("LegController", "build", inputs_at, NOMINAL_PARAMETERS),
    FmuCase("QuadrupedPlant", "build_plant", plant_inputs_at, {"filter_tau": 0.004, "release_floor": 0.4},
            pooled=False, fixed_step=True),
    FmuCase("Coordination", "build_coordination", coordination_inputs_at,
            {"omega_swing": 0.5, "chi_contra": 1.5, "window_touchdown": 4.5}),
]
CASES = {c.ident: c for c in FMUS}
IDENTS = [c.ident for c in FMUS]


def fmt(x) -> str:
    return repr(float(x)) if not isinstance(x, bool) else str(int(x))


def set_lines(m: Model, slot: int, values: dict):
    reals = [(m.vr[n], v) for n, v in values.items() if m.vars[n].type == "Real"]
    bools = [(m.vr[n], v) for n, v in values.items() if m.vars[n].type == "Boolean"]
    out = []
    if reals:
        out.append(f"set_real {slot} " + " ".join(f"{vr} {fmt(v)}" for vr, v in reals))
    if bools:
        out.append(f"set_bool {slot} " + " ".join(f"{vr} {int(bool(v))}" for vr, v in bools))
    return out


def get_lines(m: Model, slot: int):
    """Read every output: one get_real line, and one get_bool line if the model has Booleans."""
    return [f"get_real {slot} " + " ".join(str(m.vr[n]) for n in m.real_outputs),
            *([f"get_bool {slot} " + " ".join(str(m.vr[n]) for n in m.bool_outputs)] if m.bool_outputs else [])]


def header(m: Model, slot=0, name="leg", logging=0):
    return ["load " + m.ident, f"instantiate {slot} {name} {m.guid} {logging}"]


def init_lines(m: Model, slot=0, params=None, k0=0):
    return [f"setup {slot} 0", f"enter {slot}", *set_lines(m, slot, {**(params or {}), **m.inputs_at(k0)}),
            f"exit {slot}", *get_lines(m, slot)]


def step_lines(m: Model, slot, k_from, k_to, h=None):
    """Steps k_from..k_to-1: set the inputs at t_k, doStep(t_k, h), read the outputs at t_k+1."""
    h = m.case.step if h is None else h
    out = []
    for k in range(k_from, k_to):
        if k > k_from or k_from > 0:
            out += set_lines(m, slot, m.inputs_at(k))
        out += [f"step {slot} {fmt(k * h)} {fmt(h)}", *get_lines(m, slot)]
    return out


def nominal_script(m: Model, n=N_STEPS, logging=0):
    return [*header(m, logging=logging), *init_lines(m, params=m.case.parameters),
            *step_lines(m, 0, 0, n), "terminate 0", "free 0"]


# ---------------------------------------------------------------- serialized FMU states
SER_HEADER = 32     # fmu_src/loader/lc_loader.c: magic[8], version, state, lastSuccessfulTime, checksum


def fnv1a64(data: bytes) -> int:
    h = 0xcbf29ce484222325
    for b in data:
        h = ((h ^ b) * 0x100000001b3) & 0xFFFFFFFFFFFFFFFF
    return h


def with_checksum(blob: bytes) -> bytes:
    """A serialized state (the 32-byte header, then the payload) with its checksum (FNV-1a 64
    of the header's first 24 bytes and the payload) computed again, as after a deliberate edit."""
    import struct
    blob = blob.rstrip(b"\0")
    return blob[:24] + struct.pack("<Q", fnv1a64(blob[:24] + blob[SER_HEADER:])) + blob[SER_HEADER:]


# ---------------------------------------------------------------- running scripts
class Run:
    def __init__(self, proc):
        self.returncode = proc.returncode
        self.stdout = proc.stdout
        self.stderr = proc.stderr
        self.lines = [line.split() for line in proc.stdout.splitlines() if line.strip()]

    def statuses(self, cmd=None):
        return [ln[1] for ln in self.lines if cmd is None or ln[0] == cmd]

    def values(self):
        """Every get_real/get_bool result, as floats (in order)."""
        return [[float(x) for x in ln[2:]] for ln in self.lines if ln[0] in ("get_real", "get_bool")]

    def check(self):
        assert self.returncode == 0, f"host exited with {self.returncode}\n{self.stdout}\n{self.stderr}"
        return self


def write_script(lines, name="script") -> Path:
    d = work_dir() / "scripts"
    d.mkdir(exist_ok=True)
    fd, path = tempfile.mkstemp(prefix=name + "_", suffix=".txt", dir=d)
    with os.fdopen(fd, "w") as f:
        f.write("\n".join(lines) + "\n")
    return Path(path)


def script_dir(lines) -> Path:
    """The extracted FMU a script loads (its `load IDENT` line)."""
    ident = next((ln.split()[1] for ln in lines if ln.startswith("load ")), MODEL_IDENTIFIER)
    return fmu_dir(ident)


def needs_packages(directory: Path) -> bool:
    """Whether the extracted FMU's loader takes only an interpreter with packages (the plant's
    pybullet and numpy: LC_REQUIRED_MODULES in its sources/lc_model.h)."""
    return "LC_REQUIRED_MODULES" in (Path(directory) / "sources" / "lc_model.h").read_text()


def package_env() -> dict:
    """What a host without Python is given for an FMU that needs packages: QUADRUPED_FMU_PYTHON
    naming this process's python (a venv's, with pybullet): nothing of the build machine is in
    the FMU, so the loader finds pybullet by its run-time search only."""
    return {"QUADRUPED_FMU_PYTHON": sys.executable}


def build_interpreter() -> dict:
    """The CPython running the tests, which built the FMUs: its libpython, home (the base
    prefix), prefix (the venv) and site-packages (a host that starts its own interpreter, as
    a Python host does, uses them)."""
    import site
    cfg = sysconfig.get_config_var
    names = [cfg("INSTSONAME"), f"libpython{cfg('VERSION')}{cfg('ABIFLAGS') or ''}.so.1.0"]
    dirs = [cfg("LIBDIR"), os.path.join(cfg("LIBDIR") or "", cfg("MULTIARCH") or ""), cfg("LIBPL")]
    libs = [os.path.join(d, n) for d in dirs for n in names if d and n and n.endswith((".so", ".so.1.0"))]
    return {"version": platform.python_version(), "libpython": next((p for p in libs if os.path.isfile(p)), ""),
            "home": sys.base_prefix, "prefix": sys.prefix,
            "site": os.pathsep.join(d for d in site.getsitepackages() if os.path.isdir(d))}


def run_c_host(lines, directory=None, timeout=120, env=None) -> Run:
    """The C host in a subprocess with an empty environment (no PYTHON*, no LD_*, no PATH), but
    for an FMU that needs packages, package_env() (which `env` may override)."""
    script = write_script(lines, "c")
    directory = directory or script_dir(lines)
    env = {**(package_env() if needs_packages(directory) else {}), **(env or {})}
    proc = subprocess.run([str(c_host()), str(directory), str(script)], env=env,
                          capture_output=True, text=True, timeout=timeout)
    return Run(proc)


def run_fmpy(lines, directory=None, timeout=120) -> Run:
    """The same script through fmpy, in a fresh Python process."""
    script = write_script(lines, "fmpy")
    proc = subprocess.run([sys.executable, str(Path(compliance_importers.__file__).resolve()), "fmpy",
                           str(directory or script_dir(lines)), str(script)],
                          capture_output=True, text=True, timeout=timeout, cwd=str(work_dir()))
    return Run(proc)


# ---------------------------------------------------------------- co-simulation engines
H_NS = 1_000_000  # libcosim's step, in its integer nanoseconds

# Four instances with different (constant) inputs and parameters: every engine sets them as
# initial values and steps with a fixed step, so all of them feed the FMU identical inputs.
INSTANCES = [
    {"f_n": 5.0},
    {"f_n": 0.0, "theta[1]": 0.6, "Kp[1]": 8.0, "stance_start": False, "phi_start": 1.0},
    {"f_n": 20.0, "theta[2]": 2.0, "T_sw": 0.3},
    {"f_n": 5.0, "omega_mod": 1.5, "dtheta[1]": 0.3, "chi_mod": -2.0},
]


def engine_grid(engine: str, n: int):
    """The (currentCommunicationPoint, communicationStepSize) sequence an engine passes."""
    if engine == "libcosim":   # integer nanoseconds, converted as double(ns) / 1e9 (libcosim time.hpp)
        t = [(k * H_NS) / 1e9 for k in range(n + 1)]
        return [(t[k], t[k + 1] - t[k]) for k in range(n)]
    if engine == "ecos":       # accumulates t += h in double
        out, t = [], 0.0
        for _ in range(n):
            out.append((t, STEP))
            t += STEP
        return out
    raise ValueError(engine)


def fmpy_engine_reference(directory, engine, n=N_STEPS):
    """The four instances through fmpy, on the engine's time grid: rows[k][i] = outputs of
    instance i after step k (k = 0 is after initialization)."""
    from fmpy.fmi2 import FMU2Slave
    m = Model(directory)
    grid = engine_grid(engine, n)
    per_instance = []
    for i, values in enumerate(INSTANCES):
        f = FMU2Slave(guid=m.guid, unzipDirectory=str(directory), modelIdentifier=MODEL_IDENTIFIER,
                      instanceName=f"leg{i}")
        f.instantiate()
        f.setupExperiment(startTime=0.0)
        f.enterInitializationMode()
        for name, v in values.items():
            (f.setBoolean if isinstance(v, bool) else f.setReal)([m.vr[name]], [v])
        f.exitInitializationMode()
        rows = [read_outputs(f, m)]
        for t, h in grid:
            f.doStep(t, h)
            rows.append(read_outputs(f, m))
        f.terminate()
        f.fmi2FreeInstance(f.component)
        per_instance.append(rows)
    return [[per_instance[i][k] for i in range(len(INSTANCES))] for k in range(n + 1)]


def read_outputs(f, m):
    return ([float(x) for x in f.getReal([m.vr[n] for n in m.real_outputs])]
            + [float(bool(x)) for x in f.getBoolean([m.vr[n] for n in m.bool_outputs])])


def libcosim_run(fmu, n=N_STEPS):
    """The four instances in libcosim (OSP; FMUs loaded with FMI Library), fixed step."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave
    m = Model(fmu_dir())
    ex = CosimExecution.from_step_size(step_size=H_NS)
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    slaves = [CosimLocalSlave(fmu_path=str(fmu), instance_name=f"leg{i}") for i in range(len(INSTANCES))]
    idx = [ex.add_local_slave(s) for s in slaves]
    for i, values in zip(idx, INSTANCES):
        for name, v in values.items():
            if isinstance(v, bool):
                ex.boolean_initial_value(i, m.vr[name], v)
            else:
                ex.real_initial_value(i, m.vr[name], v)
    rvr = [m.vr[x] for x in m.real_outputs]
    bvr = [m.vr[x] for x in m.bool_outputs]
    rows = []
    for k in range(n):
        if not ex.step(1):
            raise RuntimeError(f"libcosim step {k} failed: {ex.status()}")
        rows.append([list(map(float, obs.last_real_values(i, rvr))) + [float(bool(b)) for b in
                                                                       obs.last_boolean_values(i, bvr)]
                     for i in idx])
    return rows


def ecos_run(model_uri, n=N_STEPS):
    """The four instances in Ecos (ecospy), fixed step; model_uri is the FMU path or a
    proxyfmu:// URI (the FMU then runs in Ecos' separate proxyfmu process)."""
    from ecospy import EcosSimulation, EcosSimulationStructure
    m = Model(fmu_dir())
    ss = EcosSimulationStructure()
    for i in range(len(INSTANCES)):
        ss.add_model(f"leg{i}", model_uri)
    params = {f"leg{i}::{name}": v for i, values in enumerate(INSTANCES) for name, v in values.items()}
    ss.add_parameter_set("initial", params)
    sim = EcosSimulation(structure=ss, step_size=STEP)
    if not sim.init(parameter_set="initial"):
        raise RuntimeError("ecos init failed")

    def row():
        return [[sim.get_real(f"leg{i}::{x}") for x in m.real_outputs]
                + [float(sim.get_bool(f"leg{i}::{x}")) for x in m.bool_outputs] for i in range(len(INSTANCES))]

    rows = [row()]
    for _ in range(n):
        sim.step(1)
        rows.append(row())
    sim.terminate()
    sim.free()
    ss.free()
    return rows

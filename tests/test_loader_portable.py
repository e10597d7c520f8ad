"""The FMUs away from the machine that built them (issue 24, items 1, 3, 4, 6).

- the portability matrix: the C host (tests/c_host/fmi2_host.c) under ``env -i`` in a mount
  namespace (``unshare -m``) where the building interpreter's folder and the venv are hidden
  under a tmpfs, with the FMU pointed at Debian's CPython or at each pyenv CPython 3.9-3.13 by
  QUADRUPED_FMU_PYTHON (as an executable or as a libpython), and with no variable at all
  (found by the search): the outputs of a 0.1 s run are bit-identical to fmpy's in-process
  run;
- fmpy under another CPython (a venv of another minor version, made here with pip when
  absent) loading the FMUs: the same outputs;
- the source build: binaries/ removed, the binary built from the FMU's sources/ by fmpy's
  build_platform_binary (CMake), then fmpy's validation, a simulation and the C host;
- the shipped binaries need no glibc symbol newer than 2.17 and nothing of libstdc++;
- the same sources cross-compile (zig cc) for win64, macOS and old-glibc Linux: a compile
  check only, nothing of it runs here.
Each case is skipped with its reason where the machine lacks what it needs.
"""

import os
import re
import shlex
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import compliance_fmus as cs
import compliance_importers as ci
import pytest
from test_fmi3 import host3_fixture  # noqa: F401  (the FMI 3.0 C host, the fixture host3)

from cosim.build import loader

SIM_TIME = 0.1            # [s] of each matrix case
ENV_VAR = "QUADRUPED_FMU_PYTHON"
MATRIX_IDENTS = ["LegController", "Coordination"]   # need nothing but a CPython
PLANT = "QuadrupedPlant"
IDENT3 = "LegController3"
# (label, minor, how QUADRUPED_FMU_PYTHON names it: "exe", "lib", or None for the search)
MATRIX = [("debian-3.11", 11, "exe"), ("pyenv-3.9", 9, "exe"), ("pyenv-3.10", 10, "lib"),
          ("pyenv-3.12", 12, "exe"), ("pyenv-3.13", 13, "lib"), ("search", None, None)]
OTHER_FMPY_VENV = Path(tempfile.gettempdir()) / "lc-fmpy-other-cpython"


def building_folders():
    """The building interpreter's folder and the venv's (real paths), to hide."""
    rt = cs.build_interpreter()
    return [os.path.realpath(rt["home"]), os.path.realpath(rt["prefix"])]


def pyenv_prefix(minor):
    """The newest pyenv CPython 3.<minor> with a shared libpython, or None."""
    root = Path(os.environ.get("PYENV_ROOT") or Path.home() / ".pyenv") / "versions"
    found = [p for p in sorted(root.glob(f"3.{minor}.*"), key=lambda p: [int(x) for x in re.findall(r"\d+", p.name)])
             if (p / "lib" / f"libpython3.{minor}.so.1.0").is_file() and re.fullmatch(r"3\.\d+\.\d+", p.name)]
    return found[-1] if found else None


def interpreter(label, minor, form):
    """(QUADRUPED_FMU_PYTHON's value, the libpython it means) of a matrix case, or pytest.skip."""
    if label.startswith("debian"):
        exe, lib = Path("/usr/bin/python3.11"), Path("/usr/lib/x86_64-linux-gnu/libpython3.11.so.1.0")
        if not exe.is_file() or not lib.is_file():
            pytest.skip("Debian's python3.11 or its shared library (package libpython3.11) is not installed")
    else:
        prefix = pyenv_prefix(minor)
        if prefix is None:
            pytest.skip(f"no pyenv CPython 3.{minor} with a shared libpython on this machine")
        exe, lib = prefix / "bin" / f"python3.{minor}", prefix / "lib" / f"libpython3.{minor}.so.1.0"
    return str(exe if form == "exe" else lib), lib


@pytest.fixture(scope="session")
def namespaces():
    """Whether this process may hide folders in a mount namespace (root, unshare, tmpfs)."""
    if os.geteuid() != 0:
        pytest.skip("the matrix hides folders with unshare -m and tmpfs mounts: needs root")
    if not shutil.which("unshare"):
        pytest.skip("no unshare (util-linux) on this machine")
    probe = subprocess.run(["unshare", "-m", "sh", "-c", "mount -t tmpfs tmpfs /mnt"], capture_output=True, text=True)
    if probe.returncode != 0:
        pytest.skip(f"mount namespaces are not available here: {probe.stderr.strip()}")


def hidden(argv, hide, env, stdin=None):
    """argv under env -i (plus `env`), in a mount namespace with each folder of `hide` under a
    tmpfs, standard input from the file `stdin`."""
    mounts = "".join(f"mount -t tmpfs tmpfs {shlex.quote(str(p))} && " for p in hide)
    assign = " ".join(shlex.quote(f"{k}={v}") for k, v in env.items())
    redirect = f" < {shlex.quote(str(stdin))}" if stdin else ""
    cmd = f"{mounts}exec env -i {assign} {' '.join(shlex.quote(str(a)) for a in argv)}{redirect}"
    return subprocess.run(["unshare", "-m", "sh", "-c", cmd], capture_output=True, text=True, timeout=120)


def hidden_run(lines, directory, hide, env):
    """The FMI 2.0 C host (tests/c_host/fmi2_host.c) running `lines`, hidden as above."""
    return cs.Run(hidden([cs.c_host(), directory, cs.write_script(lines, "hidden")], hide, env))


def short_script(m):
    return cs.nominal_script(m, n=round(SIM_TIME / m.case.step), logging=1)


_reference = {}


def fmpy_reference(m):
    """fmpy's in-process run of the short script (the building interpreter), once per FMU."""
    if m.ident not in _reference:
        _reference[m.ident] = cs.run_fmpy(short_script(m)).check().values()
    return _reference[m.ident]


def taken(run):
    """The loader's line saying which interpreter it took."""
    m = re.search(r"fmi2Instantiate: Python: (CPython \S+) from (\S+) \(home (\S+)\), found as: ([^;\n]+)", run.stderr)
    assert m, run.stderr
    return m.groups()


# ------------------------------------------------------------------ the matrix
@pytest.mark.parametrize("ident", MATRIX_IDENTS)
@pytest.mark.parametrize("label,minor,form", MATRIX, ids=[c[0] for c in MATRIX])
def test_c_host_runs_on_the_host_cpython_with_the_building_one_hidden(namespaces, ident, label, minor, form):
    m = cs.model(ident)
    hide = building_folders()
    env, lib = {}, None
    if form is not None:
        value, lib = interpreter(label, minor, form)
        env[ENV_VAR] = value
    run = hidden_run(short_script(m), m.dir, hide, env).check()
    assert run.statuses("instantiate") == ["ok"], run.stderr
    version, used, home, why = taken(run)
    print(f"{ident} {label}: {version} from {used} (home {home}), found as: {why}")
    assert not any(used.startswith(h + "/") for h in hide)
    if lib is not None:
        assert os.path.realpath(used) == os.path.realpath(lib) and version.startswith(f"CPython 3.{minor}.")
        assert why.startswith(ENV_VAR)
    assert run.values() == fmpy_reference(m)                      # bit-identical (%.17g)


def test_plant_refuses_an_interpreter_without_pybullet_with_a_clear_message():
    m = cs.model(PLANT)
    others = [pyenv_prefix(x) for x in (12, 13, 10, 9)]
    prefix = next((p for p in others if p and not list(p.glob("lib/python3.*/site-packages/pybullet*"))), None)
    if prefix is None:
        pytest.skip("no pyenv CPython without pybullet to point the plant at")
    exe = next(prefix.glob("bin/python3.*[0-9]"))
    run = cs.run_c_host(cs.header(m), env={ENV_VAR: str(exe)}).check()
    assert run.statuses("instantiate") == ["null"]
    assert f"{ENV_VAR} ({exe}): CPython 3." in run.stderr and "has no pybullet in its site-packages" in run.stderr
    assert "in which pybullet and numpy import" in run.stderr


def test_fmi3_binary_runs_on_another_cpython_with_the_building_one_hidden(namespaces, host3):
    """LegController3.fmu in the FMI 3.0 C host (tests/c_host/fmi3_host.c) on pyenv's 3.12 (or
    3.13, 3.10), the building interpreter and venv hidden: the outputs of the same run with the
    building interpreter, bit for bit."""
    from fmpy import read_model_description
    from test_fmi3 import Vars, nominal_script

    d = cs.extract(fmu3(), cs.work_dir() / "extracted" / IDENT3)
    v = Vars(read_model_description(str(d)))
    lines = [ln.replace(f"instantiate leg {v.token} 0", f"instantiate leg {v.token} 1")
             for ln in nominal_script(v, n=round(SIM_TIME / cs.STEP))]
    script = cs.write_script(lines, "fmi3")
    prefix = next((p for p in (pyenv_prefix(x) for x in (12, 13, 10)) if p), None)
    if prefix is None:
        pytest.skip("no pyenv CPython 3.12, 3.13 or 3.10 here")
    lib = next(prefix.glob("lib/libpython3.*.so.1.0"))
    moved = hidden([host3, d, IDENT3], building_folders(), {ENV_VAR: str(lib)}, stdin=script)
    assert moved.returncode == 0, moved.stderr
    assert f"fmi3InstantiateCoSimulation: Python: CPython 3.{lib.name.split('.')[1]}" in moved.stderr
    assert "found as: QUADRUPED_FMU_PYTHON" in moved.stderr
    with open(script) as f:
        here = subprocess.run([str(host3), str(d), IDENT3], stdin=f, capture_output=True, text=True, timeout=120,
                              env={})
    assert here.returncode == 0, here.stderr
    outputs = [ln for ln in moved.stdout.splitlines() if ln.startswith("get_")]
    assert len(outputs) > 100 and outputs == [ln for ln in here.stdout.splitlines() if ln.startswith("get_")]


def test_a_venv_python_brings_its_site_packages(tmp_path):
    """QUADRUPED_FMU_PYTHON = a venv's python: the loader asks it for its prefix and
    site-packages, counts them for the plant's packages and adds them to sys.path.  Shown with
    a venv of pyenv's 3.12 whose pybullet and numpy are empty packages: they are found and
    import (the loader's own check), and the plant then fails on what they lack."""
    m = cs.model(PLANT)
    prefix = next((p for p in (pyenv_prefix(x) for x in (12, 13, 10)) if p), None)
    if prefix is None:
        pytest.skip("no pyenv CPython 3.12, 3.13 or 3.10 here")
    base = next(prefix.glob("bin/python3.*[0-9]"))
    venv = tmp_path / "venv"
    subprocess.run([str(base), "-m", "venv", "--without-pip", str(venv)], check=True, timeout=120)
    site = next(venv.glob("lib/python3.*/site-packages"))
    for name in ("pybullet", "numpy"):
        (site / name).mkdir()
        (site / name / "__init__.py").write_text('"""an empty stand-in (tests/test_loader_portable.py)"""\n')
    run = cs.run_c_host(cs.header(m, logging=1), env={ENV_VAR: str(venv / "bin" / base.name)}).check()
    version, used, home, why = taken(run)
    assert why == f"{ENV_VAR} ({venv / 'bin' / base.name})" and Path(used).parent == prefix / "lib"
    assert f"with its environment's site-packages {site}" in run.stderr
    assert run.statuses("instantiate") == ["null"]          # the stand-ins have no pybullet.connect
    assert "does not import" not in run.stderr


# ------------------------------------------------------------------ fmpy under another CPython
@pytest.fixture(scope="module")
def other_fmpy():
    """A python of another minor version than this one, with fmpy (a venv made with pip once)."""
    py = OTHER_FMPY_VENV / "bin" / "python"
    if py.is_file() and subprocess.run([str(py), "-c", "import fmpy"], capture_output=True).returncode == 0:
        return py
    base = next((pyenv_prefix(x) for x in (12, 13, 10) if x != sys.version_info[1] and pyenv_prefix(x)), None)
    if base is None:
        pytest.skip("no pyenv CPython of another minor version to install fmpy into")
    shutil.rmtree(OTHER_FMPY_VENV, ignore_errors=True)
    exe = next(base.glob("bin/python3.*[0-9]"))
    try:
        subprocess.run([str(exe), "-m", "venv", str(OTHER_FMPY_VENV)], check=True, capture_output=True, timeout=120)
        proc = subprocess.run([str(py), "-m", "pip", "install", "-q", "fmpy"], capture_output=True, text=True,
                              timeout=300)
    except (subprocess.SubprocessError, OSError) as e:
        pytest.skip(f"making a venv of {exe} with fmpy failed: {e}")
    if proc.returncode != 0:
        pytest.skip(f"pip could not install fmpy for {exe}: {proc.stderr.strip().splitlines()[-1:]}")
    return py


@pytest.mark.parametrize("ident", MATRIX_IDENTS)
def test_fmpy_under_another_cpython_gives_the_same_outputs(other_fmpy, ident):
    m = cs.model(ident)
    script = cs.write_script(short_script(m), "fmpy_other")
    proc = subprocess.run([str(other_fmpy), str(Path(ci.__file__).resolve()), "fmpy", str(m.dir), str(script)],
                          capture_output=True, text=True, timeout=120, cwd=str(cs.work_dir()))
    run = cs.Run(proc).check()
    version = subprocess.run([str(other_fmpy), "-c", "import sys; print(sys.version_info[1])"],
                             capture_output=True, text=True).stdout.strip()
    assert version != str(sys.version_info[1])
    assert run.statuses("instantiate") == ["ok"], run.stderr
    assert run.values() == fmpy_reference(m)


# ------------------------------------------------------------------ the source build
def fmu3():
    out = cs.work_dir() / "fmu" / IDENT3
    if not (out / f"{IDENT3}.fmu").is_file():
        from cosim import build
        out.mkdir(parents=True, exist_ok=True)
        build.build_in_fresh_process("controller3", out)
    return out / f"{IDENT3}.fmu"


def fmu_file(ident):
    return fmu3() if ident == IDENT3 else cs.fmu_file(ident)


def simulate(directory):
    """fmpy.simulate_fmu over SIM_TIME in a fresh process: the result as text."""
    code = ("import sys, fmpy; r = fmpy.simulate_fmu(sys.argv[1], stop_time=%r, output_interval=1e-3); "
            "print(len(r), r.dtype.names); print(repr(r.tolist()))" % SIM_TIME)
    proc = subprocess.run([sys.executable, "-c", code, str(directory)], capture_output=True, text=True, timeout=120,
                          cwd=str(cs.work_dir()))
    assert proc.returncode == 0, proc.stderr
    assert int(proc.stdout.split()[0]) > SIM_TIME / 1e-3, proc.stdout[:200]
    return proc.stdout


@pytest.mark.parametrize("ident", ["LegController", IDENT3])
def test_the_fmu_built_from_its_own_sources_passes_the_fast_checks(ident, tmp_path):
    if not shutil.which("cmake"):
        pytest.skip("fmpy's build_platform_binary runs CMake, which is not installed")
    from fmpy.validation import validate_fmu

    shipped = fmu_file(ident)
    d = cs.extract(shipped, tmp_path / "fmu")
    binary = next((d / "binaries").rglob(f"{ident}.so"))
    shipped_binary = binary.read_bytes()
    shutil.rmtree(d / "binaries")
    (tmp_path / "cmake").mkdir()
    proc = subprocess.run([sys.executable, "-c", "import sys; from fmpy.build import build_platform_binary; "
                           "build_platform_binary(sys.argv[1], build_dir=sys.argv[2])",
                           str(d), str(tmp_path / "cmake")],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert binary.is_file() and binary.read_bytes() != shipped_binary   # rebuilt, by CMake's flags
    assert loader.max_glibc_version(binary) <= loader.MAX_GLIBC
    assert validate_fmu(str(d)) == []
    assert simulate(d) == simulate(cs.extract(shipped, tmp_path / "shipped"))
    if ident != IDENT3:       # the C host is an FMI 2.0 host
        m = cs.model(ident)
        lines = short_script(m)
        assert cs.run_c_host(lines, directory=d).check().values() == cs.run_c_host(lines).check().values()


def test_sources_are_listed_for_fmi2_and_fmi3():
    from fmpy import read_model_description
    md2 = read_model_description(str(cs.fmu_dir("LegController")))
    assert md2.buildConfigurations[0].sourceFileSets[0].sourceFiles == [loader.FMI2_SOURCE]
    with zipfile.ZipFile(fmu3()) as z:
        assert f"{loader.SOURCES_DIR}/buildDescription.xml" in z.namelist()
        assert f"{loader.SOURCES_DIR}/{loader.FMI3_SOURCE}" in z.namelist()
    d3 = cs.extract(fmu3(), cs.work_dir() / "extracted" / IDENT3)
    md3 = read_model_description(str(d3))
    assert md3.buildConfigurations[0].sourceFileSets[0].sourceFiles == [loader.FMI3_SOURCE]


# ------------------------------------------------------------------ what the binaries need
NEEDED_OK = {"libc.so.6", "libdl.so.2", "libpthread.so.0", "libm.so.6", "ld-linux-x86-64.so.2"}  # ld.so: TLS


@pytest.mark.parametrize("ident", [*cs.IDENTS, IDENT3])
def test_shipped_binary_needs_glibc_2_17_at_most_and_no_libstdcxx(ident):
    with zipfile.ZipFile(fmu_file(ident)) as z:
        names = [n for n in z.namelist() if n.startswith("binaries/")]
        assert len(names) == 1, names                  # our loader, nothing of pythonfmu
        path = cs.work_dir() / f"{ident}_shipped.so"
        path.write_bytes(z.read(names[0]))
    versions = loader.dynamic_symbol_versions(path)
    assert versions, "objdump -T found no versioned symbol"
    assert not [v for v in versions if v.startswith(("GLIBCXX", "CXXABI", "GCC_"))], versions
    newest = loader.max_glibc_version(path)
    print(f"{ident}: newest glibc symbol version GLIBC_{'.'.join(map(str, newest))}")
    assert newest <= loader.MAX_GLIBC, versions
    dyn = subprocess.run(["readelf", "-d", str(path)], capture_output=True, text=True, check=True).stdout
    needed = set(re.findall(r"\(NEEDED\)\s+Shared library: \[(.+?)\]", dyn))
    assert needed <= NEEDED_OK, needed
    # glibc < 2.34 has dlopen & co in libdl and pthread_key_create in libpthread only
    assert {"libdl.so.2", "libpthread.so.0"} <= needed, needed


def test_the_python_table_is_the_limited_api_of_3_9():
    """Every function of lc_python_abi.h's table (and Py_None, Py_SetPythonHome,
    Py_SetProgramName) is declared by Python.h with Py_LIMITED_API = 3.9 (CPython 3.9's
    headers where pyenv has them, else the building interpreter's)."""
    import sysconfig
    text = (loader.LOADER / "lc_python_abi.h").read_text()
    names = re.findall(r"^\s+X\([^,]+,\s*(\w+),", text, re.M)
    assert len(names) > 40
    prefix = pyenv_prefix(9)
    include = next(prefix.glob("include/python3.9*"), None) if prefix else None
    include = include or Path(sysconfig.get_paths()["include"])
    if not (include / "Python.h").is_file():
        pytest.skip(f"no Python.h in {include}")
    probe = cs.work_dir() / "limited_api_probe.c"
    probe.write_text("#define Py_LIMITED_API 0x03090000\n#include <Python.h>\nvoid *probe[] = {\n" +
                     ",\n".join(f"(void *)&{n}" for n in [*names, "_Py_NoneStruct", "Py_SetPythonHome",
                                                          "Py_SetProgramName"]) + "};\n")
    cc = os.environ.get("CC") or shutil.which("gcc") or shutil.which("cc")
    proc = subprocess.run([cc, "-std=c11", "-c", "-Werror", "-Wno-deprecated-declarations", f"-I{include}", str(probe),
                           "-o", str(probe.with_suffix(".o"))], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


# ------------------------------------------------------------------ cross-compile check
CROSS_TARGETS = ["x86_64-windows-gnu", "x86_64-macos", "x86_64-linux-gnu.2.17", "aarch64-linux-gnu.2.17"]


@pytest.fixture(scope="module")
def zig():
    try:
        import ziglang  # noqa: F401
    except ImportError:
        pytest.skip("the ziglang package (pip install ziglang) is not installed: no cross compiler")
    return [sys.executable, "-m", "ziglang", "cc"]


@pytest.mark.parametrize("target", CROSS_TARGETS)
@pytest.mark.parametrize("ident", ["LegController", IDENT3])
def test_the_sources_cross_compile(zig, target, ident, tmp_path):
    """A compile check only: the binaries are linked, not run."""
    d = cs.extract(fmu_file(ident), tmp_path / "fmu")
    source = loader.FMI3_SOURCE if ident == IDENT3 else loader.FMI2_SOURCE
    out = tmp_path / f"{ident}.bin"
    cmd = [*zig, "-target", target, f"-std=gnu{loader.LANGUAGE[1:]}", "-O2", "-shared", "-fPIC", "-Wall", "-Werror",
           "-Wno-unused-parameter", f"-I{d / 'sources'}", f"-I{cs.fmpy_c_code()}", str(d / "sources" / source),
           "-o", str(out)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert out.stat().st_size > 10_000
    if target.startswith("x86_64-linux"):
        assert loader.max_glibc_version(out) <= loader.MAX_GLIBC
    if "windows" in target:
        exports = subprocess.run(["objdump", "-p", str(out)], capture_output=True, text=True).stdout
        assert ("fmi3InstantiateCoSimulation" if ident == IDENT3 else "fmi2Instantiate") in exports

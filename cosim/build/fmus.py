"""The FMU builders: LegController.fmu, QuadrupedPlant.fmu and Coordination.fmu from
fmu_src/ with pythonfmu, each with the project's loader (fmu_src/loader/) as its binary.

QuadrupedPlant.fmu is built the same way from fmu_src/quadruped_plant_fmu.py, with
cosim/plant.py, sensor.py and robot.py bundled as the private package _QuadrupedPlant_cosim
and urdf/quadruped.urdf in its resources; its loader does not pool instances (each holds a
PyBullet client, released at fmi2FreeInstance).  QuadrupedWalk.ssp (SSP 1.0) holds the five
FMUs, their connections, the scenario's parameter values (one SSV parameter set per
component) and the communication step (see docs/ssp-and-masters.md).

pythonfmu packs the adapter script, the bundled controller core and its own runtime.
pythonfmu's linux64 binary needs a Python process around it, so the builder compiles
the loader fmu_src/loader/ (with the system's C compiler, $CC or gcc) into
binaries/linux64/LegController.so, ships pythonfmu's binary next to it as
pythonfmu_export.so, and records the CPython running the build in
resources/python_runtime.txt: a host without Python (a C program, an FMI Library based
tool) then loads that interpreter at fmi2Instantiate, which must stay installed at the
same place.  See docs/fmu-in-other-tools.md.

The archive is then rewritten reproducibly: sorted entries, fixed timestamps and
permissions, no __pycache__, and a GUID derived from the content; the loader is compiled
deterministically (-g0, stripped, source paths mapped), so building twice from the same
sources with the same interpreter and compiler gives the same bytes.
"""

import hashlib
import io
import os
import platform
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import uuid
import zipfile
from pathlib import Path
from xml.etree import ElementTree

from .. import paths

# the builder's own sources: a change in them rebuilds the FMUs
BUILDER_SOURCES = tuple(sorted(Path(__file__).resolve().parent.glob("*.py")))
SRC = paths.FMU_SRC
SCRIPT = SRC / "leg_controller_fmu.py"
CORE = paths.LC_CORE
BASE = SRC / "fmu_base.py"      # the adapters' shared base, bundled as resources/_<ident>_fmu_base.py
LOADER = paths.LOADER
GUID_PLACEHOLDER = "{00000000-0000-0000-0000-000000000000}"
ZIP_DATE = (1980, 1, 1, 0, 0, 0)

MODEL_IDENTIFIER = "LegController"
LINUX_BINARY = f"binaries/linux64/{MODEL_IDENTIFIER}.so"   # the loader
INNER_BINARY = "binaries/linux64/pythonfmu_export.so"      # pythonfmu's binary, renamed
RUNTIME_FILE = "python_runtime.txt"                        # under resources/
PYTHONFMU_VERSION = "0.7.0"  # the loader's status mapping was checked against this binary

# The plant FMU
PLANT_SCRIPT = SRC / "quadruped_plant_fmu.py"
PLANT_IDENTIFIER = "QuadrupedPlant"
PLANT_PACKAGE = "_QuadrupedPlant_cosim"                    # resources/<this>/ in the plant FMU
PLANT_CORE = "_QuadrupedPlant_lc_core"                     # resources/<this>/: lc_core, under a private name
PLANT_MODULES = [paths.PACKAGE / n for n in ("plant.py", "sensor.py", "robot.py", "paths.py", "terrain.py",
                                             "plant_perturbations.py")]
URDF = paths.DEFAULT_URDF                    # -> resources/urdf/quadruped.urdf

# The coordination FMU (fmu_src/coordination_fmu.py over lc_core.coordination) and the walk with it
COORDINATION_SCRIPT = SRC / "coordination_fmu.py"
COORDINATION_IDENTIFIER = "Coordination"


def _sources(script, *extra):
    """The files an FMU is built from: its adapter, the base, the builder, lc_core, extra
    files and the loader (the masters rebuild an FMU older than any of them)."""
    return [script, BASE, *BUILDER_SOURCES, *sorted(CORE.glob("*.py")), *extra,
            *sorted(LOADER.glob("*.c")), *sorted(LOADER.glob("*.h"))]


def source_files():
    """The files LegController.fmu is built from."""
    return _sources(SCRIPT)


# ------------------------------------------------------------------ the interpreter
def _site_dirs() -> list:
    """The site-packages of the environment running this script, in the order `site` put them
    on sys.path: a venv's (and, with --system-site-packages, its base's), a conda env's, the
    user site if enabled; only existing folders."""
    import site
    dirs = list(site.getsitepackages()) if hasattr(site, "getsitepackages") else []
    if site.ENABLE_USER_SITE:
        dirs.append(site.getusersitepackages())
    seen, out = set(), []
    for d in dirs:
        d = os.path.realpath(d)
        if os.path.isdir(d) and d not in seen:
            seen.add(d)
            out.append(d)
    order = {os.path.realpath(p): i for i, p in enumerate(sys.path)}
    return sorted(out, key=lambda d: order.get(d, len(order)))


def python_runtime() -> dict:
    """The CPython running this script, as recorded in resources/python_runtime.txt: its base
    interpreter (libpython, home, stdlib), which the loader starts in a host without Python,
    and the environment it runs in (prefix: the venv or conda env; site: its site-packages),
    which the FMU's adapter adds to that interpreter's sys.path (fmu_base.add_build_site_packages)."""
    cfg = sysconfig.get_config_var
    version = platform.python_version()
    home = sys.base_prefix
    stdlib = sysconfig.get_paths()["stdlib"]
    executable = getattr(sys, "_base_executable", None) or sys.executable
    names = [cfg("INSTSONAME"), f"libpython{cfg('VERSION')}{cfg('ABIFLAGS') or ''}.so.1.0"]
    dirs = [cfg("LIBDIR"), os.path.join(cfg("LIBDIR") or "", cfg("MULTIARCH") or ""), cfg("LIBPL")]
    libpython = ""
    for d in dirs:
        for n in names:
            if d and n and n.endswith((".so", ".so.1.0")) and os.path.isfile(os.path.join(d, n)):
                libpython = os.path.join(d, n)
                break
        if libpython:
            break
    return {"implementation": platform.python_implementation(), "version": version,
            "libpython": libpython, "home": home, "stdlib": stdlib, "executable": executable,
            "shared": str(bool(cfg("Py_ENABLE_SHARED"))).lower(), "prefix": sys.prefix,
            "site": os.pathsep.join(_site_dirs())}


def plant_source_files():
    """The files QuadrupedPlant.fmu is built from."""
    return _sources(PLANT_SCRIPT, *PLANT_MODULES, URDF)


def _runtime_text(rt: dict, ident: str = MODEL_IDENTIFIER) -> bytes:
    lines = [f"# The CPython that built this FMU; binaries/linux64/{ident}.so loads it in a host",
             "# without Python (written by build_fmu.py), with the site-packages of the environment",
             "# that built it (prefix, site). It must stay installed at this place.",
             *(f"{k}={rt[k]}" for k in ("implementation", "version", "libpython", "home", "stdlib",
                                        "executable", "shared", "prefix", "site"))]
    return ("\n".join(lines) + "\n").encode("utf-8")


# ------------------------------------------------------------------ the loader
def _model_header(md_xml: bytes, expected: str = MODEL_IDENTIFIER, pool: bool = True) -> str:
    """lc_model.h: what the loader needs to know of the modelDescription.

    pool = False: the loader frees the model's instances at fmi2FreeInstance instead of
    keeping them, reset, for reuse (LC_POOL_MAX 0)."""
    root = ElementTree.fromstring(md_xml)
    ident = root.find("CoSimulation").get("modelIdentifier")
    if ident != expected:
        raise RuntimeError(f"modelIdentifier is {ident!r}, expected {expected!r}")
    counts = {t: 0 for t in ("Real", "Integer", "Boolean", "String", "Enumeration")}
    for sv in root.iter("ScalarVariable"):
        for child in sv:
            if child.tag in counts:
                counts[child.tag] += 1
    cats = [c.get("name") for c in root.iter("Category")]
    for needed in ("logStatusWarning", "logStatusError", "logStatusFatal", "logAll"):
        if needed not in cats:
            raise RuntimeError(f"LogCategories lacks {needed}, which the loader logs under")
    if len(cats) > 31:
        raise RuntimeError("the loader handles at most 31 log categories")
    cat_list = ", ".join(f'"{c}"' for c in cats)
    return (f"/* generated by build_fmu.py from modelDescription.xml */\n"
            f'#define LC_MODEL_IDENTIFIER "{ident}"\n'
            f'#define LC_INNER_LIBRARY "{INNER_BINARY.rsplit("/", 1)[1]}"\n'
            f'#define LC_RUNTIME_FILE "{RUNTIME_FILE}"\n'
            f"#define LC_N_INTEGER {counts['Integer'] + counts['Enumeration']}\n"
            f"#define LC_N_STRING {counts['String']}\n"
            f"static const char *const LC_LOG_CATEGORIES[] = {{{cat_list}, 0}};\n"
            + ("" if pool else "#define LC_POOL_MAX 0\n"))


def _compiler() -> str:
    cc = os.environ.get("CC") or shutil.which("gcc") or shutil.which("cc")
    if not cc:
        raise RuntimeError("build_fmu.py needs a C compiler (gcc, or $CC) to compile the FMU's loader "
                           "fmu_src/loader/lc_loader.c")
    return cc


def compile_loader(build_dir: Path, md_xml: bytes, ident: str = MODEL_IDENTIFIER, pool: bool = True,
                   source: str = "lc_loader.c", headers=None, include_dirs=(), link_flags=()) -> bytes:
    """Compile fmu_src/loader/ into <ident>.so (LegController.so), deterministically, and return its bytes.

    source, headers ({name: text} generated next to lc_model.h), include_dirs (mapped to
    their names in the binary) and link_flags: for another entry point over the loader
    (lc_fmi3.c, the FMI 3.0 interface: cosim/build/fmi3.py)."""
    include = sysconfig.get_paths()["include"]
    if not os.path.isfile(os.path.join(include, "Python.h")):
        raise RuntimeError(f"Python.h not found in {include}: the loader is compiled against this "
                           "interpreter's headers (install its development files)")
    build_dir = Path(build_dir)
    (build_dir / "gen").mkdir(parents=True, exist_ok=True)
    (build_dir / "gen" / "lc_model.h").write_text(_model_header(md_xml, ident, pool), encoding="utf-8")
    for name, text in (headers or {}).items():
        (build_dir / "gen" / name).write_text(text, encoding="utf-8")
    cmd = [_compiler(), "-std=gnu11", "-O2", "-fPIC", "-shared", "-g0", "-fvisibility=hidden",
           "-Wall", "-Wextra", "-Wno-unused-parameter",
           *(["-DLC_FAST_PATH=0"] if os.environ.get("LC_LOADER_FAST_PATH") == "0" else []),  # (lc_loader.c)
           f"-ffile-prefix-map={LOADER}=fmu_src/loader", f"-ffile-prefix-map={include}=python-include",
           f"-ffile-prefix-map={build_dir}=.",
           *(f"-ffile-prefix-map={d}={Path(d).name}" for d in include_dirs),
           "-Igen", f"-I{include}", *(f"-I{d}" for d in include_dirs), str(LOADER / source), "-o", f"{ident}.so",
           "-Wl,-s", "-Wl,-Bsymbolic", "-Wl,-z,nodelete", "-Wl,--hash-style=gnu", "-Wl,--as-needed", *link_flags,
           "-ldl", "-lpthread"]
    env = {**os.environ, "LC_ALL": "C", "SOURCE_DATE_EPOCH": "315532800"}
    proc = subprocess.run(cmd, cwd=build_dir, env=env, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"compiling the loader failed ({' '.join(cmd)}):\n{proc.stdout}{proc.stderr}")
    return (build_dir / f"{ident}.so").read_bytes()


def _add_loader(entries: dict, build_dir: Path, ident: str = MODEL_IDENTIFIER, pool: bool = True) -> dict:
    """Put the loader in place of pythonfmu's linux64 binary, which moves next to it."""
    linux_binary = f"binaries/linux64/{ident}.so"
    if linux_binary not in entries:
        raise RuntimeError(f"pythonfmu wrote no {linux_binary}")
    entries = dict(entries)
    entries[INNER_BINARY] = entries.pop(linux_binary)
    entries[linux_binary] = compile_loader(build_dir, entries["modelDescription.xml"], ident, pool)
    entries[f"resources/{RUNTIME_FILE}"] = _runtime_text(python_runtime(), ident)
    # the adapters' shared base, under this FMU's private name (two FMUs in one interpreter
    # never share a bundled file name)
    entries[f"resources/{base_resource(ident)}"] = BASE.read_bytes()
    return entries


def base_resource(ident: str) -> str:
    """The file name of fmu_src/fmu_base.py in the resources of FMU `ident`; the adapter loads
    it as the module of the same name (its loader _load_base)."""
    return f"_{ident}_fmu_base.py"


# ------------------------------------------------------------------ the archive
def _normalise(raw: bytes, edit=None) -> bytes:
    """Rewrite an FMU archive reproducibly, with a content-derived GUID.

    edit, if given, maps the {name: bytes} entries to new ones before the GUID is derived."""
    with zipfile.ZipFile(io.BytesIO(raw)) as z:
        entries = {i.filename: z.read(i) for i in z.infolist()
                   if not i.is_dir() and "__pycache__" not in i.filename}
    if edit is not None:
        entries = edit(entries)
    digest = hashlib.sha256()
    for name in sorted(entries):
        digest.update(name.encode() + b"\0" + entries[name] + b"\0")
    guid = "{" + str(uuid.UUID(bytes=digest.digest()[:16], version=4)) + "}"
    md = entries["modelDescription.xml"].decode("utf-8")
    if GUID_PLACEHOLDER not in md:
        raise RuntimeError("modelDescription.xml has no GUID placeholder")
    entries["modelDescription.xml"] = md.replace(GUID_PLACEHOLDER, guid).encode("utf-8")
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as z:
        for name in sorted(entries):
            info = zipfile.ZipInfo(name, date_time=ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = (0o755 if name.endswith(".so") else 0o644) << 16
            info.create_system = 3
            z.writestr(info, entries[name])
    return out.getvalue()


def _check_pythonfmu():
    import pythonfmu

    here = Path(pythonfmu.__file__).resolve().parent
    if not (here / "resources" / "binaries").is_dir():
        raise RuntimeError(f"the pythonfmu imported in this process ({here}) has no binaries: it is the copy "
                           "bundled in an FMU loaded earlier in this process; build in a fresh process")
    if pythonfmu.__version__ != PYTHONFMU_VERSION:
        raise RuntimeError(f"pythonfmu {pythonfmu.__version__} is installed; the FMU's loader was written "
                           f"and tested against pythonfmu {PYTHONFMU_VERSION} (pip install "
                           f"pythonfmu=={PYTHONFMU_VERSION})")


def _write_atomic(target: Path, data: bytes) -> Path:
    tmp_target = target.with_suffix(target.suffix + ".tmp")
    tmp_target.write_bytes(data)
    tmp_target.replace(target)
    return target


def _build(script, ident, out_dir, project_files=(), pool=True, resources=None, add_loader=None) -> Path:
    """Build one FMU with pythonfmu, put the loader in front of its binary, add `resources`
    ({archive name: bytes}), rewrite it reproducibly into out_dir/<ident>.fmu.

    add_loader(entries, build_dir, ident, pool) -> entries: how the loader goes in
    (default _add_loader; the FMI 3.0 FMU: cosim/build/fmi3.py)."""
    from pythonfmu import FmuBuilder

    _check_pythonfmu()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="lc_build_") as tmp:
        def edit(entries):
            entries = (add_loader or _add_loader)(entries, Path(tmp) / "loader", ident, pool=pool)
            entries.update(resources or {})
            return entries

        built = FmuBuilder.build_FMU(script, dest=tmp, project_files=list(project_files))
        data = _normalise(Path(built).read_bytes(), edit=edit)
    return _write_atomic(out_dir / f"{ident}.fmu", data)


def build(out_dir: Path) -> Path:
    """Build LegController.fmu into out_dir and return its path."""
    return _build(SCRIPT, MODEL_IDENTIFIER, out_dir, project_files=[CORE])


def controller3_source_files():
    """The files LegController3.fmu (FMI 3.0, cosim/build/fmi3.py) is built from."""
    from . import fmi3
    return fmi3.source_files()


def build_controller3(out_dir: Path) -> Path:
    """Build LegController3.fmu, the FMI 3.0 FMU (cosim/build/fmi3.py), into out_dir."""
    from . import fmi3
    return fmi3.build(out_dir)


def coordination_source_files():
    """The files Coordination.fmu is built from."""
    return _sources(COORDINATION_SCRIPT)


def build_coordination(out_dir: Path) -> Path:
    """Build Coordination.fmu into out_dir and return its path (lc_core bundled as
    resources/lc_core, which the adapter loads under the private name _Coordination_lc_core)."""
    return _build(COORDINATION_SCRIPT, COORDINATION_IDENTIFIER, out_dir, project_files=[CORE])


def _plant_resources() -> dict:
    """The plant's bundled files: {archive name: bytes}."""
    pkg = f"resources/{PLANT_PACKAGE}"
    init = (f'"""cosim/plant.py, sensor.py and robot.py of quadruped-lc-cosim, bundled in {PLANT_IDENTIFIER}.fmu '
            f'under a private name\n(written by build_fmu.py)."""\n').encode("utf-8")
    files = {f"{pkg}/__init__.py": init}
    for path in PLANT_MODULES:
        files[f"{pkg}/{path.name}"] = path.read_bytes()
    files["resources/urdf/quadruped.urdf"] = URDF.read_bytes()
    for path in sorted(CORE.glob("*.py")):   # the legs and the default gains (lc_core.interface, .params)
        files[f"resources/{PLANT_CORE}/{path.name}"] = path.read_bytes()
    return files


def build_plant(out_dir: Path) -> Path:
    """Build QuadrupedPlant.fmu (the PyBullet plant) into out_dir and return its path; its
    loader does not pool instances (each holds a PyBullet client)."""
    return _build(PLANT_SCRIPT, PLANT_IDENTIFIER, out_dir, pool=False, resources=_plant_resources())

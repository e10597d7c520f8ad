"""The FMU builders: every FMU of fmu_src/<Model>/ (its build.py declares them: FMUS) with
pythonfmu, each with the project's loader (fmu_src/loader/) as its binary.

One folder per model, as Reference-FMUs has: fmu_src/LegController/ (LegController.fmu and
the FMI 3.0 LegController3.fmu), fmu_src/QuadrupedPlant/, fmu_src/Coordination/, each with its
adapters, a README and its build.py (an `Fmu` per FMU: the adapter, the folder's other
modules, the extra resources, whether the loader pools instances, an FMI 3.0 finish); the
shared part beside them: fmu_base.py (every adapter's base), lc_core/ (the controller core,
bundled in every FMU) and loader/.

The private names (fmu_src/fmu_base.py): every Python module goes into resources/ as
<prefix>_<name>, the prefix _<modelIdentifier>_<hash of the bundled files>, so that neither
another FMU nor another build of this one shares a module with it in one interpreter.  The
build runs from a staging folder with that layout (pythonfmu imports the adapter there by
its file name), then the archive is edited: pythonfmu's own copy of itself goes, its
run-time part only (no builder.py, csvbuilder.py, deploy.py, __main__.py) comes in as
<prefix>_pythonfmu with its MIT licence in documentation/licenses/.

pythonfmu packs the adapter script, the bundled controller core and its own runtime.
In place of pythonfmu's binaries the builder compiles the loader fmu_src/loader/ (with
the system's C compiler, $CC or gcc: cosim/build/loader.py) into
binaries/linux64/LegController.so, the FMU's only binary, and ships its C sources in
sources/; resources/python_runtime.txt records the version of the CPython running the build
(no path: nothing of the build machine goes into the FMU), whose minor version the loader
searches first in a host without Python (a C program, an FMI Library based tool): it takes
any CPython 3.9+ it finds.  See docs/fmu-in-other-tools.md.

The archive is then rewritten reproducibly: sorted entries, fixed timestamps and
permissions, no __pycache__, and a GUID derived from the content; the loader is compiled
deterministically (-g0, stripped, source paths mapped), so building twice from the same
sources with the same interpreter version and compiler gives the same bytes, from any
folder and any environment (venv) path.
"""

import ast
import hashlib
import importlib.metadata
import importlib.util
import io
import platform
import sys
import tempfile
import uuid
import zipfile
from pathlib import Path
from typing import Callable, NamedTuple, Optional

from cosim import paths
from cosim.build import loader

# the builder's own sources: a change in them rebuilds the FMUs
BUILDER_SOURCES = tuple(sorted(Path(__file__).resolve().parent.glob("*.py")))
SRC = paths.FMU_SRC
CORE = paths.LC_CORE
BASE = SRC / "fmu_base.py"      # the adapters' shared base, bundled as resources/<prefix>_fmu_base.py
# it and its parts, each <prefix>_<name>
SHARED = (BASE, SRC / "model_description.py", SRC / "never_raise.py", SRC / "loader_values.py")
LOADER = paths.LOADER
GUID_PLACEHOLDER = "{00000000-0000-0000-0000-000000000000}"
ZIP_DATE = (1980, 1, 1, 0, 0, 0)

MODEL_IDENTIFIER = "LegController"                   # (the folders' names, fmu_src/<this>/)
MODEL_IDENTIFIER3 = MODEL_IDENTIFIER + "3"            # the FMI 3.0 one (fmu_src/LegController/build.py)
PLANT_IDENTIFIER = "QuadrupedPlant"
PLANT_MUJOCO_IDENTIFIER = "QuadrupedPlantMuJoCo"      # the same adapter on MuJoCo (fmu_src/QuadrupedPlantMuJoCo/)
PLANT_IDENTIFIERS = {"pybullet": PLANT_IDENTIFIER, "mujoco": PLANT_MUJOCO_IDENTIFIER}   # sim.engine -> plant FMU
COORDINATION_IDENTIFIER = "Coordination"
LINUX_BINARY = f"binaries/linux64/{MODEL_IDENTIFIER}.so"   # the loader, the FMU's only binary
RUNTIME_FILE = loader.RUNTIME_FILE                          # under resources/ (the loader's)
PYTHONFMU_VERSION = "0.7.0"  # the loader (lc_pymodel.h) speaks this version's run-time protocol
# pythonfmu's run-time part, bundled as resources/<prefix>_pythonfmu/ (its __init__.py imports the builder)
PYTHONFMU_RUNTIME = ("_version.py", "default_experiment.py", "enums.py", "fmi2slave.py", "logmsg.py", "variables.py")
PYTHONFMU_LICENSE = "documentation/licenses/pythonfmu-LICENSE.txt"
PROJECT_LICENSE = "documentation/licenses/LICENSE.txt"       # the project's own (MIT)
DISTRIBUTION = "quadruped-lc-cosim"
HASH_LENGTH = 10                # hex digits of the bundled files' hash in the private prefix
# the packages beyond the stdlib that the loader's interpreter must have
REQUIRED_MODULES = {PLANT_IDENTIFIER: ("pybullet", "numpy"), PLANT_MUJOCO_IDENTIFIER: ("mujoco", "numpy")}


def _constant(path, name):
    """A constant (a literal) of a file of fmu_src/, read without importing the file."""
    for node in ast.parse(path.read_text(encoding="utf-8")).body:
        if isinstance(node, ast.Assign) and [getattr(t, "id", None) for t in node.targets] == [name]:
            return ast.literal_eval(node.value)
    raise RuntimeError(f"{path} defines no constant {name}")


# {author, copyright, license} of every FMU (model_description.LICENSING), for the SSPs that pack them
LICENSING = _constant(SHARED[1], "LICENSING")


class Fmu(NamedTuple):
    """One FMU, as its folder's build.py declares it (fmu_src/<folder>/build.py: FMUS)."""
    script: str                  # the adapter in the folder, pythonfmu's slave module
    identifier: Optional[str] = None       # the modelIdentifier; None: the folder's name
    modules: tuple = ()          # more Python files (of the folder, or absolute paths), bundled beside it
    pool: bool = True            # the loader keeps freed instances for reuse (LC_POOL_MAX)
    resources: Optional[Callable] = None   # prefix -> {archive name: bytes}: more files (the plant's)
    sources: tuple = ()          # more files it is built from (a change rebuilds it)
    add_loader: Optional[Callable] = None  # (entries, build_dir, fmu, prefix) -> entries (default _add_loader)
    folder: Optional[Path] = None          # set when read from the folder


def models() -> dict:
    """{modelIdentifier: Fmu} of every folder of fmu_src/ with a build.py."""
    out = {}
    for build_py in sorted(SRC.glob("*/build.py")):
        name = f"cosim.build._models.{build_py.parent.name}"
        module = sys.modules.get(name)
        if module is None:
            spec = importlib.util.spec_from_file_location(name, build_py)
            module = importlib.util.module_from_spec(spec)
            sys.modules[name] = module
            try:
                spec.loader.exec_module(module)
            except BaseException:
                del sys.modules[name]
                raise
        for fmu in module.FMUS:
            fmu = fmu._replace(identifier=fmu.identifier or build_py.parent.name)
            if fmu.identifier in out:
                raise RuntimeError(f"{build_py}: FMU {fmu.identifier} is declared twice")
            out[fmu.identifier] = fmu._replace(folder=build_py.parent)
    return out


def model(identifier: str) -> Fmu:
    try:
        return models()[identifier]
    except KeyError:
        raise KeyError(f"no fmu_src/*/build.py declares an FMU {identifier!r} "
                       f"(known: {', '.join(sorted(models()))})") from None


def source_files(identifier: str = MODEL_IDENTIFIER) -> list:
    """The files FMU `identifier` is built from: its folder's files, the base, the builder,
    lc_core, its extra sources and the loader (the masters rebuild an FMU older than any)."""
    fmu = model(identifier)
    own = [fmu.folder / n for n in (fmu.script, *fmu.modules, "build.py")]     # (an absolute module: itself)
    return [*own, *SHARED, *BUILDER_SOURCES, *sorted(CORE.glob("*.py")), *fmu.sources,
            *sorted(LOADER.glob("*.c")), *sorted(LOADER.glob("*.h"))]


# ------------------------------------------------------------------ the interpreter
def python_runtime() -> dict:
    """The CPython running this script, as recorded in resources/python_runtime.txt: its
    implementation and version only (the loader searches its minor version first), no path of
    this machine."""
    return {"implementation": platform.python_implementation(), "version": platform.python_version()}


def _runtime_text(rt: dict, ident: str = MODEL_IDENTIFIER) -> bytes:
    lines = [f"# The CPython version that built this FMU: binaries/linux64/{ident}.so searches this minor",
             "# version first in a host without Python (docs/fmu-in-other-tools.md).",
             *(f"{k}={rt[k]}" for k in ("implementation", "version"))]
    return ("\n".join(lines) + "\n").encode("utf-8")


def user_python_file() -> Path:
    """The user's file naming the interpreter the FMUs' loader takes in a host without Python
    (after QUADRUPED_FMU_PYTHON; fmu_src/loader/lc_runtime.h): $XDG_CONFIG_HOME/quadruped-fmu/python,
    by default ~/.config/quadruped-fmu/python."""
    import os
    config = os.environ.get("XDG_CONFIG_HOME") or str(Path.home() / ".config")
    return Path(config) / "quadruped-fmu" / "python"


def remember_python() -> Path:
    """Write this interpreter (sys.executable: a venv's python brings the venv's packages) into
    user_python_file(): an opt-in local convenience of this machine, outside every FMU."""
    path = user_python_file()
    path.parent.mkdir(parents=True, exist_ok=True)
    return write_atomic(path, (sys.executable + "\n").encode("utf-8"))


def project_license() -> bytes:
    """The project's licence text (LICENSE of the checkout, or of the installed distribution)."""
    checkout = paths.PACKAGE.parent / "LICENSE"
    if paths.CHECKOUT and checkout.is_file():
        return checkout.read_bytes()
    for f in importlib.metadata.distribution(DISTRIBUTION).files or ():
        if f.name.upper().startswith(("LICENSE", "LICENCE")):
            return Path(f.locate()).read_bytes()
    raise RuntimeError(f"no LICENSE in the checkout nor in the installed {DISTRIBUTION} to bundle with the FMU")


# ------------------------------------------------------------------ the loader
compile_loader = loader.compile_loader


def _add_loader(entries: dict, build_dir: Path, fmu: Fmu, prefix: str) -> dict:
    """The project's loader (cosim/build/loader.py) as the FMU's only binary: pythonfmu's
    binaries (linux64 and win64) go; the loader's sources go to sources/, listed in the
    modelDescription."""
    ident = fmu.identifier
    if f"binaries/linux64/{ident}.so" not in entries:
        raise RuntimeError(f"pythonfmu wrote no binaries/linux64/{ident}.so")
    entries = {k: v for k, v in entries.items() if not k.startswith("binaries/")}
    md, required = entries["modelDescription.xml"], REQUIRED_MODULES.get(ident, ())
    entries[f"binaries/linux64/{ident}.so"] = loader.compile_loader(build_dir, md, ident, fmu.pool,
                                                                    required_modules=required)
    entries.update(loader.sources_entries(md, ident, fmu.pool, required_modules=required))
    entries["modelDescription.xml"] = loader.with_source_files(md)
    entries[f"resources/{RUNTIME_FILE}"] = _runtime_text(python_runtime(), ident)
    return entries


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


def write_atomic(target: Path, data: bytes) -> Path:
    tmp_target = target.with_suffix(target.suffix + ".tmp")
    tmp_target.write_bytes(data)
    tmp_target.replace(target)
    return target


def _pythonfmu_runtime() -> dict:
    """{name: bytes}: pythonfmu's run-time modules, an __init__.py importing only them, and
    {PYTHONFMU_LICENSE: its licence text} (MIT)."""
    import pythonfmu  # (here, not at the top: see _check_pythonfmu)

    here = Path(pythonfmu.__file__).resolve().parent
    files = {f"pythonfmu/{n}": (here / n).read_bytes() for n in PYTHONFMU_RUNTIME}
    files["pythonfmu/__init__.py"] = (
        f'"""pythonfmu {PYTHONFMU_VERSION}\'s run-time part (MIT, {PYTHONFMU_LICENSE}), bundled under this '
        'FMU\'s private name\n(by cosim/build/fmus.py; builder.py, csvbuilder.py, deploy.py, __main__.py left '
        'out)."""\n'
        "from ._version import __version__  # noqa: F401\n"
        "from .enums import Fmi2Causality, Fmi2Initial, Fmi2Variability  # noqa: F401\n"
        "from .fmi2slave import Fmi2Slave  # noqa: F401\n"
        "from .variables import Boolean, Integer, Real, String  # noqa: F401\n"
        "from .default_experiment import DefaultExperiment  # noqa: F401\n").encode("utf-8")
    licences = [f for f in importlib.metadata.distribution("pythonfmu").files or ()
                if f.name.upper().startswith(("LICENSE", "LICENCE", "COPYING"))]
    if not licences:
        raise RuntimeError("the installed pythonfmu carries no licence file to bundle with its code")
    files[PYTHONFMU_LICENSE] = Path(licences[0].locate()).read_bytes()
    files[PROJECT_LICENSE] = project_license()
    return files


def _bundle(fmu: Fmu) -> dict:
    """{name: bytes} of the Python files staged for the build, with {P} for the prefix."""
    files = {f"{{P}}_{Path(n).name}": (fmu.folder / n).read_bytes() for n in (fmu.script, *fmu.modules)}
    for path in SHARED:
        files[f"{{P}}_{path.name}"] = path.read_bytes()
    for path in sorted(CORE.glob("*.py")):
        files[f"{{P}}_lc_core/{path.name}"] = path.read_bytes()
    return files


def private_prefix(fmu: Fmu, bundle: dict, runtime: dict) -> str:
    """_<modelIdentifier>_<hash>: the hash of every file bundled (fmu_base.py, "Private names")."""
    digest = hashlib.sha256()
    extra = fmu.resources("{P}") if fmu.resources else {}
    for name, data in sorted({**bundle, **runtime, **extra}.items()):
        digest.update(name.encode() + b"\0" + data + b"\0")
    return f"_{fmu.identifier}_{digest.hexdigest()[:HASH_LENGTH]}"


def build_fmu(identifier: str, out_dir: Path) -> Path:
    """Build FMU `identifier` (declared in fmu_src/*/build.py) into out_dir/<identifier>.fmu:
    staged under its private names, built with pythonfmu, pythonfmu's run-time part and its
    licence in, the loader in front of pythonfmu's binary, rewritten reproducibly."""
    from pythonfmu import FmuBuilder

    _check_pythonfmu()
    fmu = model(identifier)
    bundle, runtime = _bundle(fmu), _pythonfmu_runtime()
    prefix = private_prefix(fmu, bundle, runtime)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="lc_build_") as tmp:
        stage = Path(tmp) / "stage"
        for name, data in bundle.items():
            path = stage / name.replace("{P}", prefix)
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(data)
        script = stage / f"{prefix}_{fmu.script}"
        project = sorted({stage / Path(n.replace("{P}", prefix)).parts[0] for n in bundle} - {script})

        def edit(entries):
            entries = {k: v for k, v in entries.items() if not k.startswith("resources/pythonfmu/")}
            for name, data in runtime.items():
                entries[name if name.startswith("documentation/") else f"resources/{prefix}_{name}"] = data
            entries = (fmu.add_loader or _add_loader)(entries, Path(tmp) / "loader", fmu, prefix)
            if fmu.resources:
                entries.update(fmu.resources(prefix))
            return entries

        built = FmuBuilder.build_FMU(script, dest=tmp, project_files=project)
        data = _normalise(Path(built).read_bytes(), edit=edit)
    return write_atomic(out_dir / f"{identifier}.fmu", data)


def build(out_dir: Path) -> Path:
    """Build LegController.fmu into out_dir and return its path."""
    return build_fmu(MODEL_IDENTIFIER, out_dir)


def build_controller3(out_dir: Path) -> Path:
    """Build LegController3.fmu, the FMI 3.0 FMU (cosim/build/fmi3.py), into out_dir."""
    return build_fmu("LegController3", out_dir)


def build_coordination(out_dir: Path) -> Path:
    """Build Coordination.fmu into out_dir and return its path."""
    return build_fmu(COORDINATION_IDENTIFIER, out_dir)


def plant_identifier(engine: str = "pybullet") -> str:
    """The model identifier of the plant FMU on a physics engine (sim.engine); ValueError names a bad one."""
    try:
        return PLANT_IDENTIFIERS[engine]
    except KeyError:
        raise ValueError(f"no plant FMU on the physics engine {engine!r}: expected one of "
                         f"{', '.join(PLANT_IDENTIFIERS)}") from None


def build_plant(out_dir: Path, engine: str = "pybullet") -> Path:
    """Build the plant FMU on an engine into out_dir (QuadrupedPlant.fmu on PyBullet,
    QuadrupedPlantMuJoCo.fmu on MuJoCo) and return its path."""
    return build_fmu(plant_identifier(engine), out_dir)

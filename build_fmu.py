#!/usr/bin/env python3
"""Build fmus/LegController.fmu (FMI 2.0 co-simulation) from fmu_src/ with pythonfmu.

    python build_fmu.py [--out DIR]            # LegController.fmu
    python build_fmu.py --plant [--out DIR]    # and QuadrupedPlant.fmu (the PyBullet plant)
    python build_fmu.py --ssp [--out DIR]      # both FMUs and QuadrupedWalk.ssp (the whole walk)
    python build_fmu.py --coordination [--out DIR]  # and Coordination.fmu (with --ssp: and
                                                    # QuadrupedWalkCoordinated.ssp, written by --ssp anyway)

QuadrupedPlant.fmu is built the same way from fmu_src/quadruped_plant_fmu.py, with
cosim/plant.py, sensor.py and robot.py bundled as the private package _QuadrupedPlant_cosim
and urdf/quadruped.urdf in its resources; its loader does not pool instances (each holds a
PyBullet client, released at fmi2FreeInstance).  QuadrupedWalk.ssp (SSP 1.0) holds the five
FMUs, their connections, the scenario's parameter values (one SSV parameter set per
component) and the communication step (see docs/ssp-and-masters.md).

pythonfmu packs the adapter script, the bundled controller core and its own runtime.
pythonfmu's linux64 binary needs a Python process around it, so this script compiles
the loader fmu_src/loader/ (with the system's C compiler, $CC or gcc) into
binaries/linux64/LegController.so, ships pythonfmu's binary next to it as
pythonfmu_export.so, and records the CPython running this script in
resources/python_runtime.txt: a host without Python (a C program, an FMI Library based
tool) then loads that interpreter at fmi2Instantiate, which must stay installed at the
same place.  See docs/fmu-in-other-tools.md.

The archive is then rewritten reproducibly: sorted entries, fixed timestamps and
permissions, no __pycache__, and a GUID derived from the content; the loader is compiled
deterministically (-g0, stripped, source paths mapped), so building twice from the same
sources with the same interpreter and compiler gives the same bytes.
"""

import argparse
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

ROOT = Path(__file__).resolve().parent
SRC = ROOT / "fmu_src"
SCRIPT = SRC / "leg_controller_fmu.py"
CORE = SRC / "lc_core"
BASE = SRC / "fmu_base.py"      # the adapters' shared base, bundled as resources/_<ident>_fmu_base.py
LOADER = SRC / "loader"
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
PLANT_MODULES = [ROOT / "cosim" / n for n in ("plant.py", "sensor.py", "robot.py")]
URDF = ROOT / "urdf" / "quadruped.urdf"                    # -> resources/urdf/quadruped.urdf
SSP_NAME = "QuadrupedWalk.ssp"

# The coordination FMU (fmu_src/coordination_fmu.py over lc_core.coordination) and the walk with it
COORDINATION_SCRIPT = SRC / "coordination_fmu.py"
COORDINATION_IDENTIFIER = "Coordination"
COORDINATED_SSP_NAME = "QuadrupedWalkCoordinated.ssp"


def source_files():
    """The files the FMU is built from (used by the master to decide whether to rebuild)."""
    return [SCRIPT, BASE, Path(__file__).resolve(), *sorted(CORE.glob("*.py")),
            *sorted(LOADER.glob("*.c")), *sorted(LOADER.glob("*.h"))]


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
    return [PLANT_SCRIPT, BASE, Path(__file__).resolve(), *sorted(CORE.glob("*.py")), *PLANT_MODULES, URDF,
            *sorted(LOADER.glob("*.c")), *sorted(LOADER.glob("*.h"))]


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


def compile_loader(build_dir: Path, md_xml: bytes, ident: str = MODEL_IDENTIFIER, pool: bool = True) -> bytes:
    """Compile fmu_src/loader/ into <ident>.so (LegController.so), deterministically, and return its bytes."""
    include = sysconfig.get_paths()["include"]
    if not os.path.isfile(os.path.join(include, "Python.h")):
        raise RuntimeError(f"Python.h not found in {include}: the loader is compiled against this "
                           "interpreter's headers (install its development files)")
    build_dir = Path(build_dir)
    (build_dir / "gen").mkdir(parents=True, exist_ok=True)
    (build_dir / "gen" / "lc_model.h").write_text(_model_header(md_xml, ident, pool), encoding="utf-8")
    cmd = [_compiler(), "-std=gnu11", "-O2", "-fPIC", "-shared", "-g0", "-fvisibility=hidden",
           "-Wall", "-Wextra", "-Wno-unused-parameter",
           f"-ffile-prefix-map={LOADER}=fmu_src/loader", f"-ffile-prefix-map={include}=python-include",
           f"-ffile-prefix-map={build_dir}=.",
           "-Igen", f"-I{include}", str(LOADER / "lc_loader.c"), "-o", f"{ident}.so",
           "-Wl,-s", "-Wl,-Bsymbolic", "-Wl,-z,nodelete", "-Wl,--hash-style=gnu", "-Wl,--as-needed", "-ldl", "-lpthread"]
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


def build(out_dir: Path) -> Path:
    """Build LegController.fmu into out_dir and return its path."""
    from pythonfmu import FmuBuilder

    _check_pythonfmu()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="lc_build_") as tmp:
        built = FmuBuilder.build_FMU(SCRIPT, dest=tmp, project_files=[CORE])
        data = _normalise(Path(built).read_bytes(),
                          edit=lambda entries: _add_loader(entries, Path(tmp) / "loader"))
    return _write_atomic(out_dir / "LegController.fmu", data)


def coordination_source_files():
    """The files Coordination.fmu is built from."""
    return [COORDINATION_SCRIPT, BASE, Path(__file__).resolve(), *sorted(CORE.glob("*.py")),
            *sorted(LOADER.glob("*.c")), *sorted(LOADER.glob("*.h"))]


def build_coordination(out_dir: Path) -> Path:
    """Build Coordination.fmu into out_dir and return its path (lc_core bundled as
    resources/lc_core, which the adapter loads under the private name _Coordination_lc_core)."""
    from pythonfmu import FmuBuilder

    _check_pythonfmu()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="lc_build_") as tmp:
        built = FmuBuilder.build_FMU(COORDINATION_SCRIPT, dest=tmp, project_files=[CORE])
        data = _normalise(Path(built).read_bytes(),
                          edit=lambda entries: _add_loader(entries, Path(tmp) / "loader", COORDINATION_IDENTIFIER))
    return _write_atomic(out_dir / f"{COORDINATION_IDENTIFIER}.fmu", data)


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
    """Build QuadrupedPlant.fmu (the PyBullet plant) into out_dir and return its path."""
    from pythonfmu import FmuBuilder

    _check_pythonfmu()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)

    def edit(entries):
        entries = _add_loader(entries, Path(tmp) / "loader", PLANT_IDENTIFIER, pool=False)
        entries.update(_plant_resources())
        return entries

    with tempfile.TemporaryDirectory(prefix="lc_build_") as tmp:
        built = FmuBuilder.build_FMU(PLANT_SCRIPT, dest=tmp)
        data = _normalise(Path(built).read_bytes(), edit=edit)
    return _write_atomic(out_dir / f"{PLANT_IDENTIFIER}.fmu", data)


# ------------------------------------------------------------------ the SSP
NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
      "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
      # OMSimulator's own annotations (its SSD importer matches the prefix "oms:" literally)
      "oms": "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd"}
LEG_COMPONENT = "leg_{}"          # the controller of leg XX is the component leg_XX
PLANT_COMPONENT = "plant"
COORDINATION_COMPONENT = "coordination"
from lc_core.interface import BOOLEAN_OUTPUTS, LEG_INPUTS as CONTROLLER_INPUTS, LEGS, STEP_OUTPUTS  # noqa: E402
from lc_core.interface import COORDINATION_LEG_INPUTS, COORDINATION_LEG_OUTPUTS  # noqa: E402
CONTROLLER_OUTPUTS = STEP_OUTPUTS + BOOLEAN_OUTPUTS       # the connected ones: torques, phase, stance
PLANT_TRUNK_OUTPUTS = tuple(f"trunk.{v}[{j}]" for v in ("r", "rpy", "v", "omega") for j in (1, 2, 3))
SSP_UNITS = {"s": {"s": 1}, "m": {"m": 1}, "rad": {"rad": 1}, "m/s": {"m": 1, "s": -1},
             "rad/s": {"rad": 1, "s": -1}, "N": {"kg": 1, "m": 1, "s": -2}, "N.m": {"kg": 1, "m": 2, "s": -2}}


def _plant_leg_outputs(leg):
    return ((f"{leg}.f_n", "N"), *((f"{leg}.theta[{j}]", "rad") for j in (1, 2, 3)),
            *((f"{leg}.dtheta[{j}]", "rad/s") for j in (1, 2, 3)),
            *((f"{leg}.p_foot[{j}]", "m") for j in (1, 2, 3)), *((f"{leg}.r_foot[{j}]", "m") for j in (1, 2)))


def ssp_parameter_sets(scenario=None, urdf=None, coordinated=False) -> dict:
    """{component: {variable: value}}: the scenario's values for the SSP's five components
    (coordinated: six, with the coordination's rule values, `enabled` true, and as start
    values of its inputs the controllers' initial stance and phase; the controllers then get
    its initial outputs as start values of their omega_mod, chi_mod).

    The controllers get their parameters and, as start values of their inputs, the plant's
    outputs in Initialization Mode (the robot placed in the start pose: joint angles as
    PyBullet reads them back, at rest, f_n = 0), which a master without an initial exchange
    (fmpy) would not pass them.  The plant gets the step, sub-steps, sensor, start pose and
    the settling: the PD hold law of the native master's settle phase, i.e. the controllers'
    gains and their initial references (computed here with lc_core from that start pose)."""
    import math

    from cosim.plant import Plant
    from cosim.robot import load_robot
    from cosim.scenario import Scenario, ScenarioError
    from lc_core import LegController, kinematics

    robot = load_robot(urdf)
    if scenario is None:
        scenario = Scenario.load(None, (), robot.l)
    l = robot.l
    scenario.validate(l)
    pl, c = scenario.plant, scenario.controller
    # the plant's settle law has one set of gains: per-leg gains would settle differently than native
    if any((cl.Kp, cl.Kd) != (c.Kp, c.Kd) for cl in scenario.controllers.values()):
        raise ScenarioError("the SSP's plant settles with one set of gains Kp, Kd for the four legs: "
                            "per-leg controller.LEG.Kp / Kd need the native master")
    theta0 = {}
    for leg in LEGS:   # as cosim.master.run_walk places the robot
        rc, _, _ = kinematics.clamp_to_workspace(scenario.start_foot(leg), (0.0, 0.0), *l)
        theta0[leg] = kinematics.inverse(rc, (0.0, 0.0), *l)[0]
    with Plant(urdf=robot.urdf, comm_step=scenario.comm_step) as plant:
        plant.reset(theta0)
        read = plant.read_legs()
    sets = {}
    plant_set = {"comm_step": scenario.comm_step, "substeps": pl.substeps,
                 "filter_tau": pl.filter_tau, "release_floor": pl.release_floor,
                 "base_height": 0.0, "settle": scenario.sim.settle}
    for j in range(3):
        plant_set[f"settle_Kp[{j + 1}]"] = c.Kp[j]
        plant_set[f"settle_Kd[{j + 1}]"] = c.Kd[j]
    for leg in LEGS:
        params = scenario.controller_params(leg, l)
        th, dth, fn = read[leg]
        core = LegController(params)
        core.set_inputs(f_n=fn, theta=th, dtheta=dth)
        core.reset(0.0)
        comp = dict(params)
        comp.update(zip(CONTROLLER_INPUTS, (fn, *th, *dth)))
        sets[LEG_COMPONENT.format(leg)] = comp
        for j in range(3):
            plant_set[f"{leg}.theta_start[{j + 1}]"] = float(theta0[leg][j])
            plant_set[f"{leg}.settle_theta_ref[{j + 1}]"] = float(core.theta_ref[j])
            plant_set[f"{leg}.settle_dtheta_ref[{j + 1}]"] = float(core.dtheta_ref[j])
    sets[PLANT_COMPONENT] = plant_set
    if coordinated:
        sets[COORDINATION_COMPONENT] = _coordination_set(scenario, sets)
    for comp in sets.values():
        for k, v in comp.items():
            if isinstance(v, float) and not math.isfinite(v):
                raise ValueError(f"SSP parameter {k} = {v!r} is not finite")
    return sets


def _coordination_set(scenario, sets) -> dict:
    """The coordination's SSV values; adds the controllers' omega_mod/chi_mod start values."""
    from lc_core.coordination import Coordination

    params = {**scenario.coordination_params(), "enabled": True}
    legs = {leg: sets[LEG_COMPONENT.format(leg)] for leg in LEGS}
    # the controllers' outputs at initialization: stance_start, phi_start
    stance = {leg: bool(legs[leg]["stance_start"]) for leg in LEGS}
    phi = {leg: float(legs[leg]["phi_start"]) for leg in LEGS}
    core = Coordination(params)
    core.set_inputs(stance=stance, phi=phi)
    for out, by_leg in zip(COORDINATION_LEG_OUTPUTS, core.outputs()):
        for leg in LEGS:
            legs[leg][out] = by_leg[leg]
    stance_in, phi_in = COORDINATION_LEG_INPUTS
    return {**params, **{f"{leg}.{stance_in}": stance[leg] for leg in LEGS},
            **{f"{leg}.{phi_in}": phi[leg] for leg in LEGS}}


def _xml(root) -> bytes:
    ElementTree.indent(root, space="  ")
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ElementTree.tostring(root, encoding="utf-8") + b"\n"


def _q(prefix, tag):
    return f"{{{NS[prefix]}}}{tag}"


def _ssv(name: str, values: dict) -> bytes:
    E, S = ElementTree.Element, ElementTree.SubElement
    root = E(_q("ssv", "ParameterSet"), {"version": "1.0", "name": name})
    params = S(root, _q("ssv", "Parameters"))
    for key, v in values.items():
        p = S(params, _q("ssv", "Parameter"), {"name": key})
        if isinstance(v, bool):
            S(p, _q("ssv", "Boolean"), {"value": "true" if v else "false"})
        elif isinstance(v, int):
            S(p, _q("ssv", "Integer"), {"value": str(v)})
        else:
            S(p, _q("ssv", "Real"), {"value": repr(float(v))})
    return _xml(root)


def _ssd(scenario, name: str, coordinated: bool = False) -> bytes:
    """The SSD; coordinated: with the sixth component `coordination` (Coordination.fmu) and
    its 16 connections: leg_XX.stance, phi -> coordination.XX.stance, phi and
    coordination.XX.omega_mod, chi_mod -> leg_XX.omega_mod, chi_mod."""
    for prefix, uri in NS.items():      # the prefixes are part of what OMSimulator reads
        ElementTree.register_namespace(prefix, uri)
    E, S = ElementTree.Element, ElementTree.SubElement
    h = scenario.comm_step
    root = E(_q("ssd", "SystemStructureDescription"), {
        "version": "1.0", "name": name, "generationTool": "quadruped-lc-cosim build_fmu.py",
        "description": "The quadruped walk: four LegController FMUs against the QuadrupedPlant FMU (PyBullet), "
                       f"fixed communication step {h!r} s"})
    system = S(root, _q("ssd", "System"), {"name": name, "description": "Four leg controllers and the plant"
                                           + (", coupled by the coordination" if coordinated else "")})

    def connector(parent, cname, kind, typ="Real", unit=None):
        c = S(parent, _q("ssd", "Connector"), {"name": cname, "kind": kind})
        S(c, _q("ssc", typ), {"unit": unit} if unit else {})

    elements = S(system, _q("ssd", "Elements"))
    units_of = {"f_n": "N", "theta": "rad", "dtheta": "rad/s", "tau": "N.m", "phi": "rad", "omega_mod": "rad/s",
                "chi_mod": "N"}
    for leg in LEGS:
        comp_name = LEG_COMPONENT.format(leg)
        comp = S(elements, _q("ssd", "Component"), {"name": comp_name, "source": "resources/LegController.fmu",
                                                    "type": "application/x-fmu-sharedlibrary"})
        cons = S(comp, _q("ssd", "Connectors"))
        for v in CONTROLLER_INPUTS + (COORDINATION_LEG_OUTPUTS if coordinated else ()):
            connector(cons, v, "input", unit=units_of[v.split("[")[0]])
        for v in CONTROLLER_OUTPUTS:
            if v == "stance":
                connector(cons, v, "output", "Boolean")
            else:
                connector(cons, v, "output", unit=units_of[v.split("[")[0]])
        S(S(comp, _q("ssd", "ParameterBindings")), _q("ssd", "ParameterBinding"),
          {"source": f"resources/{comp_name}.ssv"})
    comp = S(elements, _q("ssd", "Component"), {"name": PLANT_COMPONENT, "source": "resources/QuadrupedPlant.fmu",
                                                "type": "application/x-fmu-sharedlibrary"})
    cons = S(comp, _q("ssd", "Connectors"))
    for leg in LEGS:
        for j in (1, 2, 3):
            connector(cons, f"{leg}.tau[{j}]", "input", unit="N.m")
    for leg in LEGS:
        for v, unit in _plant_leg_outputs(leg):
            connector(cons, v, "output", unit=unit)
    trunk_units = {"r": "m", "rpy": "rad", "v": "m/s", "omega": "rad/s"}
    for v in PLANT_TRUNK_OUTPUTS:
        connector(cons, v, "output", unit=trunk_units[v[6:].split("[")[0]])
    S(S(comp, _q("ssd", "ParameterBindings")), _q("ssd", "ParameterBinding"),
      {"source": f"resources/{PLANT_COMPONENT}.ssv"})
    if coordinated:
        comp = S(elements, _q("ssd", "Component"), {
            "name": COORDINATION_COMPONENT, "source": f"resources/{COORDINATION_IDENTIFIER}.fmu",
            "type": "application/x-fmu-sharedlibrary"})
        cons = S(comp, _q("ssd", "Connectors"))
        for leg in LEGS:
            for v in COORDINATION_LEG_INPUTS:
                if v == "stance":
                    connector(cons, f"{leg}.{v}", "input", "Boolean")
                else:
                    connector(cons, f"{leg}.{v}", "input", unit=units_of[v])
        for leg in LEGS:
            for v in COORDINATION_LEG_OUTPUTS:
                connector(cons, f"{leg}.{v}", "output", unit=units_of[v])
        S(S(comp, _q("ssd", "ParameterBindings")), _q("ssd", "ParameterBinding"),
          {"source": f"resources/{COORDINATION_COMPONENT}.ssv"})

    conns = S(system, _q("ssd", "Connections"))
    for leg in LEGS:
        comp_name = LEG_COMPONENT.format(leg)
        for j in (1, 2, 3):
            S(conns, _q("ssd", "Connection"), {"startElement": comp_name, "startConnector": f"tau[{j}]",
                                               "endElement": PLANT_COMPONENT, "endConnector": f"{leg}.tau[{j}]"})
        for v in CONTROLLER_INPUTS:
            S(conns, _q("ssd", "Connection"), {"startElement": PLANT_COMPONENT, "startConnector": f"{leg}.{v}",
                                               "endElement": comp_name, "endConnector": v})
        if coordinated:
            for v in COORDINATION_LEG_INPUTS:
                S(conns, _q("ssd", "Connection"), {"startElement": comp_name, "startConnector": v,
                                                   "endElement": COORDINATION_COMPONENT, "endConnector": f"{leg}.{v}"})
            for v in COORDINATION_LEG_OUTPUTS:
                S(conns, _q("ssd", "Connection"), {"startElement": COORDINATION_COMPONENT,
                                                   "startConnector": f"{leg}.{v}", "endElement": comp_name,
                                                   "endConnector": v})
    # OMSimulator picks the system's type from its own annotation (without it the import is
    # refused): a weakly coupled (co-simulation) system with its fixed-step master "oms-ma"
    # at the communication step (OMSimulator's Model::getSystemType, SystemWC::
    # importFromSSD_SimulationInformation)
    oms = S(S(S(system, _q("ssd", "Annotations")), _q("ssc", "Annotation"), {"type": "org.openmodelica"}),
            _q("oms", "Annotations"))
    S(S(oms, _q("oms", "SimulationInformation")), _q("oms", "FixedStepMaster"),
      {"description": "oms-ma", "stepSize": repr(h), "relativeTolerance": "0.0001"})
    units = S(root, _q("ssd", "Units"))
    for uname, exps in SSP_UNITS.items():
        u = S(units, _q("ssc", "Unit"), {"name": uname})
        S(u, _q("ssc", "BaseUnit"), {k: str(v) for k, v in exps.items()})
    de = S(root, _q("ssd", "DefaultExperiment"), {"startTime": "0.0", "stopTime": repr(scenario.duration)})
    ann = S(S(de, _q("ssd", "Annotations")), _q("ssc", "Annotation"), {"type": "com.opensimulationplatform"})
    S(S(ann, _q("osp", "Algorithm")), _q("osp", "FixedStepAlgorithm"), {"baseStepSize": repr(h)})
    return _xml(root)


def build_ssp(out_dir: Path, scenario=None, urdf=None, controller_fmu=None, plant_fmu=None,
              name: str = None, coordinated: bool = False, coordination_fmu=None) -> Path:
    """Write QuadrupedWalk.ssp for a scenario (default: cosim/default_scenario.toml) into out_dir;
    coordinated: QuadrupedWalkCoordinated.ssp, the same with the coordination (its `enabled`
    true whatever the scenario's coordination.enabled, its rules' values the scenario's).

    controller_fmu / plant_fmu / coordination_fmu: the FMUs to pack (default: built into
    out_dir first)."""
    for prefix, uri in NS.items():
        ElementTree.register_namespace(prefix, uri)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    controller_fmu = Path(controller_fmu) if controller_fmu else build(out_dir)
    plant_fmu = Path(plant_fmu) if plant_fmu else build_plant(out_dir)
    if coordinated:
        coordination_fmu = Path(coordination_fmu) if coordination_fmu else build_coordination(out_dir)
    name = name or (COORDINATED_SSP_NAME if coordinated else SSP_NAME)
    if scenario is None:
        from cosim.robot import load_robot
        from cosim.scenario import Scenario
        scenario = Scenario.load(None, (), load_robot(urdf).l)
    sets = ssp_parameter_sets(scenario, urdf, coordinated)
    system_name = Path(name).stem
    entries = {"SystemStructure.ssd": _ssd(scenario, system_name, coordinated),
               "resources/LegController.fmu": controller_fmu.read_bytes(),
               f"resources/{PLANT_IDENTIFIER}.fmu": plant_fmu.read_bytes()}
    if coordinated:
        entries[f"resources/{COORDINATION_IDENTIFIER}.fmu"] = coordination_fmu.read_bytes()
    for comp, values in sets.items():
        entries[f"resources/{comp}.ssv"] = _ssv(f"{comp}_walk", values)
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as z:
        for entry in sorted(entries):
            info = zipfile.ZipInfo(entry, date_time=ZIP_DATE)
            info.compress_type = zipfile.ZIP_STORED if entry.endswith(".fmu") else zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            info.create_system = 3
            z.writestr(info, entries[entry])
    return _write_atomic(out_dir / name, out.getvalue())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "fmus", help="output folder (default: fmus/)")
    ap.add_argument("--plant", action="store_true", help="also build QuadrupedPlant.fmu (the PyBullet plant)")
    ap.add_argument("--coordination", action="store_true",
                    help="also build Coordination.fmu (the legs' ascending coordination)")
    ap.add_argument("--ssp", action="store_true",
                    help="build the FMUs, QuadrupedWalk.ssp (the default scenario's walk as an SSP) and "
                         "QuadrupedWalkCoordinated.ssp (the same with the coordination)")
    args = ap.parse_args(argv)
    path = build(args.out)
    print(f"wrote {path}")
    coordination = None
    if args.coordination or args.ssp:
        coordination = build_coordination(args.out)
        print(f"wrote {coordination}")
    if args.plant or args.ssp:
        plant = build_plant(args.out)
        print(f"wrote {plant}")
        if args.ssp:
            if str(ROOT) not in sys.path:
                sys.path.insert(0, str(ROOT))
            print(f"wrote {build_ssp(args.out, controller_fmu=path, plant_fmu=plant)}")
            coordinated = build_ssp(args.out, controller_fmu=path, plant_fmu=plant, coordinated=True,
                                    coordination_fmu=coordination)
            print(f"wrote {coordinated}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

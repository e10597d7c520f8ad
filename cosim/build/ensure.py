"""The built FMUs a run needs: the given file, or the default one in the FMU folder, built
first (in a fresh interpreter, under a file lock) when it is missing or older than its sources."""

import fcntl
import subprocess
import sys
from pathlib import Path

from cosim import paths
from cosim.build import fmus
from cosim.build.fmus import (
    COORDINATION_IDENTIFIER,
    MODEL_IDENTIFIER,
    MODEL_IDENTIFIER3,
    PLANT_IDENTIFIER,
    PLANT_MUJOCO_IDENTIFIER,
)

_KINDS = {   # kind -> modelIdentifier (fmu_src/*/build.py)
    "controller": MODEL_IDENTIFIER,
    "plant": PLANT_IDENTIFIER,
    "plant-mujoco": PLANT_MUJOCO_IDENTIFIER,
    "coordination": COORDINATION_IDENTIFIER,
    "controller3": MODEL_IDENTIFIER3,
}


def ensure(kind, path=None, log=print) -> Path:
    """The path of a built FMU (kind: controller, plant, plant-mujoco, coordination or
    controller3, the FMI 3.0 one).

    A given path must exist.  Without one, the FMU in paths.fmu_dir() is built first when
    it is missing or older than its sources: in a fresh interpreter (see
    build_in_fresh_process) and under a file lock (the workers of a sweep may all ask at once)."""
    ident = _KINDS[kind]
    name = f"{ident}.fmu"
    if path is not None:
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"FMU {path} does not exist (build it with: cosim build --out DIR)")
        return path
    path = paths.fmu_dir() / name
    sources = fmus.source_files(ident)

    def stale():
        return not path.is_file() or path.stat().st_mtime < max(f.stat().st_mtime for f in sources)

    if stale():
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path.parent / f".{name}.lock", "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            if stale():
                log(f"building {path} ...")
                build_in_fresh_process(kind, path.parent)
    return path


def ensure_fmu(path=None, log=print) -> Path:
    """LegController.fmu: the given path, or the default one built first if missing or stale."""
    return ensure("controller", path, log)


def ensure_coordination_fmu(path=None, log=print) -> Path:
    """Coordination.fmu: the given path, or the default one built first if missing or stale."""
    return ensure("coordination", path, log)


def build_in_fresh_process(kind, out_dir) -> Path:
    """Build one FMU (kind as for ensure) into out_dir in a fresh interpreter and return its
    path: once an FMU made with pythonfmu that bundles it under its plain name (another
    tool's, or ours before the private names) has been loaded in a process, `pythonfmu` there
    is that FMU's copy, which cannot build.  The child imports this same cosim (it runs
    in the folder that holds it) and inherits os.environ (e.g. LC_LOADER_FAST_PATH).
    RuntimeError with the child's stderr if the build fails."""
    name = f"{_KINDS[kind]}.fmu"
    out_dir = Path(out_dir)
    proc = subprocess.run([sys.executable, "-c", "import sys; from cosim.build import fmus; "
                           "fmus.build_fmu(sys.argv[1], sys.argv[2])", _KINDS[kind], str(out_dir.resolve())],
                          capture_output=True,
                          text=True, cwd=str(Path(__file__).resolve().parents[2]))
    if proc.returncode != 0:
        raise RuntimeError(f"building {out_dir / name} failed:\n{proc.stderr}")
    return out_dir / name

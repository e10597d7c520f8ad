"""Where the project's files are, in a source checkout and in an installed package.

In a checkout (an editable install, or running from the repository) these are the
repository's folders: fmu_src/ (one folder per FMU, fmu_src/<Model>/, beside the shared
fmu_base.py, lc_core/ and loader/), urdf/ (the robot) and
fmus/ (built FMUs).  A non-editable install (`pip install .`) ships fmu_src/ and urdf/ as
package data under cosim/_data/ (pyproject.toml), and builds FMUs into the user's cache
folder, since site-packages is no place to write.
"""

import os
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent
_REPO = PACKAGE.parent
CHECKOUT = (_REPO / "pyproject.toml").is_file() and (_REPO / "fmu_src").is_dir()


def _data(name: str) -> Path:
    return _REPO / name if CHECKOUT else PACKAGE / "_data" / name


FMU_SRC = _data("fmu_src")          # <Model>/ (adapters, README, build.py), fmu_base.py, lc_core/, loader/
LC_CORE = FMU_SRC / "lc_core"
LOADER = FMU_SRC / "loader"
URDF_DIR = _data("urdf")
DEFAULT_URDF = URDF_DIR / "quadruped.urdf"
BENCHMARKS = _REPO / "benchmarks" if CHECKOUT else None   # only in a checkout


def fmu_dir() -> Path:
    """Where FMUs are built by default: fmus/ of the checkout, else
    $XDG_CACHE_HOME/quadruped-lc-cosim/fmus (~/.cache/... by default)."""
    if CHECKOUT:
        return _REPO / "fmus"
    cache = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return cache / "quadruped-lc-cosim" / "fmus"

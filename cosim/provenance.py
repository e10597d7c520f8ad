"""What made a result: the checkout's commit, the package's version and the versions of the
Python packages that decide the figures, written into every summary.json and study.toml."""

import functools
import platform
import subprocess
from importlib.metadata import PackageNotFoundError, version
from typing import Any

from cosim import paths

PACKAGE = "quadruped-lc-cosim"
DEPENDENCIES = ("pybullet", "mujoco", "fmpy", "optuna", "numpy")


def _version(name: str) -> str | None:
    try:
        return version(name)
    except PackageNotFoundError:
        return None


def _git(*args: str) -> str | None:
    """git's stripped output in the checkout, or None (no checkout, no git, not a repository)."""
    try:
        proc = subprocess.run(["git", "-C", str(paths.PACKAGE.parent), *args], capture_output=True, text=True,
                              timeout=30)
    except (OSError, subprocess.SubprocessError):
        return None
    return proc.stdout.strip() if proc.returncode == 0 else None


@functools.cache
def record() -> dict[str, Any]:
    """{commit, describe, dirty, package, python, versions}: commit is the checkout's HEAD (None
    for an installed package or without git), dirty whether tracked files differ from it
    (None without a commit); versions maps each of DEPENDENCIES to its installed version
    (None if not installed).  Computed once per process."""
    commit = _git("rev-parse", "HEAD") if paths.CHECKOUT else None
    status = _git("status", "--porcelain", "--untracked-files=no") if commit else None
    return {
        "commit": commit,
        "describe": _git("describe", "--tags", "--always", "--dirty") if commit else None,
        "dirty": None if status is None else bool(status),
        "package": _version(PACKAGE),
        "python": platform.python_version(),
        "versions": {name: _version(name) for name in DEPENDENCIES},
    }


def toml_lines() -> list[str]:
    """record() as a TOML [provenance] table (study.toml), a missing value left out."""
    def value(v: object) -> str:
        return str(v).lower() if isinstance(v, bool) else f'"{v}"'

    rec = record()
    lines = ["", "[provenance]   # what wrote this file (cosim.provenance)"]
    lines += [f"{k} = {value(v)}" for k, v in rec.items() if k != "versions" and v is not None]
    lines += ["", "[provenance.versions]"]
    lines += [f"{k} = {value(v)}" for k, v in rec["versions"].items() if v is not None]
    return lines

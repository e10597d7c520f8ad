"""Reproducible build of every FMU of the project, and no build-machine path inside it.

Building twice from the same sources (once through the CLI, once from another path of the
same venv) gives the same bytes, with the loader compiled in; no file of the FMU contains a
path of the build machine: the repository, the temporary build folders, the output folder,
the interpreter or the venv (resources/python_runtime.txt holds the build's CPython version
only); the project's licence text is in documentation/licenses/.
"""

import os
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import compliance_fmus as cs
import pytest

RUNTIME = "resources/python_runtime.txt"


@pytest.fixture(scope="module")
def cli_build(tmp_path_factory):
    """Every FMU built by the command line (python build_fmu.py --plant --coordination), from
    another folder."""
    out = tmp_path_factory.mktemp("build_cli")
    proc = subprocess.run([sys.executable, str(cs.ROOT / "build_fmu.py"), "--plant", "--coordination",
                           "--out", str(out)],
                          capture_output=True, text=True, cwd=str(out), timeout=300)
    assert proc.returncode == 0, proc.stderr
    return out


@pytest.fixture(scope="module", params=cs.IDENTS)
def two_builds(request, cli_build):
    """(the session's build through cosim.build.<builder>, the command line's) of one FMU."""
    ident = request.param
    b = cli_build / f"{ident}.fmu"
    if not b.is_file():                      # an FMU the command line does not build
        pytest.fail(f"python build_fmu.py --plant --coordination did not build {ident}.fmu")
    return cs.fmu_file(ident), b


def test_two_builds_give_the_same_bytes(two_builds):
    a, b = two_builds
    assert a.read_bytes() == b.read_bytes()


def test_archive_is_normalised_and_carries_the_loader(two_builds):
    a, _ = two_builds
    ident = a.stem
    with zipfile.ZipFile(a) as z:
        infos = z.infolist()
        names = [i.filename for i in infos]
        assert names == sorted(names)
        assert all(i.date_time == (1980, 1, 1, 0, 0, 0) for i in infos)
        assert not [n for n in names if "__pycache__" in n or n.endswith(".pyc")]
        for n in (f"binaries/linux64/{ident}.so", "sources/lc_loader.c", "sources/lc_model.h", RUNTIME):
            assert n in names
        # the loader is the only binary: no pythonfmu binary (linux64 or win64)
        assert [n for n in names if n.startswith("binaries/")] == [f"binaries/linux64/{ident}.so"]
        loader = z.read(f"binaries/linux64/{ident}.so")
    assert loader[:4] == b"\x7fELF"
    assert b"fmi2Instantiate" in loader


def forbidden_needles(tmp_out):
    """Absolute paths of this build machine that must not leak into the FMU."""
    tmp = tempfile.gettempdir().rstrip("/") + "/"
    return [str(cs.ROOT).encode(), tmp.encode(), b"lc_build_", b"/pythonfmu_", str(tmp_out).encode(),
            str(Path.home()).encode() + b"/"]


def test_no_build_machine_path_in_the_fmu(two_builds):
    a, b = two_builds
    problems = []
    rt = cs.build_interpreter()
    machine = [rt["home"], rt["prefix"], os.path.realpath(rt["home"]), os.path.realpath(rt["prefix"]),
               *rt["site"].split(os.pathsep), sys.executable]
    with zipfile.ZipFile(a) as z:
        for name in z.namelist():
            data = z.read(name)
            for needle in forbidden_needles(a.parent) + forbidden_needles(b.parent) + [p.encode() for p in machine]:
                if needle in data:
                    problems.append(f"{name}: contains {needle.decode(errors='replace')!r}")
        runtime = z.read(RUNTIME).decode()
        licence = z.read("documentation/licenses/LICENSE.txt").decode()
    assert not problems, problems
    assert [ln for ln in runtime.splitlines() if not ln.startswith("#")] == [
        "implementation=CPython", f"version={rt['version']}"]
    assert licence.startswith("MIT License") and licence == (cs.ROOT / "LICENSE").read_text()


def test_builds_from_two_paths_of_the_venv_give_the_same_bytes(tmp_path):
    """The build run through another path of the same venv (a symlink: its sys.prefix differs)
    gives the same bytes and GUID as the session's build."""
    link = tmp_path / "venv-elsewhere"
    link.symlink_to(Path(sys.prefix), target_is_directory=True)
    python = link / "bin" / Path(sys.executable).name
    out = tmp_path / "out"
    code = "import pathlib, sys; from cosim import build; build.build(pathlib.Path(sys.argv[1]))"
    proc = subprocess.run([str(python), "-c", code, str(out)], capture_output=True, text=True, cwd=str(cs.ROOT),
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    probe = subprocess.run([str(python), "-c", "import sys; print(sys.prefix)"], capture_output=True, text=True)
    assert probe.stdout.strip() != sys.prefix           # the case this test is about: another prefix
    assert (out / "LegController.fmu").read_bytes() == cs.fmu_file("LegController").read_bytes()

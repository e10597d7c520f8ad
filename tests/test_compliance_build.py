"""Reproducible build of every FMU of the project, and no build-machine path inside it.

Building twice from the same sources (once through the CLI) gives the same bytes, with the
loader compiled in; no file of the FMU contains the repository path, the temporary build
folders or the output folder; the only absolute paths are the recorded interpreter and the
environment that built the FMU (its prefix and site-packages), in resources/python_runtime.txt.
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
    with zipfile.ZipFile(a) as z:
        runtime = z.read(RUNTIME).decode()
        recorded = [line.split("=", 1)[1] for line in runtime.splitlines()
                    if line and not line.startswith("#") and line.split("=", 1)[1].startswith("/")]
        for name in z.namelist():
            data = z.read(name)
            if name == RUNTIME:  # the recorded interpreter: the one absolute path allowed
                for path in sorted(recorded, key=len, reverse=True):
                    data = data.replace(path.encode(), b"<interpreter>")
            for needle in forbidden_needles(a.parent) + forbidden_needles(b.parent):
                if needle in data:
                    problems.append(f"{name}: contains {needle.decode(errors='replace')!r}")
    assert not problems, problems
    # what is recorded is the interpreter that built the FMU and its environment, nothing else
    assert f"home={sys.base_prefix}\n" in runtime and f"prefix={sys.prefix}\n" in runtime
    import site
    roots = (sys.base_prefix, sys.prefix, os.path.realpath(sys.base_prefix), os.path.realpath(sys.prefix),
             site.getuserbase())
    assert all(q.startswith(roots) for p in recorded for q in p.split(os.pathsep)), recorded

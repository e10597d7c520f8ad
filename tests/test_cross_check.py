"""`cosim build --cross-check DIR`: the FMUs in the FMI Cross-Check layout, validated with
fmpy.cross_check's validation (the FMUs, their _ref.csv, _in.csv, _ref.opt, and fmpy's own
results against the references); a result that strays from its reference is found."""

import subprocess
import sys

import compliance_fmus as cs
import pytest

from cosim.build import cross_check


@pytest.fixture(scope="module")
def tree(tmp_path_factory):
    root = tmp_path_factory.mktemp("xc")
    proc = subprocess.run([sys.executable, str(cs.ROOT / "build_fmu.py"), "--out", str(root / "plain"),
                           "--cross-check", str(root / "repo")], capture_output=True, text=True, timeout=1800,
                          cwd=str(root))
    assert proc.returncode == 0, proc.stderr[-3000:]
    return root / "repo"


def test_the_tree_validates(tree):
    fmu_count, result_count, problems = cross_check.validate(tree)
    assert problems == [] and (fmu_count, result_count) == (4, 3)
    version = cross_check._version()
    for ident in cross_check.MODELS:
        d = tree / "fmus" / "2.0" / "cs" / "linux64" / cross_check.TOOL / version / ident
        names = {p.name for p in d.iterdir()}
        assert {f"{ident}.fmu", f"{ident}_ref.csv", f"{ident}_in.csv", f"{ident}_ref.opt", "ReadMe.txt",
                "LICENSE.txt"} <= names, names
    d3 = tree / "fmus" / "3.0" / "cs" / "x86_64-linux" / cross_check.TOOL / version / "LegController3"
    assert (d3 / "LegController3.fmu").is_file() and (d3 / "LegController3_ref.csv").is_file()


def test_a_result_off_its_reference_is_a_problem(tree, tmp_path):
    import shutil
    copy = tmp_path / "repo"
    shutil.copytree(tree, copy)
    out = next(copy.glob("results/**/LegController/LegController_out.csv"))
    lines = out.read_text().splitlines()
    header = lines[0].split(",")
    phi = header.index('"phi"') if '"phi"' in header else header.index("phi")
    rows = [ln.split(",") for ln in lines[1:]]
    for r in rows[len(rows) // 2:]:
        r[phi] = repr(float(r[phi]) + 1.0)
    out.write_text("\n".join([lines[0], *(",".join(r) for r in rows)]) + "\n")
    problems = cross_check.validate(copy)[2]
    assert len(problems) == 1 and "LegController_out.csv" in problems[0], problems

"""The FMUs in the FMI Cross-Check layout (the Modelica Association's fmi-cross-check rules,
which fmpy.cross_check validates): `cosim build --cross-check DIR` writes

    DIR/fmus/2.0/cs/linux64/<tool>/<version>/<Model>/   <Model>.fmu, <Model>_ref.csv,
        <Model>_in.csv (where the model has inputs), <Model>_ref.opt, ReadMe.txt, LICENSE.txt
    DIR/fmus/3.0/cs/x86_64-linux/<tool>/<version>/LegController3/   the FMI 3.0 controller, the same files
    DIR/results/2.0/cs/linux64/fmpy/<fmpy version>/<tool>/<version>/<Model>/   <Model>_out.csv, passed

for LegController, Coordination and QuadrupedPlant.  The reference is fmpy's simulate_fmu of
the FMU with the input file, each run in a fresh interpreter (an FMU loaded in the building
process would make `pythonfmu` there the FMU's bundled copy); fmpy's own result is its run as
an importer, validated against the reference by fmpy.cross_check's validation (validate()).
"""

import subprocess
import sys
from pathlib import Path

from . import fmus

TOOL = "quadruped-lc-cosim"
START, STOP, STEP = 0.0, 0.5, 1e-3      # [s] of every reference run (1 ms: the plant's comm_step)
MODELS = (fmus.MODEL_IDENTIFIER, fmus.COORDINATION_IDENTIFIER, fmus.PLANT_IDENTIFIER)

# the input file's rows: (t, {input name: value}), held until the next row (fmpy interpolates
# Real inputs linearly between rows: the rows come in pairs at the same time, steps then)
INPUTS = {
    fmus.MODEL_IDENTIFIER: [(0.0, {"f_n": 0.0}), (0.1, {"f_n": 0.0}), (0.1, {"f_n": 20.0}), (0.3, {"f_n": 20.0}),
                            (0.3, {"f_n": 0.0}), (STOP, {"f_n": 0.0})],
    fmus.COORDINATION_IDENTIFIER: [(0.0, {"LF.phi": 0.0, "RF.phi": 3.0}), (STOP, {"LF.phi": 6.0, "RF.phi": 3.0})],
    fmus.PLANT_IDENTIFIER: [(0.0, {"LF.tau[1]": 0.0}), (STOP, {"LF.tau[1]": 0.5})],
}

SIMULATE = """
import sys, numpy as np
from fmpy import simulate_fmu
from fmpy.util import read_csv, write_csv
fmu, inp, out, start, stop, step = sys.argv[1:7]
signals = read_csv(inp) if inp != "-" else None
result = simulate_fmu(fmu, start_time=float(start), stop_time=float(stop), output_interval=float(step),
                      step_size=float(step), input=signals, validate=False)
write_csv(out, result)
"""


def _version() -> str:
    import importlib.metadata
    return importlib.metadata.version(fmus.DISTRIBUTION)


def _readme(ident: str) -> str:
    return (f"{ident}: an FMU of {TOOL} (the leg controllers, coordination and PyBullet plant of a quadruped).\n"
            f"Reference: fmpy's simulate_fmu from {START} s to {STOP} s, communication step {STEP} s, with "
            f"{ident}_in.csv as input where present.\n"
            "The FMU's binary runs its Python model in a CPython 3.9+ of the host (docs/fmu-in-other-tools.md);"
            " QuadrupedPlant also needs pybullet and numpy.\n")


def _write_inputs(path: Path, rows) -> None:
    names = list(rows[0][1])
    lines = ['"time",' + ",".join(f'"{n}"' for n in names)]
    lines += [",".join(repr(float(x)) for x in (t, *(v[n] for n in names))) for t, v in rows]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def simulate(fmu: Path, inputs, out: Path) -> Path:
    """fmpy's simulate_fmu of `fmu` (with the input file `inputs`, or None) into the CSV `out`,
    in a fresh interpreter."""
    proc = subprocess.run([sys.executable, "-c", SIMULATE, str(fmu), str(inputs) if inputs else "-", str(out),
                           repr(START), repr(STOP), repr(STEP)], capture_output=True, text=True, timeout=600)
    if proc.returncode != 0:
        raise RuntimeError(f"simulating {fmu.name} with fmpy failed:\n{proc.stderr[-3000:]}")
    return out


def _model_dir(root: Path, fmi: str, platform: str, ident: str, version: str) -> Path:
    return root / "fmus" / fmi / "cs" / platform / TOOL / version / ident


def write_tree(root: Path) -> list:
    """Build every FMU and write the cross-check tree under root; the folders written."""
    import fmpy
    root, version = Path(root), _version()
    written = []
    for ident, fmi, platform in [*((m, "2.0", "linux64") for m in MODELS),
                                 (fmus.MODEL_IDENTIFIER3, "3.0", "x86_64-linux")]:
        d = _model_dir(root, fmi, platform, ident, version)
        d.mkdir(parents=True, exist_ok=True)
        fmu = fmus.build_fmu(ident, d)
        rows = INPUTS.get(ident if ident != fmus.MODEL_IDENTIFIER3 else fmus.MODEL_IDENTIFIER)
        inputs = d / f"{ident}_in.csv" if rows else None
        if rows and ident == fmus.MODEL_IDENTIFIER3:
            rows = [(t, {n.replace("[1]", ""): x for n, x in v.items()}) for t, v in rows]
        if rows:
            _write_inputs(inputs, rows)
        simulate(fmu, inputs, d / f"{ident}_ref.csv")
        (d / f"{ident}_ref.opt").write_text(f"StepSize,{STEP}\nStartTime,{START}\nStopTime,{STOP}\nRelTol,1e-6\n",
                                            encoding="utf-8")
        (d / "ReadMe.txt").write_text(_readme(ident), encoding="utf-8")
        (d / "LICENSE.txt").write_bytes(fmus.project_license())
        written.append(d)
        if fmi == "2.0":       # fmpy as an importer of it
            r = root / "results" / fmi / "cs" / platform / "fmpy" / fmpy.__version__ / TOOL / version / ident
            r.mkdir(parents=True, exist_ok=True)
            simulate(fmu, inputs, r / f"{ident}_out.csv")
            (r / "passed").write_text("", encoding="utf-8")
            written.append(r)
    return written


def validate(root: Path) -> list:
    """fmpy.cross_check's problems with the tree (the FMUs, their files and the results)."""
    from fmpy.cross_check.validate_vendor_repo import validate_repo
    return validate_repo(str(Path(root).resolve()))

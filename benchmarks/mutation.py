"""Mutation testing of the controller core, the force sensor and the plant's joint/force
mappings with mutmut (configured in pyproject.toml, [tool.mutmut]).

    nice -n 10 python benchmarks/mutation.py --json mutation.json [--keep DIR] [PATTERN ...]

The tree (git's tracked and untracked, not ignored, files) is copied to a temporary
directory and mutmut runs there, so the working tree is never mutated.  Mutants run with
HYPOTHESIS_PROFILE=mutation (more property cases, derandomized) and lc_core taken from
mutmut's mutants/ copy (placed at the top of the tree, see pyproject's [tool.mutmut]).  Survivors listed in benchmarks/mutation_equivalents.toml (with a
one-line reason each) count as equivalent; the score is killed / (killed + survived).
Writes {"killed", "survived", "equivalent", "score", "survivors", "timeout", ...}.
Not part of CI's test command (it takes minutes).
"""

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EQUIVALENTS = ROOT / "benchmarks" / "mutation_equivalents.toml"
# What is mutated (mutmut's mutant names: module.x_function__mutmut_N): all of lc_core and
# the sensor, and of the plant only its joint/force mappings.
PATTERNS = ["lc_core.*", "cosim.sensor.*", "cosim.plant.x_controller_to_joint*",
            "cosim.plant.x_joint_to_controller*", "cosim.plant.x_torque_to_joint*"]
KILLED = {"killed", "timeout"}          # a mutant that hangs the tests is caught by them
SURVIVED = {"survived"}
# "no tests": no selected test calls the function; for module-level code (the Param table)
# that is mutmut's blind spot (it switches mutants inside test calls only).  Reported
# apart, with "not checked" (a run cut short), outside the score.


def copy_tree(dest):
    files = subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], cwd=ROOT, check=True,
                           capture_output=True, text=True).stdout.split("\n")
    for f in files:
        src = ROOT / f
        if f and src.is_file() and not f.startswith(("studies/", "docs/", "runs/")):
            (dest / f).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / f)
    shutil.copytree(dest / "fmu_src" / "lc_core", dest / "lc_core", dirs_exist_ok=True)   # see [tool.mutmut]


def load_equivalents():
    if not EQUIVALENTS.exists():
        return {}
    data = tomllib.loads(EQUIVALENTS.read_text())
    return {e["mutant"]: e["reason"] for e in data.get("equivalent", [])}


def results(tree):
    """{mutant name: status} from `mutmut results --all true`."""
    out = subprocess.run([sys.executable, "-m", "mutmut", "results", "--all", "true"], cwd=tree,
                         capture_output=True, text=True).stdout
    status = {}
    for line in out.splitlines():
        name, sep, st = line.strip().rpartition(": ")
        if sep and name:
            status[name] = st.strip()
    return status


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", required=True, type=Path, help="where to write the counts")
    ap.add_argument("--keep", type=Path, help="run in this directory and keep it (default: a temporary one)")
    ap.add_argument("patterns", nargs="*", help=f"mutant name patterns (default: {' '.join(PATTERNS)})")
    args = ap.parse_args(argv)

    tree = args.keep or Path(tempfile.mkdtemp(prefix="lc_mutation_"))
    tree.mkdir(parents=True, exist_ok=True)
    copy_tree(tree)
    env = dict(os.environ, HYPOTHESIS_PROFILE="mutation",
               PYTHONPATH=str(tree / "mutants"))
    t0 = time.time()
    run = subprocess.run([sys.executable, "-m", "mutmut", "run", *(args.patterns or PATTERNS)], cwd=tree,
                         env=env, capture_output=True, text=True)
    wall = time.time() - t0
    status = results(tree)
    equivalents = load_equivalents()
    killed = sorted(n for n, s in status.items() if s in KILLED)
    survivors = sorted(n for n, s in status.items() if s in SURVIVED and n not in equivalents)
    equivalent = sorted(n for n, s in status.items() if s in SURVIVED and n in equivalents)
    other = {n: s for n, s in status.items() if s not in KILLED | SURVIVED}
    n_k, n_s = len(killed), len(survivors)
    out = {"killed": n_k, "survived": n_s, "equivalent": len(equivalent),
           "score": n_k / (n_k + n_s) if n_k + n_s else None,
           "survivors": survivors, "equivalents": {n: equivalents[n] for n in equivalent},
           "no_tests": sorted(n for n, s in other.items() if s == "no tests"),
           "other": {n: s for n, s in other.items() if s != "no tests"}, "stale_equivalents": sorted(set(equivalents) - set(equivalent)),
           "wall_time_s": round(wall, 1), "mutmut_returncode": run.returncode, "patterns": args.patterns or PATTERNS}
    args.json.write_text(json.dumps(out, indent=1) + "\n")
    print(f"killed {n_k}, survived {n_s}, equivalent {len(equivalent)}, score {out['score']}, "
          f"{wall:.0f} s ({args.json})")
    if run.returncode:
        print(run.stdout[-3000:], run.stderr[-3000:], file=sys.stderr)
    if not args.keep:
        shutil.rmtree(tree, ignore_errors=True)
    return 0 if run.returncode == 0 else 1


if __name__ == "__main__":
    sys.exit(main())

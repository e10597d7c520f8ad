"""Mutation testing of the controller core, the force sensor, the plant's joint/force
mappings, the FMU adapters' set/get, doStep and state code, and the figures the studies
publish (the gait analysis, the statics, the objectives) with mutmut (configured in
pyproject.toml, [tool.mutmut]).

    nice -n 10 python benchmarks/mutation.py --json mutation.json [--keep DIR] [--max-children 2]
                                             [--module lc_core.params ...] [PATTERN ...]

The tree (git's tracked and untracked, not ignored, files) is copied to a temporary
directory and mutmut runs there, so the working tree is never mutated (in the copy the
decorated methods of fmu_base.py are written with their decorators applied after the def,
which Python defines as the same, see undecorate(): mutmut leaves decorated functions
unmutated).  Each mutant runs
the selected tests (pyproject's [tool.mutmut]: the core, parameter, property, coordination
and plant tests, the analysis, statics and objectives tests with their known answers, and
tests/test_fmu_adapter_*.py and test_adapters_inprocess.py, which run the adapters
in-process; no walk, no built FMU) that call its function, fastest first, up to the first
failure, with HYPOTHESIS_PROFILE=mutation (a fifth of the property cases, derandomized) and
lc_core taken from mutmut's mutants/ copy (placed at the top of the tree).  Survivors listed
in benchmarks/mutation_equivalents.toml (with a one-line reason each) count as equivalent,
and are not run again while their mutant is the same mutation; the score is
killed / (killed + survived).
Writes {"killed", "survived", "equivalent", "score", "modules": {module: its counts and score},
"survivors", "problems", ...}, counted over the mutants the patterns select.  Exits 2 when
mutmut is not installed (nothing run), 1 when mutmut failed, a pattern selected no mutant or
no mutant ran (the JSON says which, "problems"), 0 otherwise.  Not part of CI's test command
(it takes minutes).

In chunks: `--module M` runs M's mutants only (pattern M.*); with one --keep DIR for all the
chunks, mutmut keeps each chunk's results there, and a last call without --module counts
them all (running only what is left); wall_time_total_s sums the calls made in DIR.
"""

import argparse
import ast
import difflib
import fnmatch
import functools
import importlib.util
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
# Of the FMU adapters (run in-process by tests/test_fmu_adapter_*.py) their set/get, doStep,
# initialization, never-raise and FMU state code: all but EXCLUDE.
# The figures the studies publish: all of the gait analysis, the statics and the objectives
# (cosim/analysis/gait.py, statics.py, objectives.py; the tests' known answers, issue 26).  Of the
# coordination and plant adapters their set/get, doStep and state code, of the plant's its
# input/output mappings (tests/test_adapters_inprocess.py).
PATTERNS = ["lc_core.*", "cosim.plant.sensor.*", "cosim.plant.urdf.x_controller_to_joint*",
            "cosim.plant.urdf.x_joint_to_controller*", "cosim.plant.urdf.x_torque_to_joint*",
            "fmu_src.fmu_base.*", "fmu_src.LegController.leg_controller_fmu.*",
            "cosim.analysis.gait.*", "cosim.analysis.statics.*", "cosim.analysis.objectives.*",
            "fmu_src.Coordination.coordination_fmu.*",
            "fmu_src.QuadrupedPlant.quadruped_plant_fmu.xǁQuadrupedPlantǁ_output_values*",
            "fmu_src.QuadrupedPlant.quadruped_plant_fmu.xǁQuadrupedPlantǁgetter*",
            "fmu_src.QuadrupedPlant.quadruped_plant_fmu.xǁQuadrupedPlantǁfast_getters*",
            "fmu_src.QuadrupedPlant.quadruped_plant_fmu.xǁQuadrupedPlantǁfast_reader*",
            "fmu_src.QuadrupedPlant.quadruped_plant_fmu.xǁQuadrupedPlantǁstep__mutmut_*"]
# Not: the modelDescription writers (checked on the built FMU, by fmpy's validation and
# tests/test_fmu_file.py), the loader's runtime record (tests/test_compliance_build.py), and the
# lookup of the copy of fmu_base.py bundled in a built FMU (there is none in the sources).
EXCLUDE = ["fmu_src.*ǁto_xml__mutmut_*", "fmu_src.*ǁoutput_dependencies__mutmut_*",
           "fmu_src.*ǁinitial_dependencies__mutmut_*",
           "fmu_src.LegController.leg_controller_fmu.x_initial_dependencies__mutmut_*",
           "fmu_src.fmu_base.x__xml_value__mutmut_*",
           "fmu_src.LegController.leg_controller_fmu.x__load_base__mutmut_*",
           # the coordination's declared dependencies: checked by perturbation on the built FMU
           # (tests/test_coordination_fmu.py); the statics' command-line printing (tests/test_statics.py)
           "fmu_src.Coordination.coordination_fmu.x__load_base__mutmut_*",
           "fmu_src.Coordination.coordination_fmu.x_feedthrough__mutmut_*",
           "fmu_src.Coordination.coordination_fmu.x_parameter_dependencies__mutmut_*",
           "cosim.analysis.statics.x_cmd_statics__mutmut_*",
           "cosim.analysis.statics.x_add_parser__mutmut_*"]
UNDECORATE = ["fmu_src/fmu_base.py"]       # see undecorate()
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
    for f in UNDECORATE:
        (dest / f).write_text(undecorate((dest / f).read_text()))


def undecorate(src):
    """The source with each decorated method's decorators applied after it instead
    (`@d1 @d2 def f` becomes `def f` ... `f = d1(d2(f))`, which Python defines as the same):
    mutmut leaves a decorated function (other than a bare @classmethod) unmutated, and the FMU
    entry points of fmu_base.py are all decorated (never_raises, guarded_inline)."""
    lines = src.splitlines(keepends=True)
    edits = []
    methods = [f for c in ast.walk(ast.parse(src)) if isinstance(c, ast.ClassDef) for f in c.body
               if isinstance(f, ast.FunctionDef) and f.decorator_list]
    for f in methods:
        decs = [ast.get_source_segment(src, d) for d in f.decorator_list]
        if decs in (["classmethod"], ["staticmethod"]):
            continue
        applied = f.name
        for d in reversed(decs):
            applied = f"{d}({applied})"
        # (the line of the first '@', the def line, the last line, the assignment after it)
        edits.append((f.decorator_list[0].lineno - 1, f.lineno - 1, f.end_lineno,
                      " " * f.col_offset + f"{f.name} = {applied}\n"))
    for first, def_line, end, assign in sorted(edits, reverse=True):
        lines[end:end] = [assign]
        del lines[first:def_line]
    return "".join(lines)


def load_equivalents():
    """{mutant name: entry}; an entry has its reason and the mutated line(s) ("mutated")."""
    if not EQUIVALENTS.exists():
        return {}
    data = tomllib.loads(EQUIVALENTS.read_text())
    return {e["mutant"]: e for e in data.get("equivalent", [])}


@functools.cache
def _function_sources(path):
    """{function name: source} of the functions (and methods) in a Python file."""
    if not path.exists():
        return {}
    src = path.read_text()
    lines = src.splitlines()
    return {n.name: "\n".join(lines[n.lineno - 1:n.end_lineno]) for n in ast.walk(ast.parse(src))
            if isinstance(n, ast.FunctionDef)}


def mutated_lines(tree, name):
    """The lines mutant `name` changes, as they read in the mutant (stripped, joined by ' | '),
    from mutmut's mutants/ copy: the mutant's function against its __mutmut_orig."""
    module, _, func = name.rpartition(".")
    defs = _function_sources(tree / "mutants" / (module.replace(".", "/") + ".py"))
    orig = defs.get(func.rsplit("__mutmut_", 1)[0] + "__mutmut_orig")
    mutant = defs.get(func)
    if orig is None or mutant is None:
        return None
    a, b = orig.splitlines()[1:], mutant.splitlines()[1:]        # past the def line (the name)
    return " | ".join(line[2:].strip() for line in difflib.ndiff(a, b) if line.startswith("+ "))


def parse_results(text):
    """{mutant name: status} of `mutmut results --all true`'s output (lines "name: status")."""
    status = {}
    for line in text.splitlines():
        name, sep, st = line.strip().rpartition(": ")
        if sep and name:
            status[name] = st.strip()
    return status


def results(tree):
    """{mutant name: status} from `mutmut results --all true`."""
    return parse_results(subprocess.run([sys.executable, "-m", "mutmut", "results", "--all", "true"], cwd=tree,
                                        capture_output=True, text=True).stdout)


def selected(status, patterns):
    return {n: s for n, s in status.items() if any(fnmatch.fnmatchcase(n, p) for p in patterns)
            and not any(fnmatch.fnmatchcase(n, p) for p in EXCLUDE)}


def module_of(name):
    """The module of a mutant name (module.x_function__mutmut_N, module.xǁClassǁmethod__mutmut_N)."""
    return name.rpartition(".")[0]


def _score(killed, survived):
    return killed / (killed + survived) if killed + survived else None


def count(status, patterns, equivalents):
    """The run's counts from {mutant name: status} (selected(), with the skipped equivalents
    as "survived"): overall and per module {"killed", "survived", "equivalent", "timeout",
    "no_tests", "other", "score"} (timeouts are among the killed, see KILLED), the survivors
    not listed as equivalent, and the problems that make the run fail (problems()).
    equivalents: {mutant name: entry} (load_equivalents)."""
    killed = sorted(n for n, s in status.items() if s in KILLED)
    survivors = sorted(n for n, s in status.items() if s in SURVIVED and n not in equivalents)
    equivalent = sorted(n for n, s in status.items() if s in SURVIVED and n in equivalents)
    other = {n: s for n, s in status.items() if s not in KILLED | SURVIVED}
    modules = {}
    for n, s in sorted(status.items()):
        m = modules.setdefault(module_of(n), dict.fromkeys(
            ("killed", "survived", "equivalent", "timeout", "no_tests", "other"), 0))
        key = ("killed" if s in KILLED else "no_tests" if s == "no tests" else "other" if s not in SURVIVED
               else "equivalent" if n in equivalents else "survived")
        m[key] += 1
        m["timeout"] += s == "timeout"
    for m in modules.values():
        m["score"] = _score(m["killed"], m["survived"])
    return {"killed": len(killed), "survived": len(survivors), "equivalent": len(equivalent),
            "score": _score(len(killed), len(survivors)), "modules": modules,
            "survivors": survivors, "equivalents": {n: equivalents[n]["reason"] for n in equivalent},
            "no_tests": sorted(n for n, s in other.items() if s == "no tests"),
            "other": {n: s for n, s in other.items() if s != "no tests"},
            "stale_equivalents": sorted(n for n in set(equivalents) - set(equivalent)
                                        if any(fnmatch.fnmatchcase(n, p) for p in patterns)),
            "problems": problems(status, patterns)}


def problems(status, patterns):
    """Why a run cannot be trusted: a pattern that selected no mutant (a module or function
    with no mutants, or a misspelt name), or no mutant run at all (every one "not checked",
    or none selected); [] when neither."""
    out = [f"pattern {p!r} selected no mutant: no such module or function in [tool.mutmut] "
           f"source_paths, or it has no mutants"
           for p in patterns if not any(fnmatch.fnmatchcase(n, p) for n in status)]
    if not any(s in KILLED | SURVIVED for s in status.values()):
        out.append(f"no mutant ran ({len(status)} selected, none killed or survived)")
    return out


def mutmut(tree, max_children, names, log_name="mutmut.log"):
    """`mutmut run` in tree on these mutant names/patterns (its progress in tree/log_name)."""
    env = dict(os.environ, HYPOTHESIS_PROFILE="mutation", PYTHONPATH=str(tree / "mutants"))
    with open(tree / log_name, "w") as log:
        return subprocess.run([sys.executable, "-m", "mutmut", "run", "--max-children", str(max_children), *names],
                              cwd=tree, env=env, stdout=log, stderr=subprocess.STDOUT)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", required=True, type=Path, help="where to write the counts")
    ap.add_argument("--keep", type=Path, help="run in this directory and keep it (default: a temporary one)")
    ap.add_argument("--max-children", type=int, default=2, help="mutants run at once (default 2)")
    ap.add_argument("--check-equivalents", action="store_true",
                    help="test the listed equivalents too (by default skipped while their mutation is unchanged)")
    ap.add_argument("--module", action="append", default=[],
                    help="run this module's mutants only (lc_core.params, cosim.plant.sensor, ...); repeatable")
    ap.add_argument("patterns", nargs="*", help=f"mutant name patterns (default: {' '.join(PATTERNS)})")
    args = ap.parse_args(argv)
    patterns = args.patterns + [f"{m}.*" for m in args.module] or PATTERNS
    if importlib.util.find_spec("mutmut") is None:
        print(f"mutation.py: mutmut is not installed in {sys.executable}'s environment: "
              f"pip install -e '.[mutation]' (nothing was run, {args.json} not written)", file=sys.stderr)
        return 2
    os.nice(10)         # the machine is shared: below everyone else, children included

    tree = args.keep or Path(tempfile.mkdtemp(prefix="lc_mutation_"))
    tree.mkdir(parents=True, exist_ok=True)
    copy_tree(tree)
    equivalents = load_equivalents()
    t0 = time.time()
    skipped = {}
    if args.check_equivalents or not equivalents:
        run = mutmut(tree, args.max_children, patterns)
    else:
        # mutants and test stats first (mutmut then stops: the pattern matches no mutant), then
        # every selected mutant not yet checked, except the listed equivalents that are still the
        # same mutation
        mutmut(tree, args.max_children, ["no-such-mutant"], log_name="mutmut-generate.log")
        status = selected(results(tree), patterns)
        skipped = {n: e for n, e in equivalents.items()
                   if status.get(n) == "not checked" and mutated_lines(tree, n) == e.get("mutated")}
        todo = [n for n, s in status.items() if s == "not checked" and n not in skipped]
        run = mutmut(tree, args.max_children, todo) if todo else subprocess.CompletedProcess([], 0)
    wall = time.time() - t0
    walls = tree / "mutation_walls.json"
    history = (json.loads(walls.read_text()) if walls.exists() else []) + [
        {"patterns": patterns, "wall_time_s": round(wall, 1), "load_avg_1min": round(os.getloadavg()[0], 2)}]
    walls.write_text(json.dumps(history, indent=1) + "\n")
    status = selected(results(tree), patterns)
    status.update((n, "survived") for n in skipped if status.get(n) == "not checked")
    out = count(status, patterns, equivalents)
    out.update(equivalents_not_rerun=sorted(skipped), wall_time_s=round(wall, 1),
               wall_time_total_s=round(sum(h["wall_time_s"] for h in history), 1), runs=history,
               cpus=os.cpu_count(), max_children=args.max_children, mutmut_returncode=run.returncode,
               patterns=patterns)
    args.json.write_text(json.dumps(out, indent=1) + "\n")
    print(f"killed {out['killed']}, survived {out['survived']}, equivalent {out['equivalent']}, "
          f"score {out['score']}, {wall:.0f} s ({args.json})")
    for m, c in out["modules"].items():
        print(f"  {m}: killed {c['killed']} (timeout {c['timeout']}), survived {c['survived']}, "
              f"equivalent {c['equivalent']}, no tests {c['no_tests']}, score {c['score']}")
    if run.returncode:
        print((tree / "mutmut.log").read_text()[-3000:], file=sys.stderr)
    for p in out["problems"]:
        print(f"mutation.py: {p}", file=sys.stderr)
    if not args.keep:
        shutil.rmtree(tree, ignore_errors=True)
    return 0 if run.returncode == 0 and not out["problems"] else 1


if __name__ == "__main__":
    sys.exit(main())

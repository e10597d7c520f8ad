#!/usr/bin/env python3
"""The published figures: measured (or read from the measurements' files) into one file,
docs/figures.json, and the README's and the docs' tables written from that file.

    python benchmarks/figures.py [--only PART ...] [--from-json PART=FILE ...]   # measure, write the file
    python benchmarks/figures.py --render        # write the tables of README.md and docs/ from the file
    python benchmarks/figures.py --check         # exit 1 naming each table that differs and each stale figure

The parts (PARTS), each with the command that measures it and the sources its figures
depend on:
- walk: the default walk's summary, `cosim walk --duration 60`;
- start_sets: the default walk from each of the five start sets, 60 s each;
- drift: the offsets' drift of a 600 s walk;
- speed: `benchmarks/run.py --json FILE` (full run), or read from such a file;
- mutation: read from the file `benchmarks/mutation.py --json FILE` wrote (never run here:
  it takes many minutes);
- robustness: read from the robustness study's files (studies/robustness/), which record
  the commit they measured in their provenance.
A part that is not run keeps its figures from the existing file.  Every figure records its
part's command, the commit it measured (git rev-parse HEAD), whether the sources it depends
on had uncommitted changes, and the machine.  A figure is stale when its commit is not an
ancestor of HEAD or a source it depends on changed since (stale()); tests/test_figures.py
checks both, and that the tables in the docs are the ones render() writes.
"""

import argparse
import json
import os
import platform
import re
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FIGURES = ROOT / "docs" / "figures.json"
ROBUSTNESS = Path("studies/robustness/robustness.json")
TARGETS = Path("studies/robustness/targets/targets.json")
LEGS = ("LF", "RF", "LH", "RH")
FORE, HIND = ("LF", "RF"), ("LH", "RH")

WALK_SOURCES = ("cosim/", "fmu_src/", "urdf/")


@dataclass(frozen=True)
class Part:
    """What measures a part's figures and which sources (git pathspecs) they depend on."""
    command: str
    depends_on: tuple[str, ...]


PARTS = {
    "walk": Part("python -m cosim walk --duration 60", WALK_SOURCES),
    "start_sets": Part("python -m cosim walk --duration 60 --set start.LF=... (each of "
                       "cosim.scenario.sections.START_SETS)", WALK_SOURCES),
    "drift": Part("python -m cosim walk --duration 600", WALK_SOURCES),
    "speed": Part("python benchmarks/run.py --json FILE",
                  ("fmu_src/", "cosim/masters/", "cosim/plant/", "cosim/scenario/", "cosim/adaptation/", "urdf/",
                   "benchmarks/run.py", "benchmarks/bench_*.py")),
    "mutation": Part("nice -n 10 python benchmarks/mutation.py --json FILE",
                     ("fmu_src/", "cosim/plant/", "cosim/analysis/", "tests/", "benchmarks/mutation.py",
                      "benchmarks/mutation_equivalents.toml", "pyproject.toml")),
    "robustness": Part("python -m cosim robustness [--targets] --scenario diagonal-sequence-walk --scenario "
                       "studies/robustness/without-inhibition.toml --scenario lateral-sequence-walk --baseline "
                       "--out studies/robustness[/targets] (studies/robustness/README.md)",
                       WALK_SOURCES + ("studies/robustness/without-inhibition.toml",)),
}


class FiguresError(Exception):
    """A part that cannot be measured or read, or a figures file that cannot be used."""


# ------------------------------------------------------------------ provenance
def git(*args: str, root: Path = ROOT, check: bool = True) -> str:
    proc = subprocess.run(["git", *args], cwd=root, capture_output=True, text=True)
    if check and proc.returncode:
        raise FiguresError(f"git {' '.join(args)}: {proc.stderr.strip()}")
    return proc.stdout.strip()


def dirty_sources(depends_on: tuple[str, ...] | list[str], root: Path = ROOT) -> list[str]:
    """The files under depends_on that differ from HEAD (changed, staged or untracked)."""
    out = git("status", "--porcelain", "--", *depends_on, root=root)
    return sorted(line[3:] for line in out.splitlines() if line.strip())


def machine() -> dict:
    """The CPU, the Python and the load, as the benchmark reports them."""
    info = {"python": platform.python_version(), "platform": platform.platform(), "cpus": os.cpu_count()}
    try:
        info["cpu"] = next(line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
                           if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    info["loadavg"] = [round(x, 2) for x in os.getloadavg()]
    return info


def provenance(part: str, commit: str | None = None, dirty: list[str] | None = None,
               machine_info: dict | None = None, command: str | None = None) -> dict:
    """What every figure of a part records: the command, the commit measured, the sources
    that had uncommitted changes then, the machine, the sources it depends on."""
    p = PARTS[part]
    return {"part": part, "command": command or p.command,
            "commit": commit or git("rev-parse", "HEAD"),
            "dirty_sources": dirty_sources(p.depends_on) if dirty is None else dirty,
            "machine": machine_info or machine(), "measured_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            "depends_on": list(p.depends_on)}


def stale(figure: dict, root: Path = ROOT) -> list[str]:
    """Why a figure of the file no longer describes the tree at root ([] when it does): its
    commit is not an ancestor of HEAD, its sources had uncommitted changes when measured, or
    a source it depends on changed since its commit (committed or not)."""
    commit, deps = figure["commit"], figure["depends_on"]
    if subprocess.run(["git", "merge-base", "--is-ancestor", commit, "HEAD"], cwd=root,
                      capture_output=True).returncode:
        return [f"its commit {commit[:12]} is not an ancestor of HEAD"]
    why = []
    if figure.get("dirty_sources"):
        why.append(f"measured with uncommitted changes to {', '.join(figure['dirty_sources'][:5])}")
    changed = sorted(set(git("diff", "--name-only", commit, "--", *deps, root=root).splitlines())
                     | set(git("ls-files", "-o", "--exclude-standard", "--", *deps, root=root).splitlines()))
    if changed:
        more = f" and {len(changed) - 5} more" if len(changed) > 5 else ""
        why.append(f"changed since {commit[:12]}: {', '.join(changed[:5])}{more}")
    return why


# ------------------------------------------------------------------ measuring
def run_walk(duration: float, out: Path, sets: list[str] = ()) -> dict:
    """`cosim walk` in a subprocess (as a user runs it); its summary.json."""
    cmd = [sys.executable, "-m", "cosim", "walk", "--duration", f"{duration:g}", "--quiet", "--out", str(out)]
    for s in sets:
        cmd += ["--set", s]
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    if proc.returncode not in (0, 1, 4):          # a fall (1) or a stall (4) is a figure too
        raise FiguresError(f"{' '.join(cmd[1:])} exited {proc.returncode}: {proc.stderr[-2000:]}")
    return json.loads((out / "summary.json").read_text())


def mean(summary: dict, legs: tuple[str, ...], key: str, sub: str | None = None) -> float:
    vals = [summary["legs"][leg][key] if sub is None else summary["legs"][leg][key][sub] for leg in legs]
    return statistics.fmean(vals)


def walk_figures(s: dict) -> dict:
    """The headline figures of the default walk's summary."""
    return {
        "pattern": s["gait"], "locked": s["locked"],
        "phase_coherence_min": min(s["legs"][leg]["phase_coherence"] for leg in LEGS),
        "liftoffs_by_unloading": s["liftoffs_by_unloading"],
        "mean_speed_mps": s["mean_speed_mps"], "nominal_speed_mps": s["nominal_speed_mps"],
        "heading_change_deg": s["heading_change_deg"], "duration_s": s["duration_s"],
        "duty_fore": mean(s, FORE, "duty_factor"), "duty_hind": mean(s, HIND, "duty_factor"),
        "stroke_fore": mean(s, FORE, "stroke_fraction"), "stroke_hind": mean(s, HIND, "stroke_fraction"),
        "statics_fore": mean(s, FORE, "statics", "stance_fraction"),
        "stroke_by_leg": {leg: s["legs"][leg]["stroke_fraction"] for leg in LEGS},
        "statics_by_leg": {leg: s["legs"][leg]["statics"]["stance_fraction"] for leg in LEGS},
        "verdict": s["verdict"],
    }


def measure_walk(work: Path) -> dict:
    return walk_figures(run_walk(60.0, work / "walk"))


def measure_start_sets(work: Path) -> dict:
    """The default walk from each start set: its pattern, whether locked, its coherences;
    how many end locked in the pattern of the first set's walk (the default start)."""
    from cosim.scenario.sections import START_SETS
    walks = []
    for k, starts in enumerate(START_SETS):
        s = run_walk(60.0, work / f"start-{k}", [f"start.{leg}={starts[leg]!r}" for leg in LEGS])
        walks.append({"start": dict(starts), "pattern": s["gait"], "locked": s["locked"],
                      "phase_coherence_min": min(s["legs"][leg]["phase_coherence"] for leg in LEGS)})
    same = sum(w["locked"] and w["pattern"] == walks[0]["pattern"] for w in walks)
    return {"same_pattern": same, "start_sets": len(walks), "walks": walks}


def measure_drift(work: Path) -> dict:
    s = run_walk(600.0, work / "walk-600")
    return {"offset_drift_cycle": s["offset_drift"], "pattern": s["gait"], "locked": s["locked"],
            "fell": s["fell"], "phase_coherence_min": min(s["legs"][leg]["phase_coherence"] for leg in LEGS)}


SPEED_KEYS = ("fmu_over_direct", "fmu_over_physics", "physics_floor_over_bare_step", "realtime_factor_fmu",
              "realtime_factor_fmu_total", "realtime_factor_direct", "realtime_factor_physics",
              "realtime_factor_bare_step", "realtime_factor_fmpy_ssp", "realtime_factor_fmpy_ssp_gauss_seidel",
              "realtime_factor_libcosim", "core_us_per_step", "fmu_micro_bank_us", "fmu_micro_us",
              "fmu_micro_c_host_us", "peak_rss_mb_60s", "fmu_over_direct_cpu", "fmu_over_physics_cpu")


def speed_figures(r: dict) -> dict:
    """The figures of a full `benchmarks/run.py --json` file."""
    if r.get("mode") != "full":
        raise FiguresError(f"the benchmark file is of a {r.get('mode')!r} run: the figures are of the full run "
                           "(python benchmarks/run.py --json FILE, without --quick)")
    out = {k: r[k] for k in SPEED_KEYS if k in r}
    out["fmu_us_per_step"] = r["variants"]["fmu"]["us_per_step"]
    out["direct_us_per_step"] = r["variants"]["direct"]["us_per_step"]
    out["cpu_over_wall_fmu"] = r["variants"]["fmu"]["cpu_over_wall"]
    sc = r.get("scaling") or {}
    for k in ("longest_over_shortest", "longest_over_shortest_cpu"):
        if k in sc:
            out[f"scaling_{k}"] = sc[k]
    out["targets"] = {k: v["met"] for k, v in r.get("targets", {}).items()}
    out["run"] = {"duration_s": r["walk"]["duration_s"], "reps": r["walk"]["reps"],
                  "benchmark_wall_s": r.get("benchmark_wall_s"),
                  "loadavg": [r["machine"].get("loadavg_start"), r["machine"].get("loadavg_end")]}
    return out


def measure_speed(work: Path) -> tuple[dict, dict]:
    f = work / "bench.json"
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "run.py"), "--json", str(f)], cwd=ROOT)
    if proc.returncode:
        raise FiguresError(f"benchmarks/run.py exited {proc.returncode}")
    r = json.loads(f.read_text())
    return speed_figures(r), r["machine"]


MUTATION_GROUPS = (   # the rows of the mutation table: (label, modules)
    ("`cosim.analysis.gait`", ("cosim.analysis.gait",)),
    ("`cosim.analysis.statics`", ("cosim.analysis.statics",)),
    ("`cosim.analysis.objectives`", ("cosim.analysis.objectives",)),
    ("`cosim.plant.sensor`, `cosim.plant.urdf` (mappings)", ("cosim.plant.sensor", "cosim.plant.urdf")),
    ("`lc_core` (controller, coordination, kinematics, oscillator, params, trajectory)", ("lc_core.",)),
    ("`fmu_src.fmu_base`", ("fmu_src.fmu_base",)),
    ("the LegController, Coordination and QuadrupedPlant adapters",
     ("fmu_src.LegController.", "fmu_src.Coordination.", "fmu_src.QuadrupedPlant.")),
)


def mutation_figures(r: dict) -> dict:
    """The counts of a `benchmarks/mutation.py --json` file over its whole scope."""
    from mutation import PATTERNS  # benchmarks/ is on sys.path (this file's folder)
    if sorted(r.get("patterns", [])) != sorted(PATTERNS):
        raise FiguresError("the mutation file is of a run over some patterns only: the figures are of the whole "
                           "scope (benchmarks/mutation.py --json FILE, no patterns, no --module)")
    groups = []
    for label, prefixes in MUTATION_GROUPS:
        mods = [m for p in prefixes for m in sorted(r["modules"]) if m == p or (p.endswith(".") and m.startswith(p))]
        groups.append({"label": label, "modules": mods,
                       "killed": [r["modules"][m]["killed"] for m in mods],
                       "equivalent": [r["modules"][m]["equivalent"] for m in mods],
                       "survived": sum(r["modules"][m]["survived"] for m in mods)})
    return {"killed": r["killed"], "survived": r["survived"], "equivalent": r["equivalent"], "score": r["score"],
            "wall_time_s": r.get("wall_time_total_s", r.get("wall_time_s")),
            "stale_equivalents": len(r.get("stale_equivalents", [])), "no_tests": len(r.get("no_tests", [])),
            "survivors": r.get("survivors", []), "groups": groups}


def robustness_figures() -> tuple[dict, dict, dict]:
    """The margins and the targets' counts of the committed robustness study; its provenance."""
    m = json.loads((ROOT / ROBUSTNESS).read_text())
    t = json.loads((ROOT / TARGETS).read_text())
    if m["provenance"]["commit"] != t["provenance"]["commit"]:
        raise FiguresError(f"{ROBUSTNESS} and {TARGETS} measured different commits "
                           f"({m['provenance']['commit'][:12]}, {t['provenance']['commit'][:12]}): run both again")
    walks = {}
    for w in t["targets"]:
        if w["target"]:
            walks.setdefault(w["label"], {}).setdefault(w["target"], []).append(
                {k: w[k] for k in ("passed", "pattern", "locked_after", "cycles_to_relock", "speed_ratio",
                                   "heading_deg_per_60s", "phase")})
    figs = {"margins": m["margins"], "targets_met": t["met"], "target_walks": walks}
    return figs, m["provenance"], t["provenance"]


def figure_entries(part: str, values: dict, prov: dict) -> dict:
    return {f"{part}.{k}": {"value": v, **prov} for k, v in values.items()}


def measure(only: list[str], from_json: dict[str, Path], out: Path) -> dict:
    """Measure (or read) the parts `only` (every part when empty), keep the others' figures
    from the existing file, write the file."""
    old = json.loads(out.read_text()) if out.exists() else {"figures": {}}
    figures = dict(old["figures"])
    todo = only or [p for p in PARTS if p != "mutation" or "mutation" in from_json]
    for p in todo:
        if p not in PARTS:
            raise FiguresError(f"--only {p}: no such part (parts: {', '.join(PARTS)})")
        if p == "mutation" and "mutation" not in from_json:
            raise FiguresError("mutation: give its file, --from-json mutation=FILE "
                               f"(made by `{PARTS['mutation'].command}`)")
    with tempfile.TemporaryDirectory(prefix="lc_figures_") as tmp:
        work = Path(tmp)
        for p in todo:
            print(f"figures: {p} ...", file=sys.stderr, flush=True)
            t0 = time.perf_counter()
            if p == "robustness":
                values, mprov, _ = robustness_figures()
                prov = provenance(p, commit=mprov["commit"], dirty=["(the study's tree)"] if mprov["dirty"] else [],
                                  machine_info={"python": mprov.get("python"), "recorded": "not by the study"})
                prov["measured_utc"] = None           # the study's files record no time
                prov["read_utc"] = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
            elif p in ("speed", "mutation") and p in from_json:
                r = json.loads(Path(from_json[p]).read_text())
                values = speed_figures(r) if p == "speed" else mutation_figures(r)
                prov = provenance(p, commit=r.get("commit") or git("rev-parse", "HEAD"),
                                  machine_info=r.get("machine") or machine())
            elif p == "speed":
                values, mach = measure_speed(work)
                prov = provenance(p, machine_info=mach)
            else:
                values = {"walk": measure_walk, "start_sets": measure_start_sets, "drift": measure_drift}[p](work)
                prov = provenance(p)
            prov["wall_s"] = round(time.perf_counter() - t0, 1)
            figures = {k: v for k, v in figures.items() if v["part"] != p}
            figures.update(figure_entries(p, values, prov))
    data = {"about": "Written by benchmarks/figures.py; the tables of README.md and docs/ are rendered from it "
                     "(python benchmarks/figures.py --render).", "figures": dict(sorted(figures.items()))}
    out.write_text(json.dumps(data, indent=1) + "\n")
    return data


# ------------------------------------------------------------------ rendering
class Missing:
    """A figure the file does not hold: rendered as such, naming the command that measures it."""

    def __init__(self, fid: str):
        self.fid = fid

    def __format__(self, spec: str) -> str:
        return f"unmeasured (`benchmarks/figures.py --only {self.fid.split('.')[0]}`)"

    def __getitem__(self, key):
        return self

    def __bool__(self) -> bool:
        return False


_SHOWN: set[str] = set()     # the figures a rendering used (value, have), for its stale note


def value(figs: dict, fid: str):
    _SHOWN.add(fid)
    return figs[fid]["value"] if fid in figs else Missing(fid)


def have(figs: dict, *fids: str) -> bool:
    _SHOWN.update(fids)
    return all(f in figs for f in fids)


def in_clone(figs: dict, root: Path = ROOT) -> bool:
    """Whether every figure's commit is in this clone (a shallow clone may lack them)."""
    return all(subprocess.run(["git", "cat-file", "-e", f"{f['commit']}^{{commit}}"], cwd=root,
                              capture_output=True).returncode == 0 for f in figs.values())


def stale_note(fids: set[str], figs: dict, root: Path = ROOT) -> list[str]:
    """The line a block ends with when some of its figures are stale: which, and the command
    that measures each part again (a stale figure is shown, never passed off as current)."""
    old = sorted(fid for fid in fids if fid in figs and stale(figs[fid], root))
    if not old:
        return []
    parts = sorted({fid.split(".")[0] for fid in old})
    listed = ", ".join(old) if len(old) <= 3 else f"{len(old)} figures"
    return ["", f"*Stale (sources changed since measured): {listed}; `python benchmarks/figures.py --only PART` "
                f"for {', '.join(parts)}.*"]


def pct(x: float) -> str:
    return f"{x * 100:.0f} %"


def sig(x: float, n: int = 3) -> str:
    return f"{x:.{n}g}"


def headline(figs: dict) -> list[tuple[str, str, tuple[str, ...]]]:
    """The README's headline table: (what, figure, the figures it shows)."""
    v = lambda fid: value(figs, fid)  # noqa: E731
    rows = [("pattern", f"{v('walk.pattern')}", ("walk.pattern",))]
    if have(figs, "walk.phase_coherence_min"):
        rows.append(("phase coherence", f"{v('walk.phase_coherence_min'):.2f}, every leg",
                     ("walk.phase_coherence_min",)))
    unloading = v("walk.liftoffs_by_unloading")
    rows.append(("lift-offs by unloading",
                 pct(unloading) if have(figs, "walk.liftoffs_by_unloading") else f"{unloading}",
                 ("walk.liftoffs_by_unloading",)))
    rows.append(("same pattern from start sets",
                 f"{v('start_sets.same_pattern')} of {v('start_sets.start_sets')}"
                 if have(figs, "start_sets.same_pattern") else f"{v('start_sets.same_pattern')}",
                 ("start_sets.same_pattern", "start_sets.start_sets")))
    rows.append(("offset drift over 600 s", f"{v('drift.offset_drift_cycle'):.1g} cycle"
                 if have(figs, "drift.offset_drift_cycle") else f"{v('drift.offset_drift_cycle')}",
                 ("drift.offset_drift_cycle",)))
    if have(figs, "walk.mean_speed_mps", "walk.nominal_speed_mps"):
        s, n = v("walk.mean_speed_mps"), v("walk.nominal_speed_mps")
        rows.append(("mean speed", f"{s:.3f} m/s (nominal {n:.3f}, {(s / n - 1) * 100:+.0f} %)",
                     ("walk.mean_speed_mps", "walk.nominal_speed_mps")))
        rows.append(("heading change", f"{v('walk.heading_change_deg'):.1f} deg over {v('walk.duration_s'):g} s",
                     ("walk.heading_change_deg",)))
        rows.append(("duty, fore / hind", f"{v('walk.duty_fore'):.2f} / {v('walk.duty_hind'):.2f}",
                     ("walk.duty_fore", "walk.duty_hind")))
        rows.append(("stance stroke, fore / hind",
                     f"{pct(v('walk.stroke_fore'))} / {pct(v('walk.stroke_hind'))} of L_str",
                     ("walk.stroke_fore", "walk.stroke_hind")))
        rows.append(("statics, fore legs", f"unloaded at {v('walk.statics_fore'):.2f} of the stance",
                     ("walk.statics_fore",)))
    else:
        rows.append(("walk figures", f"{v('walk.mean_speed_mps')}", ("walk.mean_speed_mps",)))
    rows.append(("masters", "native = fmpy-ssp in native's order, bit for bit; Jacobi order needs a 0.5 ms step "
                 "([ssp-and-masters.md](docs/ssp-and-masters.md#coupling-orders))", ()))
    rows.append(("determinism", "golden walk bit-identical; builds byte-reproducible (`tests/test_walk.py`)", ()))
    link = "([benchmarks.md](docs/benchmarks.md#mutation-testing))"
    if have(figs, "mutation.score"):
        rows.append(("mutation score", f"{v('mutation.score'):.3f}: {v('mutation.killed'):,} killed, "
                     f"{v('mutation.survived')} survived {link}",
                     ("mutation.score", "mutation.killed", "mutation.survived")))
    else:
        rows.append(("mutation score", f"{v('mutation.score')} {link}", ("mutation.score",)))
    rows.append(("MuJoCo", "[same walk](docs/mujoco.md)", ()))
    rows.append(("robustness", robustness_headline(figs), ("robustness.targets_met",)))
    return rows


def targets_count(met: dict) -> tuple[int, int, int, int]:
    """(targets met, targets, walks passed, walks) of one label's `met`."""
    return (sum(x["met"] for x in met.values()), len(met), sum(x["passed"] for x in met.values()),
            sum(x["walks"] for x in met.values()))


def robustness_headline(figs: dict) -> str:
    link = "([robustness.md](docs/robustness.md))"
    if not have(figs, "robustness.targets_met"):
        return f"{value(figs, 'robustness.targets_met')} {link}"
    met = value(figs, "robustness.targets_met")
    m, n, p, w = targets_count(met["diagonal-sequence-walk"])
    m0, n0, _, _ = targets_count(met["without-inhibition"])
    first = "every target met" if m == n else f"{m} of {n} targets met"
    return (f"{first} (5 deg slopes, 2 cm steps, 2 N.s pushes, 1 cm rough ground, +25 % payload; {p} of {w} walks); "
            f"without the inhibition {m0} of {n0} {link}")


def table(header: tuple[str, ...], rows: list[tuple]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    return lines + ["| " + " | ".join(r[:len(header)]) + " |" for r in rows]


def render_headline(figs: dict) -> list[str]:
    return table(("what", "figure"), headline(figs))


def render_walk_results(figs: dict) -> list[str]:
    """docs/walk-and-robot.md's results of the default walk."""
    v = lambda fid: value(figs, fid)  # noqa: E731
    if not have(figs, "walk.verdict"):
        return [f"Not measured: {v('walk.verdict')}."]
    stroke, stat = v("walk.stroke_by_leg"), v("walk.statics_by_leg")
    last = ", ".join(f"{leg} {stroke[leg]:.2f} ({stat[leg]:.2f})" for leg in LEGS)
    lines = [f"`{v('walk.verdict')}; stance stroke / L_str, (statics' stance fraction): {last}`.", ""]
    rows = [("pattern", f"{v('walk.pattern')}{', locked' if v('walk.locked') else ', not locked'}: "
             f"phase coherence {v('walk.phase_coherence_min'):.2f} every leg")]
    rows.append(("lift-offs by unloading", pct(v("walk.liftoffs_by_unloading"))))
    if have(figs, "start_sets.walks"):
        others = [w for w in v("start_sets.walks") if not (w["locked"] and w["pattern"] == v("walk.pattern"))]
        rest = "; ".join(f"from {'/'.join(format(w['start'][leg], 'g') for leg in LEGS)}: {w['pattern']}"
                         f"{', locked' if w['locked'] else ', not locked'} (coherence {w['phase_coherence_min']:.2f})"
                         for w in others)
        rows.append(("the same pattern from the five start sets",
                     f"{v('start_sets.same_pattern')} of {v('start_sets.start_sets')} locked within 60 s "
                     "(start phases LF/RF/LH/RH of `cosim.scenario.sections.START_SETS`)"
                     + (f"; {rest}" if rest else "")))
    else:
        rows.append(("the same pattern from the five start sets", f"{v('start_sets.walks')}"))
    rows.append(("offsets' drift over 600 s", f"{v('drift.offset_drift_cycle'):.1g} cycle (`cosim walk --duration 600`)"
                 if have(figs, "drift.offset_drift_cycle") else f"{v('drift.offset_drift_cycle')}"))
    s, n = v("walk.mean_speed_mps"), v("walk.nominal_speed_mps")
    rows += [("mean speed", f"{s:.3f} m/s, nominal {n:.3f} m/s ({(s / n - 1) * 100:+.0f} %)"),
             ("heading change", f"{v('walk.heading_change_deg'):.1f} deg over {v('walk.duration_s'):g} s"),
             ("duty factor, fore / hind", f"{v('walk.duty_fore'):.2f} / {v('walk.duty_hind'):.2f}"),
             ("stance stroke, fore / hind", f"{pct(v('walk.stroke_fore'))} / {pct(v('walk.stroke_hind'))} of L_str"),
             ("statics (`cosim statics`)", f"the fore stances are cut at {v('walk.statics_fore'):.2f} of the "
              "stance: in the tripod left by a swinging leg, its diagonal carries almost nothing")]
    return lines + table(("figure", "measured"), rows)


def _target(figs: dict, key: str) -> str:
    """The target of benchmarks/run.py for key and whether the measurement met it."""
    met = value(figs, "speed.targets")
    from run import TARGETS as BOUNDS  # benchmarks/run.py's targets
    op, bound = BOUNDS[key]
    return f"{'≤' if op == '<=' else '≥'} {bound:g}, {'met' if met.get(key) else 'not met'}"


def render_speed(figs: dict) -> list[str]:
    """docs/benchmarks.md's results of the full benchmark run."""
    if not have(figs, "speed.fmu_over_direct"):
        return [f"Not measured on this tree: `{PARTS['speed'].command}` (full run, about 2-4 minutes on a quiet "
                "2-core machine), then `python benchmarks/figures.py --from-json speed=FILE --only speed --render`."]
    v = lambda fid: value(figs, fid)  # noqa: E731
    f = figs["speed.fmu_over_direct"]
    m = f["machine"]
    run = v("speed.run")
    la = "; ".join(f"{x[0]:.1f}" for x in run["loadavg"] if x)
    lines = [f"`python benchmarks/run.py --json F`, full run ({run['duration_s']:g} s walks, {run['reps']} interleaved "
             f"repetitions, medians; SSP masters on a 10 s walk), at commit `{f['commit'][:10]}` on "
             f"{m.get('cpus')}-CPU {m.get('cpu', '?')}, Python {m.get('python')}, 1-min load at start and end {la}, "
             f"cpu/wall of the fmu walk {v('speed.cpu_over_wall_fmu'):.2f}.", ""]
    rows = [("fmu / direct", f"{v('speed.fmu_over_direct'):.2f}", _target(figs, "fmu_over_direct")),
            ("fmu / physics floor", f"{v('speed.fmu_over_physics'):.2f}", _target(figs, "fmu_over_physics")),
            ("physics floor / bare step", f"{v('speed.physics_floor_over_bare_step'):.2f}",
             _target(figs, "physics_floor_over_bare_step")),
            ("real-time factor, fmu walk (loop; whole call)",
             f"{v('speed.realtime_factor_fmu'):.3g}; {v('speed.realtime_factor_fmu_total'):.3g}",
             _target(figs, "realtime_factor_fmu")),
            ("real-time factor, direct / floor / bare step", f"{v('speed.realtime_factor_direct'):.3g} / "
             f"{v('speed.realtime_factor_physics'):.3g} / {v('speed.realtime_factor_bare_step'):.3g}", "")]
    if have(figs, "speed.realtime_factor_fmpy_ssp"):
        rows.append(("fmpy-ssp (Jacobi; Gauss-Seidel), 10 s walk", f"{v('speed.realtime_factor_fmpy_ssp'):.3g}; "
                     f"{v('speed.realtime_factor_fmpy_ssp_gauss_seidel'):.3g}",
                     _target(figs, "realtime_factor_fmpy_ssp")))
    if have(figs, "speed.realtime_factor_libcosim"):
        rows.append(("libcosim, 10 s walk", f"{v('speed.realtime_factor_libcosim'):.3g}",
                     _target(figs, "realtime_factor_libcosim")))
    rows += [("fmu walk, µs per step", f"{v('speed.fmu_us_per_step'):.0f}", ""),
             ("direct walk, µs per step", f"{v('speed.direct_us_per_step'):.0f}", ""),
             ("core per leg and step (`core_us_per_step`)", f"{v('speed.core_us_per_step'):.3g} µs", ""),
             ("`FMUBank` round of one instance", f"{v('speed.fmu_micro_bank_us'):.3g} µs", ""),
             ("fmpy API round of one instance", f"{v('speed.fmu_micro_us'):.3g} µs", "")]
    if have(figs, "speed.fmu_micro_c_host_us"):
        rows.append(("C host round (upper bound)", f"{v('speed.fmu_micro_c_host_us'):.3g} µs", ""))
    if have(figs, "speed.scaling_longest_over_shortest"):
        rows.append(("loop time per simulated second, 300 s over 10 s walk (wall; CPU)",
                     f"{v('speed.scaling_longest_over_shortest'):.2f}; "
                     f"{v('speed.scaling_longest_over_shortest_cpu'):.2f}", ""))
    if have(figs, "speed.peak_rss_mb_60s"):
        rows.append(("peak RSS of a 60 s walk", f"{v('speed.peak_rss_mb_60s'):.1f} MB",
                     _target(figs, "peak_rss_mb_60s")))
    return lines + table(("figure", "measured", "target"), rows)


def render_mutation(figs: dict) -> list[str]:
    """docs/benchmarks.md's mutation result."""
    if not have(figs, "mutation.score"):
        return [f"**Result**: not measured on this tree: `{PARTS['mutation'].command}` (one call over all patterns, "
                "about 7 minutes on a quiet 2-core machine), then `python benchmarks/figures.py --from-json "
                "mutation=FILE --only mutation --render`."]
    v = lambda fid: value(figs, fid)  # noqa: E731
    se = v("mutation.stale_equivalents")
    lines = [f"**Result** (`nice -n 10 python benchmarks/mutation.py --json F`, one call over all patterns, at commit "
             f"`{figs['mutation.score']['commit'][:10]}`): killed **{v('mutation.killed'):,}**, survived "
             f"**{v('mutation.survived')}**, equivalent {v('mutation.equivalent')} (each listed with its reason), "
             f"score **{v('mutation.score'):.3f}**, **{v('mutation.wall_time_s'):.0f} s**; "
             f"{'no' if not se else se} stale equivalents; {v('mutation.no_tests')} \"no tests\" outside the score. "
             "Per module:", ""]
    rows = [(g["label"], ", ".join(f"{k:,}" for k in g["killed"]), ", ".join(str(e) for e in g["equivalent"]),
             f"{g['survived']}") for g in v("mutation.groups")]
    return lines + table(("module", "killed", "equivalent", "survived"), rows)


MARGIN_COLUMNS = (("default (with the inhibition)", "diagonal-sequence-walk"),
                  ("without the inhibition", "without-inhibition"),
                  ("lateral-sequence walk (coordinated)", "lateral-sequence-walk"),
                  ("timed baseline of the default", "diagonal-sequence-walk (timed baseline)"))
MARGIN_ROWS = (("slope_up", "slope up [deg]"), ("slope_down", "slope down [deg]"), ("step_up", "step up [m]"),
               ("step_down", "step down [m]"), ("rough", "rough [m]"), ("push_lateral", "lateral push [N.s]"),
               ("push_fore_aft", "fore-aft push [N.s]"), ("payload", "payload [kg]"))
CRITERIA = ("no_fall", "no_stall", "on_course", "locked")


def render_margins(figs: dict) -> list[str]:
    if not have(figs, "robustness.margins"):
        return [f"Not measured: {value(figs, 'robustness.margins')}."]
    mg = value(figs, "robustness.margins")

    def cell(r):
        return f"{'≥' if r['at_least'] else ''}{r['margin']:.3g}"
    rows = [(title, *(" / ".join(cell(mg[label][key][c]) for c in CRITERIA) for _, label in MARGIN_COLUMNS))
            for key, title in MARGIN_ROWS]
    return table(("margin", *(c for c, _ in MARGIN_COLUMNS)), rows)


TARGET_ROWS = (("locked on a 5 deg slope up at >= 70 % of the nominal speed", "locked on 5 deg up, >= 70 % speed"),
               ("locked on a 5 deg slope down at >= 70 % of the nominal speed", "locked on 5 deg down, >= 70 % speed"),
               ("locked again within 5 cycles after a 2 cm step up", "locked within 5 cycles after a 2 cm step up"),
               ("locked again within 5 cycles after a 2 cm step down", "locked within 5 cycles after a 2 cm step down"),
               ("locked again within 5 cycles after a 2 N.s lateral push",
                "locked within 5 cycles after a 2 N.s lateral push"),
               ("locked again within 5 cycles after a 2 N.s fore-aft push",
                "locked within 5 cycles after a 2 N.s fore-aft push"),
               ("across 3 m of 1 cm rough ground on course (no fall or stall, >= 70 % speed, heading <= 5 deg "
                "per 60 s)", "3 m of 1 cm rough ground: no fall or stall, >= 70 % speed, heading <= 5 deg per 60 s"),
               ("locked with a payload of +25 % of the robot's mass", "locked with +25 % payload"))


def _span(xs, fmt="{:g}", sep="-"):
    xs = sorted(x for x in xs if x is not None)
    if not xs:
        return ""
    lo, hi = fmt.format(xs[0]), fmt.format(xs[-1])
    return lo if lo == hi else f"{lo}{sep}{hi}"


def target_cell(key: str, met: dict, walks: list[dict]) -> str:
    """One target of one scenario: met or passed/walks, with the passed walks' figures (the
    cycles to relock after a step or a push, else the heading and the speed)."""
    head = "met" if met["met"] else f"{met['passed']}/{met['walks']}"
    if met["met"] and met["walks"] > 1:
        head += f", {met['passed']}/{met['walks']}"
    ok = [w for w in walks if w["passed"]]
    cycles = _span(w["cycles_to_relock"] for w in ok) if "within" in key else ""
    if cycles:
        return f"{head} ({cycles} cycles)"
    if len(walks) > 1 and ok:
        return (f"{head} (heading {_span((w['heading_deg_per_60s'] for w in ok), '{:+.1f}', ' to ')} deg, "
                f"{_span((w['speed_ratio'] for w in ok), '{:.2f}')} of nominal)")
    if len(walks) == 1:
        w = walks[0]
        if w["passed"]:
            return f"{head} ({w['speed_ratio']:.2f} of nominal)"
        return f"{head} ({w['locked_after'] or w['pattern']})"
    return head


def render_targets(figs: dict) -> list[str]:
    if not have(figs, "robustness.targets_met"):
        return [f"Not measured: {value(figs, 'robustness.targets_met')}."]
    met, walks = value(figs, "robustness.targets_met"), value(figs, "robustness.target_walks")
    rows = [(title, *(target_cell(key, met[label][key], walks.get(label, {}).get(key, []))
                      for _, label in MARGIN_COLUMNS)) for key, title in TARGET_ROWS]
    return table(("target", *(c for c, _ in MARGIN_COLUMNS)), rows)


# the blocks of the docs, between <!--figures:NAME--> and <!--/figures-->
BLOCKS = {"headline": ("README.md", render_headline),
          "walk-results": ("docs/walk-and-robot.md", render_walk_results),
          "speed": ("docs/benchmarks.md", render_speed),
          "mutation": ("docs/benchmarks.md", render_mutation),
          "robustness-targets": ("docs/robustness.md", render_targets),
          "robustness-margins": ("docs/robustness.md", render_margins)}
BLOCK = re.compile(r"(<!--figures:(?P<name>[\w-]+)-->\n)(?P<body>.*?)(<!--/figures-->)", re.S)


def blocks_in(text: str) -> dict[str, str]:
    return {m.group("name"): m.group("body") for m in BLOCK.finditer(text)}


def rendered(name: str, figs: dict, root: Path = ROOT) -> str:
    """A block's text: its table from the figures, and a note naming those that are stale."""
    _SHOWN.clear()
    lines = BLOCKS[name][1](figs)
    return "\n".join(lines + stale_note(set(_SHOWN), figs, root)) + "\n"


# the pictures of docs/ and the study's file each is (written with the study's figures)
PICTURES = {"docs/robustness.png": "studies/robustness/robustness.png"}


def render(data: dict, root: Path = ROOT) -> list[str]:
    """Write every block of BLOCKS into its doc from the figures, and copy each picture of
    PICTURES from its study; the files changed."""
    changed = []
    for doc, src in PICTURES.items():
        if (root / src).is_file() and (not (root / doc).is_file()
                                       or (root / doc).read_bytes() != (root / src).read_bytes()):
            (root / doc).write_bytes((root / src).read_bytes())
            changed.append(doc)
    for doc in sorted({d for d, _ in BLOCKS.values()}):
        path = root / doc
        text = path.read_text(encoding="utf-8")

        def sub(m, doc=doc):
            if m.group("name") not in BLOCKS:
                raise FiguresError(f"{doc}: unknown figures block {m.group('name')!r} (known: {', '.join(BLOCKS)})")
            return m.group(1) + rendered(m.group("name"), data["figures"], root) + m.group(4)
        new = BLOCK.sub(sub, text)
        if new != text:
            path.write_text(new, encoding="utf-8")
            changed.append(doc)
    return changed


def check(data: dict, root: Path = ROOT) -> list[str]:
    """Every problem of the docs against the figures file: a block missing or differing from
    its rendering (with the differing lines), a stale figure (with the command that measures
    it again)."""
    problems = []
    for name, (doc, _) in BLOCKS.items():
        if not (root / doc).is_file():
            problems.append(f"{doc}: no such file (it holds the block {name})")
            continue
        body = blocks_in((root / doc).read_text(encoding="utf-8")).get(name)
        want = rendered(name, data["figures"], root)
        if body is None:
            problems.append(f"{doc}: no block <!--figures:{name}-->")
        elif body != want:
            diff = [f"    doc:  {a}\n    file: {b}" for a, b in zip(body.splitlines(), want.splitlines()) if a != b]
            problems.append(f"{doc}: block {name} differs from {FIGURES.name} "
                            "(python benchmarks/figures.py --render):\n" + "\n".join(diff[:5]))
    problems += [f"{doc} is not {src} (python benchmarks/figures.py --render)" for doc, src in PICTURES.items()
                 if (root / src).is_file() and (root / doc).read_bytes() != (root / src).read_bytes()]
    return problems


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", action="append", default=[],
                    help=f"measure this part only ({', '.join(PARTS)}); repeatable")
    ap.add_argument("--from-json", action="append", default=[], metavar="PART=FILE",
                    help="read part speed or mutation from the file its command wrote")
    ap.add_argument("--out", type=Path, default=FIGURES, help=f"the figures file (default {FIGURES.relative_to(ROOT)})")
    ap.add_argument("--render", action="store_true", help="write the docs' tables from the file (after measuring, "
                    "if --only or --from-json is given)")
    ap.add_argument("--check", action="store_true", help="report tables that differ from the file and stale figures")
    args = ap.parse_args(argv)
    if str(Path(__file__).parent) not in sys.path:
        sys.path.insert(0, str(Path(__file__).parent))
    try:
        from_json = {}
        for item in args.from_json:
            part, sep, file = item.partition("=")
            if not sep or part not in ("speed", "mutation") or not Path(file).is_file():
                raise FiguresError(f"--from-json {item}: expected speed=FILE or mutation=FILE with an existing FILE")
            from_json[part] = Path(file)
        if args.only or from_json or not (args.render or args.check):
            measure(args.only or list(from_json), from_json, args.out)
            print(f"wrote {args.out}")
        data = json.loads(args.out.read_text())
        if args.render:
            for doc in render(data):
                print(f"rendered {doc}")
        if args.check:
            problems = check(data)
            for p in problems:
                print(p)
            return 1 if problems else 0
    except FiguresError as e:
        print(f"figures.py: {e}", file=sys.stderr)
        return 3
    return 0


if __name__ == "__main__":
    sys.exit(main())

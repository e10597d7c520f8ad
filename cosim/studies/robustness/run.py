"""`cosim robustness`: the driver (Dask rounds of bisection walks), its picture and its CLI.

Exit codes: 0 every margin found; 2 some walk failed as a task (status "error: ...", see
robustness.csv; its criteria count as failed); 3 invalid arguments or scenario, or the
scheduler cannot be reached; 130 interrupted (rerun the same command to resume).
"""

import argparse
import time
from collections.abc import Hashable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

from cosim.output.results import new_run_dir
from cosim.provenance import record as provenance
from cosim.scenario.model import Scenario
from cosim.studies.cluster import Cluster, Log, Result, finished, open_cluster
from cosim.studies.robustness.margins import (
    CRITERIA,
    CSV_COLUMNS,
    MARGINS,
    ROUNDS,
    UNDISTURBED,
    Bisection,
    RobustnessError,
    Variant,
    WalkKey,
    check_scenarios,
    judge,
    judged,
    margin_table,
    open_store,
    variants,
    write_json,
)
from cosim.studies.robustness.margins import __doc__ as ROBUSTNESS_DOC
from cosim.studies.robustness.targets import met, run_targets


def _tables(sc_file: Any, overrides: Sequence[str]) -> dict[str, Any]:
    return Scenario.load(sc_file, overrides).to_tables()


def run_robustness(scenarios: Sequence[Any], out: str | Path, margins: Sequence[str] | None = None,
                   baseline: bool = False, rounds: int = ROUNDS, duration: float = 20.0, overrides: Sequence[str] = (),
                   scheduler: str | None = None, workers: int | None = None, fmu_path: str | Path | None = None,
                   log: Log = print) -> tuple[dict[str, Any], int]:
    """Find the margins by rounds of bisection walks on Dask, resuming from DIR/robustness.csv;
    writes robustness.json and robustness.png.  Returns (robustness.json's table, the number
    of walks that failed as a task)."""
    names = list(margins or MARGINS)
    unknown = [m for m in names if m not in MARGINS]
    if unknown:
        raise RobustnessError(f"--margin {', '.join(unknown)}: unknown (known: {', '.join(MARGINS)})")
    base = [*overrides, f"sim.duration={duration!r}"]
    var = variants(scenarios, baseline)
    check_scenarios(var, base)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    store = open_store(out)
    done = {k: judged(r) for k, r in store.done.items()}
    search = _Search(var, names, rounds)
    errors = 0
    with store.open(CSV_COLUMNS), open_cluster(scheduler, workers, None, fmu_path, log) as cluster:
        while wanted := search.wanted():
            todo = [k for k in wanted if k not in done]
            log(f"robustness: {len(wanted)} walks this round, {len(todo)} to run")
            for key, res in _walk_round(cluster, todo, wanted, base):
                errors += res["summary"] is None
                row = _row(key, res, search.pattern0)
                store.write(row)
                done[key] = row
            search.record(done)
    table = margin_table(search.bisections)
    meta = {"undisturbed_pattern": search.pattern0, "rounds": rounds, "duration_s": duration,
            "overrides": list(overrides), "provenance": provenance()}
    write_json(out / "robustness.json", table, meta)
    plot(out / "robustness.png", table)
    return table, errors


class _Search:
    """The bisections of every (variant, margin, criterion) and each variant's undisturbed
    pattern; a round walks what the bisections want next, then records the verdicts."""

    def __init__(self, var: Sequence[Variant], names: Sequence[str], rounds: int) -> None:
        self.var, self.names = var, names
        self.bisections = {label: {m: {c: Bisection(MARGINS[m].hi, rounds) for c in CRITERIA} for m in names}
                           for label, _, _ in var}
        self.pattern0: dict[str, str | None] = {}

    def _next(self) -> Iterator[tuple[WalkKey | None, Bisection, str, Any, list[str]]]:
        for label, sc, extra in self.var:
            for m in self.names:
                for c in CRITERIA:
                    b = self.bisections[label][m][c]
                    v = b.next()
                    key = None if v is None else (label, UNDISTURBED if v == 0.0 else m, v)
                    yield key, b, c, sc, extra

    def wanted(self) -> dict[WalkKey, tuple[Any, list[str]]]:
        """{walk: (scenario, extra --set values)} of the walks the bisections want next."""
        return {key: (sc, extra) for key, _, _, sc, extra in self._next() if key is not None}

    def record(self, done: Mapping[Hashable, Mapping[str, Any]]) -> None:
        """Each bisection's verdict of its walk, where done has it; the undisturbed patterns."""
        for label, _, _ in self.var:
            if label not in self.pattern0 and (label, UNDISTURBED, 0.0) in done:
                self.pattern0[label] = done[(label, UNDISTURBED, 0.0)].get("pattern") or None
        for key, b, c, _, _ in list(self._next()):
            if key is not None and key in done:
                b.record(key[2], bool(done[key][c]))


def _walk_round(cluster: Cluster, todo: Sequence[WalkKey], wanted: Mapping[WalkKey, tuple[Any, list[str]]],
                base: Sequence[str]) -> Iterator[tuple[WalkKey, Result]]:
    """(walk, its result) of each walk of the round as it finishes."""
    futures = {}
    for key in todo:
        label, m, v = key
        sc, extra = wanted[key]
        sets = [*base, *extra, *([] if m == UNDISTURBED else MARGINS[m].overrides(v))]
        f = cluster.submit(f"{label}/{m}/{v!r}", _tables(sc, sets))
        futures[f.key] = (f, key)
    for f, res in finished(f for f, _ in futures.values()):
        yield futures[f.key][1], res


def _row(key: WalkKey, res: Result, pattern0: Mapping[str, str | None]) -> dict[str, Any]:
    """A walk's robustness.csv row: its verdicts against its variant's undisturbed pattern (all
    failed when the walk has no summary)."""
    label, m, v = key
    s = res["summary"]
    if s is None:
        return {"label": label, "margin": m, "value": v, "status": res["status"], **dict.fromkeys(CRITERIA, False)}
    ref = s["end_pattern"] if m == UNDISTURBED else pattern0[label]
    return {"label": label, "margin": m, "value": v, "status": s["status"], **judge(s, ref)}


def plot(path: str | Path, table: Mapping[str, Any]) -> None:
    """One panel per criterion: each margin's value as a share of its range, one bar per label."""
    import matplotlib  # matplotlib: only for the picture
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = list(table)
    names = list(next(iter(table.values()))) if labels else []
    fig, axes = plt.subplots(1, len(CRITERIA), figsize=(4.2 * len(CRITERIA), 0.55 * len(names) * len(labels) + 1.5),
                             sharey=True)
    height = 0.8 / max(1, len(labels))
    for ax, c in zip(axes, CRITERIA):
        for i, label in enumerate(labels):
            ys = [k + i * height for k in range(len(names))]
            shares = [table[label][m][c]["margin"] / table[label][m]["range"][1] for m in names]
            ax.barh(ys, shares, height=height, label=label)
            for y, m, s in zip(ys, names, shares):
                r = table[label][m][c]
                ax.text(s + 0.01, y, f"{'>=' if r['at_least'] else ''}{r['margin']:.3g} {table[label][m]['unit']}",
                        va="center", fontsize=7)
        ax.set_title(c.replace("_", " "))
        ax.set_xlim(0, 1.35)
        ax.set_xlabel("share of the searched range")
    axes[0].set_yticks([k + 0.4 - height / 2 for k in range(len(names))], names)
    axes[0].invert_yaxis()
    axes[-1].legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def targets(scenarios: Sequence[Any], out: str | Path, baseline: bool, duration: float, overrides: Sequence[str],
            scheduler: str | None = None, workers: int | None = None, log: Log = print) -> tuple[list[dict], int]:
    """`--targets`: each target of cosim.studies.robustness.targets walked at its phases, once
    per variant; (targets.csv's rows, the number of walks that failed as a task)."""
    var = variants(scenarios, baseline)
    check_scenarios(var, [*overrides, f"sim.duration={duration!r}"])
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    with open_cluster(scheduler, workers, log=log) as cluster:
        return run_targets(var, out, duration, overrides, cluster, log=log)


def cmd_targets(args: argparse.Namespace, out: Path) -> int:
    """`cosim robustness --targets`: walk the targets into out, print which are met; the exit code."""
    t0 = time.perf_counter()
    table, errors = targets(args.scenario or [None], out, args.baseline, args.duration or 60.0, args.set or [],
                            args.scheduler, args.workers)
    for row in table:
        if row["target"]:
            print(f"  {row['label']}: {'pass' if row['passed'] else 'FAIL'}  {row['target']} {row['phase']}: "
                  f"{row['status']}, pattern after {row.get('locked_after') or '-'} "
                  f"(cycles {row.get('cycles_to_relock')}), ends {row.get('pattern') or '-'}, "
                  f"speed {row.get('speed_ratio') or 0:.2f} of nominal, "
                  f"heading {row.get('heading_deg_per_60s') or 0:+.1f} deg/60 s")
    for label, by in met(table).items():
        print(f"{label}:")
        for text, (p, n) in by.items():
            print(f"  {'MET    ' if p == n else 'not met'} {p}/{n}  {text}")
    print(f"{out}: targets.csv, targets.json ({time.perf_counter() - t0:.0f} s)")
    return 2 if errors else 0


def cmd_robustness(args: argparse.Namespace) -> int:
    """`cosim robustness`: find the margins (or, with --targets, walk the targets); the exit code."""
    out = new_run_dir("robustness", args.out)
    if args.targets:
        return cmd_targets(args, out)
    t0 = time.perf_counter()
    try:
        table, errors = run_robustness(args.scenario or [None], out, args.margin, args.baseline, args.rounds,
                                       args.duration or 20.0, args.set or [], args.scheduler, args.workers)
    except KeyboardInterrupt:
        print(f"interrupted: what finished is in {out / 'robustness.csv'}; rerun the same command to resume")
        return 130
    for label, by_margin in table.items():
        print(f"{label}:")
        for m, r in by_margin.items():
            cells = ", ".join(f"{c} {'>=' if r[c]['at_least'] else ''}{r[c]['margin']:.3g}" for c in CRITERIA)
            print(f"  {m} [{r['unit']}]: {cells}")
    print(f"{out}: robustness.csv, robustness.json, robustness.png ({time.perf_counter() - t0:.0f} s)")
    return 2 if errors else 0


def add_parser(sub: "argparse._SubParsersAction[argparse.ArgumentParser]") -> argparse.ArgumentParser:
    """Register the `robustness` subcommand on the cli's subparsers."""
    s = sub.add_parser("robustness", help="margins of a walk against slopes, steps, rough ground, pushes and "
                                          "payloads, by bisection on Dask", description=ROBUSTNESS_DOC.split("\n\n")[0])
    s.add_argument("--scenario", action="append", help="a scenario file or name (repeatable; default: the default)")
    s.add_argument("--baseline", action="store_true",
                   help="also each scenario's timed baseline (ablation: transitions timed by the oscillator alone)")
    s.add_argument("--margin", action="append", metavar="NAME", help=f"a margin (default: all): {', '.join(MARGINS)}")
    s.add_argument("--rounds", type=int, default=ROUNDS, help=f"bisection steps per margin (default {ROUNDS})")
    s.add_argument("--duration", type=float, help="simulated time per walk [s] (default 20; 60 with --targets)")
    s.add_argument("--targets", action="store_true",
                   help="walk the robustness targets at their values (cosim/studies/robustness/targets.py) instead of "
                        "bisecting the margins; writes targets.csv, targets.json")
    s.add_argument("--set", action="append", metavar="NAME=VALUE", help="a scenario override, as in walk --set")
    s.add_argument("--out", type=Path, help="output folder (default: a new folder under runs/); rerun to resume")
    s.add_argument("--workers", type=int, help="local Dask worker processes (default: one per core)")
    s.add_argument("--scheduler", help="an existing Dask scheduler, tcp://HOST:PORT (instead of a local cluster)")
    s.set_defaults(func=cmd_robustness)
    return s

"""`cosim robustness`: the driver (Dask rounds of bisection walks), its picture and its CLI.

Exit codes: 0 every margin found; 2 some walk failed as a task (status "error: ...", see
robustness.csv; its criteria count as failed); 3 invalid arguments or scenario, or the
scheduler cannot be reached; 130 interrupted (rerun the same command to resume).
"""

import time
from pathlib import Path

from cosim.output.results import new_run_dir
from cosim.provenance import record as provenance
from cosim.robot import load_robot
from cosim.scenario.model import Scenario
from cosim.studies.robustness.margins import (
    CRITERIA,
    MARGINS,
    ROUNDS,
    UNDISTURBED,
    Bisection,
    RobustnessError,
    Store,
    check_scenarios,
    judge,
    margin_table,
    read_done,
    variants,
    write_json,
)
from cosim.studies.robustness.margins import __doc__ as ROBUSTNESS_DOC
from cosim.studies.robustness.targets import met, run_targets
from cosim.studies.sweep import SweepError, connect, fmu_payload, run_point


def _tables(sc_file, overrides, segment_lengths):
    return Scenario.load(sc_file, overrides).to_tables()


def run_robustness(scenarios, out, margins=None, baseline=False, rounds=ROUNDS, duration=20.0, overrides=(),
                   scheduler=None, workers=None, fmu_path=None, log=print):
    """Find the margins; returns (robustness.json's table, the number of task errors)."""
    names = list(margins or MARGINS)
    unknown = [m for m in names if m not in MARGINS]
    if unknown:
        raise RobustnessError(f"--margin {', '.join(unknown)}: unknown (known: {', '.join(MARGINS)})")
    l = load_robot().l
    base = [*overrides, f"sim.duration={duration!r}"]
    var = variants(scenarios, baseline)
    check_scenarios(var, base, l)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    done = read_done(out / "robustness.csv")
    bis = {label: {m: {c: Bisection(MARGINS[m].hi, rounds) for c in CRITERIA} for m in names} for label, _, _ in var}
    pattern0 = {}
    errors = 0
    store = Store(out / "robustness.csv")
    client = cluster = None
    try:
        from dask.distributed import as_completed  # dask.distributed: heavy, only for the walks
        sha, data = fmu_payload(fmu_path, log=log)
        client, cluster = connect(scheduler, workers)
        data_f = client.scatter(data, broadcast=True)
        while True:
            wanted = {}
            for label, sc, extra in var:
                for m in names:
                    for c in CRITERIA:
                        v = bis[label][m][c].next()
                        if v is not None:
                            key = (label, UNDISTURBED if v == 0.0 else m, v)
                            wanted[key] = (sc, extra)
            if not wanted:
                break
            todo = [k for k in wanted if k not in done]
            log(f"robustness: {len(wanted)} walks this round, {len(todo)} to run")
            futures = {client.submit(run_point, f"{k}", _tables(wanted[k][0], [
                *base, *wanted[k][1], *([] if k[1] == UNDISTURBED else MARGINS[k[1]].overrides(k[2]))], l),
                sha, data_f, pure=False): k for k in todo}
            for fut in as_completed(futures):
                key = futures[fut]
                res = fut.result()
                label, m, v = key
                if res["summary"] is None:
                    errors += 1
                    row = {"label": label, "margin": m, "value": v, "status": res["status"],
                           **dict.fromkeys(CRITERIA, False)}
                else:
                    s = res["summary"]
                    ref = s["end_pattern"] if m == UNDISTURBED else pattern0[label]
                    row = {"label": label, "margin": m, "value": v, "status": s["status"], **judge(s, ref)}
                store.write(row)
                done[key] = row
            for label, _, _ in var:
                if label not in pattern0 and (label, UNDISTURBED, 0.0) in done:
                    pattern0[label] = done[(label, UNDISTURBED, 0.0)].get("pattern") or None
                for m in names:
                    for c in CRITERIA:
                        b = bis[label][m][c]
                        v = b.next()
                        key = (label, UNDISTURBED if v == 0.0 else m, v)
                        if v is not None and key in done:
                            b.record(v, bool(done[key][c]))
    finally:
        store.close()
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    table = margin_table(bis)
    meta = {"undisturbed_pattern": pattern0, "rounds": rounds, "duration_s": duration, "overrides": list(overrides),
            "provenance": provenance()}
    write_json(out / "robustness.json", table, meta)
    plot(out / "robustness.png", table)
    return table, errors


def plot(path, table):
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


def targets(scenarios, out, baseline, duration, overrides, scheduler=None, workers=None, log=print):
    """`--targets`: each target of cosim.studies.robustness.targets walked once per variant."""
    l = load_robot().l
    var = variants(scenarios, baseline)
    check_scenarios(var, [*overrides, f"sim.duration={duration!r}"], l)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    fmu = fmu_payload(None, log=log)
    client, cluster = connect(scheduler, workers)
    try:
        return run_targets(var, out, duration, overrides, client, fmu, l, log=log)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def cmd_targets(args, out):
    t0 = time.perf_counter()
    try:
        table, errors = targets(args.scenario or [None], out, args.baseline, args.duration or 60.0, args.set or [],
                                args.scheduler, args.workers)
    except SweepError as e:
        raise RobustnessError(str(e)) from None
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


def cmd_robustness(args):
    out = new_run_dir("robustness", args.out)
    if args.targets:
        return cmd_targets(args, out)
    t0 = time.perf_counter()
    try:
        table, errors = run_robustness(args.scenario or [None], out, args.margin, args.baseline, args.rounds,
                                       args.duration or 20.0, args.set or [], args.scheduler, args.workers)
    except SweepError as e:
        raise RobustnessError(str(e)) from None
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


def add_parser(sub):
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

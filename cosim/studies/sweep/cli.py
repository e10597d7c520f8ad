"""The `sweep` subcommand: arguments, exit codes (see cosim.studies.sweep)."""

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from cosim.output.results import new_run_dir
from cosim.scenario.sections import START_SETS
from cosim.studies.sweep import __doc__ as package_doc
from cosim.studies.sweep.grid import SETTLE_STEP, SweepError, parse_grid
from cosim.studies.sweep.run import run_sweep
from lc_core.interface import LEGS


def start_set_columns(n: int, names: Sequence[str]) -> list[tuple[str, list[float]]]:
    """--start-sets N: the lockstep columns start.LF ... start.RH of the first N sets of
    scenario.START_SETS (the basin check's start phase sets)."""
    if not 1 <= n <= len(START_SETS):
        raise SweepError(f"--start-sets {n}: must be between 1 and {len(START_SETS)} (scenario.START_SETS)")
    clash = [x for x in names if x.startswith("start.")]
    if clash:
        raise SweepError(f"--start-sets sets the start phases itself: no --grid/--zip {', '.join(clash)}")
    return [(f"start.{leg}", [START_SETS[k][leg] for k in range(n)]) for leg in LEGS]


def cmd_sweep(args: argparse.Namespace) -> int:
    """`cosim sweep`: run (or resume) the sweep the arguments describe; the exit code
    (cosim.studies.sweep).  Bad arguments raise SweepError before anything runs."""
    grid = [parse_grid(g) for g in (args.grid or [])]
    zipped = [parse_grid(z, "--zip") for z in (args.zip or [])]
    if args.start_sets is not None:
        zipped += start_set_columns(args.start_sets, [n for n, _ in grid + zipped])
    if not grid and not zipped:
        raise SweepError("give at least one --grid NAME=SPEC (or --zip NAME=LIST)")
    if args.workers is not None and args.workers < 1:
        raise SweepError(f"--workers {args.workers} must be >= 1")
    overrides = list(args.set or [])
    if args.duration is not None:
        overrides.append(f"sim.duration={args.duration!r}")
    out = new_run_dir("sweep", args.out)
    log = (lambda *a, **k: None) if args.quiet else print
    rep = run_sweep(grid, out, scenario_file=args.scenario, overrides=overrides, repeats=args.repeats,
                    scheduler=args.scheduler, workers=args.workers, progress=not args.quiet, log=log,
                    zipped=zipped)
    wpm = f"{rep.walks_per_minute:.1f} walks/min" if rep.walks_per_minute else "-"
    first = f"{rep.first_result_s:.1f} s" if rep.first_result_s is not None else "-"
    timing = (f"; {rep.workers} workers, {wpm}, first result after {first} (cluster start "
              f"{rep.cluster_start_s:.1f} s)") if rep.ran else ""
    print(f"{out}: {rep.points} points: {rep.ran} ran, {rep.skipped} skipped (already in sweep.csv), "
          f"{rep.fell} fell, {rep.errors} errors{timing}")
    if rep.interrupted:
        print(f"interrupted: the finished points are in {out / 'sweep.csv'}; rerun the same command to resume",
              file=sys.stderr)
        return 130
    return 2 if rep.errors else 0


def add_parser(sub: "argparse._SubParsersAction[argparse.ArgumentParser]") -> argparse.ArgumentParser:
    """Register the `sweep` subcommand on the cli's subparsers."""
    s = sub.add_parser("sweep", help="run a grid of walks on Dask (local cluster by default)",
                       description=package_doc.split("\n\n")[0],
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    s.add_argument("--grid", action="append", metavar="NAME=SPEC",
                   help="a swept value: NAME as in walk --set (dy_AEP, Kp[1], sim.settle); SPEC a list "
                        "0,0.005,0.01 or a range start:stop:count (both ends included); repeatable (product)")
    s.add_argument("--zip", action="append", metavar="NAME=LIST",
                   help="values varied in lockstep with every other --zip (one dimension: the k-th walk takes "
                        "the k-th value of each), e.g. start phase sets: --zip start.LF=0.75,0.1 "
                        "--zip start.RF=0.25,0.6; repeatable")
    s.add_argument("--start-sets", type=int, metavar="N",
                   help="walk from the first N start phase sets of scenario.START_SETS (the basin check), "
                        "in lockstep with any --zip")
    s.add_argument("--scenario", type=Path, help="TOML scenario file (defaults: cosim/scenario/default_scenario.toml)")
    s.add_argument("--set", action="append", metavar="NAME=VALUE", help="a fixed override, as in walk --set")
    s.add_argument("--duration", type=float, help="simulated time per walk [s] (scenario sim.duration)")
    s.add_argument("--repeats", type=int, default=1,
                   help=f"walks per point; repeat r settles r x {SETTLE_STEP} s longer before t = 0 (default 1)")
    s.add_argument("--scheduler", metavar="ADDRESS",
                   help="an existing Dask scheduler (tcp://HOST:PORT) whose workers have the project installed")
    s.add_argument("--workers", type=int, help="local worker processes (default: one per core)")
    s.add_argument("--out", type=Path, help="output folder (default: a new folder under runs/); "
                                            "rerun into the same folder to resume")
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.set_defaults(func=cmd_sweep)
    return s

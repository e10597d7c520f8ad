"""The `tune` subcommand: arguments, DIR/study.toml, exit codes (see cosim.studies.tune)."""

import argparse
import os
import sys
import time
import tomllib
import warnings
from pathlib import Path
from typing import Any

from cosim import provenance
from cosim.scenario.sections import LEGACY_START_ORDER, TUNE_START_ORDER
from cosim.studies.tune import __doc__ as package_doc
from cosim.studies.tune.problem import TuneError, make_problem
from cosim.studies.tune.run import run_tune


def parse_int(text: str | int, flag: str, lo: int) -> int:
    """An integer argument of at least lo, or a TuneError naming the flag."""
    try:
        v = int(text)
    except (TypeError, ValueError):
        raise TuneError(f"{flag} {text!r}: not an integer") from None
    if v < lo:
        raise TuneError(f"{flag} {v}: must be >= {lo}")
    return v


class StartSetsOption(argparse.Action):
    """--start-sets N, or its deprecated spelling --starts N (warns); records the spelling given
    (start_sets_flag), which the errors name."""

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace, values: Any,
                 option_string: str | None = None) -> None:
        if option_string == "--starts":
            warnings.warn("cosim tune: --starts is deprecated; use --start-sets (as cosim sweep does)",
                          FutureWarning, stacklevel=2)
        setattr(namespace, self.dest, values)
        namespace.start_sets_flag = option_string


SPEC_FILE = "study.toml"   # DIR/study.toml: the study's command-line inputs, written at its first run


def spec_text(args: argparse.Namespace) -> str:
    """The study's inputs as TOML (DIR/study.toml), so `cosim tune --study DIR` alone reruns it."""
    def q(v: Any) -> str:
        return '"' + str(v).replace("\\", "\\\\").replace('"', '\\"') + '"'

    lines = ["# cosim tune: the inputs of this study; `python -m cosim tune --study DIR` (DIR = this",
             "# folder) resumes it with them, or grows it with --trials N", ""]
    lines.append("param = [" + ", ".join(q(p) for p in args.param) + "]")
    lines.append("set = [" + ", ".join(q(p) for p in (args.set or [])) + "]")
    lines.append(f"objective = {q(args.objective or 'fidelity')}")
    lines.append(f"trials = {int(args.trials or 20)}")
    lines.append(f"seed = {int(args.seed or 0)}")
    if int(args.starts or 1) > 1:
        lines.append(f"starts = {int(args.starts)}")
        lines.append(f"start_order = {list(TUNE_START_ORDER)}   # indices into cosim.scenario.model.START_SETS")
    if args.duration is not None:
        lines.append(f"duration = {float(args.duration)!r}")
    if args.scenario is not None:
        lines.append(f"scenario = {q(os.path.relpath(Path(args.scenario).resolve()))}")
    return "\n".join(lines + provenance.toml_lines()) + "\n"


def apply_spec(args: argparse.Namespace) -> bool:
    """Fill the arguments not given on the command line from DIR/study.toml; whether it exists
    (a study is one command: `--study DIR` alone resumes it)."""
    path = Path(args.study) / SPEC_FILE
    if not path.is_file():
        return False
    try:
        spec = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as e:
        raise TuneError(f"{path} is not valid TOML: {e}") from None
    unknown = set(spec) - {"param", "set", "objective", "trials", "seed", "duration", "scenario", "starts",
                           "start_order", "provenance"}
    if unknown:
        raise TuneError(f"{path}: unknown key(s) {', '.join(sorted(unknown))}")
    if not args.param:
        args.param = list(spec.get("param", []))
        args.set = list(spec.get("set", [])) + list(args.set or [])
        if args.objective is None:
            args.objective = spec.get("objective", "fidelity")
        if args.duration is None and "duration" in spec:
            args.duration = str(spec["duration"])
        if args.scenario is None and "scenario" in spec:
            args.scenario = Path(spec["scenario"])
        if args.starts is None and "starts" in spec:
            args.starts = str(spec["starts"])
    if "starts" in spec:        # a study.toml without start_order predates it: the legacy order
        args.start_order = tuple(spec.get("start_order", LEGACY_START_ORDER))
    if args.trials is None and "trials" in spec:
        args.trials = str(spec["trials"])
    if args.seed is None and "seed" in spec:
        args.seed = str(spec["seed"])
    return True


def cmd_tune(args: argparse.Namespace) -> int:
    """`cosim tune`: run (or resume) the study in --study DIR; the exit code (cosim.studies.tune).
    Bad arguments raise TuneError before anything runs."""
    if args.study is None:
        raise TuneError("give --study DIR (the study lives in DIR/study.db)")
    had_spec = apply_spec(args)
    args.objective = args.objective or "fidelity"
    args.trials = args.trials if args.trials is not None else "20"
    args.seed = args.seed if args.seed is not None else "0"
    trials = parse_int(args.trials, "--trials", 1)
    seed = parse_int(args.seed, "--seed", 0)
    flag = getattr(args, "start_sets_flag", None) or "--start-sets"
    starts = parse_int(args.starts, flag, 1) if args.starts is not None else 1
    workers = parse_int(args.workers, "--workers", 1) if args.workers is not None else None
    overrides = list(args.set or [])
    if args.duration is not None:
        try:
            d = float(args.duration)
        except ValueError:
            raise TuneError(f"--duration {args.duration!r}: not a number") from None
        overrides.append(f"sim.duration={d!r}")
    order = getattr(args, "start_order", None) or TUNE_START_ORDER
    try:
        order = tuple(int(k) for k in order)
    except (TypeError, ValueError):
        raise TuneError(f"start_order {order!r}: expected a list of integers") from None
    problem = make_problem(args.param or [], args.objective, args.scenario, overrides, starts=starts,
                           start_order=order, starts_flag=flag)
    log = (lambda *a, **k: None) if args.quiet else print
    if not had_spec:
        Path(args.study).mkdir(parents=True, exist_ok=True)
        (Path(args.study) / SPEC_FILE).write_text(spec_text(args))
    t0 = time.perf_counter()
    rep = run_tune(problem, args.study, trials, seed=seed, scheduler=args.scheduler, workers=workers,
                   progress=not args.quiet, log=log)
    params = (rep.best_params or {}).items()
    best = (f"best trial {rep.best_trial}: {problem.objective.spec} = {rep.best_value:.4g} at "
            + ", ".join(f"{n} = {v:.4g}" if isinstance(v, float) else f"{n} = {v}" for n, v in params)
            if rep.best_trial is not None else "no completed trial")
    print(f"{rep.out}: {rep.trials} trials in the study ({rep.ran} ran now on {rep.workers} workers, {rep.fell} fell, "
          f"{rep.errors} errors, {time.perf_counter() - t0:.0f} s); {best}")
    if rep.interrupted:
        print(f"interrupted: rerun the same command to resume the study in {rep.out / 'study.db'}", file=sys.stderr)
        return 130
    return 2 if rep.errors else 0


def add_parser(sub: "argparse._SubParsersAction[argparse.ArgumentParser]") -> argparse.ArgumentParser:
    """Register the `tune` subcommand on the cli's subparsers."""
    s = sub.add_parser("tune", help="optimize scenario values with optuna on Dask (local cluster by default)",
                       description=package_doc.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    s.add_argument("--study", type=Path, metavar="DIR",
                   help="the study folder (DIR/study.db); its first run writes DIR/study.toml (the "
                        "inputs), so `--study DIR` alone resumes it")
    s.add_argument("--param", action="append", metavar="NAME=SPEC",
                   help="a tuned value: NAME as in walk --set (beta, Kp[1], plant.filter_tau); SPEC lo:hi, "
                        "lo:hi:log or a list a,b,c (categorical); repeatable")
    s.add_argument("--objective", metavar="NAME",
                   help="fidelity (default) or pattern=NAME (a gait template, e.g. lateral-sequence-walk)")
    s.add_argument("--trials", metavar="N", help="finished trials the study should hold (default 20, or "
                                                 "DIR/study.toml's)")
    s.add_argument("--seed", metavar="S", help="sampler seed (default 0, or DIR/study.toml's)")
    s.add_argument("--scenario", type=Path, help="TOML scenario file (defaults: cosim/scenario/default_scenario.toml)")
    s.add_argument("--set", action="append", metavar="NAME=VALUE", help="a fixed override, as in walk --set")
    s.add_argument("--duration", metavar="T", help="simulated time per walk [s] (scenario sim.duration)")
    s.add_argument("--start-sets", dest="starts", action=StartSetsOption, metavar="N",
                   help="walks per trial, from the first N start phase sets of scenario.START_SETS in the order "
                        "scenario.TUNE_START_ORDER (the all-in-phase set last) (1..5, "
                        "default 1: the scenario's own start); the objective is their mean plus a same_pattern "
                        "term (cosim/analysis/objectives.py)")
    s.add_argument("--starts", dest="starts", action=StartSetsOption, metavar="N",
                   help="deprecated spelling of --start-sets")
    s.add_argument("--scheduler", metavar="ADDRESS",
                   help="an existing Dask scheduler (tcp://HOST:PORT) whose workers have the project installed")
    s.add_argument("--workers", metavar="N", help="local worker processes (default: one per core)")
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.set_defaults(func=cmd_tune)
    return s

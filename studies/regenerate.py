#!/usr/bin/env python3
"""Rewrite what a tuner study's study.db determines: trials.csv and the plots (history.png,
importance.png, hildebrand.png), without running a walk and without touching study.db or
best.toml (best.toml is the best trial's scenario as it was walked; rewriting it would resolve
it against today's defaults).

    python studies/regenerate.py [STUDY_DIR ...]     (default: every studies/*/study.db)

A sweep's tables and plots are rewritten by rerunning its command (studies/README.md): the
points already in sweep.csv are not walked again.
"""

import shutil
import sys
import tempfile
from pathlib import Path

import optuna

from cosim.studies.tune.plots import make_plots
from cosim.studies.tune.store import write_trials_csv

HERE = Path(__file__).resolve().parent


def load_study(folder):
    """The study in folder/study.db, read from a copy (loading a study may write to its file)."""
    tmp = Path(tempfile.mkdtemp(prefix="study_"))
    shutil.copy(Path(folder) / "study.db", tmp / "study.db")
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    storage = optuna.storages.RDBStorage(f"sqlite:///{tmp / 'study.db'}")
    # the study's name: cosim.studies.tune.study.open_study's
    return optuna.load_study(study_name="cosim-tune", storage=storage), tmp


def regenerate(folder, out=None, plots=True, log=print):
    """trials.csv (and, plots=True, the plots) of the study in folder, written to out (default
    folder); the paths written."""
    out = Path(out or folder)
    study, tmp = load_study(folder)
    try:
        rows = write_trials_csv(study, out / "trials.csv")
        written = [out / "trials.csv"]
        if plots:
            written += make_plots(study, out, rows, log=log)
        return written
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def main(argv=None):
    folders = [Path(a) for a in (sys.argv[1:] if argv is None else argv)] or sorted(
        p.parent for p in HERE.glob("*/study.db"))
    for folder in folders:
        if not (folder / "study.db").is_file():
            print(f"{folder}: no study.db", file=sys.stderr)
            return 2
        print(f"{folder}: " + ", ".join(p.name for p in regenerate(folder)))
    return 0


if __name__ == "__main__":
    sys.exit(main())

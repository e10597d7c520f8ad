"""Running a study (cosim.studies.tune): ask/tell on the client, each trial's walks on the Dask
workers (cosim.studies.cluster), each trial told with its objective as its walks finish."""

import contextlib
from collections.abc import Hashable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import optuna
from dask.distributed import Client, as_completed
from optuna.trial import TrialState
from tqdm import tqdm

from cosim.analysis.objectives import offsets
from cosim.scenario.errors import ScenarioError
from cosim.studies.cluster import Cluster, Log, Result, open_cluster, outcome
from cosim.studies.store import write_walk
from cosim.studies.tune.plots import make_plots
from cosim.studies.tune.problem import Problem, scenario_tables
from cosim.studies.tune.store import figures, write_best, write_trials_csv
from cosim.studies.tune.study import any_complete, finished, open_study, recover


@dataclass
class TuneReport:
    """What a run of the study did, and the study's best trial at its end."""

    out: Path
    trials: int = 0          # finished trials in the study at the end
    ran: int = 0             # trials evaluated now
    errors: int = 0          # trials failed now by an error
    fell: int = 0            # walks that fell among those run now
    workers: int = 0
    best_value: float | None = None
    best_trial: int | None = None
    best_params: dict[str, Any] | None = None
    interrupted: bool = False
    plots: list[Path] = field(default_factory=list)


def run_tune(problem: Problem, out: str | Path, trials: int, seed: int = 0, scheduler: str | None = None,
             workers: int | None = None, client: Client | None = None, fmu_path: str | Path | None = None,
             progress: bool = True, log: Log = print) -> TuneReport:
    """Run (or resume) the study in out until it holds `trials` finished trials; interrupted,
    the trials in flight are failed to run again on the next resume."""
    out = Path(out)
    study = open_study(out, problem, seed)
    recover(study)
    report = TuneReport(out=out)
    todo = trials - len(finished(study))
    run = _Trials(study, problem, out, report)
    try:
        if todo > 0:
            with open_cluster(scheduler, workers, client, fmu_path, log) as cluster, \
                    _progress_bar(progress, todo) as bar:
                report.workers, run.bar = cluster.workers, bar
                run.evaluate(cluster, todo)
    except KeyboardInterrupt:
        report.interrupted = True
        run.fail_in_flight()
    return _finish(study, problem, out, report, log)


@contextlib.contextmanager
def _progress_bar(progress: bool, total: int) -> Iterator[tqdm | None]:
    bar = tqdm(total=total, unit="trial", desc="tune", dynamic_ncols=True) if progress else None
    try:
        yield bar
    finally:
        if bar is not None:
            bar.close()


class _Trials:
    """The client's ask/tell loop: one walk per worker in flight, the next trial asked with
    the results told so far; each trial told, and DIR's files rewritten, as its walks finish."""

    def __init__(self, study: optuna.Study, problem: Problem, out: Path, report: TuneReport) -> None:
        self.study, self.problem, self.out, self.report = study, problem, out, report
        self.bar: tqdm | None = None
        self.in_flight: dict[Hashable, tuple[optuna.Trial, int]] = {}   # future key -> (trial, start index)
        self.pending: dict[int, list[Result | None]] = {}         # trial number -> its walks' results
        self.asked = 0

    def evaluate(self, cluster: Cluster, todo: int) -> None:
        """Ask and evaluate `todo` trials on the cluster."""
        queue = as_completed()
        self._submit(cluster, queue, todo)
        for f in queue:
            trial, k = self.in_flight.pop(f.key)
            walks = self.pending[trial.number]
            walks[k] = outcome(f)
            done = [r for r in walks if r is not None]
            if len(done) == len(walks):
                del self.pending[trial.number]
                self._conclude_trial(trial, done)
                self._submit(cluster, queue, todo)

    def _submit(self, cluster: Cluster, queue: as_completed, todo: int) -> None:
        """Ask trials and submit their walks until every worker has one (a trial whose values
        the scenario rejects is failed at once, and counts)."""
        while self.asked < todo and len(self.in_flight) < max(1, self.report.workers):
            trial = self.study.ask(self.problem.space)
            self.asked += 1
            try:
                scs = [self.problem.scenario(trial.params, k) for k in range(self.problem.starts)]
            except ScenarioError as e:
                self.report.errors += 1
                self._tell(trial, status=f"error: {e}", state=TrialState.FAIL)
                continue
            self.pending[trial.number] = [None] * len(scs)
            for k, sc in enumerate(scs):
                f = cluster.submit(f"trial-{trial.number}-{k}", scenario_tables(sc))
                self.in_flight[f.key] = (trial, k)
                queue.add(f)

    def _conclude_trial(self, trial: optuna.Trial, done: list[Result]) -> None:
        """Tell a trial whose walks all finished: its objective, or failed (to run again) when
        a walk's task failed."""
        self.report.ran += 1
        worker = " ".join(sorted({r.get("worker", "") for r in done} - {""}))
        bad = [r for r in done if r["summary"] is None]
        if bad:
            self.report.errors += 1
            self._tell(trial, status=bad[0]["status"], worker=worker, state=TrialState.FAIL, extra={"rerun": True})
            return
        sums = [r["summary"] for r in done]
        objective = self.problem.objective
        value, terms, missing = objective(sums[0]) if len(sums) == 1 else objective.over_starts(sums)
        self.report.fell += sum(bool(sm.get("fell")) for sm in sums)
        extra = {f"shortfall_{n}": v for n, v in terms.items()}
        extra.update(figures=figures(sums[0]), missing=missing)
        if len(sums) > 1:
            extra["start_values"] = [objective(sm)[0] for sm in sums]
            extra["start_offsets"] = [offsets(sm) for sm in sums]
        self._tell(trial, value, sums, done[0]["status"], worker, extra=extra)

    def _tell(self, trial: optuna.Trial, value: float | None = None, summaries: list[dict] | None = None,
              status: str = "", worker: str = "", state: TrialState = TrialState.COMPLETE,
              extra: dict[str, Any] | None = None) -> None:
        """Tell the study, write the trial's summaries (trials/<n>/[start-<k>/]summary.json),
        trials.csv and best.toml; advance the bar."""
        trial.set_user_attr("status", status)
        trial.set_user_attr("worker", worker)
        for k, v in (extra or {}).items():
            trial.set_user_attr(k, v)
        if state == TrialState.COMPLETE:
            self.study.tell(trial, value)
        else:
            self.study.tell(trial, state=state)
        for i, sm in enumerate(summaries or []):        # one summary per start set
            write_walk(self.out / "trials" / str(trial.number) / (f"start-{i}" if i else ""), sm)
        write_trials_csv(self.study, self.out / "trials.csv")
        write_best(self.study, self.problem, self.out / "best.toml")
        if self.bar is not None:
            self.bar.update(1)
            best = f"{self.study.best_value:.3g}" if any_complete(self.study) else "-"
            self.bar.set_postfix(best=best, errors=self.report.errors, refresh=False)

    def fail_in_flight(self) -> None:
        """The trials cut off by an interrupt: failed, marked to run again."""
        for trial in {t.number: t for t, _ in self.in_flight.values()}.values():
            trial.set_user_attr("status", "interrupted")
            trial.set_user_attr("rerun", True)
            self.study.tell(trial, state=TrialState.FAIL)


def _finish(study: optuna.Study, problem: Problem, out: Path, report: TuneReport, log: Log) -> TuneReport:
    """The report's end figures, best.toml, trials.csv and, not interrupted, the plots."""
    report.trials = len(finished(study))
    best = write_best(study, problem, out / "best.toml")
    if best is not None:
        report.best_value, report.best_trial, report.best_params = best.value, best.number, dict(best.params)
    rows = write_trials_csv(study, out / "trials.csv")
    if not report.interrupted:
        try:
            report.plots = make_plots(study, out, rows, log=log)
        except KeyboardInterrupt:           # the study is complete and saved; only plots are missing
            report.interrupted = True
    return report

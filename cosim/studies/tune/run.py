"""Running a study (cosim.studies.tune): ask/tell on the client, each trial's walks on the Dask
workers (cosim.studies.sweep.run_point), each told with its objective as it finishes."""

import contextlib
import uuid
from dataclasses import dataclass, field
from pathlib import Path

from dask.distributed import as_completed
from optuna.trial import TrialState
from tqdm import tqdm

from cosim.analysis.objectives import offsets
from cosim.output.results import write_summary
from cosim.scenario.model import ScenarioError
from cosim.studies.sweep import connect, fmu_payload, run_point
from cosim.studies.tune.plots import make_plots
from cosim.studies.tune.problem import scenario_tables
from cosim.studies.tune.store import figures, write_best, write_trials_csv
from cosim.studies.tune.study import any_complete, finished, open_study, recover


@dataclass
class TuneReport:
    out: Path
    trials: int = 0          # finished trials in the study at the end
    ran: int = 0             # trials evaluated now
    errors: int = 0          # trials failed now by an error
    fell: int = 0            # walks that fell among those run now
    workers: int = 0
    best_value: float = None
    best_trial: int = None
    best_params: dict = None
    interrupted: bool = False
    plots: list = field(default_factory=list)


def run_tune(problem, out, trials, seed=0, scheduler=None, workers=None, client=None, fmu_path=None,
             progress=True, log=print):
    """Run (or resume) the study in out until it holds `trials` finished trials."""
    out = Path(out)
    study = open_study(out, problem, seed)
    recover(study)
    report = TuneReport(out=out)
    todo = trials - len(finished(study))
    own, bar, in_flight, pending = [], None, {}, {}

    def tell(trial, value=None, summary=None, status="", worker="", state=TrialState.COMPLETE, extra=None):
        trial.set_user_attr("status", status)
        trial.set_user_attr("worker", worker)
        for k, v in (extra or {}).items():
            trial.set_user_attr(k, v)
        if state == TrialState.COMPLETE:
            study.tell(trial, value)
        else:
            study.tell(trial, state=state)
        for k, sm in enumerate(summary or []):        # one summary per start set
            d = out / "trials" / str(trial.number) / (f"start-{k}" if k else "")
            d.mkdir(parents=True, exist_ok=True)
            write_summary(d / "summary.json", sm)
        write_trials_csv(study, out / "trials.csv")
        write_best(study, problem, out / "best.toml")
        if bar is not None:
            bar.update(1)
            best = f"{study.best_value:.3g}" if any_complete(study) else "-"
            bar.set_postfix(best=best, errors=report.errors, refresh=False)

    try:
        if todo > 0:
            sha, data = fmu_payload(fmu_path, log)
            if client is None:
                client, cluster = connect(scheduler, workers)
                own = [client] + ([cluster] if cluster is not None else [])
            report.workers = len(client.scheduler_info()["workers"])
            data_f = None
            if progress:
                bar = tqdm(total=todo, unit="trial", desc="tune", dynamic_ncols=True)
            asked = 0
            ac = as_completed()

            def submit():
                nonlocal asked, data_f
                while asked < todo and len(in_flight) < max(1, report.workers):
                    trial = study.ask(problem.space)
                    asked += 1
                    try:
                        scs = [problem.scenario(trial.params, k) for k in range(problem.starts)]
                    except ScenarioError as e:
                        report.errors += 1
                        tell(trial, status=f"error: {e}", state=TrialState.FAIL)
                        continue
                    if data_f is None or data_f.status != "finished":
                        # (again if a dead worker took the scattered bytes with it: the next
                        # trials would all be cancelled for lost dependencies)
                        data_f = client.scatter(data, broadcast=True, hash=False)
                    pending[trial.number] = [None] * len(scs)
                    for k, sc in enumerate(scs):
                        f = client.submit(run_point, f"trial-{trial.number}-{k}", scenario_tables(sc), sha, data_f,
                                          key=f"trial-{trial.number}-{k}-{uuid.uuid4().hex[:8]}", retries=0)
                        in_flight[f.key] = (trial, k)
                        ac.add(f)

            submit()
            for f in ac:
                trial, k = in_flight.pop(f.key)
                try:
                    res = f.result()
                except KeyboardInterrupt:
                    raise
                except BaseException as e:  # noqa: BLE001 -- KilledWorker, cancelled: an errored trial
                    res = {"summary": None, "status": f"error: {type(e).__name__}: {e}", "worker": ""}
                f.release()
                done = pending[trial.number]
                done[k] = res
                if any(r is None for r in done):
                    continue
                del pending[trial.number]
                report.ran += 1
                worker = " ".join(sorted({r.get("worker", "") for r in done} - {""}))
                bad = [r for r in done if r["summary"] is None]
                if bad:
                    report.errors += 1
                    tell(trial, status=bad[0]["status"], worker=worker, state=TrialState.FAIL,
                         extra={"rerun": True})
                else:
                    sums = [r["summary"] for r in done]
                    if len(sums) == 1:
                        value, terms, missing = problem.objective(sums[0])
                    else:
                        value, terms, missing = problem.objective.over_starts(sums)
                    report.fell += sum(bool(sm.get("fell")) for sm in sums)
                    extra = {f"shortfall_{n}": v for n, v in terms.items()}
                    extra.update(figures=figures(sums[0]), missing=missing)
                    if len(sums) > 1:
                        extra["start_values"] = [problem.objective(sm)[0] for sm in sums]
                        extra["start_offsets"] = [offsets(sm) for sm in sums]
                    tell(trial, value, sums, done[0]["status"], worker, extra=extra)
                submit()
    except KeyboardInterrupt:
        report.interrupted = True
        for trial in {t.number: t for t, _ in in_flight.values()}.values():
            trial.set_user_attr("status", "interrupted")
            trial.set_user_attr("rerun", True)
            study.tell(trial, state=TrialState.FAIL)
    finally:
        if bar is not None:
            bar.close()
        for obj in own:                       # the client and the cluster made here
            with contextlib.suppress(Exception):
                obj.close()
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


"""Tuning on Dask: python -m cosim tune --study DIR --param NAME=SPEC [...] [--objective NAME]

An optuna study (TPE sampler, SQLite storage DIR/study.db) over named scenario values,
each trial one walk (or, with --starts N, N walks from the first N start phase sets of
scenario.START_SETS in the order scenario.TUNE_START_ORDER, recorded in study.toml as
start_order, scored together: the basin of the pattern): the same code path as `cosim sweep` (Scenario.load(scenario_file,
overrides, robot.l) on the client, sweep.run_point on a worker with the worker's cached
FMU extraction), on the same cluster (a LocalCluster of one single-threaded worker
process per core by default, --workers N, or --scheduler tcp://HOST:PORT).

- NAME is a scenario value as in `walk --set`: an FMU parameter name (beta, T_sw, Kp[1])
  or a dotted path (plant.filter_tau, sim.comm_step, robot.hip_y where the scenario has
  it).  SPEC: `lo:hi` (uniform), `lo:hi:log` (log-uniform; lo > 0), or a list `1,2,4`
  (categorical).  A range over a value whose default is an integer (plant.substeps) is
  an integer range.  --set NAME=VALUE fixes a value, --scenario FILE and --duration set
  the base scenario.
- The objective (--objective, cosim/objectives.py): `fidelity` (default; 0 = every
  target of issue 16 met, 7 = a fall) or `pattern=NAME` (distance to a gait template +
  fidelity).  Each trial's per-target shortfalls are its user attrs shortfall_<target>;
  with --starts N the objective is the mean over the N walks plus same_pattern, each
  walk's value in trials.csv's start_values and its summary in trials/<n>/start-<k>/.
- Parallelism: ask/tell on the client, one trial per worker in flight, each told as it
  finishes; the next trial is asked with the results told so far (TPE with the
  constant liar for the ones in flight).  The sampler is seeded with --seed + the number
  of trials already in the study, so a study is reproducible given the same seed and the
  same completion order (with one worker it is; with several the order of the finishes,
  and so the trials asked after the first ones, can differ from run to run).
- DIR/study.toml: the study's inputs (--param, --set, --objective, --trials, --seed,
  --duration, --scenario), written at its first run; `cosim tune --study DIR` alone then
  reruns or resumes it with them (a study is one command), --trials N grows it.
- Resuming: the study (DIR/study.db) keeps every trial; rerunning the command runs
  trials until the study holds --trials finished ones (a larger --trials grows it).  The
  search space, objective and base scenario (scenario file text, --set, --duration) are
  stored as study user attrs; a resume with different ones is an error (start another
  DIR).  Trials cut off by an interrupt (or left running by a killed run) and trials
  whose task failed are marked failed and do not count; a rerun evaluates their values
  again first.  Trials whose values the scenario rejects are failed and count.
- Outputs in DIR, rewritten as trials finish: study.db, trials.csv (one row per trial:
  params, objective, shortfalls, the main figures), trials/<number>/summary.json,
  best.toml (the best trial's full scenario: `cosim walk --scenario DIR/best.toml`), and
  at the end history.png (optimization history), importance.png (parameter importance,
  once >= 2 trials completed with more than one distinct value) and hildebrand.png
  (cosim.plots.hildebrand_plot of the trials, where that function exists).

Exit codes: 0 the study holds --trials finished trials and none errored now; 2 some
trials errored now (the scenario rejected the values, or the task failed: trials.csv
says which); 3 invalid arguments, scenario, search space, or a mismatch with the stored study
(nothing was run); 130 interrupted (rerun the same command to resume).
"""

import argparse
import contextlib
import csv
import hashlib
import json
import math
import os
import sys
import time
import tomllib
import uuid
import warnings
from dataclasses import dataclass, field
from pathlib import Path

from . import named_scenarios, provenance
from .objectives import Objective, ObjectiveError, offsets
from .scenario import LEGACY_START_ORDER, LEGS, START_SETS, TUNE_START_ORDER, Scenario, ScenarioError
from .sweep import connect, fmu_payload, run_point

N_STARTUP = 8         # random trials before TPE models the results
LEG_FIGURES = ("duty_factor", "stride_length_m", "phase_offset", "phase_coherence")
FIGURES = ("mean_speed_mps", "nominal_speed_mps", "heading_change_deg_per_60s", "fell", "gait", "limb_phase",
           "limb_phase_coherence", "duty_factor_hind", "hildebrand_gait", "min_speed_moving_mean_mps",
           "wall_time_s")


class TuneError(ScenarioError):
    """Invalid tune arguments or a mismatch with the stored study; nothing was run."""


# ---------------------------------------------------------------------------- search space
def _literal(text, what):
    try:
        v = tomllib.loads(f"v = {text.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        v = text.strip()
    if isinstance(v, float) and not math.isfinite(v):
        raise TuneError(f"{what}: {text.strip()!r} is not a finite number")
    return v


def _is_number(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _knows(base, name):
    return base.knows(name) if hasattr(base, "knows") else name in base.flat()


def _tables(sc):
    """The scenario as the plain nested tables run_point and best.toml take."""
    return sc.to_tables() if hasattr(sc, "to_tables") else sc.values


def parse_param(spec, base):
    """'NAME=SPEC' -> (name, optuna distribution); base: the base Scenario."""
    from optuna.distributions import CategoricalDistribution, FloatDistribution, IntDistribution

    what = f"--param {spec!r}"
    if "=" not in spec:
        raise TuneError(f"{what}: expected NAME=SPEC (SPEC: lo:hi, lo:hi:log or a,b,c)")
    name, body = (s.strip() for s in spec.split("=", 1))
    if not name or not body:
        raise TuneError(f"{what}: expected NAME=SPEC (SPEC: lo:hi, lo:hi:log or a,b,c)")
    if not _knows(base, name):
        raise TuneError(f"{what}: unknown scenario value {name!r} (known: an FMU parameter name such as "
                        f"beta, T_sw, Kp[1], or a dotted path such as plant.filter_tau, sim.comm_step)")
    if ":" in body:
        parts = [p.strip() for p in body.split(":")]
        log = len(parts) == 3 and parts[2] == "log"
        if len(parts) not in (2, 3) or (len(parts) == 3 and not log):
            raise TuneError(f"{what}: a range is lo:hi or lo:hi:log")
        lo, hi = (_literal(p, what) for p in parts[:2])
        if not (_is_number(lo) and _is_number(hi)):
            raise TuneError(f"{what}: the range ends must be numbers")
        if not lo < hi:
            raise TuneError(f"{what}: lo {lo} must be < hi {hi}")
        if log and lo <= 0:
            raise TuneError(f"{what}: a log range needs lo > 0")
        default = base.flat().get(name)
        if _is_number(default) and isinstance(default, int) and isinstance(lo, int) and isinstance(hi, int):
            return name, IntDistribution(lo, hi, log=log)
        return name, FloatDistribution(float(lo), float(hi), log=log)
    values = [_literal(v, what) for v in body.split(",")]
    if len(values) < 2:
        raise TuneError(f"{what}: a list needs at least 2 values (a fixed value is --set {name}=VALUE)")
    if any(v == "" for v in values):
        raise TuneError(f"{what}: an empty value in the list")
    if len({json.dumps(v) for v in values}) != len(values):
        raise TuneError(f"{what}: repeated values")
    return name, CategoricalDistribution(values)


def _toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return repr(v)


def overrides_for(params):
    return [f"{n}={_toml_value(v)}" for n, v in params.items()]


@dataclass
class Problem:
    """What a study optimizes: the space, the objective and the base scenario."""
    space: dict                      # name -> optuna distribution, in --param order
    objective: Objective
    scenario_file: Path = None
    overrides: list = field(default_factory=list)
    segment_lengths: tuple = None
    starts: int = 1                  # walks per trial, from the first `starts` sets of start_order
    start_order: tuple = TUNE_START_ORDER   # indices into scenario.START_SETS

    def definition(self):
        from optuna.distributions import distribution_to_json

        text = named_scenarios.path_of(self.scenario_file).read_text() if self.scenario_file is not None else None
        d = {"space": {n: json.loads(distribution_to_json(d)) for n, d in self.space.items()},
             "objective": self.objective.spec,
             "base": {"scenario_sha256": hashlib.sha256(text.encode()).hexdigest() if text else None,
                      "overrides": list(self.overrides)}}
        if self.starts > 1:
            d["starts"] = self.starts
            if tuple(self.start_order) != LEGACY_START_ORDER:    # (studies made before start_order)
                d["start_order"] = list(self.start_order)
        return d

    @property
    def start_sets(self):
        """The start phase sets a trial walks from (with starts > 1)."""
        return [START_SETS[k] for k in self.start_order[:self.starts]]

    def scenario(self, params, start=0):
        """The scenario of a trial's walk from its start-th start set (start 0 of a one-start
        study: the base scenario's own start phases)."""
        extra = [f"start.{leg}={v!r}" for leg, v in self.start_sets[start].items()] if self.starts > 1 else []
        return Scenario.load(self.scenario_file, list(self.overrides) + overrides_for(params) + extra,
                             self.segment_lengths)


def make_problem(params, objective="fidelity", scenario_file=None, overrides=(), segment_lengths=None, starts=1,
                 start_order=TUNE_START_ORDER):
    if sorted(start_order) != list(range(len(START_SETS))):
        raise TuneError(f"start_order {list(start_order)}: must order all of 0..{len(START_SETS) - 1} "
                        f"(indices into scenario.START_SETS)")
    if not 1 <= starts <= len(START_SETS):
        raise TuneError(f"--starts {starts}: must be between 1 and {len(START_SETS)} (scenario.START_SETS)")
    if starts > 1 and any(str(x).strip().startswith("start.") for x in list(params) + list(overrides)):
        raise TuneError(f"--starts {starts} sets the start phases itself: no --param/--set start.*")
    if segment_lengths is None:
        from .robot import load_robot
        segment_lengths = load_robot().l
    if not params:
        raise TuneError("give at least one --param NAME=SPEC")
    try:
        obj = Objective(objective)
    except ObjectiveError as e:
        raise TuneError(str(e)) from None
    base = Scenario.load(scenario_file, list(overrides), segment_lengths)
    space = {}
    for spec in params:
        name, dist = parse_param(spec, base)
        if name in space:
            raise TuneError(f"--param {name}: given twice")
        space[name] = dist
    return Problem(space, obj, Path(scenario_file) if scenario_file else None, list(overrides), segment_lengths,
                   starts, tuple(start_order))


# ---------------------------------------------------------------------------- the study
def _storage(out):
    from optuna.storages import RDBStorage
    return RDBStorage(f"sqlite:///{Path(out).resolve() / 'study.db'}")


def open_study(out, problem, seed=0):
    """Create the study in out/study.db, or load it and check it optimizes the same
    problem; the TPE sampler is seeded with seed + the trials already there."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    storage = _storage(out)
    name = "cosim-tune"
    defn = problem.definition()
    if name in optuna.study.get_all_study_names(storage):
        study = optuna.load_study(study_name=name, storage=storage)
        stored = study.user_attrs.get("definition")
        if stored != json.loads(json.dumps(defn)):
            diff = [k for k in defn if (stored or {}).get(k) != json.loads(json.dumps(defn[k]))]
            raise TuneError(f"{out / 'study.db'}: this study was made with another {', '.join(diff) or 'definition'} "
                            f"(stored: {json.dumps({k: (stored or {}).get(k) for k in diff})}); rerun it with the "
                            f"same --param/--objective/--scenario/--set/--duration, or use another --study DIR")
        n = len(study.trials)
        sampler = optuna.samplers.TPESampler(seed=seed + n, n_startup_trials=N_STARTUP)
        return optuna.load_study(study_name=name, storage=storage, sampler=sampler)
    study = optuna.create_study(study_name=name, storage=storage, direction="minimize",
                                sampler=optuna.samplers.TPESampler(seed=seed, n_startup_trials=N_STARTUP))
    study.set_user_attr("definition", defn)
    return study


def _recover(study):
    """Trials left RUNNING by a killed run are failed (status "interrupted"); the values
    of every trial to run again (interrupted, or its task failed) not yet requeued are
    enqueued to run first."""
    import optuna
    from optuna.trial import TrialState

    for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
        tr = optuna.trial.Trial(study, t._trial_id)
        tr.set_user_attr("status", "interrupted")
        tr.set_user_attr("rerun", True)
        study.tell(t.number, state=TrialState.FAIL)
    requeued = list(study.user_attrs.get("requeued", []))
    for t in study.get_trials(deepcopy=False, states=(TrialState.FAIL,)):
        if t.user_attrs.get("rerun") and t.number not in requeued:
            study.enqueue_trial(t.params)
            requeued.append(t.number)
    study.set_user_attr("requeued", requeued)


def finished(study):
    """Trials that count toward --trials: completed, or failed because the scenario
    rejected their values (not those interrupted or whose task failed: they run again)."""
    from optuna.trial import TrialState

    return [t for t in study.get_trials(deepcopy=False, states=(TrialState.COMPLETE, TrialState.FAIL))
            if not t.user_attrs.get("rerun")]


def figures(summary):
    """The main figures of a walk, flat (stored as the trial's user attr "figures")."""
    out = {k: summary.get(k) for k in FIGURES}
    for leg in LEGS:
        s = summary["legs"][leg]
        for c in LEG_FIGURES:
            out[f"{leg}_{c}"] = s.get(c)
        trig = s.get("liftoff_trigger")
        out[f"{leg}_liftoff_load"] = trig.get("load") if isinstance(trig, dict) else None
    out["footfall_order"] = "-".join(summary.get("footfall_order") or [])
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in out.items()}


# ---------------------------------------------------------------------------- outputs
def trial_rows(study):
    rows = []
    for t in study.get_trials(deepcopy=False):
        row = {"trial": t.number, "state": t.state.name, "value": t.value}
        row.update(t.params)
        row.update({k: v for k, v in t.user_attrs.items() if k.startswith("shortfall_")})
        row.update(t.user_attrs.get("figures", {}))
        if "start_values" in t.user_attrs:
            row["start_values"] = " ".join(f"{v:.4g}" for v in t.user_attrs["start_values"])
        row["missing"] = " ".join(t.user_attrs.get("missing", []))
        row["status"] = t.user_attrs.get("status", "")
        row["worker"] = t.user_attrs.get("worker", "")
        rows.append(row)
    return rows


def write_trials_csv(study, path):
    rows = trial_rows(study)
    header = []
    for r in rows:
        header += [k for k in r if k not in header]
    tmp = Path(path).with_suffix(".csv.tmp")
    with open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=header)
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if v is None else v) for k, v in r.items()})
    os.replace(tmp, path)
    return rows


def _toml_tables(values, prefix=""):
    scalars = [(k, v) for k, v in values.items() if not isinstance(v, dict)]
    lines = [f"[{prefix}]"] if prefix and scalars else []
    lines += [f"{k} = {_toml_value(v)}" for k, v in scalars]
    for k, v in values.items():
        if isinstance(v, dict):
            sub = _toml_tables(v, f"{prefix}.{k}" if prefix else k)
            lines += ([""] if lines else []) + sub
    return lines


def write_best(study, problem, path):
    """best.toml: the best trial's full resolved scenario; None if no trial completed."""
    from optuna.trial import TrialState

    done = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
    if not done:
        return None
    best = min(done, key=lambda t: (t.value, t.number))
    sc = problem.scenario(best.params)
    head = [f"# cosim tune: best trial {best.number} of {len(done)} completed, {problem.objective.spec} = "
            f"{best.value:.6g}",
            f"# tuned: {', '.join(f'{n} = {_toml_value(v)}' for n, v in best.params.items())}",
            "# use: python -m cosim walk --scenario best.toml", ""]
    Path(path).write_text("\n".join(head + _toml_tables(_tables(sc))) + "\n")
    return best


def make_plots(study, out, rows, log=print):
    """history.png, importance.png, hildebrand.png where they can be drawn; the list written."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import optuna
    from optuna.trial import TrialState

    out = Path(out)
    written = []
    done = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        def save(ax, name, size):
            ax.figure.set_size_inches(*size)
            ax.figure.tight_layout()
            ax.figure.savefig(out / name, dpi=100)
            plt.close(ax.figure)
            written.append(out / name)

        if done:
            save(optuna.visualization.matplotlib.plot_optimization_history(study), "history.png", (8, 5))
        varied = [n for n in study.user_attrs["definition"]["space"]
                  if len({json.dumps(t.params.get(n)) for t in done}) > 1]
        if len(done) >= 2 and varied:
            try:
                save(optuna.visualization.matplotlib.plot_param_importances(study), "importance.png", (8, 4))
            except (RuntimeError, ValueError, ZeroDivisionError) as e:
                log(f"no importance.png: {e}")
        else:
            log(f"no importance.png: it needs >= 2 completed trials with varied values ({len(done)} completed)")
    from . import plots
    if hasattr(plots, "hildebrand_plot"):
        pts = [{"limb_phase": r.get("limb_phase"), "duty_factor": r.get("duty_factor_hind"),
                "coherence": r.get("limb_phase_coherence"), "label": f"#{r['trial']}"}
               for r in rows if r["state"] == "COMPLETE"]
        try:
            plots.hildebrand_plot(pts, out / "hildebrand.png", title=f"cosim tune: {len(pts)} trials")
            written.append(out / "hildebrand.png")
        except Exception as e:  # noqa: BLE001 -- another helper's plot; the study's results stand
            log(f"no hildebrand.png: {type(e).__name__}: {e}")
    plt.close("all")
    return written


# ---------------------------------------------------------------------------- the client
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
    from optuna.trial import TrialState

    from .results import write_summary

    out = Path(out)
    study = open_study(out, problem, seed)
    _recover(study)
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
            best = f"{study.best_value:.3g}" if _any_complete(study) else "-"
            bar.set_postfix(best=best, errors=report.errors, refresh=False)

    try:
        if todo > 0:
            from dask.distributed import as_completed

            sha, data = fmu_payload(fmu_path, log)
            if client is None:
                client, cluster = connect(scheduler, workers)
                own = [client] + ([cluster] if cluster is not None else [])
            report.workers = len(client.scheduler_info()["workers"])
            data_f = None
            if progress:
                from tqdm import tqdm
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
                        f = client.submit(run_point, f"trial-{trial.number}-{k}", _tables(sc), sha, data_f,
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


def _any_complete(study):
    from optuna.trial import TrialState
    return bool(study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)))


# ---------------------------------------------------------------------------- the command
def _int(text, flag, lo):
    try:
        v = int(text)
    except (TypeError, ValueError):
        raise TuneError(f"{flag} {text!r}: not an integer") from None
    if v < lo:
        raise TuneError(f"{flag} {v}: must be >= {lo}")
    return v


SPEC_FILE = "study.toml"   # DIR/study.toml: the study's command-line inputs, written at its first run


def _spec_text(args):
    """The study's inputs as TOML (DIR/study.toml), so `cosim tune --study DIR` alone reruns it."""
    def q(v):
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
        lines.append(f"start_order = {list(TUNE_START_ORDER)}   # indices into cosim.scenario.START_SETS")
    if args.duration is not None:
        lines.append(f"duration = {float(args.duration)!r}")
    if args.scenario is not None:
        lines.append(f"scenario = {q(os.path.relpath(Path(args.scenario).resolve()))}")
    return "\n".join(lines + provenance.toml_lines()) + "\n"


def _apply_spec(args):
    """Fill the arguments not given on the command line from DIR/study.toml, if it exists."""
    import tomllib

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


def cmd_tune(args):
    if args.study is None:
        raise TuneError("give --study DIR (the study lives in DIR/study.db)")
    had_spec = _apply_spec(args)
    args.objective = args.objective or "fidelity"
    args.trials = args.trials if args.trials is not None else "20"
    args.seed = args.seed if args.seed is not None else "0"
    trials = _int(args.trials, "--trials", 1)
    seed = _int(args.seed, "--seed", 0)
    starts = _int(args.starts, "--starts", 1) if args.starts is not None else 1
    workers = _int(args.workers, "--workers", 1) if args.workers is not None else None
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
                           start_order=order)
    log = (lambda *a, **k: None) if args.quiet else print
    if not had_spec:
        Path(args.study).mkdir(parents=True, exist_ok=True)
        (Path(args.study) / SPEC_FILE).write_text(_spec_text(args))
    t0 = time.perf_counter()
    rep = run_tune(problem, args.study, trials, seed=seed, scheduler=args.scheduler, workers=workers,
                   progress=not args.quiet, log=log)
    best = (f"best trial {rep.best_trial}: {problem.objective.spec} = {rep.best_value:.4g} at "
            + ", ".join(f"{n} = {v:.4g}" if isinstance(v, float) else f"{n} = {v}" for n, v in rep.best_params.items())
            if rep.best_trial is not None else "no completed trial")
    print(f"{rep.out}: {rep.trials} trials in the study ({rep.ran} ran now on {rep.workers} workers, {rep.fell} fell, "
          f"{rep.errors} errors, {time.perf_counter() - t0:.0f} s); {best}")
    if rep.interrupted:
        print(f"interrupted: rerun the same command to resume the study in {rep.out / 'study.db'}", file=sys.stderr)
        return 130
    return 2 if rep.errors else 0


def add_parser(sub):
    """Register the `tune` subcommand on the cli's subparsers."""
    s = sub.add_parser("tune", help="optimize scenario values with optuna on Dask (local cluster by default)",
                       description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    s.add_argument("--study", type=Path, metavar="DIR", help="the study folder (DIR/study.db); its first run writes DIR/study.toml (the "
                        "inputs), so `--study DIR` alone resumes it")
    s.add_argument("--param", action="append", metavar="NAME=SPEC",
                   help="a tuned value: NAME as in walk --set (beta, Kp[1], plant.filter_tau); SPEC lo:hi, "
                        "lo:hi:log or a list a,b,c (categorical); repeatable")
    s.add_argument("--objective", metavar="NAME",
                   help="fidelity (default) or pattern=NAME (a gait template, e.g. lateral-sequence-walk)")
    s.add_argument("--trials", metavar="N", help="finished trials the study should hold (default 20, or "
                                                 "DIR/study.toml's)")
    s.add_argument("--seed", metavar="S", help="sampler seed (default 0, or DIR/study.toml's)")
    s.add_argument("--scenario", type=Path, help="TOML scenario file (defaults: cosim/default_scenario.toml)")
    s.add_argument("--set", action="append", metavar="NAME=VALUE", help="a fixed override, as in walk --set")
    s.add_argument("--duration", metavar="T", help="simulated time per walk [s] (scenario sim.duration)")
    s.add_argument("--starts", metavar="N",
                   help="walks per trial, from the first N start phase sets of scenario.START_SETS in the order "
                        "scenario.TUNE_START_ORDER (the all-in-phase set last) (1..5, "
                        "default 1: the scenario's own start); the objective is their mean plus a same_pattern "
                        "term (cosim/objectives.py)")
    s.add_argument("--scheduler", metavar="ADDRESS",
                   help="an existing Dask scheduler (tcp://HOST:PORT) whose workers have the project installed")
    s.add_argument("--workers", metavar="N", help="local worker processes (default: one per core)")
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.set_defaults(func=cmd_tune)
    return s

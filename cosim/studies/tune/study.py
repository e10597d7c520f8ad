"""The tuner's optuna study in DIR/study.db: created or loaded (checked against the problem),
trials left by an interrupted run recovered, the trials that count."""

import json
from pathlib import Path

import optuna
from optuna.storages import RDBStorage
from optuna.trial import FrozenTrial, TrialState

from cosim.studies.tune.problem import Problem, TuneError

N_STARTUP = 8         # random trials before TPE models the results


def study_storage(out: str | Path) -> RDBStorage:
    """The SQLite storage DIR/study.db."""
    return RDBStorage(f"sqlite:///{Path(out).resolve() / 'study.db'}")


def open_study(out: str | Path, problem: Problem, seed: int = 0) -> optuna.Study:
    """Create the study in out/study.db, or load it and check it optimizes the same
    problem; the TPE sampler is seeded with seed + the trials already there."""
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    storage = study_storage(out)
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


def recover(study: optuna.Study) -> None:
    """Trials left RUNNING by a killed run are failed (status "interrupted"); the values
    of every trial to run again (interrupted, or its task failed) not yet requeued are
    enqueued to run first."""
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


def finished(study: optuna.Study) -> list[FrozenTrial]:
    """Trials that count toward --trials: completed, or failed because the scenario
    rejected their values (not those interrupted or whose task failed: they run again)."""
    return [t for t in study.get_trials(deepcopy=False, states=(TrialState.COMPLETE, TrialState.FAIL))
            if not t.user_attrs.get("rerun")]


def any_complete(study: optuna.Study) -> bool:
    """Whether a trial of the study completed."""
    return bool(study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)))

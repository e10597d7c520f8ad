"""The tuner's outputs in DIR: each walk's main figures (a trial's user attr), trials.csv (drawn
from the study, rewritten whole: cosim.studies.store.rewrite_rows) and best.toml."""

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import optuna
from optuna.trial import FrozenTrial, TrialState

from cosim.studies.store import rewrite_rows
from cosim.studies.tune.problem import Problem, scenario_tables, toml_value
from lc_core.interface import LEGS

LEG_FIGURES = ("duty_factor", "stride_length_m", "phase_offset", "phase_coherence")
FIGURES = ("mean_speed_mps", "nominal_speed_mps", "heading_change_deg_per_60s", "fell", "gait", "limb_phase",
           "limb_phase_coherence", "duty_factor_hind", "hildebrand_gait", "min_speed_moving_mean_mps",
           "wall_time_s")


def figures(summary: Mapping[str, Any]) -> dict[str, Any]:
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


def trial_rows(study: optuna.Study) -> list[dict[str, Any]]:
    """trials.csv's rows: per trial its state, value, params, shortfalls, figures and status."""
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


def write_trials_csv(study: optuna.Study, path: str | Path) -> list[dict[str, Any]]:
    """trials.csv rewritten from the study (every column any trial has); its rows."""
    rows = trial_rows(study)
    header: list[str] = []
    for r in rows:
        header += [k for k in r if k not in header]
    rewrite_rows(path, header, rows)
    return rows


def toml_tables(values: Mapping[str, Any], prefix: str = "") -> list[str]:
    """Nested tables as TOML lines: the scalars under [prefix], then each sub-table."""
    scalars = [(k, v) for k, v in values.items() if not isinstance(v, dict)]
    lines = [f"[{prefix}]"] if prefix and scalars else []
    lines += [f"{k} = {toml_value(v)}" for k, v in scalars]
    for k, v in values.items():
        if isinstance(v, dict):
            sub = toml_tables(v, f"{prefix}.{k}" if prefix else k)
            lines += ([""] if lines else []) + sub
    return lines


def write_best(study: optuna.Study, problem: Problem, path: str | Path) -> FrozenTrial | None:
    """best.toml: the best trial's full resolved scenario; None if no trial completed."""
    done = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
    if not done:
        return None
    best = min(done, key=lambda t: (t.value, t.number))
    sc = problem.scenario(best.params)
    head = [f"# cosim tune: best trial {best.number} of {len(done)} completed, {problem.objective.spec} = "
            f"{best.value:.6g}",
            f"# tuned: {', '.join(f'{n} = {toml_value(v)}' for n, v in best.params.items())}",
            "# use: python -m cosim walk --scenario best.toml", ""]
    Path(path).write_text("\n".join(head + toml_tables(scenario_tables(sc))) + "\n")
    return best

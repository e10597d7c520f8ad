"""What a study optimizes (cosim.studies.tune): the search space parsed from --param specs, the
objective (cosim.analysis.objectives) and the base scenario, and the scenario of each trial's walk."""

import hashlib
import json
import math
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from optuna.distributions import (
    BaseDistribution,
    CategoricalDistribution,
    FloatDistribution,
    IntDistribution,
    distribution_to_json,
)

from cosim.analysis.objectives import Objective, ObjectiveError
from cosim.scenario import named as named_scenarios
from cosim.scenario.model import Scenario, ScenarioError
from cosim.scenario.sections import LEGACY_START_ORDER, START_SETS, TUNE_START_ORDER


class TuneError(ScenarioError):
    """Invalid tune arguments or a mismatch with the stored study; nothing was run."""


def literal(text: str, what: str) -> Any:
    """A --param value as TOML reads it (a bare word as text); a non-finite number is an error."""
    try:
        v = tomllib.loads(f"v = {text.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        v = text.strip()
    if isinstance(v, float) and not math.isfinite(v):
        raise TuneError(f"{what}: {text.strip()!r} is not a finite number")
    return v


def is_number(v: Any) -> bool:
    """An int or float, not a bool."""
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def knows(base: Any, name: str) -> bool:
    """Whether the base scenario has a value called name."""
    return base.knows(name) if hasattr(base, "knows") else name in base.flat()


def scenario_tables(sc: Any) -> dict[str, Any]:
    """The scenario as the plain nested tables run_point and best.toml take."""
    return sc.to_tables() if hasattr(sc, "to_tables") else sc.values


def parse_param(spec: str, base: Scenario) -> tuple[str, BaseDistribution]:
    """'NAME=SPEC' -> (name, optuna distribution); base: the base Scenario."""
    what = f"--param {spec!r}"
    if "=" not in spec:
        raise TuneError(f"{what}: expected NAME=SPEC (SPEC: lo:hi, lo:hi:log or a,b,c)")
    name, body = (s.strip() for s in spec.split("=", 1))
    if not name or not body:
        raise TuneError(f"{what}: expected NAME=SPEC (SPEC: lo:hi, lo:hi:log or a,b,c)")
    if not knows(base, name):
        raise TuneError(f"{what}: unknown scenario value {name!r} (known: an FMU parameter name such as "
                        f"beta, T_sw, Kp[1], or a dotted path such as plant.filter_tau, sim.comm_step)")
    if ":" in body:
        parts = [p.strip() for p in body.split(":")]
        log = len(parts) == 3 and parts[2] == "log"
        if len(parts) not in (2, 3) or (len(parts) == 3 and not log):
            raise TuneError(f"{what}: a range is lo:hi or lo:hi:log")
        lo, hi = (literal(p, what) for p in parts[:2])
        if not (is_number(lo) and is_number(hi)):
            raise TuneError(f"{what}: the range ends must be numbers")
        if not lo < hi:
            raise TuneError(f"{what}: lo {lo} must be < hi {hi}")
        if log and lo <= 0:
            raise TuneError(f"{what}: a log range needs lo > 0")
        default = base.flat().get(name)
        if is_number(default) and isinstance(default, int) and isinstance(lo, int) and isinstance(hi, int):
            return name, IntDistribution(lo, hi, log=log)
        return name, FloatDistribution(float(lo), float(hi), log=log)
    values = [literal(v, what) for v in body.split(",")]
    if len(values) < 2:
        raise TuneError(f"{what}: a list needs at least 2 values (a fixed value is --set {name}=VALUE)")
    if any(v == "" for v in values):
        raise TuneError(f"{what}: an empty value in the list")
    if len({json.dumps(v) for v in values}) != len(values):
        raise TuneError(f"{what}: repeated values")
    return name, CategoricalDistribution(values)


def toml_value(v: Any) -> str:
    """A value as TOML writes it (--set, best.toml)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    return repr(v)


def overrides_for(params: Mapping[str, Any]) -> list[str]:
    """A trial's params as NAME=VALUE overrides."""
    return [f"{n}={toml_value(v)}" for n, v in params.items()]


@dataclass
class Problem:
    """What a study optimizes: the space, the objective and the base scenario."""
    space: dict[str, BaseDistribution]   # name -> optuna distribution, in --param order
    objective: Objective
    scenario_file: Path | None = None
    overrides: list[str] = field(default_factory=list)
    starts: int = 1                  # walks per trial, from the first `starts` sets of start_order
    start_order: tuple[int, ...] = TUNE_START_ORDER   # indices into scenario.START_SETS

    def definition(self) -> dict[str, Any]:
        """What makes the study this one (space, objective, base scenario, starts): stored in
        study.db, compared on a resume."""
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
    def start_sets(self) -> list[dict[str, float]]:
        """The start phase sets a trial walks from (with starts > 1)."""
        return [START_SETS[k] for k in self.start_order[:self.starts]]

    def scenario(self, params: Mapping[str, Any], start: int = 0) -> Scenario:
        """The scenario of a trial's walk from its start-th start set (start 0 of a one-start
        study: the base scenario's own start phases)."""
        extra = [f"start.{leg}={v!r}" for leg, v in self.start_sets[start].items()] if self.starts > 1 else []
        return Scenario.load(self.scenario_file, list(self.overrides) + overrides_for(params) + extra)


def make_problem(params: Sequence[str], objective: str = "fidelity", scenario_file: str | Path | None = None,
                 overrides: Sequence[str] = (), starts: int = 1,
                 start_order: Sequence[int] = TUNE_START_ORDER, starts_flag: str = "--start-sets") -> Problem:
    """The Problem of the --param specs; starts_flag: the option that gave `starts`, named in errors."""
    if sorted(start_order) != list(range(len(START_SETS))):
        raise TuneError(f"start_order {list(start_order)}: must order all of 0..{len(START_SETS) - 1} "
                        f"(indices into scenario.START_SETS)")
    if not 1 <= starts <= len(START_SETS):
        raise TuneError(f"{starts_flag} {starts}: must be between 1 and {len(START_SETS)} (scenario.START_SETS)")
    if starts > 1 and any(str(x).strip().startswith("start.") for x in list(params) + list(overrides)):
        raise TuneError(f"{starts_flag} {starts} sets the start phases itself: no --param/--set start.*")
    if not params:
        raise TuneError("give at least one --param NAME=SPEC")
    try:
        obj = Objective(objective)
    except ObjectiveError as e:
        raise TuneError(str(e)) from None
    base = Scenario.load(scenario_file, list(overrides))
    space = {}
    for spec in params:
        name, dist = parse_param(spec, base)
        if name in space:
            raise TuneError(f"--param {name}: given twice")
        space[name] = dist
    return Problem(space, obj, Path(scenario_file) if scenario_file else None, list(overrides), starts,
                   tuple(start_order))


"""Robustness margins: how far each disturbance can go before the walk falls, stalls, or no
longer comes back to its pattern, found by bisection.

    cosim robustness [--scenario NAME|FILE ...] [--baseline] [--margin NAME ...] [--rounds N]
                     [--duration S] [--set ...] [--out DIR] [--workers N | --scheduler ADDRESS]

A margin is one value swept from 0 (the undisturbed walk) to its range's end (MARGINS):

    slope_up, slope_down    terrain slope [deg]           (the whole walk on the slope)
    step_up, step_down      a step at 0.5 m ahead [m]
    rough                   vertex height range of 3 m of rough ground from 0.5 m [m]
    push_lateral            impulse [N.s] of a 0.1 s push to the left at PUSH_TIME
    push_fore_aft           impulse [N.s] of a 0.1 s push forward at PUSH_TIME
    payload                 mass [kg] on the trunk's centre from the start

and four criteria, each with its own bisection (a walk passes or fails each):

    no_fall     the walk ends without falling;
    no_stall    and without stalling (it walks to the end);
    on_course   and at MIN_SPEED_RATIO of the nominal speed or more, its heading changing by
                at most MAX_HEADING deg per 60 s;
    locked      and (no fall, no stall) its pattern comes back: after a push (summary pushes[0]) or after the
                trunk reaches a step (summary terrain) within RELOCK_CYCLES cycles, else
                (slope, rough, payload) its last END_WINDOW cycles are locked; in both cases
                in the pattern of the undisturbed walk (value 0).

The margin of a criterion is the largest value of the ROUNDS-step bisection that passes
(0 when the undisturbed walk itself fails; the range's end, marked "at_least", when it
passes).  Every walk is an ordinary `cosim walk` on a Dask worker (cosim.studies.cluster:
local by default); each is appended to DIR/robustness.csv as it ends (cosim.studies.store),
and a rerun into the same DIR reuses the walks already there (resumable).  --baseline adds, for each scenario,
the timed baseline (ablation.timed_transitions: the oscillator alone, f_n ignored) on the
same cases.  Writes robustness.csv, robustness.json (the margins) and robustness.png.
"""

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cosim.analysis.recovery import RELOCK_CYCLES
from cosim.scenario.model import Scenario, ScenarioError
from cosim.studies.store import Row, RowStore

PUSH_TIME = 8.0          # s, when the pushes start
PUSH_DURATION = 0.1      # s
TERRAIN_AT = 0.5         # m ahead: where a step or the rough ground begins
ROUGH_LENGTH = 3.0       # m
ROUNDS = 5               # bisection steps: resolution = range / 2**ROUNDS
CRITERIA = ("no_fall", "no_stall", "on_course", "locked")
MIN_SPEED_RATIO = 0.7    # on_course: mean speed at least this share of the nominal L_str (1 - beta) / (beta T_sw)
MAX_HEADING = 5.0        # on_course: |heading change| at most this [deg per 60 s]
BASELINE = " (timed baseline)"
UNDISTURBED = "none"     # the margin name of a label's undisturbed walk (value 0, shared by all margins)
CSV_COLUMNS = ("label", "margin", "value", "status", "fell", "stalled", "pattern", "locked_after",
               "cycles_to_relock", "speed_ratio", "heading_deg_per_60s", "no_fall", "no_stall", "on_course",
               "locked")
CSV_NAME = "robustness.csv"
WalkKey = tuple[str, str, float]            # (label, margin or UNDISTURBED, value)
Variant = tuple[str, Any, list[str]]        # (label, scenario file or name or None, extra --set values)


@dataclass(frozen=True)
class Margin:
    """One disturbance swept from 0 to hi, and the --set values that apply it."""

    name: str
    unit: str
    hi: float            # the range's end (the range starts at 0)
    kind: str            # "terrain", "push", "payload"
    description: str

    def overrides(self, v: float, at: float | None = None) -> list[str]:
        """The --set values of the walk at value v (0: the undisturbed walk); at: when a push
        starts [s] (default PUSH_TIME) or where a step or rough ground begins [m] (default
        TERRAIN_AT)."""
        if v == 0.0:
            return []
        if self.kind == "terrain":
            name, _, way = self.name.partition("_")
            if name == "slope":
                return ['terrain.kind="slope"', f'terrain.direction="{way}"', f"terrain.angle_deg={v!r}"]
            where = TERRAIN_AT if at is None else at
            if name == "step":
                return ['terrain.kind="step"', f'terrain.direction="{way}"', f"terrain.height={v!r}",
                        f"terrain.position={where!r}"]
            return ['terrain.kind="rough"', f"terrain.height_range={v!r}", f"terrain.position={where!r}",
                    f"terrain.length={ROUGH_LENGTH!r}"]
        if self.kind == "push":
            f = v / PUSH_DURATION
            force = f"[0, {f!r}, 0]" if self.name == "push_lateral" else f"[{f!r}, 0, 0]"
            start = PUSH_TIME if at is None else at
            return [f"push=[{{time = {start!r}, duration = {PUSH_DURATION!r}, force = {force}}}]"]
        return [f"payload.mass={v!r}"]


MARGINS = {m.name: m for m in (
    Margin("slope_up", "deg", 12.0, "terrain", "steepest slope up"),
    Margin("slope_down", "deg", 12.0, "terrain", "steepest slope down"),
    Margin("step_up", "m", 0.06, "terrain", "highest step up"),
    Margin("step_down", "m", 0.06, "terrain", "highest step down"),
    Margin("rough", "m", 0.04, "terrain", "roughest ground (vertex height range)"),
    Margin("push_lateral", "N.s", 8.0, "push", "largest lateral push"),
    Margin("push_fore_aft", "N.s", 8.0, "push", "largest fore-aft push"),
    Margin("payload", "kg", 4.0, "payload", "heaviest payload"),
)}


class RobustnessError(ScenarioError):
    """Bad arguments (an unknown margin, ...); the command exits 3."""


def judge(summary: Mapping[str, Any], base_pattern: str | None) -> dict[str, Any]:
    """{criterion: passed} and the figures behind them, for one walk's summary; base_pattern:
    the undisturbed walk's, which the pattern must come back to."""
    fell, stalled = bool(summary["fell"]), bool(summary.get("stalled"))
    event = None                    # what the pattern must come back after: a push, the terrain's start
    if summary["pushes"]:
        event = summary["pushes"][0]
    elif summary["terrain"].get("reached_at_s") is not None:
        event = summary["terrain"]
    if event is not None:
        after, k = event["pattern_after"], event["cycles_to_relock"]
        locked = k is not None and k <= RELOCK_CYCLES and after == base_pattern
    else:                           # the undisturbed walk, a slope, a payload: how the walk ends
        after, k = (summary["end_pattern"] if summary["end_locked"] else None), None
        locked = summary["end_locked"] and after == base_pattern
    nominal = summary["nominal_speed_mps"]
    speed = summary["mean_speed_mps"] / nominal if nominal else None
    heading = summary.get("heading_change_deg_per_60s")
    walks = not fell and not stalled
    on_course = walks and speed is not None and speed >= MIN_SPEED_RATIO and heading is not None \
        and abs(heading) <= MAX_HEADING
    return {"fell": fell, "stalled": stalled, "pattern": summary["end_pattern"], "locked_after": after,
            "cycles_to_relock": k, "speed_ratio": speed, "heading_deg_per_60s": heading,
            "no_fall": not fell, "no_stall": walks, "on_course": on_course, "locked": walks and locked}


class Bisection:
    """One criterion's bisection over [0, hi]: pass_at (largest passing value known),
    fail_at (smallest failing value known); next() the value to walk, None when done."""

    def __init__(self, hi: float, rounds: int) -> None:
        self.hi, self.rounds = hi, rounds
        self.pass_at: float | None = None
        self.fail_at: float | None = None
        self.steps = 0

    def next(self) -> float | None:
        """The value to walk next: 0, then hi, then the middle of the bracket; None when done."""
        if self.pass_at is None:
            return 0.0 if self.fail_at is None else None       # the undisturbed walk first
        if self.fail_at is None:
            return self.hi if self.pass_at < self.hi else None
        if self.steps >= self.rounds:
            return None
        return (self.pass_at + self.fail_at) / 2.0

    def record(self, v: float, passed: bool) -> None:
        """The verdict of the walk at v."""
        if v not in (0.0, self.hi):
            self.steps += 1
        if passed:
            self.pass_at = v if self.pass_at is None else max(self.pass_at, v)
        else:
            self.fail_at = v if self.fail_at is None else min(self.fail_at, v)

    def result(self) -> dict[str, Any]:
        """The margin (largest passing value), whether the range's end passed, the first failure."""
        margin = 0.0 if self.pass_at is None else self.pass_at
        return {"margin": margin, "at_least": self.fail_at is None and self.pass_at == self.hi,
                "first_fail": self.fail_at}


def walk_key(row: Row) -> WalkKey:
    """A robustness.csv row's walk: (label, margin, value)."""
    return row["label"], row["margin"], float(row["value"])


def open_store(out: str | Path) -> RowStore:
    """DIR/robustness.csv read back (a resume): its walks by walk_key, an "error: ..." walk kept
    (its criteria count as failed; it is not walked again)."""
    return RowStore(Path(out) / CSV_NAME, key=walk_key, retry_errors=False)


def judged(row: Row) -> dict[str, Any]:
    """A robustness.csv row with its criteria as bools, as judge() gives them."""
    return {**row, **{c: row[c] == "True" for c in CRITERIA}}


def variants(scenarios: Sequence[Any], baseline: bool) -> list[Variant]:
    """[(label, scenario file or name, extra overrides)] of the scenarios (and their baselines)."""
    out: list[Variant] = []
    for s in scenarios:
        label = "default" if s is None else Path(str(s)).stem if str(s).endswith(".toml") else str(s)
        out.append((label, s, []))
        if baseline:
            out.append((label + BASELINE, s, ["ablation.timed_transitions=true"]))
    return out


def margin_table(results: Mapping[str, Mapping[str, Mapping[str, Bisection]]]) -> dict[str, Any]:
    """robustness.json's content from {label: {margin: {criterion: Bisection}}}."""
    return {label: {name: {"unit": MARGINS[name].unit, "range": [0.0, MARGINS[name].hi],
                           **{c: b.result() for c, b in crits.items()}}
                    for name, crits in by_margin.items()}
            for label, by_margin in results.items()}


def write_json(path: str | Path, table: Mapping[str, Any], meta: Mapping[str, Any]) -> None:
    """robustness.json: the margins and what they were found with (meta)."""
    Path(path).write_text(json.dumps({"margins": table, **meta}, indent=1, allow_nan=False) + "\n")


def check_scenarios(var: Sequence[Variant], overrides: Sequence[str]) -> None:
    """Every variant's scenario loads with every margin's overrides (all problems at once)."""
    problems = []
    for label, sc, extra in var:
        for m in MARGINS.values():
            try:
                Scenario.load(sc, [*overrides, *extra, *m.overrides(m.hi)])
            except ScenarioError as e:
                problems += [f"{label}, {m.name}: {p}" for p in e.problems]
    if problems:
        raise RobustnessError(list(dict.fromkeys(problems)))

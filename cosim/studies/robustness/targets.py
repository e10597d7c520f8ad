"""`cosim robustness --targets`: the robustness targets walked at their values, not bisected.

A bisection (cosim/studies/robustness/margins.py) assumes that a walk which passes at a value passes at
every smaller one.  The pattern criteria are not monotonic (a walk can lose its pattern
after a 4 mm step and keep it after a 2 cm one), nor indifferent to when the disturbance
comes in the gait cycle, so the margins found by bisection say little of a given value.
This walks each target `duration` s (60 by default) at PHASES points of the cycle (a push
at PUSH_TIME + k T / n, T = T_sw / (1 - beta) the cycle of the nominal oscillator; a step
at TERRAIN_AT + k L_str / (n beta), L_str / beta the nominal stride; rough ground with
seeds 0..n - 1; a slope and a payload once) and judges each walk with the target's criterion
(TARGETS); a target is met when every walk passes:

    slope_up, slope_down   5 deg      locked, at >= MIN_SPEED_RATIO of the nominal speed
    step_up, step_down     2 cm       locked again within RELOCK_CYCLES cycles after the trunk reaches it
    push_lateral, push_fore_aft  2 N.s   locked again within RELOCK_CYCLES cycles after the push
    rough                  1 cm over 3 m   on course (no fall, no stall, speed and heading)
    payload                +25 % of the robot's mass, carried from the start   locked

"locked" is robustness.judge's: in the pattern of the same scenario's undisturbed walk.
Writes targets.csv (a row per walk) and targets.json; exit code 0 when every walk ran
(whether or not it passed), 2 when one failed as a task.
"""

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cosim.provenance import record as provenance
from cosim.robot import load_robot
from cosim.robot.design import urdf_for
from cosim.scenario.model import Scenario
from cosim.studies.cluster import Cluster, Log, Result, finished
from cosim.studies.robustness.margins import (
    CSV_COLUMNS,
    MARGINS,
    MIN_SPEED_RATIO,
    PUSH_TIME,
    TERRAIN_AT,
    UNDISTURBED,
    Variant,
    judge,
)
from cosim.studies.store import rewrite_rows

PHASES = 4                # walks per push, step and rough-ground target


@dataclass(frozen=True)
class Target:
    """A robustness target: a margin's value and the criterion every walk at it must pass."""

    margin: str          # a MARGINS name: how the value is applied
    value: float         # in the margin's unit; for the payload a share of the robot's mass
    criterion: str       # "locked", "locked_at_speed" or "on_course"
    text: str

    def passed(self, judged: Mapping[str, Any]) -> bool:
        """Whether a walk judged by robustness.judge passes this target."""
        if self.criterion == "locked_at_speed":
            return bool(judged["locked"]) and (judged["speed_ratio"] or 0.0) >= MIN_SPEED_RATIO
        return bool(judged[self.criterion])

    def applied(self, robot_mass: float) -> float:
        """The margin's value walked (the payload's share times the robot's mass)."""
        return self.value * robot_mass if self.margin == "payload" else self.value

    def variants(self, scenario: Scenario, robot_mass: float) -> list[tuple[str, list[str]]]:
        """[(phase label, --set values)] of this target's walks on the scenario."""
        m, v = MARGINS[self.margin], self.applied(robot_mass)
        c = scenario.controller
        if m.kind == "push":
            cycle = c.T_sw / (1.0 - c.beta)
            starts = [PUSH_TIME + k * cycle / PHASES for k in range(PHASES)]
            return [(f"t={t:.3f}s", m.overrides(v, at=t)) for t in starts]
        if self.margin.startswith("step"):
            stride = c.L_str / c.beta
            places = [TERRAIN_AT + k * stride / PHASES for k in range(PHASES)]
            return [(f"at {x:.3f}m", m.overrides(v, at=x)) for x in places]
        if self.margin == "rough":
            return [(f"seed {k}", [*m.overrides(v), f"terrain.seed={k}"]) for k in range(PHASES)]
        return [("", m.overrides(v))]


TARGETS = (
    Target("slope_up", 5.0, "locked_at_speed", "locked on a 5 deg slope up at >= 70 % of the nominal speed"),
    Target("slope_down", 5.0, "locked_at_speed", "locked on a 5 deg slope down at >= 70 % of the nominal speed"),
    Target("step_up", 0.02, "locked", "locked again within 5 cycles after a 2 cm step up"),
    Target("step_down", 0.02, "locked", "locked again within 5 cycles after a 2 cm step down"),
    Target("push_lateral", 2.0, "locked", "locked again within 5 cycles after a 2 N.s lateral push"),
    Target("push_fore_aft", 2.0, "locked", "locked again within 5 cycles after a 2 N.s fore-aft push"),
    Target("rough", 0.01, "on_course", "across 3 m of 1 cm rough ground on course (no fall or stall, "
                                       ">= 70 % speed, heading <= 5 deg per 60 s)"),
    Target("payload", 0.25, "locked", "locked with a payload of +25 % of the robot's mass"),
)
TARGET_COLUMNS = ("passed", "target", "phase") + CSV_COLUMNS


TargetWalk = tuple[str, Target | None, float, str, dict[str, Any]]   # (label, target, value, phase, tables)


def walks(var: Sequence[Variant], overrides: Sequence[str]) -> list[TargetWalk]:
    """[(label, target or None, value, phase, scenario tables)]: per variant its undisturbed
    walk and each target's walks."""
    out: list[TargetWalk] = []
    for label, sc, extra in var:
        base = Scenario.load(sc, [*overrides, *extra])
        mass = load_robot(urdf_for(base.robot)).total_mass
        out.append((label, None, 0.0, "", base.to_tables()))
        for t in TARGETS:
            for phase, sets in t.variants(base, mass):
                sc_t = Scenario.load(sc, [*overrides, *extra, *sets])
                out.append((label, t, t.applied(mass), phase, sc_t.to_tables()))
    return out


def rows(results: Sequence[tuple[str, Target | None, float, str, Result]]) -> list[dict[str, Any]]:
    """targets.csv's rows from [(label, target, value, phase, walk result)] (undisturbed walks
    first per label)."""
    pattern0 = {label: (r["summary"] or {}).get("end_pattern") for label, t, _, _, r in results if t is None}
    out = []
    for label, t, v, phase, r in results:
        name = UNDISTURBED if t is None else t.margin
        s = r["summary"]
        judged = judge(s, s["end_pattern"] if t is None else pattern0[label]) if s is not None else {}
        out.append({"label": label, "margin": name, "value": v, "phase": phase, "status": r["status"], **judged,
                    "target": "" if t is None else t.text,
                    "passed": "" if t is None else (s is not None and t.passed(judged))})
    return out


def met(table: Sequence[Mapping[str, Any]]) -> dict[str, dict[str, tuple[int, int]]]:
    """{label: {target text: (walks passed, walks)}}."""
    out: dict[str, dict[str, list[int]]] = {}
    for row in table:
        if row["target"]:
            n = out.setdefault(row["label"], {}).setdefault(row["target"], [0, 0])
            n[0] += bool(row["passed"])
            n[1] += 1
    return {label: {k: (v[0], v[1]) for k, v in by.items()} for label, by in out.items()}


def write(out: str | Path, table: Sequence[Mapping[str, Any]], meta: Mapping[str, Any]) -> None:
    """targets.csv (a row per walk) and targets.json (the rows and meta)."""
    out = Path(out)
    rewrite_rows(out / "targets.csv", TARGET_COLUMNS, table)
    (out / "targets.json").write_text(json.dumps({"targets": table, **meta}, indent=1, allow_nan=False) + "\n")


def run_targets(var: Sequence[Variant], out: str | Path, duration: float, overrides: Sequence[str], cluster: Cluster,
                log: Log = print) -> tuple[list[dict[str, Any]], int]:
    """Walk every target of every variant on the cluster, write targets.csv and targets.json;
    returns (their rows, the number of walks that failed as a task)."""
    base = [*overrides, f"sim.duration={duration!r}"]
    todo = walks(var, base)
    log(f"robustness --targets: {len(todo)} walks of {duration:g} s")
    futures = {}
    for k, (label, t, _, phase, tables) in enumerate(todo):
        f = cluster.submit(f"{label}/{t.margin if t else UNDISTURBED}/{phase}", tables)
        futures[f.key] = (f, k)
    results: list[Result] = [{"summary": None, "status": "error: not run"}] * len(todo)
    for f, res in finished(f for f, _ in futures.values()):
        results[futures[f.key][1]] = res
    table = rows([(label, t, v, phase, results[k]) for k, (label, t, v, phase, _) in enumerate(todo)])
    summary = {label: {k: {"passed": p, "walks": n, "met": p == n} for k, (p, n) in by.items()}
               for label, by in met(table).items()}
    write(out, table, {"met": summary, "duration_s": duration, "phases": PHASES, "overrides": list(overrides),
                       "provenance": provenance()})
    return table, sum(1 for r in results if r["summary"] is None)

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

import csv
import json
from dataclasses import dataclass
from pathlib import Path

from cosim.provenance import record as provenance
from cosim.robot import load_robot
from cosim.robot.design import urdf_for
from cosim.scenario.model import Scenario
from cosim.studies.robustness.margins import (
    CSV_COLUMNS,
    MARGINS,
    MIN_SPEED_RATIO,
    PUSH_TIME,
    TERRAIN_AT,
    UNDISTURBED,
    judge,
)

PHASES = 4                # walks per push, step and rough-ground target


@dataclass(frozen=True)
class Target:
    margin: str          # a MARGINS name: how the value is applied
    value: float         # in the margin's unit; for the payload a share of the robot's mass
    criterion: str       # "locked", "locked_at_speed" or "on_course"
    text: str

    def passed(self, judged):
        if self.criterion == "locked_at_speed":
            return bool(judged["locked"]) and (judged["speed_ratio"] or 0.0) >= MIN_SPEED_RATIO
        return bool(judged[self.criterion])

    def applied(self, robot_mass):
        """The margin's value walked (the payload's share times the robot's mass)."""
        return self.value * robot_mass if self.margin == "payload" else self.value

    def variants(self, scenario, robot_mass):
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


def walks(var, overrides, segment_lengths):
    """[(label, target or None, value, phase, scenario tables)]: per variant its undisturbed
    walk and each target's walks."""
    out = []
    for label, sc, extra in var:
        base = Scenario.load(sc, [*overrides, *extra])
        mass = load_robot(urdf_for(base.robot)).total_mass
        out.append((label, None, 0.0, "", base.to_tables()))
        for t in TARGETS:
            for phase, sets in t.variants(base, mass):
                sc_t = Scenario.load(sc, [*overrides, *extra, *sets])
                out.append((label, t, t.applied(mass), phase, sc_t.to_tables()))
    return out


def rows(results):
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


def met(table):
    """{label: {target text: (walks passed, walks)}}."""
    out = {}
    for row in table:
        if row["target"]:
            n = out.setdefault(row["label"], {}).setdefault(row["target"], [0, 0])
            n[0] += bool(row["passed"])
            n[1] += 1
    return {label: {k: tuple(v) for k, v in by.items()} for label, by in out.items()}


def write(out, table, meta):
    out = Path(out)
    with open(out / "targets.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=TARGET_COLUMNS)
        w.writeheader()
        for row in table:
            w.writerow({k: ("" if row.get(k) is None else row.get(k)) for k in TARGET_COLUMNS})
    (out / "targets.json").write_text(json.dumps({"targets": table, **meta}, indent=1, allow_nan=False) + "\n")


def run_targets(var, out, duration, overrides, client, fmu, segment_lengths, log=print):
    """Walk every target of every variant on the Dask client; returns (rows, task errors)."""
    from dask.distributed import as_completed  # dask.distributed: heavy, only for the walks

    from cosim.studies.sweep import run_point

    sha, data = fmu
    base = [*overrides, f"sim.duration={duration!r}"]
    todo = walks(var, base, segment_lengths)
    log(f"robustness --targets: {len(todo)} walks of {duration:g} s")
    data_f = client.scatter(data, broadcast=True)
    futures = {client.submit(run_point, f"{label}/{t.margin if t else UNDISTURBED}/{phase}", tables, sha, data_f,
                             pure=False): k
               for k, (label, t, _, phase, tables) in enumerate(todo)}
    results = [None] * len(todo)
    for fut in as_completed(futures):
        results[futures[fut]] = fut.result()
    table = rows([(label, t, v, phase, results[k]) for k, (label, t, v, phase, _) in enumerate(todo)])
    summary = {label: {k: {"passed": p, "walks": n, "met": p == n} for k, (p, n) in by.items()}
               for label, by in met(table).items()}
    write(out, table, {"met": summary, "duration_s": duration, "phases": PHASES, "overrides": list(overrides),
                       "provenance": provenance()})
    return table, sum(1 for r in results if r["summary"] is None)

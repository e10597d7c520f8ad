"""The sweep's grid: --grid specs, the points (product x repeats) and their stable ids."""

import hashlib
import itertools
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cosim.scenario.model import Scenario, ScenarioError

SETTLE_STEP = 0.01  # s, added to sim.settle per repeat index
Grid = Sequence[tuple[str, list]]   # [(name, [values]), ...]: --grid or --zip entries (parse_grid's)


class SweepError(ScenarioError):
    """Invalid sweep arguments (a --grid spec, a name, the scheduler); nothing was run."""


def _number(text: str, what: str) -> int | float:
    t = text.strip()
    try:
        return int(t)
    except ValueError:
        pass
    try:
        v = float(t)
    except ValueError:
        raise SweepError(f"{what}: {t!r} is not a number") from None
    if not math.isfinite(v):
        raise SweepError(f"{what}: {t!r} is not a finite number")
    return v


def parse_grid(spec: str, flag: str = "--grid") -> tuple[str, list[int | float]]:
    """'NAME=SPEC' -> (name, [values]); SPEC is `a,b,c` or `start:stop:count`.  With
    flag="--zip" values may repeat (a lockstep column, e.g. one leg's start phase per set)."""
    if "=" not in spec:
        raise SweepError(f"{flag} {spec!r}: expected NAME=SPEC (SPEC: 0,0.005,0.01 or start:stop:count)")
    name, body = (s.strip() for s in spec.split("=", 1))
    what = f"{flag} {spec!r}"
    if not name:
        raise SweepError(f"{what}: missing NAME")
    if not body:
        raise SweepError(f"{what}: no values")
    if ":" in body:
        parts = body.split(":")
        if len(parts) != 3:
            raise SweepError(f"{what}: a range is start:stop:count")
        start, stop = _number(parts[0], what), _number(parts[1], what)
        try:
            count = int(parts[2])
        except ValueError:
            raise SweepError(f"{what}: count {parts[2]!r} must be an integer >= 1") from None
        if count < 1:
            raise SweepError(f"{what}: count {count} must be >= 1")
        if count == 1:
            if start != stop:
                raise SweepError(f"{what}: a range of 1 point needs start == stop")
            values = [float(start)]
        else:
            values = [float(f"{start + (stop - start) * i / (count - 1):.12g}") for i in range(count)]
    else:
        values = [_number(v, what) for v in body.split(",")]
    if flag == "--grid" and len(set(values)) != len(values):
        raise SweepError(f"{what}: repeated values")
    return name, values


def _canonical(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {k: _canonical(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_canonical(v) for v in obj]
    if isinstance(obj, int) and not isinstance(obj, bool):
        return float(obj)
    return obj


def point_id(resolved: dict[str, Any], repeat: int) -> str:
    """Short stable id of a point: its resolved scenario values (dict) and repeat index, so
    the same walk written another way (flag order, an int for a float) is the same point."""
    text = json.dumps({"scenario": _canonical(resolved), "repeat": int(repeat)}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:12]


@dataclass
class Point:
    """One walk of the sweep: its grid values, repeat index and scenario (or why it has none)."""

    id: str
    values: dict[str, Any]  # grid name -> value
    repeat: int
    overrides: list[str]    # every override applied, as NAME=VALUE strings
    scenario: Scenario | None = None
    error: str | None = None   # the ScenarioError, if the scenario rejected the point


def check_zip(zipped: Grid) -> None:
    """--zip entries [(name, [values]), ...]: one dimension whose values vary in lockstep
    (the k-th point takes the k-th value of every name); all lists must have one length."""
    if zipped and len({len(v) for _, v in zipped}) != 1:
        raise SweepError("--zip: every NAME=LIST must have the same number of values ("
                         + ", ".join(f"{n}: {len(v)}" for n, v in zipped) + ")")


def dimensions(grid: Grid, zipped: Grid = ()) -> list[list[dict]]:
    """The sweep's dimensions, each a list of {name: value} choices: one per --grid entry,
    and one for all the --zip entries together (after the grid's, so it varies fastest)."""
    dims = [[{name: v} for v in vals] for name, vals in grid]
    if zipped:
        check_zip(zipped)
        dims.append([dict(zip([n for n, _ in zipped], combo)) for combo in zip(*[v for _, v in zipped])])
    return dims


def plan(grid: Grid, scenario_file: str | Path | None = None, overrides: Sequence[str] = (),
         repeats: int = 1, zipped: Grid = ()) -> list[Point]:
    """The points of a sweep, in grid order (last --grid varies fastest, then the --zip
    dimension), repeats innermost.

    grid: [(name, [values]), ...]; zipped: the same, varied in lockstep.  Raises
    SweepError for an unknown grid name or an invalid base scenario; a value the scenario
    rejects gives a Point with .error."""
    if not grid and not zipped:
        raise SweepError("no --grid or --zip given")
    if repeats < 1:
        raise SweepError(f"--repeats {repeats} must be >= 1")
    names = [n for n, _ in grid] + [n for n, _ in zipped]
    if len(set(names)) != len(names):
        raise SweepError(f"--grid: a name is given twice ({', '.join(names)})")
    base = Scenario.load(scenario_file, list(overrides))
    for name in names:
        if not base.knows(name):
            raise SweepError(f"--grid {name}: unknown scenario value (known: an FMU parameter name such as "
                             f"beta, dy_AEP, Kp[1], or a dotted path such as sim.duration, start.LF)")
    scenario_text = Path(scenario_file).read_text() if scenario_file is not None else None
    points = []
    for combo in itertools.product(*dimensions(grid, zipped)):
        values = {k: v for choice in combo for k, v in choice.items()}
        ov = list(overrides) + [f"{n}={v!r}" for n, v in values.items()]
        try:
            sc = Scenario.load(scenario_file, ov)
            err = None
        except ScenarioError as e:
            sc, err = None, str(e)
        for r in range(repeats):
            if sc is None:
                raw = {"scenario_file": scenario_text, "overrides": ov}
                points.append(Point(point_id(raw, r), values, r, ov, None, err))
                continue
            resolved = sc.to_tables()
            psc, pov = sc, ov
            if r:
                settle = sc.sim.settle + r * SETTLE_STEP
                pov = ov + [f"sim.settle={settle!r}"]
                psc = sc.copy_with({"sim.settle": settle})
            points.append(Point(point_id(resolved, r), values, r, pov, psc))
    return points

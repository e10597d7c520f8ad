"""Writing a walk's results: results.csv (a NumPy structured array), summary.json."""

from __future__ import annotations

import datetime
import json
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from cosim import provenance
from cosim.analysis.gait import TRANSITION_FIELDS, classify_transitions, leg_parameter
from cosim.output.plots import gait_diagram, loads_plot, trunk_plot
from cosim.robot import DEFAULT_URDF
from lc_core.interface import LEGS

if TYPE_CHECKING:
    from cosim.analysis.summary import WalkResult


def new_run_dir(kind: str, given: str | Path | None = None) -> Path:
    """The output folder: `given`, else a new runs/<kind>-<date>-<time>[-n]/ (not created)."""
    if given:
        return Path(given)
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    base = Path("runs") / f"{kind}-{stamp}"
    out, n = base, 1
    while out.exists():
        n += 1
        out = Path(f"{base}-{n}")
    return out


def write_csv(path: str | Path, records: np.ndarray) -> None:
    """results.csv: the records with a header of their field names (integers as integers)."""
    names = records.dtype.names or ()
    fmt = ["%d" if records.dtype[n].kind in "iub" else "%.9g" for n in names]
    np.savetxt(path, records, delimiter=",", header=",".join(names), comments="", fmt=fmt)


def read_csv(path: str | Path) -> np.ndarray:
    """A results.csv back as a structured array (every field a float)."""
    return np.genfromtxt(path, delimiter=",", names=True)


def _clean(obj: Any) -> Any:
    """JSON-ready: NumPy scalars as Python numbers, tuples as lists, non-finite floats as None."""
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, np.generic):
        return _clean(obj.item())
    return obj


def write_summary(path: str | Path, summary: dict[str, Any]) -> None:
    """summary.json, with the provenance record unless the summary has one."""
    summary = summary if "provenance" in summary else {**summary, "provenance": provenance.record()}
    Path(path).write_text(json.dumps(_clean(summary), indent=2) + "\n")


def write_transitions(path: str | Path, events: list[dict[str, Any]]) -> None:
    """transitions.csv: one row per swing/stance transition (cosim.analysis.gait.TRANSITION_FIELDS)."""
    lines = [",".join(TRANSITION_FIELDS)]
    for e in events:
        lines.append(",".join("" if e[k] is None else (f"{e[k]:.9g}" if isinstance(e[k], float) else str(e[k]))
                              for k in TRANSITION_FIELDS))
    Path(path).write_text("\n".join(lines) + "\n")


def write_all(out_dir: str | Path, result: WalkResult, plots: bool = True) -> Path:
    """Write results.csv, summary.json, transitions.csv, robot.urdf (the URDF simulated) and
    (plots=True) gait.png, trunk.png and loads.png into out_dir."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    write_csv(out / "results.csv", result.records)
    write_summary(out / "summary.json", result.summary)
    (out / "robot.urdf").write_bytes(Path(getattr(result, "urdf", None) or DEFAULT_URDF).read_bytes())
    params = result.summary.get("parameters") or {}
    events = classify_transitions(result.transitions, {leg: leg_parameter(params, leg, "beta") for leg in LEGS})
    write_transitions(out / "transitions.csv", events)
    if plots and len(result.records):
        gait_diagram(result.records, result.summary, out / "gait.png")
        trunk_plot(result.records, out / "trunk.png", result.summary)
        loads_plot(result.records, events, result.summary, out / "loads.png")
    return out

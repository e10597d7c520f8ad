"""The sweep's results on disk: DIR/sweep.csv (one row per point, cosim.studies.store.RowStore
keyed by point id, "error: ..." rows retried) and DIR/points/<id>/ (summary.json, point.json)."""

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from cosim.studies.store import RowStore, write_walk
from cosim.studies.sweep.grid import Point
from lc_core.interface import LEGS

SUMMARY_COLUMNS = ("distance_m", "mean_speed_mps", "fell", "status", "lateral_drift_m",
                   "heading_change_deg", "realtime_factor", "gait", "footfall_order",
                   "limb_phase", "limb_phase_coherence", "duty_factor_hind")
LEG_COLUMNS = ("duty_factor", "stride_length_m", "phase_offset")
EXTRA_COLUMNS = ("duration_s", "wall_time_s", "worker")
CSV_NAME = "sweep.csv"


def columns(grid_names: Sequence[str]) -> list[str]:
    """sweep.csv's header for these grid (and --zip) names."""
    legs = [f"{leg}_{c}" for c in LEG_COLUMNS for leg in LEGS]
    return ["point_id", "repeat", *grid_names, *SUMMARY_COLUMNS, *legs, *EXTRA_COLUMNS]


def widened(old_header: Sequence[str], grid_names: Sequence[str]) -> list[str]:
    """The header of a resumed sweep.csv: the grid names of the file kept before the current
    ones (a rerun may add a --grid), and any other column of the file after."""
    header = columns(grid_names)
    if old_header:
        old_grid = [c for c in old_header if c not in header and c not in columns([])]
        header = columns([*old_grid, *grid_names])
        header += [c for c in old_header if c not in header]
    return header


def open_store(out: str | Path) -> RowStore:
    """DIR/sweep.csv read back: its done rows by point id, "error: ..." rows to retry."""
    return RowStore(Path(out) / CSV_NAME, key=lambda row: row["point_id"], retry_errors=True)


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ""
    if isinstance(v, (list, tuple)):
        return "-".join(str(x) for x in v)
    return str(v)


def make_row(point: Point, summary: dict | None, status: str, worker: str = "") -> dict[str, str]:
    """A point's sweep.csv row: its grid values and the walk's main figures (none without a summary)."""
    row = {"point_id": point.id, "repeat": point.repeat, "status": status, "worker": worker}
    row.update(point.values)
    if summary is not None:
        for c in SUMMARY_COLUMNS + ("duration_s", "wall_time_s"):
            if c != "status":
                row[c] = summary.get(c)
        for leg in LEGS:
            for c in LEG_COLUMNS:
                row[f"{leg}_{c}"] = summary["legs"][leg].get(c)
    return {k: _cell(v) for k, v in row.items()}




def write_point(out: str | Path, point: Point, summary: dict | None, status: str, worker: str) -> Path:
    """DIR/points/<id>/: the walk's summary.json (if it has one) and point.json."""
    info = {"point_id": point.id, "grid": point.values, "repeat": point.repeat, "overrides": point.overrides,
            "status": status, "worker": worker}
    return write_walk(Path(out) / "points" / point.id, summary, info)

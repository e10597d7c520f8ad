"""The sweep's results on disk: DIR/sweep.csv (one row per point, appended and fsync'd
as each finishes, resumed by point id) and DIR/points/<id>/ (summary.json, point.json)."""

import csv
import json
import math
import os
from pathlib import Path

from cosim.output.results import write_summary
from lc_core.interface import LEGS

SUMMARY_COLUMNS = ("distance_m", "mean_speed_mps", "fell", "status", "lateral_drift_m",
                   "heading_change_deg", "realtime_factor", "gait", "footfall_order",
                   "limb_phase", "limb_phase_coherence", "duty_factor_hind")
LEG_COLUMNS = ("duty_factor", "stride_length_m", "phase_offset")
EXTRA_COLUMNS = ("duration_s", "wall_time_s", "worker")


def columns(grid_names):
    legs = [f"{leg}_{c}" for c in LEG_COLUMNS for leg in LEGS]
    return ["point_id", "repeat", *grid_names, *SUMMARY_COLUMNS, *legs, *EXTRA_COLUMNS]


def _cell(v):
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ""
    if isinstance(v, (list, tuple)):
        return "-".join(str(x) for x in v)
    return str(v)


def make_row(point, summary, status, worker=""):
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


def read_rows(path):
    """sweep.csv -> (header, rows as dicts of strings); ([], []) if absent."""
    path = Path(path)
    if not path.is_file():
        return [], []
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        rows = list(reader)
        return list(reader.fieldnames or []), rows


def value(text):
    """A sweep.csv cell as a Python value: None, bool, float or str."""
    if text is None or text == "":
        return None
    if text in ("True", "False"):
        return text == "True"
    try:
        return float(text)
    except ValueError:
        return text


class RowWriter:
    """Appends rows to sweep.csv, one flushed (fsync'd) line per finished point."""

    def __init__(self, path, header):
        self.path, self.header = Path(path), header
        self.f = open(self.path, "a", newline="")
        self.w = csv.DictWriter(self.f, fieldnames=header, extrasaction="ignore")

    def write(self, row):
        self.w.writerow(row)
        self.f.flush()
        os.fsync(self.f.fileno())

    def close(self):
        self.f.close()


def done_rows(header, rows):
    """{point id: row} of the complete rows that are not "error: ..." (a row cut short
    by a crash has missing cells and is dropped: its point runs again)."""
    done = {}
    for row in rows:
        complete = all(row.get(c) is not None for c in header) and None not in row
        if complete and row.get("point_id") and row.get("status") and not row["status"].startswith("error"):
            done[row["point_id"]] = row
    return done


def prepare_csv(path, grid_names):
    """Read sweep.csv, drop "error:" rows (they are retried) and duplicate ids, widen the
    header to the current grid; rewrite atomically if anything changed.
    Returns (header, {point id: row})."""
    old_header, rows = read_rows(path)
    kept = done_rows(old_header, rows)
    header = columns(grid_names)
    if old_header:
        old_grid = [c for c in old_header if c not in header and c not in columns([])]
        header = columns([*[c for c in old_header if c in old_grid], *grid_names])
        header += [c for c in old_header if c not in header]
    if not old_header or header != old_header or len(kept) != len(rows):
        tmp = Path(path).with_suffix(".csv.tmp")
        with open(tmp, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=header, extrasaction="ignore")
            w.writeheader()
            for row in kept.values():
                w.writerow(row)
        os.replace(tmp, path)
    return header, kept


def write_point(out, point, summary, status, worker):
    d = Path(out) / "points" / point.id
    d.mkdir(parents=True, exist_ok=True)
    if summary is not None:
        write_summary(d / "summary.json", summary)
    info = {"point_id": point.id, "grid": point.values, "repeat": point.repeat, "overrides": point.overrides,
            "status": status, "worker": worker}
    (d / "point.json").write_text(json.dumps(info, indent=2) + "\n")

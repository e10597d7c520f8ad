"""What the studies' results on disk share: a CSV of one row per finished walk, appended
(flushed and fsync'd) as each finishes so an interrupt loses nothing that ran; a rerun into
the same folder reads the rows back and skips what they hold; a CSV rewritten whole, atomically;
a walk's folder with its summary.json.

Each study keeps its own: its columns, its row's key and whether an "error: ..." row is
retried (sweep.csv retries it, robustness.csv keeps it), the tuner's trials.csv drawn from
its optuna study.
"""

import csv
import json
import os
from collections.abc import Callable, Hashable, Iterable, Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import IO, Any

from cosim.output.results import write_summary

Row = dict[str, str]


def read_rows(path: str | Path) -> tuple[list[str], list[Row]]:
    """A CSV -> (header, rows as dicts of strings); ([], []) if the file is absent."""
    path = Path(path)
    if not path.is_file():
        return [], []
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        rows = list(reader)
        return list(reader.fieldnames or []), rows


def done_rows(header: Sequence[str], rows: Iterable[Row], key: Callable[[Row], Hashable],
              retry_errors: bool = True) -> dict[Hashable, Row]:
    """{key(row): row} of the complete rows with a status (a row cut short by a crash has
    missing cells and is dropped: its walk runs again), without the "error: ..." ones when
    retry_errors; a key given twice keeps its last row."""
    done = {}
    for row in rows:
        complete = all(row.get(c) is not None for c in header) and None not in row
        status = row.get("status") or ""
        if complete and status and not (retry_errors and status.startswith("error")):
            done[key(row)] = row
    return done


def _cells(row: Mapping[str, Any]) -> dict[str, Any]:
    return {k: ("" if v is None else v) for k, v in row.items()}


def rewrite_rows(path: str | Path, header: Sequence[str], rows: Iterable[Mapping[str, Any]]) -> None:
    """Write the CSV whole (None as an empty cell, columns not in header left out) through a
    temporary file renamed over it, so a reader never sees half of it."""
    path = Path(path)
    tmp = path.with_suffix(".csv.tmp")
    with open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(header), extrasaction="ignore")
        w.writeheader()
        for row in rows:
            w.writerow(_cells(row))
    os.replace(tmp, path)


class RowStore:
    """A resumable CSV of one row per finished walk.  Made, it reads the file back: `done`
    holds the rows kept (done_rows) and `header` the file's header.  open(header) then
    rewrites the file if that header differs or rows were dropped, and appends after them;
    write() adds a row as its walk finishes, on disk before it returns."""

    def __init__(self, path: str | Path, key: Callable[[Row], Hashable], retry_errors: bool = True) -> None:
        self.path = Path(path)
        self.header, rows = read_rows(self.path)
        self.done = done_rows(self.header, rows, key, retry_errors)
        self._clean = len(self.done) == len(rows)
        self._file: IO[str] | None = None
        self._writer: csv.DictWriter | None = None

    @property
    def opened(self) -> bool:
        """Whether open() was called (the file exists with its header)."""
        return self._writer is not None

    def open(self, header: Sequence[str]) -> "RowStore":
        """Start appending rows under `header` (the file written first, with the rows kept,
        when it is new, has another header or lost rows)."""
        header = list(header)
        if header != self.header or not self._clean:
            rewrite_rows(self.path, header, self.done.values())
        self.header, self._clean = header, True
        self._file = open(self.path, "a", newline="")
        self._writer = csv.DictWriter(self._file, fieldnames=header, extrasaction="ignore")
        return self

    def write(self, row: Mapping[str, Any]) -> None:
        """Append one row (None as an empty cell), flushed and fsync'd."""
        if self._writer is None or self._file is None:
            raise RuntimeError(f"{self.path}: write() before open()")
        self._writer.writerow(_cells(row))
        self._file.flush()
        os.fsync(self._file.fileno())

    def close(self) -> None:
        """Close the file (rows written stay)."""
        if self._file is not None:
            self._file.close()
            self._file = None

    def __enter__(self) -> "RowStore":
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()


def write_walk(folder: str | Path, summary: dict[str, Any] | None, info: Mapping[str, Any] | None = None) -> Path:
    """A walk's folder: summary.json (the full summary, when the walk has one) and, given
    info, point.json (what the study knows of the walk: its values, status, worker)."""
    d = Path(folder)
    d.mkdir(parents=True, exist_ok=True)
    if summary is not None:
        write_summary(d / "summary.json", summary)
    if info is not None:
        (d / "point.json").write_text(json.dumps(info, indent=2) + "\n")
    return d

def value(text: str | None) -> bool | float | str | None:
    """A stored CSV cell as a Python value: None, bool, float or str."""
    if text is None or text == "":
        return None
    if text in ("True", "False"):
        return text == "True"
    try:
        return float(text)
    except ValueError:
        return text

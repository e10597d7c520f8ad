"""The studies' resumable CSV (cosim/studies/store.py): rows on disk as they are written, a
rerun reads them back, a row cut short by a crash runs again, errors retried or kept."""

import csv
import json

from cosim.studies.store import RowStore, read_rows, rewrite_rows, write_walk

HEADER = ["id", "value", "status"]


def by_id(row):
    return row["id"]


def lines(path):
    return path.read_text().splitlines()


def test_rows_are_on_disk_as_written_and_read_back_by_key(tmp_path):
    path = tmp_path / "rows.csv"
    store = RowStore(path, by_id)
    assert store.done == {} and not store.opened
    with store.open(HEADER):
        store.write({"id": "a", "value": 1.5, "status": "ok"})
        assert lines(path) == ["id,value,status", "a,1.5,ok"]          # before the store is closed
        store.write({"id": "b", "value": None, "status": "fell at t = 1 s", "extra": "not a column"})
    again = RowStore(path, by_id)
    assert again.header == HEADER
    assert again.done == {"a": {"id": "a", "value": "1.5", "status": "ok"},
                          "b": {"id": "b", "value": "", "status": "fell at t = 1 s"}}


def test_a_row_cut_by_a_crash_runs_again_and_the_next_row_starts_on_its_own_line(tmp_path):
    path = tmp_path / "rows.csv"
    with RowStore(path, by_id).open(HEADER) as store:
        store.write({"id": "a", "value": 1, "status": "ok"})
        store.write({"id": "b", "value": 2, "status": "ok"})
    path.write_text(path.read_text()[:-5])                  # "b,2,ok" lost its end
    store = RowStore(path, by_id)
    assert list(store.done) == ["a"]
    with store.open(HEADER):
        store.write({"id": "b", "value": 2, "status": "ok"})
    assert lines(path) == ["id,value,status", "a,1,ok", "b,2,ok"]


def test_error_rows_are_retried_or_kept_as_the_study_says(tmp_path):
    path = tmp_path / "rows.csv"
    rewrite_rows(path, HEADER, [{"id": "a", "value": 1, "status": "ok"},
                                {"id": "b", "value": None, "status": "error: KilledWorker: x"}])
    assert list(RowStore(path, by_id, retry_errors=True).done) == ["a"]             # the sweep's
    assert list(RowStore(path, by_id, retry_errors=False).done) == ["a", "b"]      # the robustness margins'
    kept = RowStore(path, by_id, retry_errors=False)
    kept.open(HEADER).close()
    assert len(lines(path)) == 3                            # nothing dropped: the file as it was
    retried = RowStore(path, by_id, retry_errors=True)
    retried.open(HEADER).close()
    assert lines(path) == ["id,value,status", "a,1,ok"]     # the error row is gone: its walk runs again


def test_another_header_rewrites_the_file_with_the_rows_kept(tmp_path):
    path = tmp_path / "rows.csv"
    rewrite_rows(path, HEADER, [{"id": "a", "value": 1, "status": "ok"}])
    with RowStore(path, by_id).open(["id", "grid2", "value", "status"]) as store:
        store.write({"id": "b", "grid2": 0.5, "value": 2, "status": "ok"})
    header, rows = read_rows(path)
    assert header == ["id", "grid2", "value", "status"]
    assert rows == [{"id": "a", "grid2": "", "value": "1", "status": "ok"},
                    {"id": "b", "grid2": "0.5", "value": "2", "status": "ok"}]
    assert not (tmp_path / "rows.csv.tmp").exists()
    with open(path, newline="") as f:
        assert len(list(csv.reader(f))) == 3


def test_a_walk_without_a_summary_has_its_folder_with_what_the_study_knows(tmp_path):
    """(The folders of walks with a summary: tests/test_sweep.py compares them to in-process walks.)"""
    d = write_walk(tmp_path / "points" / "p2", None, {"status": "error: x", "repeat": 0})
    assert [p.name for p in d.iterdir()] == ["point.json"]
    assert json.loads((d / "point.json").read_text()) == {"status": "error: x", "repeat": 0}

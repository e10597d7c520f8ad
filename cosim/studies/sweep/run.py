"""Running (or resuming) a sweep: plan, skip what sweep.csv holds, submit the walks to
Dask, record each as it finishes, plot."""

import contextlib
import json
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from dask.distributed import Client
from tqdm import tqdm

from cosim.studies.cluster import Cluster, Log, finished, open_cluster
from cosim.studies.store import RowStore
from cosim.studies.sweep.grid import Grid, Point, plan
from cosim.studies.sweep.plots import make_plots
from cosim.studies.sweep.store import make_row, open_store, widened, write_point


@dataclass
class SweepReport:
    """What a sweep did (sweep.json holds it, without the rows)."""

    out: Path
    points: int = 0          # in the grid (x repeats)
    ran: int = 0             # walks run now (whatever their outcome)
    skipped: int = 0         # already recorded in DIR/sweep.csv
    fell: int = 0            # among those run now
    errors: int = 0          # recorded now as "error: ..." (rejected value or failed task)
    workers: int = 0
    cluster_start_s: float = 0.0
    first_result_s: float | None = None   # from submitting to the first finished walk
    run_wall_s: float = 0.0               # from submitting to the last finished walk
    walks_per_minute: float | None = None
    extractions: dict[str, int] = field(default_factory=dict)   # worker -> FMU extractions in that process
    rows: dict[str, dict[str, str]] = field(default_factory=dict)   # point id -> sweep.csv row, this grid's points
    interrupted: bool = False

    def as_dict(self) -> dict[str, Any]:
        """The report as sweep.json has it (no rows, out as text)."""
        d = {k: v for k, v in self.__dict__.items() if k != "rows"}
        d["out"] = str(self.out)
        return d


def run_sweep(grid: Grid, out: str | Path, scenario_file: str | Path | None = None, overrides: Sequence[str] = (),
              repeats: int = 1, scheduler: str | None = None, workers: int | None = None, client: Client | None = None,
              fmu_path: str | Path | None = None, progress: bool = True, plots: bool = True, log: Log = print,
              zipped: Grid = ()) -> SweepReport:
    """Run (or resume) a sweep into out; returns a SweepReport.

    grid: [(name, [values]), ...] (see parse_grid); zipped: the same, varied in lockstep
    (--zip, one dimension; see grid.dimensions).  client: an existing
    dask.distributed.Client to use (else one is made from scheduler/workers, only if
    there is a walk to run).  Nothing is written before the grid, the scenario and the
    connection are known to be good."""
    out = Path(out)
    points = plan(grid, scenario_file, overrides, repeats, zipped)
    names = [n for n, _ in grid] + [n for n, _ in zipped]
    report = SweepReport(out=out, points=len(points))
    store = open_store(out)
    todo = [p for p in points if p.id not in store.done]
    report.skipped = len(points) - len(todo)
    try:
        with contextlib.ExitStack() as stack:
            cluster = None
            if any(p.error is None for p in todo):
                cluster = stack.enter_context(open_cluster(scheduler, workers, client, fmu_path, log))
                report.workers, report.cluster_start_s = cluster.workers, cluster.start_s
            out.mkdir(parents=True, exist_ok=True)
            stack.enter_context(store.open(widened(store.header, names)))
            report.rows.update({p.id: store.done[p.id] for p in points if p.id in store.done})
            bar = stack.enter_context(_progress_bar(progress, len(points), report.skipped))
            record = _recorder(out, store, report, bar)
            for p in todo:
                if p.error is not None:
                    record(p, None, f"error: {p.error}", "")
            if cluster is not None:
                _walk(cluster, [p for p in todo if p.error is None], record, report)
    except KeyboardInterrupt:
        report.interrupted = True
    if not store.opened:          # interrupted before anything was written
        return report
    _write_json(out, grid, zipped, repeats, scenario_file, overrides, scheduler, report)
    if plots and not report.interrupted:
        make_plots(out, list(grid) or list(zipped[:1]), points, report.rows)
    return report


@contextlib.contextmanager
def _progress_bar(progress: bool, total: int, initial: int) -> Iterator[tqdm | None]:
    bar = tqdm(total=total, initial=initial, unit="walk", desc="sweep", dynamic_ncols=True) if progress else None
    try:
        yield bar
    finally:
        if bar is not None:
            bar.close()


Record = Callable[[Point, dict | None, str, str], None]   # (point, summary, status, worker)


def _recorder(out: Path, store: RowStore, report: SweepReport, bar: tqdm | None) -> Record:
    """record(point, summary, status, worker): a finished point into points/<id>/, sweep.csv,
    the report and the progress bar."""
    def record(point: Point, summary: dict | None, status: str, worker: str) -> None:
        write_point(out, point, summary, status, worker)
        row = make_row(point, summary, status, worker)
        store.write(row)
        report.rows[point.id] = row
        if status.startswith("error"):
            report.errors += 1
        elif summary is not None and summary.get("fell"):
            report.fell += 1
        if bar is not None:
            bar.update(1)
            bar.set_postfix(fell=report.fell, errors=report.errors, refresh=False)
    return record


def _walk(cluster: Cluster, walks: list[Point], record: Record, report: SweepReport) -> None:
    """Every walk on the cluster, each recorded as it finishes; the report's timing."""
    cluster.broadcast()
    t_submit = time.perf_counter()
    by_key = {}
    for p in walks:
        assert p.scenario is not None, p.id        # the walks are the points with a scenario
        f = cluster.submit(p.id, p.scenario.to_tables())
        by_key[f.key] = (f, p)
    for f, res in finished(f for f, _ in by_key.values()):
        p = by_key.pop(f.key)[1]
        now = time.perf_counter() - t_submit
        if report.first_result_s is None:
            report.first_result_s = now
        report.run_wall_s = now
        report.ran += 1
        if res.get("worker") and "extractions" in res:
            report.extractions[res["worker"]] = res["extractions"]
        record(p, res["summary"], res["status"], res.get("worker", ""))
    if report.run_wall_s > 0:
        report.walks_per_minute = 60.0 * report.ran / report.run_wall_s


def _write_json(out: Path, grid: Grid, zipped: Grid, repeats: int, scenario_file: str | Path | None,
                overrides: Sequence[str], scheduler: str | None, report: SweepReport) -> None:
    """DIR/sweep.json: the sweep's inputs and its report."""
    (out / "sweep.json").write_text(json.dumps({
        "grid": [[n, v] for n, v in grid], "zip": [[n, v] for n, v in zipped], "repeats": repeats,
        "scenario": str(scenario_file) if scenario_file else None, "overrides": list(overrides),
        "scheduler": scheduler or "LocalCluster", **report.as_dict()}, indent=2) + "\n")

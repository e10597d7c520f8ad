"""Running (or resuming) a sweep: plan, skip what sweep.csv holds, submit the walks to
Dask, record each as it finishes, plot."""

import json
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path

from dask.distributed import as_completed
from tqdm import tqdm

from cosim.robot import load_robot
from cosim.studies.sweep.cluster import connect, fmu_payload, run_point
from cosim.studies.sweep.grid import plan
from cosim.studies.sweep.plots import make_plots
from cosim.studies.sweep.store import RowWriter, done_rows, make_row, prepare_csv, read_rows, write_point


@dataclass
class SweepReport:
    out: Path
    points: int = 0          # in the grid (x repeats)
    ran: int = 0             # walks run now (whatever their outcome)
    skipped: int = 0         # already recorded in DIR/sweep.csv
    fell: int = 0            # among those run now
    errors: int = 0          # recorded now as "error: ..." (rejected value or failed task)
    workers: int = 0
    cluster_start_s: float = 0.0
    first_result_s: float = None   # from submitting to the first finished walk
    run_wall_s: float = 0.0        # from submitting to the last finished walk
    walks_per_minute: float = None
    extractions: dict = field(default_factory=dict)   # worker -> FMU extractions in that process
    rows: dict = field(default_factory=dict)          # point id -> sweep.csv row, all points of this grid
    interrupted: bool = False

    def as_dict(self):
        d = {k: v for k, v in self.__dict__.items() if k != "rows"}
        d["out"] = str(self.out)
        return d


def run_sweep(grid, out, scenario_file=None, overrides=(), repeats=1, scheduler=None, workers=None,
              client=None, fmu_path=None, progress=True, plots=True, log=print, zipped=()):
    """Run (or resume) a sweep into out; returns a SweepReport.

    grid: [(name, [values]), ...] (see parse_grid); zipped: the same, varied in lockstep
    (--zip, one dimension; see grid.dimensions).  client: an existing
    dask.distributed.Client to use (else one is made from scheduler/workers, only if
    there is a walk to run).  Nothing is written before the grid, the scenario and the
    connection are known to be good."""
    out = Path(out)
    csv_path = out / "sweep.csv"
    points = plan(grid, scenario_file, overrides, repeats, load_robot().l, zipped)
    names = [n for n, _ in grid] + [n for n, _ in zipped]
    report = SweepReport(out=out, points=len(points))
    done = set(done_rows(*read_rows(csv_path)))
    todo = [p for p in points if p.id not in done]
    walks = [p for p in todo if p.error is None]
    report.skipped = len(points) - len(todo)
    own = []
    bar = writer = None
    try:
        if walks:
            sha, data = fmu_payload(fmu_path, log)
            t0 = time.perf_counter()
            if client is None:
                client, cluster = connect(scheduler, workers)
                own = [client] + ([cluster] if cluster is not None else [])
            report.workers = len(client.scheduler_info()["workers"])
            report.cluster_start_s = time.perf_counter() - t0

        out.mkdir(parents=True, exist_ok=True)
        header, kept = prepare_csv(csv_path, names)
        for p in points:
            if p.id in kept:
                report.rows[p.id] = kept[p.id]
        writer = RowWriter(csv_path, header)

        def record(point, summary, status, worker=""):
            write_point(out, point, summary, status, worker)
            row = make_row(point, summary, status, worker)
            writer.write(row)
            report.rows[point.id] = row
            if status.startswith("error"):
                report.errors += 1
            elif summary is not None and summary.get("fell"):
                report.fell += 1
            if bar is not None:
                bar.update(1)
                bar.set_postfix(fell=report.fell, errors=report.errors, refresh=False)

        if progress:
            bar = tqdm(total=len(points), initial=report.skipped, unit="walk", desc="sweep", dynamic_ncols=True)
        for p in todo:
            if p.error is not None:
                record(p, None, f"error: {p.error}")
        if walks:
            data_f = client.scatter(data, broadcast=True, hash=False)  # a fresh key per sweep
            by_key = {}
            t_submit = time.perf_counter()
            futures = []
            for p in walks:
                f = client.submit(run_point, p.id, p.scenario.to_tables(), sha, data_f,
                                  key=f"walk-{p.id}-{uuid.uuid4().hex[:8]}", retries=0)
                by_key[f.key] = p
                futures.append(f)
            for f in as_completed(futures):
                p = by_key[f.key]
                try:
                    res = f.result()
                except KeyboardInterrupt:
                    raise
                except BaseException as e:  # noqa: BLE001 -- KilledWorker, cancelled: recorded, go on
                    res = {"summary": None, "status": f"error: {type(e).__name__}: {e}", "worker": ""}
                now = time.perf_counter() - t_submit
                if report.first_result_s is None:
                    report.first_result_s = now
                report.run_wall_s = now
                report.ran += 1
                if res.get("worker") and "extractions" in res:
                    report.extractions[res["worker"]] = res["extractions"]
                record(p, res["summary"], res["status"], res.get("worker", ""))
                f.release()
            if report.run_wall_s > 0:
                report.walks_per_minute = 60.0 * report.ran / report.run_wall_s
    except KeyboardInterrupt:
        report.interrupted = True
    finally:
        if bar is not None:
            bar.close()
        if writer is not None:
            writer.close()
        for obj in own:
            try:
                obj.close()
            except Exception:  # noqa: BLE001
                pass
    if writer is None:          # interrupted before anything was written
        return report
    (out / "sweep.json").write_text(json.dumps({
        "grid": [[n, v] for n, v in grid], "zip": [[n, v] for n, v in zipped], "repeats": repeats,
        "scenario": str(scenario_file) if scenario_file else None, "overrides": list(overrides),
        "scheduler": scheduler or "LocalCluster", **report.as_dict()}, indent=2) + "\n")
    if plots and not report.interrupted:
        make_plots(out, list(grid) or list(zipped[:1]), points, report.rows)
    return report

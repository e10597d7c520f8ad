"""The Dask side of every study (sweep, tune, robustness): one place that connects to a
cluster and closes it, broadcasts the controller FMU to the workers and runs one walk there.

- open_cluster(...): a Cluster (the client, the FMU's bytes) for a `with` block; it closes
  the client and the LocalCluster it made, not a client it was given;
- Cluster.submit(pid, tables): one walk (run_point) on a worker; outcome(future) its result,
  a task that failed as a whole (a killed worker) turned into an "error: ..." result;
- worker_fmu(sha, data): on a worker, the FMU written and extracted once per process, so
  a worker's walks share one extraction.
"""

import atexit
import contextlib
import hashlib
import os
import shutil
import socket
import tempfile
import time
import uuid
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from dask.distributed import Client, Future, LocalCluster, as_completed
from fmpy import extract

from cosim.build.ensure import ensure_fmu
from cosim.masters.native import run_walk
from cosim.scenario.model import Scenario, ScenarioError

CONNECT_TIMEOUT = "15s"  # to an existing scheduler (--scheduler)
WORKER_WAIT_S = 120      # for the workers of a new LocalCluster
SINGLE_THREADED = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}

Log = Callable[..., object]
Result = dict[str, Any]   # run_point's: id, summary (None when the walk has none), status, worker, extractions


class ClusterError(ScenarioError):
    """The scheduler cannot be reached; nothing was run (the command exits 3)."""


def connect(scheduler: str | None = None, workers: int | None = None,
            wait: bool = True) -> tuple[Client, LocalCluster | None]:
    """(client, cluster): a Client of the scheduler at `scheduler` (tcp://HOST:PORT; cluster
    None), else of a new LocalCluster of `workers` single-threaded worker processes (default
    one per core), waited for when wait is true.  The caller closes both (open_cluster does)."""
    if scheduler:
        try:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT)
        except (OSError, TimeoutError) as e:
            raise ClusterError(f"--scheduler {scheduler}: cannot connect: {e}") from None
        return client, None
    n = workers or os.cpu_count() or 1
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                           silence_logs=40, env=SINGLE_THREADED)
    client = Client(cluster)
    if wait:
        client.wait_for_workers(n, timeout=WORKER_WAIT_S)
    return client, cluster


def fmu_payload(fmu_path: str | Path | None = None, log: Log = print) -> tuple[str, bytes]:
    """(sha256, bytes) of the LegController FMU to broadcast to the workers (built first by
    ensure_fmu when it is the default one and missing or stale); run_point takes both."""
    data = Path(ensure_fmu(fmu_path, log=log)).read_bytes()
    return hashlib.sha256(data).hexdigest(), data


@dataclass
class Cluster:
    """A client with the FMU to walk: submit() sends a walk to a worker, the FMU's bytes
    broadcast to every worker once (again if a dead worker took them along, else the walks
    after it would be cancelled for a lost dependency)."""

    client: Client
    sha: str
    data: bytes
    workers: int = 0          # when the cluster was opened
    start_s: float = 0.0      # connecting and counting the workers [s]
    _data_f: Future | None = field(default=None, init=False, repr=False)

    def broadcast(self) -> Future:
        """The FMU's bytes on every worker (scattered under a fresh key on the first call, and
        again when they were lost)."""
        if self._data_f is None or self._data_f.status != "finished":
            self._data_f = self.client.scatter(self.data, broadcast=True, hash=False)
        return self._data_f

    def submit(self, pid: str, tables: dict[str, Any]) -> Future:
        """One walk of the scenario `tables` (Scenario.to_tables()) on a worker, under a fresh
        key; its result (outcome()) carries `pid`."""
        return self.client.submit(run_point, pid, tables, self.sha, self.broadcast(),
                                  key=f"walk-{pid}-{uuid.uuid4().hex[:8]}", retries=0)


@contextlib.contextmanager
def open_cluster(scheduler: str | None = None, workers: int | None = None, client: Client | None = None,
                 fmu_path: str | Path | None = None, log: Log = print) -> Iterator[Cluster]:
    """A Cluster for a `with` block: the FMU payload, then `client` or a new connection
    (connect(scheduler, workers)); on leaving, the client and cluster made here are closed
    (whatever they raise then), a given client is left open."""
    sha, data = fmu_payload(fmu_path, log)
    t0 = time.perf_counter()
    own: list[Any] = []
    if client is None:
        client, local = connect(scheduler, workers)
        own = [client] + ([local] if local is not None else [])
    try:
        n = len(client.scheduler_info()["workers"])
        yield Cluster(client, sha, data, workers=n, start_s=time.perf_counter() - t0)
    finally:
        for obj in own:
            with contextlib.suppress(Exception):
                obj.close()


def outcome(future: Future) -> Result:
    """The result of a walk's finished future, the future released; a task that failed as a
    whole (KilledWorker, cancelled) is an "error: ..." result like run_point's own failures,
    so a study records it and goes on."""
    try:
        res = future.result()
    except KeyboardInterrupt:
        raise
    except BaseException as e:  # noqa: BLE001 -- KilledWorker, cancelled: recorded, the study goes on
        res = {"id": None, "summary": None, "status": f"error: {type(e).__name__}: {e}", "worker": ""}
    future.release()
    return res


def finished(futures: Iterable[Future]) -> Iterator[tuple[Future, Result]]:
    """(future, outcome) of each walk as it finishes."""
    for f in as_completed(list(futures)):
        yield f, outcome(f)


_FMU_CACHE: dict[str, tuple[str, str]] = {}   # fmu sha256 -> (fmu file, extracted dir), per worker process
EXTRACTIONS: list[str] = []                   # sha256 of each extraction done by this process (for the tests)


def _cleanup() -> None:
    for fmu_file, _ in _FMU_CACHE.values():
        shutil.rmtree(Path(fmu_file).parent, ignore_errors=True)
    _FMU_CACHE.clear()


atexit.register(_cleanup)


def worker_fmu(sha: str, data: bytes) -> tuple[str, str]:
    """(fmu file, extracted dir) for the FMU with this sha256, written and extracted once per
    process into a process-local temporary directory (removed when the process exits)."""
    if sha not in _FMU_CACHE:
        if hashlib.sha256(data).hexdigest() != sha:
            raise RuntimeError("FMU bytes do not match their sha256")
        tmp = Path(tempfile.mkdtemp(prefix="cosim_study_fmu_"))
        fmu_file = tmp / "LegController.fmu"
        fmu_file.write_bytes(data)
        unzipdir = extract(str(fmu_file), str(tmp / "x"))
        _FMU_CACHE[sha] = (str(fmu_file), unzipdir)
        EXTRACTIONS.append(sha)
    return _FMU_CACHE[sha]


def run_point(pid: str, scenario_tables: dict[str, Any] | Scenario, fmu_sha: str, fmu_data: bytes) -> Result:
    """One walk on a worker; never raises: {"id", "summary" (or None), "status", "worker",
    "extractions"}.  scenario_tables: Scenario.to_tables() (or a Scenario); fmu_sha,
    fmu_data: fmu_payload()'s (fmu_data may be a scattered future)."""
    worker = f"{socket.gethostname()}:{os.getpid()}"
    try:
        fmu_file, unzipdir = worker_fmu(fmu_sha, fmu_data)
        sc = scenario_tables if isinstance(scenario_tables, Scenario) else Scenario.from_tables(scenario_tables)
        s = run_walk(sc, fmu_path=Path(fmu_file), unzipdir=unzipdir).summary
        return {"id": pid, "summary": s, "status": s["status"], "worker": worker, "extractions": len(EXTRACTIONS)}
    except Exception as e:  # noqa: BLE001 -- any failure is recorded, the study goes on
        return {"id": pid, "summary": None, "status": f"error: {type(e).__name__}: {e}", "worker": worker,
                "extractions": len(EXTRACTIONS)}

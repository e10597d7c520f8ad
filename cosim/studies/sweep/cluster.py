"""The Dask side of a study, reusable by any driver (the sweep, the tuner):

- connect(scheduler, workers): a Client of an existing scheduler or of a LocalCluster;
- fmu_payload(fmu_path): the FMU's (sha256, bytes), to broadcast once (client.scatter);
- worker_fmu(sha, data): on a worker, the FMU written and extracted once per process;
- run_point(id, scenario tables, sha, data): one walk on a worker, never raising.
"""

import atexit
import hashlib
import os
import shutil
import socket
import tempfile
from pathlib import Path

from dask.distributed import Client, LocalCluster
from fmpy import extract

from cosim.build import ensure_fmu
from cosim.masters.native import run_walk
from cosim.scenario.model import Scenario
from cosim.studies.sweep.grid import SweepError

CONNECT_TIMEOUT = "15s"  # to an existing scheduler (--scheduler)


def connect(scheduler=None, workers=None, wait=True):
    """(client, cluster): a dask.distributed Client of the scheduler at `scheduler`
    (tcp://HOST:PORT; cluster None), else of a new LocalCluster of `workers` single-threaded
    worker processes (default one per core), waited for when wait is true.  The caller
    closes both.  Raises SweepError if the scheduler cannot be reached."""
    if scheduler:
        try:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT)
        except (OSError, TimeoutError) as e:
            raise SweepError(f"--scheduler {scheduler}: cannot connect: {e}") from None
        return client, None
    n = workers or os.cpu_count() or 1
    env = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                           silence_logs=40, env=env)
    client = Client(cluster)
    if wait:
        client.wait_for_workers(n, timeout=120)
    return client, cluster


def fmu_payload(fmu_path=None, log=print):
    """(sha256, bytes) of the LegController FMU to broadcast to the workers (built first by
    ensure_fmu when it is the default one and missing or stale); run_point takes both."""
    data = Path(ensure_fmu(fmu_path, log=log)).read_bytes()
    return hashlib.sha256(data).hexdigest(), data


_FMU_CACHE = {}        # fmu sha256 -> (fmu file, extracted dir), per worker process
EXTRACTIONS = []       # sha256 of each extraction done by this process (for the tests)


def _cleanup():
    for fmu_file, _ in _FMU_CACHE.values():
        shutil.rmtree(Path(fmu_file).parent, ignore_errors=True)
    _FMU_CACHE.clear()


atexit.register(_cleanup)


def worker_fmu(sha, data):
    """(fmu file, extracted dir) for the FMU with this sha256, written and extracted
    once per process into a process-local temporary directory."""
    if sha not in _FMU_CACHE:
        if hashlib.sha256(data).hexdigest() != sha:
            raise RuntimeError("FMU bytes do not match their sha256")
        tmp = Path(tempfile.mkdtemp(prefix="cosim_sweep_fmu_"))
        fmu_file = tmp / "LegController.fmu"
        fmu_file.write_bytes(data)
        unzipdir = extract(str(fmu_file), str(tmp / "x"))
        _FMU_CACHE[sha] = (str(fmu_file), unzipdir)
        EXTRACTIONS.append(sha)
    return _FMU_CACHE[sha]


def run_point(pid, scenario_tables, fmu_sha, fmu_data):
    """One walk on a worker; never raises: {"id", "summary" (or None), "status", "worker",
    "extractions"}.  scenario_tables: Scenario.to_tables() (or a Scenario); fmu_sha,
    fmu_data: fmu_payload()'s (fmu_data may be a scattered future)."""
    worker = f"{socket.gethostname()}:{os.getpid()}"
    try:
        fmu_file, unzipdir = worker_fmu(fmu_sha, fmu_data)
        sc = scenario_tables if isinstance(scenario_tables, Scenario) else Scenario.from_tables(scenario_tables)
        result = run_walk(sc, fmu_path=fmu_file, unzipdir=unzipdir)
        s = result.summary
        return {"id": pid, "summary": s, "status": s["status"], "worker": worker,
                "extractions": len(EXTRACTIONS)}
    except Exception as e:  # noqa: BLE001 -- any failure is recorded, the sweep goes on
        return {"id": pid, "summary": None, "status": f"error: {type(e).__name__}: {e}", "worker": worker,
                "extractions": len(EXTRACTIONS)}

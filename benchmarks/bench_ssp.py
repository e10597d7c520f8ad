"""The real-time factor of the SSP masters (fmpy's SSP loop, Jacobi and Gauss-Seidel, and libcosim)."""

import statistics
import time

from cosim.masters.ssp import run_walk_ssp, write_ssp
from cosim.masters.ssp.fmpy_loop import fmpy_logger

from bench_walks import interleaved, log, scenario, walk_overrides

SSP_MASTERS = {"fmpy_ssp": ("fmpy-ssp", None), "fmpy_ssp_gauss_seidel": ("fmpy-ssp", "gauss-seidel"),
               "libcosim": ("libcosim", None)}


def bench_masters(duration, reps, work):
    """The real-time factor of each SSP master (cosim.masters.ssp) on a walk of `duration`
    simulated seconds: the whole run_walk_ssp call on a prebuilt SSP (instantiation, the
    settle at initialization, the walk; the SSP packing is left out), wall and CPU time,
    medians over reps interleaved runs; a master that cannot run is reported as skipped."""
    sc = scenario(walk_overrides(duration))
    try:
        ssp = write_ssp(sc, work / "ssp", log=log)
    except Exception as e:  # noqa: BLE001  (report, do not fail the benchmark)
        return {"skipped": f"building the SSP failed: {type(e).__name__}: {e}"}
    fmpy_logger()

    def one(master, coupling):
        def f():
            w, c = time.perf_counter(), time.process_time()
            r = run_walk_ssp(sc, master, coupling=coupling, ssp_path=ssp, log=log)
            return {"wall_s": time.perf_counter() - w, "cpu_s": time.process_time() - c,
                    "status": r.summary["status"], "distance_m": r.summary["distance_m"]}
        return f

    out = {}
    variants = {}
    for key, (master, coupling) in SSP_MASTERS.items():
        try:
            one(master, coupling)()     # warm-up, and whether it runs here at all
            variants[key] = one(master, coupling)
        except Exception as e:  # noqa: BLE001
            out[key] = {"skipped": f"{type(e).__name__}: {e}"}
    for key, rr in interleaved(variants, reps).items():
        out[key] = {"realtime_factor": statistics.median(duration / r["wall_s"] for r in rr),
                    "realtime_factor_cpu": statistics.median(duration / r["cpu_s"] for r in rr),
                    "wall_s_all": [r["wall_s"] for r in rr], "status": rr[-1]["status"],
                    "distance_m": rr[-1]["distance_m"], "duration_s": duration, "reps": reps,
                    "method": "whole run_walk_ssp call on a prebuilt SSP (instantiation, settle, walk)"}
    return out


"""Memory and scaling: an fmu walk in a fresh process (run.py --child-walk), its peak
resident set and the cost per simulated second at its start and its end."""

import json
import resource
import subprocess
import sys
import time
from pathlib import Path

from bench_walks import LoopClock, rss_mb, scenario, timed_walk, walk_overrides

RUN = Path(__file__).resolve().with_name("run.py")


def vm_hwm_mb():
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    return float("nan")


def child_walk(duration, fmu):
    """One fmu walk with results recorded, in this (fresh) process; prints one JSON line."""
    sc = scenario(walk_overrides(duration))
    before = rss_mb()
    hook = LoopClock(sc, rss_every=int(round(1.0 / sc.comm_step)))
    out, res = timed_walk(sc, "fmu", fmu, None, hook=hook)
    out.update({"duration_s": duration, "rss_before_walk_mb": before, "rss_after_walk_mb": rss_mb(),
                "vm_hwm_mb": vm_hwm_mb(), "ru_maxrss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                "records_mb": res.records.nbytes / 2**20, "rss_trace": hook.rss})
    print(json.dumps(out))


def run_child(duration, fmu):
    cmd = [sys.executable, str(RUN), "--child-walk", repr(duration), "--fmu", str(fmu)]
    w = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=7200)
    wall = time.perf_counter() - w
    if proc.returncode != 0:
        raise RuntimeError(f"child walk {duration} s failed: {proc.stderr[-500:]}")
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    out["process_wall_s"] = wall
    tr = out.pop("rss_trace")
    # growth of the resident set during the walk, excluding the first simulated second
    if len(tr) >= 3:
        (t0, r0, *_), (t1, r1, *_) = tr[1], tr[-1]
        out["rss_growth_mb_per_min"] = (r1 - r0) / (t1 - t0) * 60 if t1 > t0 else 0.0
        out["rss_trace_mb"] = [round(x[1], 1) for x in tr[:: max(1, len(tr) // 10)]]
        # cost per simulated second of the first and the last (up to) 10 s of the walk
        m = min(10, (len(tr) - 1) // 2)
        if m >= 1:
            def seg(a, b):
                return {"wall_per_sim_s": (b[2] - a[2]) / (b[0] - a[0]), "cpu_per_sim_s": (b[3] - a[3]) / (b[0] - a[0])}
            out["first_segment"] = {"sim_s": [tr[0][0], tr[m][0]], **seg(tr[0], tr[m])}
            out["last_segment"] = {"sim_s": [tr[-1 - m][0], tr[-1][0]], **seg(tr[-1 - m], tr[-1])}
    return out


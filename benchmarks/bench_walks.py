"""The benchmark's walks: the scenario at a given length, the clock on the master's
stepping loop, one timed walk, the interleaving of variants and the medians over their runs."""

import os
import platform
import statistics
import sys
import time
from pathlib import Path

from cosim.masters.native import run_walk
from cosim.scenario.model import Scenario
from lc_core.interface import LEGS


def log(*a):
    print(*a, file=sys.stderr, flush=True)


def scenario(overrides=()):
    return Scenario.load(None, list(overrides))


def walk_overrides(duration, comm_step=None, record=True):
    o = [f"sim.duration={duration!r}"]
    if comm_step is not None:
        o.append(f"sim.comm_step={comm_step!r}")
    if not record:
        o.append(f"sim.output_interval={duration!r}")
    return o


def loop_shape(sc):
    """(h, n_settle, n_steps, rec_every) exactly as cosim.masters.native.run_walk computes them."""
    return sc.comm_step, sc.sim.settle_steps, sc.sim.n_steps, sc.sim.record_every


class LoopClock:
    """Identity input_hook that takes the clock at the first exchange of t = 0 and of the
    last communication point t = n h: between the two lie exactly n iterations of the
    master's loop (exchange, recording, set_torques, plant step, bank step, read_legs)."""

    def __init__(self, sc, rss_every=0):
        h, _, n, _ = loop_shape(sc)
        self.h, self.n = h, n
        self.t_last = n * h - 0.5 * h
        self.first = LEGS[0]
        self.w0 = self.w1 = self.c0 = self.c1 = None
        self.rss_every = rss_every            # sample VmRSS every rss_every steps (0: never)
        self.rss = []

    def __call__(self, t, leg, inputs):
        if leg == self.first:
            if t == 0.0:
                self.w0, self.c0 = time.perf_counter(), time.process_time()
            elif t >= self.t_last:
                self.w1, self.c1 = time.perf_counter(), time.process_time()
            if self.rss_every:
                k = int(round(t / self.h))
                if k % self.rss_every == 0:
                    self.rss.append((t, rss_mb(), time.perf_counter(), time.process_time()))
        return inputs

    @property
    def complete(self):
        return self.w0 is not None and self.w1 is not None


def timed_walk(sc, backend, fmu, unzipdir, hook=None):
    clock = hook or LoopClock(sc)
    w = time.perf_counter()
    res = run_walk(sc, backend=backend, fmu_path=fmu, unzipdir=unzipdir, input_hook=clock)
    total = time.perf_counter() - w
    h, _, n, _ = loop_shape(sc)
    s = res.summary
    out = {"total_s": total, "status": s["status"], "fell": s["fell"], "distance_m": s["distance_m"],
           "sim_s": n * h, "steps": n, "realtime_factor_total": s["realtime_factor"], "n_records": len(res.records)}
    if clock.complete:
        out["loop_s"] = clock.w1 - clock.w0
        out["loop_cpu_s"] = clock.c1 - clock.c0
    else:   # fell or failed before the end: the whole call is all we have
        out["loop_s"] = total
        out["loop_cpu_s"] = float("nan")
        out["loop_incomplete"] = True
    return out, res


def rss_mb():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def med(runs, key="loop_s"):
    return statistics.median(r[key] for r in runs)


def per_step_us(runs):
    return statistics.median(r["loop_s"] / r["steps"] for r in runs) * 1e6


def rtf(runs):
    return statistics.median(r["sim_s"] / r["loop_s"] for r in runs)


def interleaved(variants, reps):
    """variants: {name: callable() -> dict}; reps rounds, starting variant rotated."""
    names = list(variants)
    runs = {n: [] for n in names}
    for r in range(reps):
        order = names[r % len(names):] + names[:r % len(names)]
        for n in order:
            runs[n].append(variants[n]())
    return runs


def machine():
    info = {"python": platform.python_version(), "platform": platform.platform(), "cpus": os.cpu_count()}
    try:
        info["affinity_cpus"] = len(os.sched_getaffinity(0))
    except AttributeError:
        pass
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                info["cpu"] = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    info["loadavg_start"] = os.getloadavg()
    return info


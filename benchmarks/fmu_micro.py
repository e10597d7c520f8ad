#!/usr/bin/env python3
"""Micro-benchmark of one co-simulation round of the LegController FMU, through fmpy.

    python benchmarks/fmu_micro.py [--n N] [--blocks B] [--json FILE]

One round is what the master does per leg and per 1 ms step:
    setReal(f_n, theta[1..3], dtheta[1..3]) + doStep(t, 1 ms) + getReal(tau[1..3]).
It is timed B blocks of N rounds (default 20 x 1000) after a warm-up block, on one FMU
instance loaded with fmpy, and the same round on the plain core in-process
(LegController.set_inputs + step + get_action) for comparison.  Each round is timed on
its own (time.perf_counter_ns, ~0.1 us of overhead included); the table gives the
median and the interquartile range over all timed rounds, and the median of the block
means.  The input schedule makes the leg cycle (load 0.7 s, unload 0.3 s), so
transitions and both trajectories are part of the measurement.

The FMU is built into fmus/ (cosim.build) if it is missing or older than its sources.
"""

import argparse
import json
import math
import platform
import statistics
import sys
import time
from pathlib import Path

from cosim import build, paths
from lc_core.interface import LEG_INPUTS, TAU_NAMES

H_STEP = 1e-3


def ensure_fmu(out_dir):
    """Build out_dir/LegController.fmu if missing or stale; return (path, built)."""
    target = Path(out_dir) / "LegController.fmu"
    newest = max(p.stat().st_mtime for p in build.source_files())
    if target.exists() and target.stat().st_mtime >= newest:
        return target, False
    return build.build(Path(out_dir)), True


def schedule(n_rounds):
    """Input rows [f_n, theta1..3, dtheta1..3]: the leg is loaded 0.7 s, unloaded 0.3 s,
    the measured joints wobble around a stance posture (foot near (0, 0.155) m)."""
    from lc_core import kinematics

    th0 = kinematics.inverse((0.0, 0.155), (0.0, 0.0), 0.07, 0.08, 0.05)[0]
    rows = []
    for k in range(n_rounds):
        t = k * H_STEP
        f_n = 20.0 if (k % 1000) < 700 else 0.0
        th = [th0[j] + 0.05 * math.sin(2 * math.pi * t + j) for j in range(3)]
        dth = [0.05 * 2 * math.pi * math.cos(2 * math.pi * t + j) for j in range(3)]
        rows.append([f_n, *th, *dth])
    return rows


def summarize(samples_ns, block_means_ns):
    q1, med, q3 = statistics.quantiles(samples_ns, n=4, method="inclusive")
    return {"median_us": med / 1e3, "q1_us": q1 / 1e3, "q3_us": q3 / 1e3, "iqr_us": (q3 - q1) / 1e3,
            "block_mean_median_us": statistics.median(block_means_ns) / 1e3,
            "rounds": len(samples_ns)}


def bench_fmu(fmu_path, rows, n, blocks):
    import fmpy
    from fmpy.fmi2 import FMU2Slave

    unzipdir = fmpy.extract(str(fmu_path))
    md = fmpy.read_model_description(unzipdir)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="bench")
    fmu.instantiate(loggingOn=False)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setReal([vr[n_] for n_ in LEG_INPUTS], rows[0])
    fmu.exitInitializationMode()
    vr_in = [vr[n_] for n_ in LEG_INPUTS]
    vr_tau = [vr[n_] for n_ in TAU_NAMES]
    setReal, doStep, getReal = fmu.setReal, fmu.doStep, fmu.getReal
    clock = time.perf_counter_ns
    parts = {"setReal": [], "doStep": [], "getReal": []}
    samples, block_means = [], []
    t, k = 0.0, 0
    tau = None
    for b in range(blocks + 1):          # block 0 is the warm-up
        blk = []
        for _ in range(n):
            row = rows[k]
            c0 = clock()
            setReal(vr_in, row)
            c1 = clock()
            doStep(t, H_STEP)
            c2 = clock()
            tau = getReal(vr_tau)
            c3 = clock()
            t += H_STEP
            k += 1
            blk.append(c3 - c0)
            if b:
                parts["setReal"].append(c1 - c0)
                parts["doStep"].append(c2 - c1)
                parts["getReal"].append(c3 - c2)
        if b:
            samples.extend(blk)
            block_means.append(sum(blk) / len(blk))
    final_stance = fmu.getBoolean([vr["stance"]])[0]
    fmu.terminate()
    fmu.freeInstance()
    assert all(math.isfinite(x) for x in tau)
    out = summarize(samples, block_means)
    out["parts_median_us"] = {name: statistics.median(v) / 1e3 for name, v in parts.items()}
    out["final_tau"] = list(tau)
    out["final_stance"] = bool(final_stance)
    return out


def bench_core(rows, n, blocks):
    from lc_core import LegController

    lc = LegController()
    f0, *r = rows[0]
    lc.set_inputs(f_n=f0, theta=r[0:3], dtheta=r[3:6])
    lc.reset(0.0)
    set_inputs, step, get_action = lc.set_inputs, lc.step, lc.get_action
    clock = time.perf_counter_ns
    samples, block_means = [], []
    t, k = 0.0, 0
    tau = None
    for b in range(blocks + 1):
        blk = []
        for _ in range(n):
            row = rows[k]
            c0 = clock()
            set_inputs(f_n=row[0], theta=row[1:4], dtheta=row[4:7])
            step(t, H_STEP)
            tau = get_action()
            c1 = clock()
            t += H_STEP
            k += 1
            blk.append(c1 - c0)
        if b:
            samples.extend(blk)
            block_means.append(sum(blk) / len(blk))
    out = summarize(samples, block_means)
    out["final_tau"] = list(tau)
    out["transitions"] = lc.n_transitions
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1000, help="rounds per block (default 1000)")
    ap.add_argument("--blocks", type=int, default=20, help="timed blocks (default 20)")
    ap.add_argument("--out", type=Path, default=paths.fmu_dir(), help=f"FMU folder (default {paths.fmu_dir()})")
    ap.add_argument("--json", type=Path, help="write the figures to this JSON file")
    args = ap.parse_args(argv)
    if args.n < 1 or args.blocks < 1:
        ap.error("--n and --blocks must be >= 1")

    fmu_path, built = ensure_fmu(args.out)
    rows = schedule((args.blocks + 1) * args.n)
    fmu = bench_fmu(fmu_path, rows, args.n, args.blocks)
    core = bench_core(rows, args.n, args.blocks)

    # both saw the same inputs: the torques at the end must agree
    same = all(abs(a - b) <= 1e-12 for a, b in zip(fmu["final_tau"], core["final_tau"]))

    print(f"LegController round: setReal(7) + doStep(1 ms) + getReal(3)   "
          f"[{args.blocks} blocks x {args.n} rounds, Python {platform.python_version()}]")
    print(f"FMU: {fmu_path}{' (built now)' if built else ''}")
    print()
    print(f"{'':14s} {'median us':>10s} {'IQR us':>8s} {'q1..q3 us':>16s} {'block-mean med':>15s}")
    for name, r in (("FMU (fmpy)", fmu), ("core in-proc", core)):
        print(f"{name:14s} {r['median_us']:10.2f} {r['iqr_us']:8.2f} "
              f"{r['q1_us']:7.2f}..{r['q3_us']:<7.2f} {r['block_mean_median_us']:15.2f}")
    p = fmu["parts_median_us"]
    print()
    print(f"FMU round by call (medians): setReal {p['setReal']:.2f} us, doStep {p['doStep']:.2f} us, "
          f"getReal {p['getReal']:.2f} us")
    print(f"FMU / core (medians): {fmu['median_us'] / core['median_us']:.2f}x; "
          f"FMI overhead ~ {fmu['median_us'] - core['median_us']:.2f} us per round")
    print(f"core transitions during the run: {core['transitions']}; final torques agree: {same}")

    if args.json:
        figures = {"rounds_per_block": args.n, "blocks": args.blocks, "step_size_s": H_STEP,
                   "python": platform.python_version(), "fmu_path": str(fmu_path), "fmu": fmu,
                   "core": core, "final_tau_agree": same}
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(figures, indent=2) + "\n")
        print(f"wrote {args.json}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())

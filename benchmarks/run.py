#!/usr/bin/env python3
"""How close the co-simulation runs to the physics engine's own speed.

    python benchmarks/run.py [--quick] [--json FILE] [--fmu PATH] [--reps N] [--duration S]

One process, default robot and scenario, 1 ms communication step.  The variants are run
interleaved (A B C ... A B C ..., the starting variant rotated each repetition) and the
medians are reported; see benchmarks/README.md for the methods.  In short:

- physics floor: the same Plant, stepped for the same simulated time without a controller,
  with the same sensor reads as the master (read_legs every step, trunk() every output
  interval).  Three torque programmes, all after the same settle:
    replay  the walk's own torque sequence, recorded from a walk of the same scenario and
            played back (zero-order hold): the robot walks exactly the same (checked: the
            trunk's trajectory is bit-identical), so the contacts are those of the walk;
            this is the floor the ratios use;
    hold    constant torques = the PD torques at the end of the standing settle
            (gravity compensation in the standing posture);
    zero    zero torques: the robot crouches onto its knees (more contacts);
- direct: run_walk(backend="direct"), the four cores in-process, same master loop;
- fmu: run_walk(backend="fmu"), the shipped configuration (fmpy, four FMU instances);
- fmu, no recording: the same with sim.output_interval = sim.duration (what recording costs);
- fmu micro: one setReal + doStep + getReal round of one instance through fmpy, the same
  round as FMUBank does it (preallocated ctypes buffers, + getBoolean), the core in-process,
  and the round through the C host of the compliance tests (tests/c_host/fmi2_host.c);
- the cost split of the fmu run: from cProfile (tottime by function, in categories) and by
  subtraction of the unprofiled medians;
- comm steps 0.5, 1, 2 ms;
- the engines: the bare step, the physics floor, the direct and fmu walks on PyBullet and on
  MuJoCo (sim.engine), interleaved, and the MuJoCo fmu walk's real-time factor over PyBullet's;
- (full run only) peak RSS of a 60 s walk, and wall time / memory at 10, 60, 300 s of
  simulated time, each in a subprocess.

Walk timings are of the master's stepping loop only (t = 0 to the end, without setup,
settle and summary): an identity input_hook takes the clock at the first exchange of t = 0
and of the last communication point.  The whole run_walk call is reported too.
--quick is a few seconds for CI; the full run takes several minutes.

The parts: bench_walks.py (the timed walks), bench_physics.py (the physics floor),
bench_engines.py (both physics engines), bench_rounds.py (one round of one instance), bench_profile.py (the cost split),
bench_memory.py (memory and scaling), bench_ssp.py (the SSP masters), bench_report.py
(the printed report and the JSON file); this file assembles them and is the command line.
"""

import argparse
import os
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
if str(HERE) not in sys.path:    # run through runpy (cosim bench), the script's folder is not on sys.path
    sys.path.insert(0, str(HERE))

import fmpy  # noqa: E402

from cosim.masters.native import ensure_fmu  # noqa: E402

from bench_engines import engines_section  # noqa: E402
from bench_memory import child_walk, run_child  # noqa: E402
from bench_physics import bare_run, floor_run, record_walk, replay_matches  # noqa: E402
from bench_profile import profiled_walk  # noqa: E402
from bench_report import print_report, write_json  # noqa: E402
from bench_rounds import bench_c_host, bench_micro, compile_c_host  # noqa: E402
from bench_ssp import SSP_MASTERS, bench_masters  # noqa: E402
from bench_walks import (  # noqa: E402
    interleaved,
    log,
    loop_shape,
    machine,
    med,
    per_step_us,
    rtf,
    scenario,
    timed_walk,
    walk_overrides,
)

# run sizes: the full run is for the note, --quick for CI (a few seconds)
FULL = dict(duration=20.0, reps=5, sweep_duration=10.0, sweep_reps=3, profile_duration=10.0,
            micro_n=1000, micro_blocks=20, chost_rounds=(1000, 11000), chost_reps=3,
            memory=(10.0, 60.0, 300.0), masters_duration=10.0, masters_reps=2, engines_duration=10.0, engines_reps=3)
QUICK = dict(duration=1.0, reps=2, sweep_duration=0.3, sweep_reps=1, profile_duration=0.5,
             micro_n=200, micro_blocks=3, chost_rounds=(100, 600), chost_reps=1, memory=(),
             masters_duration=0.0, masters_reps=1, engines_duration=0.5, engines_reps=1)     # masters: --masters S
COMM_STEPS = (0.0005, 0.001, 0.002)

TARGETS = {  # key: (comparison, bound); see docs/benchmarks.md
    "fmu_over_direct": ("<=", 1.15),
    "fmu_over_physics": ("<=", 1.6),
    "physics_floor_over_bare_step": ("<=", 1.25),
    "realtime_factor_fmu": (">=", 15.0),
    "realtime_factor_libcosim": (">=", 4.0),
    "realtime_factor_fmpy_ssp": (">=", 4.0),
    "peak_rss_mb_60s": ("<=", 400.0),
}


# ------------------------------------------------------------------ the main comparison
def main_comparison(cfg, sc, sc_norec, rec, fmu, unzipdir):
    """The seven variants, interleaved; their medians, and whether the floor and the bare
    step move the robot exactly as the walk did."""
    traj = {}

    def floor(mode):
        def f():
            out, tr = floor_run(sc, rec, mode)
            traj[mode] = tr
            return out
        return f

    variants = {
        "physics bare step": lambda: bare_run(sc, rec),
        "physics floor (replay)": floor("replay"),
        "physics floor (hold)": floor("hold"),
        "physics floor (zero)": floor("zero"),
        "direct": lambda: timed_walk(sc, "direct", fmu, unzipdir)[0],
        "fmu": lambda: timed_walk(sc, "fmu", fmu, unzipdir)[0],
        "fmu, no recording": lambda: timed_walk(sc_norec, "fmu", fmu, unzipdir)[0],
    }
    runs = interleaved(variants, cfg["reps"])
    table = {name: variant_row(rr) for name, rr in runs.items()}
    return table, runs, traj


def variant_row(rr):
    """The medians over one variant's runs rr."""
    row = {"us_per_step": per_step_us(rr), "realtime_factor": rtf(rr), "loop_s_median": med(rr),
           "us_per_step_cpu": statistics.median(r["loop_cpu_s"] / r["steps"] for r in rr) * 1e6,
           "loop_s_all": [r["loop_s"] for r in rr],
           "cpu_over_wall": statistics.median(r["loop_cpu_s"] / r["loop_s"] for r in rr)}
    if "total_s" in rr[0]:
        row["total_s_median"] = med(rr, "total_s")
        row["realtime_factor_total"] = statistics.median(r["realtime_factor_total"] for r in rr)
        row["status"] = rr[-1]["status"]
        row["distance_m"] = rr[-1]["distance_m"]
        row["all_identical"] = len({r["distance_m"] for r in rr}) == 1
    else:
        row["final_height_m"] = rr[-1]["final_height_m"]
        row["contacts_at_end"] = rr[-1]["contacts_at_end"]
    return row


def ratios(table):
    """The ratios between the variants (wall and CPU time), the real-time factors, and the
    cost split by subtraction of the medians."""
    u = {k: v["us_per_step"] for k, v in table.items()}
    fl = u["physics floor (replay)"]
    res = {"fmu_over_direct": u["fmu"] / u["direct"], "fmu_over_physics": u["fmu"] / fl,
           "fmu_over_physics_hold": u["fmu"] / u["physics floor (hold)"],
           "fmu_over_physics_zero": u["fmu"] / u["physics floor (zero)"],
           "direct_over_physics": u["direct"] / fl,
           "physics_floor_over_bare_step": fl / u["physics bare step"],
           "realtime_factor_bare_step": table["physics bare step"]["realtime_factor"]}
    uc = {k: v["us_per_step_cpu"] for k, v in table.items()}
    res["fmu_over_direct_cpu"] = uc["fmu"] / uc["direct"]          # the same ratios in CPU time
    res["fmu_over_physics_cpu"] = uc["fmu"] / uc["physics floor (replay)"]
    res["physics_floor_over_bare_step_cpu"] = uc["physics floor (replay)"] / uc["physics bare step"]
    res["realtime_factor_fmu"] = table["fmu"]["realtime_factor"]
    res["realtime_factor_fmu_total"] = table["fmu"]["realtime_factor_total"]
    res["realtime_factor_fmu_cpu"] = table["fmu"]["realtime_factor"] / table["fmu"]["cpu_over_wall"]
    res["realtime_factor_direct"] = table["direct"]["realtime_factor"]
    res["realtime_factor_physics"] = table["physics floor (replay)"]["realtime_factor"]
    rec_cost = max(0.0, u["fmu"] - u["fmu, no recording"])
    res["split_by_subtraction_us_per_step"] = {
        "physics + sensor reads (floor, replay)": fl,
        "recording (records, trunk read, fall test)": rec_cost,
        "controller code + master loop (direct - floor - recording)": max(0.0, u["direct"] - fl - rec_cost),
        "FMI overhead (fmu - direct)": u["fmu"] - u["direct"],
        "total (fmu)": u["fmu"],
    }
    return res


# ------------------------------------------------------------------ the other sections
def micro_section(cfg, fmu, unzipdir, sc, work):
    """One round of one instance (fmpy's API, the banks, the C host) and the figures taken from it."""
    micro = bench_micro(fmu, unzipdir, sc, cfg["micro_n"], cfg["micro_blocks"])
    exe, why = compile_c_host(work)
    if exe is not None:
        try:
            micro["c_host"] = bench_c_host(exe, unzipdir, sc, cfg["chost_rounds"], cfg["chost_reps"], work)
        except Exception as e:          # report, do not fail the benchmark
            micro["c_host"] = {"skipped": f"{type(e).__name__}: {e}"}
    else:
        micro["c_host"] = {"skipped": why}
    res = {"micro": micro, "fmu_micro_us": micro["fmpy_api"]["median_us"],
           "fmu_micro_bank_us": micro["fmu_bank"]["median_us"], "core_micro_us": micro["direct_bank"]["median_us"],
           "core_us_per_step": micro["direct_bank"]["median_us"]}     # one leg's core, exchange + step
    if "round_us" in micro["c_host"]:
        res["fmu_micro_c_host_us"] = micro["c_host"]["round_us"]
    return res


def comm_steps_section(cfg, fmu, unzipdir):
    """The direct and fmu walks at each communication step of COMM_STEPS, interleaved."""
    sv = {}
    for hh in COMM_STEPS:
        s_ = scenario(walk_overrides(cfg["sweep_duration"], comm_step=hh))
        for b in ("direct", "fmu"):
            sv[(hh, b)] = (lambda s_=s_, b=b: timed_walk(s_, b, fmu, unzipdir)[0])
    sruns = interleaved(sv, cfg["sweep_reps"])
    sweep = {}
    for hh in COMM_STEPS:
        d, f = sruns[(hh, "direct")], sruns[(hh, "fmu")]
        sweep[f"{hh * 1e3:g} ms"] = {
            "comm_step_s": hh, "fmu_us_per_step": per_step_us(f), "direct_us_per_step": per_step_us(d),
            "realtime_factor_fmu": rtf(f), "realtime_factor_direct": rtf(d),
            "fmu_over_direct": per_step_us(f) / per_step_us(d),
            "status": f[-1]["status"], "distance_m": f[-1]["distance_m"]}
    return sweep


def memory_section(durations, fmu):
    """fmu walks of each duration, each in a subprocess, bracketed: the shorter walks run
    before and after the longest one (the machine's load drifts over minutes); each row is
    the mean of its runs."""
    durs = list(durations)
    all_runs = {f"{d:g} s": [] for d in durs}
    for dur in durs + durs[-2::-1]:
        log(f"  {dur:g} s ...  (load {os.getloadavg()[0]:.2f})")
        all_runs[f"{dur:g} s"].append(run_child(dur, fmu))
    mem = {}
    for k, rr in all_runs.items():
        row = dict(rr[0])
        for key in ("loop_s", "loop_cpu_s", "total_s", "process_wall_s"):
            row[key] = statistics.fmean(r[key] for r in rr)
        row["vm_hwm_mb"] = max(r["vm_hwm_mb"] for r in rr)
        row["runs"] = len(rr)
        row["loop_s_each"] = [r["loop_s"] for r in rr]
        mem[k] = row
    res = {"memory_scaling": mem}
    if "60 s" in mem:
        res["peak_rss_mb_60s"] = mem["60 s"]["vm_hwm_mb"]
    per_s = {k: v["loop_s"] / v["sim_s"] for k, v in mem.items()}
    cpu_s = {k: v["loop_cpu_s"] / v["sim_s"] for k, v in mem.items()}
    first, last = list(per_s)[0], list(per_s)[-1]
    longest = mem[last]
    res["scaling"] = {"loop_wall_per_sim_s": per_s, "loop_cpu_per_sim_s": cpu_s,
                      "longest_over_shortest": per_s[last] / per_s[first],
                      "longest_over_shortest_cpu": cpu_s[last] / cpu_s[first],
                      "longest_walk_first_segment": longest.get("first_segment"),
                      "longest_walk_last_segment": longest.get("last_segment")}
    return res


def targets(res):
    """Each target of TARGETS whose figure was measured: the figure, the bound, met or not."""
    tg = {}
    for key, (op, bound) in TARGETS.items():
        if key in res:
            v = res[key]
            tg[key] = {"value": v, "target": f"{op} {bound:g}", "met": v <= bound if op == "<=" else v >= bound}
    return tg


# ------------------------------------------------------------------ the benchmark
def run(cfg, fmu, quick):
    work = Path(tempfile.mkdtemp(prefix="lc_bench_"))
    try:
        return _run(cfg, fmu, quick, work)
    finally:
        shutil.rmtree(work, ignore_errors=True)


def _main_part(res, cfg, fmu, unzipdir):
    """The walk's torques recorded, a warm-up, then the interleaved main comparison and its ratios."""
    D = cfg["duration"]
    sc = scenario(walk_overrides(D))
    sc_norec = scenario(walk_overrides(D, record=False))
    h, n_settle, n, rec_every = loop_shape(sc)
    res["walk"] = {"duration_s": D, "comm_step_s": h, "settle_steps": n_settle, "steps": n,
                   "output_interval_steps": rec_every, "reps": cfg["reps"]}
    log(f"recording the walk's torques ({D} s, direct) ...")
    rec, ref = record_walk(sc)
    res["walk"]["reference"] = {"status": ref.summary["status"], "distance_m": ref.summary["distance_m"]}
    # warm-up (imports, first FMU instantiation, caches), not timed
    timed_walk(scenario(walk_overrides(0.05)), "fmu", fmu, unzipdir)
    floor_run(scenario(walk_overrides(0.05)), record_walk(scenario(walk_overrides(0.05)))[0], "replay")

    log(f"main comparison: {cfg['reps']} interleaved repetitions of {D} s ...")
    table, runs, traj = main_comparison(cfg, sc, sc_norec, rec, fmu, unzipdir)
    table["physics floor (replay)"]["identical_to_walk"] = replay_matches(traj["replay"], ref.records)
    bare = table["physics bare step"]
    bare["identical_to_walk"] = runs["physics bare step"][-1].pop("final_position") == tuple(traj["replay"][-1])
    for r_ in runs["physics bare step"]:
        r_.pop("final_position", None)
    res["variants"] = table
    res.update(ratios(table))
    return sc


def _run(cfg, fmu, quick, work):
    t_start = time.perf_counter()
    res = {"mode": "quick" if quick else "full", "machine": machine(), "fmu": str(fmu), "config": dict(cfg)}
    unzipdir = fmpy.extract(str(fmu), str(work / "fmu"))
    sc = _main_part(res, cfg, fmu, unzipdir)
    res["machine"]["loadavg_after_main"] = os.getloadavg()

    log(f"the engines: {cfg['engines_duration']} s walks, {cfg['engines_reps']} reps ...")
    eng = engines_section({"duration": cfg["engines_duration"], "reps": cfg["engines_reps"]}, fmu, unzipdir)
    res["engines"] = eng
    res["realtime_factor_fmu_mujoco"] = eng["mujoco"]["realtime_factor_fmu"]
    res["mujoco_over_pybullet_realtime_factor_fmu"] = eng["mujoco_over_pybullet_realtime_factor_fmu"]
    log(f"profiling one fmu walk ({cfg['profile_duration']} s) ...")
    res["profile"] = profiled_walk(scenario(walk_overrides(cfg["profile_duration"])), fmu, unzipdir)
    log("micro-benchmarks ...")
    res.update(micro_section(cfg, fmu, unzipdir, sc, work))
    log(f"communication steps {COMM_STEPS} ({cfg['sweep_duration']} s, {cfg['sweep_reps']} reps) ...")
    res["comm_steps"] = comm_steps_section(cfg, fmu, unzipdir)
    if cfg["masters_duration"]:       # the SSP masters (full run; --quick with --masters S)
        log(f"SSP masters ({cfg['masters_duration']:g} s walk, {cfg['masters_reps']} reps) ...")
        ms = bench_masters(cfg["masters_duration"], cfg["masters_reps"], work)
        res["masters"] = ms
        for key in SSP_MASTERS:
            if "realtime_factor" in ms.get(key, {}):
                res[f"realtime_factor_{key}"] = ms[key]["realtime_factor"]
    if cfg["memory"]:                 # memory and scaling (full run only)
        log(f"memory and scaling: fmu walks of {cfg['memory']} s, each in a subprocess ...")
        res.update(memory_section(cfg["memory"], fmu))
    res["targets"] = targets(res)
    res["machine"]["loadavg_end"] = os.getloadavg()
    res["benchmark_wall_s"] = time.perf_counter() - t_start
    return res


# ------------------------------------------------------------------ the command line
def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="short run for CI (a few seconds)")
    ap.add_argument("--json", type=Path, help="write the figures to this JSON file")
    ap.add_argument("--fmu", type=Path, help="LegController.fmu to use (default: fmus/, built if stale)")
    ap.add_argument("--reps", type=int, help="interleaved repetitions of the main comparison")
    ap.add_argument("--duration", type=float, help="simulated seconds of the main comparison")
    ap.add_argument("--masters", type=float, help="simulated seconds of the SSP masters' walks (0: skip; "
                    "default 10 in the full run, 0 with --quick)")
    ap.add_argument("--child-walk", type=float, help=argparse.SUPPRESS)
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["--"]:      # `cosim bench -- --quick` passes its separator on
        argv = argv[1:]
    args = ap.parse_args(argv)
    fmu = args.fmu.resolve() if args.fmu else ensure_fmu(log=log)
    if args.child_walk is not None:
        child_walk(args.child_walk, fmu)
        return 0
    cfg = dict(QUICK if args.quick else FULL)
    if args.reps:
        cfg["reps"] = args.reps
    if args.duration:
        cfg["duration"] = args.duration
    if args.masters is not None:
        cfg["masters_duration"] = args.masters
    r = run(cfg, fmu, args.quick)
    print_report(r)
    if args.json:
        write_json(r, args.json)
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

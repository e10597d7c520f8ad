"""The benchmark's report: printed to stdout, and the result dict as a JSON file."""

import json


def _print_main(r):
    """The machine, the variants' table, the ratios and the real-time factors."""
    w = r["walk"]
    m = r["machine"]
    print(f"Co-simulation speed vs physics floor  [{r['mode']} run; default robot and scenario; "
          f"comm step {w['comm_step_s'] * 1e3:g} ms; {w['duration_s']:g} s simulated; "
          f"{w['reps']} interleaved reps, medians]")
    print(f"machine: {m.get('cpu', '?')}, {m['cpus']} CPUs, Python {m['python']}, 1-min load "
          f"{m['loadavg_start'][0]:.2f} at start, {m['loadavg_after_main'][0]:.2f} after the main comparison, "
          f"{m['loadavg_end'][0]:.2f} at the end")
    print()
    print(f"{'variant':28s} {'us/step':>9s} {'RTF':>7s} {'x floor':>8s} {'cpu/wall':>9s}  notes")
    fl = r["variants"]["physics floor (replay)"]["us_per_step"]
    for name, v in r["variants"].items():
        if "status" in v:
            note = f"distance {v['distance_m']:.4f} m, {v['status']}; whole call RTF {v['realtime_factor_total']:.1f}"
        else:
            c = v["contacts_at_end"]
            note = (f"end height {v['final_height_m']:.3f} m, {c['total']} contacts ({c['non_foot']} not feet)")
            if "identical_to_walk" in v and name == "physics bare step":
                note += f"; final trunk position identical to the replay floor's: {v['identical_to_walk']}"
            elif "identical_to_walk" in v:
                note += f"; trunk trajectory identical to the walk: {v['identical_to_walk']}"
        print(f"{name:28s} {v['us_per_step']:9.1f} {v['realtime_factor']:7.1f} {v['us_per_step'] / fl:8.2f} "
              f"{v['cpu_over_wall']:9.2f}  {note}")
    print()
    print(f"fmu / direct {r['fmu_over_direct']:.3f};  fmu / physics floor {r['fmu_over_physics']:.3f} "
          f"(hold {r['fmu_over_physics_hold']:.3f}, zero {r['fmu_over_physics_zero']:.3f});  "
          f"direct / floor {r['direct_over_physics']:.3f};  floor / bare step {r['physics_floor_over_bare_step']:.3f}")
    print(f"the same in CPU time: fmu / direct {r['fmu_over_direct_cpu']:.3f};  fmu / physics floor "
          f"{r['fmu_over_physics_cpu']:.3f}   (cpu/wall < 1: the machine is shared)")
    print(f"real-time factor of the fmu walk: {r['realtime_factor_fmu']:.1f} (loop), "
          f"{r['realtime_factor_fmu_cpu']:.1f} (loop, CPU time), {r['realtime_factor_fmu_total']:.1f} "
          f"(whole run_walk call incl. setup and settle)")
    print()


def _print_split(r):
    """The fmu run's cost split, by subtraction and from the profiler."""
    print("cost split of the fmu run, by subtraction of the medians [us/step]:")
    tot = r["split_by_subtraction_us_per_step"]["total (fmu)"]
    for k, v in r["split_by_subtraction_us_per_step"].items():
        print(f"  {k:62s} {v:8.1f}  {100 * v / tot:5.1f} %")
    p = r["profile"]
    print(f"cost split of the fmu run, cProfile tottime by category ({p['wall_s_profiled']:.2f} s profiled; "
          f"fractions of the loop):")
    for k, v in p["loop_fractions"].items():
        print(f"  {k:62s} {p['seconds'][k]:8.3f} s {100 * v:5.1f} %")
    print(f"  {'(setup/teardown/summary, excluded)':62s} {p['seconds']['setup/teardown/summary']:8.3f} s")
    print("  top functions by tottime:")
    for t in p["top_tottime"][:8]:
        print(f"    {t['tottime_s']:7.3f} s {t['calls']:8d} calls  {t['function']:55s} [{t['category']}]")
    print()


def _print_micro(r):
    """One round of one instance, and the SSP masters."""
    mi = r["micro"]
    pa = mi["fmpy_api"]["parts_median_us"]
    print("one round of one instance (median us):")
    print(f"  fmpy API setReal + doStep + getReal        {mi['fmpy_api']['median_us']:8.2f}  "
          f"(setReal {pa['setReal']:.2f}, doStep {pa['doStep']:.2f}, getReal {pa['getReal']:.2f})")
    print(f"  FMUBank exchange + step (as the walk)      {mi['fmu_bank']['median_us']:8.2f}")
    print(f"  DirectBank exchange + step (core)          {mi['direct_bank']['median_us']:8.2f}")
    ch = mi["c_host"]
    if "round_us" in ch:
        print(f"  C host set_real + step + get_real          {ch['round_us']:8.2f}  "
              "(script-driven, incl. parsing/output)")
    else:
        print(f"  C host: skipped ({ch['skipped']})")
    print(f"  core alone, one leg, exchange + step (core_us_per_step) {r['core_us_per_step']:8.2f}")
    if "masters" in r:
        print()
        print("SSP masters, whole run_walk_ssp call (median real-time factor, wall / CPU):")
        for k, v in r["masters"].items():
            if "realtime_factor" in v:
                print(f"  {k:24s} {v['realtime_factor']:6.2f} / {v['realtime_factor_cpu']:6.2f}  "
                      f"({v['duration_s']:g} s walk, {v['status']}, {v['distance_m']:.3f} m)")
            else:
                print(f"  {k:24s} skipped: {v.get('skipped')}")
    print()


def _print_engines(r):
    """The two physics engines (bench_engines.py), if measured."""
    if "engines" not in r:
        return
    e = r["engines"]
    print("physics engines (medians, us per step):")
    print(f"  {'engine':>9s} {'bare step':>10s} {'floor':>8s} {'direct':>8s} {'fmu':>8s} {'RTF fmu':>8s} "
          f"{'fmu/direct':>11s} {'floor/bare':>11s}")
    for name, v in e.items():
        if isinstance(v, dict):
            u = v["us_per_step"]
            print(f"  {name:>9s} {u['bare step']:10.1f} {u['floor']:8.1f} {u['direct']:8.1f} {u['fmu']:8.1f} "
                  f"{v['realtime_factor_fmu']:8.1f} {v['fmu_over_direct']:11.3f} "
                  f"{v['physics_floor_over_bare_step']:11.3f}")
    print(f"  MuJoCo over PyBullet, real-time factor: fmu walk {e['mujoco_over_pybullet_realtime_factor_fmu']:.2f}, "
          f"bare step {e['mujoco_over_pybullet_realtime_factor_bare_step']:.2f}")
    print()


def _print_comm_steps(r):
    """The communication steps, and (full run) memory and scaling."""
    print("communication steps (medians):")
    print(f"  {'h':>7s} {'fmu us/step':>12s} {'direct us/step':>15s} {'RTF fmu':>8s} {'RTF direct':>11s} "
          f"{'fmu/direct':>11s}  walk")
    for k, v in r["comm_steps"].items():
        print(f"  {k:>7s} {v['fmu_us_per_step']:12.1f} {v['direct_us_per_step']:15.1f} {v['realtime_factor_fmu']:8.1f} "
              f"{v['realtime_factor_direct']:11.1f} {v['fmu_over_direct']:11.3f}  "
              f"{v['distance_m']:.3f} m, {v['status']}")
    if "memory_scaling" in r:
        print()
        print("memory and scaling (fmu walks, each in its own process):")
        print(f"  {'sim':>6s} {'runs':>4s} {'loop s':>8s} {'s/sim s':>8s} {'cpu/sim s':>9s} {'RTF':>6s} "
              f"{'RSS before':>11s} "
              f"{'peak (HWM)':>11s} {'records':>8s} {'RSS growth':>11s}")
        for k, v in r["memory_scaling"].items():
            print(f"  {k:>6s} {v['runs']:4d} {v['loop_s']:8.2f} {v['loop_s'] / v['sim_s']:8.4f} "
                  f"{v['loop_cpu_s'] / v['sim_s']:9.4f} {v['sim_s'] / v['loop_s']:6.1f} "
                  f"{v['rss_before_walk_mb']:9.1f}MB {v['vm_hwm_mb']:9.1f}MB {v['records_mb']:6.1f}MB "
                  f"{v.get('rss_growth_mb_per_min', float('nan')):7.2f}MB/min  {v['status']}")
        sc_ = r["scaling"]
        print(f"  per simulated second, longest / shortest walk: wall {sc_['longest_over_shortest']:.3f}, "
              f"CPU {sc_['longest_over_shortest_cpu']:.3f}")
        a, b = sc_.get("longest_walk_first_segment"), sc_.get("longest_walk_last_segment")
        if a and b:
            print(f"  longest walk, CPU s per simulated s: {a['cpu_per_sim_s']:.4f} in t = {a['sim_s'][0]:g}.."
                  f"{a['sim_s'][1]:g} s, {b['cpu_per_sim_s']:.4f} in t = {b['sim_s'][0]:g}..{b['sim_s'][1]:g} s")
    print()


def _print_targets(r):
    """The targets, met or not, and the benchmark's own time."""
    print("targets:")
    for k, v in r["targets"].items():
        print(f"  {k:22s} {v['value']:9.3f}  target {v['target']:8s} {'met' if v['met'] else 'NOT met'}")
    print(f"(benchmark took {r['benchmark_wall_s']:.1f} s)")


def print_report(r):
    """The report of run.py's result dict r, to stdout."""
    for part in (_print_main, _print_split, _print_micro, _print_comm_steps, _print_engines, _print_targets):
        part(r)


def write_json(r, path):
    """The result dict r, as it is, to the JSON file path (its folder made)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(r, indent=2, default=str) + "\n")

"""The two physics engines side by side (sim.engine "pybullet" and "mujoco"): for each, the
walk's torques recorded, then its bare physics step, its physics floor (replay) and its
direct and fmu walks, all interleaved in one run, so that the ratios of each engine and the
MuJoCo walk's speed against the PyBullet walk's come from the same minutes of the machine."""

from cosim.plant.engines import ENGINES

from bench_physics import bare_run, floor_run, record_walk
from bench_walks import interleaved, log, per_step_us, rtf, scenario, timed_walk, walk_overrides


def engines_section(cfg: dict, fmu, unzipdir) -> dict:
    """{engine: its per-step times, real-time factors and ratios} and the fmu walk's
    real-time factor of MuJoCo over PyBullet's (cfg: duration [s], reps)."""
    D, reps = cfg["duration"], cfg["reps"]
    variants, recs = {}, {}
    for engine in ENGINES:
        sc = scenario([*walk_overrides(D), f"sim.engine={engine}"])
        log(f"  recording the walk's torques on {engine} ({D} s, direct) ...")
        rec, ref = record_walk(sc)
        recs[engine] = ref.summary["status"]
        variants[(engine, "bare step")] = lambda sc=sc, rec=rec: bare_run(sc, rec)
        variants[(engine, "floor")] = lambda sc=sc, rec=rec: floor_run(sc, rec, "replay")[0]
        variants[(engine, "direct")] = lambda sc=sc: timed_walk(sc, "direct", fmu, unzipdir)[0]
        variants[(engine, "fmu")] = lambda sc=sc: timed_walk(sc, "fmu", fmu, unzipdir)[0]
    log(f"  {reps} interleaved repetitions of {D} s on {', '.join(ENGINES)} ...")
    runs = interleaved(variants, reps)
    out = {}
    for engine in ENGINES:
        u = {kind: per_step_us(runs[(engine, kind)]) for kind in ("bare step", "floor", "direct", "fmu")}
        out[engine] = {"us_per_step": u, "walk_status": recs[engine],
                       "realtime_factor_bare_step": rtf(runs[(engine, "bare step")]),
                       "realtime_factor_direct": rtf(runs[(engine, "direct")]),
                       "realtime_factor_fmu": rtf(runs[(engine, "fmu")]),
                       "fmu_over_direct": u["fmu"] / u["direct"], "fmu_over_physics": u["fmu"] / u["floor"],
                       "physics_floor_over_bare_step": u["floor"] / u["bare step"]}
    m, b = out["mujoco"], out["pybullet"]
    out["mujoco_over_pybullet_realtime_factor_fmu"] = m["realtime_factor_fmu"] / b["realtime_factor_fmu"]
    out["mujoco_over_pybullet_realtime_factor_bare_step"] = (m["realtime_factor_bare_step"]
                                                             / b["realtime_factor_bare_step"])
    return out

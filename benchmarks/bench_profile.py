"""The cost split of an fmu walk from cProfile: tottime by function, put in categories
(physics, sensor reads, FMI host and slave sides, controller code, master loop)."""

import cProfile
import pstats
import time
from pathlib import Path

from cosim.masters.native import run_walk

PHYSICS_PB = {"stepSimulation", "setJointMotorControlArray", "getContactPoints"}
READ_PB = {"getJointStates", "getJointState", "getBasePositionAndOrientation", "getBaseVelocity",
           "multiplyTransforms", "getEulerFromQuaternion", "getLinkStates", "getLinkState", "invertTransform"}
PLANT_PHYSICS = {"step", "set_torques", "run"}
PLANT_READS = {"read_legs", "read_legs_array", "trunk", "foot_positions_world", "foot_positions_hip_frame",
               "_trunk_frame", "foot_forces", "raw_foot_forces", "applied_torques"}
CATEGORIES = ("physics", "sensor reads", "FMI host side", "FMI slave side", "controller code",
              "master loop + recording", "other (in the loop)", "setup/teardown/summary")
LOOP_CATEGORIES = CATEGORIES[:-1]
DEFER = object()   # attribute to the callers


def classify(func):
    fn, _, name = func
    fn = fn.replace("\\", "/")
    if fn == "~":
        if "pybullet." in name:
            pb = name.split("pybullet.", 1)[1].rstrip(">")
            if pb in PHYSICS_PB:
                return "physics"
            if pb in READ_PB:
                return "sensor reads"
            return "setup/teardown/summary"        # connect, loadURDF, changeDynamics, ...
        if name in ("<method 'disable' of '_lsprof.Profiler' objects>",):
            return "other (in the loop)"
        return DEFER                                # builtins: charged to who called them
    if name in ("<listcomp>", "<genexpr>", "<dictcomp>", "<setcomp>", "<lambda>"):
        return DEFER
    if "/lc_core/" in fn:
        return "controller code"
    if fn.endswith(("leg_controller_fmu.py", "fmu_base.py")) or "/pythonfmu/" in fn:   # (bundled: _<model>_fmu_base.py)
        return "FMI slave side"
    if "/fmpy/" in fn or "/ctypes/" in fn or fn.endswith("cosim/masters/banks.py"):
        if name in ("__init__", "_make_callbacks", "initialize", "close", "extract", "read_model_description",
                    "instantiate", "terminate", "freeInstance", "setupExperiment", "enterInitializationMode",
                    "exitInitializationMode") or "/fmpy/model_description" in fn or "/fmpy/__init__" in fn:
            return "setup/teardown/summary"
        return "FMI host side"
    if fn.endswith("cosim/plant/bullet_plant.py"):
        if name in PLANT_PHYSICS:
            return "physics"
        if name in PLANT_READS:
            return "sensor reads"
        return "setup/teardown/summary"
    if fn.endswith("cosim/plant/sensor.py"):
        return "physics"                           # the foot force sensor model inside Plant.step
    if fn.endswith("cosim/masters/native.py"):
        return "master loop + recording" if name == "run_walk" else "setup/teardown/summary"
    if "/benchmarks/" in fn:
        return "other (in the loop)"
    return "setup/teardown/summary"                # imports, scenario, robot, analysis, zipfile, ...


def profile_split(stats):
    """tottime by category; builtins and comprehensions charged to their callers (pstats
    keeps the tottime per caller), recursively."""
    raw = stats.stats
    memo = {}

    def shares(func, depth=0):
        if func in memo:
            return memo[func]
        c = classify(func)
        if c is not DEFER:
            memo[func] = {c: 1.0}
            return memo[func]
        callers = raw.get(func, (0, 0, 0, 0, {}))[4]
        total = sum(v[2] for v in callers.values())
        out = {}
        if depth > 20 or not callers or total <= 0:
            out = {"other (in the loop)": 1.0}
        else:
            for cf, v in callers.items():
                for cat, fr in shares(cf, depth + 1).items():
                    out[cat] = out.get(cat, 0.0) + fr * v[2] / total
        memo[func] = out
        return out

    cats = {c: 0.0 for c in CATEGORIES}
    for func, (_cc, _nc, tt, _ct, _callers) in raw.items():
        for cat, fr in shares(func).items():
            cats[cat] += tt * fr
    return cats


def profiled_walk(sc, fmu, unzipdir):
    pr = cProfile.Profile()
    w = time.perf_counter()
    pr.enable()
    res = run_walk(sc, backend="fmu", fmu_path=fmu, unzipdir=unzipdir)
    pr.disable()
    wall = time.perf_counter() - w
    st = pstats.Stats(pr)
    cats = profile_split(st)
    loop_total = sum(cats[c] for c in LOOP_CATEGORIES)
    top = sorted(st.stats.items(), key=lambda kv: -kv[1][2])[:15]
    return {
        "wall_s_profiled": wall,
        "status": res.summary["status"],
        "seconds": cats,
        "loop_fractions": {c: cats[c] / loop_total for c in LOOP_CATEGORIES},
        "top_tottime": [{"function": f"{Path(f[0]).name}:{f[1]}({f[2]})", "tottime_s": v[2], "calls": v[1],
                         "category": (lambda s: max(s, key=s.get))(_share_of(f, st))} for f, v in top],
    }


def _share_of(func, st):
    c = classify(func)
    if c is not DEFER:
        return {c: 1.0}
    callers = st.stats[func][4]
    tot = {}
    for cf, v in callers.items():
        cc = classify(cf)
        cc = "other (in the loop)" if cc is DEFER else cc
        tot[cc] = tot.get(cc, 0.0) + v[2]
    return tot or {"other (in the loop)": 1.0}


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
- (full run only) peak RSS of a 60 s walk, and wall time / memory at 10, 60, 300 s of
  simulated time, each in a subprocess.

Walk timings are of the master's stepping loop only (t = 0 to the end, without setup,
settle and summary): an identity input_hook takes the clock at the first exchange of t = 0
and of the last communication point.  The whole run_walk call is reported too.
--quick is a few seconds for CI; the full run takes several minutes.
"""

import argparse
import cProfile
import json
import math
import os
import platform
import pstats
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Mapping
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

from cosim import plant as plant_mod  # noqa: E402
from cosim.master import ensure_fmu, run_walk  # noqa: E402
from cosim.robot import load_robot  # noqa: E402
from cosim.scenario import Scenario  # noqa: E402
from lc_core.interface import LEG_INPUTS, LEGS, TAU_NAMES  # noqa: E402

C_HOST_SRC = ROOT / "tests" / "c_host" / "fmi2_host.c"

# run sizes: the full run is for the note, --quick for CI (a few seconds)
FULL = dict(duration=20.0, reps=5, sweep_duration=10.0, sweep_reps=3, profile_duration=10.0,
            micro_n=1000, micro_blocks=20, chost_rounds=(1000, 11000), chost_reps=3,
            memory=(10.0, 60.0, 300.0), masters_duration=10.0, masters_reps=2)
QUICK = dict(duration=1.0, reps=2, sweep_duration=0.3, sweep_reps=1, profile_duration=0.5,
             micro_n=200, micro_blocks=3, chost_rounds=(100, 600), chost_reps=1, memory=(),
             masters_duration=0.0, masters_reps=1)     # masters: --masters S
COMM_STEPS = (0.0005, 0.001, 0.002)

TARGETS = {  # key: (comparison, bound); issue 11's
    "fmu_over_direct": ("<=", 1.15),
    "fmu_over_physics": ("<=", 1.6),
    "physics_floor_over_bare_step": ("<=", 1.25),
    "realtime_factor_fmu": (">=", 15.0),
    "realtime_factor_libcosim": (">=", 4.0),
    "realtime_factor_fmpy_ssp": (">=", 4.0),
    "peak_rss_mb_60s": ("<=", 400.0),
}


def log(*a):
    print(*a, file=sys.stderr, flush=True)


# ------------------------------------------------------------------ scenario
def scenario(overrides=()):
    return Scenario.load(None, list(overrides), load_robot().l)


def walk_overrides(duration, comm_step=None, record=True):
    o = [f"sim.duration={duration!r}"]
    if comm_step is not None:
        o.append(f"sim.comm_step={comm_step!r}")
    if not record:
        o.append(f"sim.output_interval={duration!r}")
    return o


def loop_shape(sc):
    """(h, n_settle, n_steps, rec_every) exactly as cosim.master.run_walk computes them."""
    return sc.comm_step, sc.sim.settle_steps, sc.sim.n_steps, sc.sim.record_every


# ------------------------------------------------------------------ timing the master's loop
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


# ------------------------------------------------------------------ physics floor
class PlantRecorder:
    """Records what a run_walk does to its Plant (constructor arguments, reset, every
    set_torques): run_walk(..., plant_type=recorder.plant_type) runs a Plant subclass
    that records each call and then does what Plant does."""

    def __init__(self):
        self.init = None
        self.reset = None
        self.torques = []
        rec = self

        class RecordingPlant(plant_mod.Plant):
            def __init__(self, *a, **k):
                rec.init = (a, dict(k))
                super().__init__(*a, **k)

            def reset(self, theta, *a, **k):
                rec.reset = ({leg: tuple(theta[leg]) for leg in LEGS}, a, dict(k))
                return super().reset(theta, *a, **k)

            def set_torques(self, tau):
                if isinstance(tau, Mapping):
                    rows = tuple(tuple(float(v) for v in tau[leg]) for leg in LEGS)
                else:
                    rows = tuple(tuple(float(v) for v in row) for row in tau)
                rec.torques.append(rows)
                return super().set_torques(tau)

        self.plant_type = RecordingPlant


def record_walk(sc):
    """One direct walk (identical to the fmu walk, tests/test_walk.py) with its plant calls recorded."""
    rec = PlantRecorder()
    res = run_walk(sc, backend="direct", plant_type=rec.plant_type)
    _, n_settle, n, _ = loop_shape(sc)
    if rec.init is None or rec.reset is None or len(rec.torques) != n_settle + n:
        raise RuntimeError(f"recording the walk's torques failed: {len(rec.torques)} set_torques calls, "
                           f"expected {n_settle} + {n} (did the master's plant interface change?)")
    return rec, res


def settled_plant(rec, n_settle, trunk_reads=False):
    """The walk's Plant, built and reset as recorded, settled with the recorded settle
    torques (reading the legs each step as the master does); trunk_reads: also the
    master's two trunk reads before and after the settling.  The caller closes it."""
    a, k = rec.init
    plant = plant_mod.Plant(*a, **k)
    try:
        theta, ra, rk = rec.reset
        plant.reset(theta, *ra, **rk)
        reads = 2 if trunk_reads else 0
        for _ in range(reads):
            plant.trunk()
        for i in range(n_settle):
            plant.read_inputs()
            plant.set_torques(rec.torques[i])
            plant.step()
        for _ in range(reads):
            plant.trunk()
    except BaseException:
        plant.close()
        raise
    return plant


def floor_run(sc, rec, mode):
    """The plant alone, the master's loop structure without controller: settle with the
    recorded settle torques, then n steps of the torque programme `mode` (replay, hold,
    zero), reading the legs every step and the trunk every output interval.  The clock
    spans the same n iterations as LoopClock's."""
    h, n_settle, n, rec_every = loop_shape(sc)
    T = rec.torques
    plant = settled_plant(rec, n_settle, trunk_reads=True)
    try:
        if mode == "replay":
            seq = T[n_settle:]
        elif mode == "hold":
            seq = [T[n_settle - 1] if n_settle else T[0]] * n
        elif mode == "zero":
            seq = [((0.0, 0.0, 0.0),) * 4] * n
        else:
            raise ValueError(mode)
        # the master's reads: read_inputs every step, trunk() every output interval
        read_legs, trunk, set_torques, step = plant.read_inputs, plant.trunk, plant.set_torques, plant.step
        traj = []
        read_legs()
        w0, c0 = time.perf_counter(), time.process_time()
        for kk in range(n + 1):
            if kk:
                read_legs()
            if kk % rec_every == 0:
                traj.append(trunk()[0])
            if kk == n:
                break
            set_torques(seq[kk])
            step()
        w1, c1 = time.perf_counter(), time.process_time()
        return {"loop_s": w1 - w0, "loop_cpu_s": c1 - c0, "sim_s": n * h, "steps": n,
                "final_height_m": float(traj[-1][2]), "contacts_at_end": contacts_of(plant)}, traj
    finally:
        plant.close()


def contacts_of(plant):
    import pybullet as p
    cps = p.getContactPoints(bodyA=plant.robot, bodyB=plant.ground, physicsClientId=plant.client)
    feet = set(plant._foot_links)
    return {"total": len(cps), "non_foot": sum(1 for c in cps if c[3] not in feet)}


def bare_run(sc, rec):
    """The physics engine's own cost: the Plant built and settled as in floor_run, then the
    n steps of the walk with nothing but PyBullet's torque application and stepSimulation
    (at every sub-step), the walk's torques mapped to joint torques beforehand (with
    Plant.set_torques's mapping and clipping).  No reads: the robot walks as in the walk
    (checked: the trunk's final position equals the replay floor's, bit for bit)."""
    import pybullet as p

    h, n_settle, n, rec_every = loop_shape(sc)
    T = rec.torques
    plant = settled_plant(rec, n_settle)
    try:
        joint = []
        for row in T[n_settle:n_settle + n]:
            plant.set_torques(row)
            joint.append(list(plant._tau))
        cid, robot, ids, sub = plant.client, plant.robot, plant._joint_ids, plant.substeps
        setj, stepsim, TORQUE = p.setJointMotorControlArray, p.stepSimulation, p.TORQUE_CONTROL
        w0, c0 = time.perf_counter(), time.process_time()
        for tau in joint:
            for _ in range(sub):
                setj(robot, ids, TORQUE, forces=tau, physicsClientId=cid)
                stepsim(physicsClientId=cid)
        w1, c1 = time.perf_counter(), time.process_time()
        end = plant.trunk()[0]
        return {"loop_s": w1 - w0, "loop_cpu_s": c1 - c0, "sim_s": n * h, "steps": n,
                "final_height_m": float(end[2]), "final_position": tuple(end),
                "contacts_at_end": contacts_of(plant)}
    finally:
        plant.close()


def replay_matches(traj, walk_records):
    r = walk_records
    if len(traj) != len(r):
        return False
    return all((x, y, z) == (float(a), float(b), float(c)) for (x, y, z), a, b, c in zip(traj, r["x"], r["y"], r["z"]))


# ------------------------------------------------------------------ micro-benchmark
def micro_rows(n, sc):
    """Inputs [f_n, theta1..3, dtheta1..3]: the leg loaded 0.7 s, unloaded 0.3 s, joints
    wobbling around the scenario's standing posture (the leg cycles through both phases)."""
    from lc_core import kinematics

    l = load_robot().l
    H = sc.controller.H
    th0 = kinematics.inverse((0.0, H), (0.0, 0.0), *l)[0]
    rows = []
    for k in range(n):
        t = k * 1e-3
        f_n = 20.0 if (k % 1000) < 700 else 0.0
        th = [th0[j] + 0.05 * math.sin(2 * math.pi * t + j) for j in range(3)]
        dth = [0.05 * 2 * math.pi * math.cos(2 * math.pi * t + j) for j in range(3)]
        rows.append((f_n, *th, *dth))
    return rows


def bench_micro(fmu, unzipdir, sc, n, blocks):
    """Per-round medians [us] of: fmpy's FMU2Slave API (setReal + doStep + getReal), the
    FMUBank round (exchange: setReal + getReal + getBoolean; step: doStep) on one instance,
    and the DirectBank round (the core in-process).  Blocks interleaved, block 0 warm-up."""
    import fmpy
    from fmpy.fmi2 import FMU2Slave

    from cosim.controllers import DirectBank, FMUBank

    h = 1e-3
    rows = micro_rows((blocks + 1) * n, sc)
    md = fmpy.read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    vr_in, vr_tau = [vr[x] for x in LEG_INPUTS], [vr[x] for x in TAU_NAMES]
    params = {"LF": sc.controller_params("LF", load_robot().l)}

    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName="bench")
    slave.instantiate(loggingOn=False)
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.setReal(vr_in, list(rows[0]))
    slave.exitInitializationMode()
    fbank = FMUBank(fmu, ["LF"], params, unzipdir=unzipdir)
    fbank.initialize(0.0, [rows[0]])
    dbank = DirectBank(["LF"], params)
    dbank.initialize(0.0, [rows[0]])

    clock = time.perf_counter_ns
    samples = {"fmpy_api": [], "fmu_bank": [], "direct_bank": []}
    parts = {"setReal": [], "doStep": [], "getReal": []}
    finals = {}
    try:
        for b in range(blocks + 1):
            lo, hi = b * n, (b + 1) * n
            # fmpy's API
            setReal, doStep, getReal = slave.setReal, slave.doStep, slave.getReal
            s = samples["fmpy_api"]
            for k in range(lo, hi):
                row = list(rows[k])
                c0 = clock()
                setReal(vr_in, row)
                c1 = clock()
                doStep(k * h, h)
                c2 = clock()
                tau = getReal(vr_tau)
                c3 = clock()
                if b:
                    s.append(c3 - c0)
                    parts["setReal"].append(c1 - c0)
                    parts["doStep"].append(c2 - c1)
                    parts["getReal"].append(c3 - c2)
            finals["fmpy_api"] = tuple(tau)
            for name, bank in (("fmu_bank", fbank), ("direct_bank", dbank)):
                ex, st = bank.exchange, bank.step
                s = samples[name]
                for k in range(lo, hi):
                    row = rows[k]
                    c0 = clock()
                    tau = ex(0, row)
                    st(k * h, h)
                    c1 = clock()
                    if b:
                        s.append(c1 - c0)
                finals[name] = tuple(tau)
    finally:
        fbank.close()
        dbank.close()
        try:
            slave.terminate()
            slave.freeInstance()
        except Exception:
            pass
    out = {}
    for name, v in samples.items():
        q1, med, q3 = statistics.quantiles(v, n=4, method="inclusive")
        out[name] = {"median_us": med / 1e3, "q1_us": q1 / 1e3, "q3_us": q3 / 1e3, "rounds": len(v)}
    out["fmpy_api"]["parts_median_us"] = {k: statistics.median(v) / 1e3 for k, v in parts.items()}
    # the bank rounds read tau before doStep, fmpy's API after: compare the two banks only
    out["fmu_bank_equals_direct_bank"] = finals["fmu_bank"] == finals["direct_bank"]
    return out


# ------------------------------------------------------------------ the C host
def compile_c_host(work):
    """tests/c_host/fmi2_host.c compiled as tests/compliance_support.py does; None + reason if impossible."""
    import fmpy

    if not C_HOST_SRC.is_file():
        return None, f"{C_HOST_SRC.relative_to(ROOT)} not found"
    cc = os.environ.get("CC") or shutil.which("gcc") or shutil.which("cc")
    if not cc:
        return None, "no C compiler"
    exe = Path(work) / "fmi2_host"
    inc = Path(fmpy.__file__).resolve().parent / "c-code"
    cmd = [cc, "-std=gnu11", "-O1", f"-I{inc}", str(C_HOST_SRC), "-o", str(exe), "-ldl"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        return None, f"compiling the C host failed: {proc.stderr.strip()[:300]}"
    return exe, None


def bench_c_host(exe, unzipdir, sc, rounds, reps, work):
    """The C host runs a script (one command per line, one printed line per command); the
    round (set_real 7 inputs, step 1 ms, get_real tau) is timed by difference: scripts of
    N1 and N2 rounds, wall time of the process, (T(N2) - T(N1)) / (N2 - N1).  This includes
    the host's line parsing (strtod) and one line of output per command."""
    import fmpy

    md = fmpy.read_model_description(unzipdir)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    h = 1e-3
    n1, n2 = rounds
    rows = micro_rows(n2 + 1, sc)

    def script(n):
        lines = [f"load {md.coSimulation.modelIdentifier}", f"instantiate 0 bench {md.guid} 0", "setup 0 0",
                 "enter 0", "set_real 0 " + " ".join(f"{vr[k]} {x!r}" for k, x in zip(LEG_INPUTS, rows[0])),
                 "exit 0"]
        get = "get_real 0 " + " ".join(str(vr[k]) for k in TAU_NAMES)
        for k in range(n):
            lines.append("set_real 0 " + " ".join(f"{vr[kk]} {x!r}" for kk, x in zip(LEG_INPUTS, rows[k + 1])))
            lines.append(f"step 0 {k * h!r} {h!r}")
            lines.append(get)
        lines += ["terminate 0", "free 0"]
        path = Path(work) / f"chost_{n}.txt"
        path.write_text("\n".join(lines) + "\n")
        return path

    paths = {n: script(n) for n in (n1, n2)}
    times = {n1: [], n2: []}
    for _ in range(reps):
        for n in (n1, n2):
            out = Path(work) / f"chost_{n}.out"
            with open(out, "w") as f:
                w = time.perf_counter()
                proc = subprocess.run([str(exe), str(unzipdir), str(paths[n])], stdout=f, stderr=subprocess.PIPE,
                                      env={}, timeout=600)
                times[n].append(time.perf_counter() - w)
            text = out.read_text()
            if proc.returncode != 0 or text.count("step OK") != n or " Error" in text:
                raise RuntimeError(f"C host run failed (rc {proc.returncode}): {proc.stderr.decode()[:300]}")
    t1, t2 = statistics.median(times[n1]), statistics.median(times[n2])
    return {"round_us": (t2 - t1) / (n2 - n1) * 1e6, "rounds": [n1, n2], "reps": reps,
            "process_s_median": {str(n1): t1, str(n2): t2},
            "method": "script-driven fmi2_host; difference of two script lengths; includes line parsing "
                      "and one output line per command"}


# ------------------------------------------------------------------ profile split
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
    if "/fmpy/" in fn or "/ctypes/" in fn or fn.endswith("cosim/controllers.py"):
        if name in ("__init__", "_make_callbacks", "initialize", "close", "extract", "read_model_description",
                    "instantiate", "terminate", "freeInstance", "setupExperiment", "enterInitializationMode",
                    "exitInitializationMode") or "/fmpy/model_description" in fn or "/fmpy/__init__" in fn:
            return "setup/teardown/summary"
        return "FMI host side"
    if fn.endswith("cosim/plant.py"):
        if name in PLANT_PHYSICS:
            return "physics"
        if name in PLANT_READS:
            return "sensor reads"
        return "setup/teardown/summary"
    if fn.endswith("cosim/sensor.py"):
        return "physics"                           # the foot force sensor model inside Plant.step
    if fn.endswith("cosim/master.py"):
        return "master loop + recording" if name == "run_walk" else "setup/teardown/summary"
    if fn.endswith("benchmarks/run.py"):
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
    for func, (cc, nc, tt, ct, callers) in raw.items():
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


# ------------------------------------------------------------------ memory / scaling (subprocess)
def rss_mb():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def vm_hwm_mb():
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    return float("nan")


def child_walk(duration, fmu):
    """One fmu walk with results recorded, in this (fresh) process; prints one JSON line."""
    import resource

    sc = scenario(walk_overrides(duration))
    before = rss_mb()
    hook = LoopClock(sc, rss_every=int(round(1.0 / sc.comm_step)))
    out, res = timed_walk(sc, "fmu", fmu, None, hook=hook)
    out.update({"duration_s": duration, "rss_before_walk_mb": before, "rss_after_walk_mb": rss_mb(),
                "vm_hwm_mb": vm_hwm_mb(), "ru_maxrss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                "records_mb": res.records.nbytes / 2**20, "rss_trace": hook.rss})
    print(json.dumps(out))


def run_child(duration, fmu):
    cmd = [sys.executable, str(Path(__file__).resolve()), "--child-walk", repr(duration), "--fmu", str(fmu)]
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


# ------------------------------------------------------------------ the SSP masters
SSP_MASTERS = {"fmpy_ssp": ("fmpy-ssp", None), "fmpy_ssp_gauss_seidel": ("fmpy-ssp", "gauss-seidel"),
               "libcosim": ("libcosim", None)}


def bench_masters(duration, reps, work):
    """The real-time factor of each SSP master (cosim.ssp_masters) on a walk of `duration`
    simulated seconds: the whole run_walk_ssp call on a prebuilt SSP (instantiation, the
    settle at initialization, the walk; the SSP packing is left out), wall and CPU time,
    medians over reps interleaved runs; a master that cannot run is reported as skipped."""
    from cosim.ssp_masters import _fmpy_logger, run_walk_ssp, write_ssp

    sc = scenario(walk_overrides(duration))
    try:
        ssp = write_ssp(sc, work / "ssp", log=log)
    except Exception as e:  # noqa: BLE001  (report, do not fail the benchmark)
        return {"skipped": f"building the SSP failed: {type(e).__name__}: {e}"}
    _fmpy_logger()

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


# ------------------------------------------------------------------ helpers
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


# ------------------------------------------------------------------ the benchmark
def run(cfg, fmu, quick):
    work = Path(tempfile.mkdtemp(prefix="lc_bench_"))
    try:
        return _run(cfg, fmu, quick, work)
    finally:
        shutil.rmtree(work, ignore_errors=True)


def _run(cfg, fmu, quick, work):
    import fmpy

    t_start = time.perf_counter()
    res = {"mode": "quick" if quick else "full", "machine": machine(), "fmu": str(fmu), "config": dict(cfg)}
    unzipdir = fmpy.extract(str(fmu), str(work / "fmu"))
    D = cfg["duration"]
    sc = scenario(walk_overrides(D))
    sc_norec = scenario(walk_overrides(D, record=False))
    h, n_settle, n, rec_every = loop_shape(sc)
    res["walk"] = {"duration_s": D, "comm_step_s": h, "settle_steps": n_settle, "steps": n,
                   "output_interval_steps": rec_every, "reps": cfg["reps"]}

    # --- the walk's torques, for the physics floor
    log(f"recording the walk's torques ({D} s, direct) ...")
    rec, ref = record_walk(sc)
    res["walk"]["reference"] = {"status": ref.summary["status"], "distance_m": ref.summary["distance_m"]}

    # --- warm-up (imports, first FMU instantiation, caches), not timed
    timed_walk(scenario(walk_overrides(0.05)), "fmu", fmu, unzipdir)
    floor_run(scenario(walk_overrides(0.05)), record_walk(scenario(walk_overrides(0.05)))[0], "replay")

    # --- the interleaved main comparison
    log(f"main comparison: {cfg['reps']} interleaved repetitions of {D} s ...")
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
    table = {}
    for name, rr in runs.items():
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
        table[name] = row
    table["physics floor (replay)"]["identical_to_walk"] = replay_matches(traj["replay"], ref.records)
    bare = table["physics bare step"]
    bare["identical_to_walk"] = runs["physics bare step"][-1].pop("final_position") == tuple(traj["replay"][-1])
    for r_ in runs["physics bare step"]:
        r_.pop("final_position", None)
    res["variants"] = table

    u = {k: v["us_per_step"] for k, v in table.items()}
    fl = u["physics floor (replay)"]
    res["fmu_over_direct"] = u["fmu"] / u["direct"]
    res["fmu_over_physics"] = u["fmu"] / fl
    res["fmu_over_physics_hold"] = u["fmu"] / u["physics floor (hold)"]
    res["fmu_over_physics_zero"] = u["fmu"] / u["physics floor (zero)"]
    res["direct_over_physics"] = u["direct"] / fl
    res["physics_floor_over_bare_step"] = fl / u["physics bare step"]
    res["realtime_factor_bare_step"] = table["physics bare step"]["realtime_factor"]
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

    res["machine"]["loadavg_after_main"] = os.getloadavg()

    # --- cost split from the profiler
    log(f"profiling one fmu walk ({cfg['profile_duration']} s) ...")
    prof = profiled_walk(scenario(walk_overrides(cfg["profile_duration"])), fmu, unzipdir)
    res["profile"] = prof

    # --- micro-benchmarks
    log("micro-benchmarks ...")
    micro = bench_micro(fmu, unzipdir, sc, cfg["micro_n"], cfg["micro_blocks"])
    exe, why = compile_c_host(work)
    if exe is not None:
        try:
            micro["c_host"] = bench_c_host(exe, unzipdir, sc, cfg["chost_rounds"], cfg["chost_reps"], work)
        except Exception as e:          # report, do not fail the benchmark
            micro["c_host"] = {"skipped": f"{type(e).__name__}: {e}"}
    else:
        micro["c_host"] = {"skipped": why}
    res["micro"] = micro
    res["fmu_micro_us"] = micro["fmpy_api"]["median_us"]
    res["fmu_micro_bank_us"] = micro["fmu_bank"]["median_us"]
    res["core_micro_us"] = micro["direct_bank"]["median_us"]
    res["core_us_per_step"] = micro["direct_bank"]["median_us"]     # one leg's core, exchange + step
    if "round_us" in micro["c_host"]:
        res["fmu_micro_c_host_us"] = micro["c_host"]["round_us"]

    # --- communication steps
    log(f"communication steps {COMM_STEPS} ({cfg['sweep_duration']} s, {cfg['sweep_reps']} reps) ...")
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
    res["comm_steps"] = sweep

    # --- the SSP masters (full run; --quick with --masters S)
    if cfg["masters_duration"]:
        log(f"SSP masters ({cfg['masters_duration']:g} s walk, {cfg['masters_reps']} reps) ...")
        ms = bench_masters(cfg["masters_duration"], cfg["masters_reps"], work)
        res["masters"] = ms
        for key in SSP_MASTERS:
            if "realtime_factor" in ms.get(key, {}):
                res[f"realtime_factor_{key}"] = ms[key]["realtime_factor"]

    # --- memory and scaling (full run only)
    if cfg["memory"]:
        log(f"memory and scaling: fmu walks of {cfg['memory']} s, each in a subprocess ...")
        # bracketed: the shorter walks run before and after the longest one (the machine's
        # load drifts over minutes); each row is the mean of its runs
        durs = list(cfg["memory"])
        order = durs + durs[-2::-1]
        all_runs = {f"{d:g} s": [] for d in durs}
        for dur in order:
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
        res["memory_scaling"] = mem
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

    # --- targets
    tg = {}
    for key, (op, bound) in TARGETS.items():
        if key in res:
            v = res[key]
            tg[key] = {"value": v, "target": f"{op} {bound:g}", "met": v <= bound if op == "<=" else v >= bound}
    res["targets"] = tg
    res["machine"]["loadavg_end"] = os.getloadavg()
    res["benchmark_wall_s"] = time.perf_counter() - t_start
    return res


# ------------------------------------------------------------------ printing
def print_report(r):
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
    mi = r["micro"]
    pa = mi["fmpy_api"]["parts_median_us"]
    print("one round of one instance (median us):")
    print(f"  fmpy API setReal + doStep + getReal        {mi['fmpy_api']['median_us']:8.2f}  "
          f"(setReal {pa['setReal']:.2f}, doStep {pa['doStep']:.2f}, getReal {pa['getReal']:.2f})")
    print(f"  FMUBank exchange + step (as the walk)      {mi['fmu_bank']['median_us']:8.2f}")
    print(f"  DirectBank exchange + step (core)          {mi['direct_bank']['median_us']:8.2f}")
    ch = mi["c_host"]
    if "round_us" in ch:
        print(f"  C host set_real + step + get_real          {ch['round_us']:8.2f}  (script-driven, incl. parsing/output)")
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
    print("communication steps (medians):")
    print(f"  {'h':>7s} {'fmu us/step':>12s} {'direct us/step':>15s} {'RTF fmu':>8s} {'RTF direct':>11s} "
          f"{'fmu/direct':>11s}  walk")
    for k, v in r["comm_steps"].items():
        print(f"  {k:>7s} {v['fmu_us_per_step']:12.1f} {v['direct_us_per_step']:15.1f} {v['realtime_factor_fmu']:8.1f} "
              f"{v['realtime_factor_direct']:11.1f} {v['fmu_over_direct']:11.3f}  {v['distance_m']:.3f} m, {v['status']}")
    if "memory_scaling" in r:
        print()
        print("memory and scaling (fmu walks, each in its own process):")
        print(f"  {'sim':>6s} {'runs':>4s} {'loop s':>8s} {'s/sim s':>8s} {'cpu/sim s':>9s} {'RTF':>6s} {'RSS before':>11s} "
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
    print("targets:")
    for k, v in r["targets"].items():
        print(f"  {k:22s} {v['value']:9.3f}  target {v['target']:8s} {'met' if v['met'] else 'NOT met'}")
    print(f"(benchmark took {r['benchmark_wall_s']:.1f} s)")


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
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(r, indent=2, default=str) + "\n")
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

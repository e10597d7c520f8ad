"""One exchange-and-step round of one LegController instance: through fmpy's API, through
FMUBank and DirectBank as the walk does it, and through the C host of the compliance tests."""

import math
import os
import shutil
import statistics
import subprocess
import time
from pathlib import Path

import fmpy
from fmpy.fmi2 import FMU2Slave

from cosim.masters.banks import DirectBank, FMUBank
from cosim.robot import load_robot
from lc_core import kinematics
from lc_core.interface import LEG_INPUTS, TAU_NAMES

ROOT = Path(__file__).resolve().parents[1]
C_HOST_SRC = ROOT / "tests" / "c_host" / "fmi2_host.c"


def micro_rows(n, sc):
    """Inputs [f_n, theta1..3, dtheta1..3]: the leg loaded 0.7 s, unloaded 0.3 s, joints
    wobbling around the scenario's standing posture (the leg cycles through both phases)."""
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


def _open_instances(fmu, unzipdir, sc, first_row):
    """One LegController through fmpy's FMU2Slave, one through FMUBank and one DirectBank,
    each initialised with first_row; also the value references of the inputs and outputs."""
    md = fmpy.read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    vr_in, vr_tau = [vr[x] for x in LEG_INPUTS], [vr[x] for x in TAU_NAMES]
    params = {"LF": sc.controller_params("LF")}
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName="bench")
    slave.instantiate(loggingOn=False)
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.setReal(vr_in, list(first_row))
    slave.exitInitializationMode()
    fbank = FMUBank(fmu, ["LF"], params, unzipdir=unzipdir)
    fbank.initialize(0.0, [first_row])
    dbank = DirectBank(["LF"], params)
    dbank.initialize(0.0, [first_row])
    return slave, fbank, dbank, vr_in, vr_tau


def _time_fmpy_api(slave, vr_in, vr_tau, rows, lo, hi, h, samples, parts):
    """Rounds lo..hi through fmpy's API; the samples [ns] appended (samples None: warm-up)."""
    clock = time.perf_counter_ns
    setReal, doStep, getReal = slave.setReal, slave.doStep, slave.getReal
    for k in range(lo, hi):
        row = list(rows[k])
        c0 = clock()
        setReal(vr_in, row)
        c1 = clock()
        doStep(k * h, h)
        c2 = clock()
        tau = getReal(vr_tau)
        c3 = clock()
        if samples is not None:
            samples.append(c3 - c0)
            parts["setReal"].append(c1 - c0)
            parts["doStep"].append(c2 - c1)
            parts["getReal"].append(c3 - c2)
    return tuple(tau)


def _time_bank(bank, rows, lo, hi, h, samples):
    """Rounds lo..hi of a bank (exchange + step) as the walk does them; samples None: warm-up."""
    clock = time.perf_counter_ns
    ex, st = bank.exchange, bank.step
    for k in range(lo, hi):
        row = rows[k]
        c0 = clock()
        tau = ex(0, row)
        st(k * h, h)
        c1 = clock()
        if samples is not None:
            samples.append(c1 - c0)
    return tuple(tau)


def bench_micro(fmu, unzipdir, sc, n, blocks):
    """Per-round medians [us] of: fmpy's FMU2Slave API (setReal + doStep + getReal), the
    FMUBank round (exchange: setReal + getReal + getBoolean; step: doStep) on one instance,
    and the DirectBank round (the core in-process).  Blocks interleaved, block 0 warm-up."""
    h = 1e-3
    rows = micro_rows((blocks + 1) * n, sc)
    slave, fbank, dbank, vr_in, vr_tau = _open_instances(fmu, unzipdir, sc, rows[0])
    samples = {"fmpy_api": [], "fmu_bank": [], "direct_bank": []}
    parts = {"setReal": [], "doStep": [], "getReal": []}
    finals = {}
    try:
        for b in range(blocks + 1):
            lo, hi = b * n, (b + 1) * n
            finals["fmpy_api"] = _time_fmpy_api(slave, vr_in, vr_tau, rows, lo, hi, h,
                                                samples["fmpy_api"] if b else None, parts)
            for name, bank in (("fmu_bank", fbank), ("direct_bank", dbank)):
                finals[name] = _time_bank(bank, rows, lo, hi, h, samples[name] if b else None)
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


def compile_c_host(work):
    """tests/c_host/fmi2_host.c compiled as tests/compliance_fmus.py does; None + reason if impossible."""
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


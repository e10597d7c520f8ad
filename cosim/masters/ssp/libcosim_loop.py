"""The libcosim SSP master: libcosim's fixed-step algorithm (OSP, through libcosimpy) on the
walk's SSP (cosim.masters.ssp explains its coupling order)."""

import time
import zipfile
from ctypes import c_double, c_int64
from xml.etree import ElementTree

import numpy as np
from libcosimpy.CosimEnums import CosimVariableType
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver

from cosim.build.ssp import COORDINATION_COMPONENT, LEG_COMPONENT, PLANT_COMPONENT
from cosim.masters.banks import release_freed_instances
from cosim.masters.ssp.series import (
    CONTROLLER_REAL,
    COORDINATION_FIELDS,
    PLANT_FIELDS,
    series_dtype,
    walk_result_from_series,
)
from cosim.progress import progress_bar
from cosim.thirdparty import libcosim_last_error, libcosim_observer_pointer, libcosim_real_samples
from lc_core.interface import LEGS
from lc_core.oscillator import phi_AEP


def run_libcosim(scenario, ssp_path, progress, block=500):
    """libcosim's fixed-step algorithm on the SSP (its own step size: the SSP's
    osp:FixedStepAlgorithm baseStepSize).  The outputs are recorded by a time series
    observer (which exposes only the observed variables, unlike the last-value observer that
    makes libcosim read every variable of every FMU at every step), read every `block` steps;
    `stance` is a Boolean, which that observer does not record: it is the controllers' phase
    rule, as cosim.masters.banks.FMUBank uses it (after a step, stance iff phi > phi_AEP =
    2 pi (1 - beta); at t = 0 the parameter stance_start)."""
    h = scenario.comm_step
    n_steps = int(round(scenario.duration / h))
    rec_every = scenario.sim.record_every
    fall_status = scenario.fall_status
    ssv = ssv_values(ssp_path)
    stance0 = [ssv[LEG_COMPONENT.format(leg)].get("stance_start", True) for leg in LEGS]
    phi_aep = [phi_AEP(float(ssv[LEG_COMPONENT.format(leg)]["beta"])) for leg in LEGS]
    log_output_level(CosimLogLevel.ERROR)
    wall0 = time.perf_counter()
    ex = CosimExecution.from_ssp_file(str(ssp_path))
    obs = CosimObserver.create_time_series(block + 16)
    ex.add_observer(obs)
    plant = ex.slave_index_from_instance_name(PLANT_COMPONENT)
    pvars = {v.name.decode(): v.reference for v in ex.slave_variables(plant)}
    observed = [(plant, pvars[v]) for v, _ in PLANT_FIELDS]
    for leg in LEGS:
        idx = ex.slave_index_from_instance_name(LEG_COMPONENT.format(leg))
        lv = {v.name.decode(): v.reference for v in ex.slave_variables(idx)}
        observed += [(idx, lv[v]) for v, _ in CONTROLLER_REAL]
    columns = [f for _, f in PLANT_FIELDS] + [f"{leg}_{f}" for leg in LEGS for _, f in CONTROLLER_REAL]
    idx = ex.slave_index_from_instance_name(COORDINATION_COMPONENT)        # None in the uncoupled system
    if idx is not None:
        cv = {v.name.decode(): v.reference for v in ex.slave_variables(idx)}
        observed += [(idx, cv[v]) for v, _ in COORDINATION_FIELDS]
        columns += [f for _, f in COORDINATION_FIELDS]
    for slave, ref in observed:
        if not obs.start_time_series(slave, ref, CosimVariableType.REAL):
            raise RuntimeError(f"libcosim cannot observe variable {ref} of slave {slave}")
    # called directly: libcosimpy's wrapper takes step number 0 for "no sample" and drops it
    get_samples = libcosim_real_samples()
    ptr = libcosim_observer_pointer(obs)
    values, steps, times = (c_double * (block + 1))(), (c_int64 * (block + 1))(), (c_int64 * (block + 1))()

    series = np.zeros(n_steps + 1, dtype=series_dtype())
    status = "ok"
    k_done = -1
    bar = progress_bar(progress, n_steps)
    k0 = 0                  # first step number not read yet
    try:
        while k0 <= n_steps:
            if k0 == 0:          # the first call initializes (the plant settles); samples 0..k1
                todo = max(1, min(block, n_steps))
                k1 = min(todo, n_steps)
            else:                # samples k0..k1
                todo = min(block, n_steps - k0 + 1)
                k1 = k0 + todo - 1
            if not ex.step(todo):
                raise RuntimeError(libcosim_last_error())
            count = k1 - k0 + 1
            for (slave, ref), col in zip(observed, columns):
                got = get_samples(ptr, slave, ref, k0, count, values, steps, times)
                if got != count or steps[0] != k0 or steps[count - 1] != k1:
                    raise RuntimeError(f"libcosim's observer returned {got} samples from step {steps[0]}, "
                                       f"expected {count} from step {k0}")
                series[col][k0:k1 + 1] = values[:count]
            series["time"][k0:k1 + 1] = np.arange(k0, k1 + 1) * h
            for i, leg in enumerate(LEGS):
                st = series[f"{leg}_phi"][k0:k1 + 1] > phi_aep[i]
                if k0 == 0:
                    st[0] = stance0[i]
                series[f"{leg}_stance"][k0:k1 + 1] = st
            k_done = k1
            fell = False
            for k in range(k0 + (-k0) % rec_every, k1 + 1, rec_every):
                r = series[k]
                if fall_status(k * h, r["x"], r["z"], r["roll"], r["pitch"]):
                    k_done, fell = k, True
                    break
            if bar is not None:
                bar.update(k1 - k0)
            if fell:
                break
            k0 = k1 + 1
    except (RuntimeError, AssertionError) as e:
        status = f"libcosim error at t = {max(k_done, 0) * h:.4f} s: {e}"
    finally:
        if bar is not None:
            bar.close()
        del ex           # frees the FMU instances (the plant's PyBullet client)
        release_freed_instances()
    wall = time.perf_counter() - wall0
    return walk_result_from_series(series[:k_done + 1], scenario, wall, status,
                                   {"master": "libcosim", "coupling": "jacobi"})


def ssv_values(ssp_path):
    """{component: {parameter: value}} from the SSP's SSV files (Real, Integer, Boolean)."""
    ns = {"ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}
    out = {}
    with zipfile.ZipFile(ssp_path) as z:
        for comp in [LEG_COMPONENT.format(leg) for leg in LEGS] + [PLANT_COMPONENT]:
            values = {}
            root = ElementTree.fromstring(z.read(f"resources/{comp}.ssv"))
            for p in root.iterfind("ssv:Parameters/ssv:Parameter", ns):
                for typ in ("Real", "Integer", "Boolean"):
                    e = p.find(f"ssv:{typ}", ns)
                    if e is not None:
                        v = e.get("value").strip()
                        values[p.get("name")] = (float(v) if typ == "Real" else int(v) if typ == "Integer"
                                                 else v.lower() in ("true", "1"))
            out[comp] = values
    return out

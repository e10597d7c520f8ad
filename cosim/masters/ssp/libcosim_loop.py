"""The libcosim SSP master: libcosim's fixed-step algorithm (OSP, through libcosimpy) on the
walk's SSP (cosim.masters.ssp explains its coupling order)."""

from __future__ import annotations

import time
import zipfile
from collections.abc import Callable
from ctypes import c_double, c_int64
from pathlib import Path
from typing import TYPE_CHECKING, Any
from xml.etree import ElementTree

import numpy as np
from libcosimpy.CosimEnums import CosimVariableType
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver

from cosim.analysis.summary import WalkResult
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

if TYPE_CHECKING:
    from cosim.scenario.model import Scenario


def _observe(ex: Any, block: int) -> tuple[Any, list[tuple[int, int]], list[str]]:
    """A time series observer of the plant's, the controllers' and the coordination's outputs
    of the series, buffering `block` + 16 steps; (observer, (slave, reference) each, series
    field each)."""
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
    return obs, observed, columns


class _Samples:
    """Reads the observer's samples of steps k0..k1 into the series (libcosim's C function
    called directly: libcosimpy's wrapper takes step number 0 for "no sample" and drops it)."""

    def __init__(self, obs: Any, observed: list[tuple[int, int]], columns: list[str], block: int) -> None:
        self.obs = obs              # (kept: the C observer lives as long as its Python object)
        self.get = libcosim_real_samples()
        self.ptr = libcosim_observer_pointer(obs)
        self.observed, self.columns = observed, columns
        self.values = (c_double * (block + 1))()
        self.steps, self.times = (c_int64 * (block + 1))(), (c_int64 * (block + 1))()

    def read(self, series: np.ndarray, k0: int, k1: int) -> None:
        count = k1 - k0 + 1
        values, steps = self.values, self.steps
        for (slave, ref), col in zip(self.observed, self.columns):
            got = self.get(self.ptr, slave, ref, k0, count, values, steps, self.times)
            if got != count or steps[0] != k0 or steps[count - 1] != k1:
                raise RuntimeError(f"libcosim's observer returned {got} samples from step {steps[0]}, "
                                   f"expected {count} from step {k0}")
            series[col][k0:k1 + 1] = values[:count]


def _stances(series: np.ndarray, k0: int, k1: int, phi_aep: list[float], stance0: list) -> None:
    """The stance of steps k0..k1 by the phase rule (at t = 0 the parameter stance_start)."""
    for i, leg in enumerate(LEGS):
        st = series[f"{leg}_phi"][k0:k1 + 1] > phi_aep[i]
        if k0 == 0:
            st[0] = stance0[i]
        series[f"{leg}_stance"][k0:k1 + 1] = st


def _first_fall(series: np.ndarray, k0: int, k1: int, rec_every: int, h: float,
                fall_status: Callable[..., str | None]) -> int | None:
    """The first record of steps k0..k1 that fails the fall test, or None."""
    for k in range(k0 + (-k0) % rec_every, k1 + 1, rec_every):
        r = series[k]
        if fall_status(k * h, r["x"], r["z"], r["roll"], r["pitch"]):
            return k
    return None


def run_libcosim(scenario: Scenario, ssp_path: Path, progress: bool, block: int = 500) -> WalkResult:
    """libcosim's fixed-step algorithm on the SSP (its own step size: the SSP's
    osp:FixedStepAlgorithm baseStepSize).  The outputs are recorded by a time series observer
    (only the observed variables, where the last-value observer would make libcosim read every
    variable of every FMU at every step), read every `block` steps; `stance`, a Boolean that
    observer does not record, is the controllers' phase rule (cosim.masters.banks.FMUBank's)."""
    h = scenario.comm_step
    n_steps = int(round(scenario.duration / h))
    ssv = ssv_values(ssp_path)
    stance0 = [ssv[LEG_COMPONENT.format(leg)].get("stance_start", True) for leg in LEGS]
    phi_aep = [phi_AEP(float(ssv[LEG_COMPONENT.format(leg)]["beta"])) for leg in LEGS]
    log_output_level(CosimLogLevel.ERROR)
    wall0 = time.perf_counter()
    ex = CosimExecution.from_ssp_file(str(ssp_path))
    samples = _Samples(*_observe(ex, block), block)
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
            samples.read(series, k0, k1)
            series["time"][k0:k1 + 1] = np.arange(k0, k1 + 1) * h
            _stances(series, k0, k1, phi_aep, stance0)
            fell = _first_fall(series, k0, k1, scenario.sim.record_every, h, scenario.fall_status)
            k_done = k1 if fell is None else fell
            if bar is not None:
                bar.update(k1 - k0)
            if fell is not None:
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


def ssv_values(ssp_path: str | Path) -> dict[str, dict[str, float | int | bool]]:
    """{component: {parameter: value}} from the SSP's SSV files (Real, Integer, Boolean)."""
    ns = {"ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}
    out = {}
    with zipfile.ZipFile(ssp_path) as z:
        for comp in [LEG_COMPONENT.format(leg) for leg in LEGS] + [PLANT_COMPONENT]:
            values: dict[str, float | int | bool] = {}
            root = ElementTree.fromstring(z.read(f"resources/{comp}.ssv"))
            for p in root.iterfind("ssv:Parameters/ssv:Parameter", ns):
                for typ in ("Real", "Integer", "Boolean"):
                    e = p.find(f"ssv:{typ}", ns)
                    if e is not None:
                        v = (e.get("value") or "").strip()
                        values[p.get("name", "")] = (float(v) if typ == "Real" else int(v) if typ == "Integer"
                                                 else v.lower() in ("true", "1"))
            out[comp] = values
    return out

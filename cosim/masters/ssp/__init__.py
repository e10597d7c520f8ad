"""The walk as an SSP run by other masters: fmpy's SSP support and libcosim (OSP).

    result = run_walk_ssp(scenario, master="fmpy-ssp")             # or "libcosim"
    result = run_walk_ssp(scenario, master="fmpy-ssp", coupling="gauss-seidel")

A run packs the scenario into an SSP (pack), runs it (fmpy_loop, libcosim_loop) and turns
the series of the outputs at each communication point into a WalkResult like the native
master's (series).  The coupling orders, the initialization and what each master reads when:
docs/ssp-and-masters.md, "Coupling orders".
"""

from __future__ import annotations

import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from cosim.masters.ssp.fmpy_loop import COUPLINGS, run_fmpy
from cosim.masters.ssp.pack import check_robot, write_ssp  # noqa: F401  (write_ssp: the packing, for the callers of run_walk_ssp)
from cosim.scenario.model import ScenarioError
from cosim.scenario.sections import DELAYS

if TYPE_CHECKING:
    from cosim.analysis.summary import WalkResult
    from cosim.scenario.model import Scenario

MASTERS = ("native", "fmpy-ssp", "libcosim")   # cosim walk --master
__all__ = ["COUPLINGS", "MASTERS", "run_walk_ssp", "write_ssp"]


def run_walk_ssp(scenario: Scenario, master: str = "fmpy-ssp", coupling: str | None = None,
                 urdf: str | Path | None = None, ssp_path: str | Path | None = None, progress: bool = False,
                 log: Callable[..., object] = print, time_grid: str = "float") -> WalkResult:
    """Run the walk of a scenario with an SSP master ("fmpy-ssp" or "libcosim"); a WalkResult.

    coupling: fmpy-ssp "jacobi" (default, fmpy's SSP loop) or "gauss-seidel" (native's
    order); libcosim "jacobi" only.  ssp_path: an SSP to run instead of packing the scenario
    (its parameter values are then the SSP's; the scenario gives the duration, step, output
    interval and fall test).

    time_grid (fmpy-ssp): "float", communication points k h and step size h (as fmpy's
    simulate_ssp); "ns", libcosim's: t_k = (k h_ns) / 1e9 s from the integer step h_ns in
    nanoseconds and step sizes t_{k+1} - t_k, which differ from h in the last bits."""
    check_robot(scenario, master)
    delayed = [f"sim.{n} = {getattr(scenario.sim, n)!r} s" for n in DELAYS if getattr(scenario.sim, n)]
    if delayed:
        raise ScenarioError(f"{', '.join(delayed)}: the latencies are the native master's (--master native); "
                            f"an SSP host couples the FMUs at its own step")
    tmp = None
    try:
        if ssp_path is None:
            tmp = tempfile.mkdtemp(prefix="lc_ssp_")
            ssp_path = write_ssp(scenario, tmp, urdf, log)
        if master == "fmpy-ssp":
            return run_fmpy(scenario, Path(ssp_path), coupling or "jacobi", progress, time_grid)
        if master == "libcosim":
            if coupling not in (None, "jacobi"):
                raise ValueError("libcosim's fixed-step algorithm is Jacobi only")
            # libcosimpy: optional (the test extra), only for master="libcosim"
            from cosim.masters.ssp.libcosim_loop import run_libcosim
            return run_libcosim(scenario, Path(ssp_path), progress)
        raise ValueError(f"unknown SSP master {master!r} (known: fmpy-ssp, libcosim)")
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)

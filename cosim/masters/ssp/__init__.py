"""The walk as an SSP run by other masters: fmpy's SSP support and libcosim (OSP).

    result = run_walk_ssp(scenario, master="fmpy-ssp")             # or "libcosim"
    result = run_walk_ssp(scenario, master="fmpy-ssp", coupling="gauss-seidel")

Each run packs the scenario into an SSP (cosim.masters.ssp.pack: the four LegController FMUs, the
QuadrupedPlant FMU, their connections, one SSV parameter set per component, the
communication step), runs it (cosim.masters.ssp.fmpy_loop, cosim.masters.ssp.libcosim_loop), and returns a
cosim.analysis.summary.WalkResult like run_walk's, from the same conversion
(cosim.masters.ssp.series.walk_result_from_series: the time series of the plant's and the
controllers' outputs at each communication point into the records (results.csv), the
swing/stance transitions and the summary).

Coupling orders (at each communication point t_k = k h):
- native (cosim.masters.native.run_walk) and fmpy-ssp with coupling="gauss-seidel": the plant's
  outputs at t_k go to the controllers, whose torques (direct feedthrough of the joint
  states) are read without a step and go to the plant for [t_k, t_k + h]; then the plant
  steps, then the controllers step.  Same numbers as native, bit for bit.
- fmpy-ssp (default, coupling="jacobi") and libcosim: every FMU steps from the inputs of
  the previous exchange, then all outputs are passed on (fmpy.ssp.simulation's loop, and
  libcosim's fixed-step algorithm).  The torque over [t_k, t_k + h] is the controllers'
  output after their step to t_k, computed from the joint states of t_{k-1}: the PD law
  sees the joint states one step late.  The controllers' transition decisions use the
  states of t_k, as in native.

Initialization, the same in all: the controllers start from the robot placed in the start
pose (the plant's outputs in Initialization Mode, passed as start values of the
controllers' inputs in the SSV, and by libcosim's initial iterations too); the plant then
settles for sim.settle seconds at fmi2ExitInitializationMode under the controllers' PD law
with their initial references (the native master's settle phase); the exchange after
initialization then gives the first step its inputs (libcosim does this; fmpy's
simulate_ssp would start from zeros, see docs/ssp-and-masters.md).

The coordinated system (scenario coordination.enabled: QuadrupedWalkCoordinated.ssp, a sixth
component `coordination`, Coordination.fmu): in native's order (gauss-seidel) the
coordination gets the controllers' stance and phase at t_k after their exchange and its
outputs (direct feedthrough) are set as their omega_mod, chi_mod before they step, as
native does; in Jacobi (fmpy-ssp, libcosim) it steps with the others, so the omega_mod,
chi_mod a controller steps from at t_k come from the stance and phase of t_{k-1}.

The series of one communication point k holds: the plant's outputs at t_k, the
controllers' phase and stance at t_k, the torques the plant applies over [t_k, t_k + h],
and the coordination's outputs the controllers step from at t_k (0 without it).  fmpy-ssp
reads what no FMU takes only where the result uses it, as native does: the plant's trunk and
feet at the records (every sim.output_interval) and where a leg's stance changed (its
series holds NaN for them at the other points), the controllers' stance (unless the
coordination takes it) at the records, where it is checked against the phase rule the
stance is taken from in between (cosim.masters.banks.FMUBank's; a disagreement ends the walk
with a controller error).  libcosim's observer has the plant's outputs at every point
(libcosim reads every observed variable at every step).
"""

import shutil
import tempfile
from pathlib import Path

from cosim.masters import MASTERS
from cosim.masters.ssp.fmpy_loop import COUPLINGS, run_fmpy
from cosim.masters.ssp.pack import check_robot, write_ssp  # noqa: F401  (write_ssp: the packing, for the callers of run_walk_ssp)

__all__ = ["COUPLINGS", "MASTERS", "run_walk_ssp", "write_ssp"]


def run_walk_ssp(scenario, master="fmpy-ssp", coupling=None, urdf=None, ssp_path=None, progress=False,
                 log=print, time_grid="float"):
    """Run the walk of a scenario with an SSP master ("fmpy-ssp" or "libcosim"); a WalkResult.

    coupling: fmpy-ssp "jacobi" (default, fmpy's SSP loop) or "gauss-seidel" (native's
    order); libcosim "jacobi" only.  ssp_path: an SSP to run instead of packing the scenario
    (its parameter values are then the SSP's; the scenario gives the duration, step, output
    interval and fall test).

    time_grid (fmpy-ssp): "float", communication points k h and step size h (as fmpy's
    simulate_ssp); "ns", libcosim's: t_k = (k h_ns) / 1e9 s from the integer step h_ns in
    nanoseconds and step sizes t_{k+1} - t_k, which differ from h in the last bits."""
    check_robot(scenario, master)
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

"""The SSP masters' time series and its conversion to a walk result.

A series holds one row per communication point k (series_dtype): the plant's outputs at
t_k, the controllers' phase and stance at t_k, the torques the plant applies over
[t_k, t_k + h], and the coordination's outputs the controllers step from at t_k (0 without
it).  walk_result_from_series() turns it into the records (results.csv), the swing/stance
transitions and the summary, as cosim.masters.native.run_walk does (cosim.analysis.summary.summarize).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from cosim.analysis.summary import Transition, WalkEnd, WalkResult, record_dtype, summarize
from lc_core.interface import COORDINATION_LEG_OUTPUTS, LEGS

if TYPE_CHECKING:
    from cosim.scenario.model import Scenario


def series_dtype() -> np.dtype:
    """One row per communication point: plant outputs, controller outputs, applied torques."""
    fields = [("time", "f8")]
    fields += [(n, "f8") for n in ("x", "y", "z", "roll", "pitch", "yaw", "vx", "vy", "vz")]
    for leg in LEGS:
        fields += [(f"{leg}_f_n", "f8")]
        fields += [(f"{leg}_theta{j}", "f8") for j in (1, 2, 3)]
        fields += [(f"{leg}_foot_x", "f8"), (f"{leg}_foot_y", "f8"), (f"{leg}_hip_x", "f8")]
        fields += [(f"{leg}_stance", "i1"), (f"{leg}_phi", "f8")]
        fields += [(f"{leg}_tau{j}", "f8") for j in (1, 2, 3)]
        fields += [(f"{leg}_{o}", "f8") for o in COORDINATION_LEG_OUTPUTS]
    return np.dtype(fields)


# plant output variable -> series field (the plant's part of a row, in this order)
PLANT_FIELDS = [("trunk.r[1]", "x"), ("trunk.r[2]", "y"), ("trunk.r[3]", "z"),
                ("trunk.rpy[1]", "roll"), ("trunk.rpy[2]", "pitch"), ("trunk.rpy[3]", "yaw"),
                ("trunk.v[1]", "vx"), ("trunk.v[2]", "vy"), ("trunk.v[3]", "vz")]
for _leg in LEGS:
    PLANT_FIELDS += [(f"{_leg}.f_n", f"{_leg}_f_n")]
    PLANT_FIELDS += [(f"{_leg}.theta[{j}]", f"{_leg}_theta{j}") for j in (1, 2, 3)]
    PLANT_FIELDS += [(f"{_leg}.p_foot[1]", f"{_leg}_foot_x"), (f"{_leg}.p_foot[2]", f"{_leg}_foot_y"),
                     (f"{_leg}.r_foot[1]", f"{_leg}_hip_x")]
# controller output -> series field suffix
CONTROLLER_REAL = [("tau[1]", "tau1"), ("tau[2]", "tau2"), ("tau[3]", "tau3"), ("phi", "phi")]
# coordination output -> series field ({leg}_omega_mod, {leg}_chi_mod)
COORDINATION_FIELDS = [(f"{leg}.{o}", f"{leg}_{o}") for leg in LEGS for o in COORDINATION_LEG_OUTPUTS]


def walk_result_from_series(series: np.ndarray, scenario: Scenario, wall: float, status: str = "ok",
                            extra: dict[str, Any] | None = None) -> WalkResult:
    """WalkResult (records, summary, transitions) from a series (series_dtype rows, k = 0, 1, ...).

    As cosim.masters.native.run_walk: records every sim.output_interval, the fall test at the records
    (the walk ends at the first failing one), transitions where a leg's stance changes
    between two communication points k - 1 and k, dated t_k - h with the foot positions of
    t_k, x0/y0/yaw0 from the trunk at t = 0."""
    h = scenario.comm_step
    rec_every = scenario.sim.record_every
    fall_status = scenario.fall_status
    n = len(series)
    fell = False
    k_end = n - 1
    for k in range(0, n, rec_every):
        r = series[k]
        st = fall_status(float(r["time"]), float(r["x"]), float(r["z"]), float(r["roll"]), float(r["pitch"]))
        if st is not None:
            fell, status, k_end = True, st, k
            break
    series = series[:k_end + 1]
    rec_rows = series[::rec_every]
    records = np.zeros(len(rec_rows), dtype=record_dtype())
    # the unloading threshold chi_hat + chi_mod per leg (chi_mod from the coordination, else 0)
    chi_hat = {leg: float(scenario.controllers[leg].chi_hat) for leg in LEGS}
    for name in records.dtype.names:
        if name.endswith("_chi"):
            leg = name[:-len("_chi")]
            records[name] = chi_hat[leg] + rec_rows[f"{leg}_chi_mod"]
        elif name == "speed":
            yaw = rec_rows["yaw"]
            records["speed"] = rec_rows["vx"] * np.cos(yaw) + rec_rows["vy"] * np.sin(yaw)
        else:
            records[name] = rec_rows[name]
    transitions = []
    for k in range(1, len(series)):
        prev, cur = series[k - 1], series[k]
        for leg in LEGS:
            s0, s1 = prev[f"{leg}_stance"], cur[f"{leg}_stance"]
            if s0 != s1:
                # (f_n, phi, chi) at t_{k-1} (the deciding step) and t_{k-2}, as run_walk's
                def seen(r: Any, leg: str = leg) -> tuple[float, float, float]:
                    return float(r[f"{leg}_f_n"]), float(r[f"{leg}_phi"]), chi_hat[leg] + float(r[f"{leg}_chi_mod"])
                transitions.append(Transition(float(cur["time"]) - h, leg, "touchdown" if s1 else "liftoff",
                                    (float(cur[f"{leg}_foot_x"]), float(cur[f"{leg}_foot_y"])),
                                    float(cur[f"{leg}_hip_x"]), seen(prev),
                                    seen(series[k - 2]) if k >= 2 else None))
    t_end = float(series["time"][-1]) if len(series) else 0.0
    if len(series):
        x0, y0, yaw0 = (float(series[0][k]) for k in ("x", "y", "yaw"))
    else:
        x0 = y0 = yaw0 = 0.0
    summary = summarize(records, transitions, scenario, WalkEnd(t_end, wall, fell, status, (x0, y0, yaw0)))
    if extra:
        summary.update(extra)
    return WalkResult(records, summary, transitions)


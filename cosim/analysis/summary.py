"""A walk's result, whichever master ran it: the records' layout (results.csv, one row
every sim.output_interval), the WalkResult, and its summary (summary.json: the distance,
speed and attitude figures, the gait figures of cosim.analysis.gait, the verdict of cosim.analysis.verdict)."""

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cosim import provenance
from cosim.analysis.gait import gait_figures, mechanism_figures
from cosim.analysis.recovery import end_figures, push_figures, terrain_figures
from cosim.analysis.schema import VERSION as SCHEMA_VERSION
from cosim.analysis.verdict import verdict_fields
from cosim.masters.disturbance import STALLED
from cosim.robot import load_robot
from lc_core.interface import LEGS


def record_dtype():
    fields = [("time", "f8"), ("x", "f8"), ("y", "f8"), ("z", "f8"), ("roll", "f8"), ("pitch", "f8"),
              ("yaw", "f8"), ("speed", "f8")]
    for leg in LEGS:
        fields += [(f"{leg}_f_n", "f8"), (f"{leg}_stance", "i1"), (f"{leg}_phi", "f8")]
        fields += [(f"{leg}_tau{j}", "f8") for j in (1, 2, 3)]
        fields += [(f"{leg}_theta{j}", "f8") for j in (1, 2, 3)]
        fields += [(f"{leg}_chi", "f8")]      # unloading threshold chi_hat + chi_mod (4.4.3)
        fields += [(f"{leg}_omega_mod", "f8")]  # swing speed modulation omega_mod (eq. 4.3)
    return np.dtype(fields)


@dataclass
class WalkResult:
    records: np.ndarray
    summary: dict
    transitions: list = field(default_factory=list)
    urdf: Path = None       # the URDF simulated (None: urdf/quadruped.urdf, as the plant FMU bundles)


def summarize(rec, transitions, scenario, t_end, wall, fell, status, x0, y0, yaw0, robot=None, weight_threshold=None):
    """The walk's summary (summary.json); robot: the RobotSpec walked (default: the default URDF's);
    weight_threshold: WeightThreshold.report() of the walk (None: not run, as in the SSP masters)."""
    h = scenario.comm_step
    duration = float(t_end)
    if len(rec):
        dx, dy = rec["x"][-1] - x0, rec["y"][-1] - y0
        c, s = math.cos(yaw0), math.sin(yaw0)
        distance = dx * c + dy * s
        lateral = -dx * s + dy * c
        dyaw = (rec["yaw"][-1] - yaw0 + math.pi) % (2 * math.pi) - math.pi
        min_h = float(rec["z"].min())
        max_roll = float(np.degrees(np.abs(rec["roll"]).max()))
        max_pitch = float(np.degrees(np.abs(rec["pitch"]).max()))
    else:
        distance = lateral = dyaw = 0.0
        min_h = max_roll = max_pitch = float("nan")
    legs, order, gait, gait_dist = gait_figures(transitions, scenario.sim.warmup, duration,
                                                beta={leg: scenario.controllers[leg].beta for leg in LEGS})
    c = scenario.controller
    beta, T_sw, L_str = c.beta, c.T_sw, c.L_str
    nominal_speed = L_str * (1 - beta) / (beta * T_sw)
    return {
        "schema_version": SCHEMA_VERSION,
        "duration_s": duration,
        "comm_step_s": h,
        "distance_m": float(distance),
        "lateral_drift_m": float(abs(lateral)),
        "lateral_displacement_m": float(lateral),
        "heading_change_deg": float(math.degrees(dyaw)),
        "mean_speed_mps": float(distance / duration) if duration > 0 else 0.0,
        "nominal_speed_mps": nominal_speed,
        "fell": bool(fell),
        "min_trunk_height_m": min_h,
        "max_abs_roll_deg": max_roll,
        "max_abs_pitch_deg": max_pitch,
        "wall_time_s": wall,
        "realtime_factor": duration / wall if wall > 0 else None,
        "status": status,
        "legs": legs,
        "footfall_order": order,
        "gait": gait,
        "gait_template_distance": gait_dist,
        **verdict_fields(legs, gait, scenario, robot or load_robot()),
        "stalled": status.startswith(STALLED),
        "terrain": terrain_figures(scenario, rec, x0, transitions),
        "pushes": push_figures(scenario, transitions),
        "weight_threshold": weight_threshold,
        **end_figures(transitions),
        **mechanism_figures(rec, transitions, scenario, legs, robot or load_robot()),
        "parameters": scenario.flat(),
        "provenance": provenance.record(),
    }

"""A walk's result, whichever master ran it: the records' layout (results.csv, one row
every sim.output_interval), the WalkResult, and its summary (summary.json: the distance,
speed and attitude figures, the gait figures of cosim.analysis.gait, the verdict of cosim.analysis.verdict)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np

from cosim import provenance
from cosim.analysis.gait import gait_figures, mechanism_figures
from cosim.analysis.recovery import end_figures, push_figures, terrain_figures
from cosim.analysis.schema import VERSION as SCHEMA_VERSION
from cosim.analysis.verdict import STALLED, verdict_fields
from lc_core.interface import LEGS


class Transition(NamedTuple):
    """One leg's swing/stance transition, as every master records it."""
    t: float                       # [s] when the controller decided it (in doStep(t))
    leg: str
    kind: str                      # "touchdown" or "liftoff"
    foot_xy: tuple                 # (x, y) [m] of the foot, world frame, at the transition
    x_hip: float                   # [m] the foot's x in the hip frame (the stroke's end)
    seen: tuple | None             # (f_n, phi, chi) at t: what the decision read
    seen_before: tuple | None      # (f_n, phi, chi) a step earlier: what ended the phase


@dataclass(frozen=True)
class WalkEnd:
    """How a walk ended, besides its records and transitions."""
    t_end: float                   # [s] the last communication point
    wall: float                    # [s] wall-clock time of the walk
    fell: bool
    status: str                    # "ok", a fall's, a stall's or a controller's failure
    start: tuple = (0.0, 0.0, 0.0)  # (x0 [m], y0 [m], yaw0 [rad]) of the trunk after the settle
    reports: dict = field(default_factory=dict)   # adaptation name -> its report()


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
    urdf: Path | None = None     # the URDF simulated (None: urdf/quadruped.urdf, as the plant FMU bundles)


def summarize(rec: np.ndarray, transitions: list, scenario, end: WalkEnd) -> dict:
    """The walk's summary (summary.json) from its records, transitions and end, for the
    scenario's resolved robot."""
    h = scenario.comm_step
    duration = float(end.t_end)
    x0, y0, yaw0 = end.start
    wall, fell, status = end.wall, end.fell, end.status
    robot = scenario.robot_spec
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
        **verdict_fields(legs, gait, scenario, robot),
        "stalled": status.startswith(STALLED),
        "terrain": terrain_figures(scenario, rec, x0, transitions),
        "pushes": push_figures(scenario, transitions),
        "weight_threshold": end.reports.get("weight_threshold"),
        "latency": scenario.sim.latency_report(),
        **end_figures(transitions),
        **mechanism_figures(rec, transitions, scenario, legs, robot),
        "parameters": scenario.flat(),
        "provenance": provenance.record(),
    }

"""The co-simulation master: four leg controllers against the PyBullet plant at a fixed
communication step.

At each communication point t_k = k h:
    plant outputs (theta, dtheta, f_n at t_k) -> each controller's inputs
    -> tau (direct feedthrough, no step) -> plant torques for [t_k, t_k + h]
    -> the plant steps, then every controller steps doStep(t_k, h)
(Each controller decides its transition at the start of doStep from the inputs set for
t_k, as its timing contract says.)  With scenario coordination.enabled, between the
exchange and the steps: the controllers' stance and phase at t_k -> the coordination
(Coordination.fmu, or its core with backend "direct"; direct feedthrough) -> omega_mod,
chi_mod at t_k -> each controller's inputs, used by its doStep(t_k); the coordination
steps after the controllers.  The controllers are a bank: FMUBank (the shipped
configuration, fmpy) or DirectBank (the cores in-process, for comparison).
"""

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lc_core import kinematics

from .analysis import gait_figures, mechanism_figures
from .controllers import ControllerError, DirectBank, DirectCoordination, FMUBank, FMUCoordination
from .robot import load_robot
from .robot_model import RobotValueError, urdf_for
from lc_core.interface import LEGS

from .scenario import Scenario, ScenarioError
from .summary_schema import VERSION as SCHEMA_VERSION

def ensure_fmu(path=None, log=print):
    """LegController.fmu: the given path, or the default one built first if missing or stale."""
    from .build import ensure
    return ensure("controller", path, log)


def ensure_coordination_fmu(path=None, log=print):
    """Coordination.fmu: the given path, or the default one built first if missing or stale."""
    from .build import ensure
    return ensure("coordination", path, log)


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


def _seen(now, i):
    """Leg i's (f_n, phi, chi) of a step's (inputs, phases, chi) (run_walk's `now`)."""
    inputs, phi, chi = now
    return (inputs[i][0], phi[i], chi[i])


@dataclass
class WalkResult:
    records: np.ndarray
    summary: dict
    transitions: list = field(default_factory=list)
    urdf: Path = None       # the URDF simulated (None: urdf/quadruped.urdf, as the plant FMU bundles)


def run_walk(scenario: Scenario, urdf=None, backend="fmu", fmu_path=None, progress=False,
             gui=False, frame_every=None, frame_size=(320, 240), on_frame=None, input_hook=None,
             unzipdir=None, plant_type=None, coordination_fmu=None, fmi=2):
    """Run one walk; never raises for a fall or a controller failure: the summary's
    `status` and `fell` say what happened and the records hold what was recorded.

    input_hook(t, leg, inputs) -> inputs, if given, may alter the seven controller inputs
    (f_n, theta[1..3], dtheta[1..3]) on their way from the plant (fault injection in tests).
    unzipdir, if given, is an existing extraction of the FMU, reused (not deleted) by FMUBank.
    plant_type, if given, is the plant class to run (a subclass of cosim.plant.Plant, e.g.
    one recording its calls, as benchmarks/run.py does); default cosim.plant.Plant.
    coordination_fmu: Coordination.fmu to run with scenario coordination.enabled and backend
    "fmu" (default fmus/Coordination.fmu, built when missing or stale).
    fmi: 2 (LegController.fmu) or 3 (LegController3.fmu, FMI 3.0: cosim/controllers3.py).
    """
    from .plant import Plant
    from .sensor import SensorParams

    try:    # the URDF of the scenario's robot values, or the explicit `urdf`
        robot = load_robot(urdf_for(scenario.robot, urdf))
    except RobotValueError as e:
        raise ScenarioError(str(e)) from None
    l = robot.l
    scenario.validate(l)
    params = {leg: scenario.controller_params(leg, l) for leg in LEGS}
    coord_params = scenario.coordination_params() if scenario.coordination.enabled else None
    h = scenario.comm_step
    n_steps = scenario.sim.n_steps
    rec_every = scenario.sim.record_every
    pl = scenario.plant

    theta0 = {}
    for leg in LEGS:
        r = scenario.start_foot(leg)
        rc, _, _ = kinematics.clamp_to_workspace(r, (0.0, 0.0), *l)
        theta0[leg] = kinematics.inverse(rc, (0.0, 0.0), *l)[0]

    records = np.zeros(n_steps // rec_every + 1, dtype=record_dtype())
    n_rec = 0
    transitions = []
    status = "ok"
    fell = False
    wall0 = time.perf_counter()
    plant = (plant_type or Plant)(urdf=robot.urdf, comm_step=h, substeps=pl.substeps,
                  sensor=SensorParams(filter_tau=pl.filter_tau, release_floor=pl.release_floor), gui=gui)
    bank = coord = None
    k = 0
    t = 0.0
    x0 = y0 = yaw0 = 0.0
    try:
        plant.reset(theta0)
        if backend == "fmu" and fmi == 3:
            from .build import ensure
            from .controllers3 import FMU3Bank
            bank = FMU3Bank(ensure("controller3", fmu_path), LEGS, params, unzipdir=unzipdir)
        elif backend == "fmu":
            bank = FMUBank(ensure_fmu(fmu_path), LEGS, params, unzipdir=unzipdir)
        elif backend == "direct":
            bank = DirectBank(LEGS, params)
        else:
            raise ValueError(f"unknown controller backend {backend!r}")
        bank.initialize(0.0, plant.read_inputs())
        if coord_params is not None:
            coord = (FMUCoordination(ensure_coordination_fmu(coordination_fmu), LEGS, coord_params)
                     if backend == "fmu" else DirectCoordination(LEGS, coord_params))
            coord.initialize(0.0, bank.stance, bank.phi)
        # Settling: the robot, placed with its feet just touching the ground, comes to rest
        # under the controllers' own PD law holding their initial references (tau is
        # feedthrough, read without stepping the controllers, whose clock starts after).
        for _ in range(scenario.sim.settle_steps):
            inputs = plant.read_inputs()
            plant.set_torques([bank.exchange(i, inputs[i]) for i in range(4)])
            plant.step()
        trunk0 = plant.trunk()
        (x0, y0, _), yaw0 = trunk0[0], trunk0[1][2]
        prev_stance = None
        # the unloading threshold chi_hat + chi_mod per leg (chi_mod unconnected: 0)
        chi = [params[leg]["chi_hat"] + 0.0 for leg in LEGS]
        omega_mod = [0.0] * len(LEGS)
        # (inputs, phases, chi) at t_{k-1} and t_{k-2}: per leg (f_n, phi, chi) (_seen)
        seen = seen_before = None
        bar = None
        if progress:
            from tqdm import tqdm
            bar = tqdm(total=n_steps, unit="step", unit_scale=True, desc="walk", leave=False)
        fall_status = scenario.fall.status
        taus = [None] * len(LEGS)
        exchange = bank.exchange
        for k in range(n_steps + 1):
            t = k * h
            inputs = plant.read_inputs()
            if input_hook is not None:
                inputs = [input_hook(t, leg, inp) for leg, inp in zip(LEGS, inputs)]
            for i in range(4):
                taus[i] = exchange(i, inputs[i])
            if coord is not None:
                # from the stance and phase at t_k: the inputs the controllers decide on in doStep(t_k)
                omega_mod, chi_mod = coord.exchange(bank.stance, bank.phi)
                bank.set_coordination(omega_mod, chi_mod)
                chi = [params[leg]["chi_hat"] + chi_mod[i] for i, leg in enumerate(LEGS)]
            stance = tuple(bank.stance)
            now = (inputs, tuple(bank.phi), chi)
            if prev_stance is not None and stance != prev_stance:
                feet = plant.foot_positions_world()
                hip = plant.foot_positions_hip_frame()
                for i, leg in enumerate(LEGS):
                    if stance[i] != prev_stance[i]:
                        kind = "touchdown" if stance[i] else "liftoff"
                        # decided in doStep(t - h) from f_n and phi at t - h; with the
                        # values of t - 2h: what ended the phase (analysis.transition_trigger)
                        transitions.append((t - h, leg, kind, tuple(feet[leg][:2]), hip[leg][0],
                                            _seen(seen, i), _seen(seen_before, i) if seen_before else None))
            prev_stance = stance
            seen_before, seen = seen, now
            if k % rec_every == 0:
                # trunk state, fall test and records at the output interval
                bank.check_stance()
                pos, rpy, vel, _ = plant.trunk()
                row = [t, pos[0], pos[1], pos[2], rpy[0], rpy[1], rpy[2],
                       vel[0] * math.cos(rpy[2]) + vel[1] * math.sin(rpy[2])]
                for i in range(4):                # the field order of record_dtype()
                    inp = inputs[i]
                    row += (inp[0], stance[i], bank.phi[i], *taus[i], inp[1], inp[2], inp[3], chi[i],
                            omega_mod[i])
                records[n_rec] = tuple(row)
                n_rec += 1
                if frame_every and on_frame and (n_rec - 1) % frame_every == 0:
                    on_frame(plant.camera_image(*frame_size))
                fallen = fall_status(t, pos[2], rpy[0], rpy[1])
                if fallen is not None:
                    fell, status = True, fallen
                    break
            if k == n_steps:
                break
            plant.set_torques(taus)
            plant.step()
            bank.step(t, h)
            if coord is not None:
                coord.step(t, h)
            if bar is not None and k % 500 == 0:
                bar.update(500 if k else 0)
        if bar is not None:
            bar.close()
    except ControllerError as e:
        status = str(e)
    finally:
        if coord is not None:
            coord.close()
        if bank is not None:
            bank.close()
        plant.close()
    wall = time.perf_counter() - wall0
    rec = records[:n_rec]
    summary = summarize(rec, transitions, scenario, t, wall, fell, status, x0, y0, yaw0, robot=robot)
    return WalkResult(rec, summary, transitions, urdf=robot.urdf)


def summarize(rec, transitions, scenario, t_end, wall, fell, status, x0, y0, yaw0, robot=None):
    """The walk's summary (summary.json); robot: the RobotSpec walked (default: the default URDF's)."""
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
        **mechanism_figures(rec, transitions, scenario, legs, robot or load_robot()),
        "parameters": scenario.flat(),
    }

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
configuration, fmpy) or DirectBank (the cores in-process, for comparison).  The records'
layout and the summary are cosim.analysis.summary's.
"""

import math
import time

import numpy as np

from cosim.adaptation.load_threshold import LoadThreshold
from cosim.adaptation.timed_baseline import phi_aeps, timed_inputs
from cosim.adaptation.weight_threshold import WeightThreshold, weight_threshold
from cosim.analysis.summary import WalkResult, record_dtype, summarize
from cosim.build import ensure, ensure_coordination_fmu, ensure_fmu
from cosim.masters.banks import ControllerError, DirectBank, DirectCoordination, FMUBank, FMUCoordination
from cosim.masters.banks3 import FMU3Bank
from cosim.masters.disturbance import Disturbances
from cosim.plant.bullet_plant import Plant
from cosim.plant.sensor import SensorParams
from cosim.progress import progress_bar
from cosim.robot import load_robot
from cosim.robot.design import RobotValueError, urdf_for
from cosim.scenario.model import Scenario, ScenarioError
from lc_core import kinematics
from lc_core.interface import LEGS


def _seen(now, i):
    """Leg i's (f_n, phi, chi) of a step's (inputs, phases, chi) (run_walk's `now`)."""
    inputs, phi, chi = now
    return (inputs[i][0], phi[i], chi[i])


def run_walk(scenario: Scenario, urdf=None, backend="fmu", fmu_path=None, progress=False,
             gui=False, frame_every=None, frame_size=(320, 240), on_frame=None, input_hook=None,
             unzipdir=None, plant_type=None, coordination_fmu=None, fmi=2):
    """Run one walk; never raises for a fall or a controller failure: the summary's
    `status` and `fell` say what happened and the records hold what was recorded.

    input_hook(t, leg, inputs) -> inputs, if given, may alter the seven controller inputs
    (f_n, theta[1..3], dtheta[1..3]) on their way from the plant (fault injection in tests).
    unzipdir, if given, is an existing extraction of the FMU, reused (not deleted) by FMUBank.
    plant_type, if given, is the plant class to run (a subclass of cosim.plant.bullet_plant.Plant, e.g.
    one recording its calls, as benchmarks/run.py does); default cosim.plant.bullet_plant.Plant.
    coordination_fmu: Coordination.fmu to run with scenario coordination.enabled and backend
    "fmu" (default fmus/Coordination.fmu, built when missing or stale).
    fmi: 2 (LegController.fmu) or 3 (LegController3.fmu, FMI 3.0: cosim/masters/banks3.py).
    """
    try:    # the URDF of the scenario's robot values, or the explicit `urdf`
        robot = load_robot(urdf_for(scenario.robot, urdf))
    except RobotValueError as e:
        raise ScenarioError(str(e)) from None
    l = robot.l
    scenario.validate(l)
    params = {leg: scenario.controller_params(leg, l) for leg in LEGS}
    coord_params = scenario.coordination_params() if scenario.coordinated else None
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
    disturb = Disturbances(scenario)
    timed = phi_aeps(scenario, LEGS) if scenario.ablation.timed_transitions else None
    # at most one adaptation (load_threshold supersedes weight_threshold); both give chi_mod
    adapt = (LoadThreshold([params[leg]["chi_hat"] for leg in LEGS], robot.weight / 4, scenario.adaptation.tau_s, h)
             if scenario.adaptation.load_threshold else weight_threshold(scenario, params, LEGS, robot.weight, h))
    wall0 = time.perf_counter()
    plant = (plant_type or Plant)(urdf=robot.urdf, comm_step=h, substeps=pl.substeps,
                  sensor=SensorParams(filter_tau=pl.filter_tau, release_floor=pl.release_floor), gui=gui,
                  terrain=scenario.terrain_values)
    bank = coord = None
    k = 0
    t = 0.0
    x0 = y0 = yaw0 = 0.0
    try:
        plant.reset(theta0)
        disturb.place(plant)
        if backend == "fmu" and fmi == 3:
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
        weighs = adapt if isinstance(adapt, WeightThreshold) else None     # (it weighs the standing robot)
        for _ in range(scenario.sim.settle_steps):
            inputs = plant.read_inputs()
            if weighs is not None:
                weighs.update([inp[0] for inp in inputs])
            plant.set_torques([bank.exchange(i, inputs[i]) for i in range(4)])
            plant.step()
        trunk0 = plant.trunk()
        (x0, y0, _), yaw0 = trunk0[0], trunk0[1][2]
        prev_stance = None
        # the unloading threshold chi_hat + chi_mod per leg (chi_mod unconnected: 0)
        chi = [params[leg]["chi_hat"] + 0.0 for leg in LEGS]
        omega_mod = [0.0] * len(LEGS)
        set_mod = None          # the (omega_mod, chi_mod) values last set on the controllers
        # (inputs, phases, chi) at t_{k-1} and t_{k-2}: per leg (f_n, phi, chi) (_seen)
        seen = seen_before = None
        bar = progress_bar(progress, n_steps)
        fall_status = scenario.fall_status
        taus = [None] * len(LEGS)
        exchange = bank.exchange
        for k in range(n_steps + 1):
            t = k * h
            inputs = plant.read_inputs()
            if input_hook is not None:
                inputs = [input_hook(t, leg, inp) for leg, inp in zip(LEGS, inputs)]
            sensed = inputs
            if timed is not None:
                inputs = timed_inputs(inputs, bank.stance, bank.phi, timed)
            for i in range(4):
                taus[i] = exchange(i, inputs[i])
            if coord is not None or adapt is not None:
                if coord is not None:
                    # from the stance and phase at t_k: the inputs the controllers decide on in doStep(t_k)
                    omega_mod, chi_mod = coord.exchange(bank.stance, bank.phi)
                if adapt is not None:
                    adapted = adapt.update([inp[0] for inp in sensed], t)
                    chi_mod = adapted if coord is None else [c + a for c, a in zip(chi_mod, adapted)]
                mods = (*omega_mod, *chi_mod)
                if mods != set_mod:       # (the controllers' inputs hold the values last set)
                    bank.set_coordination(omega_mod, chi_mod)
                    chi = [params[leg]["chi_hat"] + chi_mod[i] for i, leg in enumerate(LEGS)]
                    set_mod = mods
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
                fallen = fall_status(t, pos[0], pos[2], rpy[0], rpy[1])
                if fallen is not None:
                    fell, status = True, fallen
                    break
                stalled = disturb.stall(t, (pos[0] - x0) * math.cos(yaw0) + (pos[1] - y0) * math.sin(yaw0),
                                        len(transitions))
                if stalled is not None:
                    status = stalled
                    break
            if k == n_steps:
                break
            plant.set_torques(taus)
            disturb.apply(plant, t)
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
    summary = summarize(rec, transitions, scenario, t, wall, fell, status, x0, y0, yaw0, robot=robot,
                        weight_threshold=adapt.report() if isinstance(adapt, WeightThreshold) else None)
    return WalkResult(rec, summary, transitions, urdf=robot.urdf)

"""The native master: four leg controllers against the PyBullet plant at a fixed
communication step, in-process with fmpy.

At each communication point t_k = k h:
    plant outputs (theta, dtheta, f_n at t_k) -> each controller's inputs
    -> tau (direct feedthrough, no step) -> plant torques for [t_k, t_k + h]
    -> the plant steps, then every controller steps doStep(t_k, h)
(Each controller decides its transition at the start of doStep from the inputs set for
t_k, as its timing contract says.)  Between the exchange and the steps, the walk's
adaptations (cosim.adaptation.base: the coordination first, then the scenario's opt-in
ones) give omega_mod, chi_mod at t_k from the stance and phase at t_k, set on the
controllers before their doStep(t_k); they step after the controllers.  The controllers
are a bank: FMUBank (the shipped configuration, fmpy), FMU3Bank (FMI 3.0) or DirectBank
(the cores in-process, for comparison).  The scenario's latencies (sim.actuation_delay,
sim.joint_state_delay, sim.force_delay) sit between the plant and the controllers as FIFO
buffers of whole steps (cosim.masters.latency), from the start, settling included.  The
records' layout and the summary are cosim.analysis.summary's.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from cosim.adaptation.base import Adaptation, WalkContext
from cosim.adaptation.registry import adaptations as scenario_adaptations
from cosim.analysis.summary import Transition, WalkEnd, WalkResult, record_dtype, summarize
from cosim.build.ensure import ensure, ensure_coordination_fmu, ensure_fmu
from cosim.masters.banks import ControllerError, DirectBank, FMUBank
from cosim.masters.banks3 import FMU3Bank
from cosim.masters.coordination import coordination
from cosim.masters.disturbance import Disturbances
from cosim.masters.latency import Latency
from cosim.masters.stall import StallWatch
from cosim.plant.engines import plant_class
from cosim.plant.sensor import SensorParams
from cosim.progress import progress_bar
from cosim.scenario.model import Scenario
from lc_core.interface import LEGS


def _seen(now, i):
    """Leg i's (f_n, phi, chi) of a step's (inputs, phases, chi) (the loop's `now`)."""
    inputs, phi, chi = now
    return (inputs[i][0], phi[i], chi[i])


def run_walk(scenario: Scenario, *, backend: str = "fmu", fmu_path: Path | None = None, progress: bool = False,
             gui: bool = False, frame_every: int | None = None, frame_size: tuple[int, int] = (320, 240),
             on_frame: Callable | None = None, input_hook: Callable | None = None, unzipdir: str | None = None,
             plant_type: type | None = None, coordination_fmu: Path | None = None, fmi: int = 2) -> WalkResult:
    """Run one walk of a resolved scenario; never raises for a fall or a controller failure:
    the summary's `status` and `fell` say what happened and the records hold what was recorded.

    backend "fmu" (the FMUs through fmpy; fmi 2 LegController.fmu or 3 LegController3.fmu)
    or "direct" (the cores in-process).  input_hook(t, leg, inputs) -> inputs may alter the
    seven controller inputs on their way from the plant (fault injection in tests); unzipdir:
    an existing extraction of the FMU, reused (not deleted); plant_type: the plant class (a
    subclass of the engine's, e.g. one recording its calls, as benchmarks/run.py does;
    default the scenario's sim.engine's, cosim.plant.engines.plant_class);
    coordination_fmu: the Coordination.fmu to run (default: built when missing or stale);
    frame_every, frame_size, on_frame: a camera frame every frame_every records; gui: PyBullet's viewer."""
    robot = scenario.robot_spec
    params = {leg: scenario.controller_params(leg) for leg in LEGS}
    h = scenario.comm_step
    adaptations = scenario_adaptations(scenario, WalkContext(LEGS, params, robot.weight, h))
    pl = scenario.plant
    wall0 = time.perf_counter()
    plant = (plant_type or plant_class(scenario.sim.engine))(robot.urdf, comm_step=h, substeps=pl.substeps,
                                  sensor=SensorParams(filter_tau=pl.filter_tau, release_floor=pl.release_floor),
                                  gui=gui, terrain=scenario.terrain_values)
    bank = None
    loop = _Loop(scenario, params, plant, progress, (frame_every, frame_size, on_frame), input_hook)
    try:
        plant.reset(scenario.start_pose())
        loop.disturb.place(plant)
        if loop.latency is not None:
            loop.latency.start(plant.read_inputs())
        bank = _bank(backend, fmi, fmu_path, params, unzipdir)
        bank.initialize(0.0, plant.read_inputs())
        coord_fmu = ensure_coordination_fmu(coordination_fmu) if scenario.coordinated and backend == "fmu" else None
        coord = coordination(scenario, LEGS, backend, coord_fmu, bank.stance, bank.phi)
        if coord is not None:
            adaptations.insert(0, coord)
        loop.settle(bank, adaptations)
        loop.run(bank, adaptations)
    except ControllerError as e:
        loop.status = str(e)
    finally:
        for a in adaptations:
            a.close()
        if bank is not None:
            bank.close()
        plant.close()
    end = WalkEnd(loop.t, time.perf_counter() - wall0, loop.fell, loop.status, loop.start,
                  {a.name: a.report() for a in adaptations})
    rec = loop.records[:loop.n_rec]
    return WalkResult(rec, summarize(rec, loop.transitions, scenario, end), loop.transitions, urdf=robot.urdf)


def _bank(backend: str, fmi: int, fmu_path: Path | None, params: dict, unzipdir: str | None):
    """The four controllers: FMUBank (FMI 2), FMU3Bank (FMI 3) or DirectBank (the cores)."""
    if backend == "fmu" and fmi == 3:
        return FMU3Bank(ensure("controller3", fmu_path), LEGS, params, unzipdir=unzipdir)
    if backend == "fmu":
        return FMUBank(ensure_fmu(fmu_path), LEGS, params, unzipdir=unzipdir)
    if backend == "direct":
        return DirectBank(LEGS, params)
    raise ValueError(f"unknown controller backend {backend!r}")


class _Loop:
    """One walk's loop state: the records, the transitions and how the walk ended."""

    def __init__(self, scenario: Scenario, params: dict, plant, progress: bool, frames: tuple,
                 input_hook: Callable | None):
        self.scenario, self.params, self.plant = scenario, params, plant
        self.progress, self.frames, self.input_hook = progress, frames, input_hook
        self.records = np.zeros(scenario.sim.n_steps // scenario.sim.record_every + 1, dtype=record_dtype())
        self.n_rec = 0
        self.transitions: list[Transition] = []
        self.status, self.fell, self.t = "ok", False, 0.0
        self.start = (0.0, 0.0, 0.0)
        self.disturb = Disturbances(scenario)
        self.stall = StallWatch(scenario)
        self.latency = Latency.of(scenario.sim)     # the latencies between plant and controllers (None: none)

    def settle(self, bank, adaptations: list[Adaptation]) -> None:
        """The robot, placed with its feet just touching the ground, comes to rest under the
        controllers' own PD law holding their initial references (tau is feedthrough, read
        without stepping the controllers, whose clock starts after)."""
        plant, lat = self.plant, self.latency
        for _ in range(self.scenario.sim.settle_steps):
            inputs = plant.read_inputs() if lat is None else lat.sense(plant.read_inputs())
            for a in adaptations:
                a.settle(inputs)
            taus = [bank.exchange(i, inputs[i]) for i in range(4)]
            plant.set_torques(taus if lat is None else lat.actuate(taus))
            plant.step()
        (x0, y0, _), rpy = self.plant.trunk()[:2]
        self.start = (x0, y0, rpy[2])

    def run(self, bank, adaptations: list[Adaptation]) -> None:
        """The communication steps from t = 0 to sim.duration (see the module doc)."""
        sc, plant, params = self.scenario, self.plant, self.params
        h, n_steps, rec_every = sc.comm_step, sc.sim.n_steps, sc.sim.record_every
        transforms = [a for a in adaptations if a.transforms_inputs]
        modulators = [a for a in adaptations if a.modulates]
        chi = [params[leg]["chi_hat"] + 0.0 for leg in LEGS]   # chi_hat + chi_mod (chi_mod unconnected: 0)
        omega_mod, chi_mod = [0.0] * len(LEGS), [0.0] * len(LEGS)
        set_mod = None          # the (omega_mod, chi_mod) values last set on the controllers
        prev_stance = seen = seen_before = None   # seen: per leg (f_n, phi, chi) at t_{k-1} (_seen)
        bar = progress_bar(self.progress, n_steps)
        taus = [None] * len(LEGS)
        exchange, hook, lat = bank.exchange, self.input_hook, self.latency
        for k in range(n_steps + 1):
            t = self.t = k * h
            inputs = plant.read_inputs() if lat is None else lat.sense(plant.read_inputs())
            if hook is not None:
                inputs = [hook(t, leg, inp) for leg, inp in zip(LEGS, inputs)]
            sensed = inputs
            for a in transforms:
                inputs = a.inputs(inputs, bank.stance, bank.phi)
            for i in range(4):
                taus[i] = exchange(i, inputs[i])
            if modulators:
                omega_mod, chi_mod = _modulation(modulators, t, sensed, bank, omega_mod, chi_mod)
                mods = (*omega_mod, *chi_mod)
                if mods != set_mod:       # (the controllers' inputs hold the values last set)
                    bank.set_coordination(omega_mod, chi_mod)
                    chi = [params[leg]["chi_hat"] + chi_mod[i] for i, leg in enumerate(LEGS)]
                    set_mod = mods
            stance = tuple(bank.stance)
            now = (inputs, tuple(bank.phi), chi)
            if prev_stance is not None and stance != prev_stance:
                self._transitions(t, stance, prev_stance, seen, seen_before)
            prev_stance = stance
            seen_before, seen = seen, now
            if k % rec_every == 0 and self._record(t, bank, inputs, stance, taus, chi, omega_mod):
                break
            if k == n_steps:
                break
            plant.set_torques(taus if lat is None else lat.actuate(taus))
            self.disturb.apply(plant, t)
            plant.step()
            bank.step(t, h)
            for a in adaptations:
                a.step(t, h)
            if bar is not None and k % 500 == 0:
                bar.update(500 if k else 0)
        if bar is not None:
            bar.close()

    def _transitions(self, t, stance, prev_stance, seen, seen_before) -> None:
        """The legs whose stance changed in doStep(t - h), decided from f_n and phi at t - h;
        with the values of t - 2h: what ended the phase (cosim.analysis.gait.transition_trigger)."""
        feet = self.plant.foot_positions_world()
        hip = self.plant.foot_positions_hip_frame()
        for i, leg in enumerate(LEGS):
            if stance[i] != prev_stance[i]:
                self.transitions.append(Transition(
                    t - self.scenario.comm_step, leg, "touchdown" if stance[i] else "liftoff",
                    tuple(feet[leg][:2]), hip[leg][0], _seen(seen, i), _seen(seen_before, i) if seen_before else None))

    def _record(self, t, bank, inputs, stance, taus, chi, omega_mod) -> bool:
        """The trunk state, the fall test, the stall watch and a record row at the output
        interval; True when the walk ends here (fell or stalled)."""
        bank.check_stance()
        pos, rpy, vel, _ = self.plant.trunk()
        row = [t, pos[0], pos[1], pos[2], rpy[0], rpy[1], rpy[2],
               vel[0] * math.cos(rpy[2]) + vel[1] * math.sin(rpy[2])]
        for i in range(4):                # the field order of record_dtype()
            inp = inputs[i]
            row += (inp[0], stance[i], bank.phi[i], *taus[i], inp[1], inp[2], inp[3], chi[i], omega_mod[i])
        self.records[self.n_rec] = tuple(row)
        self.n_rec += 1
        frame_every, frame_size, on_frame = self.frames
        if frame_every and on_frame and (self.n_rec - 1) % frame_every == 0:
            on_frame(self.plant.camera_image(*frame_size))
        fallen = self.scenario.fall_status(t, pos[0], pos[2], rpy[0], rpy[1])
        if fallen is not None:
            self.fell, self.status = True, fallen
            return True
        x0, y0, yaw0 = self.start
        stalled = self.stall(t, (pos[0] - x0) * math.cos(yaw0) + (pos[1] - y0) * math.sin(yaw0),
                             len(self.transitions))
        if stalled is not None:
            self.status = stalled
            return True
        return False


def _modulation(modulators: list[Adaptation], t: float, sensed, bank, omega_mod, chi_mod):
    """(omega_mod, chi_mod) at t: the sum of the modulators' (in their order); a modulation
    no modulator gives keeps its last value (0 from the start)."""
    omega = chi = None
    for a in modulators:
        o, c = a.modulation(t, sensed, bank.stance, bank.phi)
        if o is not None:
            omega = o if omega is None else [x + y for x, y in zip(omega, o)]
        if c is not None:
            chi = c if chi is None else [x + y for x, y in zip(chi, c)]
    return (omega_mod if omega is None else omega), (chi_mod if chi is None else chi)

"""The values the loader keeps in C (fmu_src/loader/lc_values.h, fmu_src/loader_values.py):
one call into Python per FMU and step, the torques' feedthrough evaluated in C as the core
evaluates it, and the model's own entry points for everything else."""

import collections
import struct
import sys

from cosim.masters.banks import DirectBank, FMUBank
from cosim.masters.native import run_walk
from cosim.plant.bullet_plant import Plant
from cosim.plant.sensor import SensorParams
from cosim.scenario.model import Scenario
from lc_core.interface import LEGS


def bits(values):
    """The values' IEEE bits (== on floats would take -0.0 for 0.0)."""
    return struct.pack(f"{len(values)}d", *values)


def model_entries(run):
    """run() with a profiler counting the calls from the host into the FMUs' Python code
    (a function of a file in an FMU's resources/ called from code outside them), by
    (file's model, function name)."""
    counts = collections.Counter()

    def profile(frame, event, arg):
        if event == "call" and "/resources/" in frame.f_code.co_filename:
            back = frame.f_back
            if back is None or "/resources/" not in back.f_code.co_filename:
                model = frame.f_code.co_filename.split("/resources/")[1].split("_")
                counts[(model[1] if len(model) > 1 else model[0], frame.f_code.co_name)] += 1

    sys.setprofile(profile)
    try:
        result = run()
    finally:
        sys.setprofile(None)
    return result, counts


def test_one_call_into_python_per_leg_controller_and_step(fmu_path, coordination_fmu):
    """The default walk (with the coordination), 0.4 s: each LegController instance is
    entered once per communication step (its doStep), the Coordination instance once (its
    feedthrough outputs read after their inputs were set; its doStep, stateless, needs none)."""
    sc = Scenario.load(None, ["sim.duration=0.4", "sim.warmup=0"])
    n = sc.sim.n_steps
    walk, counts = model_entries(lambda: run_walk(sc, fmu_path=fmu_path, coordination_fmu=coordination_fmu))
    assert walk.summary["status"] == "ok"
    leg = {name: c for (model, name), c in counts.items() if model == "LegController"}
    coord = {name: c for (model, name), c in counts.items() if model == "Coordination"}
    steps = leg.get("_lc_step", 0) + leg.get("_lc_step_fast", 0)
    assert steps == 4 * n and leg["_lc_step_fast"] > 4 * (n - 2), leg
    # what is left: imports, instantiation and initialization, not per step
    assert sum(leg.values()) - steps < n / 4, leg
    assert n <= coord["_lc_sync"] <= n + 2 and "_lc_step" not in coord and "_lc_step_fast" not in coord, coord
    assert sum(coord.values()) - coord["_lc_sync"] < n / 4, coord


def test_feedthrough_in_c_equals_the_core_bit_for_bit_over_a_walk(fmu_path):
    """Four LegController FMUs and four cores in lockstep against the plant, 3 s of the
    default scenario's controllers: at every step the torques read after fmi2SetReal (no
    step between: the loader's PD law on the last step's references) equal the core's
    get_action() bit for bit, for the plant's joint states and for three other joint states
    set after them (before the real ones again), through swing and stance."""
    sc = Scenario.load(None, ["sim.duration=3", "sim.warmup=0"])
    h = sc.comm_step
    params = {leg: sc.controller_params(leg) for leg in LEGS}
    compared, stances = 0, set()
    with Plant(urdf=sc.robot_spec.urdf, comm_step=h, substeps=sc.plant.substeps,
               sensor=SensorParams(filter_tau=sc.plant.filter_tau, release_floor=sc.plant.release_floor)) as plant:
        plant.reset(sc.start_pose())
        fmus, cores = FMUBank(fmu_path, LEGS, params), DirectBank(LEGS, params)
        try:
            fmus.initialize(0.0, plant.read_inputs())
            cores.initialize(0.0, plant.read_inputs())
            for k in range(int(round(3.0 / h))):
                inputs = plant.read_inputs()
                taus = []
                for i in range(4):
                    for d in (0.1, -0.37, 1e-9):         # other joint states first, then the plant's
                        other = (inputs[i][0], *(x + d * (j + 1) for j, x in enumerate(inputs[i][1:])))
                        assert bits(fmus.exchange(i, other)) == bits(cores.exchange(i, other))
                    tau = fmus.exchange(i, inputs[i])
                    assert bits(tau) == bits(cores.exchange(i, inputs[i])), (k, i)
                    assert fmus.phi[i] == cores.phi[i]
                    taus.append(tau)
                    compared += 4
                fmus.check_stance()                      # the FMUs' stance output, from the array
                assert fmus.stance == cores.stance
                stances.add(tuple(cores.stance))
                plant.set_torques(taus)
                plant.step()
                fmus.step(k * h, h)
                cores.step(k * h, h)
        finally:
            fmus.close()
    assert compared == 4 * 4 * 3000
    assert len(stances) > 4, stances            # the legs went through swing and stance

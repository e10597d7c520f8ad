"""The LegController FMU (FMI 2.0 co-simulation, pythonfmu) through fmpy: a strict importer's walk (every
fmi2DoStep of a 60 s walk returns fmi2OK).

The FMU is built once per session (conftest.py); the instances (fmu_support.Instance, made by
the fixture `new` of conftest.py) use the fixed parameter set fmu_support.SEED.
"""

import ctypes

from fmpy.fmi2 import (
    fmi2True,
)
from fmu_support import OK

from lc_core import kinematics as K

# ------------------------------------------------------------------ a strict importer's walk
WALK_S = 60.0


def test_do_step_returns_ok_through_a_60s_walk(new):
    """The seed-values walk, 60 s, four LegController instances against the PyBullet plant:
    every fmi2DoStep (called on the DLL, its status counted) returns fmi2OK, as a strict
    importer (OMSimulator: anything but OK/Discard stops it) needs; the seed's documented
    readings (C.28 fallback, clamps) happen and are logged under logReadings (the default
    walk has none)."""
    from collections import Counter

    from cosim.plant.bullet_plant import Plant
    from cosim.plant.sensor import SensorParams
    from cosim.robot import load_robot
    from cosim.robot.design import urdf_for
    from cosim.scenario.model import Scenario
    from lc_core.interface import LEG_INPUTS, LEGS, TAU_NAMES

    sc = Scenario.load("seed-values", [f"sim.duration={WALK_S}"])
    robot = load_robot(urdf_for(sc.robot))
    l, h = robot.l, sc.comm_step
    theta0 = {}
    for leg in LEGS:                                     # the start pose of cosim.masters.native.run_walk
        rc, _, _ = K.clamp_to_workspace(sc.start_foot(leg), (0.0, 0.0), *l)
        theta0[leg] = K.inverse(rc, (0.0, 0.0), *l)[0]
    statuses, readings = Counter(), Counter()
    with Plant(urdf=robot.urdf, comm_step=h, substeps=sc.plant.substeps,
               sensor=SensorParams(filter_tau=sc.plant.filter_tau, release_floor=sc.plant.release_floor)) as plant:
        plant.reset(theta0)
        start = plant.read_inputs()
        insts = [new(leg, params=sc.controller_params(leg), inputs=dict(zip(LEG_INPUTS, start[i])))
                 for i, leg in enumerate(LEGS)]
        # the FMI functions on prebuilt ctypes arrays (fmpy's setReal/getReal build them per call)
        in_vr = (ctypes.c_uint * 7)(*[insts[0].vr[n] for n in LEG_INPUTS])
        tau_vr = (ctypes.c_uint * 3)(*[insts[0].vr[n] for n in TAU_NAMES])
        u, tau = (ctypes.c_double * 7)(), (ctypes.c_double * 3)()
        calls = [(inst.fmu.fmi2SetReal, inst.fmu.fmi2GetReal, inst.fmu.component) for inst in insts]

        def exchange():
            taus = []
            for (set_real, get_real, c), inputs in zip(calls, plant.read_inputs()):
                u[:] = inputs
                assert set_real(c, in_vr, 7, u) == OK and get_real(c, tau_vr, 3, tau) == OK
                taus.append(tuple(tau))
            plant.set_torques(taus)

        for _ in range(sc.sim.settle_steps):              # the master's settling: no doStep
            exchange()
            plant.step()
        n = int(round(WALK_S / h))
        for k in range(n):
            exchange()
            plant.step()
            for inst in insts:
                statuses[inst.fmu.fmi2DoStep(inst.fmu.component, k * h, h, fmi2True)] += 1
            if k % 1000 == 999:
                pos, rpy, _, _ = plant.trunk()
                assert sc.fall.status(k * h, pos[2], rpy[0], rpy[1]) is None, (k * h, pos, rpy)
    for inst in insts:
        readings.update(m.split(":")[2].split("(")[0].strip() if "C.28" not in m else "C.28"
                        for s, c, m in inst.messages if c == "logReadings")
        assert not [m for m in inst.messages if m[0] != OK], inst.messages[:5]
    assert statuses == Counter({OK: 4 * n}), statuses
    assert sum(readings.values()) > 0, "no documented reading in the walk: the test would not see a warning"

"""The physics floor: the walk's own torques recorded from a direct walk and played back to
the Plant alone (replay, hold, zero), and the bare physics step (the engine's torque
application and step, nothing else: PyBullet's setJointMotorControlArray and stepSimulation,
MuJoCo's qfrc_applied and mj_step), on the scenario's engine (sim.engine)."""

import time
from collections.abc import Mapping

import pybullet as p

from cosim.masters.native import run_walk
from cosim.plant.engines import plant_class
from lc_core.interface import LEGS

from bench_walks import loop_shape


class PlantRecorder:
    """Records what a run_walk does to its Plant (constructor arguments, reset, every
    set_torques): run_walk(..., plant_type=recorder.plant_type) runs a subclass of the
    engine's plant class `base` that records each call and then does what that class does."""

    def __init__(self, base):
        self.base = base
        self.init = None
        self.reset = None
        self.torques = []
        rec = self

        class RecordingPlant(base):
            def __init__(self, *a, **k):
                rec.init = (a, dict(k))
                super().__init__(*a, **k)

            def reset(self, theta, *a, **k):
                rec.reset = ({leg: tuple(theta[leg]) for leg in LEGS}, a, dict(k))
                return super().reset(theta, *a, **k)

            def set_torques(self, tau):
                if isinstance(tau, Mapping):
                    rows = tuple(tuple(float(v) for v in tau[leg]) for leg in LEGS)
                else:
                    rows = tuple(tuple(float(v) for v in row) for row in tau)
                rec.torques.append(rows)
                return super().set_torques(tau)

        self.plant_type = RecordingPlant


def record_walk(sc):
    """One direct walk (identical to the fmu walk, tests/test_walk.py) with its plant calls recorded."""
    rec = PlantRecorder(plant_class(sc.sim.engine))
    res = run_walk(sc, backend="direct", plant_type=rec.plant_type)
    _, n_settle, n, _ = loop_shape(sc)
    if rec.init is None or rec.reset is None or len(rec.torques) != n_settle + n:
        raise RuntimeError(f"recording the walk's torques failed: {len(rec.torques)} set_torques calls, "
                           f"expected {n_settle} + {n} (did the master's plant interface change?)")
    return rec, res


def settled_plant(rec, n_settle, trunk_reads=False):
    """The walk's Plant, built and reset as recorded, settled with the recorded settle
    torques (reading the legs each step as the master does); trunk_reads: also the
    master's two trunk reads before and after the settling.  The caller closes it."""
    a, k = rec.init
    plant = rec.base(*a, **k)
    try:
        theta, ra, rk = rec.reset
        plant.reset(theta, *ra, **rk)
        reads = 2 if trunk_reads else 0
        for _ in range(reads):
            plant.trunk()
        for i in range(n_settle):
            plant.read_inputs()
            plant.set_torques(rec.torques[i])
            plant.step()
        for _ in range(reads):
            plant.trunk()
    except BaseException:
        plant.close()
        raise
    return plant


def floor_run(sc, rec, mode):
    """The plant alone, the master's loop structure without controller: settle with the
    recorded settle torques, then n steps of the torque programme `mode` (replay, hold,
    zero), reading the legs every step and the trunk every output interval.  The clock
    spans the same n iterations as LoopClock's."""
    h, n_settle, n, rec_every = loop_shape(sc)
    T = rec.torques
    plant = settled_plant(rec, n_settle, trunk_reads=True)
    try:
        if mode == "replay":
            seq = T[n_settle:]
        elif mode == "hold":
            seq = [T[n_settle - 1] if n_settle else T[0]] * n
        elif mode == "zero":
            seq = [((0.0, 0.0, 0.0),) * 4] * n
        else:
            raise ValueError(mode)
        # the master's reads: read_inputs every step, trunk() every output interval
        read_legs, trunk, set_torques, step = plant.read_inputs, plant.trunk, plant.set_torques, plant.step
        traj = []
        read_legs()
        w0, c0 = time.perf_counter(), time.process_time()
        for kk in range(n + 1):
            if kk:
                read_legs()
            if kk % rec_every == 0:
                traj.append(trunk()[0])
            if kk == n:
                break
            set_torques(seq[kk])
            step()
        w1, c1 = time.perf_counter(), time.process_time()
        return {"loop_s": w1 - w0, "loop_cpu_s": c1 - c0, "sim_s": n * h, "steps": n,
                "final_height_m": float(traj[-1][2]), "contacts_at_end": contacts_of(plant)}, traj
    finally:
        plant.close()


def contacts_of(plant):
    if getattr(plant, "engine", "pybullet") == "mujoco":
        d = plant.data
        pads = [int(plant._geom_leg[g1] >= 0 or plant._geom_leg[g2] >= 0) for g1, g2 in d.contact.geom[:d.ncon]]
        return {"total": d.ncon, "non_foot": d.ncon - sum(pads)}
    cps = p.getContactPoints(bodyA=plant.robot, bodyB=plant.ground, physicsClientId=plant.client)
    feet = set(plant._foot_links)
    return {"total": len(cps), "non_foot": sum(1 for c in cps if c[3] not in feet)}


def bare_run(sc, rec):
    """The physics engine's own cost: the Plant built and settled as in floor_run, then the
    n steps of the walk with nothing but the engine's torque application and step (at every
    sub-step: PyBullet's setJointMotorControlArray and stepSimulation; MuJoCo's torques in
    qfrc_applied, held, and mj_step), the walk's torques mapped to joint torques beforehand (with
    Plant.set_torques's mapping and clipping).  No reads: the robot walks as in the walk
    (checked: the trunk's final position equals the replay floor's, bit for bit)."""
    h, n_settle, n, rec_every = loop_shape(sc)
    T = rec.torques
    plant = settled_plant(rec, n_settle)
    try:
        joint = []
        for row in T[n_settle:n_settle + n]:
            plant.set_torques(row)
            joint.append(list(plant._tau))
        sub = plant.substeps
        if getattr(plant, "engine", "pybullet") == "mujoco":
            import mujoco
            m, d, dadr, mj_step = plant.model, plant.data, plant._dadr, mujoco.mj_step
            w0, c0 = time.perf_counter(), time.process_time()
            for tau in joint:
                d.qfrc_applied[dadr] = tau
                for _ in range(sub):
                    mj_step(m, d)
            w1, c1 = time.perf_counter(), time.process_time()
        else:
            cid, robot, ids = plant.client, plant.robot, plant._joint_ids
            setj, stepsim, TORQUE = p.setJointMotorControlArray, p.stepSimulation, p.TORQUE_CONTROL
            w0, c0 = time.perf_counter(), time.process_time()
            for tau in joint:
                for _ in range(sub):
                    setj(robot, ids, TORQUE, forces=tau, physicsClientId=cid)
                    stepsim(physicsClientId=cid)
            w1, c1 = time.perf_counter(), time.process_time()
        end = plant.trunk()[0]
        return {"loop_s": w1 - w0, "loop_cpu_s": c1 - c0, "sim_s": n * h, "steps": n,
                "final_height_m": float(end[2]), "final_position": tuple(end),
                "contacts_at_end": contacts_of(plant)}
    finally:
        plant.close()


def replay_matches(traj, walk_records):
    r = walk_records
    if len(traj) != len(r):
        return False
    return all((x, y, z) == (float(a), float(b), float(c)) for (x, y, z), a, b, c in zip(traj, r["x"], r["y"], r["z"]))


"""The MuJoCo plant against the PyBullet one: the same robot standing, the terrain kinds,
pushes, payloads, state, the engine's choice, and a walk.  Real MuJoCo, real PyBullet."""

import dataclasses
import json
import math
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pybullet as p
import pytest

from cosim.masters.banks import DirectBank
from cosim.masters.native import run_walk
from cosim.plant import terrain
from cosim.plant.bullet_plant import Plant
from cosim.plant.engines import ENGINES, plant_class
from cosim.plant.mujoco_plant import MujocoPlant, _rpy, contact_solref
from cosim.robot import DEFAULT_URDF, load_robot
from cosim.scenario.model import Scenario, ScenarioError
from lc_core.interface import LEGS

ROOT = Path(__file__).resolve().parents[1]
ROBOT = load_robot()
SCENARIO = Scenario.load(None, [])


def kind(name, **values):
    """A full terrain mapping of the default scenario's values with `name` and values set."""
    sc = Scenario.load(None, [f'terrain.kind="{name}"', *(f"terrain.{k}={v!r}" if not isinstance(v, str)
                                                           else f'terrain.{k}="{v}"' for k, v in values.items())])
    return dataclasses.asdict(sc.terrain)


def start_pose():
    """The default scenario's start pose, as every master places the robot."""
    return SCENARIO.start_pose()


def stand(plant, steps=3000, pose=None):
    """The master's settling: the controllers' own PD law holding the start references."""
    params = {leg: SCENARIO.controller_params(leg) for leg in LEGS}
    plant.reset(pose or start_pose())
    bank = DirectBank(LEGS, params)
    bank.initialize(0.0, plant.read_inputs())
    for _ in range(steps):
        inputs = plant.read_inputs()
        plant.set_torques([bank.exchange(i, inputs[i]) for i in range(4)])
        plant.step()
    return plant


def ray_height(plant, x, y=0.0):
    """The terrain's height [m] under (x, y): a ray from above onto the terrain geoms only."""
    geomid = np.zeros(1, dtype=np.int32)
    group = np.zeros(6, dtype=np.uint8)
    group[0] = 1            # (the terrain geoms are in group 0, the robot's URDF geoms too: the robot is far)
    dist = mujoco.mj_ray(plant.model, plant.data, np.array([x, y, 2.0]), np.array([0.0, 0.0, -1.0]), group,
                         1, -1, geomid)
    assert geomid[0] in plant.terrain_geoms, (x, y, geomid[0])
    return 2.0 - dist


# ------------------------------------------------------------------ the robot, standing in both engines
def test_the_robot_stands_on_the_same_foot_loads_and_torques_in_both_engines():
    """Settled 3 s in the start pose: per leg the foot load within 0.5 N (4.5 % of a quarter
    weight), the feet's sink within 0.3 mm (the contact's impedance is chosen for it) and
    every joint torque within 0.1 N.m (a fifth of the largest, ~0.5 N.m).  The loads'
    split between the diagonals (the twist of a four-legged stance) and the feet's
    horizontal forces (internal forces, summing to 0) are statically indeterminate: set
    by the contacts' compliance and the settling, not by gravity alone; a 0.5 N internal
    force along a 0.13 m leg is 0.07 N.m at the hip.  Measured: loads 0.31 N, sink
    0.08 mm, torques 0.07 N.m."""
    with Plant(DEFAULT_URDF) as bullet, MujocoPlant(DEFAULT_URDF) as mj:
        stand(bullet), stand(mj)
        fb, fm = bullet.foot_forces(), mj.foot_forces()
        tb, tm = bullet.applied_torques(), mj.applied_torques()
        sink_b = {leg: ROBOT.foot_radius - z for leg, (_, _, z) in bullet.foot_positions_world().items()}
        sink_m = {leg: ROBOT.foot_radius - z for leg, (_, _, z) in mj.foot_positions_world().items()}
    assert sum(fm.values()) == pytest.approx(ROBOT.weight, rel=0.01)
    assert sum(fb.values()) == pytest.approx(ROBOT.weight, rel=0.01)
    for leg in LEGS:
        assert fm[leg] == pytest.approx(fb[leg], abs=0.5), (leg, fb, fm)
        assert tm[leg] == pytest.approx(tb[leg], abs=0.1), (leg, tb, tm)
        assert sink_m[leg] == pytest.approx(sink_b[leg], abs=3e-4), (sink_b, sink_m)
        assert sink_b[leg] > 0.0015


def test_the_model_has_the_urdfs_masses_inertias_joints_and_friction():
    with MujocoPlant(DEFAULT_URDF) as plant:
        m = plant.model
        name = lambda i: mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, i)  # noqa: E731
        masses = {name(i): m.body_mass[i] for i in range(1, m.nbody)}
        assert masses == pytest.approx(dict(ROBOT.link_masses))
        assert m.nq == 19 and m.nv == 18                      # a free trunk and twelve hinges
        assert sorted(m.body_inertia[1]) == pytest.approx(sorted([0.0123823, 0.0430907, 0.0540063]))
        assert m.body_ipos[1] == pytest.approx(ROBOT.trunk_com)
        for leg in LEGS:
            for kind_, jn in zip(("hip", "knee", "ankle"), ROBOT.joint_names[leg]):
                j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, jn)
                lim = ROBOT.limits[kind_]
                assert tuple(m.jnt_axis[j]) == (0.0, -1.0, 0.0)
                assert tuple(m.jnt_range[j]) == pytest.approx((lim.lower, lim.upper))
                assert m.dof_damping[m.jnt_dofadr[j]] == ROBOT.joint_damping
                assert m.dof_armature[m.jnt_dofadr[j]] == 0.0
        assert m.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
        assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST and m.opt.timestep == 1e-3
        stand(plant, 300)
        d = plant.data
        assert d.ncon >= 4           # (the four pads on the plane: PyBullet's product of the frictions)
        frictions = {round(float(d.contact.friction[i][0]), 12) for i in range(d.ncon)}
        assert frictions == {round(ROBOT.foot_contact["lateral_friction"] * terrain.GROUND_FRICTION, 12)}
        # the effort limit: set_torques clips, as the PyBullet plant does
        plant.set_torques({leg: (9.0, -9.0, 9.0) for leg in LEGS})
        assert plant.applied_torques()["LF"] == (5.0, -5.0, 5.0)
        plant.step()
        assert d.qfrc_applied[plant._dadr][:3].tolist() == [5.0, -5.0, -5.0]   # the ankle's sign (robot.py)


def test_the_pads_solref_is_its_frequency_and_damping_ratio():
    tc, zeta = contact_solref(5000.0, 100.0, ROBOT.total_mass / 4)
    w = math.sqrt(5000.0 / (ROBOT.total_mass / 4))
    assert zeta == pytest.approx(100.0 / (2 * math.sqrt(5000.0 * ROBOT.total_mass / 4)))
    assert 1 / (tc * zeta) == pytest.approx(w) and 0.6 < zeta < 0.7
    with pytest.raises(ValueError, match="stiffness"):
        contact_solref(0.0, 100.0, 1.0)


def test_the_trunk_reads_as_pybullets():
    q = np.array([0.9, 0.1, -0.3, 0.2])
    q /= np.linalg.norm(q)
    w, x, y, z = q
    assert _rpy(w, x, y, z) == pytest.approx(p.getEulerFromQuaternion([x, y, z, w]), abs=1e-12)
    with Plant(DEFAULT_URDF) as bullet, MujocoPlant(DEFAULT_URDF) as mj:
        for plant in (bullet, mj):
            plant.reset(start_pose())
            plant.set_external_force((0.0, 8.0, 0.0), (0.1, 0.0, 0.0))      # a yaw and a lateral push
            for _ in range(100):
                plant.step()
        tb, tm = bullet.trunk(), mj.trunk()
        assert tm.velocity[1] > 0.01 and tm.angular_velocity[2] > 0.01
        assert tm.velocity[1] == pytest.approx(tb.velocity[1], rel=0.15)
        assert tm.angular_velocity[2] == pytest.approx(tb.angular_velocity[2], rel=0.15)
        hb, hm = bullet.foot_positions_hip_frame(), mj.foot_positions_hip_frame()
        for leg in LEGS:                    # the same frames (0.1 s into the push: within 1 cm)
            assert hm[leg] == pytest.approx(hb[leg], abs=0.01)


# ------------------------------------------------------------------ state
def test_a_state_continues_exactly():
    with MujocoPlant(DEFAULT_URDF) as plant:
        stand(plant, 200)
        plant.set_torques({leg: (0.2, 0.4, 0.3) for leg in LEGS})
        state = plant.to_state()
        runs = []
        for _ in range(2):
            plant.from_state(state)
            for _ in range(100):
                plant.step()
            runs.append((plant.read_inputs(), plant.trunk(), plant.time))
        assert runs[0] == runs[1]
    with MujocoPlant(DEFAULT_URDF) as other:                          # another plant of the same parameters
        other.from_state(state)
        for _ in range(100):
            other.step()
        assert (other.read_inputs(), other.trunk(), other.time) == runs[0]


# ------------------------------------------------------------------ terrain
def test_flat_ground_is_the_plane_and_only_terrain_contacts_are_foot_force():
    with MujocoPlant(DEFAULT_URDF) as plant:
        assert len(plant.terrain_geoms) == 1 and ray_height(plant, 3.0, 1.0) == pytest.approx(0.0, abs=1e-12)
        stand(plant, 500)
        assert all(f > 5.0 for f in plant.foot_forces().values())
    with MujocoPlant(DEFAULT_URDF, fixed_base=True) as hanging:     # no terrain under the feet: nothing sensed
        hanging.reset(start_pose(), base_height=0.5)
        for _ in range(50):
            hanging.step()
        assert hanging.foot_forces() == {leg: 0.0 for leg in LEGS}
        assert hanging.trunk().position == pytest.approx((0.0, 0.0, 0.5))


def test_a_slope_tilts_gravity():
    t = kind("slope", angle_deg=5.0)
    with MujocoPlant(DEFAULT_URDF, terrain=t) as plant:
        assert tuple(plant.model.opt.gravity) == pytest.approx(terrain.gravity(t))
        stand(plant, 1500)
        # standing on the slope: the feet carry the weight's normal component, the trunk is pulled back
        assert sum(plant.foot_forces().values()) == pytest.approx(ROBOT.weight * math.cos(math.radians(5)), rel=0.02)


@pytest.mark.parametrize("t", [kind("step", height=0.02, position=0.5),
                               kind("step", height=0.02, position=0.5, direction="down"),
                               kind("stairs", rise=0.015, run=0.2, count=3, position=0.4),
                               kind("stairs", rise=0.015, run=0.2, count=3, position=0.4, direction="down")],
                         ids=["step-up", "step-down", "stairs-up", "stairs-down"])
def test_steps_and_stairs_are_where_ground_height_says(t):
    with MujocoPlant(DEFAULT_URDF, terrain=t) as plant:
        for x in (-0.3, 0.39, 0.45, 0.55, 0.65, 0.85, 1.5, 3.0):
            assert ray_height(plant, x, 2.0) == pytest.approx(terrain.ground_height(t, x), abs=1e-9), x
        stand(plant, 2000)                         # a start on a box (down) stands on it, sensed
        assert sum(plant.foot_forces().values()) == pytest.approx(ROBOT.weight, rel=0.02)
        assert plant.trunk().position[2] > terrain.start_height(t) + 0.12


def test_rough_ground_is_the_pybullet_plants_grid():
    t = kind("rough", height_range=0.01, cell=0.05, length=1.0, position=0.5, seed=7)
    rows = terrain.rough_heights(t)
    with MujocoPlant(DEFAULT_URDF, terrain=t) as plant:
        mid = len(rows[0]) // 2
        for i in (0, 5, 10, 19):                   # at the grid's vertices along the middle column
            assert ray_height(plant, 0.5 + i * 0.05, 0.0) == pytest.approx(rows[i][mid], abs=1e-6)
        for i, j in ((3, 4), (12, 40)):            # and off the middle (rows along x, columns along y)
            y = (j - (len(rows[0]) - 1) / 2) * 0.05
            assert ray_height(plant, 0.5 + i * 0.05, y) == pytest.approx(rows[i][j], abs=1e-6)
        assert ray_height(plant, 0.2) == pytest.approx(0.0, abs=1e-9)    # before the patch: the plane


def test_a_heightfield_from_a_file(tmp_path):
    grid = [[0.0, 0.01, 0.02], [0.03, 0.04, 0.05], [0.0, 0.0, 0.0], [0.02, 0.02, 0.02]]
    (tmp_path / "h.csv").write_text("\n".join(",".join(str(v * 100) for v in r) for r in grid))
    t = kind("heightfield", file=str(tmp_path / "h.csv"), scale=0.01, cell=0.1, position=1.0)
    with MujocoPlant(DEFAULT_URDF, terrain=t) as plant:
        assert ray_height(plant, 1.1, 0.0) == pytest.approx(0.04, abs=1e-6)     # row 1, middle column
        assert ray_height(plant, 1.1, -0.1) == pytest.approx(0.03, abs=1e-6)    # row 1, first column
        assert ray_height(plant, 1.25, 0.0) == pytest.approx(0.01, abs=1e-6)    # between rows 2 and 3
    with pytest.raises(terrain.TerrainError, match="no such file"):
        MujocoPlant(DEFAULT_URDF, terrain={**t, "file": str(tmp_path / "none.csv")})


# ------------------------------------------------------------------ pushes and payloads
def test_a_payload_adds_its_weight_to_the_feet_and_a_state_keeps_it():
    with MujocoPlant(DEFAULT_URDF) as plant:
        stand(plant, 200)
        plant.attach_payload(1.0, (0.0, 0.0, 0.05))
        assert plant.model.body_subtreemass[plant._trunk_id] == pytest.approx(ROBOT.total_mass + 1.0)
        for _ in range(1500):
            inputs = plant.read_inputs()
            plant.set_torques([tuple(20.0 * (a - b) - 0.1 * w for a, b, w in zip(start_pose()[leg], inp[1:4], inp[4:7]))
                               for leg, inp in zip(LEGS, inputs)])
            plant.step()
        assert sum(plant.foot_forces().values()) == pytest.approx(ROBOT.weight + 9.81, rel=0.03)
        state = plant.to_state()
        with pytest.raises(ValueError, match="mass"):
            plant.attach_payload(0.0)
    with MujocoPlant(DEFAULT_URDF) as other:
        other.from_state(state)
        assert other.model.body_subtreemass[other._trunk_id] == pytest.approx(ROBOT.total_mass + 1.0)


def test_a_push_in_the_trunk_frame_turns_with_the_trunk():
    with MujocoPlant(DEFAULT_URDF) as plant:
        plant.reset(start_pose(), base_height=0.5)
        a = plant._free_q
        plant.data.qpos[a + 3:a + 7] = (math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4))   # yaw 90 deg
        plant.model.opt.gravity[:] = 0.0
        plant.set_external_force((10.0, 0.0, 0.0), frame="trunk")
        for _ in range(50):
            plant.step()
        v = plant.trunk().velocity
        # the trunk's +x is the world's +y (the limp legs, pulled along, turn the trunk a little)
        assert v[1] > 0.05 and abs(v[0]) < 0.03 * v[1]
        plant.set_external_force(None)
        assert not plant.data.xfrc_applied.any()
        with pytest.raises(ValueError, match="frame"):
            plant.set_external_force((1.0, 0.0, 0.0), frame="hip")


# ------------------------------------------------------------------ the engine's choice
def test_the_engine_is_a_checked_scenario_value():
    assert ENGINES == ("pybullet", "mujoco")
    assert plant_class("mujoco") is MujocoPlant and plant_class("pybullet") is Plant
    assert Scenario.load(None, []).sim.engine == "pybullet"
    assert Scenario.load(None, ["sim.engine=mujoco"]).sim.engine == "mujoco"
    with pytest.raises(ScenarioError, match=r"sim\.engine = 'bullet' must be one of pybullet, mujoco"):
        Scenario.load(None, ["sim.engine=bullet"])
    with pytest.raises(ValueError, match="unknown physics engine 'ode'"):
        plant_class("ode")
    with pytest.raises(RuntimeError, match="no viewer"):
        MujocoPlant(DEFAULT_URDF, gui=True)


def test_cosim_walk_engine_names_a_bad_engine(tmp_path):
    r = subprocess.run([sys.executable, "-m", "cosim", "walk", "--engine", "havok", "--duration", "1",
                        "--quiet", "--out", str(tmp_path / "w")], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 3 and "sim.engine = 'havok'" in r.stdout + r.stderr
    r = subprocess.run([sys.executable, "-m", "cosim", "walk", "--engine", "mujoco", "--gif", "--duration", "1",
                        "--quiet", "--out", str(tmp_path / "g")], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 3 and "--gif needs sim.engine = 'pybullet'" in r.stdout + r.stderr


def test_a_20s_mujoco_walk_through_the_fmus_is_the_locked_diagonal_sequence_walk(tmp_path):
    r = subprocess.run([sys.executable, "-m", "cosim", "walk", "--engine", "mujoco", "--duration", "20",
                        "--quiet", "--out", str(tmp_path / "w")], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    s = json.loads((tmp_path / "w" / "summary.json").read_text())
    assert s["gait"] == "diagonal-sequence walk" and s["locked"], s["verdict"]
    assert s["liftoffs_by_unloading"] >= 0.8
    assert min(s["legs"][leg]["phase_coherence"] for leg in LEGS) >= 0.95
    assert s["mean_speed_mps"] > 0.05 and not s["fell"]


def test_a_mujoco_walk_with_a_push_and_a_payload_runs_and_is_pushed():
    base = run_walk(Scenario.load(None, ["sim.duration=12", "sim.engine=mujoco", "payload.mass=0.3"]),
                    backend="direct")
    push = run_walk(Scenario.load(None, ["sim.duration=12", "sim.engine=mujoco", "payload.mass=0.3",
                                         "push=[{time = 10, duration = 0.1, force = [0, 30, 0]}]"]), backend="direct")
    t = base.records["time"]
    before, during = np.searchsorted(t, 9.99), np.searchsorted(t, 10.08)
    assert push.records["y"][before] == base.records["y"][before]
    assert push.records["y"][during] - base.records["y"][during] > 0.002
    assert base.summary["status"] == "ok" and push.summary["pushes"][0]["impulse_Ns"] == pytest.approx(3.0)


def test_the_ssp_masters_take_the_mujoco_plant_fmu():
    """The SSP masters pack QuadrupedPlantMuJoCo.fmu for sim.engine = "mujoco" (its walk:
    tests/test_mujoco_plant_fmu.py); an engine without a plant FMU is named."""
    from cosim.build.fmus import plant_identifier
    from cosim.masters.ssp.pack import check_robot
    check_robot(Scenario.load(None, ["sim.engine=mujoco"]), "fmpy-ssp")
    assert plant_identifier("mujoco") == "QuadrupedPlantMuJoCo" and plant_identifier() == "QuadrupedPlant"
    with pytest.raises(ValueError, match="no plant FMU on the physics engine 'ode'"):
        plant_identifier("ode")

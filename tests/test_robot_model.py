"""Tests of cosim/robot/design.py: the named robot values and the URDF generated from them."""

import subprocess
import sys

import pybullet as p
import pytest

from cosim.plant.bullet_plant import Plant
from cosim.robot import DEFAULT_URDF, JOINT_KINDS, LEGS, load_robot
from cosim.robot.design import (
    PARAMETERS_BY_NAME,
    ROBOT_PARAMETERS,
    RobotValueError,
    defaults,
    generate_urdf,
    robot_values,
    trunk_inertia,
)

# a robot unlike the default in every value the co-simulation reads back
OTHER = {"hip_x": 0.15, "hip_y": 0.11, "hip_z": 0.005, "trunk_mass": 4.1, "trunk_lx": 0.33,
         "trunk_ly": 0.16, "trunk_lz": 0.06, "com_x": 0.012, "com_y": -0.004, "com_z": 0.003,
         "femur_mass": 0.12, "tibia_mass": 0.07, "metatarsus_mass": 0.045, "foot_mass": 0.05,
         "l1": 0.075, "l2": 0.085, "l3": 0.055, "foot_radius": 0.012, "foot_lateral_friction": 0.7,
         "foot_contact_stiffness": 8000.0, "foot_contact_damping": 120.0, "joint_effort": 4.0,
         "joint_damping": 0.01}


def test_default_urdf_file_is_the_generated_default():
    assert DEFAULT_URDF.read_text() == generate_urdf()
    assert generate_urdf(defaults()) == generate_urdf()


def test_cli_entry_prints_the_urdf():
    out = subprocess.run([sys.executable, "-m", "cosim.robot.design"], capture_output=True, text=True,
                         check=True).stdout
    assert out == generate_urdf()
    out = subprocess.run([sys.executable, "-m", "cosim.robot.design", "robot.hip_y=0.11"],
                         capture_output=True, text=True, check=True).stdout
    assert out == generate_urdf({"hip_y": 0.11}) != generate_urdf()
    bad = subprocess.run([sys.executable, "-m", "cosim.robot.design", "hip_y=-1"], capture_output=True, text=True)
    assert bad.returncode != 0 and "robot.hip_y" in bad.stderr


def test_parameter_table():
    names = [q.name for q in ROBOT_PARAMETERS]
    assert len(names) == len(set(names)) == len(PARAMETERS_BY_NAME)
    for needed in ("hip_x", "hip_y", "hip_z", "trunk_mass", "trunk_lx", "trunk_ly", "trunk_lz", "com_x",
                   "trunk_inertia_scale", "femur_mass", "tibia_mass", "metatarsus_mass", "foot_mass",
                   "l1", "l2", "l3", "foot_radius", "foot_lateral_friction", "foot_contact_stiffness",
                   "foot_contact_damping", "joint_effort", "joint_damping"):
        assert needed in PARAMETERS_BY_NAME
    for q in ROBOT_PARAMETERS:
        assert q.lo <= q.default <= q.hi and q.lo < q.hi, q.name
        assert q.unit and q.description, q.name
    robot_values(OTHER)     # the test robot is valid


def test_load_robot_reads_back_a_non_default_robot(tmp_path):
    path = tmp_path / "other.urdf"
    path.write_text(generate_urdf(OTHER))
    spec = load_robot(path)
    v = robot_values(OTHER)
    assert spec.l == pytest.approx((v["l1"], v["l2"], v["l3"]), abs=1e-12)
    leg = v["femur_mass"] + v["tibia_mass"] + v["metatarsus_mass"] + v["foot_mass"]
    assert spec.trunk_mass == pytest.approx(v["trunk_mass"], abs=1e-12)
    assert spec.leg_mass == pytest.approx(leg, abs=1e-12)
    assert spec.total_mass == pytest.approx(v["trunk_mass"] + 4 * leg, abs=1e-12)
    assert spec.link_masses["RH_tibia"] == pytest.approx(v["tibia_mass"], abs=1e-12)
    sx = {"LF": 1, "RF": 1, "LH": -1, "RH": -1}
    sy = {"LF": 1, "RF": -1, "LH": 1, "RH": -1}
    for name in LEGS:
        assert spec.hip_positions[name] == pytest.approx(
            (sx[name] * v["hip_x"], sy[name] * v["hip_y"], v["hip_z"]), abs=1e-12)
    assert spec.trunk_com == pytest.approx((v["com_x"], v["com_y"], v["com_z"]), abs=1e-12)
    assert spec.trunk_size == pytest.approx((v["trunk_lx"], v["trunk_ly"], v["trunk_lz"]), abs=1e-12)
    assert spec.foot_radius == pytest.approx(v["foot_radius"], abs=1e-12)
    assert spec.effort_limits == (4.0, 4.0, 4.0)
    assert spec.joint_damping == 0.01
    assert spec.foot_contact["lateral_friction"] == 0.7
    assert spec.foot_contact["stiffness"] == 8000.0 and spec.foot_contact["damping"] == 120.0


def test_pybullet_simulates_the_generated_values(tmp_path):
    """What PyBullet holds after loading (masses, inertia, contact, joint damping) is the values'."""
    path = tmp_path / "other.urdf"
    path.write_text(generate_urdf(OTHER))
    v = robot_values(OTHER)
    with Plant(urdf=path) as plant:
        cid, rid = plant.client, plant.robot
        base = p.getDynamicsInfo(rid, -1, physicsClientId=cid)
        assert base[0] == pytest.approx(v["trunk_mass"], rel=1e-12)
        assert base[2] == pytest.approx(trunk_inertia(v)[2], rel=1e-5)   # URDF keeps 6 digits
        assert base[3] == pytest.approx((v["com_x"], v["com_y"], v["com_z"]), abs=1e-7)
        infos = [p.getJointInfo(rid, i, physicsClientId=cid) for i in range(p.getNumJoints(rid, physicsClientId=cid))]
        by_name = {info[12].decode(): i for i, info in enumerate(infos)}      # child link -> index
        joints = {info[1].decode(): info for info in infos}
        foot = p.getDynamicsInfo(rid, by_name["LH_foot"], physicsClientId=cid)
        assert foot[0] == pytest.approx(v["foot_mass"], rel=1e-12)
        assert foot[1] == pytest.approx(v["foot_lateral_friction"], rel=1e-6)
        assert foot[9] == pytest.approx(v["foot_contact_stiffness"], rel=1e-6)
        assert foot[8] == pytest.approx(v["foot_contact_damping"], rel=1e-6)
        for name in (f"RF_{k}" for k in JOINT_KINDS):
            info = joints[name]
            assert info[6] == pytest.approx(v["joint_damping"], rel=1e-9), name
            assert info[10] == v["joint_effort"]


def test_trunk_inertia_derivation():
    v = robot_values({"trunk_pod_mass_share": 0.0})
    m, lx, lz = v["trunk_mass"], v["trunk_lx"], v["trunk_lz"]
    ly = v["trunk_ly"] - 2 * v["trunk_pod_ly"]       # massless pods: the core box alone
    assert trunk_inertia(v)[2] == pytest.approx(
        (m * (ly**2 + lz**2) / 12, m * (lx**2 + lz**2) / 12, m * (lx**2 + ly**2) / 12), rel=1e-12)
    base = trunk_inertia(robot_values())[2]
    # the default pods raise the roll inertia 2.5-fold over the core box with the whole mass
    assert base[0] / (m * (0.12**2 + 0.05**2) / 12) == pytest.approx(2.5, abs=0.01)
    scaled = trunk_inertia(robot_values({"trunk_inertia_scale": 1.5}))[2]
    assert scaled == pytest.approx(tuple(1.5 * i for i in base), rel=1e-12)


@pytest.mark.parametrize("values, match", [
    ({"femur_mass": -0.1}, r"robot\.femur_mass = -0\.1 kg is outside its range"),
    ({"hip_y": 0.5}, r"robot\.hip_y = 0\.5 m is outside its range \[0\.03, 0\.3\]"),
    ({"trunk_mass": float("nan")}, r"robot\.trunk_mass .* not a finite number"),
    ({"l1": "long"}, r"robot\.l1 = 'long' is not a finite number"),
    ({"l2": True}, r"robot\.l2 = True is not a finite number"),
    ({"hip_w": 0.1}, r"unknown robot value robot\.hip_w"),
    ({"l3": 0.03, "foot_radius": 0.025}, r"robot\.l3 = 0\.03 m is too short for robot\.foot_radius"),
    ({"trunk_pod_ly": 0.1}, r"robot\.trunk_pod_ly = 0\.1 m: two pods leave no core"),
    ({"com_x": 0.1, "trunk_lx": 0.15}, r"robot\.com_x = 0\.1 m lies outside the trunk"),
])
def test_bad_values_name_the_value(values, match):
    with pytest.raises(RobotValueError, match=match):
        generate_urdf(values)


def _knee_speed_after_coasting(tmp_path, damping):
    """Knee speed [rad/s] after 20 ms with zero torque, from 5 rad/s, trunk fixed."""
    path = tmp_path / f"damping_{damping}.urdf"
    path.write_text(generate_urdf({"joint_damping": damping}))
    with Plant(urdf=path, fixed_base=True) as plant:
        plant.reset({leg: (0.0, 2.0, 2.0) for leg in LEGS})
        knee = plant._joint_ids[1]
        p.resetJointState(plant.robot, knee, -1.2, 5.0, physicsClientId=plant.client)
        for _ in range(20):
            plant.set_torques([(0.0, 0.0, 0.0)] * 4)
            plant.step()
        return p.getJointState(plant.robot, knee, physicsClientId=plant.client)[1]


def test_joint_damping_acts_in_the_plant(tmp_path):
    """robot.joint_damping is not overridden by the plant: a damped knee coasts to a slower speed."""
    free, damped = _knee_speed_after_coasting(tmp_path, 0.0), _knee_speed_after_coasting(tmp_path, 0.05)
    assert abs(damped) < 0.8 * abs(free)


def test_the_urdf_carries_the_derived_trunk_tensor():
    """Every trunk, the default too, gets the tensor of its shapes (trunk_inertia)."""
    import xml.etree.ElementTree as ET

    def tensor(values):
        root = ET.fromstring(generate_urdf(values))
        el = root.find("link[@name='trunk']/inertial/inertia")
        return tuple(float(el.get(k)) for k in ("ixx", "iyy", "izz"))

    for values in (None, {"trunk_mass": 3.2}, {"trunk_inertia_scale": 1.001}):
        assert tensor(values) == pytest.approx(trunk_inertia(robot_values(values))[2], rel=1e-5)


# ------------------------------------------------------------------ runs use the scenario's robot
def _scenario(*overrides, urdf=None):
    from cosim.scenario.model import Scenario
    return Scenario.load(None, ["sim.duration=0.05", "sim.settle=0.05", *overrides], urdf)


def test_a_walk_simulates_and_writes_the_scenarios_robot(tmp_path):
    from cosim.masters.native import run_walk
    from cosim.output.results import write_all

    res = run_walk(_scenario("robot.hip_y=0.11", "robot.l1=0.075"), backend="direct")
    assert res.urdf.read_text() == generate_urdf({"hip_y": 0.11, "l1": 0.075})
    spec = load_robot(res.urdf)
    assert spec.hip_positions["RH"] == pytest.approx((-robot_values()["hip_x"], -0.11, -0.01), abs=1e-10)
    assert spec.l[0] == 0.075
    write_all(tmp_path, res, plots=False)
    assert (tmp_path / "robot.urdf").read_text() == res.urdf.read_text()
    default = run_walk(_scenario(), backend="direct")
    assert default.urdf == DEFAULT_URDF.resolve()


def test_explicit_urdf_and_robot_values_conflict(tmp_path):
    from cosim.masters.native import run_walk
    from cosim.scenario.model import ScenarioError

    path = tmp_path / "mine.urdf"
    path.write_text(generate_urdf({"foot_mass": 0.07}))
    assert load_robot(run_walk(_scenario(urdf=path), backend="direct").urdf).link_masses["LF_foot"] == 0.07
    with pytest.raises(ScenarioError, match=r"--urdf .*mine\.urdf and robot\.hip_x = 0\.15 conflict"):
        _scenario("robot.hip_x=0.15", urdf=path)


def test_ssp_masters_refuse_a_non_default_robot(tmp_path):
    from cosim.masters.ssp import run_walk_ssp, write_ssp
    from cosim.scenario.model import ScenarioError

    sc = _scenario("robot.trunk_mass=3.5")
    with pytest.raises(ScenarioError, match=r"robot\.trunk_mass = 3\.5 needs --master native"):
        run_walk_ssp(sc, master="fmpy-ssp")
    with pytest.raises(ScenarioError, match=r"robot\.trunk_mass = 3\.5 needs --master native"):
        write_ssp(sc, tmp_path)

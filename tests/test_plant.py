"""Tests of the robot (urdf/quadruped.urdf, cosim.plant.urdf), the foot force sensor model
(cosim.plant.sensor) and the PyBullet plant (cosim.plant.bullet_plant).  Real PyBullet physics, no mocks."""

import math
import xml.etree.ElementTree as ET

import numpy as np
import pybullet as p
import pytest

from cosim.plant.bullet_plant import LEGS, Plant, controller_to_joint, general_fk, joint_to_controller, torque_to_joint
from cosim.plant.sensor import ForceSensor, SensorParams
from cosim.robot import DEFAULT_URDF, load_robot
from lc_core import kinematics

SPEC = load_robot()
L = SPEC.l
KP, KD = 6.0, 0.08          # the controller's default PD gains (lc_core.params)


def nominal_theta(x=0.0, depth=0.16):
    """Pantograph pose with the foot at (x, depth) in the hip frame."""
    th, _ = kinematics.inverse((x, depth), (0.0, 0.0), *L)
    return th


def pd_torques(plant, ref, Kp=KP, Kd=KD):
    legs = plant.read_legs()
    return {leg: kinematics.pd_torque((Kp,) * 3, (Kd,) * 3, ref[leg], (0.0, 0.0, 0.0),
                                      legs[leg][0], legs[leg][1]) for leg in LEGS}


def run_pd(plant, ref, n, **kw):
    for _ in range(n):
        plant.set_torques(pd_torques(plant, ref, **kw))
        plant.step()


def random_theta(rng, pantograph=False):
    """Random controller angles whose joint angles lie within the URDF limits."""
    lim = [SPEC.limits[k] for k in ("hip", "knee", "ankle")]
    q = [rng.uniform(lm.lower, lm.upper) for lm in lim]
    th = joint_to_controller(q, (0.0, 0.0, 0.0))[0]
    if pantograph:
        th = (th[0], th[1], th[1])
    return th


@pytest.fixture
def plant():
    with Plant(DEFAULT_URDF) as pl:
        yield pl


@pytest.fixture
def hanging():
    """The robot with its trunk fixed in the air (useFixedBase)."""
    with Plant(DEFAULT_URDF, fixed_base=True) as pl:
        yield pl


# ------------------------------------------------------------------ geometry
def test_robot_geometry_from_urdf():
    assert DEFAULT_URDF.is_file()
    from lc_core import interface
    assert SPEC.legs == LEGS == interface.LEGS     # robot.py repeats the legs for the plant FMU's bundle
    assert SPEC.l == pytest.approx((0.07, 0.08, 0.05), abs=1e-12)
    assert SPEC.total_mass == pytest.approx(4.52, abs=0.005)
    # chi_hat = 10 N is 0.90 of a quarter of the weight, the locked walk's ratio
    assert 10.0 / (SPEC.weight / 4) == pytest.approx(0.90, abs=0.005)
    assert 0.0 < SPEC.trunk_mass < SPEC.total_mass
    assert SPEC.trunk_mass + 4 * SPEC.leg_mass == pytest.approx(SPEC.total_mass, abs=1e-12)
    assert SPEC.foot_radius > 0
    # hips at the four corners, symmetric
    hx = {leg: SPEC.hip_positions[leg] for leg in LEGS}
    assert hx["LF"][0] > 0 and hx["LH"][0] < 0 and hx["LF"][1] > 0 and hx["RF"][1] < 0
    for a, b in (("LF", "RF"), ("LH", "RH")):
        assert hx[a][0] == hx[b][0] and hx[a][1] == -hx[b][1] and hx[a][2] == hx[b][2]
    for a, b in (("LF", "LH"), ("RF", "RH")):
        assert hx[a][0] == -hx[b][0]
    assert SPEC.effort_limits == (5.0, 5.0, 5.0)


def test_robot_reads_lengths_from_joint_origins(tmp_path):
    """The lengths really come from the URDF's joint origins (edit one, read it back)."""
    tree = ET.parse(DEFAULT_URDF)
    for j in tree.getroot().findall("joint"):
        if j.get("name").endswith("_knee"):
            j.find("origin").set("xyz", "0 0 -0.09")
    path = tmp_path / "long_femur.urdf"
    tree.write(path)
    assert load_robot(path).l == pytest.approx((0.09, 0.08, 0.05), abs=1e-12)


def test_urdf_mass_and_inertia_equal_pybullet(plant):
    """Total mass of the URDF == sum of getDynamicsInfo masses; inertias from the file."""
    cid, rid = plant.client, plant.robot
    n = p.getNumJoints(rid, physicsClientId=cid)
    masses = [p.getDynamicsInfo(rid, i, physicsClientId=cid)[0] for i in range(-1, n)]
    assert sum(masses) == pytest.approx(SPEC.total_mass, rel=1e-12)
    links = {ln.get("name"): ln for ln in ET.parse(DEFAULT_URDF).getroot().findall("link")}
    names = {-1: "trunk"}
    for i in range(n):
        names[i] = p.getJointInfo(rid, i, physicsClientId=cid)[12].decode()
    for i, name in names.items():
        inertia = links[name].find("inertial/inertia")
        want = [float(inertia.get(k)) for k in ("ixx", "iyy", "izz")]
        got = p.getDynamicsInfo(rid, i, physicsClientId=cid)[2]
        assert got == pytest.approx(want, rel=1e-9), name


# ------------------------------------------------------------------ mapping
def test_mapping_round_trip():
    rng = np.random.default_rng(1)
    for _ in range(100):
        th = tuple(rng.uniform(-3, 3, 3))
        dth = tuple(rng.uniform(-10, 10, 3))
        q = controller_to_joint(th)
        # the joint speeds that correspond to dth: dq = (dth1, dth2, -dth3)
        dq = (dth[0], dth[1], -dth[2])
        th2, dth2 = joint_to_controller(q, dq)
        assert th2 == pytest.approx(th, abs=1e-14)
        assert dth2 == pytest.approx(dth, abs=1e-14)
        assert joint_to_controller(controller_to_joint(th), (0, 0, 0))[0] == pytest.approx(th, abs=1e-14)
        tau = tuple(rng.uniform(-5, 5, 3))
        tq = torque_to_joint(tau)
        # equal power in both conventions
        assert np.dot(tau, dth) == pytest.approx(np.dot(tq, dq), abs=1e-12)
        assert torque_to_joint(tq) == pytest.approx(tau, abs=0)
    # array forms agree with the tuple forms
    TH = rng.uniform(-3, 3, (4, 3))
    Q = controller_to_joint(TH)
    assert np.allclose(Q, [controller_to_joint(tuple(r)) for r in TH], atol=0)
    TH2, _ = joint_to_controller(Q, np.zeros((4, 3)))
    assert np.allclose(TH2, TH, atol=1e-14)
    # explicit values of the documented mapping
    assert controller_to_joint((0.3, math.pi, math.pi)) == pytest.approx((0.3, 0.0, 0.0))
    assert controller_to_joint((0.0, 2.0, 1.0)) == pytest.approx((0.0, 2.0 - math.pi, math.pi - 1.0))
    assert torque_to_joint((1.0, 2.0, 3.0)) == (1.0, 2.0, -3.0)


def test_general_fk_is_controller_fk_with_pantograph():
    rng = np.random.default_rng(2)
    for _ in range(100):
        t1, t2 = rng.uniform(-1.2, 1.2), rng.uniform(0.4, math.pi - 0.1)
        assert general_fk((t1, t2, t2), L) == pytest.approx(kinematics.forward(t1, t2, *L), abs=1e-15)


def test_foot_position_in_pybullet_equals_fk(hanging):
    """Random joint angles within the limits, set with resetJointState: the foot position
    PyBullet computes, in the hip frame, equals the FK (general, and the controller's for
    theta3 = theta2).  PyBullet stores the URDF's geometry and returns link states in
    single precision (0.075 m is kept as 0.07500000298 m), so the agreement is ~1e-8 m."""
    rng = np.random.default_rng(3)
    tol = 1e-7
    for pantograph in (False, True):
        for _ in range(25):
            theta = {leg: random_theta(rng, pantograph) for leg in LEGS}
            hanging.reset(theta, base_height=0.3)
            feet = hanging.foot_positions_hip_frame()
            legs = hanging.read_legs()
            for leg in LEGS:
                assert legs[leg][0] == pytest.approx(theta[leg], abs=1e-12)
                assert feet[leg] == pytest.approx(general_fk(theta[leg], L), abs=tol)
                if pantograph:
                    th1, th2, _ = theta[leg]
                    assert feet[leg] == pytest.approx(kinematics.forward(th1, th2, *L), abs=tol)


def test_zero_joint_angles_hang_straight_and_positive_q_turns_forward(hanging):
    """q = 0: the leg hangs straight down, foot at depth l1 + l2 + l3; a positive joint
    angle (here of the hip) turns the leg towards +x."""
    straight = {leg: joint_to_controller((0.0, 0.0, 0.0), (0, 0, 0))[0] for leg in LEGS}
    hanging.reset(straight, base_height=0.5, tolerance=1.0)     # q = 0 is outside the knee limits
    for x, y in hanging.foot_positions_hip_frame().values():
        assert (x, y) == pytest.approx((0.0, sum(L)), abs=1e-7)
    bent = {leg: joint_to_controller((0.3, 0.0, 0.0), (0, 0, 0))[0] for leg in LEGS}
    hanging.reset(bent, base_height=0.5, tolerance=1.0)
    for x, _y in hanging.foot_positions_hip_frame().values():
        assert x == pytest.approx(sum(L) * math.sin(0.3), abs=1e-7) and x > 0


# ------------------------------------------------------------------ torque sign
@pytest.mark.parametrize("j", [0, 1, 2])
def test_positive_torque_accelerates_theta_positively(hanging, j):
    theta = {leg: nominal_theta() for leg in LEGS}

    def dtheta_after(tau_j, n=5):
        hanging.reset(theta, base_height=1.0)
        tau = [0.0, 0.0, 0.0]
        tau[j] = tau_j
        hanging.set_torques({leg: tuple(tau) for leg in LEGS})
        for _ in range(n):
            hanging.step()
        return {leg: v[1][j] for leg, v in hanging.read_legs().items()}

    base = dtheta_after(0.0)          # gravity alone
    pushed = dtheta_after(0.2)
    for leg in LEGS:
        assert pushed[leg] - base[leg] > 0.1, (leg, j)
    neg = dtheta_after(-0.2)
    for leg in LEGS:
        assert neg[leg] - base[leg] < -0.1, (leg, j)


def test_torques_are_clipped_to_effort_limits(hanging):
    theta = {leg: nominal_theta() for leg in LEGS}

    def speeds(tau):
        hanging.reset(theta, base_height=1.0)
        hanging.set_torques(tau)
        applied = hanging.applied_torques()
        hanging.step()
        return applied, hanging.read_legs_array()[1]

    big = {leg: (100.0, -100.0, 100.0) for leg in LEGS}
    limit = {leg: (5.0, -5.0, 5.0) for leg in LEGS}
    applied, d_big = speeds(big)
    assert applied == {leg: (5.0, -5.0, 5.0) for leg in LEGS}
    _, d_lim = speeds(limit)
    assert np.array_equal(d_big, d_lim)
    with pytest.raises(ValueError):
        hanging.set_torques({leg: (math.nan, 0.0, 0.0) for leg in LEGS})
    with pytest.raises(KeyError):
        hanging.set_torques({"LF": (0.0, 0.0, 0.0)})


# ------------------------------------------------------------------ plant basics
def test_reset_places_lowest_foot_on_ground_level_and_at_rest(plant):
    theta = {leg: nominal_theta() for leg in LEGS}
    theta["LH"] = nominal_theta(0.02, 0.14)           # one foot higher
    h = plant.reset(theta)
    zs = {leg: pos[2] - SPEC.foot_radius for leg, pos in plant.foot_positions_world().items()}
    assert min(zs.values()) == pytest.approx(0.0, abs=1e-6)
    assert zs["LH"] == pytest.approx(0.02, abs=1e-6)
    tr = plant.trunk()
    assert tr.position == pytest.approx((0.0, 0.0, h), abs=1e-7)     # PyBullet stores float32
    assert tr.rpy == pytest.approx((0, 0, 0), abs=1e-12)
    assert tr.velocity == pytest.approx((0, 0, 0), abs=0) and tr.angular_velocity == pytest.approx((0, 0, 0), abs=0)
    # the trunk height follows from the geometry: hip depth H + foot radius - hip offset
    assert h == pytest.approx(0.16 + SPEC.foot_radius - SPEC.hip_positions["LF"][2], abs=1e-6)
    legs = plant.read_legs()
    assert all(legs[leg][2] == 0.0 for leg in LEGS)
    assert all(legs[leg][1] == (0.0, 0.0, 0.0) for leg in LEGS)
    with pytest.raises(ValueError):
        plant.reset({leg: (0.0, math.pi, math.pi) for leg in LEGS})   # knee straight: outside limits


def test_step_timing_and_arguments():
    with Plant(DEFAULT_URDF, comm_step=2e-3, substeps=4) as pl:
        assert pl.dt == pytest.approx(5e-4)
        assert p.getPhysicsEngineParameters(physicsClientId=pl.client)["fixedTimeStep"] == pytest.approx(5e-4)
        pl.reset({leg: nominal_theta() for leg in LEGS})
        for _ in range(3):
            pl.step()
        assert pl.time == pytest.approx(6e-3)
    with pytest.raises(ValueError):
        Plant(DEFAULT_URDF, comm_step=0.0)
    with pytest.raises(ValueError):
        Plant(DEFAULT_URDF, substeps=0)


def test_plants_coexist_and_close():
    a, b = Plant(DEFAULT_URDF), Plant(DEFAULT_URDF)
    try:
        assert a.client != b.client
        theta = {leg: nominal_theta() for leg in LEGS}
        ha = a.reset(theta)
        b.reset(theta, base_height=0.5)
        for _ in range(50):
            a.step()
        assert b.trunk().position[2] == pytest.approx(0.5, abs=1e-12)   # b did not move
        assert b.time == 0.0 and a.time == pytest.approx(0.05)
        assert a.trunk().position[2] < ha - 1e-4                         # a sank into its feet
    finally:
        a.close()
        b.close()
    assert a.client == -1
    a.close()                                                            # idempotent


def test_gui_without_display_raises(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    if not __import__("sys").platform.startswith("linux"):
        pytest.skip("display check is Linux-specific")
    with pytest.raises(RuntimeError, match="display"):
        Plant(DEFAULT_URDF, gui=True)


def test_camera_image(plant):
    plant.reset({leg: nominal_theta() for leg in LEGS})
    img = plant.camera_image(64, 48)
    assert img.shape == (48, 64, 3) and img.dtype == np.uint8
    assert img.std() > 5        # not a blank picture


def test_read_legs_array_matches_read_legs(plant):
    plant.reset({leg: nominal_theta(0.01 * k, 0.15) for k, leg in enumerate(LEGS)})
    run_pd(plant, {leg: nominal_theta() for leg in LEGS}, 30)
    legs = plant.read_legs()
    th, dth, f = plant.read_legs_array()
    for k, leg in enumerate(LEGS):
        assert tuple(th[k]) == pytest.approx(legs[leg][0], abs=1e-15)
        assert tuple(dth[k]) == pytest.approx(legs[leg][1], abs=1e-15)
        assert f[k] == legs[leg][2]


# ------------------------------------------------------------------ foot force sensor (unit)
def test_sensor_step_response_time_constant():
    tau, dt = 0.01, 1e-3
    s = ForceSensor(filter_tau=tau, release_floor=0.5, dt=dt)
    ys = [s.update(10.0, True) for _ in range(50)]
    for n, y in enumerate(ys, start=1):
        assert y == pytest.approx(10.0 * (1.0 - math.exp(-n * dt / tau)), rel=1e-12)
    assert ys[9] == pytest.approx(10.0 * (1 - math.exp(-1)), rel=1e-12)      # 63 % at t = tau


def test_sensor_filter_off_passes_input():
    s = ForceSensor(filter_tau=0.0, release_floor=0.5, dt=1e-3)
    assert s.update(7.25, True) == 7.25
    assert s.update(3.0, True) == 3.0
    assert s.update(0.0, False) == 0.0


def test_sensor_contact_reads_positive_immediately():
    s = ForceSensor(filter_tau=0.05, release_floor=0.5, dt=1e-3)
    assert s.update(0.0, False) == 0.0
    assert s.update(1e-3, True) > 0.0          # a light touch, heavily filtered: still > 0
    s.reset()
    assert s.value == 0.0
    assert s.update(0.0, True) > 0.0           # contact flagged with zero mean force
    s.reset()
    # light contact below the release floor stays > 0 while the contact lasts
    for _ in range(200):
        assert s.update(0.1, True) > 0.0


def test_sensor_release_to_exact_zero():
    tau, dt, floor = 0.005, 1e-3, 0.5
    s = ForceSensor(filter_tau=tau, release_floor=floor, dt=dt)
    for _ in range(100):
        s.update(10.0, True)
    assert s.value == pytest.approx(10.0, rel=1e-6)
    out = [s.update(0.0, False) for _ in range(100)]
    n_zero = next(i for i, y in enumerate(out) if y == 0.0)
    # decays as exp(-t/tau) until below the floor, then exactly 0 for good
    for i in range(n_zero):
        assert out[i] == pytest.approx(s_value_decay(10.0, i + 1, dt, tau), rel=1e-6) and out[i] >= floor
    assert s_value_decay(10.0, n_zero + 1, dt, tau) < floor
    assert all(y == 0.0 for y in out[n_zero:])
    assert n_zero == math.floor(tau * math.log(10.0 / floor) / dt)
    assert s.update(2.0, True) > 0.0            # and a new contact reads > 0 at once


def s_value_decay(y0, n, dt, tau):
    return y0 * math.exp(-n * dt / tau)


def test_sensor_params_defaults_and_checks():
    sp = SensorParams()
    assert sp.filter_tau == pytest.approx(0.0205, abs=1e-4) and sp.release_floor == 0.5
    for bad in (dict(filter_tau=-1.0), dict(release_floor=-0.1), dict(filter_tau=math.inf)):
        with pytest.raises(ValueError):
            SensorParams(**bad)
    with pytest.raises(ValueError):
        ForceSensor(dt=0.0)
    s = ForceSensor.from_params(SensorParams(0.02, 1.0), 2e-3)
    assert (s.filter_tau, s.release_floor, s.dt) == (0.02, 1.0, 2e-3)


# ------------------------------------------------------------------ foot force in the plant
@pytest.mark.parametrize("substeps", [1, 2])
def test_standing_robot_feet_carry_its_weight(substeps):
    with Plant(DEFAULT_URDF, substeps=substeps) as pl:
        ref = {leg: nominal_theta() for leg in LEGS}
        pl.reset(ref)
        run_pd(pl, ref, 1500)
        f = pl.foot_forces()
        mg = SPEC.total_mass * 9.81
        assert sum(f.values()) == pytest.approx(mg, rel=0.05)
        assert all(v > 0.0 for v in f.values())
        # each leg carries about a quarter of the weight
        assert all(abs(v - mg / 4) < 0.15 * mg / 4 for v in f.values())
        # vertical equilibrium (a slow, weakly damped fore-aft sway of ~1 cm/s may remain
        # after 1.5 s with the soft Kp = 6 legs), no roll, little pitch
        tr = pl.trunk()
        assert abs(tr.velocity[2]) < 2e-3 and abs(tr.rpy[0]) < 1e-3 and abs(tr.rpy[1]) < 0.02


def test_falling_robot_reads_zero_then_touchdown_reads_positive(plant):
    ref = {leg: nominal_theta() for leg in LEGS}
    h = plant.reset(ref)
    plant.reset(ref, base_height=h + 0.01)           # 1 cm above the ground
    touched = None
    for k in range(200):
        plant.set_torques(pd_torques(plant, ref))
        plant.step()
        raw = plant.raw_foot_forces()
        f = plant.foot_forces()
        for leg in LEGS:
            if raw[leg][1]:
                assert f[leg] > 0.0                  # contact -> f_n > 0 in the same step
            else:
                assert f[leg] == 0.0                 # no contact yet -> exactly 0
        if touched is None and any(c for _, c in raw.values()):
            touched = k
    # free fall over 1 cm takes sqrt(2 * 0.01 / 9.81) = 45 ms
    assert touched is not None and 35 <= touched <= 60


def test_lifted_foot_reads_exactly_zero(plant):
    ref = {leg: nominal_theta() for leg in LEGS}
    plant.reset(ref)
    run_pd(plant, ref, 500)
    assert all(v > 0 for v in plant.foot_forces().values())
    # hold the trunk where it stands, then lift LF by 4 cm
    cid = plant.client
    pos, orn = p.getBasePositionAndOrientation(plant.robot, physicsClientId=cid)
    p.createConstraint(plant.robot, -1, -1, -1, p.JOINT_FIXED, [0, 0, 0], [0, 0, 0], pos,
                       childFrameOrientation=orn, physicsClientId=cid)
    lifted = dict(ref, LF=nominal_theta(0.0, 0.12))
    n_air = None
    for k in range(150):
        plant.set_torques(pd_torques(plant, lifted))
        plant.step()
        raw, f = plant.raw_foot_forces()["LF"], plant.foot_forces()["LF"]
        if not raw[1] and f == 0.0 and n_air is None:
            n_air = k
        if n_air is not None:
            assert f == 0.0 and not raw[1]
    # the filter's tail decays from about W/4 to the release floor: tau ln(W/4 / floor), + 25 steps
    sp = SensorParams()
    assert n_air is not None and n_air < 25 + 1000 * sp.filter_tau * math.log(SPEC.weight / 4 / sp.release_floor)
    z = plant.foot_positions_world()["LF"][2] - SPEC.foot_radius
    assert z > 0.02
    others = plant.foot_forces()
    assert all(others[leg] > 0 for leg in ("RF", "LH", "RH"))

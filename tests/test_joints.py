"""The joint modes' analysis (cosim.joints): the discrete loop against the closed forms, the
inertias against the URDF's masses (PyBullet's mass matrix), and the command."""

import math

import numpy as np
import pytest

from cosim.analysis import joints
from cosim.cli import main
from cosim.robot import defaults, load_robot, urdf_for
from cosim.scenario.model import Scenario

H = 0.001


def test_zoh_of_a_double_integrator_is_the_closed_form():
    A, B = joints.discrete_plant(2e-4, 0.0, H)
    assert np.allclose(A, [[1, H], [0, 1]], rtol=0, atol=1e-15)
    assert np.allclose(B, [[H * H / (2 * 2e-4)], [H / 2e-4]], rtol=1e-12)


def test_zoh_with_damping_is_the_closed_form():
    i, c = 2e-4, 0.05
    A, B = joints.discrete_plant(i, c, H)
    e = math.exp(-c * H / i)
    assert A[1, 1] == pytest.approx(e, rel=1e-12)
    assert A[0, 1] == pytest.approx(i / c * (1 - e), rel=1e-12)
    assert B[1, 0] == pytest.approx((1 - e) / c, rel=1e-12)


@pytest.mark.parametrize("a, b, expected", [(0.1, 1.9, True), (0.1, 2.05, False), (0.5, 0.2, False),
                                            (0.3, 0.2, True)])
def test_sampled_pd_edge_without_delay(a, b, expected):
    """ZOH, PD on 1/(I s^2): stable iff Kd h / I < 2 and Kp h^2 / I < 2 Kd h / I (Jury)."""
    i = 1e-4
    assert joints.stable(i, 0.0, a * i / H ** 2, b * i / H, H) is expected


@pytest.mark.parametrize("b, expected", [(0.9, True), (1.1, False)])
def test_one_step_of_delay_halves_the_derivative_edge(b, expected):
    """u_k = -Kd v_{k-1}: z^2 - z + Kd h / I = 0, stable iff Kd h / I < 1 (a small Kp beside it)."""
    i = 1e-4
    assert joints.stable(i, 0.0, 1e-4 * i / H ** 2, b * i / H, H, delay=1) is expected
    assert joints.stable(i, 0.0, 1e-4 * i / H ** 2, b * i / H, H, delay=0)


@pytest.mark.parametrize("ratio, substeps, expected", [(1.9, 1, True), (2.1, 1, False), (2.1, 2, True)])
def test_pybullets_explicit_damping_edge(ratio, substeps, expected):
    """PyBullet's joint damping acts on the speed of each physics step: c dt / I < 2."""
    i = 1e-4
    kp, kd = 1e-3, 1e-5
    assert joints.stable(i, ratio * i / H, kp, kd, H, substeps=substeps) is expected
    assert joints.stable(i, ratio * i / H, kp, kd, H)               # the continuous damping never is


def test_max_delay_and_gain_margin_agree():
    i, kp, kd = 3e-4, 10.0, 0.05
    d = joints.max_delay([i], 0.0, kp, kd, H)
    assert d >= 0
    assert joints.stable(i, 0.0, kp, kd, H, d) and not joints.stable(i, 0.0, kp, kd, H, d + 1)
    g = joints.gain_margin(i, 0.0, kp, kd, H, 0)
    assert joints.stable(i, 0.0, 0.99 * g * kp, 0.99 * g * kd, H)
    assert not joints.stable(i, 0.0, 1.01 * g * kp, 1.01 * g * kd, H)


def _ankle_inertia(v):
    """The metatarsus (rod, centre at l3/2) and the foot (sphere at l3) about the ankle's axis."""
    from cosim.robot.urdf_writer import METATARSUS_RADIUS

    m, l3, mf, r = v["metatarsus_mass"], v["l3"], v["foot_mass"], v["foot_radius"]
    rod = m * (3 * METATARSUS_RADIUS ** 2 + l3 ** 2) / 12 + m * (l3 / 2) ** 2
    return rod + 2 * mf * r * r / 5 + mf * l3 ** 2


@pytest.mark.parametrize("armature", [0.0, 1e-3])
def test_the_mass_matrix_is_the_urdfs(armature):
    v = {**defaults(), "joint_armature": armature}
    urdf = urdf_for({"joint_armature": armature})
    poses = joints.workspace_poses(Scenario.load(None, []).controller, load_robot().l)
    Ms = joints.mass_matrices(urdf, poses)
    for M in Ms:
        assert np.allclose(M, M.T)
        assert np.all(np.linalg.eigvalsh(M) > 0)
        # the ankle with the others locked: the distal segments about its axis, whatever the pose
        assert M[2, 2] == pytest.approx(_ankle_inertia(v) + armature, rel=1e-5)
    assert len({round(M[0, 0], 9) for M in Ms}) > 1          # the hip's depends on the pose


def test_statics_joints_prints_every_mode(capsys):
    assert main(["statics", "--joints", "--set", "robot.joint_damping=0.05"]) == 0
    out = capsys.readouterr().out
    for support in ("swing", "stance"):
        for mode in (*joints.JOINT_MODES, "leg"):
            assert f"{support} {mode}" in out
    assert "joint damping 0.05" in out

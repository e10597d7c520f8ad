"""The joint modes of a leg under the controller's sampled PD law: inertia, natural frequency,
damping ratio, and the stability of the discrete loop with steps of delay.

    cosim statics --joints [--scenario F] [--set NAME=VALUE ...] [--delay-steps D]

The PD law (eq. 4.12) is computed at the communication points t_k = k h and its torque held
over [t_k, t_k + h] (a zero-order hold); a latency of d steps (sim.actuation_delay +
sim.joint_state_delay, or a Jacobi host's one step) makes the torque over [t_k, t_k + h] the
law of the joint state of t_{k-d}.  The model, stated so it can be checked:
- the leg's joint-space inertia M(theta) (3 x 3, the controller's joint order) is PyBullet's
  mass matrix of the URDF's links (calculateMassMatrix with the trunk fixed: a swing leg),
  over the leg's workspace: the foot on a grid of the stance line and of the swing's height
  (x in +-(L_str/2 + 1 cm), depth H - h_tc - 5 mm .. H + 1 cm), theta3 = theta2;
  a stance leg adds a quarter of the trunk's mass at the hip, m J^T J (J the foot's
  Jacobian relative to the hip), the trunk moving with the hip;
- each joint j alone is the plant 1 / (I s^2 + c s) (c: robot.joint_damping), I between
  the joint's inertia with the other joints free, 1 / (M^-1)_jj (the lightest: the
  stability edge), and with them locked, M_jj (the heaviest: the slowest, least damped);
  omega_n = sqrt(Kp / I), zeta = (Kd + c) / (2 sqrt(Kp I));
- "leg": the three joints together, the 3-DOF plant M q'' + c q' = tau at the worst pose,
  the three PD loops closed at once;
- the continuous plant is discretized exactly (ZOH at h: the matrix exponential); the closed loop
  x_{k+1} = A x_k + B u_{k-d}, u_k = -(Kp, Kd) x_k is stable when every pole lies inside the
  unit circle; a mode holds d steps when it is stable with every delay up to d, and its gain
  margin at d is the factor on (Kp, Kd) at which a pole reaches the unit circle.
Gravity, Coriolis terms and the contacts are left out: they are slow next to these modes.
PyBullet's joint damping is an explicit force at the physics step (measured: a joint whose
c dt / I > 2 blows up), so the simulated damping is itself sampled, at the physics step
comm_step / plant.substeps, but on the current speed, without the latency.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cosim.plant.urdf import LEGS, controller_to_joint, general_fk, load_robot
from lc_core import kinematics

JOINT_MODES = ("hip", "knee", "ankle")
MAX_DELAY_STEPS = 20          # the largest delay searched
GRID = (9, 7)                 # foot positions along x and in depth
STANCE_TRUNK_SHARE = 0.25     # of the trunk's mass moving with a stance leg's hip


@dataclass(frozen=True)
class JointLoop:
    """One joint mode's figures: inertia range [kg m^2], natural frequency range [Hz],
    damping ratio range, the largest delay it holds [steps] and its gain margins."""
    mode: str
    inertia: tuple                # (lightest, heaviest) over the workspace
    frequency_hz: tuple           # (at the heaviest, at the lightest)
    damping_ratio: tuple          # (at the heaviest, at the lightest)
    kd_h_over_i: float            # Kd h / I at the lightest
    max_delay_steps: int          # -1: unstable without delay
    gain_margin: tuple            # the factor on (Kp, Kd) at delays 0, 1, 2, 3 steps
    max_delay_simulated: int      # max_delay_steps with PyBullet's integration (euler_plant)


# ---------------------------------------------------------------- the inertias
def workspace_poses(controller, l, grid=GRID):
    """[(theta1, theta2, theta3)] of the foot on a grid of the stance line and the swing's
    height (controller values beta, L_str, H, h_tc; segment lengths l)."""
    xs = np.linspace(-controller.L_str / 2 - 0.01, controller.L_str / 2 + 0.01, grid[0])
    ys = np.linspace(controller.H - controller.h_tc - 0.005, controller.H + 0.01, grid[1])
    poses = []
    for x in xs:
        for y in ys:
            r, _, _ = kinematics.clamp_to_workspace((float(x), float(y)), (0.0, 0.0), *l)
            poses.append(kinematics.inverse(r, (0.0, 0.0), *l)[0])
    return poses


def mass_matrices(urdf, poses, armature=(0.0, 0.0, 0.0)):
    """The swing leg's joint-space inertia M(theta) [kg m^2] (controller joint order and
    signs) at each pose, PyBullet's mass matrix of the URDF with the trunk fixed; armature
    (per joint, kg m^2) added to the diagonal (a rotor's reflected inertia)."""
    import pybullet as p

    spec = load_robot(urdf)
    cid = p.connect(p.DIRECT)
    try:
        body = p.loadURDF(str(urdf), [0, 0, 1], useFixedBase=True, flags=p.URDF_USE_INERTIA_FROM_FILE,
                          physicsClientId=cid)
        names = [p.getJointInfo(body, i, physicsClientId=cid)[1].decode()
                 for i in range(p.getNumJoints(body, physicsClientId=cid))]
        movable = [i for i in range(len(names))
                   if p.getJointInfo(body, i, physicsClientId=cid)[2] != p.JOINT_FIXED]
        leg = [movable.index(names.index(n)) for n in spec.joint_names[LEGS[0]]]
        sign = np.diag([1.0, 1.0, -1.0])                 # controller <-> URDF (ankle reversed)
        out = []
        for theta in poses:
            q = [0.0] * len(movable)
            for k, qk in zip(leg, controller_to_joint(theta)):
                q[k] = float(qk)
            m = np.array(p.calculateMassMatrix(body, q, physicsClientId=cid))[np.ix_(leg, leg)]
            out.append(sign @ m @ sign + np.diag(armature))
        return out
    finally:
        p.disconnect(physicsClientId=cid)


def foot_jacobian(theta, l, eps=1e-7):
    """d(foot x, y)/d(theta1, theta2, theta3) [m/rad] in the hip frame (central differences)."""
    jac = np.zeros((2, 3))
    for j in range(3):
        hi, lo = list(theta), list(theta)
        hi[j] += eps
        lo[j] -= eps
        jac[:, j] = (np.array(general_fk(hi, l)) - np.array(general_fk(lo, l))) / (2 * eps)
    return jac


def stance_matrices(swing, poses, l, hip_mass):
    """The stance leg's joint-space inertia: the swing leg's plus hip_mass [kg] moving with
    the hip over the pinned foot, m J^T J."""
    return [m + hip_mass * foot_jacobian(theta, l).T @ foot_jacobian(theta, l) for m, theta in zip(swing, poses)]


# ---------------------------------------------------------------- the discrete loop
def expm(a, terms=24):
    """The matrix exponential e^a (scaling and squaring of the Taylor series: exact to
    rounding for the small, well-scaled matrices of these loops)."""
    norm = np.max(np.sum(np.abs(a), axis=1))
    squarings = max(0, int(math.ceil(math.log2(norm / 0.5)))) if norm > 0.5 else 0
    a = a / 2.0 ** squarings
    out = term = np.eye(a.shape[0])
    for k in range(1, terms):
        term = term @ a / k
        out = out + term
    for _ in range(squarings):
        out = out @ out
    return out


def discrete_plant(M, c, h):
    """(A, B) of M q'' + c q' = tau, state (q, dq), exact zero-order hold over h."""
    M = np.atleast_2d(M)
    n = M.shape[0]
    Minv = np.linalg.inv(M)
    a = np.zeros((2 * n, 2 * n))
    a[:n, n:] = np.eye(n)
    a[n:, n:] = -c * Minv
    b = np.zeros((2 * n, n))
    b[n:, :] = Minv
    big = np.zeros((3 * n, 3 * n))
    big[:2 * n, :2 * n] = a
    big[:2 * n, 2 * n:] = b
    e = expm(big * h)
    return e[:2 * n, :2 * n], e[:2 * n, 2 * n:]


def euler_plant(M, c, h, substeps=1):
    """(A, B) of M q'' + c q' = tau as PyBullet integrates it: `substeps` semi-implicit Euler
    steps of h / substeps, the damping explicit on the speed at each, tau held over h."""
    M = np.atleast_2d(M)
    n = M.shape[0]
    dt = h / substeps
    Minv = np.linalg.inv(M)
    damp = np.eye(n) - dt * c * Minv
    E = np.block([[np.eye(n), dt * damp], [np.zeros((n, n)), damp]])
    F = np.vstack([dt * dt * Minv, dt * Minv])
    A, B = np.eye(2 * n), np.zeros((2 * n, n))
    for _ in range(substeps):
        A, B = E @ A, E @ B + F
    return A, B


def closed_loop_poles(M, c, Kp, Kd, h, delay=0, substeps=0):
    """The poles of the sampled PD loop with `delay` steps: x_{k+1} = A x_k + B u_{k-delay},
    u_k = -(Kp q_k + Kd dq_k) (Kp, Kd per joint); the plant exact (substeps 0: a real
    robot) or PyBullet's (substeps >= 1: euler_plant)."""
    A, B = discrete_plant(M, c, h) if substeps == 0 else euler_plant(M, c, h, substeps)
    n = B.shape[1]
    K = np.hstack([np.diag(np.atleast_1d(Kp)), np.diag(np.atleast_1d(Kd))])
    if delay == 0:
        return np.linalg.eigvals(A - B @ K)
    size = 2 * n + n * delay                      # (x_k, u_{k-1}, ..., u_{k-delay})
    T = np.zeros((size, size))
    T[:2 * n, :2 * n] = A
    T[:2 * n, size - n:] = B                      # u_{k-delay} acts now
    T[2 * n:2 * n + n, :2 * n] = -K               # u_k enters the buffer
    for i in range(1, delay):
        T[2 * n + i * n:2 * n + (i + 1) * n, 2 * n + (i - 1) * n:2 * n + i * n] = np.eye(n)
    return np.linalg.eigvals(T)


def stable(M, c, Kp, Kd, h, delay=0, substeps=0):
    """Whether every pole of the loop lies inside the unit circle."""
    return bool(np.max(np.abs(closed_loop_poles(M, c, Kp, Kd, h, delay, substeps))) < 1.0)


def max_delay(Ms, c, Kp, Kd, h, limit=MAX_DELAY_STEPS, substeps=0):
    """The largest d such that the loop is stable at every M of Ms with every delay 0..d
    (-1: unstable without delay)."""
    for d in range(limit + 1):
        if not all(stable(M, c, Kp, Kd, h, d, substeps) for M in Ms):
            return d - 1
    return limit


def gain_margin(M, c, Kp, Kd, h, delay=0, hi=1000.0):
    """The factor g on (Kp, Kd) at which the loop turns unstable (bisection; 0 if it is
    unstable at g = 1, hi if it is stable there)."""
    Kp, Kd = np.atleast_1d(Kp), np.atleast_1d(Kd)
    if not stable(M, c, Kp, Kd, h, delay):
        return 0.0
    if stable(M, c, hi * Kp, hi * Kd, h, delay):
        return hi
    lo = 1.0
    while hi / lo > 1.001:
        g = math.sqrt(lo * hi)
        lo, hi = (g, hi) if stable(M, c, g * Kp, g * Kd, h, delay) else (lo, g)
    return lo


def joint_loop(mode, light, heavy, c, Kp, Kd, h, substeps):
    """A JointLoop of one joint: inertias `light` (others free) and `heavy` (others locked)
    over the workspace."""
    i_lo, i_hi = min(light), max(heavy)
    return JointLoop(
        mode=mode, inertia=(i_lo, i_hi),
        frequency_hz=tuple(math.sqrt(Kp / i) / (2 * math.pi) for i in (i_hi, i_lo)),
        damping_ratio=tuple((Kd + c) / (2 * math.sqrt(Kp * i)) for i in (i_hi, i_lo)),
        kd_h_over_i=Kd * h / i_lo,
        max_delay_steps=max_delay([i_lo, i_hi], c, Kp, Kd, h),
        gain_margin=tuple(gain_margin(i_lo, c, Kp, Kd, h, d) for d in range(4)),
        max_delay_simulated=max_delay([i_lo, i_hi], c, Kp, Kd, h, substeps=substeps))


def leg_loop(Ms, c, Kp, Kd, h, substeps, name="leg"):
    """The three joints together (3-DOF): the largest delay held at every pose and the
    gain margins at the pose of the smallest."""
    worst = min(Ms, key=lambda M: gain_margin(M, c, Kp, Kd, h, 1))
    eig = np.linalg.eigvalsh(worst)
    return JointLoop(mode=name, inertia=(float(eig.min()), float(eig.max())), frequency_hz=(math.nan, math.nan),
                     damping_ratio=(math.nan, math.nan), kd_h_over_i=math.nan,
                     max_delay_steps=max_delay(Ms, c, Kp, Kd, h),
                     gain_margin=tuple(gain_margin(worst, c, Kp, Kd, h, d) for d in range(4)),
                     max_delay_simulated=max_delay(Ms, c, Kp, Kd, h, substeps=substeps))


def joint_report(scenario, armature=(0.0, 0.0, 0.0)):
    """{"swing": [JointLoop x 3 + leg], "stance": [...]} of the (resolved) scenario's LF leg."""
    spec = scenario.robot_spec
    urdf = spec.urdf
    ctrl = scenario.controllers["LF"]
    poses = workspace_poses(ctrl, spec.l)
    swing = mass_matrices(urdf, poses, armature)
    stance = stance_matrices(swing, poses, spec.l, STANCE_TRUNK_SHARE * spec.trunk_mass)
    h, c, n = scenario.comm_step, spec.joint_damping, scenario.plant.substeps
    out = {}
    for name, Ms in (("swing", swing), ("stance", stance)):
        inv = [np.linalg.inv(M) for M in Ms]
        rows = [joint_loop(mode, [1.0 / mi[j, j] for mi in inv], [M[j, j] for M in Ms], c, ctrl.Kp[j], ctrl.Kd[j],
                           h, n) for j, mode in enumerate(JOINT_MODES)]
        rows.append(leg_loop(Ms, c, np.array(ctrl.Kp), np.array(ctrl.Kd), h, n))
        out[name] = rows
    return out


def format_report(report, scenario) -> str:
    """The table `cosim statics --joints` prints."""
    c = scenario.controllers["LF"]
    spec = scenario.robot_spec
    h = scenario.comm_step
    lines = [f"h = {h * 1000:g} ms, Kp = {', '.join(f'{k:g}' for k in c.Kp)} N.m/rad, "
             f"Kd = {', '.join(f'{k:g}' for k in c.Kd)} N.m.s/rad, joint damping {spec.joint_damping:g} N.m.s/rad; "
             f"the loop's delay in steps: 0 native, +1 a Jacobi host, + actuation and joint-state delays",
             f"{'mode':<14}{'I [kg m^2]':>22}{'f_n [Hz]':>14}{'zeta':>12}{'Kd h/I':>8}{'holds':>7}"
             f"{'(sim)':>6}   gain margin at 0 / 1 / 2 / 3 steps"]
    for name, rows in report.items():
        for r in rows:
            f = ("" if math.isnan(r.frequency_hz[0]) else f"{r.frequency_hz[0]:.0f}-{r.frequency_hz[1]:.0f}")
            z = ("" if math.isnan(r.damping_ratio[0]) else f"{r.damping_ratio[0]:.2f}-{r.damping_ratio[1]:.2f}")
            k = "" if math.isnan(r.kd_h_over_i) else f"{r.kd_h_over_i:.2f}"
            held, sim = ("none" if d < 0 else f"{d}" for d in (r.max_delay_steps, r.max_delay_simulated))
            gm = " / ".join(f"{g:.2f}" for g in r.gain_margin)
            lines.append(f"{name + ' ' + r.mode:<14}{r.inertia[0]:>10.3g} - {r.inertia[1]:<9.3g}{f:>14}{z:>12}"
                         f"{k:>8}{held:>7}{sim:>6}   {gm}")
    return "\n".join(lines)

"""The fixed parameter set and the helpers of the leg controller core's tests (tests/test_core_*.py).

References: the seed (Section 4.4, Appendix C) and the readings in docs/controller.md.  The tests use
a fixed parameter set (SEED below, the seed's own trajectory values where it gives them),
not the FMU's defaults, which are tuned for the robot and may change:
beta = 0.75, T_sw = 0.25 s, L_str = 0.06 m, H = 0.16 m, dy_AEP = 5 mm, h_tc = 2 cm,
l = (70, 80, 50) mm.
"""

import math

from lc_core import DEFAULTS, LegController
from lc_core import kinematics as K
from lc_core import oscillator as O

SEED = {"beta": 0.75, "T_sw": 0.25, "L_str": 0.06, "H": 0.16, "dy_AEP": 0.005, "h_tc": 0.02,
        "a1": 0.25, "a_td": 0.1, "a_m": 0.2, "a_d": 0.7, "kappa": 0.01, "chi_hat": 10.0,
        "l[1]": 0.07, "l[2]": 0.08, "l[3]": 0.05, "Kp[1]": 6.0, "Kp[2]": 6.0, "Kp[3]": 6.0,
        "Kd[1]": 0.08, "Kd[2]": 0.08, "Kd[3]": 0.08}
P = {**DEFAULTS, **SEED}
L = (P["l[1]"], P["l[2]"], P["l[3]"])
A = L[0] + L[2]
BETA, T_SW, L_STR, H, DY = P["beta"], P["T_sw"], P["L_str"], P["H"], P["dy_AEP"]
PHI_AEP = 2.0 * math.pi * (1.0 - BETA)            # eq. 4.2
W_HAT = 2.0 * math.pi * (1.0 - BETA) / T_SW       # eq. 4.1
PH_ST = 2.0 * math.pi - PHI_AEP                   # C.20
R_AEP = (L_STR / 2.0, H - DY)                     # eqs. 4.5, 4.6
V_ST_X = -L_STR * (1.0 - BETA) / (BETA * T_SW)    # eq. 4.11
TWO_PI = 2.0 * math.pi


# ------------------------------------------------------------------ helpers

def theta_at(r, l=L):
    """Joint angles whose FK is r (IK at rest)."""
    return K.inverse(r, (0.0, 0.0), *l)[0]


def make_leg(r_foot=R_AEP, stance=True, phi_start=None, f_n=20.0, **params):
    """A controller reset at t = 0, its foot measured at r_foot and its trajectory taken from
    there: in stance the plan from r_foot as r_TD at phi~_0 = phi_start - phi_AEP (at the
    default phi_start = phi_AEP what a touchdown at r_foot plans), in swing from r_foot as
    r_LO at rest.  reset() starts from the parameters only (LegController.start_foot); the
    trajectory from r_foot is then put in through the controller's state (to_state /
    from_state, which restores a plan or a lift-off point as it is given), with reset()'s
    handling of a target out of reach (reported once, as it starts).  r_foot=None: reset()'s
    own start, the foot measured at its start point."""
    p = {**SEED, **params}
    p["stance_start"] = stance
    p["phi_start"] = ((O.phi_AEP(p.get("beta", BETA)) if stance else 0.0) if phi_start is None
                      else phi_start)
    lc = LegController(p)
    r = lc.start_foot() if r_foot is None else r_foot
    lc.set_inputs(f_n=f_n, theta=theta_at(r, lc.l), dtheta=(0.0, 0.0, 0.0))
    lc.reset(0.0)
    if r_foot is not None:
        s = lc.to_state()
        if stance:
            s["plan"] = {"r_TD": list(r_foot), "ph0": lc.plan.ph0}
        else:
            s["r_LO"], s["v_LO"] = list(r_foot), [0.0, 0.0]
        s["clamped"] = False
        lc.events.clear()
        lc.from_state(s)
    return lc


def run_until(lc, cond, h, max_steps=10 ** 6):
    n = 0
    while not cond(lc):
        lc.step(lc.t, h)
        n += 1
        assert n < max_steps, "condition never reached"
    return n


def lift_off(h=1e-4, phi_lo=4.0, h_stance=1e-3):
    """A leg that touched down at the AEP, stanced to phi_lo (steps h_stance) and just
    lifted off (a step h).

    Returns (lc, r_before, v_before): the desired position and speed just before the
    lift-off step.  At phi_lo = 4.0 rad the stance foot moves at (v_st,x, v_y > 0).
    """
    lc = make_leg()
    run_until(lc, lambda c: c.phi >= phi_lo, h_stance)
    r_before, v_before = lc.r_ref, lc.v_ref
    lc.set_inputs(f_n=0.0)
    lc.step(lc.t, h)
    assert not lc.stance
    return lc, r_before, v_before


def central_difference(xs, h):
    return [(xs[k + 1] - xs[k - 1]) / (2.0 * h) for k in range(1, len(xs) - 1)]


def check_speed_against_fd(rs, vs, phis, corners, h, dphi, smooth_tol, corner_tol):
    """Central differences of rs[k] equal vs[k] (both components).  Where the speed
    profile has a corner (a jump of the acceleration) the central difference is only
    first order: points within 3 phase steps dphi of a corner get corner_tol."""
    for i in range(2):
        fd = central_difference([r[i] for r in rs], h)
        for k, d in enumerate(fd, start=1):
            near = any(abs(phis[k] - c) <= 3 * dphi for c in corners)
            tol = corner_tol if near else smooth_tol
            assert abs(d - vs[k][i]) < tol, (i, k, phis[k], d, vs[k][i])
        assert max(abs(v[i]) for v in vs) > 0.004  # not a trivial comparison

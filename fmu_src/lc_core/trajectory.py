"""Foot trajectories of the swing and stance phases (seed, Appendix C.1-C.2, eqs. C.1-C.34).

Positions in the hip frame (x forward, y down) [m]; speeds are time derivatives [m/s].

Swing (C.1-C.18), corrected where the printed text is wrong (docs/controller.md):
- C.9 / C.14: the printed max(((phi1 - phi)/phi1) v_LO, 0) is 0 for the (negative)
  stance speed at lift-off and breaks the speed continuity C.1 demands.  Implemented:
  p_dot = max((phi1 - phi)/phi1, 0) v_LO, which fades the lift-off speed linearly to 0
  at phi1 = a1 phi_AEP.
- C.11: q_x = dx - p_x (printed "dx - p").

Stance (C.19-C.34):
- C.31/C.32 are printed twice; they are implemented once.  k is not a free parameter:
  k = (1 - kappa) / (-ln kappa) is the integral of C.33's exponential tail (0.215 for
  kappa = 0.01, the seed's value), and with it r_st,y reaches r_PEP,y = H exactly.
- Reading of b_x: b_x = L_str / phi~_st as printed (C.29).  The stance speed is then
  exactly eq. 4.11 and C.23's v_PEP,x, and the stroke is (1 - a_td/2) L_str: the x end
  point r_PEP,x = r_TD,x - L_str of C.22 is reached only to within a_td L_str / 2.
- C.28 (phi~_n, the phase where the foot passes under the hip) has no real solution for
  r_TD,x <= 0, and a_d phi~_n passes phi~_st when the foot passes under the hip late.
  Fallback: phi~_n = a_td phi~_st for r_TD,x <= 0, and phi~_n is clamped to phi~_st for a
  later crossing, so that always 0 < phi~_m < phi~_d < phi~_st.  Both branches of C.28
  are used as printed wherever they have a solution (the second one gives phi~_n < a_td
  phi~_st for 0 < 2 r_TD,x <= b_x phi~_td).
- The integrals C.30 and C.34 run from the touchdown time.  With omega = omega_hat
  constant in stance (eq. 4.7) they are exact in closed form in the phase.  A stance
  that starts at a phase phi~_0 > 0 (a controller initialised mid-stance) integrates
  from phi~_0: C.28 and C.32 are then solved over [phi~_0, phi~_st]; for phi~_0 = 0
  they are the printed equations.
"""

import math

from .oscillator import TWO_PI


def start_point(stance, phi_start, beta, L_str, H):
    """The foot's position at the start phase on the nominal trajectory, from the parameters
    only: where the controller starts (LegController.reset) and where the native master
    places the foot (cosim.scenario.model.Scenario.start_foot).

    In stance (phi_start in [phi_AEP, 2 pi]) the point of the nominal stance line, x from
    L_str/2 at touchdown (phi_AEP) to -L_str/2 at 2 pi, y = H:
    x = L_str/2 - L_str (phi_start - phi_AEP) / (2 pi - phi_AEP), computed in the start
    fraction s = phi_start / (2 pi) as x = L_str/2 - L_str (s - (1 - beta)) / beta (with
    phi_AEP = 2 pi (1 - beta) the same value; this form gives the scenarios' start fractions
    the floats the placement computed from them before it called this function); in swing
    the PEP (-L_str/2, H)."""
    if stance:
        s = phi_start / TWO_PI
        return (L_str / 2.0 - L_str * (s - (1.0 - beta)) / beta, H)
    return (-L_str / 2.0, H)

# ---------------------------------------------------------------- swing (C.1-C.18)

def c_x(xi):
    """Cycloid x profile, C.7: xi - sin(2 pi xi) / (2 pi)."""
    return xi - math.sin(TWO_PI * xi) / TWO_PI


def c_y(xi):
    """Cycloid y profile, C.8: 1 - cos(2 pi xi)."""
    return 1.0 - math.cos(TWO_PI * xi)


def fade(phi, phi1):
    """The factor of C.9/C.14 (corrected reading): max((phi1 - phi)/phi1, 0)."""
    return max((phi1 - phi) / phi1, 0.0)


def fade_integral(phi, phi1):
    """Integral of fade() over [0, phi] with respect to the phase."""
    u = min(phi, phi1)
    return u - u * u / (2.0 * phi1)


def swing_p_increment(phi_a, phi_b, omega, phi1, v_LO):
    """Exact increment of p = (p_x, p_y) (C.10, C.15) while the phase moves phi_a -> phi_b.

    p_dot = fade(phi) v_LO and dphi/dt = omega, so dp = v_LO / omega * d(fade_integral).
    """
    if omega <= 0.0 or phi_b <= phi_a:
        return 0.0, 0.0
    ub, ua = min(phi_b, phi1), min(phi_a, phi1)       # fade_integral at phi_b and phi_a
    g = ((ub - ub * ub / (2.0 * phi1)) - (ua - ua * ua / (2.0 * phi1))) / omega
    return v_LO[0] * g, v_LO[1] * g


def swing_reference(phi, omega, p, r_LO, v_LO, r_AEP, phi_AEP, a1, h_tc):
    """Swing position and speed (C.2-C.18) at phase phi.

    p is the integral (p_x, p_y) of C.10/C.15 accumulated since lift-off, omega the
    current phase rate (0 when the phase is frozen at phi_AEP).
    Boundary conditions (C.1): r(0) = r_LO, v(0) = v_LO, r(phi_AEP) = r_AEP, v(phi_AEP) = 0;
    the foot rises h_tc above the straight line r_LO -> r_AEP halfway (c_y = 2 at tau = 1/2).
    """
    tau = min(phi / phi_AEP, 1.0)                    # C.2
    dtau = omega / phi_AEP if phi < phi_AEP else 0.0  # C.3, 0 once frozen
    phi1 = a1 * phi_AEP                              # C.6
    f = max((phi1 - phi) / phi1, 0.0)                # fade()
    a = TWO_PI * tau
    sin_a = math.sin(a)
    cx, cy = tau - sin_a / TWO_PI, 1.0 - math.cos(a)  # c_x(tau), c_y(tau): C.7, C.8
    dx = r_AEP[0] - r_LO[0]                          # C.4
    dy = r_AEP[1] - r_LO[1]                          # C.5
    pdx, pdy = f * v_LO[0], f * v_LO[1]              # C.9, C.14 (corrected)
    if dtau == 0.0:
        pdx = pdy = 0.0
    qx = dx - p[0]                                   # C.11 (corrected)
    qy = dy - p[1]                                   # C.16
    rx = r_LO[0] + qx * cx + p[0]                                            # C.12
    vx = qx * dtau * cy + pdx * (1.0 - cx)                                   # C.13
    ry = r_LO[1] - 0.5 * h_tc * cy + qy * cx + p[1]                          # C.17
    vy = -math.pi * h_tc * dtau * sin_a + qy * dtau * cy + pdy * (1.0 - cx)  # C.18
    return (rx, ry), (vx, vy)


# ---------------------------------------------------------------- stance (C.19-C.34)

def nu_x_integral(ph, b_x, ph_td):
    """X(ph) = integral of nu_x (C.29) over [0, ph] (the x displacement, C.30)."""
    if ph <= ph_td:
        return -b_x * ph * ph / (2.0 * ph_td)
    return -b_x * (ph - 0.5 * ph_td)


def nu_x(ph, b_x, ph_td):
    """C.29: nu_x = -ph b_x / ph_td during the initial acceleration, -b_x after."""
    return -b_x * ph / ph_td if ph < ph_td else -b_x


def solve_nu_x_integral(X, b_x, ph_td):
    """Inverse of nu_x_integral for X <= 0: the phase at which the displacement is X."""
    D = -X
    if D <= 0.0:
        return 0.0
    if D <= 0.5 * b_x * ph_td:
        return math.sqrt(2.0 * ph_td * D / b_x)     # C.28, second branch
    return D / b_x + 0.5 * ph_td                     # C.28, first branch


def phi_n(r_TDx, ph0, b_x, ph_td, ph_st):
    """phi~_n of C.28: the phase where r_st,x = 0, starting from r_TD,x at phase ph0.

    For ph0 = 0 this is C.28 (both branches).  Fallback (see the module docstring):
    ph_td for r_TD,x <= 0 (no real solution) and for a crossing at phase 0 (r_TD,x so small,
    a few subnormals, that C.28's root rounds to 0: phi~_m = a_m phi~_n would be 0, which
    C.25 and C.33 divide by), ph_st for a crossing later than ph_st.
    Returns (phi_n, clamped).
    """
    if not r_TDx > 0.0:
        return ph_td, True
    ph = solve_nu_x_integral(nu_x_integral(ph0, b_x, ph_td) - r_TDx, b_x, ph_td)
    if not ph > 0.0:
        return ph_td, True
    if ph > ph_st:
        return ph_st, True
    return ph, False


def nu_y_shape(ph, ph_m, ph_d, ph_st, kappa, lk=None):
    """C.33 divided by b_y: ramp to 1 over [0, ph_m], 1 until ph_d, then exp decay to kappa.
    (lk = ln kappa may be passed precomputed.)"""
    if ph < ph_m:
        return ph / ph_m
    if ph < ph_d:
        return 1.0
    if lk is None:
        lk = math.log(kappa)
    return math.exp(lk * (ph - ph_d) / (ph_st - ph_d))


def nu_y_shape_integral(ph, ph_m, ph_d, ph_st, kappa, lk=None):
    """Integral of nu_y_shape over [0, ph]; its value at ph_st is the denominator of C.32."""
    if ph <= ph_m:
        return ph * ph / (2.0 * ph_m)
    if ph <= ph_d:
        return 0.5 * ph_m + (ph - ph_m)
    span = ph_st - ph_d
    if lk is None:
        lk = math.log(kappa)
    return 0.5 * ph_m + (ph_d - ph_m) + span / lk * (math.exp(lk * (ph - ph_d) / span) - 1.0)


class StancePlan:
    """The stance trajectory fixed at touchdown (C.19-C.34).

    r_TD is the (measured) foot position at touchdown, ph0 the stance phase phi~ at which
    it was taken (0 at a real touchdown).  Evaluate with reference(ph, omega).
    """

    def __init__(self, r_TD, ph0, phi_AEP, L_str, H, a_td, a_m, a_d, kappa):
        self.r_TD = (float(r_TD[0]), float(r_TD[1]))
        self.ph0 = float(ph0)
        ph_st = TWO_PI - phi_AEP                                  # C.20
        self.ph_st = ph_st
        self.ph_td = a_td * ph_st                                 # C.24
        self.b_x = L_str / ph_st                                  # C.29 (reading: as printed)
        self.ph_n, self.clamped = phi_n(self.r_TD[0], self.ph0, self.b_x, self.ph_td, ph_st)
        self.ph_m = a_m * self.ph_n                               # C.25
        self.ph_d = a_d * self.ph_n                               # C.26
        self.kappa = kappa
        self.r_PEP = (self.r_TD[0] - L_str, H)                    # C.23
        dy = H - self.r_TD[1]                                     # C.31
        denom = (nu_y_shape_integral(ph_st, self.ph_m, self.ph_d, ph_st, kappa)
                 - nu_y_shape_integral(self.ph0, self.ph_m, self.ph_d, ph_st, kappa))
        # C.32 (for ph0 = 0); a stance started frozen at 2 pi has no phase left to move in y
        self.b_y = dy / denom if denom > 1e-12 else 0.0
        # constants of reference(), evaluated once per stance
        self._lk = lk = math.log(kappa)
        self._X0 = nu_x_integral(self.ph0, self.b_x, self.ph_td)
        self._I0 = nu_y_shape_integral(self.ph0, self.ph_m, self.ph_d, ph_st, kappa, lk)
        # the subexpressions of nu_x_integral, nu_x, nu_y_shape_integral and nu_y_shape that do
        # not depend on the phase, each computed as those functions compute it
        self._neg_b_x = -self.b_x
        self._two_ph_td = 2.0 * self.ph_td
        self._half_ph_td = 0.5 * self.ph_td
        self._two_ph_m = 2.0 * self.ph_m
        self._half_ph_m = 0.5 * self.ph_m
        self._I_d = 0.5 * self.ph_m + (self.ph_d - self.ph_m)
        self._span = ph_st - self.ph_d
        self._span_lk = self._span / lk

    def reference(self, ph, omega):
        """Stance position and speed at stance phase ph = phi - phi_AEP (C.19), C.29-C.34.

        omega is the current phase rate (omega_hat, or 0 once frozen at 2 pi).  This is
        nu_x_integral, nu_x, nu_y_shape_integral and nu_y_shape evaluated in one go, with their
        phase-free subexpressions computed once per stance in __init__ (the per-step path): the
        same operations in the same order, so the same floats (tests/test_core_trajectory.py checks it).
        """
        ph_st, ph0 = self.ph_st, self.ph0
        ph = ph0 if ph0 > ph else ph                               # min(max(ph, ph0), ph_st)
        ph = ph_st if ph_st < ph else ph
        ph_td, ph_m, ph_d = self.ph_td, self.ph_m, self.ph_d
        nbx = self._neg_b_x
        if ph <= ph_td:                                            # C.30 (nu_x_integral)
            X = nbx * ph * ph / self._two_ph_td
        else:
            X = nbx * (ph - self._half_ph_td)
        nx = nbx * ph / ph_td if ph < ph_td else nbx               # C.29 (nu_x)
        if ph < ph_m:                                              # C.33 / b_y (nu_y_shape)
            s = ph / ph_m
        elif ph < ph_d:
            s = 1.0
        else:
            s = math.exp(self._lk * (ph - ph_d) / self._span)
        if ph <= ph_m:                                             # C.34 (nu_y_shape_integral)
            I = ph * ph / self._two_ph_m
        elif ph <= ph_d:
            I = self._half_ph_m + (ph - ph_m)
        else:                                                      # (ph > ph_d: s is the exponential)
            I = self._I_d + self._span_lk * (s - 1.0)
        b_y = self.b_y
        r = (self.r_TD[0] + (X - self._X0), self.r_TD[1] + b_y * (I - self._I0))    # C.30, C.34
        if ph >= ph_st:
            omega = 0.0
        return r, (nx * omega, b_y * s * omega)

    def to_dict(self):
        return {"r_TD": list(self.r_TD), "ph0": self.ph0}

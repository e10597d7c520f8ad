"""Kinematics of the tri-segmented (pantograph) leg (seed, Appendix C.3, eqs. C.35-C.44).

Frame: the trunk frame centred at the hip, x forward, y downward (a foot at depth H
under the hip has r = (0, H)).  Angles in the seed's convention: theta1 is the femur's
angle from the downward vertical, positive towards +x; theta2 and theta3 are the
interior angles at knee and ankle (pi = straight).  The pantograph constraint
theta2 = theta3 keeps segment 3 parallel to segment 1, so the leg acts as a two-link
leg with links A = l1 + l3 and l2.

Corrections of the printed equations (see docs/controller.md):
- C.35/C.38 use atan2 instead of atan, so that alpha and rho do not jump by pi when a
  denominator changes sign (l2 - A cos(theta2) does during a normal stride).
- C.41: dL/dt = (v_x r_x + v_y r_y) / L; the printed minus sign is a typo.
- C.43 repeats C.42 with l2 where l3 is meant; C.42 (with A = l1 + l3) is used.
"""

import math

# The workspace is the annulus L_min <= |r| <= L_max given by these interior-angle
# bounds: theta2 < pi keeps the knee from reaching (and passing) straight, where
# C.42 divides by sin(theta2) = 0; theta2 > THETA2_MIN keeps the segments apart.
THETA2_MAX = math.pi - 0.15
THETA2_MIN = 0.5


def reach(l1, l2, l3, theta2):
    """Hip-foot distance L for an interior angle theta2 (law of cosines, inverse of C.37)."""
    A = l1 + l3
    return math.sqrt(A * A + l2 * l2 - 2.0 * A * l2 * math.cos(theta2))


def workspace(l1, l2, l3):
    """(L_min, L_max) [m] of the reachable annulus, from THETA2_MIN and THETA2_MAX."""
    return reach(l1, l2, l3, THETA2_MIN), reach(l1, l2, l3, THETA2_MAX)


def forward(theta1, theta2, l1, l2, l3):
    """Foot position (r_x, r_y) [m] from the joint angles (the FK that C.35-C.39 invert).

    r = A (sin theta1, cos theta1) + l2 (sin(theta1 + theta2 - pi), cos(theta1 + theta2 - pi)),
    with A = l1 + l3 (theta3 = theta2 keeps segment 3 parallel to segment 1).
    """
    A = l1 + l3
    a2 = theta1 + theta2 - math.pi
    return (A * math.sin(theta1) + l2 * math.sin(a2),
            A * math.cos(theta1) + l2 * math.cos(a2))


def forward_velocity(theta1, theta2, dtheta1, dtheta2, l1, l2, l3):
    """Foot velocity (v_x, v_y) [m/s]: the time derivative of forward()."""
    A = l1 + l3
    a2 = theta1 + theta2 - math.pi
    da2 = dtheta1 + dtheta2
    return (A * math.cos(theta1) * dtheta1 + l2 * math.cos(a2) * da2,
            -A * math.sin(theta1) * dtheta1 - l2 * math.sin(a2) * da2)


def clamp_to_workspace(r, v, l1, l2, l3):
    """clamp_to_annulus on the leg's workspace (see there)."""
    return clamp_to_annulus(r, v, *workspace(l1, l2, l3))


def clamp_to_annulus(r, v, L_min, L_max):
    """Project a foot target onto the reachable annulus.

    Returns (r, v, clamped).  A target outside [L_min, L_max] is moved radially onto the
    boundary (keeping its direction alpha) and the radial part of its speed is removed,
    so that the clamped trajectory stays consistent with its speed.  A target at the hip
    itself (|r| = 0) has no direction; it is moved straight down to L_min.
    """
    rx, ry = r
    L = math.hypot(rx, ry)
    if L_min <= L <= L_max:
        return r, v, False
    if L == 0.0:
        return (0.0, L_min), (v[0], 0.0), True
    ex, ey = rx / L, ry / L
    Lc = L_min if L < L_min else L_max
    vr = v[0] * ex + v[1] * ey
    return (ex * Lc, ey * Lc), (v[0] - vr * ex, v[1] - vr * ey), True


def inverse(r, v, l1, l2, l3):
    """Joint angles and speeds for a reachable foot position r and speed v (C.35-C.44).

    Returns ((theta1, theta2, theta3), (dtheta1, dtheta2, dtheta3)) with theta3 = theta2.
    The caller clamps r to the workspace first (clamp_to_workspace).  A target where the
    leg would be fully stretched or folded, or beyond (|cos theta2| >= 1, where C.42
    divides by sin theta2 = 0), raises ValueError naming it.
    """
    return Leg(l1, l2, l3).inverse(r, v)


class Leg:
    """The leg of segment lengths l1, l2, l3 with the length terms of C.37-C.43 computed once
    (the controller's per-step path): inverse() is the module's inverse() for these lengths."""

    __slots__ = ("l1", "l2", "l3", "A", "_K", "_D", "_l2A")

    def __init__(self, l1, l2, l3):
        self.l1, self.l2, self.l3 = l1, l2, l3
        self.A = A = l1 + l3
        self._K = l1 * l1 + l2 * l2 + l3 * l3 + 2.0 * l1 * l3      # C.37's numerator without L^2
        self._D = 2.0 * l2 * A                                     # C.37's denominator
        self._l2A = l2 * A

    def inverse(self, r, v):
        """See the module's inverse()."""
        rx, ry = r
        vx, vy = v
        A, l2 = self.A, self.l2
        L2 = rx * rx + ry * ry
        alpha = math.atan2(rx, ry)                                              # C.35 (atan2)
        c2 = (self._K - L2) / self._D                                           # C.37
        if not -1.0 < c2 < 1.0:
            raise ValueError(f"foot target ({rx:.6g}, {ry:.6g}) m is out of the leg's reach: |r| = "
                             f"{math.sqrt(L2):.6g} m, the leg reaches {abs(l2 - A):.6g} < |r| < {l2 + A:.6g} m")
        theta2 = math.acos(c2)
        s2 = math.sqrt(1.0 - c2 * c2)                                          # sin(theta2) >= 0
        rho = math.atan2(A * s2, l2 - A * c2)                                  # C.38 (atan2)
        theta1 = math.pi + alpha - theta2 - rho                                # C.39

        dalpha = (vx * ry - vy * rx) / L2                                      # C.40
        # C.41 (corrected sign) times L: L dL/dt = v_x r_x + v_y r_y
        dtheta2 = (vx * rx + vy * ry) / (self._l2A * s2)                       # C.42
        # C.43 (corrected: A = l1 + l3); its denominator l2^2 + A^2 - 2 l2 A cos(theta2) is L^2
        drho = A * (l2 * c2 - A) * dtheta2 / L2
        dtheta1 = dalpha - dtheta2 - drho                                      # C.44
        return (theta1, theta2, theta2), (dtheta1, dtheta2, dtheta2)


def pd_torque(Kp, Kd, theta_ref, dtheta_ref, theta, dtheta):
    """Joint torques of the local PD law, eq. 4.12 [N.m]:
    tau_j = Kp_j (theta_ref_j - theta_j) + Kd_j (dtheta_ref_j - dtheta_j)."""
    return (Kp[0] * (theta_ref[0] - theta[0]) + Kd[0] * (dtheta_ref[0] - dtheta[0]),
            Kp[1] * (theta_ref[1] - theta[1]) + Kd[1] * (dtheta_ref[1] - dtheta[1]),
            Kp[2] * (theta_ref[2] - theta[2]) + Kd[2] * (dtheta_ref[2] - dtheta[2]))

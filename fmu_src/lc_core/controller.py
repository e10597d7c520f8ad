"""One leg controller (seed, Section 4.4): phase, transitions, trajectories, IK, PD.

Plain Python, stdlib math only, no FMI.  Clock injected by the caller:

    lc = LegController(params)            # dict by FMU names, see params.py
    lc.set_inputs(f_n=..., theta=(...), dtheta=(...))
    lc.reset(t0)                          # start on the nominal trajectory at phi_start
    lc.update(t0 + h)                     # transitions from the inputs at t0, then advance
    tau = lc.get_action()                 # PD torques (eq. 4.12) for the current inputs

Timing contract: update(t) first decides the transition from the inputs set for the
current time (Section 4.4.3), then advances phase and trajectory to t.  get_action()
is direct feedthrough of theta/dtheta: it uses the references at the current time and
whatever joint state was set last.
"""

import math

from . import kinematics
from .interface import INPUT_NAMES
from .oscillator import PHI_PEP, TWO_PI, advance, omega_hat, phi_AEP, swing_rate
from .params import DEFAULTS, validate, with_defaults
from .trajectory import StancePlan, start_point, swing_p_increment, swing_reference


class InputError(ValueError):
    """A non-finite (or otherwise unusable) input; the message names it."""


class StepError(ValueError):
    """A step that cannot be taken (step size <= 0, time going backwards)."""


class LegController:
    def __init__(self, params=None):
        values = with_defaults(DEFAULTS, params)
        self._apply_params(values)
        # inputs, in INPUT_NAMES order: f_n, theta[1..3], dtheta[1..3], omega_mod, chi_mod
        self.u = [0.0, math.pi / 6.0, 2.0 * math.pi / 3.0, 2.0 * math.pi / 3.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        # state (all of it is in to_state())
        self.t = 0.0
        self.stance = bool(values["stance_start"])
        self.phi = float(values["phi_start"])
        self.p_sw = (0.0, 0.0)
        self.r_LO = (0.0, 0.0)
        self.v_LO = (0.0, 0.0)
        self.omega_sw = self.omega_hat
        self.plan = None
        self.clamped = False
        self.initialized = False
        self.events = []          # (kind, message) records for the host's logger, drained by it
        self.n_transitions = 0
        self._start(0.0)          # the references before reset() are reset()'s (the parameters only)
        self._refresh()
        self.events.clear()       # references before reset() are no start: nothing to report

    def _apply_params(self, values):
        validate(values)
        self.p = dict(values)
        self.l = (values["l[1]"], values["l[2]"], values["l[3]"])
        self.Kp = (values["Kp[1]"], values["Kp[2]"], values["Kp[3]"])
        self.Kd = (values["Kd[1]"], values["Kd[2]"], values["Kd[3]"])
        self.omega_hat = omega_hat(values["beta"], values["T_sw"])
        self.phi_AEP = phi_AEP(values["beta"])
        self.r_AEP = (values["L_str"] / 2.0, values["H"] - values["dy_AEP"])   # eqs. 4.5, 4.6
        self.L_min, self.L_max = kinematics.workspace(*self.l)
        self.leg = kinematics.Leg(*self.l)
        # per-step constants of the transition rules (4.4.3) and of C.6
        self.chi_hat = values["chi_hat"]
        self._touchdown_gate = self.phi_AEP / 2.0
        self._liftoff_gate = self.phi_AEP + math.pi / 2.0
        self._phi1 = values["a1"] * self.phi_AEP

    # ----------------------------------------------------------------- inputs
    @property
    def f_n(self):
        return self.u[0]

    @property
    def theta(self):
        return (self.u[1], self.u[2], self.u[3])

    @property
    def dtheta(self):
        return (self.u[4], self.u[5], self.u[6])

    @property
    def omega_mod(self):
        return self.u[7]

    @property
    def chi_mod(self):
        return self.u[8]

    def set_input_index(self, i, value):
        """Set input i (INPUT_NAMES order); a non-finite value raises InputError, unchanged state."""
        if value - value != 0.0:            # NaN or +-inf
            raise InputError(f"input {INPUT_NAMES[i]} = {value!r} is not finite; the previous value is kept")
        self.u[i] = value

    def set_input(self, name, value):
        """Set one input by its FMU name; a non-finite value raises InputError, unchanged state."""
        try:
            i = INPUT_NAMES.index(name)
        except ValueError:
            raise InputError(f"unknown input {name}") from None
        self.set_input_index(i, float(value))

    def set_leg_inputs(self, values):
        """f_n, theta[1..3], dtheta[1..3] at once (the first 7 inputs, INPUT_NAMES order);
        all are checked before any is set."""
        s = sum(values[:7])
        if s - s == 0.0:        # all finite (a sum that overflows takes the loop below)
            self.u[0:7] = map(float, values[:7])
            return
        for i in range(7):
            v = values[i]
            if v - v != 0.0:
                raise InputError(f"input {INPUT_NAMES[i]} = {v!r} is not finite; the previous value is kept")
        self.u[0:7] = [float(v) for v in values[:7]]

    def set_inputs(self, f_n=None, theta=None, dtheta=None, omega_mod=None, chi_mod=None):
        """Set several inputs at once; all are checked before any is set."""
        new = {}
        if f_n is not None:
            new["f_n"] = f_n
        for j in range(3):
            if theta is not None:
                new[f"theta[{j + 1}]"] = theta[j]
            if dtheta is not None:
                new[f"dtheta[{j + 1}]"] = dtheta[j]
        if omega_mod is not None:
            new["omega_mod"] = omega_mod
        if chi_mod is not None:
            new["chi_mod"] = chi_mod
        for name, v in new.items():
            if not math.isfinite(float(v)):
                raise InputError(f"input {name} = {float(v)!r} is not finite; the previous value is kept")
        for name, v in new.items():
            self.set_input(name, v)

    # ----------------------------------------------------------------- clock
    def measured_foot(self):
        """Foot position from the measured joint angles (forward kinematics)."""
        return kinematics.forward(self.u[1], self.u[2], *self.l)

    def start_foot(self):
        """The foot's start point on the nominal trajectory at phi_start, from the parameters
        only (trajectory.start_point): on the nominal stance line in stance, the PEP in swing."""
        p = self.p
        return start_point(p["stance_start"], p["phi_start"], p["beta"], p["L_str"], p["H"])

    def reset(self, t=0.0):
        """Start at time t on the nominal trajectory at phase phi_start, from the parameters
        only (the inputs play no part): in stance with the stance plan from the start point
        (start_foot(), as r_TD at phi~_0 = phi_start - phi_AEP), in swing from the PEP as r_LO
        with zero speed."""
        self._start(t)
        self.initialized = True
        self.clamped = False      # a new start: a target out of reach is reported, whatever came before
        self._refresh()

    def update(self, t):
        """Advance to time t (> current time): transition first, then phase and trajectory."""
        self.step(self.t, t - self.t)

    def step(self, t, h):
        """FMI doStep(t, h): decide the transition from the inputs at t, advance to t + h."""
        if not (h > 0.0 and h - h == 0.0):        # (h - h is NaN for h = inf)
            raise StepError(f"communication step size {h!r} s is not > 0")
        if t - t != 0.0:                         # NaN or +-inf
            raise StepError(f"communication point {t!r} s is not finite")
        self._transition()
        if self.stance:
            phi = self.phi
            if phi < TWO_PI:                                                        # eq. 4.7 (advance())
                phi += self.omega_hat * h
                self.phi = TWO_PI if TWO_PI < phi else phi
        else:
            omega = swing_rate(self.omega_hat, self.u[7])                           # eq. 4.3
            phi_new = advance(self.phi, omega, h, self.phi_AEP)
            dp = swing_p_increment(self.phi, phi_new, omega, self._phi1, self.v_LO)
            self.p_sw = (self.p_sw[0] + dp[0], self.p_sw[1] + dp[1])                # C.10, C.15
            self.phi = phi_new
            self.omega_sw = omega
        self.t = t + h
        self._refresh()

    # ----------------------------------------------------------------- outputs
    def get_action(self):
        """Joint torques (eq. 4.12) for the last joint state set: direct feedthrough."""
        u, Kp, Kd, th, dth = self.u, self.Kp, self.Kd, self.theta_ref, self.dtheta_ref
        # kinematics.pd_torque, written out on the inputs (the per-step path)
        return (Kp[0] * (th[0] - u[1]) + Kd[0] * (dth[0] - u[4]),
                Kp[1] * (th[1] - u[2]) + Kd[1] * (dth[1] - u[5]),
                Kp[2] * (th[2] - u[3]) + Kd[2] * (dth[2] - u[6]))

    # ----------------------------------------------------------------- internals
    def _transition(self):
        """Section 4.4.3: swing -> stance iff f_n > 0 and phi > phi_AEP / 2;
        stance -> swing iff f_n < chi_hat + chi_mod and phi > phi_AEP + pi / 2."""
        f_n = self.u[0]
        if not self.stance:
            if f_n > 0.0 and self.phi > self._touchdown_gate:
                self._event("touchdown", "swing -> stance")
                self.stance = True
                self.phi = self.phi_AEP                                            # reset, 4.4.2.2
                self._start_stance(self.measured_foot(), 0.0)                      # r_TD measured
                self._refresh()
        else:
            if f_n < self.chi_hat + self.u[8] and self.phi > self._liftoff_gate:
                self._event("liftoff", "stance -> swing")
                # r_LO, v_LO: the desired position and speed at the transition (Appendix C.1)
                r_LO, v_LO = self.r_ref, self.v_ref
                self.stance = False
                self.phi = PHI_PEP                                                 # reset, 4.4.2.1
                self._start_swing(r_LO, v_LO)
                self._refresh()

    def _event(self, kind, what):
        self.n_transitions += 1
        self.events.append(("events", f"t = {self.t:.6f} s: {kind} ({what}) at phi = {self.phi:.6f} rad, "
                                      f"f_n = {self.f_n:.6g} N"))

    def _start(self, t):
        """The start at time t (reset(), construction): phase, active phase and plan from the
        parameters."""
        self.t = float(t)
        self.stance = bool(self.p["stance_start"])
        self.phi = float(self.p["phi_start"])
        if self.stance:
            self._start_stance(self.start_foot(), self.phi - self.phi_AEP)
        else:
            self._start_swing(self.start_foot(), (0.0, 0.0))

    def _start_stance(self, r_TD, ph0):
        p = self.p
        self.plan = StancePlan(r_TD, ph0, self.phi_AEP, p["L_str"], p["H"],
                               p["a_td"], p["a_m"], p["a_d"], p["kappa"])
        if self.plan.clamped and ph0 == 0.0:  # a real touchdown, not a start mid-stance
            self.events.append(("warning", f"t = {self.t:.6f} s: touchdown at r_TD,x = {r_TD[0]:.6g} m: "
                                           "C.28 has no admissible solution, phi~_n clamped to "
                                           f"{self.plan.ph_n:.6g} rad"))

    def _start_swing(self, r_LO, v_LO):
        self.r_LO = (float(r_LO[0]), float(r_LO[1]))
        self.v_LO = (float(v_LO[0]), float(v_LO[1]))
        self.p_sw = (0.0, 0.0)
        self.omega_sw = swing_rate(self.omega_hat, self.omega_mod)

    def _refresh(self):
        """Recompute the references (trajectory, IK) at the current phase."""
        if self.stance:
            if self.plan is None:     # (a state restored without a plan: the start's)
                self._start_stance(self.start_foot(), self.phi - self.phi_AEP)
            omega = self.omega_hat if self.phi < TWO_PI else 0.0
            r, v = self.plan.reference(self.phi - self.phi_AEP, omega)
        else:
            omega = self.omega_sw if self.phi < self.phi_AEP else 0.0
            r, v = swing_reference(self.phi, omega, self.p_sw, self.r_LO, self.v_LO, self.r_AEP,
                                   self.phi_AEP, self.p["a1"], self.p["h_tc"])
        self.r_ref, self.v_ref = r, v
        rc, vc, clamped = kinematics.clamp_to_annulus(r, v, self.L_min, self.L_max)
        if clamped and not self.clamped:
            self.events.append(("warning", f"t = {self.t:.6f} s: foot target ({r[0]:.6g}, {r[1]:.6g}) m is "
                                           "out of the leg's reach; clamped to the workspace"))
        self.clamped = clamped
        self.theta_ref, self.dtheta_ref = self.leg.inverse(rc, vc)

    # ----------------------------------------------------------------- state
    def to_state(self):
        """All internal state as plain, JSON-serialisable values (a deep copy)."""
        return {
            "params": dict(self.p),
            "t": self.t, "stance": self.stance, "phi": self.phi,
            "p_sw": list(self.p_sw), "r_LO": list(self.r_LO), "v_LO": list(self.v_LO),
            "omega_sw": self.omega_sw,
            "plan": None if self.plan is None else self.plan.to_dict(),
            "clamped": self.clamped, "initialized": self.initialized,
            "n_transitions": self.n_transitions,
            "inputs": list(self.u),
        }

    def from_state(self, s):
        """Restore a state produced by to_state() (of this or another instance)."""
        self._apply_params(s["params"])
        self.t = float(s["t"])
        self.stance = bool(s["stance"])
        self.phi = float(s["phi"])
        self.p_sw = tuple(float(x) for x in s["p_sw"])
        self.r_LO = tuple(float(x) for x in s["r_LO"])
        self.v_LO = tuple(float(x) for x in s["v_LO"])
        self.omega_sw = float(s["omega_sw"])
        plan = s["plan"]
        if plan is None:
            self.plan = None
        else:
            p = self.p
            self.plan = StancePlan(plan["r_TD"], plan["ph0"], self.phi_AEP, p["L_str"], p["H"],
                                   p["a_td"], p["a_m"], p["a_d"], p["kappa"])
        self.clamped = bool(s["clamped"])
        self.initialized = bool(s["initialized"])
        self.n_transitions = int(s["n_transitions"])
        i = [float(x) for x in s["inputs"]]
        self.u = i
        self._refresh()

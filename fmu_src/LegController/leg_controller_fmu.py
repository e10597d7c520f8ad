"""LegController: a thin pythonfmu (FMI 2.0 co-simulation) adapter over lc_core.

All the controller lives in the bundled package lc_core (plain Python, stdlib math), bundled
as <prefix>_lc_core; everything an FMU adapter shares (set/get and their checks, the doStep
preamble, the never-raise discipline, the modelDescription writer, the FMU state envelope)
is fmu_base.py, bundled as <prefix>_fmu_base (the private names: fmu_base.py).  This module
keeps the controller's variables (the parameters with the core's ranges as min/max) and its
step.

Statuses (the loader fmu_src/loader/ in front of pythonfmu's binary on linux64):
- non-finite input in setReal: the value is rejected (the previous one is kept), an error
  is logged naming it (fmi2Error); the next doStep fails naming it;
- step size <= 0, doStep before initialization, setReal of a fixed parameter after
  initialization: logged error, the call does nothing (fmi2Error);
- invalid parameters: exitInitializationMode logs the parameter and its range and leaves
  the instance uninitialized (fmi2Error);
- the seed's documented readings (the C.28 fallback at a touchdown behind the hip, foot
  targets clamped to the workspace) are logged under logReadings with fmi2OK.
With pythonfmu's binary alone (win64) the calls return fmi2OK with the error logged, and the
next doStep fmi2Discard.
"""

import importlib

# This FMU's private prefix (fmu_base.py, "Private names"): in the FMU this module is
# <prefix>_leg_controller_fmu, the prefix _LegController_<hash> (or _LegController3_<hash> when
# the FMI 3.0 FMU's leg_controller3_fmu.py imports it); in the sources _LegController.
PREFIX = __name__[:-len("_leg_controller_fmu")] if __name__.startswith("_") else "_LegController"
MODEL_NAME = PREFIX[1:].split("_")[0]
base = importlib.import_module(PREFIX + "_fmu_base")
_controller = importlib.import_module(PREFIX + "_lc_core.controller")
_interface = importlib.import_module(PREFIX + "_lc_core.interface")
_params = importlib.import_module(PREFIX + "_lc_core.params")

LegControllerCore = _controller.LegController
StepError = _controller.StepError
ParameterError = _params.ParameterError
_U0 = LegControllerCore(_params.DEFAULTS).u         # the core's initial inputs: the inputs' start values

_INPUT_TEXT = {
    "f_n": ("N", "Normal ground reaction force measured by the foot force sensor (Section 4.4.3)"),
    "theta[1]": ("rad", "Measured hip angle theta1, femur from the downward vertical, + forward (C.39)"),
    "theta[2]": ("rad", "Measured knee interior angle theta2, pi = straight (C.37)"),
    "theta[3]": ("rad", "Measured ankle interior angle theta3, pi = straight (C.37)"),
    "dtheta[1]": ("rad/s", "Measured hip angular speed (eq. 4.12)"),
    "dtheta[2]": ("rad/s", "Measured knee angular speed (eq. 4.12)"),
    "dtheta[3]": ("rad/s", "Measured ankle angular speed (eq. 4.12)"),
    "omega_mod": ("rad/s", "Swing frequency modulation omega_mod (eq. 4.3), 0 unless set"),
    "chi_mod": ("N", "Unloading threshold modulation chi_mod (Section 4.4.3), 0 unless set"),
}

# (name, type, unit, description, getter on the core)
OUTPUTS = [
    ("tau[1]", "Real", "N.m", "Hip torque of the PD law (eq. 4.12)", lambda c: c.get_action()[0]),
    ("tau[2]", "Real", "N.m", "Knee torque of the PD law (eq. 4.12)", lambda c: c.get_action()[1]),
    ("tau[3]", "Real", "N.m", "Ankle torque of the PD law (eq. 4.12)", lambda c: c.get_action()[2]),
    ("phi", "Real", "rad", "Oscillator phase phi (eqs. 4.2, 4.3, 4.7)", lambda c: c.phi),
    ("stance", "Boolean", None, "Active phase: true = stance, false = swing (Section 4.4.3)", lambda c: c.stance),
    ("r_ref[1]", "Real", "m", "Desired foot position x, forward of the hip (C.12, C.30)", lambda c: c.r_ref[0]),
    ("r_ref[2]", "Real", "m", "Desired foot position y, down from the hip (C.17, C.34)", lambda c: c.r_ref[1]),
    ("v_ref[1]", "Real", "m/s", "Desired foot speed x (C.13, C.29)", lambda c: c.v_ref[0]),
    ("v_ref[2]", "Real", "m/s", "Desired foot speed y (C.18, C.33)", lambda c: c.v_ref[1]),
    ("theta_ref[1]", "Real", "rad", "Desired hip angle theta1 by inverse kinematics (C.39)", lambda c: c.theta_ref[0]),
    ("theta_ref[2]", "Real", "rad", "Desired knee angle theta2 (C.37)", lambda c: c.theta_ref[1]),
    ("theta_ref[3]", "Real", "rad", "Desired ankle angle theta3 = theta2 (C.37)", lambda c: c.theta_ref[2]),
    ("dtheta_ref[1]", "Real", "rad/s", "Desired hip angular speed (C.44)", lambda c: c.dtheta_ref[0]),
    ("dtheta_ref[2]", "Real", "rad/s", "Desired knee angular speed (C.42)", lambda c: c.dtheta_ref[1]),
    ("dtheta_ref[3]", "Real", "rad/s", "Desired ankle angular speed = knee's (C.42)", lambda c: c.dtheta_ref[2]),
]
_GET = {name: g for name, _, _, _, g in OUTPUTS}

# Value references: parameters, then inputs, then outputs (the XML order).
VARIABLES = ([base.core_parameter(p) for p in _params.PARAMETERS]
             + [base.input_var(n, "Real", _INPUT_TEXT[n][0], _U0[i], _INPUT_TEXT[n][1])
                for i, n in enumerate(_interface.INPUT_NAMES)]
             + [base.output(name, typ, unit, desc) for name, typ, unit, desc, _ in OUTPUTS])

# Direct feedthrough during simulation (ModelStructure/Outputs): tau_j = Kp_j (theta_ref_j -
# theta_j) + Kd_j (dtheta_ref_j - dtheta_j), linear with coefficients fixed after
# initialization; the references depend on the inputs only through doStep.
FEEDTHROUGH = {"tau[1]": ("theta[1]", "dtheta[1]"), "tau[2]": ("theta[2]", "dtheta[2]"),
               "tau[3]": ("theta[3]", "dtheta[3]")}


class LegController(base.FmuModel):
    MODEL_NAME = MODEL_NAME
    VARIABLES = VARIABLES
    EVENTS = "Swing/stance transitions, with time, phase and f_n (Section 4.4.3)"
    READINGS = ("The seed's documented readings, status OK: foot targets clamped to the workspace, "
                "the C.28 fallback at a touchdown behind the hip")
    description = ("Leg controller of an emergent-gait quadruped (Maufroy, Section 4.4 and Appendix C): "
                   "load-switched swing/stance phases, foot trajectories, pantograph-leg IK, PD torques")
    variable_step = True

    def __init__(self, **kwargs):
        self.core = LegControllerCore(_params.DEFAULTS)
        super().__init__(**kwargs)
        self._init_view = None       # Initialization Mode: the outputs' core during one get call

    # ------------------------------------------------------------- variables
    def input_store(self):
        return self.core.u

    def input_index(self, name, vr):
        return _interface.INPUT_NAMES.index(name)

    def getter(self, vr, var):
        g = _GET[var.name]
        return lambda: g(self._output_core())

    def fast_getters(self):
        return [(lambda g=_GET[v.name]: float(g(self.core))) if v.causality == "output" and v.type == "Real"
                else None for v in VARIABLES]

    def fast_reader(self, vrs):
        # the torques of one get_action() (each tau getter alone computes all three)
        names = [VARIABLES[vr].name for vr in vrs]
        if not any(n.startswith("tau[") for n in names):
            return None
        if tuple(names) == _interface.TAU_NAMES + ("phi",):     # the master's exchange (STEP_OUTPUTS)
            def read_step_outputs():
                core = self.core
                t1, t2, t3 = core.get_action()
                return [float(t1), float(t2), float(t3), float(core.phi)]
            return read_step_outputs
        plan = [(int(n[4]) - 1, None) if n.startswith("tau[") else (-1, _GET[n]) for n in names]

        def read():
            core = self.core
            tau = core.get_action()
            return [float(tau[j]) if j >= 0 else float(g(core)) for j, g in plan]
        return read

    def value_outputs(self):
        # every output, in OUTPUTS order, then Kp and Kd: the loader evaluates the torques'
        # PD law (eq. 4.12) in C from them, the references and the joint states; a step
        # changes the outputs after the torques
        def read():
            core = self.core
            return (*core.get_action(), *step_read(), *core.Kp, *core.Kd)

        def step_read():
            core = self.core
            r, v, th, dth = core.r_ref, core.v_ref, core.theta_ref, core.dtheta_ref
            return (core.phi, core.stance, r[0], r[1], v[0], v[1], th[0], th[1], th[2], dth[0], dth[1], dth[2])
        vr = self.VR
        pd = {vr[f"tau[{j}]"]: (base.PD, j - 1, vr[f"theta_ref[{j}]"], vr[f"theta[{j}]"],
                                3 + j - 1, vr[f"dtheta_ref[{j}]"], vr[f"dtheta[{j}]"]) for j in (1, 2, 3)}
        return [vr[name] for name, *_ in OUTPUTS], 6, read, pd, step_read, 3

    def begin_get(self):
        self._init_view = None

    def _started_core(self):
        """A core started as exitInitializationMode starts it: the current parameters, the
        current inputs, at the start time (raises ParameterError)."""
        core = LegControllerCore(self.parameters())
        core.u[:] = self.core.u
        core.events.clear()
        core.reset(self.start_time)
        return core

    def _output_core(self):
        """The core the outputs are read from.  Before exitInitializationMode the outputs are
        initial unknowns, computed from the current parameters and inputs (FMI 2.0, 3.2.3):
        a provisional core started as exitInitializationMode will start it, built once per
        get call; invalid parameters are logged and the outputs then come from the defaults."""
        if self.initialized:
            return self.core
        if self._init_view is None:
            try:
                self._init_view = self._started_core()
            except ParameterError as e:
                self.error(f"initial outputs cannot be computed: {e}")
                self._init_view = self.core
        return self._init_view

    # ------------------------------------------------------------- lifecycle
    def initialize(self):
        try:
            core = self._started_core()
        except ParameterError as e:
            raise base.ModelError(str(e)) from None
        self.core = core
        self._flush_events()

    def step(self, t, h):
        try:
            self.core.step(t, h)
        except StepError as e:
            raise base.ModelError(str(e)) from None
        if self.core.events:
            self._flush_events()

    def _flush_events(self):
        # The core's "warning" events are the seed's documented readings (the C.28 fallback, foot
        # targets clamped to the workspace): logged with status OK, not as a warning status.
        for kind, msg in self.core.events:
            self.event(msg, "logEvents" if kind == "events" else "logReadings")
        self.core.events.clear()

    # ------------------------------------------------------------- FMU state
    def model_state(self):
        return {"core": self.core.to_state()}

    def restore_model_state(self, state):
        core = LegControllerCore(state["core"]["params"])
        core.from_state(state["core"])
        core.events.clear()
        self.core = core

    # ------------------------------------------------------------- modelDescription
    def output_dependencies(self, name):
        return FEEDTHROUGH.get(name, ())

    def initial_dependencies(self, name):
        return initial_dependencies(name)


def initial_dependencies(output):
    """Knowns (inputs and exact parameters) an output depends on at exitInitializationMode.

    The controller starts on its nominal trajectory at phase phi_start, from its parameters
    only (lc_core.trajectory.start_point): in stance its plan starts from the point of the
    nominal stance line (L_str/2 - L_str (phi_start - phi_AEP) / (2 pi - phi_AEP), H), in swing
    from the PEP (-L_str/2, H) with zero speed; the union over both starts is declared:
    - r_ref: in stance that start point; in swing C.12/C.17 at tau = phi_start / phi_AEP from
      the PEP towards r_AEP = (L_str / 2, H - dy_AEP), with the toe-clearance term (h_tc) in y;
    - v_ref: in stance C.29 (b_x, a_td) times omega_hat (beta, T_sw), and no y speed (C.32's
      b_y is 0: the start point is at y = H already); in swing C.13/C.18 with
      omega = omega_hat + omega_mod;
    - theta_ref = IK(r_ref), dtheta_ref = IK speeds of (r_ref, v_ref), with the segment
      lengths (and the workspace's clamp); tau adds the PD law, the one place where the
      measured joint states (theta[j], dtheta[j]) enter.
    a1 is never among them (it only fades the lift-off speed, zero at initialization), nor
    a_m, a_d, kappa (they shape C.33, which b_y = 0 scales to nothing).
    """
    if output == "phi":
        return ("phi_start",)
    if output == "stance":
        return ("stance_start",)
    start = ("phi_start", "stance_start", "beta")
    r_x = start + ("L_str",)
    r_y = start + ("H", "dy_AEP", "h_tc")
    v_x = r_x + ("T_sw", "a_td", "omega_mod")
    v_y = r_y + ("T_sw", "omega_mod")
    deps = {"r_ref[1]": r_x, "r_ref[2]": r_y, "v_ref[1]": v_x, "v_ref[2]": v_y}
    if output in deps:
        return deps[output]
    theta = r_x + r_y + ("l[1]", "l[2]", "l[3]")
    if output.startswith("theta_ref["):
        return theta
    dtheta = theta + v_x + v_y
    if output.startswith("dtheta_ref["):
        return dtheta
    j = output[4]                                                      # tau[j], eq. 4.12
    return dtheta + (f"theta[{j}]", f"dtheta[{j}]", f"Kp[{j}]", f"Kd[{j}]")

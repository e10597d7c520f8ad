"""Coordination: a thin pythonfmu (FMI 2.0 co-simulation) adapter over lc_core.coordination.

The rules (ascending, ipsilateral, in the spirit of Cruse's rules 1 and 2; an optional
swing speed-up and contralateral term) live in the bundled package lc_core, bundled as
<prefix>_lc_core; the shared FMU part (set/get and their checks, the doStep preamble, the
never-raise discipline, the modelDescription writer, the FMU state envelope) is fmu_base.py,
bundled as <prefix>_fmu_base (the private names: fmu_base.py).  This module keeps the
variables: per leg XX in LEGS the inputs XX.stance, XX.phi (the leg controllers' outputs)
and the outputs XX.omega_mod, XX.chi_mod (the leg controllers' inputs, eq. 4.3 and
Section 4.4.3), and the rules' parameters.

The core has no state: the outputs are a function of the inputs of the same communication
point (direct feedthrough), computed at every get; doStep only advances the clock.  The
FMU state is the parameters and the inputs (the base's envelope), so a restored state
gives the same outputs bit for bit.

Variability: `beta` (locates phi_AEP, the controllers' own fixed parameter) is fixed; the
switch `enabled` and the rules' gains and window are tunable: they may be set between
doSteps; a value outside its range is refused (the previous value kept), logged, and the
next doStep fails (fmi2Error), as a non-finite input is.

Statuses (the loader fmu_src/loader/ in front of pythonfmu's binary on linux64): a
non-finite phi, a bad parameter (at exitInitializationMode or a tunable one later), a
fixed parameter set after initialization: fmi2Error with the problem logged.
"""

import importlib
import math

# This FMU's private prefix (fmu_base.py, "Private names"): in the FMU this module is
# <prefix>_coordination_fmu, the prefix _Coordination_<hash>; in the sources _Coordination.
PREFIX = __name__[:-len("_coordination_fmu")] if __name__.startswith("_") else "_Coordination"
base = importlib.import_module(PREFIX + "_fmu_base")
_coordination = importlib.import_module(PREFIX + "_lc_core.coordination")
_interface = importlib.import_module(PREFIX + "_lc_core.interface")
_params = importlib.import_module(PREFIX + "_lc_core.params")

LEGS = _interface.LEGS
CoordinationCore = _coordination.Coordination
ParameterError = _params.ParameterError
MODEL_NAME = "Coordination"
FIXED = ("beta",)                         # everything else is tunable
_START = CoordinationCore()               # the inputs' start values: all legs late in stance

_IN_TEXT = {
    "stance": (None, "Leg controller {leg}'s active phase: true = stance, false = swing (Section 4.4.3)"),
    "phi": ("rad", "Leg controller {leg}'s oscillator phase phi (eqs. 4.2, 4.3, 4.7)"),
}
_OUT_TEXT = {
    "omega_mod": ("rad/s", "Swing frequency modulation omega_mod of leg {leg} (eq. 4.3; rule 3)"),
    "chi_mod": ("N", "Unloading threshold modulation chi_mod of leg {leg} (Section 4.4.3: lift-off iff "
                     "f_n < chi_hat + chi_mod; rules 1, 2 and the contralateral term)"),
}


def _parameter_var(p):
    return base.core_parameter(p, "fixed" if p.name in FIXED else "tunable")


def _input_var(leg, name):
    unit, text = _IN_TEXT[name]
    if name == "stance":
        return base.Var(f"{leg}.stance", "Boolean", "input", "discrete", None, None, _START.stance[leg],
                        text.format(leg=leg))
    return base.input_var(f"{leg}.phi", "Real", unit, _START.phi[leg], text.format(leg=leg))


# Value references: parameters, then inputs, then outputs (the XML order).
VARIABLES = ([_parameter_var(p) for p in _coordination.PARAMETERS]
             + [_input_var(leg, n) for leg in LEGS for n in _interface.COORDINATION_LEG_INPUTS]
             + [base.output(f"{leg}.{n}", "Real", _OUT_TEXT[n][0], _OUT_TEXT[n][1].format(leg=leg))
                for leg in LEGS for n in _interface.COORDINATION_LEG_OUTPUTS])
_PARAM_VRS = [i for i, v in enumerate(VARIABLES) if v.causality == "parameter"]
_PARAM_NAMES = [VARIABLES[i].name for i in _PARAM_VRS]
_VR = {v.name: i for i, v in enumerate(VARIABLES)}
_STANCE_VRS = [_VR[f"{leg}.stance"] for leg in LEGS]
_PHI_VRS = [_VR[f"{leg}.phi"] for leg in LEGS]


def feedthrough(output):
    """The inputs output `leg.name` depends on during simulation, for any parameter values
    (the union of the rules' terms, lc_core.coordination.Coordination.outputs):
    - omega_mod of a fore leg: rule 3, while its ipsilateral hind leg and itself swing;
    - chi_mod of a fore leg: rules 1 and 2 (the hind leg's stance and phase) and the
      contralateral term (the other fore leg's stance);
    - chi_mod of a hind leg: the contralateral term (the other hind leg's stance) and the
      descending term (the fore leg of its side's stance);
    - omega_mod of a hind leg: none (always 0)."""
    leg, name = output.split(".")
    hind = _coordination.HIND_OF.get(leg)
    contra = _coordination.CONTRA_OF[leg]
    if name == "omega_mod":
        return (f"{hind}.stance", f"{leg}.stance") if hind else ()
    if hind:
        return (f"{hind}.stance", f"{hind}.phi", f"{contra}.stance")
    fore = next(f for f, h in _coordination.HIND_OF.items() if h == leg)
    return (f"{contra}.stance", f"{fore}.stance")


def parameter_dependencies(output):
    """The parameters output `leg.name` depends on (at initialization, with its inputs)."""
    leg, name = output.split(".")
    hind = leg in _coordination.HIND_OF
    if name == "omega_mod":
        return ("enabled", "omega_swing") if hind else ()
    if hind:
        return ("enabled", "beta", "chi_swing", "chi_touchdown", "window_touchdown", "chi_contra")
    return ("enabled", "chi_contra", "chi_descend")


class Coordination(base.FmuModel):
    MODEL_NAME = MODEL_NAME
    VARIABLES = VARIABLES
    EVENTS = "Events of the coordination (status OK)"
    description = ("Ascending coordination of the four leg controllers (ours, after Cruse's rules 1 and 2): "
                   "omega_mod and chi_mod of each leg from the legs' stance and phase; stateless, direct "
                   "feedthrough")
    variable_step = True

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._key = None          # the parameter values self._core was built from
        self._core = None
        self._out = [0.0] * (2 * len(LEGS))

    # ------------------------------------------------------------- outputs
    def getter(self, vr, var):
        i = vr - (len(VARIABLES) - len(self._out))
        return lambda: self._out[i]

    def begin_get(self):
        """Compute the eight outputs from the current parameters and inputs."""
        values = self.values
        key = tuple(values[i] for i in _PARAM_VRS)
        if key != self._key:
            try:
                core = CoordinationCore(dict(zip(_PARAM_NAMES, key)))
            except ParameterError as e:     # only before initialization (later changes are checked)
                self.error(f"outputs computed with the default parameters: {e}")
                core = CoordinationCore()
            self._key, self._core = key, core
        core = self._core
        for leg, s, p in zip(LEGS, _STANCE_VRS, _PHI_VRS):
            core.stance[leg] = bool(values[s])
            core.phi[leg] = values[p]
        omega, chi = core.outputs()
        out = self._out
        for j, leg in enumerate(LEGS):
            out[2 * j] = omega[leg]
            out[2 * j + 1] = chi[leg]

    STEP_CHANGES_OUTPUTS = False          # (stateless: a step only advances the clock)

    def value_outputs(self):
        first = len(VARIABLES) - len(self._out)

        def read():
            self.begin_get()
            return self._out
        return list(range(first, len(VARIABLES))), 0, read, {}, None, 0

    # ------------------------------------------------------------- set: tunable parameters
    def _set(self, vrs, values, typ):
        """The base's checks, and tunable parameters after initialization: validated with the
        others by the core (the previous value kept and the next doStep failed if refused)."""
        if not self.initialized:
            return super()._set(vrs, values, typ)
        rest_vr, rest_v = [], []
        for vr, value in zip(vrs, values):
            var = VARIABLES[vr] if 0 <= vr < len(VARIABLES) else None
            if var is None or var.causality != "parameter" or var.variability != "tunable" or var.type != typ:
                rest_vr.append(vr)
                rest_v.append(value)
                continue
            value = bool(value) if typ == "Boolean" else float(value)
            trial = dict(zip(_PARAM_NAMES, (self.values[i] for i in _PARAM_VRS)))
            trial[var.name] = value
            try:
                _coordination.validate(trial)
            except ParameterError as e:
                self.error(f"set{typ}: {e}; the previous value is kept")
                self.pending.append(f"invalid tunable parameter {var.name}")
                continue
            self.values[vr] = value
        if rest_vr:
            super()._set(rest_vr, rest_v, typ)

    # ------------------------------------------------------------- lifecycle
    def initialize(self):
        try:
            _coordination.validate(self.parameters())
        except ParameterError as e:
            raise base.ModelError(str(e)) from None

    def step(self, t, h):
        if not (math.isfinite(h) and h > 0.0):
            raise base.ModelError(f"communication step size {h!r} s is not > 0")

    def restore_model_state(self, state):
        self._key = None            # the restored parameters rebuild the core at the next get

    # ------------------------------------------------------------- modelDescription
    def output_dependencies(self, name):
        return sorted(feedthrough(name), key=_VR.get)          # the XML lists indices in order

    def initial_dependencies(self, name):
        return feedthrough(name) + parameter_dependencies(name)

    def to_xml(self, model_options=None):
        """The base's modelDescription with the outputs' dependency kind: `dependent`
        (piecewise, on Booleans: no constant factor)."""
        root = super().to_xml(model_options)
        for u in root.find("ModelStructure").find("Outputs"):
            deps = (u.get("dependencies") or "").split()
            if deps:
                u.set("dependenciesKind", " ".join("dependent" for _ in deps))
        return root

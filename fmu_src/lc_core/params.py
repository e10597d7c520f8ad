"""The leg controller's parameters: names (the seed's symbols), units, defaults, ranges.

Array parameters are written as in the FMU: l[1]..l[3], Kp[1]..Kp[3], Kd[1]..Kd[3].
The defaults are the locked diagonal-sequence walk of the project's robot
(urdf/quadruped.urdf, chi_hat = 0.90 W/4): the values a tuner study found (studies/
trot-sensor-stroke, trial 10; walked in studies/ds-sensor), kept to full precision because
rounding them to 3 digits measurably shrinks the walk's basin (docs/walk-and-robot.md).
The seed's own values (beta 0.76, T_sw 0.36 s, L_str 0.064 m, H 0.157 m, ...) are the
named scenario seed-values (cosim/scenario/shipped/seed-values.toml).  The master passes the
segment lengths read from the URDF, so the l[j] defaults only serve stand-alone use.

Each Param states its own range (lo, hi, and whether each end is open), the one a host
can show as min/max; bounds() narrows it by the relations between parameters (a_m < a_d,
the leg's reach, the start phase of the initial phase), and validate() enforces both.
"""

import math

from . import kinematics
from .oscillator import TWO_PI, phi_AEP

INF = math.inf


class Param:
    __slots__ = ("name", "start", "unit", "description", "kind", "lo", "hi", "lo_open", "hi_open", "why")

    def __init__(self, name, start, unit, description, kind="Real", lo=-INF, hi=INF, lo_open=False,
                 hi_open=False, why=""):
        self.name = name
        self.start = start
        self.unit = unit
        self.description = description
        self.kind = kind
        self.lo, self.hi = lo, hi            # the static range; an infinite end is open
        self.lo_open = lo_open or lo == -INF
        self.hi_open = hi_open or hi == INF
        self.why = why                       # what the range comes from (in the error message)


def range_text(lo, hi, lo_open, hi_open):
    """'(0, 1]', '[0, inf)', ...: the interval's ends, an open end in parentheses."""
    return f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"


def _positive(name, start, unit, description, why=""):
    return Param(name, start, unit, description, lo=0.0, lo_open=True, why=why)


def _fraction(name, start, description, hi_open, why):
    return Param(name, start, "1", description, lo=0.0, hi=1.0, lo_open=True, hi_open=hi_open, why=why)


def _gain(name, start, unit, description):
    return Param(name, start, unit, description, lo=0.0, why="a PD gain of eq. 4.12 cannot be negative")


PARAMETERS = [
    Param("beta", 0.7903378528503884, "1", "Duty factor beta, fraction of the cycle spent in stance (eq. 4.1)",
          lo=0.25, hi=1.0, lo_open=True, hi_open=True,
          why="lift-off needs phi > phi_AEP + pi/2 < 2 pi (Section 4.4.3), so beta > 1/4; beta = 1 "
              "leaves no swing (eq. 4.1)"),
    _positive("T_sw", 0.24458415364559777, "s", "Nominal swing duration T_sw (eq. 4.1)", "eq. 4.1 divides by T_sw"),
    _positive("L_str", 0.09978324290705526, "m", "Nominal stride length L_str (eqs. 4.5, 4.9, 4.11)"),
    _positive("H", 0.13639704849601675, "m", "Nominal foot depth under the hip H, the body height (eqs. 4.6, 4.10)"),
    Param("dy_AEP", -0.004483583272413608, "m", "Offset of the AEP's vertical coordinate dy_AEP (eq. 4.6)"),
    _positive("chi_hat", 10.0, "N", "Nominal unloading threshold chi_hat on f_n (Section 4.4.3)",
              "f_n >= 0, so lift-off (f_n < chi_hat) needs chi_hat > 0"),
    Param("h_tc", 0.045144595297433324, "m", "Toe clearance h_tc of the swing trajectory (C.17)", lo=0.0,
          why="the foot rises h_tc above the line LO -> AEP (C.17)"),
    _fraction("a1", 0.25, "Fraction a1 of the swing over which the lift-off speed fades (C.6)", False,
              "phi1 = a1 phi_AEP (C.6) divides C.9/C.14 and lies within the swing"),
    _fraction("a_td", 0.1, "Fraction a_td of the stance spent accelerating in x (C.24)", False,
              "phi_td = a_td phi_st (C.24) divides C.29 and lies within the stance"),
    _fraction("a_m", 0.26065540872968307, "Ramp fraction a_m of the stance y speed profile (C.25)", True,
              "phi_m = a_m phi_n (C.25) divides C.33, and phi_m < phi_d"),
    _fraction("a_d", 0.613069394955231, "Decay start fraction a_d of the stance y speed profile (C.26)", True,
              "phi_d = a_d phi_n (C.26) < phi_st: C.33's decay spans phi_st - phi_d > 0"),
    _fraction("kappa", 0.01, "Final ratio kappa of the stance y speed's exponential decay (C.33)", True,
              "C.33 decays as exp(log(kappa) ...): log needs kappa > 0, and kappa = 1 is no decay "
              "(C.32's denominator)"),
    _positive("l[1]", 0.07, "m", "Length l1 of segment 1, the femur (C.37)"),
    _positive("l[2]", 0.08, "m", "Length l2 of segment 2, the tibia (C.37)"),
    _positive("l[3]", 0.05, "m", "Length l3 of segment 3, the metatarsus (C.37)"),
    _gain("Kp[1]", 41.107159659511936, "N.m/rad", "Proportional gain Kp1 of the hip joint (eq. 4.12)"),
    _gain("Kp[2]", 6.093949002181776, "N.m/rad", "Proportional gain Kp2 of the knee joint (eq. 4.12)"),
    _gain("Kp[3]", 30.176354970758773, "N.m/rad", "Proportional gain Kp3 of the ankle joint (eq. 4.12)"),
    _gain("Kd[1]", 0.056, "N.m.s/rad", "Derivative gain Kd1 of the hip joint (eq. 4.12)"),
    _gain("Kd[2]", 0.04, "N.m.s/rad", "Derivative gain Kd2 of the knee joint (eq. 4.12)"),
    _gain("Kd[3]", 0.035, "N.m.s/rad", "Derivative gain Kd3 of the ankle joint (eq. 4.12)"),
    Param("phi_start", 2.0 * math.pi, "rad",
          "Phase phi at initialization: in [0, phi_AEP) in swing, [phi_AEP, 2 pi] in stance (eq. 4.2)",
          lo=0.0, hi=TWO_PI),
    Param("stance_start", True, None, "Initial phase: true = stance, false = swing (Section 4.4.2)",
          kind="Boolean"),
]

DEFAULTS = {p.name: p.start for p in PARAMETERS}
BY_NAME = {p.name: p for p in PARAMETERS}


class ParameterError(ValueError):
    """An invalid parameter value; the message names the parameter and its valid range."""


def _reach(values):
    """(L_min, S): the foot's depth y at the nominal AEP (L_str/2, H - dy_AEP) and PEP
    (-L_str/2, H) must lie in (L_min, S), S = sqrt(L_max^2 - L_str^2/4) (eqs. 4.5-4.10)."""
    L_min, L_max = kinematics.workspace(values["l[1]"], values["l[2]"], values["l[3]"])
    L_str = values["L_str"]
    return L_min, L_max, math.sqrt(max(L_max * L_max - L_str * L_str / 4.0, 0.0))


def bounds(name, values):
    """(lo, hi, lo_open, hi_open) of parameter `name` given the other values: its static
    range narrowed by the relations between the parameters (values must have passed the
    static ranges)."""
    p = BY_NAME[name]
    lo, hi, lo_open, hi_open = p.lo, p.hi, p.lo_open, p.hi_open
    if name == "a_m":
        hi, hi_open = min(hi, values["a_d"]), True
    elif name == "a_d":
        lo, lo_open = max(lo, values["a_m"]), True
    elif name in ("H", "dy_AEP", "L_str"):
        L_min, L_max, S = _reach(values)
        H, dy = values["H"], values["dy_AEP"]
        if name == "H":
            lo, hi = max(lo, L_min + max(dy, 0.0)), min(hi, S + min(dy, 0.0))
        elif name == "dy_AEP":
            lo, hi = max(-H, H - S), min(H, H - L_min)
        else:
            y_max = max(H, H - dy)
            hi = 2.0 * math.sqrt(max(L_max * L_max - y_max * y_max, 0.0))
        lo_open = hi_open = True
    elif name == "phi_start":
        if values["stance_start"]:
            lo = phi_AEP(values["beta"])
        else:
            hi, hi_open = phi_AEP(values["beta"]), True
    return lo, hi, lo_open, hi_open


def with_defaults(defaults, params=None):
    """defaults updated by params (a dict by name); a name not in defaults is a ParameterError."""
    values = dict(defaults)
    if params:
        unknown = set(params) - set(values)
        if unknown:
            raise ParameterError(f"unknown parameter(s): {', '.join(sorted(unknown))}")
        values.update(params)
    return values


def inside(value, lo, hi, lo_open, hi_open):
    return (value > lo if lo_open else value >= lo) and (value < hi if hi_open else value <= hi)


def _finite(values, name):
    v = values[name]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ParameterError(f"parameter {name} = {v!r} is not a finite number")
    return float(v)


def validate(values):
    """Check a full parameter dict; raise ParameterError naming the first bad parameter:
    first each value against its own range (Param), then the relations (bounds())."""
    for p in PARAMETERS:
        if p.name not in values:
            raise ParameterError(f"parameter {p.name} is missing")
        if p.kind == "Real":
            _finite(values, p.name)
    for p in PARAMETERS:
        if p.kind == "Real" and not inside(values[p.name], p.lo, p.hi, p.lo_open, p.hi_open):
            rng = range_text(p.lo, p.hi, p.lo_open, p.hi_open)
            raise ParameterError(f"parameter {p.name} = {values[p.name]!r} is outside its range {rng}"
                                 + (f": {p.why}" if p.why else ""))
    a_m, a_d = values["a_m"], values["a_d"]
    if not a_m < a_d:
        raise ParameterError(f"parameters a_m = {a_m!r}, a_d = {a_d!r} must satisfy 0 < a_m < a_d < 1: "
                             "the y speed ramps up over phi_m, then stays until phi_d (C.25, C.26, C.33)")
    H, L_str, dy = values["H"], values["L_str"], values["dy_AEP"]
    h_lo, h_hi, _, _ = bounds("H", values)
    if not h_lo < H < h_hi:
        l1, l2, l3 = values["l[1]"], values["l[2]"], values["l[3]"]
        raise ParameterError(
            f"parameter H = {H!r} m is out of the leg's reach: with l = ({l1}, {l2}, {l3}) m, "
            f"L_str = {L_str} m and dy_AEP = {dy} m it must lie in ({h_lo:.4f}, {h_hi:.4f}) m "
            "(the nominal AEP and PEP, eqs. 4.5-4.10)")
    if not abs(dy) < H:
        raise ParameterError(f"parameter dy_AEP = {dy!r} m is outside its range (-H, H)")
    phs = values["phi_start"]
    lo, hi, lo_open, hi_open = bounds("phi_start", values)
    if not inside(phs, lo, hi, lo_open, hi_open):
        which, names = ("stance", "[phi_AEP, 2 pi]") if values["stance_start"] else ("swing", "[0, phi_AEP)")
        raise ParameterError(f"parameter phi_start = {phs!r} rad is outside the {which} range {names} = "
                             f"{'(' if lo_open else '['}{lo:.4f}, {hi:.4f}{')' if hi_open else ']'} rad")

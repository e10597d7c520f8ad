"""The coordination rules: a function of the four leg controllers' outputs (stance, phi)
at the current communication point, no state of its own.

Ours, in the spirit of Cruse's rules 1 and 2 as reviewed by Duerr, Schmitz and Cruse
(2004), applied ascending (each hind leg acts on the fore leg of its side: LH -> LF,
RH -> RF), as the seed's Section 5.3 (not in the seed) and the authors' later paper
describe an ascending ipsilateral mechanism:

- rule 1: while the hind leg swings, the fore leg's lift-off is suppressed:
  chi_mod[fore] -= chi_swing;
- rule 2: soon after the hind leg touches down, the fore leg's lift-off is favoured:
  chi_mod[fore] += chi_touchdown (1 - s / window_touchdown) for s = phi_hind - phi_AEP
  in [0, window_touchdown) (the hind leg's phase counts the time since its touchdown:
  it restarts at phi_AEP there and advances at the nominal rate, eq. 4.7);
- rule 3 (off by default): while both swing, the fore leg's swing speeds up:
  omega_mod[fore] += omega_swing;
- contralateral term (off by default): chi_mod[leg] -= chi_contra while the other leg
  of its fore or hind pair swings;
- descending term (off by default): rule 1 from the fore leg to the hind leg of its side:
  while the fore leg swings, the hind leg's lift-off is suppressed: chi_mod[hind] -=
  chi_descend.  With chi_contra, the swing inhibition of the default scenario
  (cosim/scenario/sections.py Inhibition, docs/robustness.md).

The outputs depend on the inputs of the same communication point (direct feedthrough),
but there is no algebraic loop through the controllers: their stance and phi change only
in doStep, not with omega_mod or chi_mod.

Parameters (PARAMETERS below): every term has its own gain and is off when that gain is 0; `enabled = false` switches
the whole mechanism off (all outputs 0), so the controllers are the seed's uncoupled
system.  Signs (Section 4.4.3 of the seed: lift-off iff f_n < chi_hat + chi_mod):
a negative chi_mod makes a lift-off harder (the leg must unload further), a positive one
makes it easier; omega_mod adds to the swing phase speed (eq. 4.3).
"""

import math

from .interface import LEGS
from .params import BY_NAME, Param, ParameterError, inside, range_text, with_defaults

_LC_BETA = BY_NAME["beta"]     # the leg controller's beta: its default and range

PARAMETERS = [
    Param("enabled", True, None, "Coordination on (false: every output is 0, the seed's uncoupled legs)",
          kind="Boolean"),
    Param("beta", _LC_BETA.start, "1", "The leg controllers' duty factor beta: locates phi_AEP = 2 pi (1 - beta) "
          "(eq. 4.2), the phase at which a stance starts", lo=_LC_BETA.lo, hi=_LC_BETA.hi,
          lo_open=_LC_BETA.lo_open, hi_open=_LC_BETA.hi_open),
    Param("chi_swing", 4.0, "N", "Rule 1 (ipsilateral): chi_mod of a fore leg is -chi_swing while the "
          "hind leg of its side swings (its lift-off is suppressed)", lo=0.0, hi=100.0),
    Param("chi_touchdown", 6.0, "N", "Rule 2 (ipsilateral): chi_mod of a fore leg is +chi_touchdown, fading "
          "linearly to 0 over window_touchdown, after the hind leg of its side touches down (its lift-off "
          "is favoured)", lo=0.0, hi=100.0),
    Param("window_touchdown", math.pi / 2.0, "rad", "Rule 2's window in the hind leg's phase after its "
          "touchdown (phi - phi_AEP from 0 to this; at the nominal rate pi/2 is a quarter cycle)",
          lo=0.0, hi=2.0 * math.pi),
    Param("omega_swing", 0.0, "rad/s", "Rule 3 (ipsilateral): omega_mod of a fore leg in swing while the "
          "hind leg of its side also swings (shortens overlapping ipsilateral swings)", lo=-10.0, hi=10.0),
    Param("chi_contra", 0.0, "N", "Contralateral term: chi_mod of every leg is lowered by chi_contra while "
          "the other leg of its pair (LF-RF, LH-RH) swings", lo=0.0, hi=100.0),
    Param("chi_descend", 0.0, "N", "Descending term (rule 1, fore to hind): chi_mod of a hind leg is lowered "
          "by chi_descend while the fore leg of its side swings (its lift-off is suppressed)", lo=0.0, hi=100.0),
]

DEFAULTS = {p.name: p.start for p in PARAMETERS}


def validate(values):
    """Check a full parameter dict; ParameterError lists every bad parameter at once."""
    problems = []
    for p in PARAMETERS:
        if p.name not in values:
            problems.append(f"parameter {p.name} is missing")
            continue
        v = values[p.name]
        if p.kind == "Boolean":
            if not isinstance(v, bool):
                problems.append(f"parameter {p.name} = {v!r} is not a Boolean")
        elif isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            problems.append(f"parameter {p.name} = {v!r} is not a finite number")
        elif not inside(v, p.lo, p.hi, p.lo_open, p.hi_open):
            problems.append(f"parameter {p.name} = {v!r} is outside its range "
                            f"{range_text(p.lo, p.hi, p.lo_open, p.hi_open)}")
    if problems:
        raise ParameterError("; ".join(problems))


HIND_OF = {"LF": "LH", "RF": "RH"}              # ascending, ipsilateral
CONTRA_OF = {"LF": "RF", "RF": "LF", "LH": "RH", "RH": "LH"}


class InputError(ValueError):
    """A non-finite input; the message names it."""


class Coordination:
    def __init__(self, params=None):
        values = with_defaults(DEFAULTS, params)
        validate(values)
        self.p = values
        self.phi_AEP = 2.0 * math.pi * (1.0 - values["beta"])
        self.stance = {leg: True for leg in LEGS}
        self.phi = {leg: 2.0 * math.pi for leg in LEGS}

    def set_inputs(self, stance=None, phi=None):
        """Per-leg sequences in LEGS order (or dicts by leg); all checked before any is set."""
        if phi is not None:
            phi = phi if isinstance(phi, dict) else dict(zip(LEGS, phi))
            for leg, v in phi.items():
                if leg not in self.phi:
                    raise InputError(f"unknown leg {leg}")
                if v - v != 0.0:
                    raise InputError(f"input {leg}.phi = {v!r} is not finite; the previous value is kept")
        if stance is not None:
            stance = stance if isinstance(stance, dict) else dict(zip(LEGS, stance))
            for leg in stance:
                if leg not in self.stance:
                    raise InputError(f"unknown leg {leg}")
            for leg, v in stance.items():
                self.stance[leg] = bool(v)
        if phi is not None:
            for leg, v in phi.items():
                self.phi[leg] = float(v)

    def outputs(self):
        """(omega_mod, chi_mod): two dicts by leg."""
        p = self.p
        omega = {leg: 0.0 for leg in LEGS}
        chi = {leg: 0.0 for leg in LEGS}
        if not p["enabled"]:
            return omega, chi
        for fore, hind in HIND_OF.items():
            if not self.stance[hind]:
                chi[fore] -= p["chi_swing"]                                        # rule 1
                if not self.stance[fore]:
                    omega[fore] += p["omega_swing"]                                # rule 3
            else:
                w = p["window_touchdown"]
                s = self.phi[hind] - self.phi_AEP
                if w > 0.0 and 0.0 <= s < w:
                    chi[fore] += p["chi_touchdown"] * (1.0 - s / w)                # rule 2
        if p["chi_contra"]:
            for leg in LEGS:
                if not self.stance[CONTRA_OF[leg]]:
                    chi[leg] -= p["chi_contra"]
        if p["chi_descend"]:
            for fore, hind in HIND_OF.items():
                if not self.stance[fore]:
                    chi[hind] -= p["chi_descend"]
        return omega, chi

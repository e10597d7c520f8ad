"""An opt-in addition: the unloading threshold follows each leg's own mean load.

The seed sets chi_hat "slightly less than one fourth of the model weight" (Section 4.4.3):
a fixed number that is right for one robot on flat ground.  On a slope the fore and hind
legs share the weight unequally, and a payload changes the weight: chi_hat / (load) moves,
and with it the stances the rule cuts (cosim/analysis/statics.py), so the gait changes pattern.

This module keeps the ratio instead: per leg, a slow first-order mean of its f_n (time
constant tau_s, started at the nominal quarter weight W/4), and the threshold

    chi_hat + chi_mod = (chi_hat / (W/4)) x mean f_n of the leg,

entered through the controller's chi_mod input (Section 4.4.3: lift-off when f_n < chi_hat
+ chi_mod), added to what a coordination gives.  The seed's rules are unchanged; with
adaptation.load_threshold = false (the seed's controller) nothing is computed and the walk
is bit for bit the one without this module.
"""

from cosim.adaptation.base import Adaptation, WalkContext


class LoadThreshold(Adaptation):
    """chi_mod per leg from the legs' f_n: update(f_n) once per communication step h."""

    name = "load_threshold"
    modulates = True

    def __init__(self, chi_hats, quarter_weight, tau_s, h):
        if not tau_s > 0:
            raise ValueError(f"adaptation.tau_s = {tau_s!r} must be > 0")
        self.chi_hats = list(chi_hats)
        self.ratios = [c / quarter_weight for c in chi_hats]
        self.mean = [quarter_weight] * len(self.chi_hats)
        self.a = min(1.0, h / tau_s)

    def update(self, f_n, t=None):
        """The legs' chi_mod [N] after this step's f_n [N] (in LEGS order)."""
        a = self.a
        self.mean = [m + a * (f - m) for m, f in zip(self.mean, f_n)]
        return [r * m - c for r, m, c in zip(self.ratios, self.mean, self.chi_hats)]

    def modulation(self, t, rows, stance, phi):
        """chi_mod from this step's f_n, the rows' first values (no omega_mod)."""
        return None, self.update([r[0] for r in rows], t)


def load_threshold(scenario, context: WalkContext) -> LoadThreshold | None:
    """The scenario's LoadThreshold (adaptation.load_threshold), or None when it is off."""
    if not scenario.adaptation.load_threshold:
        return None
    return LoadThreshold([context.params[leg]["chi_hat"] for leg in context.legs], context.weight / 4,
                         scenario.adaptation.tau_s, context.h)

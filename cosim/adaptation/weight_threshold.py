"""An opt-in addition: the unloading threshold scales with the weight the feet measure.

The seed sets chi_hat "slightly less than one fourth of the model weight" (Section 4.4.3):
a fixed number, right for one robot.  A payload raises the weight, so chi_hat / (W/4)
falls, and with it the stances the rule cuts (cosim/analysis/statics.py).

This module keeps the ratio.  It estimates the weight from the four foot force sensors, a
first-order mean of their sum with time constant tau_s, started at the robot's nominal
weight W (the URDF's masses) and updated at every communication step from the placement on
(the settle included, so that a payload carried from the start is weighed while standing).
With e = estimate / W - 1, each leg's threshold becomes

    chi_hat + chi_mod = chi_hat (1 + e)      if |e| > DEAD_BAND,   else chi_hat,

entered through the controller's chi_mod input (lift-off iff f_n < chi_hat + chi_mod),
added to what a coordination gives.  The seed's rules are unchanged.  The dead band makes
the addition inert where the weight is the nominal one: on flat ground, on 12 deg slopes,
under 8 N.s pushes, over a 2 cm step and 1 cm rough ground the estimate stays inside it and
the walk is bit for bit the seed's controller's (tests/test_weight_threshold.py); it acts
from a change of weight of DEAD_BAND on (and on rough ground of 4 cm, where the sensed
normal forces add up to more than the weight).  Off by default (adaptation.weight_threshold;
its ablation in docs/robustness.md); native master only where it acts (a payload).
"""

from cosim.adaptation.base import Adaptation, WalkContext

DEAD_BAND = 0.05     # |estimate / W - 1| at or below which chi_mod is 0


class WeightThreshold(Adaptation):
    """chi_mod per leg from the sum of the legs' f_n: update(f_n) once per communication step h."""

    name = "weight_threshold"
    modulates = True

    def __init__(self, chi_hats, weight, tau_s, h):
        if not tau_s > 0:
            raise ValueError(f"adaptation.tau_s = {tau_s!r} must be > 0")
        if not weight > 0:
            raise ValueError(f"the robot's weight {weight!r} N must be > 0")
        self.chi_hats = list(chi_hats)
        self.weight = weight
        self.estimate = weight
        self.a = min(1.0, h / tau_s)
        self.zero = [0.0] * len(self.chi_hats)
        self.engaged_at = None       # the first time chi_mod was not 0 (None: never)

    @property
    def ratio(self):
        """estimate / W - 1: the relative change of weight seen."""
        return self.estimate / self.weight - 1.0

    def update(self, f_n, t=None):
        """The legs' chi_mod [N] after this step's f_n [N] (in LEGS order)."""
        self.estimate += self.a * (sum(f_n) - self.estimate)
        e = self.estimate / self.weight - 1.0
        if -DEAD_BAND <= e <= DEAD_BAND:
            return self.zero
        if self.engaged_at is None:
            self.engaged_at = t
        return [c * e for c in self.chi_hats]

    def settle(self, rows):
        """It weighs the standing robot (a payload carried from the start)."""
        self.update([r[0] for r in rows])

    def modulation(self, t, rows, stance, phi):
        """chi_mod from this step's f_n, the rows' first values (no omega_mod)."""
        return None, self.update([r[0] for r in rows], t)

    def report(self):
        """What the walk's summary says of it."""
        return {"engaged_at_s": self.engaged_at, "weight_ratio": 1.0 + self.ratio, "dead_band": DEAD_BAND}


def weight_threshold(scenario, context: WalkContext) -> WeightThreshold | None:
    """The scenario's WeightThreshold, or None when it is off or superseded by the per-leg
    load-following threshold (adaptation.load_threshold, which already follows the load)."""
    if not scenario.adaptation.weight_threshold or scenario.adaptation.load_threshold:
        return None
    return WeightThreshold([context.params[leg]["chi_hat"] for leg in context.legs], context.weight,
                           scenario.adaptation.tau_s, context.h)

"""The timed baseline, an ablation: the same leg controller with its phases timed by the
oscillator alone, the load feedback cut out.

The seed's rules (Section 4.4.3) stay as they are; only the force signal they read is
replaced: a leg controller of the baseline receives, instead of the sensor's f_n,

    stance: LOADED until its phase is held at its end (phi = 2 pi), then 0
    swing:  0 until its phase is held at its end (phi = phi_AEP), then LOADED

so that stance -> swing happens at phi = 2 pi (f_n < chi_hat + chi_mod, the gate long open)
and swing -> stance at phi = phi_AEP (f_n > 0, the gate phi_AEP / 2 passed): the nominal
oscillator's timing, whatever the feet feel.  Trajectories (Appendix C), inverse kinematics
and the PD law are the controller's own.  The phase read is the controller's output after
its last step (the value the next doStep starts from).  Never the default: the scenario's
ablation.timed_transitions switches it on (native master only).
"""

from cosim.adaptation.base import Adaptation, WalkContext
from cosim.scenario.errors import ScenarioError
from lc_core.oscillator import TWO_PI, phi_AEP

LOADED = 1.0e3      # N: above any unloading threshold chi_hat + chi_mod a scenario admits


def timed_f_n(stance, phi, phi_aep):
    """The force the baseline feeds one controller (see the module doc)."""
    if stance:
        return 0.0 if phi >= TWO_PI else LOADED
    return LOADED if phi >= phi_aep else 0.0


def timed_inputs(inputs, stances, phases, phi_aeps):
    """The plant's per-leg input rows with f_n (their first value) replaced by timed_f_n."""
    return [(timed_f_n(s, ph, a), *row[1:]) for row, s, ph, a in zip(inputs, stances, phases, phi_aeps)]


def phi_aeps(scenario, legs):
    """phi_AEP of each leg (eq. 4.2); ScenarioError where the baseline's LOADED would not be
    above the unloading threshold, or with the load-following threshold (which reads f_n)."""
    chi = max(scenario.controllers[leg].chi_hat for leg in legs)
    if scenario.coordination.enabled:
        chi += scenario.coordination.chi_touchdown        # the largest chi_mod it gives (rule 2)
    problems = []
    if not chi < LOADED:
        problems.append(f"ablation.timed_transitions feeds f_n = {LOADED:g} N for a loaded leg: the unloading "
                        f"threshold (chi_hat + chi_mod up to {chi:g} N) must stay below it")
    if scenario.adaptation.load_threshold:
        problems.append("ablation.timed_transitions and adaptation.load_threshold exclude each other: "
                        "the threshold would follow the baseline's timed f_n")
    if problems:
        raise ScenarioError(problems)
    return [phi_AEP(scenario.controllers[leg].beta) for leg in legs]


class TimedBaseline(Adaptation):
    """The baseline as an adaptation: the f_n each controller receives, timed by its phase."""

    name = "timed_baseline"
    transforms_inputs = True

    def __init__(self, phi_aeps: list):
        self.phi_aeps = phi_aeps

    def inputs(self, rows, stance, phi):
        """The plant's rows with f_n replaced by timed_f_n."""
        return timed_inputs(rows, stance, phi, self.phi_aeps)


def timed_baseline(scenario, context: WalkContext) -> TimedBaseline | None:
    """The scenario's timed baseline (ablation.timed_transitions), or None when it is off."""
    return TimedBaseline(phi_aeps(scenario, context.legs)) if scenario.ablation.timed_transitions else None

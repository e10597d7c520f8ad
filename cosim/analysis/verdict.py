"""The walk's verdict: the pattern found, whether it is locked, what ended the stances, and
the stance each leg keeps beside what the statics predicts for that pattern.

    fields = verdict_fields(legs, gait, scenario, robot)   # merged into summary.json
    line = verdict_line(summary)                            # the walk's last line

Per leg (summary.json legs[LEG]):
- stroke_fraction: the measured stance stroke over the nominal one, stride_length_m / L_str
  (the share of the stance trajectory, C.29-C.34, that the foot covered before lift-off);
- statics: what cosim.analysis.statics predicts for the pattern found (the nominal pattern at the
  scenario's beta, L_str, chi_hat and robot): stance_fraction = the share of the stance at
  which the unloading rule would end it (1 = it runs to its end), min_load_gate_open_N =
  the smallest load once its phase gate is open.  A short stance whose stroke_fraction is
  near the statics' stance_fraction is the pattern's tripod statics, not a fault.
Whole walk: locked (every leg's phase coherence >= LOCKED_COHERENCE, in a classified
pattern), liftoffs_by_unloading (the share of all lift-offs after the warm-up triggered by
the load condition, Section 4.4.3, the phase gate already open) and verdict (one line).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from cosim.analysis.gait import GAIT_TEMPLATES, LOCKED_COHERENCE, is_locked  # noqa: F401  (the verdict's)
from cosim.analysis.statics import stance_report
from lc_core.interface import LEGS

STALLED = "stalled"       # the first word of a stall's status (cosim.masters.stall)


def _mean(scenario: Any, name: str) -> float:
    return sum(getattr(scenario.controllers[leg], name) for leg in LEGS) / len(LEGS)


def leg_statics(pattern: str, scenario: Any, robot: Any) -> dict[str, dict[str, Any]] | None:
    """{leg: {"pattern", "stance_fraction", "min_load_gate_open_N"}} of cosim.analysis.statics for a
    template pattern (beta, L_str and chi_hat averaged over the legs, as `cosim statics`
    does); None for "irregular" or "none"."""
    if pattern not in GAIT_TEMPLATES:
        return None
    legs, _ = stance_report(pattern, _mean(scenario, "beta"), _mean(scenario, "L_str"), robot,
                            _mean(scenario, "chi_hat"))
    return {leg: {"pattern": pattern, "stance_fraction": r["cut"],
                  "min_load_gate_open_N": r["min_load_gate_open_N"]} for leg, r in legs.items()}




def liftoffs_by_unloading(legs: Mapping[str, Mapping[str, Any]]) -> float | None:
    """The share of the lift-offs of all legs triggered by unloading (trigger "load"), or
    None without a classified lift-off."""
    n = 0
    load = 0.0
    for leg in LEGS:
        trig = legs[leg].get("liftoff_trigger")
        if trig and trig["n"]:
            n += trig["n"]
            load += trig["load"] * trig["n"]
    return load / n if n else None


def verdict_fields(legs: dict[str, dict[str, Any]], gait: str, scenario: Any, robot: Any) -> dict[str, Any]:
    """The verdict's summary fields; adds stroke_fraction and statics to each legs[LEG]."""
    statics = leg_statics(gait, scenario, robot)
    for leg in LEGS:
        stride = legs[leg].get("stride_length_m")
        L_str = scenario.controllers[leg].L_str
        legs[leg]["stroke_fraction"] = None if stride is None else stride / L_str
        legs[leg]["statics"] = None if statics is None else statics[leg]
    locked = is_locked(gait, {leg: legs[leg].get("phase_coherence") for leg in LEGS})
    share = liftoffs_by_unloading(legs)
    if scenario.ablation.timed_transitions:
        by = "phases timed by the oscillator (ablation: f_n ignored)"
    else:
        by = "no lift-off classified" if share is None else f"{share:.0%} of lift-offs by unloading"
    return {"locked": locked, "liftoffs_by_unloading": share,
            "verdict": f"{gait}, {'locked' if locked else 'not locked'}, {by}"}


def verdict_line(summary: Mapping[str, Any]) -> str:
    """The verdict and, per leg, the stroke kept beside the statics' stance fraction."""
    parts = []
    for leg in LEGS:
        d = summary["legs"][leg]
        kept = "-" if d.get("stroke_fraction") is None else f"{d['stroke_fraction']:.2f}"
        st = d.get("statics")
        parts.append(f"{leg} {kept}" + ("" if st is None else f" ({st['stance_fraction']:.2f})"))
    return (f"{summary['verdict']}; stance stroke / L_str, (statics' stance fraction): "
            + ", ".join(parts))

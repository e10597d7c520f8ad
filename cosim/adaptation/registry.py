"""The opt-in adaptations of a scenario, in the order their modulations add up.

Each entry makes the scenario's adaptation, or None when the scenario does not ask for it.
The swing inhibition and the coordination rules are an adaptation too, made by the masters
(they run Coordination.fmu): cosim.masters.coordination, ahead of these.
"""

from __future__ import annotations

from collections.abc import Callable

from cosim.adaptation.base import Adaptation, WalkContext
from cosim.adaptation.load_threshold import load_threshold
from cosim.adaptation.timed_baseline import timed_baseline
from cosim.adaptation.weight_threshold import weight_threshold

Factory = Callable[..., Adaptation | None]

REGISTRY: tuple[tuple[str, Factory], ...] = (
    ("timed_baseline", timed_baseline),       # ablation.timed_transitions: the f_n the controllers read
    ("load_threshold", load_threshold),       # adaptation.load_threshold: chi_mod
    ("weight_threshold", weight_threshold),   # adaptation.weight_threshold: chi_mod
)


def adaptations(scenario, context: WalkContext) -> list[Adaptation]:
    """The scenario's opt-in adaptations (none in the default scenario)."""
    made = (make(scenario, context) for _, make in REGISTRY)
    return [a for a in made if a is not None]

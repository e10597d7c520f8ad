"""The coordination (Coordination.fmu, or its core in-process) as an adaptation of the walk.

Its outputs omega_mod, chi_mod are direct feedthrough of the legs' stance and phase at t
(the swing inhibition and the coordination rules, lc_core.coordination); it steps after
the controllers.  It comes first among a walk's adaptations: the others' chi_mod add to its.
"""

from __future__ import annotations

from pathlib import Path

from cosim.adaptation.base import Adaptation
from cosim.masters.banks import DirectCoordination, FMUCoordination


class CoordinationAdaptation(Adaptation):
    """One coordination instance behind the Adaptation interface."""

    name = "coordination"
    modulates = True

    def __init__(self, coordination: FMUCoordination | DirectCoordination):
        self.coordination = coordination

    def modulation(self, t, rows, stance, phi):
        """(omega_mod, chi_mod) from the stance and phase at t."""
        return self.coordination.exchange(stance, phi)

    def step(self, t, h):
        self.coordination.step(t, h)

    def close(self):
        self.coordination.close()


def coordination(scenario, legs, backend: str, fmu_path: Path | None,
                 stance, phi) -> CoordinationAdaptation | None:
    """The scenario's coordination ([coordination] or [inhibition] on), initialized with the
    controllers' start stance and phase (backend "fmu": Coordination.fmu at fmu_path,
    "direct": the core); None without one."""
    if not scenario.coordinated:
        return None
    params = scenario.coordination_params()
    made: FMUCoordination | DirectCoordination
    if backend == "fmu":
        if fmu_path is None:
            raise ValueError("the coordination of backend 'fmu' needs its Coordination.fmu")
        made = FMUCoordination(fmu_path, legs, params)
    else:
        made = DirectCoordination(legs, params)
    made.initialize(0.0, stance, phi)
    return CoordinationAdaptation(made)

"""The one interface of an adaptation, as the native master's loop calls it.

An adaptation is a source outside the seed's controller of what the controllers read: their
modulation inputs omega_mod (eq. 4.3) and chi_mod (the unloading threshold chi_hat + chi_mod,
Section 4.4.3), or the force f_n they decide on.  The loop calls, per communication step t:

    inputs = a.inputs(inputs, stance, phi)               # the rows the controllers receive
    omega_mod, chi_mod = a.modulation(t, rows, stance, phi)  # None: this source gives none
    a.step(t, h)                                         # after the controllers stepped

and a.settle(rows) at each step of the settle phase, a.report() into the summary, a.close()
at the end.  The modulations of several sources add up (in the registry's order).  Adding
an adaptation: its own module (a subclass of Adaptation) and one entry in
cosim.adaptation.registry; the loop does not change.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

Rows = Sequence[Sequence[float]]   # per leg: (f_n, theta[1..3], dtheta[1..3])
Modulation = tuple[Sequence[float] | None, Sequence[float] | None]   # (omega_mod, chi_mod), per leg


@dataclass(frozen=True)
class WalkContext:
    """What an adaptation may know of the walk before it starts."""
    legs: tuple[str, ...]
    params: dict          # leg -> the controller's FMU parameters (chi_hat, beta, ...)
    weight: float         # the robot's weight [N] (the URDF's masses)
    h: float              # the communication step [s]


class Adaptation:
    """A modulation source; every method a no-op by default (override what it does).

    `name` keys its report in the summary; `transforms_inputs` and `modulates` tell the
    loop which of inputs() and modulation() it must call (the others are never called)."""

    name = "adaptation"
    transforms_inputs = False
    modulates = False

    def settle(self, rows: Rows) -> None:
        """One step of the settle phase (before t = 0), with the plant's rows (f_n first)."""

    def inputs(self, rows: Rows, stance: Sequence[bool], phi: Sequence[float]) -> Rows:
        """The rows the controllers receive at this step (default: the plant's)."""
        return rows

    def modulation(self, t: float, rows: Rows, stance: Sequence[bool],
                   phi: Sequence[float]) -> Modulation:
        """(omega_mod, chi_mod) per leg at t from the sensed forces and the controllers'
        stance and phase at t; None for a modulation this source does not give."""
        return None, None

    def step(self, t: float, h: float) -> None:
        """After the controllers' step over [t, t + h]."""

    def report(self) -> dict | None:
        """What the walk's summary says of it (None: nothing)."""
        return None

    def close(self) -> None:
        """Release what it holds (an FMU)."""

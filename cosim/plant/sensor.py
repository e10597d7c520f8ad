"""The foot force sensor: what the leg controller sees as f_n, one value per leg and
communication step.  Pure Python, no PyBullet.

Raw contact forces chatter at impacts and a plain low-pass would leave a tail after lift-off
that reads as contact; the model is a first-order low-pass (exact for a held input) that any
contact makes positive at once, and an exact release to 0 in the air below release_floor
(docs/walk-and-robot.md, "The plant and the sensor": the model and the defaults' reasons).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass


@dataclass(frozen=True)
class SensorParams:
    """Parameters of the foot force sensor model."""
    filter_tau: float = 0.020543521011269675   # [s] time constant of the first-order low-pass; 0 = off
    release_floor: float = 0.5     # [N] below this, with no contact during the step, f_n = 0

    def __post_init__(self) -> None:
        for name in ("filter_tau", "release_floor"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                raise ValueError(f"sensor parameter {name} = {v!r} must be a finite number >= 0")


class ForceSensor:
    """One foot's force sensor: update(mean_force, had_contact) once per step of length dt [s]."""

    __slots__ = ("params", "dt", "_a", "_floor", "value")

    def __init__(self, filter_tau: float = SensorParams.filter_tau, release_floor: float = SensorParams.release_floor,
                 dt: float = 1e-3) -> None:
        self.params = SensorParams(filter_tau, release_floor)
        if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
            raise ValueError(f"sensor step dt = {dt!r} must be a finite number > 0")
        self.dt = float(dt)
        tau = self.params.filter_tau
        self._a = 1.0 if tau == 0 else -math.expm1(-self.dt / tau)   # 1 - exp(-dt/tau)
        self._floor = self.params.release_floor
        self.value = 0.0

    @classmethod
    def from_params(cls, params: SensorParams, dt: float) -> ForceSensor:
        """A sensor of these parameters stepped every dt [s]."""
        return cls(params.filter_tau, params.release_floor, dt)

    @property
    def filter_tau(self) -> float:
        """[s], the low-pass's time constant."""
        return self.params.filter_tau

    @property
    def release_floor(self) -> float:
        """[N], the release threshold without contact."""
        return self.params.release_floor

    def reset(self, value: float = 0.0) -> None:
        """Forget the history: the output restarts from value [N] (default 0)."""
        self.value = float(value)

    def update(self, mean_force: float, had_contact: bool) -> float:
        """Advance one step with the step's mean raw normal force [N]; return f_n [N]."""
        return update_all((self,), (mean_force,), (had_contact,))[0]


_TINY = math.ulp(0.0)


def update_all(sensors: Sequence[ForceSensor], mean_forces: Sequence[float],
               had_contacts: Sequence[bool]) -> list[float]:
    """ForceSensor.update of each sensor with its mean force and contact flag, in one call
    (the plant's per-step path); the list of the new f_n [N]."""
    out = []
    for s, mean_force, had_contact in zip(sensors, mean_forces, had_contacts):
        x = max(float(mean_force), 0.0)
        v = s.value
        y = v + s._a * (x - v)
        if had_contact:
            if not y > 0.0:                 # only with a zero mean force reported as contact
                y = max(x, _TINY)
        elif y < s._floor:
            y = 0.0
        s.value = y
        out.append(y)
    return out

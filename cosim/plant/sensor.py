"""Foot force sensor model: what the leg controller sees as f_n (one value per leg
per communication step).  Pure Python, no PyBullet.

The controller uses f_n twice (seed Section 4.4.3): touchdown (swing -> stance) needs
f_n > 0 to mean "the foot is touching the ground", and unloading (stance -> swing)
compares f_n with chi_hat = 10 N.  Raw simulated contact forces are not fit for
either: they chatter at impacts (spikes, and zeros during the bounces) and a plain
low-pass filter would leave a decaying tail after lift-off that reads as contact.
The model, in three stages, per leg and communication step of length dt:

1. Raw force (done by the plant): at every physics sub-step the normal forces of all
   the foot's contact points with the ground are summed; these sums are averaged
   over the dt / h sub-steps of the communication step -> mean_force [N].
   had_contact is true when at least one sub-step had a positive sum.
2. Low-pass: first-order filter with time constant filter_tau [s], discretised
   exactly for an input held over dt (zero-order hold):
       y <- y + a (mean_force - y),   a = 1 - exp(-dt / filter_tau)
   filter_tau = 0 turns the filter off (y = mean_force).  With contact (mean_force
   > 0, y >= 0, 0 < a <= 1) the result is >= a * mean_force > 0: any contact makes the
   output positive immediately, in the same step.
3. Release: when the foot had no contact at all during the step and y has decayed
   below release_floor [N], the output is set to exactly 0 (and so is the filter
   state).  A foot in the air therefore reads exactly 0 a short, bounded time after
   lift-off, about filter_tau * ln(f_LO / release_floor) (62 ms for f_LO = 10 N with
   the defaults), and never a positive tail that would trigger a false touchdown.
   During contact the floor does not apply, so light contact still reads > 0.

Defaults (SensorParams), the ones of every master and of QuadrupedPlant.fmu:
  filter_tau = 20.5 ms: the locked walk's sensor (a tuner study's value; the seed gives
  no sensor model).  Its bandwidth (~8 Hz) passes the load changes of a 0.85 s cycle
  and removes the impact spikes and the solver's chatter; with a 5 ms filter (the named
  scenario seed-values) the walk of the default robot does not lock (docs/studies.md).
  release_floor = 0.5 N: 1/20 of chi_hat, so the unloading decision is never affected
  (it happens above 10 N), and the tail after lift-off is zeroed within ~60 ms, before
  the controller's first possible touchdown (half a swing, ~120 ms).
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class SensorParams:
    """Parameters of the foot force sensor model (see the module docstring)."""
    filter_tau: float = 0.020543521011269675   # [s] time constant of the first-order low-pass; 0 = off
    release_floor: float = 0.5     # [N] below this, with no contact during the step, f_n = 0

    def __post_init__(self):
        for name in ("filter_tau", "release_floor"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                raise ValueError(f"sensor parameter {name} = {v!r} must be a finite number >= 0")


class ForceSensor:
    """One foot's force sensor: update(mean_force, had_contact) once per step of length dt [s]."""

    __slots__ = ("params", "dt", "_a", "_floor", "value")

    def __init__(self, filter_tau=SensorParams.filter_tau, release_floor=SensorParams.release_floor,
                 dt=1e-3):
        self.params = SensorParams(filter_tau, release_floor)
        if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
            raise ValueError(f"sensor step dt = {dt!r} must be a finite number > 0")
        self.dt = float(dt)
        tau = self.params.filter_tau
        self._a = 1.0 if tau == 0 else -math.expm1(-self.dt / tau)   # 1 - exp(-dt/tau)
        self._floor = self.params.release_floor
        self.value = 0.0

    @classmethod
    def from_params(cls, params: SensorParams, dt):
        return cls(params.filter_tau, params.release_floor, dt)

    @property
    def filter_tau(self):
        return self.params.filter_tau

    @property
    def release_floor(self):
        return self.params.release_floor

    def reset(self, value=0.0):
        """Forget the history: the output restarts from value [N] (default 0)."""
        self.value = float(value)

    def update(self, mean_force, had_contact):
        """Advance one step with the step's mean raw normal force [N]; return f_n [N]."""
        return update_all((self,), (mean_force,), (had_contact,))[0]


_TINY = math.ulp(0.0)


def update_all(sensors, mean_forces, had_contacts):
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

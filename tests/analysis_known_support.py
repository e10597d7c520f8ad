"""The stated patterns of the known-answer tests of the gait figures (tests/test_analysis_known_*.py, issue 26).

The records are synthetic, built from a stated pattern (class Pattern): per leg a touchdown
offset vs LF, a duty factor, a cycle time, a stance stroke (the foot's x in the hip frame
from +stroke/2 at touchdown to -stroke/2 at lift-off), the body's advance per cycle (the
footprint stride), what triggered each lift-off and touchdown (the (f_n, phi, chi) at the
switching step and one step before, as cosim.masters.native.run_walk records them), an optional
drift of an offset, a missing step and an extra one (a bounce); records() samples them.
From these the figures of cosim.analysis.gait (gait_figures, hildebrand_figures, trunk_figures,
support_figures, drift_figures, trigger_shares, classify) and of cosim.masters.native.summarize must
come back exactly (to 1e-9, float rounding) or within the tolerance stated at the assertion.
"""

import math
from dataclasses import dataclass, field

import numpy as np
import pytest

from cosim.analysis import gait as analysis
from cosim.analysis.gait import (
    GAIT_TEMPLATES,
    phase_at_AEP,
)
from lc_core.interface import LEGS
from lc_core.oscillator import TWO_PI

EXACT = 1e-9
BETA = 0.75
CHI = 12.0
AEP = phase_at_AEP(BETA)            # 2 pi (1 - beta), eq. 4.2
GATE_LO = AEP + math.pi / 2.0       # lift-off gate (Section 4.4.3)
GATE_TD = AEP / 2.0                 # touchdown gate
FOLLOWERS = ("RF", "LH", "RH")
Y_FOOT = {"LF": 0.1, "RF": -0.1, "LH": 0.1, "RH": -0.1}

# (at, before): (f_n, phi, chi) at the switching step and one step before, for each cause;
# "end" is a lift-off (touchdown) by load with the phase held at 2 pi (phi_AEP)
CAUSES = {
    "liftoff": {"load": ((CHI - 1, GATE_LO + 0.2, CHI), (CHI + 1, GATE_LO + 0.1, CHI)),
                "phase": ((CHI - 1, GATE_LO + 0.01, CHI), (CHI - 1, GATE_LO - 0.01, CHI)),
                "both": ((CHI - 1, GATE_LO + 0.01, CHI), (CHI + 1, GATE_LO - 0.01, CHI)),
                "end": ((CHI - 1, TWO_PI, CHI), (CHI + 1, TWO_PI, CHI))},
    "touchdown": {"load": ((1.0, GATE_TD + 0.2, CHI), (0.0, GATE_TD + 0.1, CHI)),
                  "phase": ((1.0, GATE_TD + 0.01, CHI), (1.0, GATE_TD - 0.01, CHI)),
                  "both": ((1.0, GATE_TD + 0.01, CHI), (0.0, GATE_TD - 0.01, CHI)),
                  "end": ((1.0, AEP, CHI), (0.0, AEP, CHI))},
}


@dataclass
class Pattern:
    offsets: dict                       # leg: touchdown offset vs LF [cycle]
    duty: float = 0.75
    cycle: float = 1.0                  # s
    n: int = 12                         # cycles
    stroke: float = 0.06                # m
    advance: float = 0.08               # m per cycle
    liftoff_by: dict = field(default_factory=dict)      # leg: causes, cycled over the steps
    touchdown_by: dict = field(default_factory=dict)
    drift: dict = field(default_factory=dict)           # leg: offset change per cycle
    jitter: dict = field(default_factory=dict)          # leg: offset additions, cycled over the steps
    sideways: float = 0.0               # m per cycle: the feet's world y moves too
    missing: tuple = ()                 # (leg, k): step k's touchdown and lift-off not recorded
    extra: dict = field(default_factory=dict)           # (leg, k): (a, b) lift-off a s after
    #                                     step k's touchdown, down again b s later

    def td(self, leg, k):
        jit = self.jitter.get(leg, (0.0,))
        return (k + self.offsets[leg] + self.drift.get(leg, 0.0) * k + jit[k % len(jit)]) * self.cycle

    def transitions(self):
        tr = []
        for leg in LEGS:
            for k in range(self.n):
                if (leg, k) in self.missing:
                    continue
                t0 = self.td(leg, k)
                xy = (k * self.advance, Y_FOOT[leg] + k * self.sideways)
                lo = self.liftoff_by.get(leg, ("load",))
                tdc = self.touchdown_by.get(leg, ("load",))
                tr.append((t0, leg, "touchdown", xy, self.stroke / 2) + CAUSES["touchdown"][tdc[k % len(tdc)]])
                tr.append((t0 + self.duty * self.cycle, leg, "liftoff", xy, -self.stroke / 2)
                          + CAUSES["liftoff"][lo[k % len(lo)]])
                if (leg, k) in self.extra:
                    a, b = self.extra[leg, k]
                    tr.append((t0 + a, leg, "liftoff", xy, self.stroke / 2 - 0.01) + CAUSES["liftoff"]["load"])
                    tr.append((t0 + a + b, leg, "touchdown", xy, self.stroke / 2 - 0.01)
                              + CAUSES["touchdown"]["load"])
        return sorted(tr, key=lambda e: (e[0], LEGS.index(e[1])))


def lsw(**kw):
    """The lateral-sequence walk (touchdowns of RF, LH, RH at 0.5, 0.75, 0.25 of LF's cycle)."""
    return Pattern({"LF": 0.0, **dict(zip(FOLLOWERS, GAIT_TEMPLATES["lateral-sequence walk"]))}, **kw)


def approx(x, tol=EXACT):
    return pytest.approx(x, abs=tol)


def circ(a, b):
    return analysis.circular_distance(a % 1.0, b % 1.0)


def records(p, dt_per_cycle=1000, speed_by_feet=(0.0, 0.0, 0.2, 0.3, 0.4), loads=None, yaw_rate=0.0, **extra):
    """Records (cosim.masters.native.record_dtype) sampled dt_per_cycle times per cycle from pattern p
    (offsets on that grid): the stance flags, f_n = the leg's load in stance (0 in swing),
    the forward speed by the number of feet down, the yaw at yaw_rate [rad/s]."""
    from cosim.masters.native import record_dtype

    loads = loads or {"LF": 10.0, "RF": 20.0, "LH": 30.0, "RH": 40.0}
    N = p.n * dt_per_cycle
    i = np.arange(N)
    rec = np.zeros(N, dtype=record_dtype())
    rec["time"] = i * p.cycle / dt_per_cycle
    stance_len = round(p.duty * dt_per_cycle)
    for leg in LEGS:
        down = (i - round(p.offsets[leg] * dt_per_cycle)) % dt_per_cycle < stance_len
        rec[f"{leg}_stance"] = down
        rec[f"{leg}_f_n"] = np.where(down, loads[leg], 0.0)
    feet = sum(rec[f"{leg}_stance"].astype(int) for leg in LEGS)
    rec["speed"] = np.asarray(speed_by_feet)[feet]
    rec["yaw"] = yaw_rate * rec["time"]
    for k, v in extra.items():
        rec[k] = v
    return rec

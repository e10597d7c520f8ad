"""Static leg loads of a nominal gait: which stances the seed's unloading rule would cut.

    legs, dynamic = stance_report(pattern, beta, L_str, robot, chi)   # per leg "cut", loads [N]

The seed ends a stance when the foot's load falls below chi_hat once the phase gate is open
(Section 4.4.3); to first order whether a pattern can last under that rule is statics: a
rigid level trunk on equal vertical leg springs, the nominal pattern's feet under the hips
(the model and what it shows: docs/studies.md, "Statics of the support: why stances end early").
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from cosim.analysis.gait import GAIT_TEMPLATES
from lc_core.interface import LEGS

PATTERNS = tuple(GAIT_TEMPLATES)
SAMPLES = 400                    # moments per cycle
GATE_CYCLES = 0.25               # phi > phi_AEP + pi/2: a quarter cycle after touchdown at omega_hat


class StaticsError(ValueError):
    """A support the statics cannot solve (fewer than three feet, or collinear ones), or an
    unknown pattern; the command exits 3 with the message."""


def support_loads(feet: Mapping[str, tuple[float, float]], com: tuple[float, float],
                  weight: float) -> dict[str, float]:
    """Vertical loads [N] of the feet {leg: (x, y)} holding `weight` [N] with its CoM at
    com = (x, y): equal vertical springs under a rigid body, F_i = a + b x_i + c y_i.
    Raises StaticsError for fewer than three feet or feet on one line."""
    if len(feet) == 2:
        return _lever(feet, com, weight)
    if len(feet) < 2:
        raise StaticsError(f"{len(feet)} foot on the ground: no static support")
    P = np.array([(1.0, x, y) for x, y in feet.values()])
    # sum F = W, sum F x = W cx, sum F y = W cy with F = P (a, b, c)
    m = P.T @ P
    if abs(np.linalg.det(m)) < 1e-12:
        raise StaticsError(f"feet {sorted(feet)} are on one line: no static support")
    abc = np.linalg.solve(m, [weight, weight * com[0], weight * com[1]])
    return {leg: float(f) for leg, f in zip(feet, P @ abc)}


def _lever(feet: Mapping[str, tuple[float, float]], com: tuple[float, float], weight: float) -> dict[str, float]:
    """Two feet: the lever rule at the CoM's projection onto their line (the moment about
    that line is not balanced: the body tips about it, a dynamic support)."""
    (l0, (x0, y0)), (l1, (x1, y1)) = feet.items()
    dx, dy = x1 - x0, y1 - y0
    n2 = dx * dx + dy * dy
    if n2 < 1e-12:
        raise StaticsError(f"feet {l0} and {l1} at one point: no static support")
    s = ((com[0] - x0) * dx + (com[1] - y0) * dy) / n2
    return {l0: (1.0 - s) * weight, l1: s * weight}


def robot_com(robot: Any) -> tuple[float, float]:
    """(x, y) of the whole robot's CoM in the trunk frame: the trunk's CoM and each leg's
    mass at its hip (the legs' own offsets are small against the hip base)."""
    m_legs = robot.leg_mass
    cx = robot.trunk_mass * robot.trunk_com[0] + sum(m_legs * robot.hip_positions[leg][0] for leg in LEGS)
    cy = robot.trunk_mass * robot.trunk_com[1] + sum(m_legs * robot.hip_positions[leg][1] for leg in LEGS)
    m = robot.trunk_mass + 4 * m_legs
    return cx / m, cy / m


def liftoff_offsets(pattern: str) -> dict[str, float]:
    """{leg: lift-off time as a fraction of the cycle} of a template (LF at 0)."""
    if pattern not in GAIT_TEMPLATES:
        raise KeyError(f"unknown pattern {pattern!r} (known: {', '.join(PATTERNS)})")
    return {"LF": 0.0, **dict(zip(("RF", "LH", "RH"), GAIT_TEMPLATES[pattern]))}


def leg_state(s: float, beta: float) -> tuple[bool, Any]:
    """(in_stance, fraction of the stance done) of a leg s cycles after its lift-off."""
    s %= 1.0
    if s < 1.0 - beta:
        return False, None
    return True, (s - (1.0 - beta)) / beta


def pattern_loads(pattern: str, beta: float, L_str: float, robot: Any, samples: int = SAMPLES) -> list[tuple]:
    """[(t, {leg: load N or None (swing)}, dynamic, {leg in stance: fraction of its
    stance done})] over one nominal cycle of `pattern` (t in cycles from LF's lift-off);
    dynamic: fewer than three feet down (two: the lever rule's loads; one or none: every
    load None)."""
    offs = liftoff_offsets(pattern)
    com, weight = robot_com(robot), robot.weight
    out = []
    for k in range(samples):
        t = k / samples
        feet: dict[str, tuple[float, float]] = {}
        done: dict[str, float | None] = {}
        for leg in LEGS:
            down, u = leg_state(t - offs[leg], beta)
            if down:
                hx, hy, _ = robot.hip_positions[leg]
                feet[leg] = (hx + L_str * (0.5 - u), hy)
                done[leg] = u
        try:
            loads = support_loads(feet, com, weight)
        except StaticsError:
            loads = {}
        out.append((t, {leg: loads.get(leg) for leg in LEGS}, len(feet) < 3, done))
    return out


def stance_report(pattern: str, beta: float, L_str: float, robot: Any, chi: float,
                  samples: int = SAMPLES) -> tuple[dict[str, dict[str, Any]], float]:
    """{leg: {"min_load_N", "mean_load_N", "min_load_gate_open_N", "cut"}} and the share
    of the cycle with fewer than three feet down: per leg, over its stance, the smallest
    and the mean load, the smallest once its gate is open (a quarter cycle after
    touchdown), and `cut`: the fraction of its stance at which its load first falls below
    chi once the gate is open (1.0 = it carries >= chi to the stance's end)."""
    rows = pattern_loads(pattern, beta, L_str, robot, samples)
    gate_u = GATE_CYCLES / beta
    legs: dict[str, dict[str, Any]] = {}
    for leg in LEGS:
        seq = sorted((done[leg], loads[leg]) for _, loads, _, done in rows if leg in done)
        known = [f for _, f in seq if f is not None]
        gated = [(u, f) for u, f in seq if u >= gate_u]
        cut = next((u for u, f in gated if f is None or f < chi), 1.0)
        legs[leg] = {
            "min_load_N": min(known) if known else None,
            "mean_load_N": sum(known) / len(known) if known else None,
            "min_load_gate_open_N": min((f for _, f in gated if f is not None), default=None),
            "cut": cut,
        }
    dynamic = sum(1 for _, _, d, _ in rows if d) / len(rows)
    return legs, dynamic

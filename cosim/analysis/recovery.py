"""How a walk comes back after a disturbance: the summary's per-perturbation figures.

A window of RELOCK_WINDOW cycles of LF (touchdown to touchdown) is locked when every leg's
touchdowns in it keep a steady offset against LF (phase coherence >= LOCKED_COHERENCE, as
cosim.analysis.verdict) in a classified pattern (analysis.classify).  After a push, cycles_to_relock
counts LF's cycles from the push's end to the first locked window (0: locked at once);
`relocked` says it happened within RELOCK_CYCLES cycles in the pattern the walk had in the
RELOCK_WINDOW cycles before the push.

Terrain (a step, stairs, a rough patch, a heightfield from terrain.position on): when the
trunk's centre passed the terrain's start, the distance it walked beyond, its speed there,
and the cycles from then to the first locked window.  The walk's end: the pattern of its
last END_WINDOW cycles and whether it is locked.  A slope or flat ground has no start: the
walk's own distance and speed tell.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from cosim.analysis.gait import classify, is_locked, window_offsets

RELOCK_WINDOW = 4        # LF cycles per window
RELOCK_CYCLES = 5        # "locked again within 5 cycles"
END_WINDOW = 8           # LF cycles at the walk's end: the pattern it ends in
TERRAIN_WITH_START = ("step", "stairs", "rough", "heightfield")


def _lf_touchdowns(transitions: Sequence[tuple]) -> list[float]:
    return [tr[0] for tr in transitions if tr[1] == "LF" and tr[2] == "touchdown"]


def window_pattern(transitions: Sequence[tuple], t0: float, t1: float) -> tuple[str, bool]:
    """(pattern, locked) of the touchdowns in [t0, t1)."""
    offsets, coherence = window_offsets(transitions, t0, t1)
    pattern, _ = classify(offsets, coherence)
    return pattern, is_locked(pattern, coherence)


def pattern_before(transitions: Sequence[tuple], t: float) -> str | None:
    """The pattern of the RELOCK_WINDOW LF cycles that end before t (None: too few)."""
    td = [x for x in _lf_touchdowns(transitions) if x < t]
    if len(td) < RELOCK_WINDOW + 1:
        return None
    pattern, locked = window_pattern(transitions, td[-RELOCK_WINDOW - 1], td[-1])
    return pattern if locked else "irregular"


def cycles_to_relock(transitions: Sequence[tuple], t: float) -> tuple[int, str] | tuple[None, None]:
    """(LF cycles from t to the first locked window, its pattern), or (None, None)."""
    td = [x for x in _lf_touchdowns(transitions) if x >= t]
    for k in range(len(td) - RELOCK_WINDOW):
        pattern, locked = window_pattern(transitions, td[k], td[k + RELOCK_WINDOW])
        if locked:
            return k, pattern
    return None, None


def push_figures(scenario: Any, transitions: Sequence[tuple]) -> list[dict[str, Any]]:
    """One entry per push: its values, impulse, the pattern before, the cycles to relock,
    the pattern after and whether it relocked within RELOCK_CYCLES in the same pattern."""
    out = []
    for push in scenario.pushes:
        end = push.time + push.duration
        before = pattern_before(transitions, push.time)
        k, after = cycles_to_relock(transitions, end)
        out.append({"time_s": push.time, "duration_s": push.duration, "force_N": list(push.force),
                    "frame": push.frame, "impulse_Ns": push.impulse, "pattern_before": before,
                    "cycles_to_relock": k, "pattern_after": after,
                    "relocked": k is not None and k <= RELOCK_CYCLES and after == before})
    return out


def end_figures(transitions: Sequence[tuple]) -> dict[str, Any]:
    """{"end_pattern", "end_locked"}: the pattern of the walk's last END_WINDOW LF cycles
    (None: too few) and whether it is locked."""
    td = _lf_touchdowns(transitions)
    if len(td) < END_WINDOW + 1:
        return {"end_pattern": None, "end_locked": False}
    pattern, locked = window_pattern(transitions, td[-END_WINDOW - 1], td[-1])
    return {"end_pattern": pattern, "end_locked": locked}


def terrain_figures(scenario: Any, rec: np.ndarray, x0: float, transitions: Sequence[tuple] = ()) -> dict[str, Any]:
    """When the trunk reached the terrain's start (terrain.position ahead of x0 along +x),
    the distance it walked beyond, its mean speed there; {} for a terrain without a start."""
    t = scenario.terrain
    out = {"kind": t.kind}
    if t.kind not in TERRAIN_WITH_START or not len(rec):
        return out
    ahead = rec["x"] - x0
    reached = np.flatnonzero(ahead >= t.position)
    if not len(reached):
        return {**out, "reached_at_s": None, "distance_on_m": 0.0, "speed_on_mps": None}
    i = reached[0]
    t_on = float(rec["time"][i])
    dt = float(rec["time"][-1] - t_on)
    beyond = float(ahead[-1] - t.position)
    k, after = cycles_to_relock(transitions, t_on)
    return {**out, "reached_at_s": t_on, "distance_on_m": beyond, "speed_on_mps": beyond / dt if dt > 0 else None,
            "cycles_to_relock": k, "pattern_after": after}

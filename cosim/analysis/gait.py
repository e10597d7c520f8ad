"""Gait figures from the recorded swing/stance transitions.

Definitions (per leg, over the touchdowns after the warm-up):
- a cycle runs from one touchdown to the next; duty factor = stance time / cycle time;
- stride length = the stance stroke, what the seed's L_str sets (AEP to PEP, eqs.
  4.5, 4.9): the foot's displacement relative to the hip, along x in the hip frame,
  from touchdown to lift-off (measured foot positions);
- footprint stride = horizontal distance between the foot's world positions at two
  consecutive touchdowns (the distance the body travels per cycle, nominally
  L_str / beta);
- phase offset = footfall phase relative to LF: (t_TD - t_TD,LF) / T_LF for the LF
  cycle containing the touchdown, averaged on the circle, in [0, 1);
- phase coherence = the mean resultant length of those per-cycle offsets: 1 for a steady
  offset, near 0 when the leg drifts against LF (then no classic pattern is claimed);
- footfall order = the legs sorted by phase offset, starting with LF.

What ended each stance and swing (transition_trigger): the seed's rules (Section 4.4.3)
swing -> stance iff f_n > 0 and phi > phi_AEP / 2, stance -> swing iff
f_n < chi_hat + chi_mod and phi > phi_AEP + pi / 2 (phi_AEP = 2 pi (1 - beta), eq. 4.2)
are re-evaluated on the values the controller used: both conditions hold at the step that
switched; the one that did not hold one communication step earlier is what triggered it.

Hildebrand's gait figures (hildebrand_figures): limb phase = the fraction of the hind
limb's stride by which the fore footfall follows the ipsilateral hind one (Hildebrand
1965, 1976), per side and pooled, with the hind limbs' duty factor.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from lc_core.coordination import CONTRA_OF
from lc_core.interface import LEGS
from lc_core.oscillator import TWO_PI
from lc_core.oscillator import phi_AEP as phase_at_AEP

# Phase offsets of RF, LH, RH relative to LF for the classic patterns.
GAIT_TEMPLATES = {
    "lateral-sequence walk": (0.5, 0.75, 0.25),
    "diagonal-sequence walk": (0.5, 0.25, 0.75),
    "trot": (0.5, 0.5, 0.0),
    "pace": (0.5, 0.0, 0.5),
    "bound": (0.0, 0.5, 0.5),
    "pronk": (0.0, 0.0, 0.0),
}

TRIGGERS = ("load", "phase", "both")
SIDES = {"left": ("LH", "LF"), "right": ("RH", "RF")}    # (hind, fore) of each side
SPEED_WINDOW_S = 0.5        # s, the moving mean of the forward speed
TROT_PACE_BAND = 0.05       # limb phases within 0.05 cycle of 0.5 (0) are called trot (pace): our tolerance


Offsets = dict[str, Any]       # {leg: a phase offset vs LF (fraction of a cycle) or a coherence, or None}
Beta = float | Mapping[str, float]       # one beta, or {leg: beta}


def _circ_mean(fracs: Sequence[float]) -> float | None:
    if not fracs:
        return None
    a = np.asarray(fracs) * 2 * math.pi
    m = math.atan2(np.sin(a).mean(), np.cos(a).mean()) / (2 * math.pi)
    return m % 1.0


def _coherence(fracs: Sequence[float]) -> float | None:
    """Mean resultant length of phases given as fractions of a cycle: 1 when every cycle has
    the same phase offset, near 0 when the offset drifts (the legs are not phase-locked)."""
    if not fracs:
        return None
    a = np.asarray(fracs) * 2 * math.pi
    return float(math.hypot(np.sin(a).mean(), np.cos(a).mean()))


def circular_distance(a: float, b: float) -> float:
    """Distance of two phases given as fractions of a cycle, in [0, 0.5]."""
    d = abs(a - b) % 1.0
    return min(d, 1.0 - d)


def relative_phases(ref: Any, times: Sequence[float]) -> list[float]:
    """Each time in `times` as a fraction of the cycle of `ref` (sorted event times) that
    contains it: (t - ref[k]) / (ref[k + 1] - ref[k]); times outside ref's cycles are left out."""
    fr: list[float] = []
    for t in times:
        k = np.searchsorted(ref, t, side="right") - 1
        if 0 <= k < len(ref) - 1:
            fr.append((t - ref[k]) / (ref[k + 1] - ref[k]))
    return fr


def touchdown_offsets(td: Mapping[str, Sequence[float]]) -> tuple[Offsets, Offsets]:
    """({leg: phase offset vs LF}, {leg: coherence}) of the touchdown times {leg: [t]}
    (each leg's touchdowns as fractions of LF's cycles); None where a leg has no cycle."""
    ref = td["LF"]
    offsets: Offsets = {}
    coherence: Offsets = {}
    for leg in LEGS:
        fr = relative_phases(ref, td[leg])
        offsets[leg] = (0.0 if len(ref) > 1 else None) if leg == "LF" else _circ_mean(fr)
        coherence[leg] = (1.0 if len(ref) > 1 else None) if leg == "LF" else _coherence(fr)
    return offsets, coherence


def window_offsets(transitions: Sequence[tuple], t0: float, t1: float) -> tuple[Offsets, Offsets]:
    """touchdown_offsets of the touchdowns in [t0, t1) (transitions as gait_figures takes
    them)."""
    return touchdown_offsets({leg: [tr[0] for tr in transitions
                                    if tr[1] == leg and tr[2] == "touchdown" and t0 <= tr[0] < t1]
                              for leg in LEGS})


DRIFT_WINDOW_S = 60.0   # s: a long walk's mean offsets over its last 60 s vs its first 60 s


def drift_figures(transitions: Sequence[tuple], warmup: float, t_end: float,
                  window: float = DRIFT_WINDOW_S) -> dict[str, Any]:
    """For a walk of at least two windows after the warm-up: the phase offsets vs LF over
    the first `window` s after the warm-up and over the last `window` s, and the largest
    circular change of an offset between them (`offset_drift`); {} for shorter walks."""
    if t_end - warmup < 2.0 * window:
        return {}
    first, _ = window_offsets(transitions, warmup, warmup + window)
    last, _ = window_offsets(transitions, t_end - window, t_end + 1e-9)
    changes = [circular_distance(first[leg], last[leg]) for leg in LEGS
               if first[leg] is not None and last[leg] is not None]
    return {"offsets_first_window": first, "offsets_last_window": last, "drift_window_s": window,
            "offset_drift": max(changes) if len(changes) == len(LEGS) else None}


COHERENCE_MIN = 0.8   # below this a leg's phase offset drifts: no pattern is claimed


def classify(offsets: Mapping[str, Any], coherence: Mapping[str, Any] | None = None) -> tuple[str, float | None]:
    """Nearest classic pattern to the phase offsets {leg: fraction}; (name, distance).
    With coherence {leg: R} (each leg's footfalls against LF's cycles, the reference of
    the offsets and of GAIT_TEMPLATES), legs whose offset is not steady
    (R < COHERENCE_MIN) make the pattern "irregular" whatever the mean offsets are."""
    if any(offsets.get(leg) is None for leg in ("RF", "LH", "RH")):
        return "none", None
    obs = (offsets["RF"], offsets["LH"], offsets["RH"])
    best, dist = "none", 1.0
    for name, tpl in GAIT_TEMPLATES.items():
        d = max(circular_distance(o, t) for o, t in zip(obs, tpl))
        if d < dist:
            best, dist = name, d
    if dist > 0.125:
        return "irregular", dist
    if coherence and any(coherence.get(leg) is not None and coherence[leg] < COHERENCE_MIN
                         for leg in ("RF", "LH", "RH")):
        return "irregular", dist
    return best, dist


# ------------------------------------------------------------------ what ended a phase
def transition_conditions(kind: str, f_n: float, phi: float, chi: float, phi_aep: float) -> tuple[bool, bool]:
    """(load condition, phase gate) of the transition `kind` for one step's values
    (Section 4.4.3): touchdown: (f_n > 0, phi > phi_AEP / 2); lift-off:
    (f_n < chi, phi > phi_AEP + pi / 2) with chi = chi_hat + chi_mod.  The same float
    expressions as lc_core.controller.LegController._transition."""
    if kind == "touchdown":
        return f_n > 0.0, phi > phi_aep / 2.0
    if kind == "liftoff":
        return f_n < chi, phi > phi_aep + math.pi / 2.0
    raise ValueError(f"transition kind {kind!r}: expected 'touchdown' or 'liftoff'")


def transition_trigger(kind: str, at: tuple[float, float, float], before: tuple[float, float, float] | None,
                       phi_aep: float) -> str | None:
    """What ended the phase: "load", "phase", "both", or None when `before` is unknown.

    at, before: (f_n, phi, chi) at the step t_k whose doStep switched and at t_{k-1}.
    "load": the phase gate was already open at t_{k-1} and the load condition became true
    (lift-off by unloading, touchdown by ground contact); "phase": the load condition
    already held and the gate opened; "both": neither held at t_{k-1}.
    "unexplained": the rule does not reproduce the switch (the conditions do not both
    hold at t_k, or both held at t_{k-1}, when the controller would have switched then):
    the values are not the ones the controller used."""
    if before is None:
        return None
    load, gate = transition_conditions(kind, *at, phi_aep)
    load0, gate0 = transition_conditions(kind, *before, phi_aep)
    if not (load and gate) or (load0 and gate0):
        return "unexplained"
    if gate0:
        return "load"
    if load0:
        return "phase"
    return "both"


def at_phase_end(kind: str, at: Sequence[float], phi_aep: float) -> bool:
    """True if the phase had run to its end and was held there (Section 4.4.2) at the
    switching step: phi = 2 pi at a lift-off, phi = phi_AEP at a touchdown."""
    return at[1] >= (TWO_PI if kind == "liftoff" else phi_aep)


def trigger_shares(kinds_at_before: Sequence[tuple], kind: str, phi_aep: float) -> dict[str, Any]:
    """{"load", "phase", "both": shares, "n": count, "load_at_phase_end": share of the n
    triggered by load with the phase held at its end, "unexplained": count (not in n)}
    over a list of (at, before) value pairs of one leg's transitions of `kind`."""
    counts = dict.fromkeys(TRIGGERS, 0)
    end = unexplained = 0
    for at, before in kinds_at_before:
        trig = transition_trigger(kind, at, before, phi_aep)
        if trig is None:
            continue
        if trig == "unexplained":
            unexplained += 1
            continue
        counts[trig] += 1
        if trig == "load" and at_phase_end(kind, at, phi_aep):
            end += 1
    n = sum(counts.values())
    out: dict[str, Any] = {k: (counts[k] / n if n else None) for k in TRIGGERS}
    out.update(n=n, load_at_phase_end=end / n if n else None, unexplained=unexplained)
    return out


def leg_parameter(parameters: Mapping[str, Any], leg: str, name: str) -> Any:
    """A controller parameter of one leg from summary.json's `parameters` (Scenario.flat():
    the common value under NAME, a leg's own value under controller.LEG.NAME)."""
    return parameters.get(f"controller.{leg}.{name}", parameters[name])


TRANSITION_FIELDS = ("time", "leg", "kind", "trigger", "at_phase_end", "f_n", "phi", "chi",
                     "f_n_before", "phi_before", "chi_before")


def classify_transitions(transitions: Sequence[tuple], beta: Beta) -> list[dict[str, Any]]:
    """One dict per transition (TRANSITION_FIELDS): time, leg, kind, its trigger
    (transition_trigger), whether the phase was held at its end, and the (f_n, phi, chi) the
    controller decided on and one step before (None where unknown).  beta: a number or
    {leg: beta}."""
    out = []
    for tr in transitions:
        t, leg, kind = tr[:3]
        at, before = (tr[5], tr[6]) if len(tr) > 6 else (None, None)
        aep = phase_at_AEP(beta[leg] if isinstance(beta, dict) else beta)
        trig = None if at is None else transition_trigger(kind, at, before, aep)
        row: dict[str, Any] = {"time": t, "leg": leg, "kind": kind, "trigger": trig,
               "at_phase_end": None if at is None else at_phase_end(kind, at, aep)}
        for suffix, vals in (("", at), ("_before", before)):
            for name, v in zip(("f_n", "phi", "chi"), vals or (None, None, None)):
                row[name + suffix] = v
        out.append(row)
    return out


# ------------------------------------------------------------------ per-leg figures
def _split(transitions: Sequence[tuple], warmup: float) -> tuple[dict[str, list], dict[str, list], dict[str, int]]:
    """({leg: [(t, foot_xy_world, foot_x_hip, at, before)]} of touchdowns, same of
    lift-offs, {leg: touchdowns including the warm-up}); t >= warmup."""
    td: dict[str, list] = {leg: [] for leg in LEGS}
    lo: dict[str, list] = {leg: [] for leg in LEGS}
    td_all = {leg: 0 for leg in LEGS}
    for tr in transitions:
        t, leg, kind, xy, xh = tr[:5]
        at, before = (tr[5], tr[6]) if len(tr) > 6 else (None, None)
        if kind == "touchdown":
            td_all[leg] += 1
        if t < warmup:
            continue
        (td if kind == "touchdown" else lo)[leg].append((t, xy, xh, at, before))
    return td, lo, td_all


def gait_figures(transitions: Sequence[tuple], warmup: float, t_end: float,
                 beta: Beta | None = None) -> tuple[dict[str, dict[str, Any]], list[str], str, float | None]:
    """transitions: list of (t, leg, kind, foot_xy_world, foot_x_hip[, at, before]) with
    kind 'touchdown' or 'liftoff', at/before the (f_n, phi, chi) at the switching step and
    one step earlier (cosim.masters.native.run_walk).  beta (a number or {leg: beta}), if given,
    adds per leg liftoff_trigger and touchdown_trigger (trigger_shares)."""
    td, lo, td_all = _split(transitions, warmup)
    legs: dict[str, dict[str, Any]] = {}
    for leg in LEGS:
        tds = [e[0] for e in td[leg]]
        los = [e[0] for e in lo[leg]]
        duty: list[float] = []
        sw: list[float] = []
        st: list[float] = []
        strides: list[float] = []
        prints: list[float] = []
        for k in range(len(tds) - 1):
            t0, t1 = tds[k], tds[k + 1]
            between = [t for t in los if t0 < t < t1]
            if not between:
                continue
            tl = between[0]
            duty.append((tl - t0) / (t1 - t0))
            st.append(tl - t0)
            sw.append(t1 - tl)
            p0, p1 = td[leg][k][1], td[leg][k + 1][1]
            prints.append(math.hypot(p1[0] - p0[0], p1[1] - p0[1]))
            strides.append(td[leg][k][2] - lo[leg][los.index(tl)][2])
        legs[leg] = {
            "duty_factor": float(np.mean(duty)) if duty else None,
            "swing_duration_s": float(np.mean(sw)) if sw else None,
            "stance_duration_s": float(np.mean(st)) if st else None,
            "cycle_duration_s": float(np.mean(np.diff(tds))) if len(tds) > 1 else None,
            "stride_length_m": float(np.mean(strides)) if strides else None,
            "stride_length_m_min": float(np.min(strides)) if strides else None,
            "stride_length_m_max": float(np.max(strides)) if strides else None,
            "footprint_stride_m": float(np.mean(prints)) if prints else None,
            "touchdowns": td_all[leg],
            "cycles": len(duty),
        }
        if beta is not None:
            aep = phase_at_AEP(beta[leg] if isinstance(beta, dict) else beta)
            for kind, events in (("liftoff", lo[leg]), ("touchdown", td[leg])):
                pairs = [(e[3], e[4]) for e in events if e[3] is not None]
                legs[leg][f"{kind}_trigger"] = trigger_shares(pairs, kind, aep)
    offsets, coherence = touchdown_offsets({leg: [e[0] for e in td[leg]] for leg in LEGS})
    for leg in LEGS:
        legs[leg]["phase_offset"] = None if offsets[leg] is None else float(offsets[leg])
        legs[leg]["phase_coherence"] = coherence[leg]
    known = [leg for leg in LEGS if offsets[leg] is not None]
    order = sorted(known, key=lambda leg: offsets[leg])
    gait, dist = classify(offsets, coherence)
    return legs, order, gait, dist


# ------------------------------------------------------------------ Hildebrand
def hildebrand_region(limb_phase: float | None, duty_factor: float | None) -> str | None:
    """Hildebrand's (1965, 1976) name for a symmetrical gait from its limb phase (fraction
    of the stride by which the fore footfall follows the ipsilateral hind one) and the hind
    duty factor: limb phase near 0.5 trot, near 0 (1) pace (within TROT_PACE_BAND), below
    0.5 lateral-sequence, above diagonal-sequence; a walk with duty factor >= 0.5, a run
    below."""
    if limb_phase is None or duty_factor is None:
        return None
    lp = limb_phase % 1.0
    if circular_distance(lp, 0.5) <= TROT_PACE_BAND:
        return "trot"
    if circular_distance(lp, 0.0) <= TROT_PACE_BAND:
        return "pace"
    seq = "lateral-sequence" if lp < 0.5 else "diagonal-sequence"
    return f"{seq} {'walk' if duty_factor >= 0.5 else 'run'}"


def hildebrand_couplets(limb_phase: float | None) -> str | None:
    """Which footfalls pair up in time (Hildebrand 1976): "diagonal" couplets when the limb
    phase is nearer 0.5 than 0 (circularly), "lateral" when nearer 0 (the ipsilateral feet
    land close together), "singlefoot" midway (0.25, 0.75: evenly spaced footfalls)."""
    if limb_phase is None:
        return None
    d = circular_distance(limb_phase % 1.0, 0.5)
    return "diagonal" if d < 0.25 else "lateral" if d > 0.25 else "singlefoot"


def hildebrand_figures(transitions: Sequence[tuple], warmup: float,
                       legs: Mapping[str, Mapping[str, Any]] | None = None) -> dict[str, Any]:
    """Limb phase per side and pooled (touchdowns after the warm-up, each fore footfall
    against the ipsilateral hind stride containing it, mean on the circle, coherence as
    for the phase offsets) and Hildebrand's name for it.  legs: gait_figures' per-leg
    figures, for the hind duty factor.  The name is given only when both sides are
    phase-locked (coherence >= COHERENCE_MIN), "irregular" otherwise; the couplets
    (hildebrand_couplets) likewise."""
    td, _, _ = _split(transitions, warmup)
    times = {leg: [e[0] for e in td[leg]] for leg in LEGS}
    sides: dict[str, dict[str, Any]] = {}
    pooled: list[float] = []
    for side, (hind, fore) in SIDES.items():
        fr = relative_phases(times[hind], times[fore])
        pooled += fr
        m = _circ_mean(fr)
        sides[side] = {"limb_phase": None if m is None else float(m), "coherence": _coherence(fr), "n": len(fr)}
    mean = _circ_mean(pooled)
    duties = [legs[h]["duty_factor"] for h, _ in SIDES.values() if legs and legs[h]["duty_factor"] is not None]
    duty_hind = float(np.mean(duties)) if duties else None
    locked = all(s["coherence"] is not None and s["coherence"] >= COHERENCE_MIN for s in sides.values())
    name = hildebrand_region(mean, duty_hind) if locked else ("irregular" if pooled else None)
    couplets = hildebrand_couplets(mean) if locked else None
    return {
        "limb_phase": None if mean is None else float(mean),
        "limb_phase_coherence": _coherence(pooled),
        "limb_phase_sides": sides,
        "duty_factor_hind": duty_hind,
        "hildebrand_gait": name,
        "hildebrand_couplets": couplets,
    }


def hildebrand_point(summary: Mapping[str, Any], label: object = None) -> dict[str, Any]:
    """The point of a walk's summary in a Hildebrand plot (cosim.output.plots.hildebrand_plot), with
    the lower of the two sides' limb-phase coherences."""
    cohs = [s.get("coherence") for s in (summary.get("limb_phase_sides") or {}).values()]
    cohs = [c for c in cohs if c is not None]
    row: dict[str, Any] = {"limb_phase": summary.get("limb_phase"), "duty_factor": summary.get("duty_factor_hind"),
           "coherence": min(cohs) if cohs else None}
    if label is not None:
        row["label"] = label
    return row


# ------------------------------------------------------------------ the trunk's motion
def moving_mean_min(t: Any, v: Any, warmup: float, window: float = SPEED_WINDOW_S) -> float | None:
    """Minimum of the `window` s moving mean of v (equally spaced samples at times t) over
    the windows lying after `warmup`; None with fewer samples than one window."""
    t, v = np.asarray(t, float), np.asarray(v, float)
    sel = t >= warmup
    t, v = t[sel], v[sel]
    if len(t) < 2:
        return None
    k = max(1, int(round(window / float(np.median(np.diff(t))))))
    if len(v) < k:
        return None
    return float(np.convolve(v, np.ones(k) / k, mode="valid").min())


def trunk_figures(rec: np.ndarray, warmup: float) -> dict[str, float | None]:
    """min_speed_moving_mean_mps (forward speed, 0.5 s moving mean, after the warm-up) and
    heading_change_deg_per_60s (the yaw change from the warm-up to the end, unwrapped,
    per 60 s) from the records."""
    out: dict[str, float | None] = {"min_speed_moving_mean_mps": None, "heading_change_deg_per_60s": None}
    if len(rec) == 0:
        return out
    t = np.asarray(rec["time"], float)
    out["min_speed_moving_mean_mps"] = moving_mean_min(t, rec["speed"], warmup)
    sel = t >= warmup
    if sel.sum() >= 2 and t[sel][-1] > t[sel][0]:
        yaw = np.unwrap(np.asarray(rec["yaw"], float)[sel])
        out["heading_change_deg_per_60s"] = float(math.degrees(yaw[-1] - yaw[0]) * 60.0 / (t[sel][-1] - t[sel][0]))
    return out


DIAGONAL = {"LF": "RH", "RH": "LF", "RF": "LH", "LH": "RF"}
IPSILATERAL = {"LF": "LH", "LH": "LF", "RF": "RH", "RH": "RF"}
CONTRALATERAL = CONTRA_OF
PARTNERS = (("diagonal", DIAGONAL), ("ipsilateral", IPSILATERAL), ("contralateral", CONTRALATERAL))


def _runs(flag: Any) -> list[tuple[int, int]]:
    """[(start, stop)] index ranges of the True runs of a boolean array, complete ones only
    (a run touching either end is cut by the record and left out)."""
    f = np.asarray(flag, bool)
    edges = np.flatnonzero(np.diff(f.astype(np.int8)))
    starts, stops = edges[~f[edges]] + 1, edges[f[edges]] + 1
    if len(starts):
        stops = stops[stops > starts[0]]     # a run open at the record's start is left out
    return list(zip(starts, stops))          # zip leaves out a run open at its end


def support_figures(rec: np.ndarray, warmup: float) -> dict[str, Any]:
    """What the other legs do while a leg swings, from the records after the warm-up:
    per leg `during_swing` = the mean load (f_n, N) of its diagonal, ipsilateral and
    contralateral legs over its swings, and the share of its swings during which its
    diagonal leg lifted off too (in a tripod the diagonal carries almost nothing:
    cosim/analysis/statics.py); `support_shares`, the share of the time on 4, 3, 2 and fewer
    feet (by the controllers' stance flags); and `speed_by_support`, the trunk's mean
    forward speed [m/s] over the samples on 4, 3, 2 and fewer feet (None where there are
    none; a body that stalls in four-foot support and surges on two shows it here)."""
    empty: dict[str, Any] = {"support_shares": None, "speed_by_support": None,
                             "during_swing": {leg: None for leg in LEGS}}
    if len(rec) == 0:
        return empty
    sel = np.asarray(rec["time"], float) >= warmup
    if sel.sum() < 2:
        return empty
    stance = {leg: np.asarray(rec[f"{leg}_stance"])[sel] > 0.5 for leg in LEGS}
    f_n = {leg: np.asarray(rec[f"{leg}_f_n"], float)[sel] for leg in LEGS}
    down = sum(stance[leg].astype(int) for leg in LEGS)
    masks: dict[str, Any] = {"4": down == 4, "3": down == 3, "2": down == 2, "1_or_0": down <= 1}
    shares = {k: float(np.mean(m)) for k, m in masks.items()}
    speed = np.asarray(rec["speed"], float)[sel] if "speed" in (rec.dtype.names or ()) else None
    by_support = None if speed is None else {
        k: (float(np.mean(speed[m])) if m.any() else None) for k, m in masks.items()}
    during: dict[str, Any] = {}
    for leg in LEGS:
        swings = _runs(~stance[leg])
        if not swings:
            during[leg] = None
            continue
        idx = np.concatenate([np.arange(a, b) for a, b in swings])
        row = {f"{name}_load_N": float(np.mean(f_n[other[leg]][idx])) for name, other in PARTNERS}
        diag = stance[DIAGONAL[leg]]
        row["diagonal_lifts_share"] = float(np.mean([not diag[a:b].all() for a, b in swings]))
        row["swings"] = len(swings)
        during[leg] = row
    return {"support_shares": shares, "speed_by_support": by_support, "during_swing": during}


def mechanism_figures(rec: np.ndarray, transitions: Sequence[tuple], scenario: Any,
                      legs: Mapping[str, Mapping[str, Any]], robot: Any) -> dict[str, Any]:
    """The summary's figures of the gait mechanism beyond gait_figures': Hildebrand's
    (hildebrand_figures), the trunk's (trunk_figures), the other legs' loads while each leg
    swings and the support shares (support_figures), for long walks the offsets' drift
    from the first to the last minute (drift_figures), the robot's weight W and the
    unloading threshold relative to a quarter of it (the seed sets chi_hat "slightly less
    than one fourth of the model weight", Section 4.4.3; mean over the legs)."""
    warmup = scenario.sim.warmup
    chi_hat = float(np.mean([scenario.controllers[leg].chi_hat for leg in LEGS]))
    weight = float(robot.weight)
    return {
        **hildebrand_figures(transitions, warmup, legs),
        **trunk_figures(rec, warmup),
        **support_figures(rec, warmup),
        **drift_figures(transitions, warmup, float(rec["time"][-1]) if len(rec) else 0.0),
        "weight_N": weight,
        "chi_hat_over_quarter_weight": chi_hat / (weight / 4.0),
    }


LOCKED_COHERENCE = 0.95      # every leg's phase coherence at least this: the pattern is locked


def is_locked(gait: str, coherence: Mapping[str, Any]) -> bool:
    """A classified pattern with every leg's phase coherence ({leg: R}) >= LOCKED_COHERENCE."""
    return gait in GAIT_TEMPLATES and all(
        coherence[leg] is not None and coherence[leg] >= LOCKED_COHERENCE for leg in LEGS)

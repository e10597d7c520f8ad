"""Objectives of `cosim tune`: one scalar per walk, lower is better, from the walk's
summary (summary.json) and, where a figure is not in the summary, its records.

`fidelity`: the gait study's targets (docs/studies.md, "The gait study"), each as a
normalized shortfall in [0, 1] (0 = met, 1 = as far off as it can be, or the figure is
missing), summed:

  coherence   phase coherence of RF, LH, RH vs LF >= 0.95:   (0.95 - R) / 0.95
  unloading   share of each leg's lift-offs triggered by unloading (the phase gate
              already open; summary per-leg liftoff_trigger["load"]) >= 0.8:
              (0.8 - share) / 0.8
  stroke      stance stroke (per-leg stride_length_m) within +-15 % of L_str (eqs. 4.5,
              4.9): |s / L_str - 1| - 0.15
  duty        duty factor within +-0.05 of beta (eq. 4.1): (|d - beta| - 0.05) / beta
              (stroke and duty against the leg's own L_str and beta where it has them)
  speed       mean speed within +-10 % of the nominal L_str / T_st
              (nominal_speed_mps): |v / v_nom - 1| - 0.1
  heading     heading change <= 5 deg per 60 s (heading_change_deg_per_60s, after the
              warm-up): (|rate| - 5 deg) / 90 deg
  backwards   the 0.5 s moving mean of the forward speed never negative after the
              warm-up (min_speed_moving_mean_mps, else from the records): -min / v_nom

(each clipped to [0, 1]; the per-leg ones are the mean over the legs), so fidelity lies
in [0, 7] and says how far the walk is from the targets.  A fall, or a controller
failure, is the worst value, 7 (FALL_VALUE).

`pattern=NAME`: the mean circular distance of the phase offsets of RF, LH, RH vs LF to
the template analysis.GAIT_TEMPLATES[NAME], times 2 (so in [0, 1]; 1 if an offset is
missing), plus fidelity; a fall is 1 + 7.  NAME is a template key, spaces or hyphens
("lateral-sequence-walk" or "lateral-sequence walk").

Over several start phase sets (`cosim tune --start-sets N`, scenario.START_SETS): the mean of
the objective over the N walks (a fall counts as its worst value), plus

  same_pattern  the largest circular distance of an offset (RF, LH, RH vs LF) from the
                first start set's, over the other starts: (d - 0.05) / 0.45, clipped
                (1 if a walk failed or an offset is missing)

so the tuner looks for one pattern that every start falls into.
"""

import math

from cosim.analysis.gait import GAIT_TEMPLATES, circular_distance, moving_mean_min
from lc_core.interface import LEGS

COHERENCE_MIN = 0.95
UNLOADING_MIN = 0.8
STROKE_TOL = 0.15          # relative to L_str
DUTY_TOL = 0.05            # absolute, around beta
SPEED_TOL = 0.10           # relative to the nominal speed
HEADING_MAX_DEG = 5.0      # per 60 s
HEADING_SCALE_DEG = 90.0   # a quarter turn per minute beyond the limit = shortfall 1
TARGETS = ("coherence", "unloading", "stroke", "duty", "speed", "heading", "backwards")
FALL_VALUE = float(len(TARGETS))
FOLLOWERS = ("RF", "LH", "RH")   # the legs whose phase is taken vs LF
SAME_PATTERN_TOL = 0.05    # cycle, the offsets' distance between start sets


class ObjectiveError(ValueError):
    """An unknown objective name; the message lists the known ones."""


def _clip(x):
    return min(1.0, max(0.0, float(x)))


def _num(v):
    return None if v is None or isinstance(v, bool) or not math.isfinite(float(v)) else float(v)


def _mean(vals):
    return sum(vals) / len(vals)


def fidelity_terms(summary, records=None):
    """({target: shortfall in [0, 1]}, [names of the figures missing from the summary
    (and records), each counted as not met]) for one walk's summary."""
    legs = summary.get("legs") or {}
    p = summary.get("parameters") or {}
    missing = []

    def per_leg(names, field, shortfall, sub=None):
        out = []
        for leg in names:
            raw = (legs.get(leg) or {}).get(field)
            if sub is not None:
                raw = raw.get(sub) if isinstance(raw, dict) else None
            x = _num(raw)
            if x is None:
                missing.append(f"{leg}.{field}" + (f"[{sub}]" if sub else ""))
                out.append(1.0)
            else:
                out.append(_clip(shortfall(x, leg)))
        return _mean(out)

    def own(leg, name):           # the leg's value (controller.LF.beta) where it has its own
        return _num(p.get(f"controller.{leg}.{name}", p.get(name)))

    v_nom = _num(summary.get("nominal_speed_mps"))
    terms = {
        "coherence": per_leg(FOLLOWERS, "phase_coherence", lambda r, leg: (COHERENCE_MIN - r) / COHERENCE_MIN),
        "unloading": per_leg(LEGS, "liftoff_trigger", lambda s, leg: (UNLOADING_MIN - s) / UNLOADING_MIN,
                             sub="load"),
        "stroke": per_leg(LEGS, "stride_length_m", lambda s, leg: abs(s / own(leg, "L_str") - 1.0) - STROKE_TOL),
        "duty": per_leg(LEGS, "duty_factor",
                        lambda d, leg: (abs(d - own(leg, "beta")) - DUTY_TOL) / own(leg, "beta")),
    }
    v = _num(summary.get("mean_speed_mps"))
    if v is None or not v_nom:
        missing.append("mean_speed_mps")
        terms["speed"] = 1.0
    else:
        terms["speed"] = _clip(abs(v / v_nom - 1.0) - SPEED_TOL)
    rate = _num(summary.get("heading_change_deg_per_60s"))
    h, T = _num(summary.get("heading_change_deg")), _num(summary.get("duration_s"))
    if rate is None and h is not None and T:
        rate = h * 60.0 / T          # a summary without the rate: over the whole walk
    if rate is None:
        missing.append("heading_change_deg_per_60s")
        terms["heading"] = 1.0
    else:
        terms["heading"] = _clip((abs(rate) - HEADING_MAX_DEG) / HEADING_SCALE_DEG)
    m = _num(summary.get("min_speed_moving_mean_mps"))
    if m is None and records is not None:
        m = moving_mean_min(records["time"], records["speed"], float(p.get("sim.warmup", 0.0)))
    if m is None or not v_nom:
        missing.append("min_speed_moving_mean_mps")
        terms["backwards"] = 1.0
    else:
        terms["backwards"] = _clip(-m / v_nom)
    return terms, missing


def failed(summary):
    """A fall or a controller failure: the walk has no gait to score."""
    return bool(summary.get("fell")) or summary.get("status", "ok") != "ok"


def fidelity(summary, records=None):
    """The sum of the fidelity shortfalls (0 = every target met); FALL_VALUE for a fall."""
    return Objective("fidelity")(summary, records)[0]


def template_key(name):
    """The GAIT_TEMPLATES key for NAME (hyphens may stand for spaces)."""
    by_slug = {k.replace(" ", "-"): k for k in GAIT_TEMPLATES}
    key = name if name in GAIT_TEMPLATES else by_slug.get(name.strip().replace(" ", "-"))
    if key is None:
        raise ObjectiveError(f"pattern={name}: unknown gait template (known: "
                             f"{', '.join(sorted(by_slug))})")
    return key


def pattern_distance(summary, key):
    """2 x the mean circular distance of the RF, LH, RH phase offsets vs LF to the
    template's, in [0, 1]; 1 if an offset is missing."""
    legs = summary.get("legs") or {}
    d = []
    for leg, target in zip(FOLLOWERS, GAIT_TEMPLATES[key]):
        x = _num((legs.get(leg) or {}).get("phase_offset"))
        if x is None:
            return 1.0
        d.append(2.0 * circular_distance(x, target))
    return _mean(d)


class Objective:
    """A named objective: obj(summary, records=None) -> (value, {term: shortfall},
    [missing figures])."""

    def __init__(self, spec):
        spec = (spec or "").strip()
        self.spec = spec
        if spec == "fidelity":
            self.template = None
        elif spec.startswith("pattern="):
            self.template = template_key(spec.split("=", 1)[1])
            self.spec = f"pattern={self.template}"
        else:
            raise ObjectiveError(f"--objective {spec!r}: unknown objective (known: fidelity, pattern=NAME "
                                 f"with NAME one of {', '.join(k.replace(' ', '-') for k in GAIT_TEMPLATES)})")

    @property
    def worst(self):
        return FALL_VALUE + (1.0 if self.template else 0.0)

    def __call__(self, summary, records=None):
        if failed(summary):
            return self.worst, {}, []
        terms, missing = fidelity_terms(summary, records)
        if self.template:
            terms = {"pattern": pattern_distance(summary, self.template), **terms}
        return sum(terms.values()), terms, missing

    def over_starts(self, summaries):
        """(value, {term: mean shortfall, same_pattern}, [missing]) of the walks of one
        trial from several start phase sets (the first is the reference pattern)."""
        scored = [self(s) for s in summaries]
        value = _mean([v for v, _, _ in scored])
        names = []
        for _, t, _ in scored:
            names += [k for k in t if k not in names]
        terms = {k: _mean([t.get(k, 1.0) if t else 1.0 for _, t, _ in scored]) for k in names}
        terms["same_pattern"] = same_pattern_shortfall(summaries)
        missing = [f"start {i}: {m}" for i, (_, _, ms) in enumerate(scored) for m in ms]
        return value + terms["same_pattern"], terms, missing


def offsets(summary):
    """(RF, LH, RH) phase offsets vs LF of a walk, None where missing or the walk failed."""
    if failed(summary):
        return None
    legs = summary.get("legs") or {}
    out = tuple(_num((legs.get(leg) or {}).get("phase_offset")) for leg in FOLLOWERS)
    return None if None in out else out


def same_pattern_shortfall(summaries):
    """(d - 0.05) / 0.45 clipped to [0, 1], d the largest distance of an offset from the
    first walk's over the others; 1 if any walk has no offsets; 0 for a single walk."""
    offs = [offsets(s) for s in summaries]
    if len(offs) < 2:
        return 0.0
    if None in offs:
        return 1.0
    d = max(circular_distance(a, b) for o in offs[1:] for a, b in zip(o, offs[0]))
    return _clip((d - SAME_PATTERN_TOL) / (0.5 - SAME_PATTERN_TOL))

"""The pictures of a walk: the footfall (gait) diagram, the trunk's motion, the leg loads with
what ended each stance and swing (loads.png), and the Hildebrand plot of many walks."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from cosim.analysis.gait import COHERENCE_MIN, TROT_PACE_BAND  # noqa: E402
from lc_core.interface import LEGS  # noqa: E402


def mark_pushes(ax: Any, summary: dict[str, Any], label: bool = True) -> None:
    """The pushes of summary.json as red bands (with their impulse)."""
    for k, push in enumerate(summary.get("pushes") or ()):
        ax.axvspan(push["time_s"], push["time_s"] + push["duration_s"], color="tab:red", alpha=0.35, lw=0,
                   label=f"push {push['impulse_Ns']:.2g} N.s" if label and k == 0 else None)


def gait_diagram(rec: np.ndarray, summary: dict[str, Any], path: str | Path, window: float = 5.0) -> None:
    """Stance (black bars) of each leg over the last `window` seconds, or from 2 s before the
    first push (marked red) to the end."""
    t = rec["time"]
    pushes = summary.get("pushes") or ()
    start = min([t[-1] - window] + [p["time_s"] - 2.0 for p in pushes])
    sel = t >= start
    fig, ax = plt.subplots(figsize=(9, 2.8))
    order = ("LH", "LF", "RH", "RF")
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    for row, leg in enumerate(order):
        st = rec[f"{leg}_stance"][sel].astype(bool)
        tt = t[sel]
        edges = np.flatnonzero(np.diff(np.r_[0, st.astype(int), 0]))
        for a, b in zip(edges[::2], edges[1::2]):
            ax.broken_barh([(tt[a], tt[b - 1] - tt[a] + dt)], (row - 0.4, 0.8), color="k")
    mark_pushes(ax, summary)
    ax.set_yticks(range(len(order)), order)
    ax.set_ylim(-0.6, len(order) - 0.4)
    ax.invert_yaxis()
    ax.set_xlabel("time [s]")
    offs = ", ".join(f"{leg} {summary['legs'][leg]['phase_offset']:.2f}"
                     for leg in LEGS if summary["legs"][leg]["phase_offset"] is not None)
    ax.set_title(f"Footfall diagram (stance in black) - {summary.get('gait', '?')}; "
                 f"phase offsets vs LF: {offs}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def trunk_plot(rec: np.ndarray, path: str | Path, summary: dict[str, Any] | None = None) -> None:
    """The trunk's height, roll, pitch and forward speed (with its moving mean) over the walk,
    the pushes marked."""
    t = rec["time"]
    fig, axs = plt.subplots(4, 1, figsize=(9, 7), sharex=True)
    axs[0].plot(t, rec["z"])
    axs[0].set_ylabel("height [m]")
    axs[1].plot(t, np.degrees(rec["roll"]))
    axs[1].set_ylabel("roll [deg]")
    axs[2].plot(t, np.degrees(rec["pitch"]))
    axs[2].set_ylabel("pitch [deg]")
    axs[3].plot(t, rec["speed"], lw=0.6, label="forward speed")
    if len(t) > 50:
        k = 50
        axs[3].plot(t[k - 1:], np.convolve(rec["speed"], np.ones(k) / k, mode="valid"), label="moving mean")
    axs[3].set_ylabel("speed [m/s]")
    axs[3].legend(fontsize=8)
    axs[-1].set_xlabel("time [s]")
    for a in axs:
        a.grid(alpha=0.3)
        if summary is not None:
            mark_pushes(a, summary, label=a is axs[0])
    if summary is not None and summary.get("pushes"):
        axs[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# ------------------------------------------------------------------ the gait mechanism
TRIGGER_STYLE: dict[str | None, tuple[str, str]] = {"load": ("tab:blue", "unloading / ground contact (gate open)"),
                 "phase": ("tab:orange", "phase gate (load condition already true)"),
                 "both": ("tab:purple", "both at once"),
                 None: ("0.5", "no earlier step known")}


def _stance_spans(t: np.ndarray, st: np.ndarray, dt: float) -> list[tuple[float, float]]:
    edges = np.flatnonzero(np.diff(np.r_[0, st.astype(int), 0]))
    return [(t[a], t[b - 1] + dt) for a, b in zip(edges[::2], edges[1::2])]


def loads_plot(rec: np.ndarray, events: list[dict[str, Any]], summary: dict[str, Any], path: str | Path,
               window: float = 3.0) -> None:
    """What ends each stance and swing: the four legs' f_n over the last
    `window` seconds with the unloading threshold chi = chi_hat + chi_mod (records' {leg}_chi),
    stance shaded, every transition marked by what triggered it (events from
    cosim.analysis.gait.classify_transitions: lift-off ^, touchdown v, colour = trigger), and the
    trunk's roll and pitch below on the same time axis."""
    t = rec["time"]
    t0 = t[-1] - window
    sel = t >= t0
    tt = t[sel]
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    fig, axs = plt.subplots(len(LEGS) + 1, 1, figsize=(10, 9), sharex=True,
                            gridspec_kw={"height_ratios": [1] * len(LEGS) + [1.2]})
    fmax = max(float(np.max(rec[f"{leg}_f_n"][sel])) for leg in LEGS) if len(tt) else 1.0
    used = set()
    for ax, leg in zip(axs, LEGS):
        for a, b in _stance_spans(tt, rec[f"{leg}_stance"][sel].astype(bool), dt):
            ax.axvspan(a, b, color="0.88", lw=0)
        ax.plot(tt, rec[f"{leg}_f_n"][sel], color="k", lw=0.8)
        if f"{leg}_chi" in (rec.dtype.names or ()):
            ax.step(tt, rec[f"{leg}_chi"][sel], where="post", color="tab:red", lw=1.0, ls="--")
        for e in events:
            if e["leg"] != leg or e["time"] < t0:
                continue
            colour = TRIGGER_STYLE.get(e["trigger"], TRIGGER_STYLE[None])[0]
            ax.plot(e["time"], e["f_n"], "^" if e["kind"] == "liftoff" else "v", color=colour, ms=6,
                    mec="k", mew=0.4, zorder=5)
            used.add(e["trigger"] if e["trigger"] in TRIGGER_STYLE else None)
        ax.set_ylim(0, 1.05 * fmax)
        ax.set_ylabel(f"{leg} f_n [N]")
        ax.grid(alpha=0.3)
        lo = summary.get("legs", {}).get(leg, {}).get("liftoff_trigger") or {}
        if lo.get("n"):
            def pct(k: str, lo: dict = lo) -> float:
                return 100.0 * (lo.get(k) or 0.0)
            ax.set_title(f"{leg} lift-offs after the warm-up (n = {lo['n']}): {pct('load'):.0f} % by unloading "
                         f"({pct('load_at_phase_end'):.0f} % at the stance's end), {pct('phase'):.0f} % by the "
                         f"phase gate, {pct('both'):.0f} % both", fontsize=7, loc="left", pad=2)
    ax = axs[-1]
    ax.plot(tt, np.degrees(rec["roll"][sel]), label="roll", color="tab:green")
    ax.plot(tt, np.degrees(rec["pitch"][sel]), label="pitch", color="tab:brown")
    ax.set_ylabel("trunk [deg]")
    ax.set_xlabel("time [s]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper right")
    handles = [plt.Line2D([], [], color="0.88", lw=8, label="stance"),
               plt.Line2D([], [], color="tab:red", ls="--", label="chi = chi_hat + chi_mod"),
               plt.Line2D([], [], marker="^", ls="", color="0.4", label="lift-off"),
               plt.Line2D([], [], marker="v", ls="", color="0.4", label="touchdown")]
    handles += [plt.Line2D([], [], marker="o", ls="", color=TRIGGER_STYLE[k][0], label=TRIGGER_STYLE[k][1])
                for k in ("load", "phase", "both", None) if k in used]
    fig.suptitle(f"Leg loads and what ends each stance / swing (gait: {summary.get('gait', '?')})",
                 fontsize=9, y=0.995)
    fig.legend(handles=handles, loc="upper center", ncol=4, fontsize=7, frameon=False, bbox_to_anchor=(0.5, 0.975))
    fig.tight_layout(rect=(0, 0, 1, 0.93))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def hildebrand_plot(rows: Iterable[dict[str, Any]], path: str | Path, title: str | None = None) -> None:
    """Hildebrand's gait plot (Hildebrand 1965, 1976) of a sweep or a study: limb phase (the
    percent of the stride by which the fore footfall follows the ipsilateral hind one) on x,
    the hind duty factor in percent on y, one point per row.

    rows: dicts with `limb_phase` and `duty_factor` (fractions, as summary.json's
    `limb_phase` and `duty_factor_hind`: cosim.analysis.gait.hildebrand_point(summary, label)),
    optional `label` (annotated) and `coherence` (points below gait.COHERENCE_MIN, not
    phase-locked, are drawn hollow).  Rows with a missing value are skipped.  Regions:
    lateral-sequence (0-50 %) and diagonal-sequence (50-100 %) walks (duty factor >= 50 %)
    or runs, with lateral couplets towards 0 / 100 % and diagonal couplets towards 50 %;
    trot (50 %) and pace (0 / 100 %) bands of +-gait.TROT_PACE_BAND."""
    pts = [r for r in rows if r.get("limb_phase") is not None and r.get("duty_factor") is not None]
    fig, ax = plt.subplots(figsize=(7, 5.5))
    band = 100.0 * TROT_PACE_BAND
    ax.axvspan(50 - band, 50 + band, color="tab:red", alpha=0.12, lw=0)
    ax.axvspan(0, band, color="tab:olive", alpha=0.15, lw=0)
    ax.axvspan(100 - band, 100, color="tab:olive", alpha=0.15, lw=0)
    ax.axhline(50, color="0.3", lw=1)
    for x_sequence in (25, 75):
        ax.axvline(x_sequence, color="0.5", lw=0.8, ls=":")
    ax.axvline(50, color="0.3", lw=0.8)
    y_lo = min([20.0] + [100.0 * r["duty_factor"] - 5 for r in pts])
    ax.set_xlim(0, 100)
    ax.set_ylim(max(0.0, y_lo), 100)
    style: dict[str, Any] = dict(ha="center", va="center", color="0.25")
    ax.text(25, 95, "lateral-sequence walk", fontsize=9, **style)
    ax.text(75, 95, "diagonal-sequence walk", fontsize=9, **style)
    ax.text(25, 46, "lateral-sequence run", fontsize=8, **style)
    ax.text(75, 46, "diagonal-sequence run", fontsize=8, **style)
    for x, text in ((12.5, "lateral\ncouplets"), (37.5, "diagonal\ncouplets"), (62.5, "diagonal\ncouplets"),
                    (87.5, "lateral\ncouplets")):
        ax.text(x, 88, text, fontsize=7, **style)
    ax.text(50, 70, "trot", fontsize=9, rotation=90, **style)
    ax.text(band / 2, 70, "pace", fontsize=8, rotation=90, **style)
    ax.text(100 - band / 2, 70, "pace", fontsize=8, rotation=90, **style)
    for x_sequence in (25, 75):
        ax.text(x_sequence + 1.5, 70, "singlefoot", fontsize=6, rotation=90, **style)
    for r in pts:
        x, y = 100.0 * (r["limb_phase"] % 1.0), 100.0 * r["duty_factor"]
        locked = r.get("coherence") is None or r["coherence"] >= COHERENCE_MIN
        ax.plot(x, y, "o", ms=6, color="tab:blue", mfc="tab:blue" if locked else "none")
        if r.get("label") is not None:
            ax.annotate(str(r["label"]), (x, y), xytext=(4, 3), textcoords="offset points", fontsize=7)
    ax.set_xlabel("limb phase: fore footfall after the ipsilateral hind one [% of stride]")
    ax.set_ylabel("duty factor (hind) [% of stride]")
    if any(r.get("coherence") is not None for r in pts):
        ax.plot([], [], "o", color="tab:blue", label="phase-locked")
        ax.plot([], [], "o", color="tab:blue", mfc="none", label=f"coherence < {COHERENCE_MIN}")
        ax.legend(fontsize=7, loc="lower right")
    ax.set_title(title or f"Hildebrand plot ({len(pts)} walks)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)

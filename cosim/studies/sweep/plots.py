"""The sweep's figures: figures.png (one grid variable), heatmaps.png (two),
phase_offsets.png (the leg pairs' phase offsets against the first grid variable) and
hildebrand.png (cosim.output.plots.hildebrand_plot of the walks)."""

import itertools
import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from cosim.output.plots import hildebrand_plot, plt  # (pyplot with the Agg backend cosim.output.plots selects)
from cosim.studies.store import Row, value
from cosim.studies.sweep.grid import Grid, Point
from lc_core.interface import LEGS

# (label, leading leg, following leg): offset = phase by which the second leg's
# touchdown follows the first's, as a fraction of the cycle in [0, 1)
PAIRS = (("LF-LH", "LF", "LH"), ("RF-RH", "RF", "RH"), ("LF-RF", "LF", "RF"), ("LH-RH", "LH", "RH"))
PAIR_STYLES = {"LF-LH": ("C0", "-"), "RF-RH": ("C1", "-"), "LF-RF": ("C2", "--"), "LH-RH": ("C3", "--")}
Groups = dict[tuple, list[Row]]   # grid-value tuple -> the rows of its repeats with a walk result


def _stats(vals: Sequence[Any], circular: bool = False) -> tuple[float, float]:
    v = [x for x in vals if isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)]
    if not v:
        return math.nan, math.nan
    if not circular:
        m = sum(v) / len(v)
        return m, math.sqrt(sum((x - m) ** 2 for x in v) / len(v))
    c = sum(math.cos(2 * math.pi * x) for x in v) / len(v)
    s = sum(math.sin(2 * math.pi * x) for x in v) / len(v)
    r = min(1.0, math.hypot(c, s))
    mean = (math.atan2(s, c) / (2 * math.pi)) % 1.0
    spread = math.sqrt(-2.0 * math.log(r)) / (2 * math.pi) if r > 1e-12 else 0.5
    return mean, spread


def pair_offsets(row: Mapping[str, str]) -> dict[str, float | None]:
    """{'LF-LH': ..., 'RF-RH': ..., 'LF-RF': ..., 'LH-RH': ...} from a row's per-leg phase
    offsets (relative to LF): circular differences in [0, 1), None where unknown."""
    off = {leg: value(row.get(f"{leg}_phase_offset")) for leg in LEGS}
    res: dict[str, float | None] = {}
    for label, a, b in PAIRS:
        lead, follow = off[a], off[b]
        if isinstance(lead, float) and isinstance(follow, float):
            res[label] = (follow - lead) % 1.0
        else:
            res[label] = None
    return res


def _groups(grid: Grid, points: Sequence[Point], rows: Mapping[str, Row]) -> Groups:
    """grid-value tuple -> list of rows (the repeats with a walk result)."""
    groups: Groups = {}
    for p in points:
        key = tuple(p.values[n] for n, _ in grid)
        groups.setdefault(key, [])
        row = rows.get(p.id)
        if row is not None and not (row.get("status") or "").startswith("error"):
            groups[key].append(row)
    return groups


def _wrap_breaks(x: Sequence[float], m: Sequence[float], s: Sequence[float]) -> tuple[list, list, list]:
    """Break the line where a phase jumps by more than half a cycle (a wrap at 0/1)."""
    xo: list[float] = []
    mo: list[float] = []
    so: list[float] = []
    for i, (xi, mi, si) in enumerate(zip(x, m, s)):
        if i and math.isfinite(mi) and math.isfinite(mo[-1]) and abs(mi - mo[-1]) > 0.5:
            xo.append((xi + xo[-1]) / 2)
            mo.append(math.nan)
            so.append(math.nan)
        xo.append(xi)
        mo.append(mi)
        so.append(si)
    return xo, mo, so


def _series(groups: Groups, keys: Sequence[tuple], get: Callable[[Row], Any],
            circular: bool = False) -> tuple[list[float], list[float]]:
    ms, ss = [], []
    for k in keys:
        m, s = _stats([get(r) for r in groups[k]], circular)
        ms.append(m)
        ss.append(s)
    return ms, ss


def make_plots(out: str | Path, grid: Grid, points: Sequence[Point], rows: Mapping[str, Row]) -> list[Path]:
    """The sweep's figures into out: figures.png (1 grid variable) or heatmaps.png (2), and
    always phase_offsets.png and hildebrand.png; the paths written."""
    out = Path(out)
    groups = _groups(grid, points, rows)
    written = []
    if len(grid) == 1:
        written.append(_figures(out / "figures.png", grid, groups))
    elif len(grid) == 2:
        written.append(_heatmaps(out / "heatmaps.png", grid, groups))
    written.append(_phase_offsets(out / "phase_offsets.png", grid, groups))
    names = [n for n, _ in grid]
    hildebrand_plot([{"limb_phase": value(r.get("limb_phase")), "duty_factor": value(r.get("duty_factor_hind")),
                      "coherence": value(r.get("limb_phase_coherence")),
                      "label": ", ".join(f"{n}={r.get(n)}" for n in names)}
                     for rs in groups.values() for r in rs], out / "hildebrand.png")
    written.append(out / "hildebrand.png")
    return written


def _num(col: str) -> Callable[[Row], Any]:
    return lambda r: value(r.get(col))


def _fell(groups: Groups) -> dict[tuple, bool]:
    """grid-value tuple -> whether some repeat fell."""
    return {k: any(value(r.get("fell")) for r in rs) for k, rs in groups.items()}


def _save(fig: Any, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _figures(path: Path, grid: Grid, groups: Groups) -> Path:
    """One grid variable: mean speed (falls marked), duty factors, phase offsets vs LF and
    heading change against it, error bars the spread over the repeats."""
    x_name, x_vals = grid[0]
    keys = [(v,) for v in x_vals]
    fell = _fell(groups)
    fig, axes = plt.subplots(2, 2, figsize=(11, 8), sharex=True)
    ax = axes[0, 0]
    m, s = _series(groups, keys, _num("mean_speed_mps"))
    ax.errorbar(x_vals, m, yerr=s, marker="o", capsize=3)
    fx = [k[0] for k in keys if fell[k]]
    if fx:
        ax.plot(fx, [m[keys.index((v,))] for v in fx], "rx", ms=10, mew=2, label="fell (some repeat)")
        ax.legend()
    ax.set_ylabel("mean speed [m/s]")
    ax = axes[0, 1]
    for leg in LEGS:
        m, s = _series(groups, keys, _num(f"{leg}_duty_factor"))
        ax.errorbar(x_vals, m, yerr=s, marker="o", capsize=3, label=leg)
    ax.set_ylabel("duty factor")
    ax.legend()
    ax = axes[1, 0]
    for leg in LEGS[1:]:
        xs, m, s = _wrap_breaks(x_vals, *_series(groups, keys, _num(f"{leg}_phase_offset"), circular=True))
        ax.errorbar(xs, m, yerr=s, marker="o", capsize=3, label=f"{leg} (rel. LF)")
    ax.set_ylim(0, 1)
    ax.set_ylabel("phase offset [cycle]")
    ax.legend()
    ax = axes[1, 1]
    m, s = _series(groups, keys, _num("heading_change_deg"))
    ax.errorbar(x_vals, m, yerr=s, marker="o", capsize=3)
    ax.set_ylabel("heading change [deg]")
    for ax in axes[1]:
        ax.set_xlabel(x_name)
    for ax in axes.flat:
        ax.grid(alpha=0.3)
    fig.suptitle(f"sweep over {x_name} ({_n_repeats(groups)} repeat(s) per point; error bars: spread over repeats)")
    return _save(fig, path)


def _heatmaps(path: Path, grid: Grid, groups: Groups) -> Path:
    """Two grid variables: mean speed and the LF-LH phase offset over the grid (F: fell)."""
    (x_name, x_vals), (y_name, y_vals) = grid[0], grid[1]
    fell = _fell(groups)
    fig, axes = plt.subplots(1, 2, figsize=(12, 5))
    specs = [("mean speed [m/s]", _num("mean_speed_mps"), False, "viridis"),
             ("LF-LH phase offset [cycle]", lambda r: pair_offsets(r)["LF-LH"], True, "twilight")]
    for ax, (title, get, circ, cmap) in zip(axes, specs):
        z = [[_stats([get(r) for r in groups[(xv, yv)]], circ)[0] for xv in x_vals] for yv in y_vals]
        kw = {"vmin": 0.0, "vmax": 1.0} if circ else {}
        im = ax.imshow(z, origin="lower", aspect="auto", cmap=cmap, **kw)
        ax.set_xticks(range(len(x_vals)), [f"{v:.4g}" for v in x_vals], rotation=45)
        ax.set_yticks(range(len(y_vals)), [f"{v:.4g}" for v in y_vals])
        for i, yv in enumerate(y_vals):
            for j, xv in enumerate(x_vals):
                if math.isfinite(z[i][j]):
                    ax.text(j, i, f"{z[i][j]:.3g}" + (" F" if fell[(xv, yv)] else ""), ha="center",
                            va="center", fontsize=8, color="k",
                            bbox={"boxstyle": "round,pad=0.15", "fc": "w", "alpha": 0.6, "lw": 0})
        ax.set_xlabel(x_name)
        ax.set_ylabel(y_name)
        ax.set_title(title + " (F: fell)")
        fig.colorbar(im, ax=ax)
    return _save(fig, path)


def _pair(label: str) -> Callable[[Row], float | None]:
    return lambda r: pair_offsets(r)[label]


def _kind(label: str) -> str:
    return "ipsilateral" if label in ("LF-LH", "RF-RH") else "contralateral"


def _phase_offsets(path: Path, grid: Grid, groups: Groups) -> Path:
    """The leg pairs' phase offsets against the first grid variable: one panel (one grid
    variable) or one panel per pair, a line per value of the other variables."""
    x_name, x_vals = grid[0]
    names = [n for n, _ in grid]
    others = list(itertools.product(*[vals for _, vals in grid[1:]]))
    if len(grid) == 1:
        fig, ax = plt.subplots(figsize=(10, 5))
        keys = [(v,) for v in x_vals]
        for label, _, _ in PAIRS:
            xs, m, s = _wrap_breaks(x_vals, *_series(groups, keys, _pair(label), circular=True))
            c, ls = PAIR_STYLES[label]
            ax.errorbar(xs, m, yerr=s, color=c, ls=ls, marker="o", capsize=3, label=f"{label} ({_kind(label)})")
        axes = [ax]
    else:
        fig, axes2 = plt.subplots(2, 2, figsize=(12, 8), sharex=True, sharey=True)
        axes = list(axes2.flat)
        for ax, (label, _, _) in zip(axes, PAIRS):
            for o in others:
                keys = [(xv, *o) for xv in x_vals]
                xs, m, s = _wrap_breaks(x_vals, *_series(groups, keys, _pair(label), circular=True))
                lab = ", ".join(f"{n}={v:.4g}" for n, v in zip(names[1:], o))
                ax.errorbar(xs, m, yerr=s, marker="o", capsize=3, label=lab if len(others) <= 8 else None)
            ax.set_title(f"{label} ({_kind(label)})")
        if len(others) <= 8:
            axes[0].legend(fontsize=7)
    for ax in axes:
        ax.set_ylim(0, 1)
        ax.set_yticks([0, 0.25, 0.5, 0.75, 1.0])
        ax.grid(alpha=0.3)
        ax.set_xlabel(x_name)
        ax.set_ylabel("phase offset [cycle]")
    if len(grid) == 1:
        axes[0].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
        axes[0].set_title("phase by which the 2nd leg's touchdown follows the 1st's")
    return _save(fig, path)


def _n_repeats(groups: Groups) -> int:
    return max((len(v) for v in groups.values()), default=0)

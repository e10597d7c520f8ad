"""The tuner's plots in DIR: history.png, importance.png (optuna's) and hildebrand.png."""

import json
import warnings
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import optuna
from optuna.trial import TrialState

from cosim.output.plots import hildebrand_plot, plt  # (pyplot with the Agg backend cosim.output.plots selects)


def make_plots(study: optuna.Study, out: str | Path, rows: Sequence[Mapping[str, Any]],
               log: Callable[..., object] = print) -> list[Path]:
    """history.png, importance.png, hildebrand.png where they can be drawn; the list written."""
    out = Path(out)
    written = []
    done = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)

        def save(ax: Any, name: str, size: tuple[float, float]) -> None:
            ax.figure.set_size_inches(*size)
            ax.figure.tight_layout()
            ax.figure.savefig(out / name, dpi=100)
            plt.close(ax.figure)
            written.append(out / name)

        if done:
            save(optuna.visualization.matplotlib.plot_optimization_history(study), "history.png", (8, 5))
        varied = [n for n in study.user_attrs["definition"]["space"]
                  if len({json.dumps(t.params.get(n)) for t in done}) > 1]
        if len(done) >= 2 and varied:
            try:
                save(optuna.visualization.matplotlib.plot_param_importances(study), "importance.png", (8, 4))
            except (RuntimeError, ValueError, ZeroDivisionError) as e:
                log(f"no importance.png: {e}")
        else:
            log(f"no importance.png: it needs >= 2 completed trials with varied values ({len(done)} completed)")
    pts = [{"limb_phase": r.get("limb_phase"), "duty_factor": r.get("duty_factor_hind"),
            "coherence": r.get("limb_phase_coherence"), "label": f"#{r['trial']}"}
           for r in rows if r["state"] == "COMPLETE"]
    try:
        hildebrand_plot(pts, out / "hildebrand.png", title=f"cosim tune: {len(pts)} trials")
        written.append(out / "hildebrand.png")
    except Exception as e:  # noqa: BLE001 -- another helper's plot; the study's results stand
        log(f"no hildebrand.png: {type(e).__name__}: {e}")
    plt.close("all")
    return written


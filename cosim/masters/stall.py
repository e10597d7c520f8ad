"""The stall watch: a walk whose trunk advances less than stall.min_progress_m along its
start heading, with no leg switching phase, for stall.window_s, has stalled (the master
ends it with that status; exit code 4)."""

from __future__ import annotations

from cosim.analysis.verdict import STALLED


class StallWatch:
    """The scenario's stall watch for one walk, fed at the records."""

    def __init__(self, scenario) -> None:
        self.window = scenario.stall.window_s
        self.min_progress = scenario.stall.min_progress_m
        self._history: list[tuple[float, float, int]] = []     # (t, progress, transitions)

    def __call__(self, t: float, progress: float, transitions: int) -> str | None:
        """None while walking; the status string once the last window_s saw less than
        min_progress_m of progress [m] and no new transition (transitions: their count)."""
        if self.window <= 0.0:
            return None
        h = self._history
        h.append((t, progress, transitions))
        while len(h) > 1 and t - h[1][0] >= self.window:
            h.pop(0)
        t0, p0, n0 = h[0]
        if t - t0 >= self.window and progress - p0 < self.min_progress and transitions == n0:
            return (f"{STALLED} at t = {t:.3f} s: {progress - p0:.4f} m of progress and no transition in the "
                    f"last {t - t0:.2f} s (stall.window_s = {self.window}, stall.min_progress_m = "
                    f"{self.min_progress})")
        return None

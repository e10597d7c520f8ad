"""The weight-following threshold's ablation: payloads of 0.5-3 kg (11-66 % of the robot's
4.52 kg), carried from the start or put on at t = 10 s, each walked 40 s with the threshold
(the default) and without it (adaptation.weight_threshold = false); per walk whether it
ends locked in the default walk's diagonal sequence (its last 8 cycles).

    python studies/robustness/weight-threshold/ablation.py     # writes ablation.csv beside it

The in-process controller cores (backend "direct", the FMUs' records bit for bit), two
processes.
"""

import csv
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[2]))

from cosim.masters.native import run_walk  # noqa: E402
from cosim.scenario.model import Scenario  # noqa: E402

MASSES = (0.5, 1.0, 1.5, 2.0, 2.5, 3.0)
TIMES = (0.0, 10.0)
PATTERN = "diagonal-sequence walk"


def walk(case):
    mass, time, on = case
    s = run_walk(Scenario.load(None, ["sim.duration=40", f"payload.mass={mass!r}", f"payload.time={time!r}",
                                      f"adaptation.weight_threshold={'true' if on else 'false'}"]),
                 backend="direct").summary
    return {"payload_kg": mass, "payload_time_s": time, "weight_threshold": on, "status": s["status"],
            "end_pattern": s["end_pattern"], "end_locked": s["end_locked"],
            "locked_in_pattern": bool(s["end_locked"] and s["end_pattern"] == PATTERN),
            "speed_ratio": round(s["mean_speed_mps"] / s["nominal_speed_mps"], 3)}


if __name__ == "__main__":
    cases = [(m, t, on) for on in (True, False) for t in TIMES for m in MASSES]
    with ProcessPoolExecutor(2) as ex:
        rows = list(ex.map(walk, cases))
    with open(HERE / "ablation.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    for on in (True, False):
        for t in TIMES:
            got = [r for r in rows if r["weight_threshold"] == on and r["payload_time_s"] == t]
            print(f"weight_threshold {'on ' if on else 'off'}, payload at {t:g} s: locked in the pattern with "
                  + ", ".join(f"{r['payload_kg']:g} kg {'yes' if r['locked_in_pattern'] else r['end_pattern'] or 'no'}"
                              for r in got))

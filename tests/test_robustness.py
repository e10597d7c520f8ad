"""cosim robustness: the bisection, the verdict of one walk, and a small real run on a local
Dask cluster that resumes."""

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest

from cosim.robot import load_robot
from cosim.scenario.model import Scenario
from cosim.studies.robustness import margins as R

ROOT = Path(__file__).resolve().parents[1]


def bisect(threshold, hi=8.0, rounds=5):
    """A Bisection driven by a walk that passes below `threshold`."""
    b = R.Bisection(hi, rounds)
    walked = []
    while (v := b.next()) is not None:
        walked.append(v)
        b.record(v, v < threshold)
    return b.result(), walked


@pytest.mark.parametrize("threshold", [0.3, 2.0, 5.5, 7.9])
def test_the_bisection_brackets_the_threshold_to_its_resolution(threshold):
    r, walked = bisect(threshold)
    assert walked[:2] == [0.0, 8.0] and len(walked) == 2 + 5
    assert r["margin"] < threshold <= r["first_fail"] and r["first_fail"] - r["margin"] == pytest.approx(8.0 / 2**5)
    assert not r["at_least"]


def test_a_walk_that_fails_undisturbed_has_margin_0_and_one_that_never_fails_the_whole_range():
    r, walked = bisect(-1.0)
    assert walked == [0.0] and r == {"margin": 0.0, "at_least": False, "first_fail": 0.0}
    r, walked = bisect(100.0)
    assert walked == [0.0, 8.0] and r["margin"] == 8.0 and r["at_least"]


def summary(fell=False, stalled=False, pushes=(), terrain=None, end=("diagonal-sequence walk", True)):
    return {"fell": fell, "stalled": stalled, "pushes": list(pushes), "terrain": terrain or {"kind": "flat"},
            "end_pattern": end[0], "end_locked": end[1], "mean_speed_mps": 0.1, "nominal_speed_mps": 0.1,
            "heading_change_deg_per_60s": 0.0}


def test_judge_reads_the_criteria_from_the_summary():
    ds = "diagonal-sequence walk"
    push = {"pattern_after": ds, "cycles_to_relock": 5}
    assert R.judge(summary(pushes=[push]), ds)["locked"]
    assert not R.judge(summary(pushes=[{**push, "cycles_to_relock": 6}]), ds)["locked"]
    assert not R.judge(summary(pushes=[{**push, "pattern_after": "trot"}]), ds)["locked"]
    step = {"kind": "step", "reached_at_s": 4.0, "pattern_after": ds, "cycles_to_relock": 1}
    assert R.judge(summary(terrain=step), ds)["locked"]
    assert R.judge(summary(), ds)["locked"] and not R.judge(summary(end=(ds, False)), ds)["locked"]
    assert not R.judge(summary(), "trot")["locked"]
    j = R.judge(summary(fell=True), ds)
    assert (j["no_fall"], j["no_stall"], j["on_course"], j["locked"]) == (False, False, False, False)
    j = R.judge(summary(stalled=True), ds)
    assert (j["no_fall"], j["no_stall"], j["on_course"], j["locked"]) == (True, False, False, False)
    assert R.judge(summary(), ds)["on_course"]
    turning = {**summary(), "heading_change_deg_per_60s": -5.1}
    assert not R.judge(turning, ds)["on_course"] and R.judge(turning, ds)["locked"]
    slow = {**summary(), "mean_speed_mps": 0.069}
    assert not R.judge(slow, ds)["on_course"]


@pytest.mark.parametrize("name", list(R.MARGINS))
def test_every_margin_makes_a_valid_scenario_that_does_what_it_says(name):
    m = R.MARGINS[name]
    assert m.overrides(0.0) == []
    sc = Scenario.load(None, m.overrides(m.hi / 2))
    if m.kind == "push":
        (p,) = sc.pushes
        assert p.impulse == pytest.approx(m.hi / 2) and p.time == R.PUSH_TIME
        assert (p.force[1] if name == "push_lateral" else p.force[0]) > 0
    elif m.kind == "payload":
        assert sc.payload.mass == m.hi / 2
    else:
        assert sc.terrain.kind == name.split("_")[0]


def test_a_small_robustness_run_finds_a_margin_and_resumes(tmp_path):
    """One margin, one bisection step, on a local Dask cluster of one worker: the
    undisturbed walk, the range's end, one midpoint; a rerun into the same folder walks
    nothing again."""
    cmd = [sys.executable, "-m", "cosim", "robustness", "--margin", "push_lateral", "--rounds", "1",
           "--duration", "14", "--workers", "1", "--out", str(tmp_path / "r")]
    r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    rows = list(csv.DictReader(open(tmp_path / "r" / "robustness.csv")))
    assert [(x["margin"], float(x["value"])) for x in rows][:2] == [("none", 0.0), ("push_lateral", 8.0)]
    assert len(rows) <= 4
    data = json.loads((tmp_path / "r" / "robustness.json").read_text())
    res = data["margins"]["default"]["push_lateral"]
    assert data["undisturbed_pattern"]["default"] == "diagonal-sequence walk"
    assert 0.0 <= res["locked"]["margin"] <= res["no_stall"]["margin"] <= res["no_fall"]["margin"] <= 8.0
    assert (tmp_path / "r" / "robustness.png").stat().st_size > 0
    r2 = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert r2.returncode == 0 and "0 to run" in r2.stdout and ", 1 to run" not in r2.stdout
    assert len(list(csv.DictReader(open(tmp_path / "r" / "robustness.csv")))) == len(rows)


def test_an_unknown_margin_is_exit_code_3(tmp_path):
    r = subprocess.run([sys.executable, "-m", "cosim", "robustness", "--margin", "tsunami", "--out", str(tmp_path)],
                       cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 3 and "tsunami" in r.stderr


def test_each_target_is_walked_at_its_phases_with_its_value():
    """The pushes a quarter cycle apart from PUSH_TIME, the steps a quarter stride apart from
    TERRAIN_AT, rough ground with 4 seeds, the slopes and the payload (+25 % of the robot's
    mass) once."""
    from cosim.studies.robustness import targets as T
    sc = Scenario.load(None, [])
    mass = load_robot().total_mass
    by = {t.margin: t.variants(sc, mass) for t in T.TARGETS}
    cycle = sc.controller.T_sw / (1.0 - sc.controller.beta)
    assert [len(v) for v in by.values()] == [1, 1, 4, 4, 4, 4, 4, 1]
    pushes = [Scenario.load(None, sets).pushes[0] for _, sets in by["push_fore_aft"]]
    assert [p.time for p in pushes] == pytest.approx([R.PUSH_TIME + k * cycle / 4 for k in range(4)])
    assert all(p.force == (20.0, 0.0, 0.0) and p.duration == R.PUSH_DURATION for p in pushes)
    lateral = Scenario.load(None, by["push_lateral"][0][1]).pushes[0]
    assert lateral.force == (0.0, 20.0, 0.0)
    steps = [Scenario.load(None, sets).terrain for _, sets in by["step_down"]]
    stride = sc.controller.L_str / sc.controller.beta
    assert [s.position for s in steps] == pytest.approx([R.TERRAIN_AT + k * stride / 4 for k in range(4)])
    assert all(s.kind == "step" and s.direction == "down" and s.height == 0.02 for s in steps)
    assert [Scenario.load(None, sets).terrain.seed for _, sets in by["rough"]] == [0, 1, 2, 3]
    payload = Scenario.load(None, by["payload"][0][1]).payload
    assert payload.mass == pytest.approx(0.25 * mass) and payload.time == 0.0


def test_met_counts_a_target_met_only_when_every_walk_passes():
    from cosim.studies.robustness import targets as T
    table = [{"label": "a", "target": "x", "passed": True}, {"label": "a", "target": "x", "passed": False},
             {"label": "a", "target": "y", "passed": True}, {"label": "a", "target": "", "passed": ""}]
    assert T.met(table) == {"a": {"x": (1, 2), "y": (1, 1)}}


def test_a_small_targets_run_writes_every_walk_and_the_met_counts(tmp_path):
    cmd = [sys.executable, "-m", "cosim", "robustness", "--targets", "--duration", "3", "--workers", "1",
           "--set", "sim.warmup=0.5", "--out", str(tmp_path / "t")]
    r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stdout + r.stderr
    rows = list(csv.DictReader(open(tmp_path / "t" / "targets.csv")))
    assert len(rows) == 1 + 23 and rows[0]["margin"] == "none"
    data = json.loads((tmp_path / "t" / "targets.json").read_text())
    met = data["met"]["default"]
    assert len(met) == 8 and sum(m["walks"] for m in met.values()) == 23
    assert all(m["met"] == (m["passed"] == m["walks"]) for m in met.values())
    assert "MET" in r.stdout or "not met" in r.stdout

"""The named scenarios (cosim/scenario/shipped/): each walks its stated pattern, and the default
scenario is the locked diagonal-sequence walk with the statics beside each leg."""

import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from cosim.analysis.verdict import LOCKED_COHERENCE, liftoffs_by_unloading, verdict_fields, verdict_line
from cosim.masters.native import run_walk
from cosim.robot import load_robot
from cosim.scenario import named as named_scenarios
from cosim.scenario.model import Scenario, ScenarioError
from lc_core.interface import LEGS

ROOT = Path(__file__).resolve().parents[1]
ROBOT = load_robot()
SHIPPED = ("diagonal-sequence-walk", "lateral-sequence-walk", "trot", "seed-values")


def test_the_catalog_lists_the_shipped_scenarios_default_first():
    assert named_scenarios.names()[0] == named_scenarios.DEFAULT_NAME
    assert sorted(named_scenarios.names()) == sorted(SHIPPED)
    out = subprocess.run([sys.executable, "-m", "cosim", "scenarios"], cwd=ROOT, capture_output=True,
                         text=True, check=True).stdout
    for s in named_scenarios.catalog():
        assert f"{s.name}" in out and s.description in out and str(s.path) in out


def test_the_default_name_is_the_defaults():
    assert (Scenario.load(named_scenarios.DEFAULT_NAME, []).flat()
            == Scenario.load(None, []).flat())


@pytest.mark.parametrize("name", [n for n in SHIPPED if n != "seed-values"])   # seed-values: no study file
def test_a_named_scenario_has_the_values_of_its_study(name):
    """Each shipped scenario holds only differences from the defaults; resolved, it is its
    study's scenario value for value (but the study's duration)."""
    s = named_scenarios.load(name)
    got = Scenario.load(name, []).flat()
    study = Scenario.load(ROOT / s.source, []).flat()
    # the default walk is its study's with the swing inhibition, which leaves that walk's motion
    # as it was (tests/test_inhibition.py); its study was made without it
    skip = ("sim.duration", "inhibition.enabled") if name == named_scenarios.DEFAULT_NAME else ("sim.duration",)
    assert {k: v for k, v in got.items() if k not in skip} == {k: v for k, v in study.items() if k not in skip}


@pytest.mark.parametrize("name", SHIPPED)
def test_each_named_scenario_walks_its_pattern_for_20_s(name, fmu_path, coordination_fmu):
    s = named_scenarios.load(name)
    sc = Scenario.load(name, ["sim.duration=20"])
    res = run_walk(sc, fmu_path=fmu_path, coordination_fmu=coordination_fmu if sc.coordination.enabled else None)
    summary = res.summary
    assert summary["status"] == "ok" and not summary["fell"]
    assert summary["gait"] == s.pattern, summary["verdict"]
    assert summary["locked"] is s.locked, summary["verdict"]
    if s.locked:
        assert all(summary["legs"][leg]["phase_coherence"] >= LOCKED_COHERENCE for leg in LEGS)
        assert summary["liftoffs_by_unloading"] >= 0.8
        assert summary["min_speed_moving_mean_mps"] > 0.0          # never backwards
        for leg in LEGS:                                           # the statics of the pattern found
            st = summary["legs"][leg]["statics"]
            assert st["pattern"] == s.pattern and 0.0 < st["stance_fraction"] <= 1.0
    else:
        assert all(summary["legs"][leg]["statics"] is None for leg in LEGS)
    assert summary["verdict"].startswith(f"{s.pattern}, {'locked' if s.locked else 'not locked'}, ")


def test_the_default_walk_is_the_locked_walk_with_its_tripod_statics(fmu_path):
    """The default's fore legs keep about two thirds of their stance, as the tripod statics
    predicts for a diagonal-sequence walk (the leg diagonal to a swinging one is unloaded);
    the hind legs keep theirs."""
    res = run_walk(Scenario.load(None, ["sim.duration=20"]), fmu_path=fmu_path)
    s = res.summary
    assert s["verdict"] == "diagonal-sequence walk, locked, 100% of lift-offs by unloading"
    legs = s["legs"]
    for leg in ("LF", "RF"):
        assert legs[leg]["statics"]["stance_fraction"] == pytest.approx(0.68, abs=0.01)
        assert legs[leg]["stroke_fraction"] == pytest.approx(legs[leg]["statics"]["stance_fraction"], abs=0.05)
    for leg in ("LH", "RH"):
        assert legs[leg]["statics"]["stance_fraction"] == 1.0
        assert 0.7 < legs[leg]["stroke_fraction"] < 1.0
    assert abs(s["mean_speed_mps"] / s["nominal_speed_mps"] - 1.0) <= 0.10
    assert abs(s["heading_change_deg_per_60s"]) <= 5.0
    line = verdict_line(s)
    assert line.startswith(s["verdict"]) and "LF 0.6" in line and "(0.68)" in line


def _legs(coherence, loads):
    return {leg: {"phase_coherence": c, "stride_length_m": 0.05,
                  "liftoff_trigger": {"n": n, "load": share}}
            for leg, c, (n, share) in zip(LEGS, coherence, loads)}


def test_locked_needs_every_leg_coherent_in_a_classified_pattern():
    sc = Scenario.load(None, [])
    loads = [(10, 1.0)] * 4
    assert verdict_fields(_legs([1.0, 0.95, 0.99, 0.97], loads), "trot", sc, ROBOT)["locked"]
    assert not verdict_fields(_legs([1.0, 0.949, 0.99, 0.97], loads), "trot", sc, ROBOT)["locked"]
    assert not verdict_fields(_legs([1.0, None, 0.99, 0.97], loads), "trot", sc, ROBOT)["locked"]
    assert not verdict_fields(_legs([1.0] * 4, loads), "irregular", sc, ROBOT)["locked"]


def test_liftoffs_by_unloading_pools_the_legs_by_their_counts():
    legs = _legs([1.0] * 4, [(10, 1.0), (30, 0.5), (0, None), (10, 0.0)])
    assert liftoffs_by_unloading(legs) == pytest.approx((10 + 15 + 0) / 50)
    assert liftoffs_by_unloading(_legs([1.0] * 4, [(0, None)] * 4)) is None


def test_stroke_fraction_is_the_stroke_over_each_legs_own_L_str():
    sc = Scenario.load(None, ["controller.LF.L_str=0.08"])
    legs = _legs([1.0] * 4, [(1, 1.0)] * 4)
    verdict_fields(legs, "pronk", sc, ROBOT)
    assert legs["LF"]["stroke_fraction"] == pytest.approx(0.05 / 0.08)
    assert legs["RF"]["stroke_fraction"] == pytest.approx(0.05 / sc.controllers["RF"].L_str)


def test_unknown_scenario_name_lists_the_known_ones(tmp_path):
    with pytest.raises(ScenarioError) as e:
        Scenario.load("no-such-walk", [])
    assert "not a named scenario" in str(e.value) and "diagonal-sequence-walk" in str(e.value)


@pytest.mark.parametrize("about, word", [('description = 1', "about.description"),
                                         ('pattern = "trot"\nlocked = "yes"', "about.locked"),
                                         ('colour = "red"', "unknown about key")])
def test_a_bad_about_table_is_named(tmp_path, about, word):
    full = {"description": '"d"', "pattern": '"trot"', "locked": "true", "source": '"s"'}
    for line in about.split("\n"):
        k, v = line.split(" = ")
        full[k] = v
    f = tmp_path / "s.toml"
    f.write_text("[about]\n" + "\n".join(f"{k} = {v}" for k, v in full.items()) + "\n")
    tomllib.loads(f.read_text())
    with pytest.raises(ScenarioError, match=word):
        Scenario.load(f, [])

"""The typed scenario: sections read as attributes, defaults from the controller core and the
robot model, per-leg controller overrides, every problem reported at once, one fall test."""

import dataclasses
import math
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from cosim.robot import load_robot
from cosim.robot.design import ROBOT_PARAMETERS
from cosim.scenario.model import DEFAULT_SCENARIO, Scenario, ScenarioError
from lc_core.interface import LEGS, PARAMETER_DEFAULTS

ROOT = Path(__file__).resolve().parents[1]
L = load_robot().l
THREE_BAD = ["sim.duration=-1", "plant.substeps=0", "beta=2"]


def test_three_bad_values_are_reported_in_one_run():
    with pytest.raises(ScenarioError) as e:
        Scenario.load(None, THREE_BAD)
    problems = e.value.problems
    assert len(problems) == 3, problems
    for name in ("sim.duration", "plant.substeps", "beta"):
        assert sum(name in p for p in problems) == 1, (name, problems)
        assert name in str(e.value)


def test_cli_walk_lists_every_problem_and_exits_3(tmp_path):
    out = tmp_path / "run"
    args = [a for item in THREE_BAD for a in ("--set", item)]
    r = subprocess.run([sys.executable, "-m", "cosim", "walk", *args, "--out", str(out)],
                       cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert r.returncode == 3, r.stderr
    assert "3 problems" in r.stderr
    for text in ("sim.duration = -1", "plant.substeps = 0", "beta = 2"):
        assert text in r.stderr, r.stderr
    assert not out.exists()


def test_bad_names_and_values_of_every_kind_are_collected(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text("[sim]\nwarmup = -1\nnope = 2\n[controller.LF]\nKp = [1.0, 2.0]\n[coordination]\nenabled = 3\n")
    with pytest.raises(ScenarioError) as e:
        Scenario.load(f, ["Kp[4]=1", "robot.hip_y=5", "foo=1", "start.RH=nan"])
    text = str(e.value)
    for word in ("sim.warmup", "sim.nope", "controller.LF.Kp", "coordination.enabled", "Kp[4]",
                 "robot.hip_y", "foo", "start.RH"):
        assert word in text, (word, text)
    assert len(e.value.problems) == 8


def test_controller_defaults_are_the_cores():
    sc = Scenario.load(None, [])
    params = sc.controller_params("LF")
    for name, v in PARAMETER_DEFAULTS.items():
        if not name.startswith(("l[", "phi_start", "stance_start")):
            assert params[name] == v, name
    # the default file repeats none of them: its [controller] holds overrides only
    table = tomllib.loads(DEFAULT_SCENARIO.read_text()).get("controller", {})
    for key, v in table.items():
        if key in LEGS:
            continue
        default = [PARAMETER_DEFAULTS[f"{key}[{j}]"] for j in (1, 2, 3)] if isinstance(v, list) else \
            PARAMETER_DEFAULTS[key]
        assert v != default, key


def test_robot_defaults_are_the_robot_models():
    sc = Scenario.load(None, [])
    assert {p.name: p.default for p in ROBOT_PARAMETERS} == dataclasses.asdict(sc.robot)
    assert Scenario.load(None, ["robot.hip_y=0.11"]).robot.hip_y == 0.11


def test_sections_are_frozen_attributes():
    sc = Scenario.load(None, ["sim.duration=2.5", "plant.substeps=2", "coordination.enabled=true"])
    assert (sc.sim.duration, sc.plant.substeps, sc.coordination.enabled) == (2.5, 2, True)
    assert isinstance(sc.plant.substeps, int) and sc.start.LF == 0.75
    assert Scenario.load(None, []).coordination.enabled is False
    with pytest.raises(dataclasses.FrozenInstanceError):
        sc.sim.duration = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        sc.sim = None


def test_a_leg_group_sets_both_legs_of_the_pair():
    sc = Scenario.load(None, ["controller.fore.dy_AEP=-0.008", "controller.hind.Kp[2]=16.5"])
    assert sc.controllers["LF"].dy_AEP == sc.controllers["RF"].dy_AEP == -0.008
    assert sc.controllers["LH"].dy_AEP == sc.controllers["RH"].dy_AEP == sc.controller.dy_AEP != -0.008
    assert sc.controllers["LH"].Kp[1] == sc.controllers["RH"].Kp[1] == 16.5 != sc.controllers["LF"].Kp[1]
    assert sc.knows("controller.fore.beta") and not sc.knows("controller.fore.nope")
    with pytest.raises(ScenarioError) as e:
        Scenario.load(None, ["controller.hind.nope=1"])
    assert "controller.hind.nope" in str(e.value) and "controller.LH" not in str(e.value)


def test_per_leg_controller_overrides(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text("[controller]\nh_tc = 0.03\n[controller.RH]\nbeta = 0.7\n")
    sc = Scenario.load(f, ["controller.LF.Kp[2]=16.5"])
    assert sc.controller.h_tc == 0.03 and sc.controller.beta == PARAMETER_DEFAULTS["beta"]
    assert sc.controllers["RH"].beta == 0.7 and sc.controllers["RH"].h_tc == 0.03
    assert sc.controllers["LF"].Kp == (PARAMETER_DEFAULTS["Kp[1]"], 16.5, PARAMETER_DEFAULTS["Kp[3]"])
    assert sc.controllers["RF"] == sc.controller
    assert sc.controller_params("LF")["Kp[2]"] == 16.5 and sc.controller_params("RF")["Kp[2]"] != 16.5
    flat = sc.flat()
    assert flat["controller.RH.beta"] == 0.7 and flat["controller.LF.Kp[2]"] == 16.5 and flat["h_tc"] == 0.03
    assert not any(k.startswith("controller.RF.") for k in flat)
    # a leg's bad value names the leg
    with pytest.raises(ScenarioError, match="of LH: parameter beta"):
        Scenario.load(None, ["controller.LH.beta=0.2"])


def test_tables_copies_and_names():
    sc = Scenario.load(None, ["controller.LF.beta=0.7", "sim.duration=3"])
    assert Scenario.from_tables(sc.to_tables()) == sc
    c = sc.copy_with({"sim.settle": 0.25, "dy_AEP": 0.0})
    assert c.sim.settle == 0.25 and c.controller.dy_AEP == 0.0 and c.controllers["LF"].beta == 0.7
    assert sc.sim.settle == 0.5                                   # the original is unchanged
    assert all(sc.knows(n) for n in ("beta", "Kp[3]", "sim.settle", "controller.RH.Kd[1]", "robot.l1"))
    assert not any(sc.knows(n) for n in ("betta", "Kp[0]", "sim.nope", "controller.XX.beta", "start.LF.x"))


def test_one_fall_test():
    fall = Scenario.load(None, ["fall.min_height=0.1", "fall.max_tilt_deg=30"]).fall
    assert fall.status(1.0, 0.12, 0.0, 0.0) is None
    assert fall.status(1.0, 0.12, math.radians(29.9), -math.radians(29.9)) is None
    assert fall.status(1.25, 0.099, 0.0, 0.0).startswith("fell at t = 1.250 s: trunk height 0.099 m")
    assert "roll 31.0 deg" in fall.status(2.0, 0.12, math.radians(31.0), 0.0)
    assert "pitch -31.0 deg" in fall.status(2.0, 0.12, 0.0, -math.radians(31.0))

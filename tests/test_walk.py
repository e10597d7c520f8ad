"""The walk: the master with the real FMUs (fmpy) against the real PyBullet plant."""

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cosim.masters.native import run_walk
from cosim.output.results import read_csv, write_all
from cosim.robot import load_robot
from cosim.scenario.model import Scenario, ScenarioError
from lc_core.interface import LEGS

ROOT = Path(__file__).resolve().parents[1]
ROBOT = load_robot()
SUMMARY_KEYS = ["duration_s", "comm_step_s", "distance_m", "lateral_drift_m", "heading_change_deg",
                "mean_speed_mps", "fell", "min_trunk_height_m", "max_abs_roll_deg", "max_abs_pitch_deg",
                "wall_time_s", "realtime_factor", "status", "legs", "footfall_order", "parameters"]
LEG_KEYS = ["duty_factor", "swing_duration_s", "stance_duration_s", "stride_length_m", "phase_offset",
            "touchdowns"]


def scenario(*overrides):
    return Scenario.load(None, list(overrides))


@pytest.fixture(scope="module")
def short_walk(fmu_path):
    """A few seconds of the default scenario through the four FMUs."""
    return run_walk(scenario("sim.duration=5", "sim.warmup=1.5"), fmu_path=fmu_path)


import make_reference_walk as ref  # noqa: E402  (tests/ is on sys.path: conftest)

REFERENCE = json.loads((ROOT / "tests" / "data" / "reference_walk.json").read_text())

# How far a walk's figures may move from the recorded ones and still be the same walk.
# Measured: perturbing H or Kp by 1e-5 (relative) moves the golden walk's distance by
# < 1e-7 m and leaves every transition on the same 1 ms step, so a machine whose libm or
# PyBullet build differs in the last bits lands far inside these; the bugs they must
# catch (a wrong controller law) move transitions by whole steps and the trunk by mm.
GOLDEN_TOL = {"distance_m": 1e-3, "heading_change_deg": 0.5, "duty_factor": 0.01, "phase_offset": 0.01,
              "touchdowns": 0, "n_transitions": 0}
# The default walk is longer (5 s) and runs through the FMUs: a little looser.
DEFAULT_TOL = {"distance_m": 3e-3, "heading_change_deg": 1.0, "duty_factor": 0.02, "phase_offset": 0.03,
               "touchdowns": 0, "n_transitions": 1}


def figure_problems(got, expected, tol):
    """Where the figures got differ from expected by more than tol (an empty list: the same walk).
    Phase offsets are compared on the circle (an offset near 1 is near 0)."""
    problems = []

    def check(what, a, b, t, cyclic=False):
        d = abs(a - b)
        if cyclic:
            d = min(d, 1.0 - d)
        if d > t:
            problems.append(f"{what}: {a!r} vs recorded {b!r} (tolerance {t})")

    for k in ("fell", "status"):
        if got[k] != expected[k]:
            problems.append(f"{k}: {got[k]!r} vs recorded {expected[k]!r}")
    check("distance_m", got["distance_m"], expected["distance_m"], tol["distance_m"])
    check("heading_change_deg", got["heading_change_deg"], expected["heading_change_deg"],
          tol["heading_change_deg"])
    for leg in LEGS:
        g, e = got["legs"][leg], expected["legs"][leg]
        check(f"{leg} duty_factor", g["duty_factor"], e["duty_factor"], tol["duty_factor"])
        check(f"{leg} phase_offset", g["phase_offset"], e["phase_offset"], tol["phase_offset"], cyclic=True)
        check(f"{leg} touchdowns", g["touchdowns"], e["touchdowns"], tol["touchdowns"])
    n_got = got.get("n_transitions", len(got.get("transitions", [])))
    n_exp = expected.get("n_transitions", len(expected.get("transitions", [])))
    check("n_transitions", n_got, n_exp, tol["n_transitions"])
    return problems


def test_short_walk_matches_the_recorded_default_walk(short_walk):
    """The default scenario's 5 s walk gives the figures recorded in
    tests/data/reference_walk.json ("default_walk", regenerated with the reference):
    distance, heading, each leg's duty factor, phase offset and touchdowns, the number of
    transitions.  A wrong controller law moves them out of DEFAULT_TOL."""
    got = ref.figures(short_walk.summary, short_walk.transitions)
    expected = REFERENCE["default_walk"]
    assert got["duration_s"] == expected["duration_s"]
    assert got["nominal_speed_mps"] == pytest.approx(expected["nominal_speed_mps"], rel=1e-12)
    assert not figure_problems(got, expected, DEFAULT_TOL)
    # and it is a walk: forward, without falling, every leg stepping
    assert not got["fell"] and got["distance_m"] > 0.5 * got["nominal_speed_mps"] * got["duration_s"]
    assert all(got["legs"][leg]["touchdowns"] >= 3 for leg in LEGS)


def test_outputs_are_written_with_the_required_keys(short_walk, tmp_path):
    write_all(tmp_path, short_walk)
    s = json.loads((tmp_path / "summary.json").read_text())
    for key in SUMMARY_KEYS:
        assert key in s, key
    for leg in LEGS:
        for key in LEG_KEYS:
            assert key in s["legs"][leg], (leg, key)
    for name in ("beta", "T_sw", "L_str", "H", "dy_AEP", "chi_hat", "Kp[1]", "Kd[3]", "sim.comm_step",
                 "plant.substeps"):
        assert name in s["parameters"], name
    rec = read_csv(tmp_path / "results.csv")
    assert len(rec) == len(short_walk.records)
    for col in ("time", "x", "roll", "pitch", "yaw", "speed", "LF_f_n", "RH_stance", "LH_phi", "RF_tau2",
                "LF_theta3"):
        assert col in rec.dtype.names, col
    np.testing.assert_allclose(rec["x"], short_walk.records["x"], rtol=1e-8, atol=1e-9)
    for png in ("gait.png", "trunk.png"):
        assert (tmp_path / png).stat().st_size > 10_000


def test_fmu_and_direct_backends_give_identical_walks(fmu_path):
    """The FMI boundary changes nothing: same code, same floats, bit-identical records."""
    sc = scenario("sim.duration=1.5")
    a = run_walk(sc, fmu_path=fmu_path, backend="fmu")
    b = run_walk(sc, backend="direct")
    assert a.summary["status"] == b.summary["status"] == "ok"
    for name in a.records.dtype.names:
        assert np.array_equal(a.records[name], b.records[name]), name
    assert a.transitions == b.transitions


@pytest.mark.parametrize("override, word", [
    ("beta=1.5", "beta"), ("H=0.5", "H"), ("sim.comm_step=0", "sim.comm_step"),
    ("Kp[2]=-1", "Kp[2]"), ("plant.substeps=0", "plant.substeps"), ("nonsense=1", "nonsense"),
])
def test_bad_scenario_value_is_rejected_before_anything_runs(override, word):
    with pytest.raises(ScenarioError) as e:
        scenario(override)
    assert word in str(e.value)


def test_cli_bad_value_fails_fast_and_writes_nothing(tmp_path):
    out = tmp_path / "run"
    r = subprocess.run([sys.executable, "-m", "cosim", "walk", "--set", "beta=1.5", "--out", str(out)],
                       cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 3
    assert "beta" in r.stderr and "(0.25, 1)" in r.stderr
    assert not out.exists()


def test_missing_scenario_file_is_a_clear_error(tmp_path):
    with pytest.raises(ScenarioError, match="no such file"):
        Scenario.load(tmp_path / "nope.toml", [])


def test_fall_ends_the_run_and_keeps_what_was_recorded(fmu_path, tmp_path):
    """With no stiffness in the legs the robot collapses: the fall test stops the run."""
    sc = scenario("sim.duration=5", "sim.settle=0", "Kp=[0.2,0.2,0.2]", "Kd=[0.0,0.0,0.0]")
    res = run_walk(sc, fmu_path=fmu_path)
    s = res.summary
    assert s["fell"] is True and s["status"].startswith("fell at t =")
    assert 0 < s["duration_s"] < 5
    assert len(res.records) > 10 and res.records["time"][-1] <= s["duration_s"] + 1e-9
    write_all(tmp_path, res)
    saved = json.loads((tmp_path / "summary.json").read_text())
    assert saved["fell"] is True
    assert len(read_csv(tmp_path / "results.csv")) == len(res.records)


def test_fmu_failure_mid_run_names_leg_time_and_message(fmu_path, tmp_path):
    """A non-finite f_n reaching leg RH at t = 0.3 s: the FMU rejects it and fails the
    step; the run ends with a status naming the leg, the time and the FMU's message."""
    def hook(t, leg, inputs):
        if leg == "RH" and t >= 0.3:
            return (math.nan,) + tuple(inputs[1:])
        return inputs

    res = run_walk(scenario("sim.duration=2"), fmu_path=fmu_path, input_hook=hook)
    s = res.summary
    assert s["status"].startswith("FMU error in leg RH at t = 0.3"), s["status"]
    assert "f_n" in s["status"] and "not finite" in s["status"]
    assert not s["fell"]
    assert abs(res.records["time"][-1] - 0.3) < 0.01
    write_all(tmp_path, res)
    assert json.loads((tmp_path / "summary.json").read_text())["status"] == s["status"]


def test_cli_walk_writes_gif(tmp_path):
    out = tmp_path / "run"
    r = subprocess.run([sys.executable, "-m", "cosim", "walk", "--duration", "0.6", "--gif", "--quiet",
                        "--out", str(out)], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    for name in ("results.csv", "summary.json", "gait.png", "trunk.png", "walk.gif"):
        assert (out / name).is_file(), name
    import imageio.v2 as imageio
    frames = imageio.mimread(out / "walk.gif")
    assert len(frames) >= 10
    assert frames[0].std() > 5  # a real picture, not a blank frame


def golden_expected():
    expected = dict(REFERENCE)
    recorded = expected.pop("platform")
    expected.pop("default_walk", None)
    return expected, recorded


def check_golden_walk(fmu_path, backends=("fmu", "direct")):
    """Bit-identity on the platform the reference was recorded on; elsewhere (another
    interpreter, PyBullet build or libm code path) the same figures within GOLDEN_TOL."""
    expected, recorded = golden_expected()
    same_platform = recorded == ref.platform_key()
    got = None
    for backend in backends:
        got = json.loads(json.dumps(ref.reference(backend, fmu_path)))  # same float -> JSON path
        if same_platform:
            assert got == expected, backend
        else:
            assert not figure_problems(got, expected, GOLDEN_TOL), backend
    return same_platform, got


def test_speed_ups_leave_the_reference_walk_unchanged(fmu_path):
    """A 3 s walk with every value pinned gives exactly the figures recorded in
    tests/data/reference_walk.json (regenerate it with tests/make_reference_walk.py only
    for an intended model change): optimisations of the FMU, the master or the plant must
    not move a single bit, through the FMUs or in-process.  On another platform than the
    recorded one, the figures must agree within GOLDEN_TOL: no machine skips this test."""
    check_golden_walk(fmu_path)


def test_golden_walk_on_another_platform_is_a_tolerance_check(fmu_path, monkeypatch):
    """The branch other machines take, forced here: the platform detection says "another
    CPU", the golden walk must still agree within GOLDEN_TOL, and a recorded figure moved
    past its tolerance fails the check."""
    monkeypatch.setattr(ref, "platform_key", lambda: {"cpu_features": ["sse4_2"], "machine": "other"})
    same_platform, got = check_golden_walk(fmu_path, backends=("direct",))
    assert same_platform is False
    expected, _ = golden_expected()
    for key, moved in [("distance_m", 2e-3), ("heading_change_deg", 1.0)]:
        wrong = {**expected, key: expected[key] + moved}
        assert [p for p in figure_problems(got, wrong, GOLDEN_TOL) if p.startswith(key)]
    wrong = json.loads(json.dumps(expected))
    wrong["legs"]["RH"]["duty_factor"] += 0.02
    wrong["legs"]["LF"]["phase_offset"] = 0.98          # 0.02 away from 0.0 on the circle
    wrong["transitions"] = wrong["transitions"][:-1]
    assert len(figure_problems(got, wrong, GOLDEN_TOL)) == 3
    wrong["legs"]["LF"]["phase_offset"] = 0.995         # 0.005 away: within tolerance
    assert len(figure_problems(got, wrong, GOLDEN_TOL)) == 2

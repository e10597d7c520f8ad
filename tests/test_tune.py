"""The tuner (cosim/studies/tune/) and its objectives (cosim/analysis/objectives.py): the objectives on
constructed summaries, the search-space syntax, a small real study on a LocalCluster,
resumed, and the command's argument errors."""

import csv
import json

import numpy as np
import pytest

from cosim.analysis import objectives as ob
from cosim.analysis.gait import GAIT_TEMPLATES
from cosim.cli import main
from cosim.masters.native import run_walk
from cosim.robot import load_robot
from cosim.scenario.model import Scenario, ScenarioError
from cosim.scenario.sections import LEGACY_START_ORDER, TUNE_START_ORDER
from cosim.studies.cluster import connect
from cosim.studies.tune.cli import SPEC_FILE, apply_spec, spec_text
from cosim.studies.tune.problem import TuneError, make_problem, parse_param
from cosim.studies.tune.run import run_tune
from cosim.studies.tune.study import open_study
from lc_core.interface import LEGS

L = load_robot().l
SHORT = ["sim.duration=1.5", "sim.warmup=0.5"]
SPACE = ["plant.filter_tau=0.002:0.05:log", "Kp[1]=12:20"]


# ---------------------------------------------------------------------------- objectives
def good_summary(L_str=0.064, beta=0.76, T_sw=0.36, duration=60.0):
    """A summary meeting every issue-16 target, built from the seed's relations."""
    v_nom = L_str * (1 - beta) / (beta * T_sw)
    offsets = dict(zip(("RF", "LH", "RH"), GAIT_TEMPLATES["lateral-sequence walk"]))
    legs = {leg: {"duty_factor": beta, "stride_length_m": L_str, "phase_offset": offsets.get(leg, 0.0),
                  "phase_coherence": 1.0, "liftoff_trigger": {"load": 1.0, "phase": 0.0, "both": 0.0}}
            for leg in LEGS}
    return {"fell": False, "status": "ok", "duration_s": duration, "mean_speed_mps": v_nom,
            "nominal_speed_mps": v_nom, "heading_change_deg": 0.0, "heading_change_deg_per_60s": 0.0,
            "min_speed_moving_mean_mps": 0.5 * v_nom, "legs": legs,
            "parameters": {"L_str": L_str, "beta": beta, "T_sw": T_sw, "sim.warmup": 3.0}}


def test_a_walk_meeting_every_target_scores_zero():
    terms, missing = ob.fidelity_terms(good_summary())
    assert set(terms) == set(ob.TARGETS) and missing == []
    assert all(v == 0.0 for v in terms.values())
    assert ob.fidelity(good_summary()) == 0.0


def _only(terms, name):
    return {k for k, v in terms.items() if v > 0} == {name}


@pytest.mark.parametrize("change, target", [
    (lambda s: s["legs"]["LH"].update(phase_coherence=0.5), "coherence"),
    (lambda s: s["legs"]["RF"]["liftoff_trigger"].update(load=0.6), "unloading"),
    (lambda s: s["legs"]["RH"].update(stride_length_m=0.5 * s["parameters"]["L_str"]), "stroke"),
    (lambda s: s["legs"]["LF"].update(duty_factor=s["parameters"]["beta"] - 0.12), "duty"),
    (lambda s: s.update(mean_speed_mps=1.3 * s["nominal_speed_mps"]), "speed"),
    (lambda s: s.update(heading_change_deg_per_60s=-20.0), "heading"),
    (lambda s: s.update(min_speed_moving_mean_mps=-0.2 * s["nominal_speed_mps"]), "backwards"),
])
def test_each_missed_target_gives_its_own_shortfall(change, target):
    s = good_summary()
    change(s)
    terms, _ = ob.fidelity_terms(s)
    assert _only(terms, target), terms
    assert 0.0 < terms[target] <= 1.0
    assert ob.fidelity(s) == pytest.approx(terms[target])


def test_shortfalls_are_normalized_distances_to_the_thresholds():
    s = good_summary()
    for leg in LEGS:
        s["legs"][leg]["stride_length_m"] = 0.7 * s["parameters"]["L_str"]     # 30 % short: 15 % beyond
        s["legs"][leg]["liftoff_trigger"]["load"] = 0.4                          # half the required share
    s["legs"]["RF"]["phase_coherence"] = 0.0
    terms, _ = ob.fidelity_terms(s)
    assert terms["stroke"] == pytest.approx(0.30 - ob.STROKE_TOL)
    assert terms["unloading"] == pytest.approx(0.5)
    assert terms["coherence"] == pytest.approx(1.0 / 3.0)                         # one of the three legs at 0
    # within the tolerance is met, at any distance inside it
    s = good_summary()
    s["legs"]["LF"]["duty_factor"] += 0.9 * ob.DUTY_TOL
    s["mean_speed_mps"] *= 1 + 0.9 * ob.SPEED_TOL
    assert ob.fidelity(s) == 0.0


def test_stroke_and_duty_are_judged_against_the_legs_own_values():
    """A leg with its own L_str and beta (controller.LF.*, as summary parameters flatten
    them) is held to those, the others to the common ones."""
    s = good_summary()
    s["parameters"].update({"controller.LF.L_str": 0.05, "controller.LF.beta": 0.70})
    s["legs"]["LF"].update(stride_length_m=0.05, duty_factor=0.70)
    assert ob.fidelity(s) == 0.0
    s["legs"]["LF"].update(stride_length_m=0.064, duty_factor=0.76)      # the common values: now off
    terms, _ = ob.fidelity_terms(s)
    assert terms["stroke"] == pytest.approx((0.064 / 0.05 - 1 - ob.STROKE_TOL) / 4)
    assert terms["duty"] == pytest.approx((0.06 - ob.DUTY_TOL) / 0.70 / 4)


def test_missing_figures_count_as_not_met_and_are_named():
    s = good_summary()
    del s["legs"]["LH"]["liftoff_trigger"]
    del s["min_speed_moving_mean_mps"]
    terms, missing = ob.fidelity_terms(s)
    assert terms["unloading"] == pytest.approx(0.25) and "LH.liftoff_trigger[load]" in missing
    assert terms["backwards"] == 1.0 and "min_speed_moving_mean_mps" in missing


def test_the_moving_mean_comes_from_the_records_when_the_summary_lacks_it():
    s = good_summary()
    del s["min_speed_moving_mean_mps"]
    v = s["nominal_speed_mps"]
    t = np.arange(0.0, 10.0, 0.005)
    speed = np.full_like(t, v)
    speed[(t > 1.0) & (t < 1.6)] = -v            # backwards during the warm-up: not counted
    rec = {"time": t, "speed": speed}
    assert ob.fidelity_terms(s, rec)[0]["backwards"] == 0.0
    speed[(t > 5.0) & (t < 5.6)] = -0.5 * v       # half a nominal speed backwards, after it
    assert ob.fidelity_terms(s, rec)[0]["backwards"] == pytest.approx(0.5, abs=0.02)


def test_a_fall_or_a_controller_failure_is_the_worst_value():
    for change in ({"fell": True, "status": "fell at t = 2 s"}, {"status": "controller LF: doStep failed"}):
        s = good_summary()
        s.update(change)
        assert ob.fidelity(s) == ob.FALL_VALUE == len(ob.TARGETS)
        assert ob.Objective("pattern=trot")(s)[0] == ob.FALL_VALUE + 1.0
    # a walk with every figure missing scores as much as a fall, never more
    s = good_summary()
    s["legs"] = {}
    s.update(mean_speed_mps=None, heading_change_deg_per_60s=None, heading_change_deg=None,
             min_speed_moving_mean_mps=None)
    assert ob.fidelity(s) == pytest.approx(ob.FALL_VALUE)


def test_pattern_distance_to_a_template():
    s = good_summary()                                   # offsets = the lateral-sequence walk
    obj = ob.Objective("pattern=lateral-sequence-walk")
    assert obj.spec == "pattern=lateral-sequence walk"
    value, terms, _ = obj(s)
    assert value == 0.0 and terms["pattern"] == 0.0
    # the diagonal-sequence walk differs from it by half a cycle in LH and RH
    d = ob.Objective("pattern=diagonal-sequence walk")(s)[1]["pattern"]
    assert d == pytest.approx(2.0 * (0.0 + 0.5 + 0.5) / 3.0)
    # circular: 0.98 is 0.02 from 0.0
    s["legs"]["RH"]["phase_offset"] = (GAIT_TEMPLATES["lateral-sequence walk"][2] - 0.02) % 1.0
    assert obj(s)[1]["pattern"] == pytest.approx(2.0 * 0.02 / 3.0)
    s["legs"]["LH"]["phase_offset"] = None
    assert obj(s)[1]["pattern"] == 1.0
    # plus fidelity
    s = good_summary()
    s["legs"]["LF"]["duty_factor"] -= 0.2
    v, terms, _ = obj(s)
    assert v == pytest.approx(terms["duty"]) and v > 0


def test_over_start_sets_the_mean_plus_how_far_the_patterns_differ():
    obj = ob.Objective("fidelity")
    a, b = good_summary(), good_summary()
    b["legs"]["LF"]["duty_factor"] -= 0.2                 # a worse walk, the same pattern
    value, terms, missing = obj.over_starts([a, b])
    assert terms["same_pattern"] == 0.0 and missing == []
    assert value == pytest.approx((obj(a)[0] + obj(b)[0]) / 2) and value > 0
    # one offset 0.2 cycle away (circularly: 0.75 -> 0.95 and 0.25 -> 0.05 alike)
    c = good_summary()
    c["legs"]["LH"]["phase_offset"] = (c["legs"]["LH"]["phase_offset"] + 0.2) % 1.0
    d = good_summary()
    d["legs"]["RH"]["phase_offset"] = (d["legs"]["RH"]["phase_offset"] - 0.2) % 1.0
    for other in (c, d):
        v, t, _ = obj.over_starts([a, other])
        assert t["same_pattern"] == pytest.approx((0.2 - 0.05) / 0.45)
        assert v == pytest.approx(t["same_pattern"])
    # within the tolerance it is the same pattern
    e = good_summary()
    e["legs"]["RF"]["phase_offset"] += 0.04
    assert obj.over_starts([a, e])[1]["same_pattern"] == 0.0
    # a fall: its worst value in the mean, and no pattern to compare
    fell = dict(good_summary(), fell=True)
    v, t, _ = obj.over_starts([a, fell])
    assert t["same_pattern"] == 1.0 and v == pytest.approx(ob.FALL_VALUE / 2 + 1.0)
    assert obj.over_starts([a])[1]["same_pattern"] == 0.0


@pytest.mark.parametrize("spec", ["pattern=gallop", "speed", "", "pattern="])
def test_unknown_objectives_are_clear_errors(spec):
    with pytest.raises(ob.ObjectiveError, match="unknown") as e:
        ob.Objective(spec)
    assert "fidelity" in str(e.value) or "lateral-sequence-walk" in str(e.value)


# ---------------------------------------------------------------------------- search space
def test_param_specs():
    from optuna.distributions import CategoricalDistribution, FloatDistribution, IntDistribution

    base = Scenario.load(None, [])
    name, d = parse_param("beta=0.6:0.9", base)
    assert name == "beta" and d == FloatDistribution(0.6, 0.9)
    assert parse_param("plant.filter_tau=0.002:0.05:log", base)[1] == FloatDistribution(0.002, 0.05, log=True)
    assert parse_param("plant.substeps=1:4", base)[1] == IntDistribution(1, 4)     # an integer value
    assert parse_param("Kp[1]=10:30", base)[1] == FloatDistribution(10.0, 30.0)    # a float value
    assert parse_param("plant.substeps=1,2,4", base)[1] == CategoricalDistribution([1, 2, 4])
    assert parse_param("coordination.enabled=true,false", base)[1] == CategoricalDistribution([True, False])


@pytest.mark.parametrize("spec, word", [
    ("beta", "NAME=SPEC"), ("beta=", "NAME=SPEC"), ("nosuch=1:2", "unknown scenario value"),
    ("beta=0.9:0.6", "must be <"), ("beta=0.6:0.6", "must be <"), ("beta=0:1:log", "lo > 0"),
    ("beta=0.6:0.9:lin", "lo:hi:log"), ("beta=a:b", "numbers"), ("beta=0.7", "--set beta"),
    ("beta=0.7,0.7", "repeated"), ("beta=nan:1", "finite"), ("beta=0.6:0.7:log:x", "lo:hi:log"),
])
def test_bad_param_specs_are_clear_errors(spec, word):
    base = Scenario.load(None, [])
    with pytest.raises(TuneError, match="--param") as e:
        parse_param(spec, base)
    assert word in str(e.value)


def test_values_the_scenario_rejects_are_caught_before_a_walk():
    p = make_problem(["beta=0.6:0.9"], "fidelity", None, SHORT)
    with pytest.raises(ScenarioError, match="beta"):
        p.scenario({"beta": 1.5})
    assert p.scenario({"beta": 0.7}).controller.beta == 0.7


# ---------------------------------------------------------------------------- a real study
@pytest.fixture(scope="module")
def client():
    """The tuner's own cluster (cosim.studies.cluster.connect) of 2 worker processes, for the module."""
    c, cluster = connect(None, 2)
    yield c
    c.close()
    cluster.close()


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_a_small_study_runs_resumes_and_its_best_scenario_reproduces(client, fmu_path, tmp_path):
    import optuna
    from optuna.trial import TrialState

    out = tmp_path / "study"
    problem = make_problem(SPACE, "fidelity", None, SHORT)
    rep = run_tune(problem, out, 2, seed=3, client=client, fmu_path=fmu_path, progress=False)
    assert (rep.trials, rep.ran, rep.errors, rep.workers) == (2, 2, 0, 2)
    for f in ("study.db", "trials.csv", "best.toml", "history.png", "importance.png"):
        assert (out / f).is_file(), f
    study = optuna.load_study(study_name="cosim-tune", storage=f"sqlite:///{out / 'study.db'}")
    first = [(t.number, t.params, t.value) for t in study.trials]
    assert [t.state for t in study.trials] == [TrialState.COMPLETE] * 2
    for t in study.trials:                       # the objective and its parts, from the trial's own walk
        s = json.loads((out / "trials" / str(t.number) / "summary.json").read_text())
        value, terms, missing = problem.objective(s)
        assert t.value == pytest.approx(value) and 0.0 <= t.value <= ob.FALL_VALUE
        assert {k: t.user_attrs[f"shortfall_{k}"] for k in terms} == pytest.approx(terms)
        assert t.user_attrs["missing"] == missing
        assert s["parameters"]["plant.filter_tau"] == t.params["plant.filter_tau"]
    rows = read_csv(out / "trials.csv")
    assert [int(r["trial"]) for r in rows] == [0, 1]
    assert float(rows[0]["plant.filter_tau"]) == first[0][1]["plant.filter_tau"]

    # the sampler is seeded: the same seed asks the same values, another seed others
    twin = open_study(tmp_path / "twin", problem, seed=3)
    assert [twin.ask(problem.space).params for _ in first] == [p for _, p, _ in first]
    other = open_study(tmp_path / "other", problem, seed=4)
    assert other.ask(problem.space).params != first[0][1]

    # best.toml is a scenario file giving the best trial's walk
    best = min(study.trials, key=lambda t: t.value)
    sc = Scenario.load(out / "best.toml", [])
    assert sc.plant.filter_tau == best.params["plant.filter_tau"]
    assert sc.controller.Kp[0] == best.params["Kp[1]"]
    walk = run_walk(sc, fmu_path=fmu_path).summary
    stored = json.loads((out / "trials" / str(best.number) / "summary.json").read_text())
    assert walk["distance_m"] == stored["distance_m"] and walk["legs"] == stored["legs"]

    # a trial left running by a killed run: failed on resume, its values run again first
    killed = study.ask(problem.space)
    rep2 = run_tune(problem, out, 3, seed=3, client=client, fmu_path=fmu_path, progress=False)
    assert (rep2.trials, rep2.ran, rep2.errors) == (3, 1, 0)
    study = optuna.load_study(study_name="cosim-tune", storage=f"sqlite:///{out / 'study.db'}")
    trials = study.trials
    assert len(trials) == 4
    assert [(t.number, t.params, t.value) for t in trials[:2]] == first      # earlier trials kept
    assert trials[killed.number].state == TrialState.FAIL
    assert trials[killed.number].user_attrs["status"] == "interrupted"
    assert trials[3].state == TrialState.COMPLETE and trials[3].params == killed.params
    assert len(read_csv(out / "trials.csv")) == 4
    # the study already holds 3: nothing runs
    rep3 = run_tune(problem, out, 3, seed=3, client=client, fmu_path=fmu_path, progress=False)
    assert (rep3.trials, rep3.ran) == (3, 0)

    # another space, objective or base scenario is not this study
    for other in (make_problem(SPACE[:1], "fidelity", None, SHORT),
                  make_problem(SPACE, "pattern=trot", None, SHORT),
                  make_problem(SPACE, "fidelity", None, SHORT + ["beta=0.7"])):
        with pytest.raises(TuneError, match="another"):
            run_tune(other, out, 4, client=client, fmu_path=fmu_path, progress=False)


def test_rejected_values_are_errored_trials_and_the_study_goes_on(client, fmu_path, tmp_path):
    # beta = 0.2 is outside the core's range (beta > 1/4): the scenario rejects it, no walk runs
    problem = make_problem(["beta=0.2:0.8"], "fidelity", None, SHORT)
    with pytest.raises(ScenarioError, match="beta"):
        problem.scenario({"beta": 0.2})
    out = tmp_path / "s"
    open_study(out, problem).enqueue_trial({"beta": 0.2})     # the first trial asked
    rep = run_tune(problem, out, 2, seed=0, client=client, fmu_path=fmu_path, progress=False)
    assert (rep.trials, rep.errors, rep.ran) == (2, 1, 1)
    rows = read_csv(out / "trials.csv")
    assert rows[0]["state"] == "FAIL" and float(rows[0]["beta"]) == 0.2
    assert rows[0]["status"].startswith("error:") and "beta" in rows[0]["status"]
    assert rows[1]["state"] == "COMPLETE" and float(rows[1]["beta"]) != 0.2
    assert not (out / "trials" / "0").exists()


def test_a_study_over_start_sets_walks_each_trial_from_each_set(client, fmu_path, tmp_path):
    from cosim.scenario.sections import START_SETS

    out = tmp_path / "starts"
    problem = make_problem(SPACE[:1], "fidelity", None, SHORT, starts=2)
    assert problem.definition()["starts"] == 2
    assert problem.definition()["start_order"] == list(TUNE_START_ORDER)
    # the all-in-phase set, which a symmetric robot never leaves, is walked last
    assert problem.start_sets == [START_SETS[0], START_SETS[2]]
    rep = run_tune(problem, out, 1, seed=0, client=client, fmu_path=fmu_path, progress=False)
    assert (rep.trials, rep.ran, rep.errors) == (1, 1, 0)
    sums = [json.loads((out / "trials" / "0" / sub / "summary.json").read_text()) for sub in ("", "start-1")]
    for k, sm in enumerate(sums):                # each walk from its own start set, the same tuned value
        assert {leg: sm["parameters"][f"start.{leg}"] for leg in LEGS} == problem.start_sets[k]
        assert sm["parameters"]["plant.filter_tau"] == sums[0]["parameters"]["plant.filter_tau"]
    row = read_csv(out / "trials.csv")[0]
    value, terms, _ = problem.objective.over_starts(sums)
    assert float(row["value"]) == pytest.approx(value)
    assert float(row["shortfall_same_pattern"]) == pytest.approx(terms["same_pattern"])
    assert [float(x) for x in row["start_values"].split()] == pytest.approx(
        [problem.objective(sm)[0] for sm in sums], rel=1e-3)
    # a one-start study of the same space is another study
    with pytest.raises(TuneError, match="another"):
        run_tune(make_problem(SPACE[:1], "fidelity", None, SHORT), out, 2, client=client,
                 fmu_path=fmu_path, progress=False)


# ---------------------------------------------------------------------------- the command
@pytest.mark.parametrize("args, word", [
    ([], "--study"),
    (["--param", "beta=0.6:0.9", "--trials", "0"], "--trials"),
    (["--param", "beta=0.6:0.9", "--trials", "x"], "--trials"),
    (["--param", "beta=0.6:0.9", "--workers", "0"], "--workers"),
    (["--param", "nosuch=1:2"], "nosuch"),
    (["--param", "beta=0.9:0.6"], "--param"),
    (["--param", "beta=0.6:0.9", "--param", "beta=0.6:0.8"], "twice"),
    (["--param", "beta=0.6:0.9", "--objective", "pattern=gallop"], "gallop"),
    (["--param", "beta=0.6:0.9", "--set", "nosuch=1"], "nosuch"),
    (["--param", "beta=0.6:0.9", "--duration", "-1"], "sim.duration"),
    (["--param", "beta=0.6:0.9", "--scenario", "/nonexistent.toml"], "nonexistent"),
    (["--param", "beta=0.6:0.9", "--starts", "6"], "--starts"),
    (["--param", "beta=0.6:0.9", "--starts", "0"], "--starts"),
    (["--param", "beta=0.6:0.9", "--starts", "2", "--set", "start.LF=0.5"], "start."),
    (["--param", "start.LF=0.1:0.9", "--starts", "3"], "start."),
])
def test_cli_bad_arguments_exit_3_and_run_nothing(tmp_path, capsys, args, word):
    study = [] if args == [] else ["--study", str(tmp_path / "s")]
    assert main(["tune", *study, *args]) == 3
    err = capsys.readouterr().err
    assert err.startswith("error:") and word in err
    assert not (tmp_path / "s" / "study.db").exists()


def test_cli_resume_with_another_space_exits_3(tmp_path, capsys):
    out = tmp_path / "s"
    open_study(out, make_problem(["beta=0.6:0.9"], "fidelity", None, []))
    assert main(["tune", "--study", str(out), "--param", "beta=0.6:0.8", "--trials", "1"]) == 3
    err = capsys.readouterr().err
    assert "another space" in err and "--study DIR" in err


def test_the_first_run_writes_study_toml_and_study_dir_alone_reruns_it(tmp_path):
    from cosim.cli import build_parser

    out = tmp_path / "s"
    first = build_parser().parse_args(["tune", "--study", str(out), "--param", "beta=0.6:0.9", "--param",
                                       "Kp[1]=10:20:log", "--set", "sim.warmup=0.5", "--trials", "3",
                                       "--duration", "1.5", "--objective", "pattern=trot", "--starts", "3"])
    out.mkdir()
    (out / SPEC_FILE).write_text(spec_text(first))
    again = build_parser().parse_args(["tune", "--study", str(out)])
    assert apply_spec(again)
    assert again.param == ["beta=0.6:0.9", "Kp[1]=10:20:log"] and again.set == ["sim.warmup=0.5"]
    assert (again.trials, again.seed, again.duration, again.objective) == ("3", "0", "1.5", "pattern=trot")
    assert again.starts == "3" and again.start_order == TUNE_START_ORDER
    # a study.toml written before start_order existed resumes in the order it was made with
    legacy = tmp_path / "legacy"
    legacy.mkdir()
    (legacy / SPEC_FILE).write_text('param = ["beta=0.6:0.9"]\nstarts = 2\n')
    old = build_parser().parse_args(["tune", "--study", str(legacy)])
    apply_spec(old)
    assert old.start_order == LEGACY_START_ORDER
    problem = make_problem(old.param, "fidelity", None, [], starts=2, start_order=old.start_order)
    assert "start_order" not in problem.definition()        # the definition such a study stored
    with pytest.raises(TuneError, match="start_order"):
        make_problem(old.param, "fidelity", None, [], starts=2, start_order=(0, 1, 1, 3, 4))
    grow = build_parser().parse_args(["tune", "--study", str(out), "--trials", "5"])
    apply_spec(grow)
    assert grow.trials == "5" and grow.param == again.param
    (out / SPEC_FILE).write_text("param = [1\n")
    with pytest.raises(TuneError, match="study.toml"):
        apply_spec(build_parser().parse_args(["tune", "--study", str(out)]))

"""Every committed study input loads with today's code: each scenario TOML under studies/
(scenario.toml, best.toml) through cosim.scenario.model.Scenario.load with the robot's segment
lengths, each study.toml through the tuner's reader into the problem its study.db was made
with; and each trials.csv is what its study.db holds (studies/regenerate.py rewrites it).
A schema change that breaks a committed study breaks a test here."""

import importlib.util
import json
import shutil
import tomllib
from pathlib import Path

import pytest

from cosim.cli import build_parser
from cosim.scenario.model import Scenario
from cosim.scenario.sections import TUNE_START_ORDER
from cosim.studies.tune.cli import SPEC_FILE, apply_spec
from cosim.studies.tune.problem import TuneError, make_problem
from cosim.studies.tune.store import write_trials_csv
from cosim.studies.tune.study import open_study

ROOT = Path(__file__).resolve().parents[1]
STUDIES = ROOT / "studies"
TOMLS = sorted(STUDIES.rglob("*.toml"))
SCENARIOS = [p for p in TOMLS if p.name != SPEC_FILE]
SPECS = [p for p in TOMLS if p.name == SPEC_FILE]
# the scenarios other parts of the project (the named scenarios, the docs) take their values from
REFERENCED = ("ds-sensor/scenario.toml", "trot-sensor/scenario.toml", "coordination-ls-gait/best.toml")


def rel(p):
    return p.relative_to(ROOT).as_posix()


def regenerate_module():
    spec = importlib.util.spec_from_file_location("studies_regenerate", STUDIES / "regenerate.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_studies_are_found():
    assert len(SCENARIOS) >= 18 and len(SPECS) >= 15, (len(SCENARIOS), len(SPECS))
    for name in REFERENCED:
        assert STUDIES.joinpath(name) in SCENARIOS, name


@pytest.mark.parametrize("path", SCENARIOS, ids=rel)
def test_every_scenario_toml_loads(path):
    sc = Scenario.load(path, [])
    assert sc.sim.duration > 0 and sc.comm_step > 0


def problem_of(spec, monkeypatch):
    """The tuner's problem from spec (study.toml) as `cosim tune --study DIR` builds it (paths
    in a study.toml are relative to the checkout)."""
    monkeypatch.chdir(ROOT)
    args = build_parser().parse_args(["tune", "--study", str(spec.parent)])
    assert apply_spec(args)
    overrides = list(args.set or [])
    if args.duration is not None:
        overrides.append(f"sim.duration={float(args.duration)!r}")
    order = tuple(int(k) for k in (getattr(args, "start_order", None) or TUNE_START_ORDER))
    starts = int(args.starts) if args.starts is not None else 1
    return make_problem(args.param, args.objective or "fidelity", args.scenario, overrides, starts=starts,
                        start_order=order)


# These study.toml files name `scenario = "seed-values"` (the named scenario of the former
# defaults, on which they were made), while their study.db stored the base as "no scenario
# file" (scenario_sha256 None, the defaults of the time): `cosim tune --study DIR` refuses to
# resume them ("made with another base") rather than walk the current defaults.
RENAMED_BASE = 'scenario = "seed-values"'
OLD_BASE = [s for s in SPECS if RENAMED_BASE in s.read_text()]


def _base_file(spec):
    name = tomllib.loads(spec.read_text()).get("scenario")
    return ROOT / name if name and name.endswith(".toml") else None


# These studies' base scenario files were given `[inhibition] enabled = false` after the
# studies were made (the swing inhibition, on by default since, was not in their walks): their
# study.db stored the file's earlier text, so a resume is refused ("made with another base")
# rather than walk the base with something it did not have.
MARKED_BASE = [s for s in SPECS if s not in OLD_BASE and _base_file(s) is not None
               and "[inhibition]" in _base_file(s).read_text()]


def _check_trials_csv(spec, tmp_path):
    """The definition its study.db stored; its trials.csv is what the db holds, byte for byte."""
    study, tmp = regenerate_module().load_study(spec.parent)
    try:
        write_trials_csv(study, tmp_path / "trials.csv")
        definition = study.user_attrs["definition"]
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    assert (tmp_path / "trials.csv").read_bytes() == (spec.parent / "trials.csv").read_bytes(), \
        f"{rel(spec.parent)}/trials.csv is not what its study.db holds: python studies/regenerate.py {rel(spec.parent)}"
    return definition


def _without_base(definition):
    return {k: v for k, v in definition.items() if k != "base"}


@pytest.mark.parametrize("spec", SPECS, ids=rel)
def test_every_study_toml_gives_the_problem_of_its_study(spec, monkeypatch, tmp_path):
    """Its study.toml gives the problem its study.db stored.  A study whose base changed since
    it was made differs only by the base: OLD_BASE stored the no-file defaults of its time,
    MARKED_BASE its base file's earlier text; a resume of either is refused instead of
    walking a base the study did not have."""
    problem = problem_of(spec, monkeypatch)
    stored = _check_trials_csv(spec, tmp_path)
    now = json.loads(json.dumps(problem.definition()))
    if spec not in OLD_BASE + MARKED_BASE:
        assert stored == now
        return
    if spec in OLD_BASE:
        assert stored["base"]["scenario_sha256"] is None and now["base"]["scenario_sha256"] is not None
    else:
        assert stored["base"]["scenario_sha256"] not in (None, now["base"]["scenario_sha256"])
    assert _without_base(stored) == _without_base(now)
    assert stored["base"]["overrides"] == now["base"]["overrides"]
    with pytest.raises(TuneError, match="another base"):
        _resume(spec, problem, tmp_path)


def test_the_marked_bases_are_the_studies_made_before_the_swing_inhibition():
    assert sorted(rel(s) for s in MARKED_BASE) == sorted(
        f"studies/{d}/study.toml" for d in ("ds-sensor-fore", "seed-ratio-basin", "seed-ratio-couplets-fast",
                                            "trot-heavy-contact", "trot-heavy-gains", "trot-heavy-sensor",
                                            "trot-heavy-stroke", "trot-low-beta", "trot-sensor-stroke"))


def _resume(spec, problem, tmp_path):
    copy = tmp_path / "copy"
    copy.mkdir()
    for name in ("study.db", SPEC_FILE):        # what a resume reads (not the old walks' summaries)
        shutil.copyfile(spec.parent / name, copy / name)
    open_study(copy, problem)


def test_regenerate_writes_the_tables_and_plots(tmp_path):
    spec = STUDIES / "ds-sensor-fore" / SPEC_FILE
    written = regenerate_module().regenerate(spec.parent, out=tmp_path, log=lambda *a: None)
    names = {p.name for p in written}
    assert {"trials.csv", "history.png"} <= names
    assert (tmp_path / "trials.csv").read_bytes() == (spec.parent / "trials.csv").read_bytes()

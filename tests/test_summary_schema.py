"""summary.json's schema (cosim/analysis/summary.schema.json, issue 26): a real walk's summary follows
it, a renamed, removed or retyped field does not (and the error names it), the optional
fields of long walks, SSP runs and issue 22's verdict are typed, and tests/conftest.py's
check of the summaries the tests write can fail."""

import copy
import json

import pytest

from cosim.analysis import schema as summary_schema
from cosim.analysis.schema import SummarySchemaError, problems, validate


@pytest.fixture(scope="module")
def summary():
    """A 1.5 s walk's summary (the cores in-process), as summary.json holds it."""
    from cosim.masters.native import run_walk
    from cosim.output.results import write_summary
    from cosim.scenario.model import Scenario

    sc = Scenario.load(None, ["sim.duration=1.5", "sim.warmup=0.2"])
    res = run_walk(sc, backend="direct")
    return res.summary, write_summary


def as_written(s, tmp_path):
    _, write = s
    tmp_path.mkdir(parents=True, exist_ok=True)
    write(tmp_path / "summary.json", s[0])
    return json.loads((tmp_path / "summary.json").read_text())


def test_a_walks_summary_follows_the_schema(summary, tmp_path):
    s = as_written(summary, tmp_path)
    assert problems(s) == []
    assert s["schema_version"] == summary_schema.VERSION == 1
    assert summary_schema.SCHEMA_PATH.is_file() and summary_schema.SCHEMA_PATH.parent.name == "analysis"
    # every field summarize writes is required
    assert set(summary_schema.SCHEMA["required"]) == set(s)
    assert set(summary_schema.SCHEMA["$defs"]["leg"]["required"]) == set(s["legs"]["LF"])


@pytest.mark.parametrize("edit, names", [
    (lambda s: s.update(distance=s.pop("distance_m")), ["distance_m", "distance"]),         # renamed
    (lambda s: s.pop("gait"), ["'gait' is a required property"]),
    (lambda s: s["legs"]["LF"].update(touchdowns=2.5), ["legs/LF/touchdowns"]),               # retyped
    (lambda s: s["legs"]["RF"].pop("phase_coherence"), ["legs/RF"]),
    (lambda s: s["legs"]["LH"]["liftoff_trigger"].update(load=1.5), ["legs/LH/liftoff_trigger/load"]),
    (lambda s: s.update(gait="gallop"), ["gait"]),
    (lambda s: s.update(schema_version=0), ["schema_version"]),
    (lambda s: s.update(fell="no"), ["fell"]),
    (lambda s: s["support_shares"].update({"5": 0.1}), ["support_shares"]),
    (lambda s: s.update(footfall_order=["LF", "LF"]), ["footfall_order"]),
    (lambda s: s["parameters"].update(beta=[0.7]), ["parameters/beta"]),
])
def test_a_reshaped_field_fails_and_is_named(summary, tmp_path, edit, names):
    s = as_written(summary, tmp_path)
    edit(s)
    found = problems(s)
    assert found
    for n in names:
        assert any(n in f for f in found), (n, found)
    with pytest.raises(SummarySchemaError, match="does not follow summary.schema.json .version 1.: "):
        validate(s)


def test_the_optional_fields_are_typed(summary, tmp_path):
    s = as_written(summary, tmp_path)
    s.update(offsets_first_window={"LF": 0.0, "RF": 0.5, "LH": 0.75, "RH": None},
             offsets_last_window={"LF": 0.0, "RF": 0.5, "LH": 0.75, "RH": 0.25},
             drift_window_s=60.0, offset_drift=None, master="libcosim", coupling="jacobi", time_grid="float",
             locked=True, liftoffs_by_unloading=0.9, verdict="locked lateral-sequence walk")
    for leg in s["legs"]:
        s["legs"][leg].update(stroke_fraction=0.8, statics={"pattern": "lateral-sequence walk",
                                                           "stance_fraction": 0.5, "min_load_gate_open_N": None})
    assert problems(s) == []
    s["liftoffs_by_unloading"] = None
    s["legs"]["LF"]["statics"]["min_load_gate_open_N"] = 3.2
    assert problems(s) == []
    for edit, name in ((lambda t: t.update(locked="yes"), "locked"),
                       (lambda t: t.update(liftoffs_by_unloading=1.2), "liftoffs_by_unloading"),
                       (lambda t: t.update(verdict=None), "verdict"),
                       (lambda t: t["legs"]["RH"].update(stroke_fraction="1"), "legs/RH/stroke_fraction"),
                       (lambda t: t["legs"]["RH"]["statics"].update(stance_fraction=-0.1), "legs/RH/statics"),
                       (lambda t: t["legs"]["RH"]["statics"].pop("pattern"), "legs/RH/statics"),
                       (lambda t: t["offsets_last_window"].pop("LF"), "offsets_last_window"),
                       (lambda t: t.update(offset_drift=0.7), "offset_drift")):
        bad = copy.deepcopy(s)
        edit(bad)
        assert any(name in f for f in problems(bad)), name


def test_the_tests_check_of_written_summaries_can_fail(summary, tmp_path):
    from conftest import _check_summaries

    s = as_written(summary, tmp_path / "ok")
    bad = tmp_path / "run" / "points" / "p1"
    bad.mkdir(parents=True)
    s.pop("status")
    (bad / "summary.json").write_text(json.dumps(s))
    with pytest.raises(SummarySchemaError, match=r"p1/summary.json does not follow .*'status' is a required"):
        _check_summaries(tmp_path)

"""benchmarks/mutation.py cannot pass by accident (issue 26): without mutmut it exits non-zero
with a clear message; its counts, per module, come from mutmut's results as recorded from a
real run (tests/data/mutmut_results_analysis.txt); a pattern that selects no mutant, or a
run in which no mutant ran, is a problem that fails the run."""

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TOOL = ROOT / "benchmarks" / "mutation.py"
RECORDED = ROOT / "tests" / "data" / "mutmut_results_analysis.txt"
# what that run printed (mutmut's own summary, not counted here): killed 819, survived 83,
# no tests 97 of cosim.analysis.gait' 999 mutants
RUN = {"killed": 819, "survived": 83, "no_tests": 97}


def tool():
    spec = importlib.util.spec_from_file_location("benchmarks_mutation", TOOL)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def recorded():
    text = "\n".join(line for line in RECORDED.read_text().splitlines() if not line.startswith("#"))
    return tool().parse_results(text)


def test_without_mutmut_it_fails_and_says_why(tmp_path):
    out = tmp_path / "m.json"
    # mutmut made unimportable (sys.modules[name] = None is how Python blocks an import), in
    # an environment with or without it
    code = ("import runpy, sys; sys.modules['mutmut'] = None; "
            f"sys.argv = [{str(TOOL)!r}, '--json', {str(out)!r}]; runpy.run_path({str(TOOL)!r}, run_name='__main__')")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert "mutmut is not installed" in proc.stderr and "pip install -e '.[mutation]'" in proc.stderr
    assert not out.exists() and "score" not in proc.stdout


def test_counts_per_module_of_a_recorded_run():
    m = tool()
    status = recorded()
    assert len(status) == 999 + 95
    sel = m.selected(status, ["cosim.analysis.gait.*"])
    assert len(sel) == 999 and all(n.startswith("cosim.analysis.gait.") for n in sel)
    c = m.count(sel, ["cosim.analysis.gait.*"], {})
    assert (c["killed"], c["survived"], c["equivalent"], len(c["no_tests"])) == (RUN["killed"], RUN["survived"], 0,
                                                                                  RUN["no_tests"])
    assert c["score"] == pytest.approx(819 / (819 + 83))
    assert c["modules"] == {"cosim.analysis.gait": {"killed": 819, "survived": 83, "equivalent": 0, "timeout": 0,
                                               "no_tests": 97, "other": 0, "score": pytest.approx(819 / 902)}}
    assert c["problems"] == [] and c["other"] == {}
    assert len(c["survivors"]) == 83 and c["survivors"] == sorted(c["survivors"])
    assert "cosim.analysis.gait.x_classify_transitions__mutmut_1" in c["no_tests"]

    # two survivors listed as equivalent: out of the score, counted apart; an entry for a
    # killed mutant is stale
    eq = {n: {"reason": "r"} for n in c["survivors"][:2]}
    eq["cosim.analysis.gait.x_classify__mutmut_1"] = {"reason": "r"}
    assert sel["cosim.analysis.gait.x_classify__mutmut_1"] == "killed"
    c2 = m.count(sel, ["cosim.analysis.gait.*"], eq)
    assert (c2["killed"], c2["survived"], c2["equivalent"]) == (819, 81, 2)
    assert c2["score"] == pytest.approx(819 / 900) and c2["modules"]["cosim.analysis.gait"]["equivalent"] == 2
    assert c2["stale_equivalents"] == ["cosim.analysis.gait.x_classify__mutmut_1"]
    assert set(c2["equivalents"]) == set(c["survivors"][:2])


def test_two_modules_a_timeout_and_the_other_statuses():
    m = tool()
    status = dict(recorded())
    status["cosim.plant.sensor.x_a__mutmut_1"] = "timeout"
    status["cosim.plant.sensor.x_a__mutmut_2"] = "suspicious"
    status["cosim.plant.sensor.x_a__mutmut_3"] = "survived"
    patterns = ["cosim.analysis.gait.*", "cosim.plant.sensor.*"]
    c = m.count(m.selected(status, patterns), patterns, {})
    s = c["modules"]["cosim.plant.sensor"]
    assert (s["killed"], s["timeout"], s["survived"], s["other"]) == (1, 1, 1, 95 + 1)
    assert s["score"] == 0.5 and c["killed"] == 820 and c["survived"] == 84
    assert c["other"]["cosim.plant.sensor.x_a__mutmut_2"] == "suspicious"


def test_a_pattern_without_mutants_and_a_run_without_a_mutant_run_are_problems():
    m = tool()
    status = recorded()
    pats = ["cosim.analysis.gait.*", "cosim.analysys.*"]
    c = m.count(m.selected(status, pats), pats, {})
    assert len(c["problems"]) == 1 and "'cosim.analysys.*' selected no mutant" in c["problems"][0]
    # the sensor's mutants were generated but none ran in that run
    sensor = m.selected(status, ["cosim.plant.sensor.*"])
    assert set(sensor.values()) == {"not checked"}
    c = m.count(sensor, ["cosim.plant.sensor.*"], {})
    assert c["score"] is None and c["problems"] == ["no mutant ran (95 selected, none killed or survived)"]
    assert m.count({}, ["cosim.plant.sensor.*"], {})["problems"] == [
        "pattern 'cosim.plant.sensor.*' selected no mutant: no such module or function in [tool.mutmut] source_paths, "
        "or it has no mutants", "no mutant ran (0 selected, none killed or survived)"]


def test_every_default_pattern_names_a_source_path_and_the_excluded_ones_are_excluded():
    import tomllib

    m = tool()
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["mutmut"]
    mods = {p[:-3].replace("/", ".") if p.endswith(".py") else p.rstrip("/").replace("/", ".")
            for p in cfg["source_paths"]}
    for p in m.PATTERNS:
        assert any(p.startswith(mod + ".") for mod in mods), p
    for t in cfg["pytest_add_cli_args_test_selection"]:
        assert (ROOT / t).is_file(), t
    status = {"fmu_src.Coordination.coordination_fmu.x_feedthrough__mutmut_1": "survived",
              "fmu_src.Coordination.coordination_fmu.xǁCoordinationǁbegin_get__mutmut_1": "killed"}
    assert m.selected(status, m.PATTERNS) == {
        "fmu_src.Coordination.coordination_fmu.xǁCoordinationǁbegin_get__mutmut_1": "killed"}
    assert m.module_of("lc_core.controller.xǁLegControllerǁget_action__mutmut_17") == "lc_core.controller"


def test_the_listed_equivalents_have_a_reason_and_their_mutation():
    eq = tool().load_equivalents()
    assert len(eq) > 100
    for name, e in eq.items():
        assert e["reason"].strip() and isinstance(e.get("mutated"), str) and "__mutmut_" in name, name
    json.dumps(eq)

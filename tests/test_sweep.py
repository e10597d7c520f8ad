"""Parameter sweeps on Dask (cosim/studies/sweep/): a LocalCluster against in-process walks,
failures, resuming, the CLI."""

import csv
import hashlib
import json
import subprocess
import sys
from pathlib import Path

import pytest

from cosim.cli import main
from cosim.masters.native import run_walk
from cosim.output.results import write_summary
from cosim.robot import load_robot
from cosim.scenario.model import Scenario
from cosim.studies import cluster
from cosim.studies.sweep.grid import SETTLE_STEP, SweepError, parse_grid, plan
from cosim.studies.sweep.plots import pair_offsets
from cosim.studies.sweep.run import run_sweep
from lc_core.interface import LEGS

ROOT = Path(__file__).resolve().parents[1]
L = load_robot().l
SHORT = ["sim.duration=1.5", "sim.warmup=0.5"]
# what depends on the machine's speed, not on the walk
TIMING_KEYS = ("wall_time_s", "realtime_factor")


@pytest.fixture(scope="module")
def client():
    """One LocalCluster of 2 single-threaded worker processes for the module."""
    from dask.distributed import Client, LocalCluster

    local = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                         silence_logs=40)
    c = Client(local)
    yield c
    c.close()
    local.close()


def rows(out):
    with open(Path(out) / "sweep.csv", newline="") as f:
        return list(csv.DictReader(f))


def untimed(summary):
    return {k: v for k, v in summary.items() if k not in TIMING_KEYS}


# ---------------------------------------------------------------------------- grid and ids
def test_grid_specs_lists_and_inclusive_ranges():
    assert parse_grid("dy_AEP=0,0.005,0.01") == ("dy_AEP", [0, 0.005, 0.01])
    name, vals = parse_grid("dy_AEP=0:0.015:7")
    assert name == "dy_AEP" and len(vals) == 7
    assert vals[0] == 0.0 and vals[-1] == 0.015 and vals[1] == 0.0025
    assert parse_grid("Kp[2] = 0.2, 20") == ("Kp[2]", [0.2, 20])
    assert parse_grid("sim.settle=0.5:0.5:1") == ("sim.settle", [0.5])


@pytest.mark.parametrize("spec, word", [
    ("dy_AEP", "NAME=SPEC"), ("dy_AEP=", "no values"), ("=1,2", "NAME"), ("dy_AEP=0:0.01", "start:stop:count"),
    ("dy_AEP=0:0.01:x", "count"), ("dy_AEP=0:0.01:0", ">= 1"), ("dy_AEP=a,b", "not a number"),
    ("dy_AEP=0,,1", "not a number"), ("dy_AEP=1,1", "repeated"), ("dy_AEP=nan", "finite"),
])
def test_bad_grid_specs_are_clear_errors(spec, word):
    with pytest.raises(SweepError, match="--grid") as e:
        parse_grid(spec)
    assert word in str(e.value)


def test_point_ids_are_stable_and_repeats_perturb_only_the_settling():
    grid = [("dy_AEP", [0.0, 0.01]), ("beta", [0.75])]
    a = plan(grid, None, SHORT, 2)
    b = plan(list(reversed(grid)), None, SHORT, 2)
    assert len(a) == 4 and len({p.id for p in a}) == 4
    assert {p.id for p in a} == {p.id for p in b}          # order of the --grid flags does not matter
    # the same resolved scenario written differently is the same point
    c = plan([("dy_AEP", [0, 0.01])], None, ["sim.duration=1.5", "sim.warmup=0.5", "beta=0.75"], 2)
    assert {p.id for p in a} == {p.id for p in c}
    # another duration is another point
    d = plan(grid, None, ["sim.duration=2", "sim.warmup=0.5"], 2)
    assert not {p.id for p in a} & {p.id for p in d}
    r0, r1 = a[0], a[1]
    assert (r0.repeat, r1.repeat) == (0, 1) and r0.values == r1.values
    f0, f1 = r0.scenario.flat(), r1.scenario.flat()
    assert f1["sim.settle"] == pytest.approx(f0["sim.settle"] + SETTLE_STEP)
    assert {k for k in f0 if f0[k] != f1[k]} == {"sim.settle"}
    assert r0.scenario == Scenario.load(None, SHORT + ["dy_AEP=0.0", "beta=0.75"])


def test_scenario_file_content_is_part_of_the_id(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text("[sim]\nsettle = 0.5\n")
    a = plan([("dy_AEP", [0.0])], f, SHORT, 1)[0].id
    f.write_text("[sim]\nsettle = 0.4\n")
    assert plan([("dy_AEP", [0.0])], f, SHORT, 1)[0].id != a


def test_unknown_grid_name_and_bad_base_scenario_are_rejected():
    with pytest.raises(SweepError, match="unknown"):
        plan([("foo", [1])], None, SHORT, 1)
    with pytest.raises(SweepError, match="twice"):
        plan([("beta", [0.7]), ("beta", [0.8])], None, SHORT, 1)
    with pytest.raises(Exception, match="beta"):
        plan([("dy_AEP", [0.0])], None, SHORT + ["beta=2"], 1)


def test_zip_varies_its_names_in_lockstep_as_one_dimension_after_the_grid():
    grid = [("dy_AEP", [0.0, 0.01])]
    zipped = [("start.LF", [0.75, 0.1, 0.3]), parse_grid("start.RF=0.25,0.6,0.25", "--zip")]
    pts = plan(grid, None, SHORT, 1, zipped)
    assert [p.values for p in pts[:3]] == [{"dy_AEP": 0.0, "start.LF": lf, "start.RF": rf}
                                           for lf, rf in ((0.75, 0.25), (0.1, 0.6), (0.3, 0.25))]
    assert len(pts) == 6 and len({p.id for p in pts}) == 6
    f = pts[4].scenario.flat()
    assert (f["dy_AEP"], f["start.LF"], f["start.RF"]) == (0.01, 0.1, 0.6)
    with pytest.raises(SweepError, match="repeated"):
        parse_grid("start.RF=0.25,0.25")           # a --grid value twice is a mistake
    only = plan([], None, SHORT, 1, zipped)
    assert [p.values["start.LF"] for p in only] == [0.75, 0.1, 0.3]
    with pytest.raises(SweepError, match="same number"):
        plan(grid, None, SHORT, 1, [("start.LF", [0.1, 0.2]), ("start.RF", [0.3])])
    with pytest.raises(SweepError, match="twice"):
        plan(grid, None, SHORT, 1, [("dy_AEP", [0.1])])


def test_start_sets_are_lockstep_columns_of_the_scenarios_start_sets():
    from cosim.scenario.sections import START_SETS
    from cosim.studies.sweep.cli import start_set_columns

    cols = start_set_columns(3, ["dy_AEP"])
    pts = plan([], None, SHORT, 1, cols)
    assert [{leg: p.scenario.flat()[f"start.{leg}"] for leg in LEGS} for p in pts] == list(START_SETS[:3])
    with pytest.raises(SweepError, match="between 1 and 5"):
        start_set_columns(6, [])
    with pytest.raises(SweepError, match="start.LF"):
        start_set_columns(2, ["start.LF"])


def test_pair_offsets_are_circular_differences():
    row = {"LF_phase_offset": "0.0", "RF_phase_offset": "0.5", "LH_phase_offset": "0.75", "RH_phase_offset": "0.25"}
    assert pair_offsets(row) == {"LF-LH": 0.75, "RF-RH": 0.75, "LF-RF": 0.5, "LH-RH": 0.5}
    row["LH_phase_offset"] = ""
    assert pair_offsets(row)["LF-LH"] is None and pair_offsets(row)["LH-RH"] is None


def test_worker_extracts_the_fmu_once_per_process(fmu_path):
    data = Path(fmu_path).read_bytes()
    sha = hashlib.sha256(data).hexdigest()
    n = len(cluster.EXTRACTIONS)
    a = cluster.worker_fmu(sha, data)
    b = cluster.worker_fmu(sha, data)
    assert a == b and Path(a[1], "modelDescription.xml").is_file()
    assert len(cluster.EXTRACTIONS) - n <= 1 and cluster.EXTRACTIONS.count(sha) == 1
    bad = cluster.run_point("x", Scenario.load(None, SHORT).to_tables(), "0" * 64, data)
    assert bad["summary"] is None and bad["status"].startswith("error: RuntimeError")


# ---------------------------------------------------------------------------- on the cluster
def test_cluster_sweep_equals_in_process_walks(client, fmu_path, tmp_path):
    grid = [("dy_AEP", [0.0, 0.01])]
    rep = run_sweep(grid, tmp_path, overrides=SHORT, repeats=2, client=client, fmu_path=fmu_path,
                    progress=False, log=lambda *a: None)
    assert (rep.points, rep.ran, rep.skipped, rep.errors) == (4, 4, 0, 0)
    # each worker process extracted the FMU once, whatever it ran
    assert 1 <= len(rep.extractions) <= 2 and set(rep.extractions.values()) == {1}
    by_id = {r["point_id"]: r for r in rows(tmp_path)}
    assert len(by_id) == 4
    for p in plan(grid, None, SHORT, 2):
        ref = run_walk(p.scenario, fmu_path=fmu_path).summary
        write_summary(tmp_path / "ref.json", ref)
        got = json.loads((tmp_path / "points" / p.id / "summary.json").read_text())
        assert untimed(got) == untimed(json.loads((tmp_path / "ref.json").read_text())), p.values
        row = by_id[p.id]
        assert float(row["dy_AEP"]) == p.values["dy_AEP"] and int(row["repeat"]) == p.repeat
        for k in ("distance_m", "mean_speed_mps", "lateral_drift_m", "heading_change_deg"):
            assert float(row[k]) == ref[k], k
        assert row["status"] == ref["status"] and row["fell"] == str(ref["fell"]) and row["gait"] == ref["gait"]
        assert row["footfall_order"] == "-".join(ref["footfall_order"])
        for leg in LEGS:
            for k in ("duty_factor", "stride_length_m", "phase_offset"):
                v = ref["legs"][leg][k]
                assert (row[f"{leg}_{k}"] == "") if v is None else (float(row[f"{leg}_{k}"]) == v), (leg, k)
    for name in ("figures.png", "phase_offsets.png", "sweep.json"):
        assert (tmp_path / name).stat().st_size > 0, name
    # the extraction is reused by later sweeps on the same workers
    rep2 = run_sweep([("dy_AEP", [0.005])], tmp_path / "again", overrides=SHORT, client=client,
                     fmu_path=fmu_path, progress=False, plots=False, log=lambda *a: None)
    assert rep2.ran == 1 and set(rep2.extractions.values()) == {1}


def test_falls_and_invalid_values_are_recorded_and_the_sweep_completes(client, fmu_path, tmp_path):
    grid = [("Kp[2]", [0.2, 6.0]), ("beta", [0.75, 1.5])]
    # (the seed's uncoupled legs: with the swing inhibition the soft-kneed walk does not fall)
    rep = run_sweep(grid, tmp_path, overrides=[*SHORT, "inhibition.enabled=false"], client=client,
                    fmu_path=fmu_path, progress=False, log=lambda *a: None)
    assert (rep.points, rep.ran, rep.errors, rep.fell) == (4, 2, 2, 1)
    got = {(float(r["Kp[2]"]), float(r["beta"])): r for r in rows(tmp_path)}
    assert len(got) == 4
    assert got[(0.2, 0.75)]["fell"] == "True" and got[(0.2, 0.75)]["status"].startswith("fell at t")
    assert got[(6.0, 0.75)]["fell"] == "False" and got[(6.0, 0.75)]["status"] == "ok"
    for kp in (0.2, 6.0):
        r = got[(kp, 1.5)]
        assert r["status"].startswith("error: invalid controller parameter") and "beta" in r["status"]
        assert not (tmp_path / "points" / r["point_id"] / "summary.json").exists()
        assert json.loads((tmp_path / "points" / r["point_id"] / "point.json").read_text())["status"] == r["status"]
    assert (tmp_path / "heatmaps.png").stat().st_size > 0 and (tmp_path / "phase_offsets.png").stat().st_size > 0


def test_a_rerun_skips_the_points_already_done(client, fmu_path, tmp_path):
    kw = dict(overrides=SHORT, client=client, fmu_path=fmu_path, progress=False, plots=False, log=lambda *a: None)
    first = run_sweep([("dy_AEP", [0.0, 0.005])], tmp_path, **kw)
    assert (first.ran, first.skipped) == (2, 0)
    before = {r["point_id"]: r for r in rows(tmp_path)}
    second = run_sweep([("dy_AEP", [0.0, 0.005, 0.01])], tmp_path, **kw)
    assert (second.points, second.ran, second.skipped) == (3, 1, 2)
    after = {r["point_id"]: r for r in rows(tmp_path)}
    assert len(after) == 3 and all(after[k] == v for k, v in before.items())
    # an interrupted sweep: the last row lost -> only that point runs again
    path = tmp_path / "sweep.csv"
    lines = path.read_text().splitlines(keepends=True)
    path.write_text("".join(lines[:-1]))
    third = run_sweep([("dy_AEP", [0.0, 0.005, 0.01])], tmp_path, **kw)
    assert (third.ran, third.skipped) == (1, 2)
    # a crash in the middle of writing a row: the cut row's point runs again
    lines = path.read_text().splitlines(keepends=True)
    path.write_text("".join(lines[:-1]) + lines[-1][:len(lines[-1]) // 2])
    third = run_sweep([("dy_AEP", [0.0, 0.005, 0.01])], tmp_path, **kw)
    assert (third.ran, third.skipped) == (1, 2) and len(rows(tmp_path)) == 3
    assert {r["point_id"]: r["distance_m"] for r in rows(tmp_path)} == {k: v["distance_m"] for k, v in after.items()}
    # nothing left to do: no walk, no cluster needed
    fourth = run_sweep([("dy_AEP", [0.0, 0.005, 0.01])], tmp_path, **{**kw, "client": None})
    assert (fourth.ran, fourth.skipped) == (0, 3)


# ---------------------------------------------------------------------------- the command
def test_cli_sweep_writes_its_files(tmp_path):
    out = tmp_path / "sw"
    r = subprocess.run([sys.executable, "-m", "cosim", "sweep", "--grid", "dy_AEP=0,0.01", "--duration", "1",
                        "--set", "sim.warmup=0.5", "--workers", "2", "--out", str(out), "--quiet"],
                       cwd=ROOT, capture_output=True, text=True, timeout=240)
    assert r.returncode == 0, r.stderr
    assert "2 ran, 0 skipped" in r.stdout
    assert len(rows(out)) == 2 and len(list(out.glob("points/*/summary.json"))) == 2
    for name in ("figures.png", "phase_offsets.png", "sweep.json"):
        assert (out / name).is_file(), name
    info = json.loads((out / "sweep.json").read_text())
    assert info["workers"] == 2 and info["ran"] == 2 and info["first_result_s"] > 0


@pytest.mark.parametrize("args, word", [
    (["--grid", "dy_AEP=0:0.01"], "start:stop:count"),
    (["--grid", "nope=1,2"], "unknown"),
    ([], "--grid"),
    (["--zip", "start.LF=0.1,0.2", "--zip", "start.RF=0.3"], "same number"),
    (["--grid", "dy_AEP=0", "--set", "beta=3"], "beta"),
    (["--grid", "dy_AEP=0", "--workers", "0"], "--workers"),
    (["--start-sets", "0"], "--start-sets"),
    (["--start-sets", "2", "--zip", "start.RH=0.1,0.2"], "start.RH"),
    (["--start-sets", "2", "--zip", "dy_AEP=0,0.01,0.02"], "same number"),
])
def test_cli_bad_arguments_exit_3_and_run_nothing(tmp_path, capsys, args, word):
    out = tmp_path / "sw"
    assert main(["sweep", *args, "--out", str(out), "--quiet"]) == 3
    err = capsys.readouterr().err
    assert err.startswith("error:") and word in err
    assert not out.exists()


def test_unreachable_scheduler_is_an_argument_error(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(cluster, "CONNECT_TIMEOUT", "1s")
    out = tmp_path / "sw"
    args = ["sweep", "--grid", "dy_AEP=0", "--duration", "1", "--scheduler", "tcp://127.0.0.1:1", "--out", str(out)]
    assert main([*args, "--quiet"]) == 3
    assert "cannot connect" in capsys.readouterr().err
    assert not out.exists()

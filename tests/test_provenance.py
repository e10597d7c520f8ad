"""The provenance every summary.json and study.toml carries: the checkout's commit (from git
itself), the package's and the dependencies' installed versions."""

import json
import subprocess
import tomllib
from importlib.metadata import version
from pathlib import Path

from cosim import provenance
from cosim.cli import build_parser
from cosim.output.results import write_summary
from cosim.studies.tune.cli import SPEC_FILE, apply_spec, spec_text

ROOT = Path(__file__).resolve().parents[1]


def test_the_record_names_the_commit_and_the_versions():
    rec = provenance.record()
    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True, text=True)
    if head.returncode == 0:        # a git checkout (CI's is one)
        assert rec["commit"] == head.stdout.strip()
        assert isinstance(rec["dirty"], bool) and rec["describe"]
    assert rec["package"] == version("quadruped-lc-cosim")
    for name in ("pybullet", "fmpy", "optuna", "numpy"):
        assert rec["versions"][name] == version(name)


def test_summary_json_carries_the_provenance(tmp_path):
    write_summary(tmp_path / "partial.json", {"status": "ok"})
    saved = json.loads((tmp_path / "partial.json").read_text())
    assert saved["status"] == "ok" and saved["provenance"] == json.loads(json.dumps(provenance.record()))
    # a summary read back and written again keeps the provenance it had
    old = {"status": "ok", "provenance": {"commit": "0" * 40}}
    write_summary(tmp_path / "again.json", old)
    assert json.loads((tmp_path / "again.json").read_text())["provenance"] == old["provenance"]


def test_study_toml_carries_the_provenance_and_still_reads(tmp_path):
    args = build_parser().parse_args(["tune", "--study", str(tmp_path), "--param", "beta=0.7:0.9", "--trials", "3"])
    (tmp_path / SPEC_FILE).write_text(spec_text(args))
    spec = tomllib.loads((tmp_path / SPEC_FILE).read_text())
    rec = provenance.record()
    assert spec["provenance"]["package"] == rec["package"]
    assert spec["provenance"]["versions"] == {k: v for k, v in rec["versions"].items() if v is not None}
    assert spec["provenance"].get("commit") == rec["commit"]
    again = build_parser().parse_args(["tune", "--study", str(tmp_path)])
    assert apply_spec(again) and again.param == ["beta=0.7:0.9"] and again.trials == "3"

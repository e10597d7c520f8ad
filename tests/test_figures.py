"""The published figures stay true: the tables of the README and of docs/ that cite measured
numbers are the ones benchmarks/figures.py renders from docs/figures.json, and a figure
whose sources changed since the commit it measured (or whose commit is not an ancestor of
HEAD) is shown as stale, naming the command that measures it again; the checker itself
finds a changed number and a stale figure left unmarked."""

import importlib
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT / "benchmarks") not in sys.path:
    sys.path.insert(0, str(ROOT / "benchmarks"))
figures = importlib.import_module("figures")
DATA = json.loads(figures.FIGURES.read_text()) if figures.FIGURES.exists() else {"figures": {}}
REMEASURE = "then `python benchmarks/figures.py --render`"


def test_the_figures_file_exists_and_holds_figures():
    assert figures.FIGURES.exists(), f"{figures.FIGURES} is missing: python benchmarks/figures.py"
    assert DATA["figures"], f"{figures.FIGURES} holds no figure"


IN_GIT = subprocess.run(["git", "rev-parse", "--is-inside-work-tree"], cwd=ROOT, capture_output=True).returncode == 0
COMMITS_HERE = IN_GIT and figures.in_clone(DATA["figures"])


@pytest.mark.skipif(not COMMITS_HERE, reason="the figures' commits are not in this clone (a shallow clone: "
                                             "git fetch --unshallow), so their staleness cannot be told")
@pytest.mark.parametrize("name", figures.BLOCKS)
def test_the_docs_tables_are_the_figures_files(name):
    doc, _ = figures.BLOCKS[name]
    body = figures.blocks_in((ROOT / doc).read_text(encoding="utf-8")).get(name)
    assert body is not None, f"{doc} has no block <!--figures:{name}--> ... <!--/figures-->"
    want = figures.rendered(name, DATA["figures"])
    differ = [f"  {doc}: {a}\n  file: {b}" for a, b in zip(body.splitlines(), want.splitlines()) if a != b]
    assert body == want, (f"{doc}'s block {name} is not what docs/figures.json gives "
                          f"(python benchmarks/figures.py --render):\n" + "\n".join(differ[:5]))


@pytest.mark.parametrize("doc", figures.PICTURES)
def test_the_docs_pictures_are_the_studies(doc):
    src = figures.PICTURES[doc]
    assert (ROOT / doc).read_bytes() == (ROOT / src).read_bytes(), (
        f"{doc} is not {src}, the picture the study drew with its figures: python benchmarks/figures.py --render")



@pytest.mark.skipif(not IN_GIT, reason="not a git checkout: the tracked files are unknown")
@pytest.mark.parametrize("part", figures.PARTS)
def test_every_declared_source_exists(part):
    """A dependency that matches no tracked file would make its figures never stale."""
    for path in figures.PARTS[part].depends_on:
        assert figures.git("ls-files", "--", path), f"part {part}: depends on {path}, which matches no tracked file"


def test_every_figure_records_its_measurement():
    for fid, f in DATA["figures"].items():
        assert f["part"] == fid.split(".")[0] and f["part"] in figures.PARTS, fid
        assert f["command"] and len(f["commit"]) == 40 and f["depends_on"], fid
        assert "machine" in f and "dirty_sources" in f, fid


# ------------------------------------------------------------------ the checker, on a made-up tree
def sh(root, *args):
    return subprocess.run(["git", "-c", "user.name=t", "-c", "user.email=t@t", *args], cwd=root, check=True,
                          capture_output=True, text=True).stdout.strip()


WALK = {"pattern": "diagonal-sequence walk", "phase_coherence_min": 0.999, "liftoffs_by_unloading": 1.0,
        "mean_speed_mps": 0.115, "nominal_speed_mps": 0.108, "heading_change_deg": -0.1, "duration_s": 60.0,
        "duty_fore": 0.63, "duty_hind": 0.8, "stroke_fore": 0.655, "stroke_hind": 0.8, "statics_fore": 0.68}


@pytest.fixture
def tree(tmp_path):
    """A git repository with a source and a README whose headline block is rendered from a
    made-up figures file measured at its first commit."""
    sh(tmp_path, "init", "-q", "-b", "main")
    (tmp_path / "cosim").mkdir()
    (tmp_path / "cosim" / "walk.py").write_text("speed = 1\n")
    (tmp_path / "other.txt").write_text("a\n")
    sh(tmp_path, "add", ".")
    sh(tmp_path, "commit", "-q", "-m", "one")
    first = sh(tmp_path, "rev-parse", "HEAD")
    prov = {"part": "walk", "command": figures.PARTS["walk"].command, "commit": first, "dirty_sources": [],
            "machine": {}, "depends_on": ["cosim/"]}
    data = {"figures": {f"walk.{k}": {"value": v, **prov} for k, v in WALK.items()}}
    readme = "# x\n\n<!--figures:headline-->\n<!--/figures-->\n"
    (tmp_path / "README.md").write_text(readme)
    body = figures.rendered("headline", data["figures"], tmp_path)
    (tmp_path / "README.md").write_text(readme.replace("-->\n<!--/figures", "-->\n" + body + "<!--/figures"))
    sh(tmp_path, "add", ".")
    sh(tmp_path, "commit", "-q", "-m", "two")
    return tmp_path, data


def readme_problems(data, root):
    return [p for p in figures.check(data, root) if p.startswith("README.md: block")]


def test_the_checker_passes_a_true_file(tree):
    root, data = tree
    assert readme_problems(data, root) == []
    (root / "other.txt").write_text("b\n")          # a change outside the figures' sources
    sh(root, "commit", "-qam", "three")
    assert readme_problems(data, root) == []


def test_the_checker_finds_a_changed_number(tree):
    root, data = tree
    data["figures"]["walk.mean_speed_mps"]["value"] = 0.121
    problems = readme_problems(data, root)
    assert len(problems) == 1 and "block headline differs" in problems[0], problems
    assert "0.115 m/s" in problems[0] and "0.121 m/s" in problems[0], problems[0]


def test_a_stale_figure_left_unmarked_is_found_and_rendering_marks_it(tree):
    root, data = tree
    (root / "cosim" / "walk.py").write_text("speed = 2\n")
    sh(root, "commit", "-qam", "the walk changed")
    problems = readme_problems(data, root)
    assert len(problems) == 1 and "block headline differs" in problems[0], problems
    body = figures.rendered("headline", data["figures"], root)
    assert f"*Stale (sources changed since measured): {len(WALK)} figures;" in body, body
    assert "`python benchmarks/figures.py --only PART` for walk.*" in body, body
    text, mark = (root / "README.md").read_text(), "<!--figures:headline-->\n"
    start, end = text.index(mark) + len(mark), text.index("<!--/figures-->")
    (root / "README.md").write_text(text[:start] + body + text[end:])
    assert readme_problems(data, root) == []


def test_the_checker_finds_an_uncommitted_change_and_a_foreign_commit(tree):
    root, data = tree
    (root / "cosim" / "new.py").write_text("x = 1\n")            # untracked, under the sources
    assert any("cosim/new.py" in w for w in figures.stale(data["figures"]["walk.pattern"], root))
    (root / "cosim" / "new.py").unlink()
    sh(root, "checkout", "-q", "--orphan", "elsewhere")
    sh(root, "commit", "-qm", "unrelated")
    foreign = sh(root, "rev-parse", "HEAD")
    sh(root, "checkout", "-q", "main")
    f = dict(data["figures"]["walk.pattern"], commit=foreign)
    assert figures.stale(f, root) == [f"its commit {foreign[:12]} is not an ancestor of HEAD"]


def test_a_missing_figure_renders_as_not_measured():
    rows = dict((what, fig) for what, fig, _ in figures.headline({}))
    assert rows["mutation score"].startswith("unmeasured (`benchmarks/figures.py --only mutation`)")


def made_up(part, values):
    prov = {"part": part, "command": figures.PARTS[part].command, "commit": "0" * 40, "dirty_sources": [],
            "machine": {"cpus": 2, "cpu": "Some CPU", "python": "3.11.7"}, "depends_on": ["cosim/"]}
    return {f"{part}.{k}": {"value": v, **prov} for k, v in values.items()}


def test_the_speed_and_mutation_tables_render_from_their_files():
    """The benchmark's and the mutation run's JSON, read as figures.py reads them, give the
    tables of docs/benchmarks.md (with the benchmark's own targets)."""
    from run import TARGETS
    run = {k: 2.0 for k in figures.SPEED_KEYS}
    run.update(mode="full", fmu_over_direct=1.47, realtime_factor_fmu=12.5,
               variants={"fmu": {"us_per_step": 127.0, "cpu_over_wall": 0.98}, "direct": {"us_per_step": 86.0}},
               scaling={"longest_over_shortest": 1.05, "longest_over_shortest_cpu": 0.99},
               targets={"fmu_over_direct": {"met": False}, "realtime_factor_fmu": {"met": True}},
               walk={"duration_s": 20.0, "reps": 5}, machine={"loadavg_start": [0.5, 0, 0], "loadavg_end": [0.9, 0, 0]})
    speed = "\n".join(figures.render_speed(made_up("speed", figures.speed_figures(run))))
    op, bound = TARGETS["fmu_over_direct"]
    assert f"| fmu / direct | 1.47 | {'≤' if op == '<=' else '≥'} {bound:g}, not met |" in speed
    assert "| fmu walk, µs per step | 127 |" in speed and "(wall; CPU) | 1.05; 0.99 |" in speed
    with pytest.raises(figures.FiguresError, match="full run"):
        figures.speed_figures(dict(run, mode="quick"))

    from mutation import PATTERNS
    modules = {"lc_core.controller": {"killed": 900, "survived": 0, "equivalent": 10},
               "lc_core.coordination": {"killed": 200, "survived": 1, "equivalent": 4},
               "fmu_src.fmu_base": {"killed": 600, "survived": 0, "equivalent": 67}}
    mut = {"patterns": PATTERNS, "killed": 1700, "survived": 1, "equivalent": 81, "score": 1700 / 1701,
           "modules": modules, "wall_time_total_s": 416.0, "stale_equivalents": [], "no_tests": ["a"] * 85}
    text = "\n".join(figures.render_mutation(made_up("mutation", figures.mutation_figures(mut))))
    assert "killed **1,700**, survived **1**, equivalent 81" in text and "score **0.999**" in text
    assert "trajectory) | 900, 200 | 10, 4 | 1 |" in text and "| `fmu_src.fmu_base` | 600 | 67 | 0 |" in text
    with pytest.raises(figures.FiguresError, match="some patterns only"):
        figures.mutation_figures(dict(mut, patterns=["lc_core.*"]))

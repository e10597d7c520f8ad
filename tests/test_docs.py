"""The documentation holds together: the README stays short (under 1,000 words), every
relative link in the README, the CHANGELOG, docs/ and the studies' READMEs resolves (file
and, for a Markdown target, its #anchor), every docs/ path the code cites exists, and what
a user reads as reference (README, docs/, the studies' READMEs) carries no issue numbers
and no dated headings: the history is the CHANGELOG's."""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
README_MAX_LINES = 300
README_MAX_WORDS = 1000
CHANGELOG = ROOT / "CHANGELOG.md"
REFERENCE_FILES = [README, *sorted((ROOT / "docs").rglob("*.md")), *sorted((ROOT / "studies").rglob("README.md"))]
DOC_FILES = [*REFERENCE_FILES, CHANGELOG]
CODE_PLACES = ["cosim", "fmu_src", "build_fmu.py", "benchmarks", "tests"]
CODE_SUFFIXES = {".py", ".c", ".h", ".toml", ".txt"}

LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
FENCE = re.compile(r"^\s*(```|~~~)")
HEADING = re.compile(r"^\s{0,3}(#{1,6})\s+(.*?)\s*#*\s*$")
# a docs/ path in code: docs/ then path characters, ending in a file name or a folder
CODE_DOC_PATH = re.compile(r"(?<![\w/.])docs/[\w./-]*[\w/]")
# a section cited right after a docs path, as in the path followed by ("Section") or by , "Section"
CITED_SECTION = re.compile(r"(?<![\w/.])(docs/[\w./-]+\.md)[ ,(]{1,3}\"([^\"]+)\"")
# this project's issues (another project's are cited as owner/repo#N)
ISSUE_NUMBER = re.compile(r"\bissues? (?:no\.? ?)?#?\d+|\bitem \d+ of issue", re.I)
DATE = re.compile(r"\b\d{4}-\d{2}-\d{2}\b")


def prose_lines(path):
    """The lines of a Markdown file outside fenced code blocks."""
    out, fenced = [], False
    for line in path.read_text(encoding="utf-8").splitlines():
        if FENCE.match(line):
            fenced = not fenced
            continue
        if not fenced:
            out.append(line)
    return out


def slug(heading):
    """GitHub's anchor for a heading: lower case, markup and punctuation dropped, spaces
    to hyphens."""
    text = re.sub(r"<[^>]+>", "", heading)
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", text)      # a link keeps its text
    text = text.replace("`", "").lower()
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def headings(path):
    return [m.group(2) for line in prose_lines(path) if (m := HEADING.match(line))]


def anchors(path):
    seen, out = {}, set()
    for h in headings(path):
        s = slug(h)
        n = seen.get(s, 0)
        out.add(s if n == 0 else f"{s}-{n}")
        seen[s] = n + 1
    return out


def relative_links(path):
    links = []
    for line in prose_lines(path):
        line = re.sub(r"`[^`]*`", "", line)          # inline code is not a link
        for target in LINK.findall(line):
            if re.match(r"^[a-z][a-z0-9+.-]*:", target, re.I):   # http:, https:, mailto:, ...
                continue
            links.append(target)
    return links


def test_readme_is_short():
    n = len(README.read_text(encoding="utf-8").splitlines())
    assert n <= README_MAX_LINES, f"README.md has {n} lines, more than {README_MAX_LINES}: move material to docs/"


def test_readme_is_under_a_thousand_words():
    n = len(README.read_text(encoding="utf-8").split())
    assert n < README_MAX_WORDS, f"README.md has {n} words, {README_MAX_WORDS} or more: move material to docs/"


def prose_without_links(path):
    """The prose lines of path with link targets dropped (an anchor may spell a CHANGELOG date)."""
    return [(k, re.sub(r"\]\([^)]*\)", "]", line)) for k, line in enumerate(prose_lines(path), 1)]


@pytest.mark.parametrize("doc", REFERENCE_FILES, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_reference_docs_carry_no_issue_numbers_and_no_dated_headings(doc):
    problems = []
    for k, line in prose_without_links(doc):
        if ISSUE_NUMBER.search(line):
            problems.append(f"prose line {k}: issue number: {line.strip()[:100]}")
        m = HEADING.match(line)
        if m and DATE.search(m.group(2)):
            problems.append(f"prose line {k}: dated heading: {line.strip()[:100]}")
    assert not problems, f"{doc.relative_to(ROOT)} (history goes to CHANGELOG.md):\n" + "\n".join(problems)


def test_the_history_checks_can_fail():
    assert ISSUE_NUMBER.search("every target of issue 16 met") and ISSUE_NUMBER.search("(issues 10 and 16)")
    assert not ISSUE_NUMBER.search("OpenModelica/OMSimulator#1318")
    assert HEADING.match("## Results (2026-12-15, later)") and DATE.search("Results (2026-12-15, later)")


def test_slug_follows_github():
    assert slug("The FMU's interface") == "the-fmus-interface"
    assert slug("Tuner studies: `cosim tune`") == "tuner-studies-cosim-tune"
    assert slug("QuadrupedPlant.fmu") == "quadrupedplantfmu"
    assert slug("Results (60 s, 2026-12-13)") == "results-60-s-2026-12-13"


def test_doc_files_found():
    names = {p.relative_to(ROOT).as_posix() for p in DOC_FILES}
    assert "README.md" in names and len(names) > 1, names


@pytest.mark.parametrize("doc", DOC_FILES, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_every_relative_link_resolves(doc):
    problems = []
    for target in relative_links(doc):
        file_part, _, anchor = target.partition("#")
        dest = (doc.parent / file_part).resolve() if file_part else doc
        if not dest.exists():
            problems.append(f"{target}: {dest.relative_to(ROOT) if dest.is_relative_to(ROOT) else dest} does not exist")
            continue
        if anchor and dest.suffix == ".md" and anchor not in anchors(dest):
            problems.append(f"{target}: no heading with anchor #{anchor} in {dest.relative_to(ROOT)}")
    assert not problems, f"{doc.relative_to(ROOT)}:\n" + "\n".join(problems)


def code_files():
    for place in CODE_PLACES:
        p = ROOT / place
        files = [p] if p.is_file() else sorted(f for f in p.rglob("*") if f.is_file())
        for f in files:
            if f.suffix in CODE_SUFFIXES and "__pycache__" not in f.parts:
                yield f


def test_every_docs_path_cited_in_code_exists():
    cited, missing = 0, []
    for f in code_files():
        text = f.read_text(encoding="utf-8", errors="replace")
        for m in CODE_DOC_PATH.finditer(text):
            cited += 1
            path = m.group(0).rstrip(".")
            if not (ROOT / path).exists():
                line = text.count("\n", 0, m.start()) + 1
                missing.append(f"{f.relative_to(ROOT)}:{line}: {path}")
    assert cited > 0, "no docs/ path found in the code: the pattern is broken"
    assert not missing, "docs paths cited in the code that do not exist:\n" + "\n".join(missing)


def test_every_section_cited_in_code_exists():
    missing = []
    for f in code_files():
        text = f.read_text(encoding="utf-8", errors="replace")
        for m in CITED_SECTION.finditer(text):
            doc, section = ROOT / m.group(1), m.group(2)
            if doc.exists() and slug(section) not in anchors(doc):
                missing.append(f"{f.relative_to(ROOT)}: {m.group(1)} has no section \"{section}\"")
    assert not missing, "\n".join(missing)

"""The architecture holds: docs/architecture.md names the layers of the import contract
(pyproject.toml's [tool.importlinter]) in its order, every subpackage of cosim is in both,
the contract is kept (lint-imports), and the top of cosim stays small."""

import re
import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "architecture.md"
MAX_TOP_MODULES = 12


def _contract_layers():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]
    layers = next(c for c in config["contracts"] if c["type"] == "layers")["layers"]
    return [sorted(x.strip() for x in layer.split("|")) for layer in layers]


def _doc_layers():
    rows = re.findall(r"^\| (\d+) \| (.+) \|$", DOC.read_text(), re.M)
    return [sorted(re.findall(r"`([\w.]+)`", cells)) for _, cells in rows]


def _subpackages():
    return sorted("cosim." + p.parent.name for p in (ROOT / "cosim").glob("*/__init__.py"))


def test_the_page_names_the_contracts_layers_in_order():
    assert _doc_layers() == _contract_layers()


def test_every_subpackage_is_in_the_contract_and_on_the_page():
    layered = {name for layer in _contract_layers() for name in layer}
    text = DOC.read_text()
    for sub in _subpackages():
        assert sub in layered, f"{sub} is in no layer of the import contract (pyproject.toml)"
        assert f"| `{sub}` |" in text, f"{sub} has no row in docs/architecture.md's table of subpackages"


def test_the_import_contract_is_kept():
    lint = Path(sys.executable).with_name("lint-imports")
    proc = subprocess.run([str(lint)], cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-2000:]


def test_the_top_of_cosim_holds_few_modules():
    top = sorted(p.name for p in (ROOT / "cosim").glob("*.py"))
    assert len(top) <= MAX_TOP_MODULES, top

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


# ---------------------------------------------------------------- the import graph's budgets
MAX_CHAIN = 10              # modules in the longest chain of module-level imports inside cosim
MAX_LONG_FUNCTIONS = 3      # functions over LONG lines
LONG = 80


def _module_graph(top_level_only=False):
    """{module: the cosim modules it imports}, from the sources (the module's own statements
    with top_level_only, else those inside functions too; a parent package is not counted as
    imported), and the functions over LONG lines."""
    import ast

    files = {}
    for p in (ROOT / "cosim").rglob("*.py"):
        name = ".".join(p.relative_to(ROOT).with_suffix("").parts)
        files[name.removesuffix(".__init__")] = p

    def known(mod):
        while mod and mod not in files:
            mod = mod.rpartition(".")[0]
        return mod

    graph, long_functions = {}, []
    for name, p in files.items():
        tree = ast.parse(p.read_text())
        pkg = name if p.name == "__init__.py" else name.rpartition(".")[0]
        deps = set()
        for node in ast.walk(tree):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.end_lineno - node.lineno >= LONG:
                long_functions.append(f"{name}.{node.name}")
        for node in (tree.body if top_level_only else ast.walk(tree)):
            if isinstance(node, ast.ImportFrom):
                base = pkg.split(".")[:len(pkg.split(".")) - node.level + 1] if node.level else []
                mod = ".".join(base + [node.module or ""]).strip(".") if node.level else (node.module or "")
                if mod.startswith("cosim"):
                    deps |= {known(f"{mod}.{a.name}") for a in node.names}
            elif isinstance(node, ast.Import):
                deps |= {known(a.name) for a in node.names if a.name.startswith("cosim")}
        graph[name] = {d for d in deps if d and d not in (name, "cosim")}
    return graph, long_functions


def _longest_chain(graph):
    import functools

    @functools.lru_cache(maxsize=None)
    def longest(v, seen=frozenset()):
        nxt = [longest(w, seen | {v}) for w in graph.get(v, ()) if w not in seen and w != v]
        return (v, *max(nxt, key=len, default=()))

    return max((longest(v) for v in graph), key=len)


def test_the_module_level_imports_inside_cosim_make_short_chains():
    chain = _longest_chain(_module_graph(top_level_only=True)[0])
    assert len(chain) <= MAX_CHAIN, " -> ".join(chain)


def test_no_module_of_cosim_reaches_itself_through_its_imports():
    graph, _ = _module_graph()
    for v, deps in graph.items():          # no module reaches itself
        stack, seen = list(deps), set()
        while stack:
            w = stack.pop()
            assert w != v, f"{v} imports itself through {sorted(seen)}"
            if w not in seen:
                seen.add(w)
                stack.extend(graph.get(w, ()))


def test_few_functions_are_long():
    _, long_functions = _module_graph()
    assert len(long_functions) <= MAX_LONG_FUNCTIONS, long_functions

"""The named scenarios shipped with the package (cosim/scenario/shipped/NAME.toml).

    cosim scenarios                                  # lists them
    cosim walk --scenario lateral-sequence-walk      # a name resolves like a path

Each file is a scenario (only the values that differ from the defaults) with an [about]
table, which the walk ignores: description (one line), pattern (the gait it walks, as
cosim.analysis.gait names it: a GAIT_TEMPLATES key or "irregular"), locked (whether every leg
keeps a steady phase offset) and source (the study it comes from).  tests/test_scenarios.py
walks each one 20 s and holds it to its pattern.
"""

import tomllib
from dataclasses import dataclass
from pathlib import Path

SCENARIO_DIR = Path(__file__).resolve().parent / "shipped"
DEFAULT_NAME = "diagonal-sequence-walk"      # the defaults themselves (an empty scenario)
ABOUT_KEYS = {"description": str, "pattern": str, "locked": bool, "source": str}


@dataclass(frozen=True)
class NamedScenario:
    name: str
    path: Path
    description: str
    pattern: str
    locked: bool
    source: str


def names():
    """The shipped scenarios' names, the default first."""
    found = sorted(p.stem for p in SCENARIO_DIR.glob("*.toml"))
    return sorted(found, key=lambda n: n != DEFAULT_NAME)


def path_of(name_or_path):
    """The file a --scenario argument names: an existing file as given, else the shipped
    scenario of that name; FileNotFoundError names both readings when neither exists."""
    path = Path(name_or_path)
    if path.is_file():
        return path
    shipped = SCENARIO_DIR / f"{name_or_path}.toml"
    if path.suffix == "" and shipped.is_file():
        return shipped
    raise FileNotFoundError(f"scenario {name_or_path}: no such file, and not a named scenario "
                            f"(known: {', '.join(names())}; `cosim scenarios` lists them)")


def about(tables, where):
    """The [about] table of a scenario's tables, checked (ValueError naming the bad key)."""
    table = tables.get("about", {})
    if not isinstance(table, dict):
        raise ValueError(f"{where}: [about] must be a table")
    for key, typ in ABOUT_KEYS.items():
        if not isinstance(table.get(key), typ):
            raise ValueError(f"{where}: about.{key} must be a {typ.__name__} (got {table.get(key)!r})")
    unknown = set(table) - set(ABOUT_KEYS)
    if unknown:
        raise ValueError(f"{where}: unknown about key(s) {', '.join(sorted(unknown))}")
    return table


def load(name):
    """The NamedScenario `name` (a shipped name)."""
    path = SCENARIO_DIR / f"{name}.toml"
    if not path.is_file():
        raise FileNotFoundError(f"no named scenario {name!r} (known: {', '.join(names())})")
    a = about(tomllib.loads(path.read_text()), path)
    return NamedScenario(name, path, **a)


def catalog():
    return [load(n) for n in names()]


def cmd_scenarios(args):
    """`cosim scenarios`: one block per shipped scenario."""
    for s in catalog():
        default = " (the default)" if s.name == DEFAULT_NAME else ""
        print(f"{s.name}{default}: {s.description}\n    pattern: {s.pattern}, "
              f"{'locked' if s.locked else 'not locked'}; from {s.source}\n    file: {s.path}")
    return 0


def add_parser(sub):
    """Register the `scenarios` subcommand on the cli's subparsers."""
    p = sub.add_parser("scenarios", help="list the named scenarios (cosim walk --scenario NAME)",
                       description="The scenarios shipped with the package: name, description, pattern, file.")
    p.set_defaults(func=cmd_scenarios)
    return p

"""The JSON Schema of a walk's summary.json (cosim/analysis/summary.schema.json).

Every figure cosim.analysis.summary.summarize writes is a required property with its type (and
range where it has one: fractions in [0, 1], counts >= 0); the fields only some walks have (a
long walk's drift windows, an SSP master's labels, the walk's verdict) are optional; no
other field is allowed, so that a renamed or reshaped field fails the tests
(tests/conftest.py validates every summary.json a test writes) rather than a study script.
The summary says which version it follows (`schema_version`, VERSION here: the schema's
own const); a change to a field's name or type raises it.
"""

import json
from pathlib import Path
from typing import Any

SCHEMA_PATH = Path(__file__).with_name("summary.schema.json")
SCHEMA = json.loads(SCHEMA_PATH.read_text())
VERSION = SCHEMA["properties"]["schema_version"]["const"]


class SummarySchemaError(ValueError):
    """A summary that does not follow the schema; the message names every field that is wrong."""


def problems(summary: Any) -> list[str]:
    """["path: what is wrong", ...] of a summary (as written to summary.json: NaN as null),
    [] when it follows the schema.  Needs jsonschema (the test extra)."""
    import jsonschema

    validator = jsonschema.Draft202012Validator(SCHEMA)
    return sorted(f"{'/'.join(map(str, e.absolute_path)) or '(top level)'}: {e.message}"
                  for e in validator.iter_errors(summary))


def validate(summary: Any, source: str = "summary") -> None:
    """Raise SummarySchemaError naming every field of `summary` that does not follow the schema."""
    found = problems(summary)
    if found:
        raise SummarySchemaError(f"{source} does not follow {SCHEMA_PATH.name} (version {VERSION}): "
                                 + "; ".join(found))

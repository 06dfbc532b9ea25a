"""The JSON Schemas of growshell's machine-readable outputs (``docs/schema/``), for the tests.

``assert_matches_schema(document_or_path, name)`` checks a ``summary.json``,
``simulation.json`` or ``compensation.json`` (a path, or the parsed document) against
``docs/schema/<name>.schema.json`` (draft 2020-12), after checking the schema itself; a
mismatch fails with each error's JSON path (``mesh/prisms: 'prisms' is a required property``).
Imported as ``from schema_check import assert_matches_schema``.
"""

from __future__ import annotations

import functools
import json
from pathlib import Path

from jsonschema import Draft202012Validator

__all__ = ["SCHEMA_DIR", "SCHEMA_NAMES", "assert_matches_schema", "load_schema", "schema_errors", "validator"]

SCHEMA_DIR = Path(__file__).resolve().parents[1] / "docs" / "schema"
SCHEMA_NAMES = ("summary", "simulation", "compensation")


def load_schema(name: str) -> dict:
    """The schema ``docs/schema/<name>.schema.json`` as a dict."""
    if name not in SCHEMA_NAMES:
        raise ValueError(f"schema name: expected one of {', '.join(map(repr, SCHEMA_NAMES))}, found {name!r}")
    return json.loads((SCHEMA_DIR / f"{name}.schema.json").read_text(encoding="utf-8"))


@functools.cache
def validator(name: str) -> Draft202012Validator:
    """A validator of the schema ``name``, checked once against the draft 2020-12 meta-schema."""
    schema = load_schema(name)
    Draft202012Validator.check_schema(schema)
    return Draft202012Validator(schema)


def schema_errors(document, name: str) -> list[str]:
    """``"path: message"`` for each way ``document`` fails the schema ``name`` (empty: it matches)."""
    errors = sorted(validator(name).iter_errors(document), key=lambda e: [str(p) for p in e.absolute_path])
    return [f"{'/'.join(map(str, e.absolute_path)) or '(top level)'}: {e.message}" for e in errors]


def assert_matches_schema(document_or_path, name: str) -> None:
    """Fail unless the document (a dict, or the path of a JSON file) matches the schema ``name``."""
    if isinstance(document_or_path, (str, Path)):
        where = str(document_or_path)
        document = json.loads(Path(document_or_path).read_text(encoding="utf-8"))
    else:
        where, document = "the document", document_or_path
    errors = schema_errors(document, name)
    assert not errors, (f"{where} does not match docs/schema/{name}.schema.json ({len(errors)} errors):\n  "
                        + "\n  ".join(errors))

"""metrics.json against docs/metrics.schema.json and recontrol's comparison.json against
docs/comparison.schema.json (imported as ``tests.support.metrics_support``)."""

from __future__ import annotations

import functools
import json
from pathlib import Path
from typing import Any, cast

# jsonschema ships no types and types-jsonschema is not pinned: checked at run time only.
import jsonschema  # type: ignore[import-untyped]

from fwds_bringup.analysis.metrics_model import Metrics
from fwds_bringup.analysis.recontrol import Comparison

SCHEMA_FILE = Path(__file__).resolve().parents[2] / "docs" / "metrics.schema.json"
COMPARISON_SCHEMA_FILE = SCHEMA_FILE.with_name("comparison.schema.json")


@functools.cache
def metrics_schema() -> dict[str, Any]:
    """docs/metrics.schema.json, parsed (once)."""
    return cast(dict[str, Any], json.loads(SCHEMA_FILE.read_text(encoding="utf-8")))


def validator() -> jsonschema.Draft202012Validator:
    """A draft 2020-12 validator of the schema (the schema itself checked first)."""
    schema = metrics_schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


def valid_metrics(path: Path) -> Metrics:
    """metrics.json at ``path``, parsed; raises ``jsonschema.ValidationError`` unless it
    matches docs/metrics.schema.json."""
    document = json.loads(path.read_text(encoding="utf-8"))
    validator().validate(document)
    return cast(Metrics, document)


def valid_document(path: Path) -> dict[str, Any]:
    """:func:`valid_metrics` as a plain dict, for tests that index it by computed keys."""
    return cast(dict[str, Any], valid_metrics(path))


def valid_comparison(path: Path) -> Comparison:
    """comparison.json at ``path``, parsed; raises ``jsonschema.ValidationError`` unless it
    matches docs/comparison.schema.json (the schema itself checked first)."""
    schema = json.loads(COMPARISON_SCHEMA_FILE.read_text(encoding="utf-8"))
    jsonschema.Draft202012Validator.check_schema(schema)
    document = json.loads(path.read_text(encoding="utf-8"))
    jsonschema.Draft202012Validator(schema).validate(document)
    return cast(Comparison, document)

"""The JSON Schema of the planner's ``proposals.json`` (:mod:`cagelearn.evaluation.proposals`).

``validate_proposals(document)`` checks a parsed file against ``proposals.schema.json`` (shipped
beside this module) and raises ``ValueError`` naming the first offending field.
"""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path
from typing import Any

SCHEMA_PATH = Path(__file__).with_name("proposals.schema.json")
"""The schema file (JSON Schema draft 2020-12)."""


@cache
def proposals_schema() -> dict[str, Any]:
    """The parsed schema (read once)."""
    return json.loads(SCHEMA_PATH.read_text())


def validate_proposals(document: Any) -> None:
    """``ValueError`` unless ``document`` (parsed JSON) is a valid planner ``proposals.json``;
    the message names the first bad field as a path like ``proposals/0/certificate/q_cl``."""
    from jsonschema import Draft202012Validator

    validator = Draft202012Validator(proposals_schema())
    errors = sorted(validator.iter_errors(document), key=lambda e: list(e.absolute_path))
    if errors:
        first = errors[0]
        where = "/".join(str(p) for p in first.absolute_path) or "(top level)"
        raise ValueError(f"not a planner proposals.json: {where}: {first.message}")

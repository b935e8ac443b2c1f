"""``metrics.json``: what an evaluation wrote, with its kind and schema version.

Schema 2: ``{"kind": "pose" | "dehazer", "schema": 2, "results": ...}``, the results being
``{sequence: {scenario: {method: metrics}}}`` (pose, ``duvio-eval``) or ``{scenario: {method: metrics}}``
(dehazer, ``duvio-eval-dehazer``). Schema 1 (before this header) was the bare results; it is still read.
"""

from __future__ import annotations

import json
from pathlib import Path

from duvio.errors import DataFormatError, write_text_atomic

SCHEMA = 2
KINDS = ("pose", "dehazer")


def write_metrics(path: Path, kind: str, results: dict) -> None:
    """Writes ``results`` atomically under the header."""
    if kind not in KINDS:
        raise ValueError(f"unknown metrics kind {kind!r}; known: {KINDS}")
    write_text_atomic(path, json.dumps({"kind": kind, "schema": SCHEMA, "results": results}, indent=2))


def load_metrics(path: Path) -> tuple[str, dict]:
    """(kind, results) of a metrics.json of either schema.

    Raises:
        DataFormatError: not JSON, not a mapping, or an unknown kind or schema.
    """
    try:
        content = json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise DataFormatError(f"{path}: not a duvio metrics.json ({err})") from None
    if not isinstance(content, dict) or not content:
        raise DataFormatError(f"{path}: not a duvio metrics.json (expected a mapping)")
    if "schema" not in content:  # schema 1: a dehazer's scenarios each hold the untouched input's row
        dehazer = all(isinstance(m, dict) and "identity" in m for m in content.values())
        return ("dehazer" if dehazer else "pose"), content
    if content.get("schema") not in range(2, SCHEMA + 1) or content.get("kind") not in KINDS or not isinstance(content.get("results"), dict):
        raise DataFormatError(f"{path}: metrics.json of schema {content.get('schema')!r}, kind {content.get('kind')!r}: "
                              f"this duvio reads schemas 1-{SCHEMA} of kinds {KINDS}")
    return content["kind"], content["results"]

"""The bench protocol: a bench script's last stdout line is one JSON object of its figures.

Bench scripts end with :func:`print_figures` (figures and same-run baselines side by side);
``bench/record.py`` reads that line back with :func:`last_line_figures` and stores it in
``docs/bench/<name>.json``. Nothing else in bench/ writes the protocol line (a test checks it).
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Mapping
from pathlib import PurePath
from typing import Any


def _plain(value: Any) -> Any:
    """numpy scalars and arrays, dataclasses and paths as JSON values (json.dumps' ``default``)."""
    if hasattr(value, "tolist"):
        return value.tolist()
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return dataclasses.asdict(value)
    if isinstance(value, PurePath):
        return str(value)
    raise TypeError(f"bench figures: {type(value).__name__} is not JSON serializable")


def figures_line(figures: Mapping[str, Any], sort_keys: bool = False) -> str:
    """The protocol line of ``figures`` (one line of JSON, no newline)."""
    return json.dumps(figures, sort_keys=sort_keys, default=_plain)


def print_figures(figures: Mapping[str, Any], sort_keys: bool = False) -> None:
    """Print ``figures`` as the protocol line (call it last: record.py reads the last line)."""
    print(figures_line(figures, sort_keys), flush=True)


def last_line_figures(stdout: str) -> dict[str, Any]:
    """The figures of a bench run's stdout (its last non-empty line).

    Raises:
        ValueError: no line, or the last line is not a JSON object.
    """
    lines = [ln for ln in stdout.strip().splitlines() if ln.strip()]
    if not lines:
        raise ValueError("no output")
    doc = json.loads(lines[-1])
    if not isinstance(doc, dict):
        raise ValueError(f"the last line is a JSON {type(doc).__name__}, not an object")
    return doc

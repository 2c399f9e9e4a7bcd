"""The Markdown table of a ``trajset choose`` record: per serve key, each candidate and the winner.

Printed by ``trajset choose`` and written into docs by ``bench/choose_eval.py``.
"""

from __future__ import annotations

from typing import Any


def record_set(record: dict[str, Any], key: str, label: str) -> str | None:
    """The set a candidate label would serve for a key (from the record)."""
    name = record.get("candidate_sets", {}).get(label, {}).get(key)
    return None if name is None else str(name)


def format_choice(record: dict[str, Any]) -> str:
    """A Markdown table of a choice: per serve key, each candidate's figures and the winner."""
    lines = [
        "| serve key | windows | tracks | candidate | minADE_K m | miss@2m % | rank sum | served |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for key, doc in record["by_key"].items():
        if not doc["windows"]:
            continue
        for label, f in doc["figures"].items():
            mark = "**served**" if doc["set"] == record_set(record, key, label) else ""
            if label == doc.get("leader") and label != doc["winner"]:
                mark = "leader, not on the evidence"
            elif mark and doc["winner"] is None:
                mark = "**served** (fixed rank)"
            lines.append(
                f"| {key} | {doc['windows']} | {doc['tracks']} | {label} | {f['min_ade']:.3f} | "
                f"{100 * f['miss_2m']:.1f} | {f['rank_sum']} | {mark} |"
            )
    return "\n".join(lines)

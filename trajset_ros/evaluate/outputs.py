"""The run's files: ``evaluate.md``, ``.csv``, ``_scenes.csv``, ``.json`` and ``.png``.

``evaluate.csv`` holds one row per group and method, ``evaluate_scenes.csv`` one row per scene
(docs/evaluate.md lists every column).

Every file is written atomically; an in-sample run (or one of unknown provenance) says so in
each of them: a banner in the Markdown, a ``provenance`` column in both CSVs, the ``provenance``
object in the JSON and the figure's title.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Final

from trajset_ros.core.atomic_io import atomic_write_bytes, write_json_atomic
from trajset_ros.evaluate.figure import write_figure
from trajset_ros.evaluate.methods import METHODS
from trajset_ros.evaluate.run import PROVENANCE_OUT, EvalResult
from trajset_ros.evaluate.scoring import NOT_AVAILABLE
from trajset_ros.evaluate.stats import (
    GROUP_DAC_MODE,
    GROUP_DRIVABLE,
    GROUP_MOVING,
    GROUP_OVERALL,
    GROUP_SCENE_TYPE,
    GROUP_SPEED,
    MISS_THRESHOLDS_M,
    GroupRow,
    stratum_labels,
)

STRATUM_TITLES: Final[tuple[tuple[str, str], ...]] = (
    (GROUP_MOVING, "By motion (moving: the true future covers at least 5 m)"),
    (GROUP_DRIVABLE, "By where the agent stands at t=49 (on / off the strict drivable area)"),
    (GROUP_SCENE_TYPE, "By scene type"),
    (GROUP_SPEED, "By speed at t=49 (the manifest's speed bins, m/s)"),
    (GROUP_DAC_MODE, "By the pruning case of the served answer (dac_mode)"),
)

MD_NAME: Final[str] = "evaluate.md"
CSV_NAME: Final[str] = "evaluate.csv"
SCENES_CSV_NAME: Final[str] = "evaluate_scenes.csv"
JSON_NAME: Final[str] = "evaluate.json"
PNG_NAME: Final[str] = "evaluate.png"


def provenance_label(result: EvalResult) -> str:
    """``out_of_sample``, ``in_sample`` or ``unknown`` (the marking of every output)."""
    return str(result.provenance["status"])


def _fmt(x: float, digits: int = 3) -> str:
    return "-" if not math.isfinite(x) else f"{x:.{digits}f}"


def _ci(row: GroupRow, name: str, pct: bool = False) -> str:
    e = row.metrics[name]
    if not math.isfinite(e.mean):
        return "-"
    scale, d = (100.0, 1) if pct else (1.0, 3)
    return f"{_fmt(e.mean * scale, d)} [{_fmt(e.lo * scale, d)}, {_fmt(e.hi * scale, d)}]"


def format_table(rows: Sequence[GroupRow], names: dict[str, str] | None = None) -> str:
    """A Markdown table of one group's rows: every method, every metric with its 95% CI."""
    misses = [f"miss@{d:g}m % [CI]" for d in MISS_THRESHOLDS_M]
    head = [
        "method",
        "n",
        "tracks",
        "empty",
        "kept",
        "minADE m [95% CI]",
        "minFDE m [95% CI]",
        *misses,
    ]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = [
            r.method
            if names is None or r.method not in names
            else f"{r.method} ({names[r.method]})",
            str(r.n),
            str(r.n_units),
            str(r.n_empty),
            _fmt(r.k_mean, 1),
            _ci(r, "min_ade"),
            _ci(r, "min_fde"),
            *(_ci(r, f"miss_{d:g}m", pct=True) for d in MISS_THRESHOLDS_M),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def overall_rows(result: EvalResult) -> list[GroupRow]:
    """The rows of the ``overall`` group."""
    return [r for r in result.rows if r.group_kind == GROUP_OVERALL]


def banner(result: EvalResult) -> str | None:
    """The in-sample warning, or None for an out-of-sample run."""
    p = result.provenance
    if p["status"] == PROVENANCE_OUT:
        return None
    if p.get("overlapping") is None:
        return (
            "UNKNOWN PROVENANCE (--allow-in-sample): the manifest does not record the scenes "
            "its build used; these scenes may be in sample."
        )
    return (
        f"IN-SAMPLE (--allow-in-sample): {p['overlapping']} scene(s) overlap the build "
        f"(first: {', '.join(p['first'])})."
    )


def format_markdown(result: EvalResult, manifest: str, extra: dict[str, Any] | None) -> str:
    """The whole ``evaluate.md``."""
    parts = ["# trajset evaluate", ""]
    warn = banner(result)
    if warn:
        parts += [f"> **{warn}**", ""]
    served = result.set_names.get("served", {})
    parts += [
        f"Manifest: `{manifest}`; served sets: "
        + ", ".join(f"{t} `{n}` (K={result.k_served[t]})" for t, n in served.items()),
        "",
        f"Scenes: {result.scenes_total} given, {len(result.records)} scored, "
        f"{sum(result.skipped.values())} skipped"
        + (
            " (" + ", ".join(f"{k}: {v}" for k, v in result.skipped.items()) + ")"
            if result.skipped
            else ""
        )
        + f"; provenance: {provenance_label(result)}.",
        "",
        "Means with seeded 95% intervals from a bootstrap over tracks (a sensor log's track, "
        "or an AV2 scenario: windows of one track overlap in time); `tracks` counts them. "
        "miss = minFDE above the threshold or no anchor served; minADE/minFDE over the "
        "scenes with at least one anchor.",
        "",
        "## Overall",
        "",
        format_table(overall_rows(result)),
    ]
    for kind, title in STRATUM_TITLES:
        groups = list(dict.fromkeys(r.group for r in result.rows if r.group_kind == kind))
        if not groups:
            continue
        parts += ["", f"## {title}"]
        for g in groups:
            rows = [r for r in result.rows if r.group_kind == kind and r.group == g]
            parts += [
                "",
                f"### {g} (true future compliant: {_fmt(100 * rows[0].future_compliant, 1)}%)",
                "",
                format_table(rows),
            ]
    if extra:
        parts += ["", "## Through the node", ""]
        parts += [f"- {k}: {v}" for k, v in extra.items() if not isinstance(v, (list, dict))]
    parts += ["", f"Figure: `{PNG_NAME}`; per-scene rows: `{SCENES_CSV_NAME}`.", ""]
    return "\n".join(parts)


def _csv(rows: Sequence[dict[str, Any]]) -> bytes:
    buf = io.StringIO()
    if rows:
        w = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
    return buf.getvalue().encode()


def scene_rows(result: EvalResult) -> list[dict[str, Any]]:
    """One CSV row per scored scene: its group keys and each method's k, minADE, minFDE."""
    out: list[dict[str, Any]] = []
    label = provenance_label(result)
    strata = stratum_labels(result.records, result.scheme)
    for i, r in enumerate(result.records):
        row: dict[str, Any] = {
            "scenario_id": r.scenario_id,
            "log_id": r.log_id or "",
            "source": r.source,
            "unit": r.unit,
            "scene_type": r.scene_type,
            "speed_bin": strata[GROUP_SPEED][i],
            "speed_mps": round(r.speed, 4),
            "moving": strata[GROUP_MOVING][i],
            "displacement_m": round(r.displacement_m, 4),
            "drivable": strata[GROUP_DRIVABLE][i],
            "dac_mode": r.dac_mode,
            "set_name": r.set_name,
            "oracle_cluster": r.oracle_cluster,
            "future_compliant": int(r.future_compliant),
            "provenance": r.in_sample or label,
        }
        for j, m in enumerate(METHODS):
            k = int(r.k[j])
            row[f"{m}_k"] = "" if k == NOT_AVAILABLE else k
            row[f"{m}_min_ade"] = (
                "" if not math.isfinite(r.min_ade[j]) else round(float(r.min_ade[j]), 5)
            )
            row[f"{m}_min_fde"] = (
                "" if not math.isfinite(r.min_fde[j]) else round(float(r.min_fde[j]), 5)
            )
        out.append(row)
    return out


def _clean(x: Any) -> Any:
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_clean(v) for v in x]
    return x


def write_outputs(
    result: EvalResult, out: Path, manifest: str, extra: dict[str, Any] | None = None
) -> list[Path]:
    """Write every output file into ``out`` (created); their paths."""
    out.mkdir(parents=True, exist_ok=True)
    label = provenance_label(result)
    group_rows = [{**r.flat(), "provenance": label} for r in result.rows]
    paths = [out / MD_NAME, out / CSV_NAME, out / SCENES_CSV_NAME, out / JSON_NAME]
    atomic_write_bytes(paths[0], format_markdown(result, manifest, extra).encode())
    atomic_write_bytes(paths[1], _csv(group_rows))
    atomic_write_bytes(paths[2], _csv(scene_rows(result)))
    doc = {
        "manifest": manifest,
        "provenance": result.provenance,
        "scenes": {
            "given": result.scenes_total,
            "scored": len(result.records),
            "skipped": result.skipped,
            "skip_examples": result.skip_examples,
        },
        "sets": result.set_names,
        "k_served": result.k_served,
        "methods": list(METHODS),
        "groups": group_rows,
        "seconds": result.seconds,
        "through_node": extra,
    }
    write_json_atomic(paths[3], _clean(doc))
    paths.append(write_figure(result, out / PNG_NAME, label))
    return paths

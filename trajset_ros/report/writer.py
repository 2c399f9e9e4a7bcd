"""``trajset report``: a build folder's tables, claims and figures written as files.

:func:`write_report` writes ``report.md`` (everything but the per-set metrics table), one
Markdown and one CSV file per table, and the PNG figures.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Final

from trajset_ros.core.atomic_io import atomic_write_bytes
from trajset_ros.report.claims import claims, claims_table
from trajset_ros.report.cluster_tables import table2_clusters
from trajset_ros.report.computed_tables import metrics_table, table1, table2, table_threshold
from trajset_ros.report.degenerate import degenerate_table
from trajset_ros.report.fidelity import fidelity_table
from trajset_ros.report.figures import figure_dac_vs_size, figure_lb_vs_size, figure_served_sets
from trajset_ros.report.protocol import (
    holdout_summary,
    pairing_summary,
    protocol_summary,
    protocol_table,
)
from trajset_ros.report.records import BuildRecords, load_build
from trajset_ros.report.table_base import Table

# The order of report.md: claims first, then the paper's tables, then the rest.
REPORT_ORDER: Final[tuple[str, ...]] = (
    "degenerate",
    "claims",
    "table1",
    "table2",
    "table2_clusters",
    "table3",
    "table4",
    "fidelity",
    "protocol",
)


def build_tables(b: BuildRecords) -> list[Table]:
    """Every table of the report, in :data:`REPORT_ORDER` (other taus' tables, metrics last).

    Tables 1-4 (3: tau 0.5, 4: tau 0.2, other taus their own), Table 2 per speed cluster of a
    ``state`` build, the degenerate sets, the claims,
    the fidelity rows, the seed protocol and the per-set metrics.
    """
    tables = [table1(b), table2(b)]
    per_cluster = table2_clusters(b)  # state builds only
    if per_cluster is not None:
        tables.append(per_cluster)
    for tau in b.taus():
        if math.isclose(tau, 0.5):
            name = "table3"
        elif math.isclose(tau, 0.2):
            name = "table4"
        else:
            name = f"table_ransamp_tau{tau:g}"
        tables.append(table_threshold(b, tau, name))
    tables += [degenerate_table(b), claims_table(claims(b)), fidelity_table(b), protocol_table(b)]
    rank = {name: i for i, name in enumerate(REPORT_ORDER)}
    tables.sort(key=lambda t: (rank.get(t.name, len(rank)), t.name))
    tables.append(metrics_table(b))
    return tables


def write_report(sets_dir: Path | str, out: Path | str) -> list[Path]:
    """Write the report of a build folder.

    Args:
        sets_dir: the build folder (``manifest.json`` and set files).
        out: the report folder (created).

    Returns:
        The files written: ``report.md``, one ``.md`` and ``.csv`` per table, the PNG figures.

    Raises:
        ArtifactError: a missing or corrupt manifest or set file.
    """
    b = load_build(sets_dir)
    out_dir = Path(out)
    out_dir.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    tables = build_tables(b)
    for t in tables:
        for ext, text in ((".md", t.markdown()), (".csv", t.csv())):
            p = out_dir / f"{t.name}{ext}"
            atomic_write_bytes(p, text.encode())
            written.append(p)
    figs = [
        figure_served_sets(b, out_dir / "fig_served_sets.png"),
        figure_dac_vs_size(b, out_dir / "fig_dac_vs_size.png"),
        figure_lb_vs_size(b, out_dir / "fig_lb_min_ade_vs_size.png"),
    ]
    written.extend(figs)
    counts = b.info.get("dataset", {}).get("scene_counts", {})
    lines = [
        "# trajset build report",
        "",
        f"Build folder: `{Path(sets_dir)}`; sets: {len(b.records)}.",
        f"Scenes: {counts}" if counts else "",
        f"Served: {b.serve} ({b.info.get('serve_policy', '')})",
        "",
        f"- {protocol_summary(b)}",
        f"- {pairing_summary(b)}",
        f"- {holdout_summary(b)}",
        "",
    ]
    for t in tables:
        if t.name == "metrics" or (t.name == "protocol" and not t.rows):
            continue
        if t.name == "fidelity":
            lines += [f"<details><summary>{t.title} ({len(t.rows)} cells)</summary>", ""]
            lines += [t.markdown(), "</details>", ""]
        else:
            lines.append(t.markdown())
    lines += ["## Figures", ""] + [f"![{p.stem}]({p.name})" for p in figs]
    report = out_dir / "report.md"
    atomic_write_bytes(report, ("\n".join(lines) + "\n").encode())
    written.insert(0, report)
    return written

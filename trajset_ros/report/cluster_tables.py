"""Table 2 per state cluster (scene type x speed bin) of a ``state`` build (issue 17).

One row per speed cluster, method and size: the cluster's own set on the cluster's in-sample
queries (LB.minADE, the paper's in-sample figure; held-out beside it when the build kept a
split), "w/ scene-type set" (the set of the same method and size of its parent cluster M_0 /
M_1, on the same queries), "w/ T_full" (the set sampled from all scenes) and DAC on the
cluster's share of its parent's DAC scenes. A cluster too small for a size has no own set:
its row shows the parent's figures only, and the notes name the set that serves the cluster
(``served_by`` of the manifest) and why. A ``paper`` build has no such table.
"""

from __future__ import annotations

import math
from typing import Any

from trajset_ros.core.constants import CLUSTER_ALL
from trajset_ros.report.computed_tables import (
    HELD_OUT_NOTE,
    dac_header,
    lb_cell,
    lb_header,
    lb_splits,
    size_cell,
)
from trajset_ros.report.degenerate import degenerate_reason
from trajset_ros.report.records import IN_SAMPLE, BuildRecords, dac_of, holdout_lb_of, lb_of
from trajset_ros.report.table_base import Table, fmt_dac, size_label
from trajset_ros.sets.registry import method_title


def speed_label(low: float, high: float) -> str:
    """``5-10`` or ``15+`` (m/s)."""
    return f"{low:g}+" if math.isinf(high) else f"{low:g}-{high:g}"


def table2_clusters(b: BuildRecords) -> Table | None:
    """Table 2 per speed cluster (see the module docstring); None for a ``paper`` build."""
    scheme = b.scheme
    if not scheme.speed_clusters:
        return None
    held_out = b.has_holdout()
    splits = lb_splits(b)
    header = ["Cluster", "Speed (m/s)", "Method", "Set Size", *(lb_header(s) for s in splits)]
    header += [lb_header(IN_SAMPLE, "LB. minADE w/ scene-type set")]
    header += [lb_header(IN_SAMPLE, "LB. minADE w/ T_full"), dac_header(b)]
    csv_header = [
        "cluster",
        "parent",
        "speed_low_mps",
        "speed_high_mps",
        "method",
        "tau",
        "set_size",
        "size",
        "pool_size",
        "lb_min_ade",
        "holdout_lb_min_ade",
        "lb_min_ade_w_parent",
        "lb_min_ade_w_tfull",
        "miss_rate",
        "miss_rate_w_parent",
        "dac",
        "dac_se",
        "degenerate",
    ]
    rows: list[list[str]] = []
    crows: list[list[Any]] = []
    for c in scheme.speed_clusters:
        label = scheme.split(c)[1]
        parent = scheme.parent(c) or CLUSTER_ALL
        low, high = scheme.speed_range(label or "")
        for sampler, tau in b.methods():
            for k in b.sizes():
                r = b.get(c, sampler, k, tau)
                p = b.get(parent, sampler, k, tau)
                if r is None and p is None:
                    continue
                t_full = b.get(CLUSTER_ALL, sampler, k, tau)
                cells = [c, speed_label(low, high), method_title(sampler, tau), size_cell(k, r)]
                cells += [lb_cell(r, split=s) for s in splits]
                cells += [lb_cell(p, c), lb_cell(t_full, c), fmt_dac(dac_of(r))]
                rows.append(cells)
                d = dac_of(r)
                crows.append(
                    [
                        c,
                        parent,
                        low,
                        None if math.isinf(high) else high,
                        sampler,
                        tau,
                        k,
                        r and r.size,
                        r and r.pool_size,
                        lb_of(r),
                        holdout_lb_of(r),
                        lb_of(p, c),
                        lb_of(t_full, c),
                        lb_of(r, key="miss_rate"),
                        lb_of(p, c, key="miss_rate"),
                        d and d[0],
                        d and d[1],
                        degenerate_reason(r) if r is not None else None,
                    ]
                )
    counts = b.info.get("dataset", {}).get("scene_counts", {}).get("clusters", {})
    notes = [
        "LB. minADE: the cluster's own set on the cluster's own T_full (queries). w/ scene-type "
        "set: the set of the same method and size of its parent (M_0 / M_1) on the same "
        "queries; w/ T_full: the set sampled from all scenes. DAC: mean ± standard error over "
        "the cluster's scenes among its parent's DAC sample. A dash: no own set (too small).",
        HELD_OUT_NOTE if held_out else "No held-out split in this build: in-sample only.",
        f"Speed bin edges (m/s): {list(scheme.speed_edges_mps)}; scenes per cluster: "
        + str({c: counts[c] for c in scheme.speed_clusters if c in counts}),
    ]
    for c in scheme.speed_clusters:
        entry = b.served_by.get(c)
        if entry:
            why = entry.get("fallback")
            tail = f" (fallback to {entry.get('cluster')}: {why})" if why else ""
            notes.append(f"{c} is served {entry.get('set')}{tail}.")
    return Table(
        "table2_clusters",
        "Table 2 per cluster: scene type x speed at t=49",
        header,
        rows,
        csv_header,
        crows,
        notes,
    )


__all__ = ["size_label", "speed_label", "table2_clusters"]

"""The paper's Tables 1-4 and a table of every figure, as Markdown and CSV (SPEC section 4).

- Table 1: sets sampled from T_full (cluster ``all``) evaluated on T_full: Metric Driven and
  Ran-Samp with, in parentheses, the thresholded set (``random-threshold``) and its size, as in
  the paper; RIDS and CoverNet blocks follow when they were built.
- Table 2: scene-specific sets: per cluster (non-intersection M_0, intersection M_1)
  LB.minADE on the cluster's own queries, "LB.minADE w/ T_full" (the set of the same method
  and size sampled from T_full, evaluated on the cluster's queries) and DAC with its standard
  error.
- Tables 3 and 4: Ran-Samp at 0.5 m and 0.2 m (T_full): size after the threshold, the
  thresholded set's LB.minADE, "LB.minADE w/ T_full" (here: the plain random set of the
  nominal size, from which the threshold removed its near-duplicates), its DAC, and RIDS.

Every table marks a degenerate set's LB.minADE with :data:`DEGENERATE_MARK`, shows a set's
actual size beside the nominal one where they differ (a CoverNet cover, a short RIDS refill),
and, when the build kept a held-out split, adds its LB.minADE beside the paper's in-sample
column.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Final

from trajset_ros.core.constants import (
    CLUSTER_ALL,
    CLUSTER_INTERSECTION,
    CLUSTER_NON_INTERSECTION,
    CLUSTERS,
)
from trajset_ros.report.degenerate import DEGENERATE_MARK, degenerate_reason, is_degenerate
from trajset_ros.report.records import (
    HELD_OUT,
    IDENTITY_COLUMNS,
    IN_SAMPLE,
    BuildRecords,
    MethodKey,
    SetRecord,
    Split,
    dac_label,
    dac_mean_of,
    dac_of,
    holdout_lb_of,
    lb_of,
)
from trajset_ros.report.table_base import (
    CLUSTER_TITLES,
    MISSING,
    Table,
    fmt,
    fmt_dac,
    size_label,
)
from trajset_ros.sets.registry import SAMPLER_SPECS, method_title

# size_label and CLUSTER_TITLES are also read from here.
__all__ = [
    "CLUSTER_TITLES",
    "metrics_table",
    "size_label",
    "table1",
    "table2",
    "table_threshold",
]

# Table 1 layout: these samplers get one block each, before the Ran-Samp and RIDS blocks.
TABLE1_PLAIN_SAMPLERS: Final[tuple[str, ...]] = ("metric", "covernet")
# The peer methods (not the paper's, e.g. ``kmeans``): one block each after the paper's rows.
PEER_SAMPLERS: Final[tuple[str, ...]] = tuple(s.name for s in SAMPLER_SPECS if not s.paper)
PEER_NOTE: Final[str] = (
    "{titles}: a peer method, not the paper's (the k-means++ anchors of MultiPath / MTR, "
    "docs/sets.md), added for comparison; the paper's rows are unchanged."
)


def peer_note(samplers: Sequence[str]) -> str:
    """The note labelling the peer rows of a table (empty when it has none)."""
    peers = [s for s in PEER_SAMPLERS if s in samplers]
    return PEER_NOTE.format(titles=", ".join(method_title(s, None) for s in peers)) if peers else ""


# Short cluster names for size cells (the paper's M_0 and M_1).
CLUSTER_SHORT: Final[dict[str, str]] = {
    CLUSTER_NON_INTERSECTION: "M_0",
    CLUSTER_INTERSECTION: "M_1",
    CLUSTER_ALL: "T_full",
}
HELD_OUT_NOTE: Final[str] = (
    "LB. minADE in-sample: the paper's figure, on the very queries the set was sampled from. "
    "Held-out: on the seeded held-out split of the cluster's scenes, kept out of sampling. "
    "DAC all scenes: the seeded DAC sample of the cluster's kept scenes, in-sample and "
    "held-out alike (the builder does not split it)."
)


def lb_splits(b: BuildRecords) -> list[Split]:
    """The splits a build's displacement figures were read on: in-sample, held-out if kept."""
    return [IN_SAMPLE, HELD_OUT] if b.has_holdout() else [IN_SAMPLE]


def lb_header(split: Split, title: str = "LB. minADE") -> str:
    """A displacement column's title, labelled with its split: ``LB. minADE in-sample (↓)``."""
    return f"{split.label(title)} (↓)"


def dac_header(b: BuildRecords, title: str = "DAC") -> str:
    """A DAC column's title, labelled with the scenes it was read on: ``DAC all scenes (↑)``."""
    return f"{title} {dac_label(b.has_holdout())} (↑)"


def size_cell(k: int, r: SetRecord | None) -> str:
    """The nominal size label, with the actual size beside it when they differ."""
    label = size_label(k)
    return label if r is None or r.size == k else f"{label} (actual {r.size})"


def lb_cell(r: SetRecord | None, queries: str | None = None, split: Split = IN_SAMPLE) -> str:
    """LB.minADE of a set (on ``queries``); an in-sample one marked when the set is degenerate."""
    mark = DEGENERATE_MARK if split == IN_SAMPLE and is_degenerate(r) else ""
    return fmt(lb_of(r, queries, split=split)) + mark


def table1(b: BuildRecords) -> Table:
    """Table 1: sets from T_full on T_full (metric vs Ran-Samp with the thresholded set)."""
    held_out = b.has_holdout()
    splits = lb_splits(b)
    header = ["Method", "Set Size", *(lb_header(s) for s in splits), dac_header(b)]
    csv_header = ["method", "tau", "set_size", "size", "pool_size", "lb_min_ade"]
    csv_header += ["holdout_lb_min_ade", "dac", "dac_se", "degenerate"]
    rows: list[list[str]] = []
    crows: list[list[Any]] = []
    sizes = b.sizes()

    Row = tuple[int, SetRecord | None, SetRecord | None]

    def block(title: str, recs: Sequence[Row]) -> None:
        for i, (k, r, paren) in enumerate(recs):
            label, dac = size_cell(k, r), fmt(dac_mean_of(r))
            lbs = [lb_cell(r, split=s) for s in splits]
            if paren is not None:
                label += f" *({paren.size})*"
                lbs = [
                    f"{x} *({lb_cell(paren, split=s)})*" for x, s in zip(lbs, splits, strict=True)
                ]
                dac += f" *({fmt(dac_mean_of(paren))})*"
            rows.append([f"**{title}**" if i == len(recs) // 2 else "", label, *lbs, dac])

    for sampler in TABLE1_PLAIN_SAMPLERS:
        recs: list[Row] = [(k, b.get(CLUSTER_ALL, sampler, k), None) for k in sizes]
        if any(r for _, r, _ in recs):
            block(method_title(sampler, None), recs)
    for tau in b.taus() or [None]:  # type: ignore[list-item]
        recs = [
            (
                k,
                b.get(CLUSTER_ALL, "random", k),
                b.get(CLUSTER_ALL, "random-threshold", k, tau) if tau is not None else None,
            )
            for k in sizes
        ]
        if any(r or p for _, r, p in recs):
            block(method_title("random", tau), recs)
    for tau in b.taus():
        recs = [(k, b.get(CLUSTER_ALL, "rids", k, tau), None) for k in sizes]
        if any(r for _, r, _ in recs):
            block(method_title("rids", tau), recs)
    peers = []
    for sampler in PEER_SAMPLERS:
        recs = [(k, b.get(CLUSTER_ALL, sampler, k), None) for k in sizes]
        if any(r for _, r, _ in recs):
            block(method_title(sampler, None), recs)
            peers.append(sampler)
    for r in sorted(
        (r for r in b.records if r.cluster == CLUSTER_ALL), key=lambda r: (r.method, r.size)
    ):
        d = dac_of(r)
        crows.append(
            [
                r.sampler,
                r.tau,
                r.requested_size,
                r.size,
                r.pool_size,
                lb_of(r),
                holdout_lb_of(r),
                d and d[0],
                d and d[1],
                degenerate_reason(r),
            ]
        )
    notes = [
        (
            "Sets sampled from T_full's in-sample scenes (the held-out split kept out), "
            "evaluated on T_full."
            if held_out
            else "Sets sampled from T_full (all kept scenes), evaluated on T_full."
        )
        + " In italics: the "
        "Ran-Samp set after the threshold, with its size, as in the paper's Table 1. "
        "(actual N): the set holds N anchors, not the nominal size.",
        HELD_OUT_NOTE if held_out else "No held-out split in this build: in-sample only.",
        f"{DEGENERATE_MARK}: a degenerate set (see the degenerate sets table).",
    ]
    notes += [n for n in (peer_note(peers),) if n]
    return Table(
        "table1",
        "Table 1: sets from T_full (coverage-based vs random sampling)",
        header,
        rows,
        csv_header,
        crows,
        notes,
    )


def _table2_size(k: int, recs: Sequence[SetRecord | None]) -> str:
    """Table 2's size cell: nominal, and each cluster's actual size where one differs."""
    actual = [(r.cluster, r.size) for r in recs if r is not None]
    if all(n == k for _, n in actual):
        return size_label(k)
    return (
        f"{size_label(k)} (actual " + ", ".join(f"{CLUSTER_SHORT[c]} {n}" for c, n in actual) + ")"
    )


def table2(b: BuildRecords) -> Table:
    """Table 2: scene-specific sets per cluster, with LB.minADE w/ T_full and DAC."""
    clusters = (CLUSTER_NON_INTERSECTION, CLUSTER_INTERSECTION)
    held_out = b.has_holdout()
    header = ["Method", "Set Size"]
    for c in clusters:
        t = CLUSTER_TITLES[c]
        header += [f"{t}: {lb_header(s)}" for s in lb_splits(b)]
        header += [f"{t}: {lb_header(IN_SAMPLE, 'LB. minADE w/ T_full')}", f"{t}: {dac_header(b)}"]
    csv_header = [
        "method",
        "tau",
        "set_size",
        "cluster",
        "size",
        "pool_size",
        "lb_min_ade",
        "holdout_lb_min_ade",
        "lb_min_ade_w_tfull",
        "lb_min_fde",
        "miss_rate",
        "dac",
        "dac_se",
        "dac_scenes",
        "degenerate",
    ]
    rows: list[list[str]] = []
    crows: list[list[Any]] = []
    taus = b.taus()
    tau0 = b.tau_near(0.2) or (taus[0] if taus else None)
    # The paper's Table 2 blocks first, then every other method built.
    methods: list[MethodKey] = [("metric", None), ("random", None), ("rids", tau0)]
    methods += [m for m in b.methods() if m not in methods]
    for m in methods:
        sampler, tau = m
        block: list[list[str]] = []
        for k in b.sizes():
            recs = [b.get(c, sampler, k, tau) for c in clusters]
            if not any(recs):
                continue
            t_full = b.get(CLUSTER_ALL, sampler, k, tau)
            cells = [_table2_size(k, recs)]
            for c, r in zip(clusters, recs, strict=True):
                cells += [lb_cell(r, split=s) for s in lb_splits(b)]
                cells += [lb_cell(t_full, c), fmt_dac(dac_of(r))]
                if r is not None:
                    d = dac_of(r)
                    crows.append(
                        [
                            sampler,
                            tau,
                            k,
                            c,
                            r.size,
                            r.pool_size,
                            lb_of(r),
                            holdout_lb_of(r),
                            lb_of(t_full, c),
                            lb_of(r, key="lb_min_fde"),
                            lb_of(r, key="miss_rate"),
                            d and d[0],
                            d and d[1],
                            r.dac.get(c, {}).get("n_scenes"),
                            degenerate_reason(r),
                        ]
                    )
            block.append(cells)
        for i, cells in enumerate(block):
            rows.append([f"**{method_title(*m)}**" if i == len(block) // 2 else "", *cells])
    counts = b.info.get("dataset", {}).get("scene_counts", {}).get("clusters", {})
    ks = b.sizes()
    ni = {c: n for c, n in counts.items() if c in CLUSTERS}  # speed clusters: table2_clusters
    notes = [
        "LB. minADE: the cluster's set on the cluster's own T_full (queries). LB. minADE w/ "
        "T_full: the set of the same method and size sampled from all scenes, on the same "
        "queries. DAC: mean ± standard error over a seeded sample of the cluster's scenes.",
        HELD_OUT_NOTE if held_out else "No held-out split in this build: in-sample only.",
        f"{DEGENERATE_MARK}: a degenerate set (see the degenerate sets table).",
        f"Scenes per cluster: {ni}" if ni else "",
        peer_note([s for s, t in methods if any(b.get(c, s, k, t) for c in clusters for k in ks)]),
    ]
    return Table(
        "table2",
        "Table 2: scene-specific sets (Algorithm 1 clusters)",
        header,
        rows,
        csv_header,
        crows,
        [n for n in notes if n],
    )


def table_threshold(b: BuildRecords, tau: float, name: str, cluster: str = CLUSTER_ALL) -> Table:
    """Tables 3 / 4: Ran-Samp at a threshold, with RIDS (sets from T_full)."""
    header = [
        "Set size",
        "After Threshold",
        lb_header(IN_SAMPLE, "Thresholded Set's LB. minADE"),
        lb_header(IN_SAMPLE, "LB. minADE w/ T_full"),
        dac_header(b),
        lb_header(IN_SAMPLE, "RIDS (LB. minADE)"),
        dac_header(b, "RIDS (DAC)"),
    ]
    csv_header = [
        "set_size",
        "after_threshold",
        "removed_share",
        "thresholded_lb_min_ade",
        "lb_min_ade_w_tfull",
        "thresholded_dac",
        "thresholded_dac_se",
        "rids_size",
        "rids_lb_min_ade",
        "rids_dac",
        "rids_dac_se",
        "random_dac",
    ]
    rows: list[list[str]] = []
    crows: list[list[Any]] = []
    for k in b.sizes():
        rt = b.get(cluster, "random-threshold", k, tau)
        rids = b.get(cluster, "rids", k, tau)
        rnd = b.get(cluster, "random", k)
        if rt is None and rids is None:
            continue
        rids_lb = lb_cell(rids)
        if rids is not None and rids.size != k:
            rids_lb += f" (actual {rids.size})"
        rows.append(
            [
                size_label(k),
                str(rt.size) if rt else MISSING,
                lb_cell(rt),
                lb_cell(rnd),
                fmt(dac_mean_of(rt)),
                rids_lb,
                fmt(dac_mean_of(rids)),
            ]
        )
        d_rt, d_rids, d_rnd = dac_of(rt), dac_of(rids), dac_of(rnd)
        crows.append(
            [
                k,
                rt.size if rt else None,
                (1.0 - rt.size / k) if rt else None,
                lb_of(rt),
                lb_of(rnd),
                d_rt and d_rt[0],
                d_rt and d_rt[1],
                rids.size if rids else None,
                lb_of(rids),
                d_rids and d_rids[0],
                d_rids and d_rids[1],
                d_rnd and d_rnd[0],
            ]
        )
    notes = [
        f"Sets from {CLUSTER_TITLES[cluster]}. After Threshold: anchors left of the random set "
        f"of the nominal size once one of every pair closer than {tau:g} m (ADE) is dropped. "
        "LB. minADE w/ T_full: the plain random set of the nominal size. RIDS refills the "
        f"thresholded set to the nominal size. {DEGENERATE_MARK}: a degenerate set.",
        HELD_OUT_NOTE if b.has_holdout() else "No held-out split in this build: in-sample only.",
    ]
    return Table(
        name,
        f"{'Table 3' if name == 'table3' else 'Table 4' if name == 'table4' else name}: "
        f"Ran-Samp @ threshold of {tau:g}",
        header,
        rows,
        csv_header,
        crows,
        notes,
    )


def metrics_table(b: BuildRecords) -> Table:
    """Every figure of every set (one row per set, query cluster and DAC cluster)."""
    csv_header = [
        *IDENTITY_COLUMNS,
        "eval_cluster",
        "lb_min_ade",
        "lb_min_ade_se",
        "lb_min_fde",
        "miss_rate",
        "num_queries",
        "holdout_lb_min_ade",
        "holdout_lb_min_ade_se",
        "holdout_num_queries",
        "dac",
        "dac_se",
        "dac_scenes",
        "degenerate",
    ]
    crows: list[list[Any]] = []
    for r in b.records:
        why = degenerate_reason(r)
        for c in b.scheme.clusters:
            m, d, h = r.lb.get(c), r.dac.get(c), r.holdout.get(c)
            if m is None and d is None and h is None:
                continue
            crows.append(
                [
                    *r.identity(),
                    c,
                    m and m["lb_min_ade"],
                    m and m.get("lb_min_ade_se"),
                    m and m["lb_min_fde"],
                    m and m["miss_rate"],
                    m and m.get("num_queries"),
                    h and h["lb_min_ade"],
                    h and h.get("lb_min_ade_se"),
                    h and h.get("num_queries"),
                    d and d["mean"],
                    d and d["se"],
                    d and d["n_scenes"],
                    why,
                ]
            )
    rows = [[fmt(v, 4) if isinstance(v, float) else str(v) for v in r] for r in crows]
    return Table("metrics", "All figures per set", csv_header, rows, csv_header, crows)

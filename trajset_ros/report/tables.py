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
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Final

from trajset_ros.core.constants import (
    CLUSTER_ALL,
    CLUSTER_INTERSECTION,
    CLUSTER_NON_INTERSECTION,
    CLUSTERS,
)
from trajset_ros.report.records import (
    BuildRecords,
    MethodKey,
    SetRecord,
    dac_mean_of,
    dac_of,
    lb_of,
)
from trajset_ros.sets.registry import method_title

MISSING: Final[str] = "—"
# The paper's cluster names (Table 2 headers); the report's one home of them.
CLUSTER_TITLES: Final[dict[str, str]] = {
    CLUSTER_NON_INTERSECTION: "Non-Intersection Set",
    CLUSTER_INTERSECTION: "Intersection Set",
    CLUSTER_ALL: "T_full",
}
# Table 1 layout: these samplers get one block each, before the Ran-Samp and RIDS blocks.
TABLE1_PLAIN_SAMPLERS: Final[tuple[str, ...]] = ("metric", "covernet")


def size_label(k: int) -> str:
    """The paper's size label: 1000 -> ``1k``, 1500 -> ``1.5k``, 50 -> ``50``."""
    return f"{k / 1000:g}k" if k >= 1000 and k % 100 == 0 else str(k)


def fmt(v: float | None, digits: int = 3) -> str:
    """A number with ``digits`` decimals, or the missing-value dash."""
    return MISSING if v is None or not math.isfinite(v) else f"{v:.{digits}f}"


def fmt_dac(d: tuple[float, float] | None) -> str:
    """DAC as ``mean ± se``."""
    return MISSING if d is None else f"{d[0]:.3f} ± {d[1]:.3f}"


@dataclass(frozen=True)
class Table:
    """A report table: a Markdown rendering and CSV rows (numbers unformatted).

    Attributes:
        name: file stem (``table1`` ...).
        title: caption.
        header: Markdown header cells.
        rows: Markdown rows.
        csv_header: CSV column names.
        csv_rows: CSV rows.
        notes: lines printed under the Markdown table.
    """

    name: str
    title: str
    header: list[str]
    rows: list[list[str]]
    csv_header: list[str]
    csv_rows: list[list[Any]]
    notes: list[str] = field(default_factory=list)

    def markdown(self) -> str:
        """The table as GitHub Markdown."""
        out = [f"### {self.title}", ""]
        out.append("| " + " | ".join(self.header) + " |")
        out.append("|" + "|".join("---" for _ in self.header) + "|")
        out.extend("| " + " | ".join(r) + " |" for r in self.rows)
        if self.notes:
            out.append("")
            out.extend(self.notes)
        return "\n".join(out) + "\n"

    def csv(self) -> str:
        """The table as CSV (empty cells for missing values)."""
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(self.csv_header)
        for r in self.csv_rows:
            w.writerow(["" if v is None else v for v in r])
        return buf.getvalue()


def table1(b: BuildRecords) -> Table:
    """Table 1: sets from T_full on T_full (metric vs Ran-Samp with the thresholded set)."""
    header = ["Method", "Set Size", "LB. minADE (↓)", "DAC (↑)"]
    csv_header = ["method", "tau", "set_size", "size", "lb_min_ade", "dac", "dac_se"]
    rows: list[list[str]] = []
    crows: list[list[Any]] = []
    sizes = b.sizes()

    Row = tuple[int, SetRecord | None, SetRecord | None]

    def block(title: str, recs: Sequence[Row]) -> None:
        for i, (k, r, paren) in enumerate(recs):
            label = size_label(k)
            lb, dac = fmt(lb_of(r)), fmt(dac_mean_of(r))
            if paren is not None:
                label += f" *({paren.size})*"
                lb += f" *({fmt(lb_of(paren))})*"
                dac += f" *({fmt(dac_mean_of(paren))})*"
            rows.append([f"**{title}**" if i == len(recs) // 2 else "", label, lb, dac])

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
    for r in sorted(
        (r for r in b.records if r.cluster == CLUSTER_ALL), key=lambda r: (r.method, r.size)
    ):
        d = dac_of(r)
        crows.append([r.sampler, r.tau, r.requested_size, r.size, lb_of(r), d and d[0], d and d[1]])
    notes = [
        "Sets sampled from T_full (all kept scenes), evaluated on T_full. In italics: the "
        "Ran-Samp set after the threshold, with its size, as in the paper's Table 1."
    ]
    return Table(
        "table1",
        "Table 1: sets from T_full (coverage-based vs random sampling)",
        header,
        rows,
        csv_header,
        crows,
        notes,
    )


def table2(b: BuildRecords) -> Table:
    """Table 2: scene-specific sets per cluster, with LB.minADE w/ T_full and DAC."""
    clusters = (CLUSTER_NON_INTERSECTION, CLUSTER_INTERSECTION)
    header = ["Method", "Set Size"]
    for c in clusters:
        t = CLUSTER_TITLES[c]
        header += [f"{t}: LB. minADE (↓)", f"{t}: LB. minADE w/ T_full (↓)", f"{t}: DAC (↑)"]
    csv_header = [
        "method",
        "tau",
        "set_size",
        "cluster",
        "size",
        "lb_min_ade",
        "lb_min_ade_w_tfull",
        "lb_min_fde",
        "miss_rate",
        "dac",
        "dac_se",
        "dac_scenes",
    ]
    rows: list[list[str]] = []
    crows: list[list[Any]] = []
    taus = b.taus()
    tau0 = taus[0] if taus else None
    # The paper's Table 2 blocks first, then every other method built.
    methods: list[MethodKey] = [("metric", None), ("random", None), ("rids", tau0)]
    methods += [m for m in b.methods() if m not in methods]
    for m in methods:
        sampler, tau = m
        block: list[list[str]] = []
        for k in b.sizes():
            cells = [size_label(k)]
            any_found = False
            for c in clusters:
                r = b.get(c, sampler, k, tau)
                t_full = b.get(CLUSTER_ALL, sampler, k, tau)
                any_found = any_found or r is not None
                cells += [fmt(lb_of(r)), fmt(lb_of(t_full, c)), fmt_dac(dac_of(r))]
                if r is not None:
                    d = dac_of(r)
                    dn = r.dac.get(c, {}).get("n_scenes")
                    crows.append(
                        [
                            sampler,
                            tau,
                            k,
                            c,
                            r.size,
                            lb_of(r),
                            lb_of(t_full, c),
                            lb_of(r, key="lb_min_fde"),
                            lb_of(r, key="miss_rate"),
                            d and d[0],
                            d and d[1],
                            dn,
                        ]
                    )
            if any_found:
                block.append(cells)
        for i, cells in enumerate(block):
            rows.append([f"**{method_title(*m)}**" if i == len(block) // 2 else "", *cells])
    ni = b.info.get("dataset", {}).get("scene_counts", {}).get("clusters", {})
    notes = [
        "LB. minADE: the cluster's set on the cluster's own T_full (queries). LB. minADE w/ "
        "T_full: the set of the same method and size sampled from all scenes, on the same "
        "queries. DAC: mean ± standard error over a seeded sample of the cluster's scenes.",
        f"Scenes per cluster: {ni}" if ni else "",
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
        "Thresholded Set's LB. minADE (↓)",
        "LB. minADE w/ T_full (↓)",
        "DAC (↑)",
        "RIDS (LB. minADE) (↓)",
        "RIDS (DAC) (↑)",
    ]
    csv_header = [
        "set_size",
        "after_threshold",
        "removed_share",
        "thresholded_lb_min_ade",
        "lb_min_ade_w_tfull",
        "thresholded_dac",
        "thresholded_dac_se",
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
        rows.append(
            [
                size_label(k),
                str(rt.size) if rt else MISSING,
                fmt(lb_of(rt)),
                fmt(lb_of(rnd)),
                fmt(dac_mean_of(rt)),
                fmt(lb_of(rids)),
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
        "thresholded set to the nominal size."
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
        "name",
        "cluster",
        "sampler",
        "tau",
        "requested_size",
        "size",
        "eval_cluster",
        "lb_min_ade",
        "lb_min_fde",
        "miss_rate",
        "num_queries",
        "dac",
        "dac_se",
        "dac_scenes",
    ]
    crows: list[list[Any]] = []
    for r in b.records:
        for c in CLUSTERS:
            m, d = r.lb.get(c), r.dac.get(c)
            if m is None and d is None:
                continue
            crows.append(
                [
                    r.name,
                    r.cluster,
                    r.sampler,
                    r.tau,
                    r.requested_size,
                    r.size,
                    c,
                    m and m["lb_min_ade"],
                    m and m["lb_min_fde"],
                    m and m["miss_rate"],
                    m and m.get("num_queries"),
                    d and d["mean"],
                    d and d["se"],
                    d and d["n_scenes"],
                ]
            )
    rows = [[fmt(v, 4) if isinstance(v, float) else str(v) for v in r] for r in crows]
    return Table("metrics", "All figures per set", csv_header, rows, csv_header, crows)

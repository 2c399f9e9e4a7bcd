"""Fidelity rows: each cell of the paper's Tables 1-4 beside the same cell measured on a build.

One row per paper cell whose set this build holds (same cluster, method, tau and nominal
size); cells the build lacks are left out. Paper values come from
:mod:`trajset_ros.report.published_tables`; measured values are read off the set records, never
recomputed. A measured value of a degenerate set carries the degenerate mark. Each row names
the figure's split (the paper's figures are in-sample) and K/N on both sides: the paper's
sets are k of its 199,489 scenes (a cluster's pool is not given: estimated from this build's
share of the cluster, marked ``~``), and a displacement figure whose K/N differs more than
:data:`MAX_KN_RATIO` times reads "not comparable" (in-sample LB.minADE falls with K/N).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Final

from trajset_ros.core.constants import CLUSTER_ALL
from trajset_ros.report.degenerate import DEGENERATE_MARK, is_degenerate
from trajset_ros.report.published_tables import (
    PAPER_SIZES,
    PAPER_TFULL_SCENES,
    TABLE1_METRIC,
    TABLE1_RANDOM,
    TABLE2,
    TABLE2_RIDS_TAU,
    TABLES_3_4,
)
from trajset_ros.report.records import (
    IN_SAMPLE,
    BuildRecords,
    SetRecord,
    dac_label,
    dac_mean_of,
    lb_of,
)
from trajset_ros.report.table_base import CLUSTER_TITLES, MISSING, Table, fmt, size_label
from trajset_ros.sets.registry import method_title

# Two K/N more than this many times apart: the displacement figures are not comparable.
MAX_KN_RATIO: Final[float] = 10.0
# The figure kinds of a row: a displacement figure (K/N-sensitive), DAC, a set size.
LB, DAC, SIZE = "lb", "dac", "size"


@dataclass(frozen=True)
class FidelityRow:
    """One paper cell and its measured counterpart.

    Attributes:
        table: ``Table 1`` ... ``Table 4``.
        row: the paper's row (method, cluster, size).
        column: the paper's column.
        paper: the paper's value.
        measured: this build's value.
        set_name: the set it was read from.
        degenerate: whether that set is degenerate.
    """

    table: str
    row: str
    column: str
    paper: float
    measured: float
    set_name: str
    degenerate: bool
    kind: str = LB
    k_paper: int = 0
    kn_build: float | None = None
    cluster: str = CLUSTER_ALL


def _kind(column: str) -> str:
    if "DAC" in column:
        return DAC
    return SIZE if column in ("size after threshold", "After Threshold") else LB


def _row(
    table: str, row: str, column: str, paper: float | None, r: SetRecord | None, v: float | None
) -> FidelityRow | None:
    if paper is None or r is None or v is None:
        return None
    kn = r.requested_size / r.pool_size if r.pool_size else None
    return FidelityRow(
        table,
        row,
        column,
        paper,
        v,
        r.name,
        is_degenerate(r),
        _kind(column),
        r.requested_size,
        kn,
        r.cluster,
    )


def paper_kn(f: FidelityRow, b: BuildRecords) -> tuple[float, bool]:
    """The paper's K/N of a row's set and whether it is estimated (a cluster's pool).

    K is the nominal k on both sides (the build's K/N: :attr:`FidelityRow.kn_build`).
    """
    if f.cluster == CLUSTER_ALL:
        return f.k_paper / PAPER_TFULL_SCENES, False
    counts = b.info.get("dataset", {}).get("scene_counts", {}).get("clusters", {})
    n_c, n_all = counts.get(f.cluster), counts.get(CLUSTER_ALL)
    share = n_c / n_all if n_c and n_all else 0.5
    return f.k_paper / (PAPER_TFULL_SCENES * share), True


def kn_ratio(f: FidelityRow, b: BuildRecords) -> float | None:
    """How many times apart a displacement row's two K/N are (None: not a displacement row)."""
    if f.kind != LB or f.kn_build is None:
        return None
    kn_p, _ = paper_kn(f, b)
    return max(f.kn_build, kn_p) / min(f.kn_build, kn_p)


def _table1_rows(b: BuildRecords) -> list[FidelityRow | None]:
    out: list[FidelityRow | None] = []
    tau = b.tau_near(0.2)
    for k in PAPER_SIZES:
        m = b.get(CLUSTER_ALL, "metric", k)
        rnd = b.get(CLUSTER_ALL, "random", k)
        rt = b.get(CLUSTER_ALL, "random-threshold", k, tau) if tau is not None else None
        lb_m, dac_m = TABLE1_METRIC[k]
        lb_r, dac_r, after, lb_t, dac_t = TABLE1_RANDOM[k]
        row_m, row_r = f"Metric Driven {size_label(k)}", f"Ran-Samp {size_label(k)}"
        row_t = f"Ran-Samp (0.2m) {size_label(k)}"
        out += [
            _row("Table 1", row_m, "LB. minADE", lb_m, m, lb_of(m)),
            _row("Table 1", row_m, "DAC", dac_m, m, dac_mean_of(m)),
            _row("Table 1", row_r, "LB. minADE", lb_r, rnd, lb_of(rnd)),
            _row("Table 1", row_r, "DAC", dac_r, rnd, dac_mean_of(rnd)),
            _row(
                "Table 1", row_t, "size after threshold", after, rt, None if rt is None else rt.size
            ),
            _row("Table 1", row_t, "LB. minADE", lb_t, rt, lb_of(rt)),
            _row("Table 1", row_t, "DAC", dac_t, rt, dac_mean_of(rt)),
        ]
    return out


def _table2_rows(b: BuildRecords) -> list[FidelityRow | None]:
    out: list[FidelityRow | None] = []
    for (sampler, cluster), by_size in TABLE2.items():
        tau = b.tau_near(TABLE2_RIDS_TAU) if sampler == "rids" else None
        if sampler == "rids" and tau is None:
            continue
        for k, (lb, lb_full, dac) in by_size.items():
            r = b.get(cluster, sampler, k, tau)
            full = b.get(CLUSTER_ALL, sampler, k, tau)
            row = f"{method_title(sampler, None)} {size_label(k)}"
            col = CLUSTER_TITLES[cluster]
            out += [
                _row("Table 2", row, f"{col}: LB. minADE", lb, r, lb_of(r)),
                _row(
                    "Table 2",
                    row,
                    f"{col}: LB. minADE w/ T_full",
                    lb_full,
                    full,
                    lb_of(full, cluster),
                ),
                _row("Table 2", row, f"{col}: DAC", dac, r, dac_mean_of(r)),
            ]
    return out


def _tables34_rows(b: BuildRecords) -> list[FidelityRow | None]:
    out: list[FidelityRow | None] = []
    for tau_paper, by_size in TABLES_3_4.items():
        tau = b.tau_near(tau_paper)
        if tau is None:
            continue
        table = "Table 3" if tau_paper == 0.5 else "Table 4"
        for k, (after, lb_t, lb_full, dac_t, lb_rids, dac_rids) in by_size.items():
            rt = b.get(CLUSTER_ALL, "random-threshold", k, tau)
            rnd = b.get(CLUSTER_ALL, "random", k)
            rids = b.get(CLUSTER_ALL, "rids", k, tau)
            row = size_label(k)
            out += [
                _row(table, row, "After Threshold", after, rt, None if rt is None else rt.size),
                _row(table, row, "Thresholded Set's LB. minADE", lb_t, rt, lb_of(rt)),
                _row(table, row, "LB. minADE w/ T_full", lb_full, rnd, lb_of(rnd)),
                _row(table, row, "DAC", dac_t, rt, dac_mean_of(rt)),
                _row(table, row, "RIDS (LB. minADE)", lb_rids, rids, lb_of(rids)),
                _row(table, row, "RIDS (DAC)", dac_rids, rids, dac_mean_of(rids)),
            ]
    return out


def fidelity_rows(b: BuildRecords) -> list[FidelityRow]:
    """Every paper cell of Tables 1-4 that has a counterpart in the build, in table order."""
    rows = _table1_rows(b) + _table2_rows(b) + _tables34_rows(b)
    return [r for r in rows if r is not None]


def _num(v: float) -> str:
    return str(int(v)) if float(v).is_integer() and v > 1 else fmt(v)


def fidelity_table(b: BuildRecords) -> Table:
    """The fidelity rows as a table (paper value, measured value, difference)."""
    header = ["Table", "Row", "Column", "Figure", "Paper", "K/N paper", "This build"]
    header += ["K/N build", "Difference"]
    csv_header = ["table", "row", "column", "figure", "paper", "kn_paper", "measured"]
    csv_header += ["kn_build", "difference", "comparable", "set", "degenerate"]
    rows: list[list[str]] = []
    crows: list[list[Any]] = []
    figure = {LB: IN_SAMPLE.name, DAC: dac_label(b.has_holdout()), SIZE: "set size"}
    for f in fidelity_rows(b):
        mark = DEGENERATE_MARK if f.degenerate else ""
        diff = f.measured - f.paper
        d = f"{int(diff):+d}" if float(diff).is_integer() and f.paper > 1 else f"{diff:+.3f}"
        kn_p, estimated = paper_kn(f, b)
        ratio = kn_ratio(f, b)
        ok = None if ratio is None else ratio <= MAX_KN_RATIO
        if ok is False:
            d = f"not comparable (K/N {ratio:.0f}x apart; {d})"
        kn_b = MISSING if f.kn_build is None else f"{f.kn_build:.3f}"
        rows.append(
            [
                f.table,
                f.row,
                f.column,
                figure[f.kind],
                _num(f.paper),
                ("~" if estimated else "") + f"{kn_p:.4f}",
                _num(f.measured) + mark,
                kn_b,
                d,
            ]
        )
        crows.append(
            [
                f.table,
                f.row,
                f.column,
                figure[f.kind],
                f.paper,
                kn_p,
                f.measured,
                f.kn_build,
                diff,
                ok,
                f.set_name,
                f.degenerate,
            ]
        )
    notes = [
        "Each cell of the paper's Tables 1-4 (Argoverse 2 training split) beside the same cell "
        "of this build, where the build holds the set. Differences are this build minus the "
        f"paper. {DEGENERATE_MARK}: measured on a degenerate set.",
        f"Figure: the split the figure was read on (the paper's figures are in-sample). K/N: "
        f"the set's k over its pool; the paper's pool is its {PAPER_TFULL_SCENES:,} scenes "
        "(~: a cluster's, not given by the paper, estimated from this build's share of the "
        "cluster). An in-sample LB.minADE falls as K/N grows: where the two K/N are more than "
        f"{MAX_KN_RATIO:g}x apart the difference reads not comparable.",
    ]
    return Table(
        "fidelity", "The paper's tables beside this build", header, rows, csv_header, crows, notes
    )

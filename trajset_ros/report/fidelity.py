"""Fidelity rows: each cell of the paper's Tables 1-4 beside the same cell measured on a build.

One row per paper cell whose set this build holds (same cluster, method, tau and nominal
size); cells the build lacks are left out. Paper values come from
:mod:`trajset_ros.report.paper_tables`; measured values are read off the set records, never
recomputed. A measured value of a degenerate set carries the degenerate mark.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from trajset_ros.core.constants import CLUSTER_ALL
from trajset_ros.report.degenerate import DEGENERATE_MARK, is_degenerate
from trajset_ros.report.paper_tables import (
    PAPER_SIZES,
    TABLE1_METRIC,
    TABLE1_RANDOM,
    TABLE2,
    TABLE2_RIDS_TAU,
    TABLES_3_4,
)
from trajset_ros.report.records import BuildRecords, SetRecord, dac_mean_of, lb_of
from trajset_ros.report.table_base import CLUSTER_TITLES, Table, fmt, size_label
from trajset_ros.sets.registry import method_title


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


def _row(
    table: str, row: str, column: str, paper: float | None, r: SetRecord | None, v: float | None
) -> FidelityRow | None:
    if paper is None or r is None or v is None:
        return None
    return FidelityRow(table, row, column, paper, v, r.name, is_degenerate(r))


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
    header = ["Table", "Row", "Column", "Paper", "This build", "Difference"]
    csv_header = ["table", "row", "column", "paper", "measured", "difference", "set", "degenerate"]
    rows: list[list[str]] = []
    crows: list[list[Any]] = []
    for f in fidelity_rows(b):
        mark = DEGENERATE_MARK if f.degenerate else ""
        diff = f.measured - f.paper
        d = f"{int(diff):+d}" if float(diff).is_integer() and f.paper > 1 else f"{diff:+.3f}"
        rows.append([f.table, f.row, f.column, _num(f.paper), _num(f.measured) + mark, d])
        crows.append(
            [f.table, f.row, f.column, f.paper, f.measured, diff, f.set_name, f.degenerate]
        )
    notes = [
        "Each cell of the paper's Tables 1-4 (Argoverse 2 training split) beside the same cell "
        "of this build, where the build holds the set. Differences are this build minus the "
        f"paper. {DEGENERATE_MARK}: measured on a degenerate set."
    ]
    return Table(
        "fidelity", "The paper's tables beside this build", header, rows, csv_header, crows, notes
    )

"""Degenerate sets: sets whose in-sample figures say nothing (issue 14, item 1; issue 26).

A set of K anchors drawn from a pool of N trajectories and evaluated on the same N queries
(the paper's in-sample LB.minADE) scores LB.minADE -> 0 as K -> N: a query's nearest anchor is
the query itself. Two tests, each with the numbers behind it:

- the cheap first test, K/N: K is more than half of its pool (:data:`MAX_POOL_SHARE`). K is
  the set's actual size (a CoverNet cover or a thresholded set smaller than its nominal size
  is judged on what it holds). A build that recorded no pool size (older builds) falls back to
  the number of queries of the set's own cluster, which was the pool before held-out splits
  existed;
- the measured bias, where the build kept a held-out split: the set's held-out LB.minADE is
  more than :data:`MAX_HOLDOUT_RATIO` times its in-sample LB.minADE, on its own cluster's
  queries. It catches a set biased low at any K/N (a small pool, a clustered one).

(The queries test of issue 14, "fewer than 2K queries", was the K/N test again: the in-sample
queries are the pool.)
"""

from __future__ import annotations

from typing import Any, Final

from trajset_ros.report.records import (
    HELD_OUT,
    IDENTITY_COLUMNS,
    BuildRecords,
    SetRecord,
    lb_of,
)
from trajset_ros.report.table_base import Table, fmt, size_label

# A set may hold at most this share of its pool.
MAX_POOL_SHARE: Final[float] = 0.5
# A set's held-out LB.minADE may be at most this many times its in-sample LB.minADE: the K/N
# cut-off's own ratio, 1 / (1 - 0.5) = 2. K of the N in-sample queries score 0, so K/N alone
# lowers the in-sample figure by the factor 1 - K/N; a measured ratio above 2 means more than
# half of the in-sample figure is bias, whatever K/N (docs/report.md: measured ratios).
MAX_HOLDOUT_RATIO: Final[float] = 1.0 / (1.0 - MAX_POOL_SHARE)
# The marker put beside a degenerate set's figures in the tables.
DEGENERATE_MARK: Final[str] = "†"


def holdout_ratio(r: SetRecord) -> float | None:
    """Held-out over in-sample LB.minADE on the set's own cluster (None: no held-out figure)."""
    ins, out = lb_of(r), lb_of(r, split=HELD_OUT)
    if ins is None or out is None:
        return None
    return float("inf") if ins <= 0.0 else out / ins


def degenerate_reason(r: SetRecord) -> str | None:
    """Why a set is degenerate, or None when it is not.

    Args:
        r: the set.

    Returns:
        The failed tests joined by ``"; "`` (e.g. ``"K=5000 > 0.5 of its pool (6120)"``,
        ``"held-out / in-sample LB.minADE 0.272 / 0.048 = 5.67 > 2"``), or None.
    """
    k = r.size
    reasons: list[str] = []
    pool = r.pool_size if r.pool_size is not None else r.num_queries
    if pool is not None and k > MAX_POOL_SHARE * pool:
        source = "pool" if r.pool_size is not None else "pool (= its queries)"
        reasons.append(f"K={k} > {MAX_POOL_SHARE:g} of its {source} ({pool})")
    ratio = holdout_ratio(r)
    if ratio is not None and ratio > MAX_HOLDOUT_RATIO:
        reasons.append(
            f"held-out / in-sample LB.minADE {lb_of(r, split=HELD_OUT):.3f} / {lb_of(r):.3f} "
            f"= {ratio:.2f} > {MAX_HOLDOUT_RATIO:g}"
        )
    return "; ".join(reasons) or None


def is_degenerate(r: SetRecord | None) -> bool:
    """Whether a (possibly missing) set is degenerate."""
    return r is not None and degenerate_reason(r) is not None


def degenerate_table(b: BuildRecords) -> Table:
    """The degenerate sets of a build, one row each (empty when there are none)."""
    header = ["Set", "Cluster", "Method", "K (actual)", "Pool", "K/N", "Held-out / in-sample"]
    header += ["Why"]
    csv_header = [*IDENTITY_COLUMNS, "num_queries", "holdout_ratio", "reason"]
    rows: list[list[str]] = []
    crows: list[list[Any]] = []
    for r in b.records:
        why = degenerate_reason(r)
        if why is None:
            continue
        k = size_label(r.requested_size) + (f" ({r.size})" if r.size != r.requested_size else "")
        pool = "—" if r.pool_size is None else str(r.pool_size)
        share = "—" if not r.pool_size else f"{r.size / r.pool_size:.2f}"
        ratio = holdout_ratio(r)
        method = r.sampler + ("" if r.tau is None else f" {r.tau:g} m")
        rows.append([r.name, r.cluster, method, k, pool, share, fmt(ratio, 2), why])
        crows.append([*r.identity(), r.num_queries, ratio, why])
    notes = [
        f"{DEGENERATE_MARK} in the tables. A set is degenerate when its K (actual size) is "
        f"more than {MAX_POOL_SHARE:g} of its pool N (its in-sample LB.minADE approaches 0 "
        "because the queries are the pool) or, where the build kept a held-out split, its "
        f"held-out LB.minADE is more than {MAX_HOLDOUT_RATIO:g} times its in-sample one (the "
        "measured bias). In-sample verdicts leave out the displacement comparisons that read "
        "such sets; held-out verdicts and DAC comparisons keep them.",
        f"{len(rows)} of {len(b.records)} sets are degenerate."
        if rows
        else "No set of this build is degenerate.",
    ]
    return Table("degenerate", "Degenerate sets", header, rows, csv_header, crows, notes)
